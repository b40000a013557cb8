"""`langcompo execute` on a run of a stock ManiSkill task (PickCube-v1): its env lists no objects, so
the oracle resolves the slot prompts by slot, as the sweep's evaluation does."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from langcompo.data.dataset import load_dataset
from langcompo.motion import MotionModel
from langcompo.pipeline import execute_many, make_task_env, reset_episode
from langcompo.segment.colorize import write_png
from langcompo.sim.demos import observe
from tests.tiny_run import checked_feature_states, tiny_run, trajectory_shift

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return tiny_run(tmp_path_factory.mktemp("pick_cube"), "pick_cube", demos=4)


def visible_seed(run) -> int:
    """The first unseen-split seed whose camera image shows both slot objects (PickCube draws its
    goal anywhere up to 0.3 m above the table, at times out of the camera's view)."""
    env = make_task_env(run.spec, "unseen")
    try:
        for seed in range(20):
            reset_episode(env, run.spec, seed, "unseen")
            if observe(env, run.spec)[2].any(axis=(1, 2)).all():
                return seed
    finally:
        env.close()
    raise AssertionError("no seed of 20 shows the PickCube goal")


def test_pick_cube_trains_anchored_and_reads_the_anchors_with_their_mask_features_alone(run):
    """The task's own training defaults at CI size: anchored states [z_i, a_i, e_i, shape_i] whose
    anchors are the training masks' box centres and the perceived masks' extents and shape moments;
    the motion model reads each object's anchor alone (read_from d_z), not its latent."""
    d_z = run.scene.config.latent_dim
    assert run.scene.config.anchor_extent and run.scene.config.anchor_shape
    assert run.motion.config.read_from == (d_z,)  # every slot: inputs.read "*": [centre, extent, shape]
    states = checked_feature_states(run)  # [K, N, d_z + 7], the best candidate per demonstration
    assert np.allclose(states[..., d_z:], run.scene.train_anchors.numpy())
    assert np.all(np.abs(states[..., d_z : d_z + 2]) <= 1.0)  # box centres in the image's [-1, 1]

    def moved(slot: int, numbers: slice) -> float:
        return trajectory_shift(run, states[0], slot, numbers)

    assert moved(0, slice(0, d_z)) == 0.0 and moved(1, slice(0, d_z)) == 0.0  # the latents do not
    assert moved(1, slice(d_z + 2, d_z + 3)) > 1e-4  # the goal's extent moves the trajectory
    assert moved(0, slice(d_z + 3, None)) > 1e-4  # and the cube's shape moments
    assert moved(0, slice(d_z, d_z + 2)) > 1e-4
    # the spec's two motion models, their mixture generated: it is neither member alone
    assert len(run.motion.members) == 2
    alone = [MotionModel(m).generate(states[0]).mu for m in run.motion.members]
    base = run.motion.generate(states[0]).mu  # [T, 7]
    np.testing.assert_allclose(base, (alone[0] + alone[1]) / 2, atol=1e-6)
    assert np.abs(alone[0] - alone[1]).max() > 1e-4


def test_a_motion_model_that_reads_no_latent_trains_on_the_trained_states_as_it_would_on_relabeled(run):
    """PickCube's motion model reads only the anchors, which every relabeled candidate of an image
    shares, so training skips relabeling's search and takes each image's trained state L times. A
    motion model trained on the relabeled latents instead (same seed) generates the same trajectories."""
    from langcompo.motion import train_motion_model
    from langcompo.pipeline.representation import representation_for
    from langcompo.scene import relabel

    metrics = json.loads((run.folder / "metrics.json").read_text())
    assert metrics["relabel"].startswith("trained states")
    d_z, count = run.scene.config.latent_dim, run.config.search.for_relabel().max_candidates
    trained = run.scene.training_states().detach().numpy()  # [K, N, state_dim]
    np.testing.assert_array_equal(run.latents.z, np.repeat(trained[:, None], count, axis=1))
    dataset = load_dataset(run.header["dataset"], task="pick_cube")
    prepared = representation_for(run.spec).training_inputs(dataset, run.spec, run.config, {})
    searched = relabel(run.scene, prepared.inputs, run.corners, run.config.search, seed=run.config.seed)
    assert searched.z.shape == run.latents.z.shape
    np.testing.assert_array_equal(searched.z[..., d_z:], run.latents.z[..., d_z:])  # the same anchors
    assert np.abs(searched.z[..., :d_z] - run.latents.z[..., :d_z]).max() > 1e-3  # other latents
    demos = [prepared.dataset.stack(k) for k in ("tcp_pos", "tcp_quat", "gripper")]
    models = [train_motion_model(latents, *demos, run.config.motion, seed=run.config.seed)
              for latents in (run.latents, searched)]
    mu = [m.generate_batch(trained)[0] for m in models]  # [K, T, D]
    np.testing.assert_allclose(mu[0], mu[1], atol=1e-5)
    np.testing.assert_allclose(mu[0], run.motion.generate_batch(trained)[0], atol=1e-5)


def test_execute_runs_one_episode_of_a_stock_task(run, tmp_path):
    out = tmp_path / "gen"
    seed = visible_seed(run)
    report = execute_many(run, [seed], "unseen", segmenter_name="oracle", out_dir=out)
    (row,) = report["episodes"]
    assert "not_found" not in row and row["seed"] == seed and row["seconds"] > 0
    assert {"is_grasped", "is_robot_static"} <= set(row)  # PickCube-v1's own evaluate() reached the row
    assert report["successes"] == int(row["success"]) and report["success_rate"] == float(row["success"])
    payload = json.loads((out / "trajectory.json").read_text())
    assert payload["prompts"] == ["cube", "green sphere"] and len(payload["position"]) == run.spec.T
    # the CLI reports the same episode (the same seed and search seed give the same outcome)
    done = subprocess.run([sys.executable, str(ROOT / "cli.py"), "execute", "--model", str(run.folder),
                           "--seed", str(seed),
                           "--segmenter", "oracle"], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert not done.stderr.strip(), done.stderr
    assert f"pick_cube seed {seed} (unseen): {'success' if row['success'] else 'failure'}" in done.stdout


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "cli.py"), *args], capture_output=True, text=True,
                          timeout=900, cwd=ROOT)


@pytest.mark.sim
@pytest.mark.slow
@pytest.mark.parametrize(
    "task", ["stack_cube", "place_sphere"]
)
def test_execute_and_generate_on_the_other_stock_tasks(task, tmp_path_factory):
    """One episode of StackCube-v1 and PlaceSphere-v1 through `langcompo execute`, with oracle masks
    and the shipped segmenter (which knows their cubes, sphere and bin), then `generate` on the image
    the episode saw."""
    run = tiny_run(tmp_path_factory.mktemp(task), task, demos=3)
    for segmenter in ("oracle", "embedded"):
        out = tmp_path_factory.mktemp(f"{task}_{segmenter}")
        done = _cli("execute", "--model", str(run.folder), "--segmenter", segmenter, "--out", str(out))
        assert not done.stderr.strip(), done.stderr
        outcome = done.stdout.split(f"{task} seed 0 (unseen): ")[1].split()[0]
        assert done.returncode == {"success": 0, "failure": 1}[outcome]  # exit 1: an episode failed
        payload = json.loads((out / "trajectory.json").read_text())
        assert payload["task"] == task and len(payload["position"]) == run.spec.T
        assert payload["prompts"] == [s.prompt for s in run.spec.slots]
    image = tmp_path_factory.mktemp(f"{task}_image") / "scene.png"
    env = make_task_env(run.spec, "unseen")
    try:
        reset_episode(env, run.spec, 0, "unseen")
        write_png(image, observe(env, run.spec)[0])
    finally:
        env.close()
    generated = tmp_path_factory.mktemp(f"{task}_generate")
    done = _cli("generate", str(image), "--model", str(run.folder), "--segmenter", "embedded",
                "--out", str(generated))
    assert done.returncode == 0, done.stderr
    assert len(json.loads((generated / "trajectory.json").read_text())["position"]) == run.spec.T
