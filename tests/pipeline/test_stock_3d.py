"""ManiSkill's PickCube-v1 on the 3-D occupancy path at CI size (``tasks/pick_cube_3d.yaml``): the
mplib demonstrations scanned by the spec's depth cameras, a tiny anchored occupancy model trained on
them with the spec's defaults (its motion model reads the objects' 3-D box centres), MED on the
demonstrations' own scans and one episode through `langcompo execute`.

Such a model does not succeed at the task: the tests assert what does not depend on a good model.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from langcompo.data.dataset import load_dataset
from langcompo.errors import LangcompoError
from langcompo.evaluate.data import subset
from langcompo.evaluate.metrics import heldout_med
from langcompo.evaluate.policies import OursPolicy
from langcompo.pipeline import Observation, generate_from_scan, load_scan_file, train, with_recipe
from langcompo.sim.collect import collect
from langcompo.sim.spec import load_task
from tests.tiny_run import TINY_3D

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
TASK = "pick_cube_3d"


@pytest.fixture(scope="module")
def scanned(tmp_path_factory):
    tmp = tmp_path_factory.mktemp(TASK)
    data = tmp / f"{TASK}.h5"
    collect(TASK, 3, "train", 0, data)
    run = train(TASK, data, tmp / "run", with_recipe(TINY_3D, load_task(TASK)))
    return tmp, load_dataset(data), run


def test_the_stock_envs_scans_hold_each_object_the_goal_in_the_air_too(scanned):
    """Every demonstration of the stock env has a scan on the task's grid whose slot boxes hold the
    objects' centres; the goal drawn at the top of its range is occupied where it floats, with free
    space between it and the table."""
    _, data, run = scanned
    spec = run.spec
    assert len(data.scans) == len(data) == 3 and all(s is not None for s in data.scans)
    lifted = 0
    for demo, scan in zip(data.demos, data.scans):
        assert scan.distance.shape == spec.scan.grid_shape
        lo, hi = scan.slot_boxes[:, 0], scan.slot_boxes[:, 1]  # [N, 3] each
        assert ((lo <= demo.object_pos) & (demo.object_pos <= hi)).all()
        goal = demo.object_pos[1]
        if goal[2] > 0.2:
            lifted += 1
            occ = scan.occupancy()
            index = lambda p: tuple(np.round((p - scan.grid_origin) / scan.voxel_size).astype(int))  # noqa: E731
            assert occ[index(goal)] and not occ[index(goal * np.array([1, 1, 0.5]))]
    assert lifted >= 1  # the corners-first layouts put the goal at 0.32 m in the first demonstration


def test_a_subset_keeps_each_demonstrations_scan(scanned):
    _, data, _ = scanned
    part = subset(data, 2, "first two")
    assert len(part.scans) == len(part.demos) == 2
    assert all(a is b for a, b in zip(part.scans, data.scans[:2])) and part.meta["source"] == "first two"


def test_a_3d_run_of_a_stock_task_measures_med_on_held_out_scans(scanned):
    _, data, run = scanned
    assert run.volume and run.header["grid"]["shape"] == list(run.spec.scan.grid_shape)
    med = heldout_med(OursPolicy(run, "ours", "oracle"), run.spec, data)
    assert med["n"] == 3 and med["not_found"] == 0 and np.isfinite(med["per_demo"]).all()
    # an observation without its scan (an image alone) is refused in one line
    with pytest.raises(Exception, match="scan") as refused:
        OursPolicy(run, "ours", "oracle").predict(Observation.of_demo(data.demos[0], run.spec.prompts))
    assert "\n" not in str(refused.value)


def test_execute_scans_a_stock_scene_through_the_cli(scanned, tmp_path):
    tmp, _, run = scanned
    done = subprocess.run([sys.executable, str(ROOT / "cli.py"), "execute", "--model", str(tmp / "run"),
                           "--out", str(tmp_path / "gen")],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert not done.stderr.strip(), done.stderr
    outcome = done.stdout.split(f"{TASK} seed 0 (unseen): ")[1].split()[0]
    assert done.returncode == {"success": 0, "failure": 1}[outcome]
    payload = json.loads((tmp_path / "gen" / "trajectory.json").read_text())
    assert payload["task"] == TASK and len(payload["position"]) == run.spec.T


def test_the_task_trains_anchored_at_each_objects_slot_box_centre(scanned):
    """The spec's defaults: anchors that are the slot boxes' centres on the grid's [-1, 1] axes (the
    goal's height among them); a scan's search keeps them, the motion model follows them and not
    the latents, and a scan without slot boxes is refused in one line."""
    _, data, anchored = scanned
    d_z, shape = anchored.scene.config.latent_dim, np.array(anchored.spec.scan.grid_shape)
    assert anchored.scene.config.anchored and anchored.motion.config.read_from == (d_z,)
    for k, scan in enumerate(data.scans):
        spans = [np.nonzero(box) for box in scan.box_masks()]  # per slot the voxels of its box
        lo, hi = (np.array([[f(axis) for axis in span] for span in spans]) for f in (np.min, np.max))
        centre = (lo + hi + 1) / shape - 1  # [N, 3]: the boxes' voxel spans on the model's [-1, 1] axes
        np.testing.assert_allclose(anchored.scene.train_anchors[k].numpy(), centre, atol=1e-5)
    assert anchored.scene.train_anchors[0, 1, 2] > 0.5  # the first layout's goal floats at 0.32 m
    found = generate_from_scan(anchored, data.scans[1])
    np.testing.assert_allclose(found.latents[0][:, d_z:], anchored.scene.train_anchors[1].numpy(), atol=1e-5)
    state = found.latents[0].copy()
    base = anchored.motion.generate(state).mu
    state[:, :d_z] += 3.0
    assert np.abs(anchored.motion.generate(state).mu - base).max() == 0.0
    state[1, d_z + 2] += 0.5  # the goal higher
    assert np.abs(anchored.motion.generate(state).mu - base).max() > 1e-3
    boxless = replace(data.scans[1], slot_boxes=np.full_like(data.scans[1].slot_boxes, np.nan))
    with pytest.raises(LangcompoError, match="slot boxes") as refused:
        generate_from_scan(anchored, boxless)
    assert "\n" not in str(refused.value)


def test_generate_from_a_point_cloud_file_with_its_slot_boxes(scanned, tmp_path):
    """A scan file's ``boxes`` give an anchored run its anchors: `generate --scan` on the points and
    boxes of a recorded scan plans from the same anchors; without boxes it stops in one line, exit 2,
    nothing written."""
    tmp, data, run = scanned
    scan = data.scans[2]
    np.savez(tmp_path / "scan.npz", points=scan.points, boxes=scan.slot_boxes)
    np.savez(tmp_path / "points.npz", points=scan.points)
    loaded = load_scan_file(tmp_path / "scan.npz", run.spec)
    d_z = run.scene.config.latent_dim
    np.testing.assert_allclose(generate_from_scan(run, loaded).latents[0][:, d_z:],
                               run.scene.train_anchors[2].numpy(), atol=1e-5)
    cli = [sys.executable, str(ROOT / "cli.py"), "generate", "--model", str(tmp / "run"), "--scan"]
    done = subprocess.run([*cli, str(tmp_path / "scan.npz"), "--out", str(tmp_path / "gen")],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert len(json.loads((tmp_path / "gen" / "trajectory.json").read_text())["position"]) == run.spec.T
    done = subprocess.run([*cli, str(tmp_path / "points.npz"), "--out", str(tmp_path / "none")],
                          capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0 and "boxes" in done.stderr
    assert not (tmp_path / "none").exists()
    np.savez(tmp_path / "bad.npz", points=scan.points, boxes=scan.slot_boxes[:1])
    with pytest.raises(LangcompoError, match=r"boxes must be \[2, 2, 3\]"):
        load_scan_file(tmp_path / "bad.npz", run.spec)


def test_the_embedded_segmenter_gives_a_live_scans_slot_boxes_near_the_simulators(scanned):
    """Language on the 3-D path: each slot's box from the embedded segmenter's masks of the prompts in
    the four scan cameras' colour images lies within 1.5 cm of the simulator-labelled box; a prompt
    found in no camera's image, and a scan without images (a dataset's), are one-line errors."""
    from langcompo.pipeline import make_task_env
    from langcompo.pipeline.perception import segmented_scan
    from langcompo.pipeline.rollout import observe_scene, reset_episode
    from langcompo.segment import build_segmenter
    from langcompo.segment.base import PromptNotFoundError

    _, data, run = scanned
    spec, segmenter = run.spec, build_segmenter("embedded")
    env = make_task_env(spec, "unseen")
    try:
        for seed in (100, 101):
            obs = observe_scene(env, spec, reset_episode(env, spec, seed, "unseen"))
            scan = obs.scan()
            found = segmented_scan(scan, obs.prompts, segmenter, spec)
            assert np.abs(found.slot_boxes.mean(axis=1) - scan.slot_boxes.mean(axis=1)).max() < 0.015
            assert np.array_equal(found.distance, scan.distance)  # only the boxes change
            with pytest.raises(PromptNotFoundError, match="in any of the scan.s camera images"):
                segmented_scan(scan, [obs.prompts[0], "purple elephant"], segmenter, spec)
    finally:
        env.close()
    with pytest.raises(LangcompoError, match="colour images"):
        segmented_scan(data.scans[0], spec.prompts, segmenter, spec)
