"""ManiSkill's ``pd_ee_pose`` arm controller, with the poses it reads again and again read once.

At every control step ManiSkill's :class:`PDEEPoseController` computes the TCP pose in the robot-base
frame, ``root.pose.inv() * ee.pose``, twice, each a chain of small torch operations on one env's
tensors: on this project's 2-core host a third of a scripted demonstration's time, three times the
physics. :class:`CachedPDEEPoseController` inverts the base pose once per episode (the Panda's base is
fixed) and keeps the TCP pose for the rest of the control step's ``set_action``, during which no
physics step runs, so every pose it gives is the one ManiSkill's would (``tests/sim/test_controllers.py``
checks the poses the IK reads at each step, and a recorded demonstration's every array).

:func:`use_cached_controller` makes every ``pd_ee_pose`` controller built afterwards (an env's agent is
rebuilt at each reconfiguring reset) this one, through the config's ``controller_cls``, ManiSkill's
hook for a controller's class; :func:`langcompo.sim.runtime.make_env` calls it.
"""

from __future__ import annotations

from typing import Any

from mani_skill.agents.controllers.pd_ee_pose import PDEEPoseController, PDEEPoseControllerConfig
from mani_skill.utils.structs import Pose


class CachedPDEEPoseController(PDEEPoseController):
    """:class:`PDEEPoseController` reading the base pose once per episode and the TCP pose once per
    control step's ``set_action``."""

    _base_inverse: Pose | None = None  # root.pose.inv(), from the first read after a reset
    _tcp_at_base: Pose | None = None  # the TCP pose in the base frame, while set_action runs
    _acting = False

    def reset(self) -> None:
        self._base_inverse = self._tcp_at_base = None
        super().reset()

    @property
    def ee_pose_at_base(self) -> Pose:
        if self._tcp_at_base is not None:
            return self._tcp_at_base
        if self._base_inverse is None:
            self._base_inverse = self.root_link.pose.inv()
        pose = self._base_inverse * self.ee_pose
        if self._acting:
            self._tcp_at_base = pose
        return pose

    def set_action(self, action: Any) -> None:
        self._acting, self._tcp_at_base = True, None
        try:
            super().set_action(action)
        finally:
            self._acting, self._tcp_at_base = False, None


def use_cached_controller(cached: bool = True) -> None:
    """Build ``pd_ee_pose`` arm controllers as :class:`CachedPDEEPoseController` from now on (or, with
    ``cached`` False, as ManiSkill's own again)."""
    PDEEPoseControllerConfig.controller_cls = CachedPDEEPoseController if cached else PDEEPoseController
