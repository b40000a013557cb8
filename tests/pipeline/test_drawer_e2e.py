"""The 3-D chain at CI size on box_in_drawer: collect, train a tiny occupancy model, generate from a scan
file, execute.

Such a model does not succeed at the task: the tests assert what does not depend on a good model.
"""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from langcompo.data.dataset import load_dataset
from langcompo.errors import LangcompoError
from langcompo.pipeline import (
    RunPlanner,
    VolumePipelineConfig,
    generate_from_scan,
    load_scan_file,
    make_task_env,
    observe_scene,
    reset_episode,
    run_episode,
    train,
    write_volume_generation,
)
from langcompo.sim.collect import collect
from langcompo.types import mask_iou
from tests.tiny_run import TINY_3D

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]


def test_volume_defaults_are_pinned():
    """The 3-D defaults BENCHMARKS.md measured (box_in_drawer, 4 demonstrations)."""
    c = VolumePipelineConfig()
    assert (c.search.min_corners, c.search.num_samples, c.search.refine_steps) == (4, 64, 20)
    assert (c.search.refine_space, c.search.refine_lr) == ("weights", 0.05)
    assert (c.gating_init, c.proximity_scale, c.mix_demos, c.motion.val_fraction) == ("proximity",
                                                                                      0.05, 64, 0.0)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("drawer")
    data = tmp / "bid.h5"
    collect("box_in_drawer", 2, "train", 0, data)
    run = train("box_in_drawer", data, tmp / "run", TINY_3D)
    return tmp, data, run


def test_volume_run_folder(trained):
    tmp, data, run = trained
    header = json.loads((tmp / "run" / "run.json").read_text())
    assert header["complete"] and header["representation"] == "volume" and header["grid"]["shape"] == [63,
                                                                                                       55, 25]
    assert header["config"]["scene_model"]["output"] == "occupancy" and run.volume
    for name in ("scene/config.json", "motion/config.json", "relabel.safetensors", "figures/gating.png",
                 "figures/scene.png"):
        assert (tmp / "run" / name).is_file(), name
    assert [c.shape for c in run.corners] == [(2, 8), (2, 8)] and run.latents.z.shape[:1] == (2,)
    again = train("box_in_drawer", data, tmp / "run", TINY_3D)  # finished with the same settings: reloaded
    assert again.latents.z.shape == run.latents.z.shape
    with pytest.raises(LangcompoError, match="scan"):
        run.generate(np.zeros((128, 128, 3), np.uint8))


def test_generate_from_a_point_cloud_file(trained, tmp_path):
    _, data, run = trained
    stored = load_dataset(data).scans[0]
    np.savez(tmp_path / "scan.npz", points=stored.points)
    scan = load_scan_file(tmp_path / "scan.npz", run.spec)
    # the fields are rebuilt from the points alone
    assert mask_iou(scan.occupancy(), stored.occupancy()) > 0.99
    result = generate_from_scan(run, scan)
    assert result.trajectory.mu.shape == (run.spec.T, 7) and result.reconstruction.shape == (63, 55, 25)
    paths = write_volume_generation(tmp_path / "gen", result, run.spec)
    payload = json.loads(paths["trajectory.json"].read_text())
    assert len(payload["position"]) == run.spec.T and paths["scene.png"].stat().st_size > 1000
    with pytest.raises(LangcompoError, match="points"):
        np.savez(tmp_path / "bad.npz", cloud=stored.points)
        load_scan_file(tmp_path / "bad.npz", run.spec)


def test_cli_generate_scan(trained, tmp_path):
    tmp, data, _ = trained
    np.savez(tmp_path / "scan.npz", points=load_dataset(data).scans[1].points)
    cmd = [sys.executable, "-c", "import cli; cli.main()", "generate", "--scan", str(tmp_path / "scan.npz"),
           "--model", str(tmp / "run"),
           "--out", str(tmp_path / "out")]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "out" / "trajectory.json").is_file() and (tmp_path / "out" / "scene.png").is_file()
    done = subprocess.run([*cmd[:3], "generate", "--model", str(tmp / "run"), "--out", str(tmp_path / "o2")],
                          cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 2 and "--scan" in done.stderr


@pytest.mark.slow  # with it the module takes ~80 s on the loaded 2-core machine, without ~55 s
def test_execute_scans_and_tracks_the_trajectory(trained):
    _, _, run = trained
    env = make_task_env(run.spec, "train")
    try:
        layout = reset_episode(env, run.spec, 7, "train", uniform=True)
        ep = run_episode(env, run.spec, RunPlanner(run, "oracle"), observe_scene(env, run.spec, layout))
    finally:
        env.close()
    assert layout.slots[0].x not in (-0.04, 0.02)  # a novel (uniform) configuration, not a range corner
    assert set(ep.info) >= {"success", "is_grasped", "is_placed"} and ep.success == bool(ep.info["success"])
    assert ep.not_found is None and ep.seconds > 0
    pos, _, _ = ep.result.poses()
    # A tiny model's targets may lie inside the cabinet or outside the workspace, where the arm
    # cannot follow (feasible ones, replayed demonstrations, succeed: tests/sim/test_drawer.py). The whole
    # trajectory is executed here and the arm moves towards its first target.
    assert len(ep.tcp_pos) >= len(pos)
    start, first = ep.tcp_pos[0], pos[min(5, len(pos) - 1)]
    assert np.linalg.norm(ep.tcp_pos - first, axis=1).min() < np.linalg.norm(start - first)
