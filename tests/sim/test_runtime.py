"""Making envs: the renderer's caches outlive a closed env, and a step does not evaluate success."""

import subprocess
import sys
import textwrap

import pytest

from langcompo.sim.demos import tcp_pose
from langcompo.sim.executor import _pose_action
from langcompo.sim.runtime import make_task_env
from langcompo.sim.spec import load_task

pytestmark = pytest.mark.xdist_group("maniskill")

PICTURES = textwrap.dedent("""
    import time
    from langcompo.pipeline.rollout import reset_episode
    from langcompo.sim.envs import capture_views
    from langcompo.sim.runtime import make_task_env
    from langcompo.sim.spec import load_task

    spec = load_task("ball_in_box")

    def first_picture():
        env = make_task_env(spec, "unseen")  # the only env alive: closed and dropped on return
        reset_episode(env, spec, 100, "unseen")
        began = time.perf_counter()
        capture_views(env)
        env.close()
        return time.perf_counter() - began

    print(first_picture(), first_picture())
""")


def test_an_env_made_after_the_last_one_closed_takes_its_first_picture_at_once():
    """In a fresh process the first picture builds the renderer's caches (seconds on lavapipe); the
    next env's, made after the first is closed and gone, finds them kept."""
    out = subprocess.run([sys.executable, "-c", PICTURES], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    first, second = map(float, out.stdout.split()[-2:])
    assert second < 1.0 and second < first / 5, (first, second)


def test_a_step_reports_elapsed_steps_and_evaluate_still_judges():
    """A control step's info holds no success (nothing reads it); ``evaluate()`` gives it."""
    spec = load_task("ball_in_box")
    env = make_task_env(spec, "train")
    try:
        env.reset(seed=0)
        hold = _pose_action(env, *tcp_pose(env), 1.0)  # stay where the TCP is, gripper open
        _, reward, terminated, _, info = env.step(hold)
        assert set(info) == {"elapsed_steps"} and int(info["elapsed_steps"][0]) == 1
        assert float(reward[0]) == 0.0 and not bool(terminated[0])
        judged = env.unwrapped.evaluate()
        assert {"success", "is_placed", "is_grasped", "at_rest"} <= set(judged)
        assert not bool(judged["success"][0])  # the ball starts on the table, not in the box
    finally:
        env.close()
