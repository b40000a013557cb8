"""Importing ManiSkill's own demonstration files (its motion-planning script, run inside the test)."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from langcompo.data.dataset import load_dataset
from langcompo.errors import DatasetError
from langcompo.importers import import_maniskill
from langcompo.importers.maniskill import split_phases
from langcompo.sim.collect import replay
from langcompo.sim.spec import load_task


def _record(env_id: str, n: int, out: Path) -> Path:
    """Run ManiSkill's motion-planning demonstration script; the .h5 it wrote."""
    cmd = [
        sys.executable,
        "-m",
        "mani_skill.examples.motionplanning.panda.run",
        "-e",
        env_id,
        "-n",
        str(n),
        "--record-dir",
        str(out),
    ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    (h5,) = sorted(out.rglob("*.h5"))
    return h5


@pytest.fixture(scope="module")
def pick_cube_file(tmp_path_factory) -> Path:
    return _record("PickCube-v1", 3, tmp_path_factory.mktemp("ms"))


def test_split_phases_cuts_moves_at_rest_and_grips_at_edges() -> None:
    spec = load_task("pick_cube")  # reach, grasp (moves), close (grip), move
    ramp = np.r_[np.linspace(0.1, 1, 10), np.ones(1)]  # a move that accelerates then stops
    arm = np.concatenate(
        [np.cumsum(np.sin(np.linspace(0, np.pi, 12))), 5 + np.cumsum(np.sin(np.linspace(0, np.pi, 9)))]
    )
    arm = np.concatenate([arm, np.full(6, arm[-1]), arm[-1] + np.cumsum(ramp)])[:, None]
    grip = np.r_[np.ones(21), -np.ones(6 + len(ramp))]
    ranges = split_phases(arm, grip, spec)
    assert ranges is not None
    assert [b - a for a, b in ranges][2] == 6  # the close phase: the steps the arm holds still
    assert ranges[0][0] == 0 and ranges[-1][1] == len(grip)
    assert all(b0 == a1 for (_, b0), (a1, _) in itertools.pairwise(ranges))
    assert abs(ranges[1][0] - 12) <= 1  # the second move starts where the first came to rest
    assert split_phases(arm, np.ones(len(grip)), spec) is None  # no gripper edge: other structure


@pytest.mark.sim
@pytest.mark.slow
def test_import_then_replay(pick_cube_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "imported.h5"
    report = import_maniskill(pick_cube_file, "pick_cube", out)
    assert report.episodes == 3
    assert report.demos + sum(report.dropped.values()) == 3
    assert report.demos >= 2
    dataset = load_dataset(out, task="pick_cube")
    spec = load_task("pick_cube")
    assert all(len(d.tcp_pos) == spec.T for d in dataset.demos)
    assert dataset.meta["imported_from"]["env_id"] == "PickCube-v1"
    assert all(d.instances == ["red_cube", "tennis_ball"] for d in dataset.demos)  # what collect names
    assert replay(out).successes == [True] * report.demos


@pytest.mark.sim
def test_other_env_and_bad_control_mode_refused(pick_cube_file: Path, tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="PickCube-v1 episodes"):
        import_maniskill(pick_cube_file, "stack_cube", tmp_path / "x.h5")
    bad = tmp_path / "bad.h5"
    bad.write_bytes(pick_cube_file.read_bytes())
    meta = json.loads(pick_cube_file.with_suffix(".json").read_text())
    for e in meta["episodes"]:
        e["control_mode"] = "pd_nonsense"
    bad.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="control mode"):
        import_maniskill(bad, "pick_cube", tmp_path / "y.h5")
    assert not (tmp_path / "x.h5").exists() and not (tmp_path / "y.h5").exists()
    assert not list(tmp_path.glob("*.partial"))
