"""`langcompo execute` on a run of a stock ManiSkill task (PickCube-v1): its env lists no objects, so
the oracle resolves the slot prompts by slot, as the sweep's evaluation does."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from langcompo.pipeline import execute_many, make_task_env, reset_episode
from langcompo.sim.demos import observe
from tests.tiny_run import tiny_run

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
