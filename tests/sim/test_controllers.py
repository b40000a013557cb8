"""The cached pd_ee_pose controller: ManiSkill's numbers to the bit, in a recorded demonstration."""

import numpy as np
import pytest
from mani_skill.agents.controllers.pd_ee_pose import PDEEPoseController, PDEEPoseControllerConfig

from langcompo.sim import controllers, runtime
from langcompo.sim.controllers import CachedPDEEPoseController
from langcompo.sim.demos import record_scripted
from langcompo.sim.layout import sample_layouts
from langcompo.sim.objects import load_instances
from langcompo.sim.spec import load_task

pytestmark = pytest.mark.xdist_group("maniskill")
INSTALL = controllers.use_cached_controller


def _record(cached: bool, monkeypatch) -> tuple[type, dict[str, np.ndarray]]:
    """One scripted ball_in_box demonstration's arrays and the objects' final positions."""
    spec = load_task("ball_in_box")
    monkeypatch.setattr(controllers, "use_cached_controller", lambda: INSTALL(cached))  # what make_env calls
    env = runtime.make_task_env(spec, "train")
    try:
        layout = sample_layouts(spec, load_instances(spec.instances_path()), 1, "train", seed=3)[0]
        demo = record_scripted(env, spec, layout, seed=3).demo
        arm = type(env.unwrapped.agent.controller.controllers["arm"])
        final = np.asarray(env.unwrapped.object_positions())
    finally:
        env.close()
        INSTALL()
    assert demo is not None
    return arm, {"tcp_pos": demo.tcp_pos, "tcp_quat": demo.tcp_quat, "image": demo.image, "final": final}


def test_a_demonstration_is_recorded_to_the_bit_as_with_maniskills_controller(monkeypatch):
    stock_cls, stock = _record(False, monkeypatch)
    cached_cls, cached = _record(True, monkeypatch)
    assert stock_cls is PDEEPoseController and cached_cls is CachedPDEEPoseController
    assert len(stock["tcp_pos"]) > 50
    for key in stock:
        assert np.array_equal(stock[key], cached[key]), key
    assert PDEEPoseControllerConfig.controller_cls is CachedPDEEPoseController


def test_the_tcp_pose_it_reads_is_the_current_one_at_every_step():
    """Where the pose is used (the IK's current pose, a delta target), it is this step's: the cache
    lives within one set_action, and the base's inverse within one episode."""
    from langcompo.sim.demos import tcp_pose
    from langcompo.sim.executor import _pose_action

    spec = load_task("ball_in_box")
    env = runtime.make_task_env(spec, "train")
    try:
        env.reset(seed=0)
        arm = env.unwrapped.agent.controller.controllers["arm"]
        assert isinstance(arm, CachedPDEEPoseController)
        fresh = lambda: (arm.root_link.pose.inv() * arm.ee_pose).raw_pose.clone()  # noqa: E731
        seen = []
        solve = arm.kinematics.compute_ik

        def watched(*args, **kwargs):
            seen.append((kwargs["current_pose"].raw_pose.clone(), fresh()))
            return solve(*args, **kwargs)

        arm.kinematics.compute_ik = watched
        start, quat = tcp_pose(env)
        for k in range(4):  # the TCP moves down 1 cm a step
            env.step(_pose_action(env, start - np.array([0.0, 0.0, 0.01 * (k + 1)]), quat, 1.0))
            assert np.array_equal(arm.ee_pose_at_base.raw_pose.numpy(), fresh().numpy())
        assert len(seen) == 4 and all(np.array_equal(a.numpy(), b.numpy()) for a, b in seen)
        assert not np.array_equal(seen[0][0].numpy(), seen[-1][0].numpy())  # it did move
    finally:
        env.close()
