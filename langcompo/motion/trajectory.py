"""The motion state, from demonstrations to the model and from a generated trajectory to the executor.

State per step (D = 7): TCP position (3, metres), orientation as axis-angle in the tangent space of
the reference quaternion q_0 (3, Sec. IV-D "Modeling Orientation"), gripper command (1, +1 open,
-1 closed). For execution, a generated mean trajectory is cut at gripper transitions, detected as
rising and falling edges, into sub-trajectories; each is run in turn and the gripper command is
issued at its end (Sec. V-B).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np

from langcompo.motion.rotations import quats_to_tangent, tangent_to_quats
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN, Trajectory, gripper_edges


def encode_states(tcp_pos: np.ndarray, tcp_quat: np.ndarray, gripper: np.ndarray,
                  quat0: np.ndarray) -> np.ndarray:
    """Demonstrations -> model states: pos [K, T, 3], quat [K, T, 4], gripper [K, T] -> [K, T, 7]."""
    r = quats_to_tangent(tcp_quat, quat0)  # [K, T, 3]
    return np.concatenate([tcp_pos, r, np.asarray(gripper)[..., None]], axis=-1)


def decode_states(states: np.ndarray, quat0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model states [..., T, 7] -> (pos [..., T, 3], quat [..., T, 4] (w, x, y, z), gripper [..., T])."""
    return states[..., :3], tangent_to_quats(states[..., 3:6], quat0), states[..., 6]


def trajectory_poses(trajectory: Trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mean trajectory as poses: (pos [T, 3], quat [T, 4], gripper mean [T])."""
    return decode_states(trajectory.mu, trajectory.quat0)



@dataclass
class Segment:
    """One sub-trajectory for the executor: steps [start, stop) of the generated mean.

    tcp_pos [S, 3], tcp_quat [S, 4] (w, x, y, z): the poses to move through with the gripper held at
    ``gripper``; ``gripper_after``: the command to issue once the last pose is reached (equal to
    ``gripper`` for the final segment, where nothing changes).
    """

    start: int
    stop: int
    tcp_pos: np.ndarray
    tcp_quat: np.ndarray
    gripper: float
    gripper_after: float


def segments(trajectory: Trajectory, threshold: float = 0.0) -> list[Segment]:
    """Cut the mean trajectory at gripper rising/falling edges into the sub-trajectories to execute."""
    pos, quat, grip = trajectory_poses(trajectory)
    command = np.where(grip > threshold, GRIPPER_OPEN, GRIPPER_CLOSED)  # [T]
    bounds = [0, *gripper_edges(grip, threshold).tolist(), len(grip)]
    out = []
    for start, stop in pairwise(bounds):
        after = command[stop] if stop < len(grip) else command[start]
        out.append(Segment(start, stop, pos[start:stop], quat[start:stop], float(command[start]),
                           float(after)))
    return out


def med_cm(pred_pos: np.ndarray, true_pos: np.ndarray) -> float:
    """Mean Euclidean distance between two position trajectories [T, 3] (metres), in centimetres."""
    pred_pos, true_pos = np.asarray(pred_pos), np.asarray(true_pos)
    if pred_pos.shape != true_pos.shape or pred_pos.shape[-1] != 3:
        raise ValueError(f"positions must both be [T, 3], got {pred_pos.shape} and {true_pos.shape}")
    return float(100.0 * np.linalg.norm(pred_pos - true_pos, axis=-1).mean())


def phase_gating(gating: np.ndarray, start: int, stop: int) -> np.ndarray:
    """Mean gating weight of each object over steps [start, stop): gating [T, N] -> [N]."""
    return np.asarray(gating)[start:stop].mean(axis=0)
