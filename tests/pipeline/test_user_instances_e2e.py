"""A user's instance file with a mesh instance: collect with it, then train and execute without it.

The dataset carries the definitions (langcompo/sim/instance_record.py); `train` keeps them in the
run folder for the commands that rebuild scenes. Strictly expected to fail until the pipeline's
demo_prompts reads ``dataset_instances(dataset)`` (the merge wiring); then the mark goes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.sim, pytest.mark.slow]


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), *args],
        cwd=cwd,
        check=False,
        capture_output=True,
        text=True,
        timeout=900,
    )


def test_collect_with_a_mesh_instance_then_train_and_execute_without_instances(tmp_path: Path) -> None:
    import trimesh
    from tiny_run import TINY

    wall = trimesh.creation.annulus(r_min=0.021, r_max=0.025, height=0.08, sections=16)
    base = trimesh.creation.cylinder(radius=0.025, height=0.006, sections=16)
    trimesh.util.concatenate([wall, base]).export(tmp_path / "mug.obj")
    (tmp_path / "mine.yaml").write_text(
        "instances:\n"
        "  - {id: my_mug, category: cup, split: train, color: [0.2, 0.8, 0.2], color_name: green, "
        "mesh: mug.obj, scale: 1.0}\n"
        "  - {id: my_paper, category: paper, split: train, color: [1, 1, 1], color_name: white, "
        "half_x: 0.05, half_y: 0.07}\n"
    )
    (tmp_path / "tiny.json").write_text(json.dumps(TINY.to_dict()))
    collected = _cli(
        "collect", "cup_on_paper", "-n", "2", "--instances", "mine.yaml", "--out", "d.h5", cwd=tmp_path
    )
    assert collected.returncode == 0, collected.stderr
    trained = _cli(
        "train",
        "cup_on_paper",
        "--data",
        "d.h5",
        "--out",
        "run",
        "--config",
        "tiny.json",
        "--segmenter",
        "oracle",
        cwd=tmp_path,
    )
    assert trained.returncode == 0, trained.stderr
    assert (tmp_path / "run" / "instances.yaml").is_file()
    executed = _cli(
        "execute",
        "--model",
        "run",
        "--split",
        "train",
        "--uniform",
        "--segmenter",
        "oracle",
        "--seed",
        "5",
        cwd=tmp_path,
    )
    assert executed.returncode in (0, 1) and "cup_on_paper seed 5 (train)" in executed.stdout, executed.stderr
