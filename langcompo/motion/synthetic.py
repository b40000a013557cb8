"""Synthetic latents and demonstrations, so the motion model is developed and tested without the scene model.

Two objects on a table: object 0 (``"ball"``) is picked, object 1 (``"box"``) receives it. Each
object's latent is a smooth nonlinear function of its position (a random tanh layer of the xy
position) followed by dimensions that carry nothing about the task; the L candidates of a
demonstration are alternatives of its latent, standing in for the relabeled top-L candidates of
Algorithm 1: slightly noisy along the relevant dimensions and free along the irrelevant ones (as
convex combinations that reconstruct the image equally well differ where the image says nothing). The
trajectories are time-aligned with fixed phase lengths: approach
above the ball, descend, close the gripper, lift, transport above the box, lower, open, retreat,
with a top-down orientation whose yaw turns slowly towards object-dependent angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from langcompo.motion.rotations import quat_mul
from langcompo.types import GRIPPER_CLOSED, GRIPPER_OPEN, Latents

# Phase lengths in steps (T = 80): the demonstrations are time-aligned, so phase boundaries are fixed.
PHASES: tuple[tuple[str, int], ...] = (
    ("approach", 20),
    ("descend", 10),
    ("grasp", 5),
    ("lift", 10),
    ("transport", 20),
    ("lower", 5),
    ("release", 10),
)
SLOT_NAMES = ("ball", "box")
TOP_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # (w, x, y, z): gripper pointing down
HOME = np.array([0.0, 0.0, 0.30])
BALL_RANGE = np.array([[-0.10, -0.20], [0.10, -0.05]])  # [min, max] of xy, metres
BOX_RANGE = np.array([[-0.10, 0.05], [0.10, 0.20]])
GRASP_Z, HOVER_Z, PLACE_Z = 0.02, 0.12, 0.08


def phase_starts() -> np.ndarray:
    """int [P]: the step where each phase of :data:`PHASES` starts."""
    return np.cumsum([0] + [n for _, n in PHASES[:-1]])


def num_steps() -> int:
    return int(sum(n for _, n in PHASES))


def _min_jerk(s: np.ndarray) -> np.ndarray:
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def _yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Top-down orientation turned by ``yaw`` about world z: [...] -> [..., 4]."""
    yaw = np.asarray(yaw)
    rz = np.stack([np.cos(yaw / 2), np.zeros_like(yaw), np.zeros_like(yaw), np.sin(yaw / 2)], axis=-1)
    return quat_mul(rz, TOP_DOWN)


@dataclass
class SyntheticDemos:
    """K synthetic demonstrations with L latent candidates each (arrays as ``train_motion_model`` takes
    them)."""

    latents: Latents  # z [K, L, N, d_z], errors [K, L]
    true_latents: np.ndarray  # [K, N, d_z], the noise-free latents
    object_pos: np.ndarray  # [K, N, 3]
    tcp_pos: np.ndarray  # [K, T, 3]
    tcp_quat: np.ndarray  # [K, T, 4]
    gripper: np.ndarray  # [K, T]
    phases: np.ndarray  # [P]


@dataclass
class SyntheticTask:
    """The fixed latent map of a synthetic task; :meth:`sample` draws demonstrations from it.

    latent_dim: d_z; ``relevant_dims`` of them encode position, the rest are task-irrelevant noise.
    """

    weights: np.ndarray  # [N, 2, relevant_dims]
    bias: np.ndarray  # [N, relevant_dims]
    latent_dim: int

    @classmethod
    def create(cls, seed: int, latent_dim: int = 8, relevant_dims: int = 4) -> SyntheticTask:
        if not 2 <= relevant_dims <= latent_dim:
            raise ValueError(f"need 2 <= relevant_dims <= latent_dim, got {relevant_dims}, {latent_dim}")
        rng = np.random.default_rng(seed)
        n = len(SLOT_NAMES)
        return cls(rng.normal(0, 1.0, (n, 2, relevant_dims)),
                   rng.normal(0, 0.3, (n, relevant_dims)), latent_dim)

    def encode(self, object_pos: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Object positions [K, N, 3] -> latents [K, N, d_z]: tanh of normalised xy, then irrelevant dims."""
        ranges = np.stack([BALL_RANGE, BOX_RANGE])  # [N, 2, 2]
        centre, half = ranges.mean(1), 0.5 * (ranges[:, 1] - ranges[:, 0])  # [N, 2]
        u = (object_pos[..., :2] - centre) / half  # [K, N, 2] in [-1, 1]
        relevant = np.tanh(np.einsum("kni,nij->knj", u, self.weights) + self.bias)  # [K, N, r]
        irrelevant = rng.uniform(-1, 1, (*u.shape[:2], self.latent_dim - relevant.shape[-1]))
        return np.concatenate([relevant, irrelevant], axis=-1)

    def sample(
        self,
        num_demos: int,
        num_candidates: int,
        rng: np.random.Generator,
        include_corners: bool = True,
        candidate_noise: float = 0.02,
        motion_noise: float = 5e-4,
    ) -> SyntheticDemos:
        """Draw demonstrations. ``include_corners`` puts the first four at the corners of the ranges
        (the paper's datasets cover the boundary values); ``motion_noise`` is per-step jitter in metres."""
        n_obj = len(SLOT_NAMES)
        uv = rng.uniform(0, 1, (num_demos, n_obj, 2))
        if include_corners:
            corners = np.array([[0, 0], [1, 1], [0, 1], [1, 0]], dtype=float)[:num_demos]  # [C, 2]
            uv[: len(corners), 0], uv[: len(corners), 1] = corners, 1 - corners
        ranges = np.stack([BALL_RANGE, BOX_RANGE])  # [N, 2, 2]
        xy = ranges[None, :, 0] + uv * (ranges[None, :, 1] - ranges[None, :, 0])  # [K, N, 2]
        object_pos = np.concatenate([xy, np.full((num_demos, n_obj, 1), GRASP_Z)], axis=-1)
        z = self.encode(object_pos, rng)  # [K, N, d_z]
        noise = rng.normal(0, candidate_noise, (num_demos, num_candidates, n_obj, self.latent_dim))
        noise[:, 0] *= 0.25  # candidate 0 is the best reconstruction
        errors = np.sort(np.linalg.norm(noise.reshape(num_demos, num_candidates, -1), axis=-1), axis=1)
        candidates = z[:, None] + noise  # [K, L, N, d_z]
        # Directions the image does not pin down differ freely between a demonstration's candidates.
        r = self.weights.shape[-1]
        candidates[..., r:] = rng.uniform(-1, 1, candidates[..., r:].shape)
        candidates = candidates.astype(np.float32)
        pos, quat, grip = zip(*(demo_trajectory(object_pos[k]) for k in range(num_demos)))
        tcp_pos = np.stack(pos) + rng.normal(0, motion_noise, (num_demos, num_steps(), 3))
        return SyntheticDemos(
            latents=Latents(z=candidates, errors=errors.astype(np.float32)),
            true_latents=z.astype(np.float32),
            object_pos=object_pos,
            tcp_pos=tcp_pos,
            tcp_quat=np.stack(quat),
            gripper=np.stack(grip),
            phases=phase_starts(),
        )


def demo_trajectory(object_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The scripted pick-and-place for object positions [N, 3]: pos [T, 3], quat [T, 4], gripper [T]."""
    ball, box = object_pos[0], object_pos[1]
    yaw_ball = 0.5 * ball[0] / 0.1  # up to +-0.5 rad, set by the ball's x
    yaw_box = -0.4 * box[0] / 0.1

    def above(p: np.ndarray, height: float) -> np.ndarray:
        return np.array([p[0], p[1], height])

    # (end position, end yaw, gripper during the phase) for each phase of PHASES
    targets = [
        (above(ball, HOVER_Z), yaw_ball, GRIPPER_OPEN),
        (above(ball, GRASP_Z), yaw_ball, GRIPPER_OPEN),
        (above(ball, GRASP_Z), yaw_ball, GRIPPER_CLOSED),
        (above(ball, HOVER_Z), yaw_ball, GRIPPER_CLOSED),
        (above(box, HOVER_Z), yaw_box, GRIPPER_CLOSED),
        (above(box, PLACE_Z), yaw_box, GRIPPER_CLOSED),
        (above(box, HOVER_Z), yaw_box, GRIPPER_OPEN),
    ]
    pos, yaw, grip = [], [], []
    p0, y0 = HOME, 0.0
    for i, ((_, n), (p1, y1, g)) in enumerate(zip(PHASES, targets)):
        # [n, 1]: each phase ends exactly at its target; the first one also starts exactly at home
        s = _min_jerk(np.arange(n) / (n - 1) if i == 0 else np.arange(1, n + 1) / n)[:, None]
        pos.append(p0 + s * (p1 - p0))
        yaw.append(y0 + s[:, 0] * (y1 - y0))
        grip.append(np.full(n, g))
        p0, y0 = p1, y1
    return np.concatenate(pos), _yaw_quat(np.concatenate(yaw)), np.concatenate(grip)
