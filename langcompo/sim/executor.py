"""The one executor every trajectory goes through: demo replay, our model, and every baseline.

Following the paper's real-robot protocol (Sec. V-B), a trajectory is cut into sub-trajectories at
the rising and falling edges of its gripper command; each piece is tracked with ManiSkill's
``pd_ee_pose`` controller (absolute TCP targets), the gripper command is issued at each transition
and held while the fingers move, and at the end the objects are left to settle before the task's
own success test is read.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
import torch
from mani_skill.utils.geometry.rotation_conversions import matrix_to_euler_angles, quaternion_to_matrix

from langcompo.config import Config, check
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN, gripper_edges


@dataclass
class ExecutorConfig(Config):
    """Tracking parameters. ``hold_steps``: extra steps on a piece's last pose before the gripper acts."""

    hold_steps: int = 4  # extra steps on a piece's last pose before the gripper acts
    gripper_steps: int = 8  # steps a gripper command is held while the fingers move
    settle_steps: int = 20  # steps the objects settle before the success test is read

    def validate(self) -> None:
        check(
            self.hold_steps >= 0 and self.gripper_steps >= 1 and self.settle_steps >= 0,
            "executor steps must be non-negative",
        )


def executor_config(spec) -> ExecutorConfig:
    """The task's tracking parameters (``spec``: a :class:`~langcompo.sim.spec.TaskSpec`)."""
    return ExecutorConfig(hold_steps=spec.hold_steps, settle_steps=spec.settle_steps)


@dataclass
class Segment:
    """A piece of trajectory tracked with one gripper state; ``then_gripper`` is issued after it."""

    pos: np.ndarray  # [S, 3] world frame
    quat: np.ndarray  # [S, 4] (w, x, y, z)
    gripper: float
    then_gripper: float | None


@dataclass
class ExecutionResult:
    success: bool
    info: dict[str, bool] = field(default_factory=dict)
    steps: int = 0
    frames: list[Any] = field(default_factory=list)  # uint8 [H, W, 3] images, or what ``capture`` returned
    tcp_pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    render_seconds: float = 0.0  # of the execution's seconds, those spent rendering video frames


def gripper_state(g: np.ndarray) -> np.ndarray:
    """Binarise a (possibly predicted, continuous) gripper channel: +1 open, -1 closed."""
    return np.where(np.asarray(g) >= 0.0, GRIPPER_OPEN, GRIPPER_CLOSED)


def split_at_gripper_edges(pos: np.ndarray, quat: np.ndarray, gripper: np.ndarray) -> list[Segment]:
    """Cut a trajectory [T] at the rising and falling edges of its binarised gripper channel."""
    g = gripper_state(gripper)
    edges = gripper_edges(g)  # first index of each new gripper state
    bounds = [0, *edges.tolist(), len(g)]
    segments = []
    for k in range(len(bounds) - 1):
        a, b = bounds[k], bounds[k + 1]
        nxt = float(g[b]) if b < len(g) else None
        segments.append(Segment(pos[a:b], quat[a:b], float(g[a]), nxt))
    return segments


def _pose_action(env, pos: np.ndarray, quat: np.ndarray, grip: float) -> np.ndarray:
    """A ``pd_ee_pose`` action: TCP target in the robot-base frame, XYZ Euler angles, gripper."""
    base = env.unwrapped.agent.robot.pose
    base_p = base.p[0].cpu().numpy()
    # The Panda base is not rotated in our tasks; orientation targets are then world-frame.
    euler = _euler_xyz(tuple(np.asarray(quat, np.float32).tolist()))
    return np.concatenate([pos - base_p, euler, [grip]]).astype(np.float32)


@lru_cache(maxsize=1024)
def _euler_xyz(quat: tuple[float, ...]) -> tuple[float, ...]:
    """XYZ Euler angles of a (w, x, y, z) quaternion, in float32 as torch computes them; kept for the
    quaternions a plan repeats (a scripted demonstration holds one for dozens of steps)."""
    q = torch.tensor(quat, dtype=torch.float32)
    return tuple(matrix_to_euler_angles(quaternion_to_matrix(q), "XYZ").tolist())


def execute(
    env,
    pos: np.ndarray,
    quat: np.ndarray,
    gripper: np.ndarray,
    config: ExecutorConfig | None = None,
    record_video: bool = False,
    frame_stride: int = 1,
    capture: Callable[[Any], Any] | None = None,
) -> ExecutionResult:
    """Run a trajectory (pos [T, 3], quat [T, 4], gripper [T]) on a reset env; return its success.

    ``env`` must use ``control_mode="pd_ee_pose"``. With ``record_video`` the human render camera's
    frames are returned for an mp4, one every ``frame_stride`` control steps (on lavapipe a frame
    costs about ten control steps, so the stride sets the video's cost). Rendering never touches the
    physics: the executed motion is the same with and without video. ``capture(env)``, if given,
    takes the frame's place (the shell keeps the simulation state and renders it later).
    """
    if frame_stride < 1:
        raise ValueError(f"frame_stride must be >= 1, got {frame_stride}")
    config = config or ExecutorConfig()
    frames: list[np.ndarray] = []
    tcp: list[np.ndarray] = []
    steps = 0
    render_seconds = 0.0

    def step(action: np.ndarray) -> None:
        nonlocal steps, render_seconds
        env.step(action)
        steps += 1
        tcp.append(env.unwrapped.agent.tcp.pose.p[0].cpu().numpy().copy())
        if (record_video or capture is not None) and (steps - 1) % frame_stride == 0:
            began = time.perf_counter()
            frame = capture(env) if capture is not None else env.render()[0].cpu().numpy().astype(np.uint8)
            frames.append(frame)
            render_seconds += time.perf_counter() - began

    last = None
    for seg in split_at_gripper_edges(pos, quat, gripper):
        for p, q in zip(seg.pos, seg.quat):
            last = (p, q)
            step(_pose_action(env, p, q, seg.gripper))
        if seg.then_gripper is not None and last is not None:
            for _ in range(config.hold_steps):
                step(_pose_action(env, *last, seg.gripper))
            for _ in range(config.gripper_steps):
                step(_pose_action(env, *last, seg.then_gripper))
    final_grip = float(gripper_state(gripper[-1:])[0])
    for _ in range(config.settle_steps):
        step(_pose_action(env, *last, final_grip))
    info = {
        k: bool(v[0])
        for k, v in env.unwrapped.evaluate().items()
        if isinstance(v, torch.Tensor) and v.dtype == torch.bool
    }
    return ExecutionResult(bool(info["success"]), info, steps, frames, np.asarray(tcp), render_seconds)
