"""ManiSkill's ``pd_ee_pose`` arm controller, with the poses it reads again and again read once.

At every control step ManiSkill's :class:`PDEEPoseController` computes the TCP pose in the robot-base
frame, ``root.pose.inv() * ee.pose``, twice, each a chain of small torch operations on one env's
tensors: on this project's 2-core host a third of a scripted demonstration's time, three times the
physics. :class:`CachedPDEEPoseController` inverts the base pose once per episode (the Panda's base is
fixed) and keeps the TCP pose for the rest of the control step's ``set_action``, during which no
physics step runs, so every pose it gives is the one ManiSkill's would. It also converts an absolute
target's Euler angles to a quaternion once per distinct rotation (a scripted plan holds the gripper's
turn for dozens of steps). ``tests/sim/test_controllers.py`` checks the poses the IK reads at each step,
and a recorded demonstration's every array.

:func:`use_cached_controller` makes every ``pd_ee_pose`` controller built afterwards (an env's agent is
rebuilt at each reconfiguring reset) this one, through the config's ``controller_cls``, ManiSkill's
hook for a controller's class; :func:`langcompo.sim.runtime.make_env` calls it.
"""

from __future__ import annotations

from typing import Any

import torch
from mani_skill.agents.controllers.pd_ee_pose import PDEEPoseController, PDEEPoseControllerConfig
from mani_skill.utils.geometry.rotation_conversions import euler_angles_to_matrix, matrix_to_quaternion
from mani_skill.utils.structs import Pose

ABSOLUTE_FRAME = "root_translation:root_aligned_body_rotation"  # pd_ee_pose's frame for absolute targets
ROTATIONS_KEPT = 256  # target rotations remembered per controller (a scripted plan repeats a few)


class CachedPDEEPoseController(PDEEPoseController):
    """:class:`PDEEPoseController` reading the base pose once per episode and the TCP pose once per
    control step's ``set_action``."""

    _base_inverse: Pose | None = None  # root.pose.inv(), from the first read after a reset
    _tcp_at_base: Pose | None = None  # the TCP pose in the base frame, while set_action runs
    _acting = False
    _rotations: dict[bytes, torch.Tensor] | None = None  # XYZ Euler angles' bytes -> quaternion [B, 4]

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

    def compute_target_pose(self, prev_ee_pose_at_base: Pose, action: torch.Tensor) -> Pose:
        """An absolute target's quaternion from its Euler angles, converted once per distinct rotation
        (the same functions on the same numbers as ManiSkill's); delta targets as ManiSkill does."""
        if self.config.use_delta or self.config.frame != ABSOLUTE_FRAME or action.device.type != "cpu":
            return super().compute_target_pose(prev_ee_pose_at_base, action)
        rotation = action[:, 3:6]
        key = rotation.numpy().tobytes()
        if self._rotations is None or len(self._rotations) >= ROTATIONS_KEPT:
            self._rotations = {}
        quat = self._rotations.get(key)
        if quat is None:
            quat = self._rotations[key] = matrix_to_quaternion(euler_angles_to_matrix(rotation, "XYZ"))
        return Pose.create_from_pq(action[:, 0:3], quat)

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
