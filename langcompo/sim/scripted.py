"""Scripted top-down grasp-and-place demonstrations with fixed phase lengths.

The demonstrator knows the true object poses (it stands in for the paper's kinesthetic teacher).
Each phase moves the TCP between two waypoints along a minimum-jerk profile over exactly the number
of steps the spec gives it, so step t means the same phase in every demonstration: time alignment
by construction. The gripper closes in the ``grasp`` phase and opens in ``release``.
"""

from __future__ import annotations

import numpy as np

from langcompo.sim.objects import ObjectInstance
from langcompo.sim.spec import TaskSpec
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN

PREGRASP = 0.10  # metres above the grasp point
CARRY_CLEARANCE = 0.08  # metres above the target's top while transporting
SCRIPTED_PHASES = ("approach", "descend", "grasp", "lift", "transport", "lower", "release", "retreat")


def min_jerk(n: int) -> np.ndarray:
    """[n] progress from just above 0 to 1 along a minimum-jerk (quintic) profile."""
    s = np.arange(1, n + 1) / n
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def place_height(obj: ObjectInstance, target: ObjectInstance) -> float:
    """TCP height at release: dropped just above a container's rim, set down on a flat target."""
    if target.category == "paper":
        return obj.grasp_height + 0.006
    return target.top_height + obj.grasp_height + 0.015


def scripted_targets(
    spec: TaskSpec,
    start_pos: np.ndarray,
    obj_xyz: np.ndarray,
    obj: ObjectInstance,
    target_xyz: np.ndarray,
    target: ObjectInstance,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """TCP position targets [T, 3], gripper commands [T] and phase starts [P] for one demonstration."""
    missing = [p for p in SCRIPTED_PHASES if p not in spec.phases]
    if missing:
        raise ValueError(f"task {spec.name}: scripted demonstrations need phases {missing}")
    grasp = np.array([obj_xyz[0], obj_xyz[1], obj.grasp_height])
    carry_z = max(grasp[2] + PREGRASP, target.top_height + obj.top_height + CARRY_CLEARANCE)
    above_target = np.array([target_xyz[0], target_xyz[1], carry_z])
    release = np.array([target_xyz[0], target_xyz[1], place_height(obj, target)])
    waypoints = {
        "approach": grasp + [0, 0, PREGRASP],
        "descend": grasp,
        "grasp": grasp,
        "lift": np.array([grasp[0], grasp[1], carry_z]),
        "transport": above_target,
        "lower": release,
        "release": release,
        "retreat": release + [0, 0, 0.08],
    }
    closed = {"grasp", "lift", "transport", "lower"}
    pos, grip, phases = [], [], []
    current = np.asarray(start_pos, dtype=float)
    for name in SCRIPTED_PHASES:
        n = spec.phases[name]
        phases.append(len(pos))
        goal = waypoints[name]
        for s in min_jerk(n):
            pos.append(current + s * (goal - current))
            grip.append(GRIPPER_CLOSED if name in closed else GRIPPER_OPEN)
        current = goal
    return np.asarray(pos), np.asarray(grip, dtype=np.float32), np.asarray(phases, dtype=np.int32)
