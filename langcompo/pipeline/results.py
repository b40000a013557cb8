"""What a generation returns: the trajectory and everything that led to it, 2-D and 3-D."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from langcompo.motion import trajectory_poses
from langcompo.pipeline.perception import Perceived
from langcompo.types import Trajectory

if TYPE_CHECKING:
    from langcompo.sim.scan import Scan


class Generation(Protocol):
    """What a method generated for one scene: the trajectory and how long its stages took."""

    trajectory: Trajectory
    timings: dict[str, float]

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass
class Result:
    """One generation from an image: the trajectory and everything that led to it."""

    trajectory: Trajectory
    perceived: Perceived
    reconstruction: np.ndarray  # float [H, W, 3]
    model_masks: np.ndarray  # float [N, H, W], the scene model's M_i
    # [L, N, state_dim] best first: z_i, [z_i, a_i] anchored, [z_i, a_i, f_i] with mask features
    latents: np.ndarray
    search_errors: np.ndarray  # [L]
    timings: dict[str, float]
    # per further view (views 1 .. V-1): what was perceived, the reconstruction [H, W, 3], the masks [N, H, W]
    views: list[tuple[Perceived, np.ndarray, np.ndarray]] = field(default_factory=list)

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return trajectory_poses(self.trajectory)


@dataclass
class VolumeResult:
    """One 3-D generation: the trajectory and the scan and reconstruction it came from."""

    trajectory: Trajectory
    scan: Scan  # the scan searched
    reconstruction: np.ndarray  # float [X, Y, Z] occupancy probability of the best candidate
    model_masks: np.ndarray  # float [N, X, Y, Z]
    latents: np.ndarray  # [L, N, d_z], best first
    search_errors: np.ndarray  # [L]
    timings: dict[str, float]

    def poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return trajectory_poses(self.trajectory)
