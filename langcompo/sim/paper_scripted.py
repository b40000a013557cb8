"""Scripted demonstrators of the paper's simulation tasks that the shared top-down one does not cover.

Like :mod:`langcompo.sim.scripted`, each phase moves the TCP from the previous waypoint to its own
along a minimum-jerk profile over exactly the spec's number of steps (time alignment by
construction), at the starting (top-down) orientation. Wall Avoidance keeps the gripper closed
(no grasp: one executor segment); Cube Stacking grasps twice.
"""

from __future__ import annotations

import numpy as np

from langcompo.sim.objects import ObjectInstance
from langcompo.sim.scripted import min_jerk
from langcompo.sim.spec import TaskSpec
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN

REACH_Z = 0.022  # m: TCP height passing the walls and at the goal; the hand's collision bottom is 3.7 cm
# above the TCP, so it clears a 5 cm wall and only the closed fingers pass through the openings
# m: waypoints this far (in y) on either side of a wall's centre line, so that a wall's 1 cm half
# thickness and the closed fingers' 2 cm half extent in y leave 2 cm before the TCP turns towards
# the next opening; at half of it ours touches the first wall's opening edge (BENCHMARKS.md, Design
# evidence, "Wall Avoidance").
WALL_CLEARANCE = 0.05
WITHDRAW_Z = 0.17  # m: height of the first move, over the first wall
WALL_PHASES = ("withdraw", "descend", "pass_1", "shift", "pass_2", "reach")
PICK_PLACE = ("approach", "descend", "grasp", "lift", "transport", "lower", "release", "retreat")
CLOSED = {"grasp", "lift", "transport", "lower"}
PREGRASP = 0.08  # m above the grasp point
CARRY_CLEARANCE = 0.05  # m between a carried cube's bottom and the tallest top below it
RELEASE_DROP = 0.004  # m: a placed cube's bottom above its support's top at release


def waypoint_plan(
    spec: TaskSpec,
    phases: tuple[str, ...],
    waypoints: dict[str, np.ndarray],
    closed: set[str],
    start_pos: np.ndarray,
    start_quat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """pos [T, 3], quat [T, 4], gripper [T] and phase starts [P] through ``waypoints`` in ``phases`` order."""
    if list(spec.phases) != list(phases):
        raise ValueError(f"task {spec.name}: its demonstrator needs the phases {list(phases)} in order")
    pos, grip, starts = [], [], []
    current = np.asarray(start_pos, dtype=float)
    for name in phases:
        starts.append(len(pos))
        goal = np.asarray(waypoints[name], dtype=float)
        for s in min_jerk(spec.phases[name]):
            pos.append(current + s * (goal - current))
            grip.append(GRIPPER_CLOSED if name in closed else GRIPPER_OPEN)
        current = goal
    quat = np.repeat(np.asarray(start_quat, float)[None], len(pos), axis=0)
    return np.asarray(pos), quat, np.asarray(grip, np.float32), np.asarray(starts, np.int32)


def wall_plan(
    spec: TaskSpec,
    wall_1: np.ndarray,
    wall_2: np.ndarray,
    goal: np.ndarray,
    wall: ObjectInstance,
    start_pos: np.ndarray,
    start_quat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Over the first wall's side, down, through opening 1, across to opening 2, through it, to the goal.

    ``wall_1``/``wall_2``: [3] each wall's opening centre (its origin); ``goal``: [3] the disc's centre.
    """
    y1, y2 = float(wall_1[1]), float(wall_2[1])
    before = y1 - WALL_CLEARANCE - float(wall.params["thickness"])
    waypoints = {
        "withdraw": np.array([wall_1[0], before, WITHDRAW_Z]),
        "descend": np.array([wall_1[0], before, REACH_Z]),
        "pass_1": np.array([wall_1[0], y1 + WALL_CLEARANCE, REACH_Z]),
        "shift": np.array([wall_2[0], y2 - WALL_CLEARANCE, REACH_Z]),
        "pass_2": np.array([wall_2[0], y2 + WALL_CLEARANCE, REACH_Z]),
        "reach": np.array([goal[0], goal[1], REACH_Z]),
    }
    return waypoint_plan(spec, WALL_PHASES, waypoints, set(WALL_PHASES), start_pos, start_quat)


def cube_stacking_plan(
    spec: TaskSpec,
    positions: np.ndarray,
    cubes: list[ObjectInstance],
    start_pos: np.ndarray,
    start_quat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Two top-down pick-and-places: cube 1 onto cube 0, then cube 2 onto cube 1 where it now stands.

    ``positions``: [3, 3] the cubes' centres (base, middle, top) before the robot moves.
    """
    half = [float(c.params["half_size"]) for c in cubes]
    tower_top = [2 * half[0], 2 * (half[0] + half[1])]  # the support's top for the 1st and 2nd placement
    waypoints: dict[str, np.ndarray] = {}
    for r, (picked, support_top) in enumerate(zip((1, 2), tower_top), start=1):
        grasp = np.array([positions[picked][0], positions[picked][1], half[picked]])
        release = np.array([positions[0][0], positions[0][1], support_top + RELEASE_DROP + half[picked]])
        carry_z = max(grasp[2] + PREGRASP, support_top + 2 * half[picked] + CARRY_CLEARANCE)
        waypoints.update({
            f"approach_{r}": grasp + [0, 0, PREGRASP], f"descend_{r}": grasp, f"grasp_{r}": grasp,
            f"lift_{r}": np.array([grasp[0], grasp[1], carry_z]),
            f"transport_{r}": np.array([release[0], release[1], carry_z]),
            f"lower_{r}": release, f"release_{r}": release, f"retreat_{r}": release + [0, 0, PREGRASP],
        })  # fmt: skip
    phases = tuple(f"{p}_{r}" for r in (1, 2) for p in PICK_PLACE)
    closed = {f"{p}_{r}" for r in (1, 2) for p in CLOSED}
    return waypoint_plan(spec, phases, waypoints, closed, start_pos, start_quat)
