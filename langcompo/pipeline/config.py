"""A run's settings: the 2-D (image) and 3-D (occupancy) pipeline configs, stored in ``run.json``.

Plain dataclasses with defaults and validation; nothing here imports torch or the simulator.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from langcompo.config import Config, check, deep_update
from langcompo.errors import LangcompoError, TaskError
from langcompo.motion.configuration import MotionTrainConfig
from langcompo.pipeline.inputs import MotionInputs, inputs_layer, resolve_inputs
from langcompo.pipeline.recipes import DEFAULT_RECIPE, Recipe, recipe
from langcompo.scene.config import SceneModelConfig, SceneTrainConfig, SearchConfig, StageConfig
from langcompo.sim.spec import TaskSpec

# Torch threads: ``$LANGCOMPO_THREADS``, a whole number or ``auto`` (the default). For inference,
# ``auto`` is the cores this process may use less the whole part of the last minute's load average, at
# least 1 and at most AUTO_THREADS: the latent search is many small operations, which on the 2-core
# reference host two threads search 1.4 times faster than one on a quiet machine, and several times
# slower on a loaded one (BENCHMARKS.md, generation latency). Training's ``auto`` is 1 thread, so the
# weights a command trains do not depend on the machine's load. Sweep workers set 1.
THREADS_ENV = "LANGCOMPO_THREADS"
AUTO_THREADS = 2
PERCEPTIONS = ("segmenter", "rgb")


def inference_threads(training: bool = False) -> int:
    """The torch threads of :func:`torch_threads`: ``$LANGCOMPO_THREADS``, or for ``auto`` the idle cores
    (1 when ``training``)."""
    value = os.environ.get(THREADS_ENV, "auto").strip()
    if value != "auto":
        if not value.isdigit() or int(value) < 1:
            raise LangcompoError(f"{THREADS_ENV} must be a whole number >= 1 or auto, got {value!r}")
        return int(value)
    if training:
        return 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    busy = math.floor(os.getloadavg()[0]) if hasattr(os, "getloadavg") else cores - 1
    return max(1, min(cores, AUTO_THREADS, cores - busy))


@contextmanager
def torch_threads(training: bool = False) -> Iterator[None]:
    """Run the block on :func:`inference_threads` torch threads, restoring the setting, with freed
    memory kept for reuse (:func:`langcompo.allocator.keep_freed_memory`)."""
    import torch

    from langcompo.allocator import keep_freed_memory

    keep_freed_memory()
    before = torch.get_num_threads()
    torch.set_num_threads(inference_threads(training))
    try:
        yield
    finally:
        torch.set_num_threads(before)


# Working resolution and search strides for the tasks' 128x128 camera images: at 64x64 a ball is
# 4-5 px across; 96x96 with stride 3 keeps it and searches in half the time of stride 2
# (BENCHMARKS.md, Design evidence: working resolution).
TASK_IMAGE_SIZE = (96, 96)
TASK_STRIDE = 3
# Latent relabeling keeps L = 8 candidates per demonstration within 2x the best error (inference
# keeps 2 and uses the best): more candidates per demonstration narrow the spread of the generated
# grasps (BENCHMARKS.md, Design evidence: relabeling).
RELABEL_CANDIDATES = 8
RELABEL_THRESHOLD = 2.0


def _task_search() -> SearchConfig:
    return SearchConfig(
        score_stride=TASK_STRIDE, refine_stride=TASK_STRIDE,
        relabel_candidates=RELABEL_CANDIDATES, relabel_threshold=RELABEL_THRESHOLD,
    )


def check_search_windows(scene_model: SceneModelConfig, search: SearchConfig) -> None:
    """Search windows (``search.window_margin``) bound anchored objects only: an unanchored object's
    latent can move it out of its window, where the windowed error would not see it."""
    check(search.window_margin is None or scene_model.anchored,
          "search.window_margin windows the objects of an anchored scene model only (scene_model.anchored: "
          "an unanchored object's latent could move it out of its window)")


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
        check_search_windows(self.scene_model, self.search)


# Training sizes for box_in_drawer's 4 scans of 63x55x25 voxels on one CPU thread (BENCHMARKS.md,
# Design evidence: box_in_drawer).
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
    # Four corners, because three of a boundary-first pool span only half of the box's range. The
    # search refines the convex weights of the corner latents, not the latents: the motion model is
    # trained on the corners and their convex mixes, off whose hull its key poses drift
    # (BENCHMARKS.md, Design evidence: box_in_drawer). Samples are scored and refined on a third of
    # the 5120 points, the final errors taken on all: 0.29 s per object against 0.82 s on box_in_drawer
    # (BENCHMARKS.md, 3-D scene model).
    search: SearchConfig = field(  # the latent search
        default_factory=lambda: SearchConfig(min_corners=4, refine_space="weights", refine_lr=0.05,
                                             point_stride=3)
    )
    # Four demonstrations leave none to hold out: the motion model trains on all of them for max_steps.
    motion: MotionTrainConfig = field(  # the motion model and its training
        default_factory=lambda: MotionTrainConfig(val_fraction=0.0)
    )
    # Where the relevance scores s_i(t) start: "proximity" (the object the demonstrated TCP is
    # nearest to at t, within ``proximity_scale`` metres, scores highest; see proximity_scores) or
    # "uniform" (zero, as the 2-D runs). With 4 demonstrations each object's latent identifies the
    # demonstration, so from uniform either object can explain any phase; proximity breaks the tie.
    gating_init: str = "proximity"  # where the relevance scores s_i(t) start: "proximity" or "uniform"
    proximity_scale: float = 0.05  # m: proximity scores start at -(TCP-object distance) / proximity_scale
    # Convex mixes of the demonstrations (convex_mixes) fill the space between 4 demonstrations
    # the network would otherwise interpolate freely (BENCHMARKS.md, Design evidence: box_in_drawer).
    mix_demos: int = 64  # convex mixes of the demonstrations added to the motion training data
    seed: int = 0  # seed of every training stage

    def validate(self) -> None:
        check(self.perception == "scan", "a 3-D run's perception is scan: its env is scanned, not imaged")
        check(self.segmenter == "none", "a 3-D run segments no images: its segmenter is none")
        check(self.gating_init in ("uniform", "proximity"),
              f"gating_init must be uniform or proximity, got {self.gating_init!r}")
        check(self.proximity_scale > 0, f"proximity_scale must be > 0, got {self.proximity_scale}")
        check(self.mix_demos >= 0, f"mix_demos must be >= 0, got {self.mix_demos}")
        check_motion_reads(self.scene_model, self.motion)
        check_search_windows(self.scene_model, self.search)
        check(self.scene_model.coord_dim == 3 and self.scene_model.output == "occupancy",
              "a 3-D run needs an occupancy scene model (coord_dim 3)")


AnyPipelineConfig = PipelineConfig | VolumePipelineConfig


def with_inputs(base: AnyPipelineConfig, layer: dict[str, Any], inputs: MotionInputs,
                spec: TaskSpec) -> AnyPipelineConfig:
    """``base`` with the partial, nested ``layer`` applied (as :meth:`Config.with_overrides`) and the
    motion model's ``read_from``, ``read_to`` and ``noise_from`` derived from ``inputs`` on the
    resulting scene model's states, per slot of ``spec``
    (:func:`~langcompo.pipeline.inputs.resolve_inputs`)."""
    merged = deep_update(base.to_dict(), layer)
    scene, motion = merged.get("scene_model"), merged.get("motion")
    if not (isinstance(scene, dict) and isinstance(motion, dict) and isinstance(motion.get("model"), dict)):
        return type(base).from_dict(merged)  # its own one-line error for the malformed part
    derived = resolve_inputs(inputs, SceneModelConfig.from_dict(scene), spec.slot_names,
                             [s.role for s in spec.slots])
    merged = deep_update(merged, {"motion": {"noise_from": derived["noise_from"], "model": {
        "read_from": derived["read_from"], "read_to": derived["read_to"]}}})
    return type(base).from_dict(merged)


def recipe_of(spec: TaskSpec, name: str | None = None) -> Recipe:
    """The recipe ``spec`` trains with: ``name`` where given, else the spec's ``recipe:``, else
    :data:`~langcompo.pipeline.recipes.DEFAULT_RECIPE`; one made for the other representation, or an
    unknown name, is a :class:`TaskError` naming the task."""
    try:
        return recipe(name or spec.recipe or DEFAULT_RECIPE, volume=spec.scan is not None)
    except ValueError as exc:
        raise TaskError(f"task {spec.name}: {exc}") from None


def with_recipe(base: AnyPipelineConfig, spec: TaskSpec, name: str | None = None) -> AnyPipelineConfig:
    """``base`` with the recipe :func:`recipe_of` gives applied, what the motion model reads named by
    its ``inputs`` (:mod:`langcompo.pipeline.inputs`)."""
    found = recipe_of(spec, name)
    try:
        inputs, layer = inputs_layer(found.settings(), "inputs")
        return with_inputs(base, layer, MotionInputs.from_dict(inputs), spec)
    except (ValueError, TypeError) as exc:
        raise TaskError(f"task {spec.name}: recipe {found.name}: {' '.join(str(exc).split())}") from None
