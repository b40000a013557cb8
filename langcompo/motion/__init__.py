"""Temporal mixture-of-experts motion model (Sec. IV-D, IV-E): latents -> trajectory distribution.

Modules: ``configuration``, ``modeling``, ``training``, ``trajectory``, ``rotations``, ``figures``,
``synthetic``. May import: the shared modules (``config``, ``errors``, ``io``, ``progress``, ``types``) only.
"""

from langcompo.motion.configuration import MotionConfig, MotionTrainConfig
from langcompo.motion.figures import write_gating_figure
from langcompo.motion.modeling import MotionModel, TemporalMoE
from langcompo.motion.training import convex_mixes, proximity_scores, train_motion_model
from langcompo.motion.trajectory import Segment, med_cm, phase_gating, segments, trajectory_poses

__all__ = [
    "MotionConfig",
    "MotionModel",
    "MotionTrainConfig",
    "Segment",
    "TemporalMoE",
    "convex_mixes",
    "med_cm",
    "phase_gating",
    "segments",
    "proximity_scores",
    "train_motion_model",
    "trajectory_poses",
    "write_gating_figure",
]
