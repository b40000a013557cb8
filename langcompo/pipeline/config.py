"""A run's settings: the 2-D (image) and 3-D (occupancy) pipeline configs, stored in ``run.json``.

Plain dataclasses with defaults and validation; nothing here imports torch or the simulator.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

from langcompo.config import Config, check
from langcompo.errors import TaskError
from langcompo.motion.configuration import MotionTrainConfig
from langcompo.scene.config import SceneModelConfig, SceneTrainConfig, SearchConfig, StageConfig
from langcompo.sim.spec import TaskSpec, load_task

# Torch threads for inference. Latent search is many small operations: on this 2-core machine one
# thread searched at 0.59 s per object under load where two threads took 3.2 s (bench/generate.py).
THREADS_ENV = "LANGCOMPO_THREADS"
PERCEPTIONS = ("segmenter", "rgb")


@contextmanager
def torch_threads() -> Iterator[None]:
    """Run the block on ``$LANGCOMPO_THREADS`` torch threads (default 1), restoring the setting."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(int(os.environ.get(THREADS_ENV, "1")))
    try:
        yield
    finally:
        torch.set_num_threads(before)


# Working resolution and search strides for the tasks' 128x128 camera images, by measurement on
# ball_in_box (20 training demonstrations, 50 unseen-instance scenes, oracle masks): 64x64 with
# stride 2 (the scene package's defaults, chosen on 64x64 synthetic scenes) succeeded 40/50, the
# ball being 4-5 px across; 96x96 with stride 2 succeeded 49/50 at 1.04 s per object; 96x96 with
# stride 3 succeeded 50/50 at 0.47 s per object.
TASK_IMAGE_SIZE = (96, 96)
TASK_STRIDE = 3
# Latent relabeling keeps L = 8 candidates per demonstration within 2x the best error (inference
# keeps 2 and uses the best). On pick_to_bowl (20 demonstrations, oracle masks, 50 scenes of seeds
# 1000-1049, not the reported ones) L = 2 succeeded 39/50 and 40/50 (two motion seeds), its grasps
# spread 0.75-0.91 cm in x, and a ball grasped ~1 cm short slips; L = 8 succeeded 48/50 and 47/50
# with a spread of 0.48-0.49 cm (`bench/relabel_candidates.py`, BENCHMARKS.md). ball_in_box went
# from 47/50 to 50/50 there, cup_on_paper stayed 50/50. Relabeling takes about a minute.
RELABEL_CANDIDATES = 8
RELABEL_THRESHOLD = 2.0


def _task_search() -> SearchConfig:
    return SearchConfig(
        score_stride=TASK_STRIDE, refine_stride=TASK_STRIDE,
        relabel_candidates=RELABEL_CANDIDATES, relabel_threshold=RELABEL_THRESHOLD,
    )


def check_motion_reads(scene_model: SceneModelConfig, motion: MotionTrainConfig) -> None:
    """The motion model's ``read_from``, ``read_to`` and ``noise_from`` must leave part of every object
    state the scene model gives (z_i, or [z_i, a_i] for an anchored model, [z_i, a_i, f_i] with mask
    features)."""
    state_dim = scene_model.state_dim
    for name, starts in (("model.read_from", motion.model.read_from), ("noise_from", motion.noise_from)):
        check(max(starts, default=0) < state_dim,
              f"motion.{name} must be below the scene model's state size {state_dim}, got {list(starts)}")
    check(max(motion.model.read_to, default=0) <= state_dim,
          f"motion.model.read_to must be at most the scene model's state size {state_dim}, got "
          f"{list(motion.model.read_to)}")


@dataclass
class PipelineConfig(Config):
    """Everything a 2-D (image) training run is made of; stored in ``run.json``."""

    VERSION = 1

    perception: str = "segmenter"  # "segmenter" (prompts colorize the images) or "rgb" (coarse masks)
    segmenter: str = "embedded"  # backend that segments the demonstration images
    scene_model: SceneModelConfig = field(  # the scene model's architecture
        default_factory=lambda: SceneModelConfig(image_size=TASK_IMAGE_SIZE)
    )
    scene_train: SceneTrainConfig = field(default_factory=SceneTrainConfig)  # the scene model's training
    search: SearchConfig = field(default_factory=_task_search)  # the latent search
    motion: MotionTrainConfig = field(default_factory=MotionTrainConfig)  # the motion model and its training
    seed: int = 0  # seed of every training stage

    def validate(self) -> None:
        check(self.perception in PERCEPTIONS, f"perception must be one of {PERCEPTIONS}")
        check_motion_reads(self.scene_model, self.motion)


# Sizes measured on box_in_drawer (4 training scans, 63x55x25 voxels, 1 thread of a loaded 2-core
# CPU): see bench/scene3d.py and the 3-D section of BENCHMARKS.md.
VOLUME_SCENE_TRAIN = SceneTrainConfig(
    background=StageConfig(steps=400, lr=2e-3, batch_size=2048),
    objects=StageConfig(steps=600, lr=2e-3, batch_size=2048),
    joint=StageConfig(steps=300, lr=1e-3, batch_size=2048),
    surface_fraction=0.5,
)


def _volume_scene_model() -> SceneModelConfig:
    return SceneModelConfig(coord_dim=3, out_channels=1, output="occupancy")


@dataclass
class VolumePipelineConfig(Config):
    """A 3-D run's settings (stored in ``run.json``): the occupancy scene model, its training and
    search, the motion model. ``perception`` is always ``scan`` (the env is scanned, not photographed)."""

    VERSION = 1

    perception: str = "scan"  # always "scan": the env is scanned, not photographed
    segmenter: str = "none"  # always "none": no images are segmented
    scene_model: SceneModelConfig = field(default_factory=_volume_scene_model)  # the occupancy scene model
    scene_train: SceneTrainConfig = field(  # the scene model's training
        default_factory=lambda: SceneTrainConfig.from_dict(VOLUME_SCENE_TRAIN.to_dict())
    )
    # Four corners: the boundary-first demos put the box at the four corners of its range, and the
    # three that pass the corner tolerance span only half of it (on the 8 held-out scans of
    # bench/scene3d.py the search's convex weights placed the box up to 2.7 cm off in the other half;
    # with four, 0.9 cm).
    # The search refines the convex weights of the corner latents, not the latents: the motion model
    # is trained on the corners and their convex mixes, and a latent refined off that hull moved the
    # predicted key poses. On the 8 held-out scans of bench/scene3d.py (seed-0 run), box key pose:
    # latents refined 20 steps (Algorithm 1) 0.68 cm, 60 steps 1.96; no refinement 0.57 (P=64),
    # 0.41 (P=256), 0.39 (P=1024, 31 s per object); weights refined 20 steps at lr 0.05 0.43 (P=64,
    # 2.4 s per object), 0.41 (P=256). BENCHMARKS.md has the three seeds.
    search: SearchConfig = field(  # the latent search
        default_factory=lambda: SearchConfig(min_corners=4, refine_space="weights", refine_lr=0.05)
    )
    # Four demonstrations leave none to hold out: the motion model trains on all of them for max_steps
    # (holding one corner out for early stopping put 1.3 cm on its key poses).
    motion: MotionTrainConfig = field(  # the motion model and its training
        default_factory=lambda: MotionTrainConfig(val_fraction=0.0)
    )
    # Where the relevance scores s_i(t) start: "proximity" (the object the demonstrated TCP is
    # nearest to at t, within ``proximity_scale`` metres, scores highest; see proximity_scores) or
    # "uniform" (zero, as the 2-D runs). With 4 demonstrations each object's latent identifies the
    # demonstration, so either object can explain any phase: from uniform the gating at the handle
    # grasp ended at 0.55 / 0.45 (drawer / box; handle key pose 1.04 cm), and with a stronger
    # entropy weight (1.0) on the box in one training seed of three (2.27 cm). From proximity it
    # was 0.99 / 0.01 in every seed tried, and the handle key pose 0.41-0.44 cm (BENCHMARKS.md).
    gating_init: str = "proximity"  # where the relevance scores s_i(t) start: "proximity" or "uniform"
    proximity_scale: float = 0.05  # m: proximity scores start at -(TCP-object distance) / proximity_scale
    # Convex mixes of the demonstrations added to the motion model's training (convex_mixes): with
    # 4 demonstrations the network's interpolation between them put 0.70 cm on the box key pose
    # even given the ideal latents of a held-out scene; with 64 mixes 0.07-0.08 cm (BENCHMARKS.md).
    mix_demos: int = 64  # convex mixes of the demonstrations added to the motion training data
    seed: int = 0  # seed of every training stage

    def validate(self) -> None:
        check(self.perception == "scan", "a 3-D run's perception is scan")
        check(self.gating_init in ("uniform", "proximity"),
              f"gating_init must be uniform or proximity, got {self.gating_init!r}")
        check(self.proximity_scale > 0, f"proximity_scale must be > 0, got {self.proximity_scale}")
        check(self.mix_demos >= 0, f"mix_demos must be >= 0, got {self.mix_demos}")
        check_motion_reads(self.scene_model, self.motion)
        check(self.scene_model.coord_dim == 3 and self.scene_model.output == "occupancy",
              "a 3-D run needs an occupancy scene model (coord_dim 3)")


AnyPipelineConfig = PipelineConfig | VolumePipelineConfig


def with_task_training(base: AnyPipelineConfig, spec: TaskSpec) -> AnyPipelineConfig:
    """``base`` with the task spec's own ``training:`` defaults applied; a key or value the config
    does not take is a :class:`TaskError` naming the spec (not the run's options)."""
    try:
        return base.with_overrides(spec.training)
    except (ValueError, TypeError) as exc:
        raise TaskError(f"task {spec.name}: training: {' '.join(str(exc).split())}") from None


def pipeline_config(task: str, data: dict) -> AnyPipelineConfig:
    """The config the task trains with: its defaults (the config class's, then the task spec's
    ``training:`` block) with a partial JSON dict applied (the CLI's
    ``--config`` file and options; fields it does not name, nested ones too, keep the task's
    defaults, e.g. the search strides). For a 3-D task the 2-D options (perception, segmenter) do
    not apply and are dropped.
    """
    spec = load_task(task)
    if spec.scan is None:
        return with_task_training(PipelineConfig(), spec).with_overrides(data)
    data = {k: v for k, v in data.items() if k not in ("perception", "segmenter")}
    return with_task_training(VolumePipelineConfig(), spec).with_overrides(data)


def volume_config(config: AnyPipelineConfig | None) -> VolumePipelineConfig:
    """The 3-D config a training call means: a 2-D config (the CLI's default) passes only its seed."""
    if config is None:
        return VolumePipelineConfig()
    if isinstance(config, VolumePipelineConfig):
        return config
    return VolumePipelineConfig(seed=config.seed)
