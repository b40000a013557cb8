"""What a 2-D (image) run and a 3-D (occupancy) run do differently, behind one small interface.

Training (:func:`langcompo.pipeline.train.train`) and generation (:meth:`Run.plan`) share one
skeleton; a :class:`Representation` supplies the config type, the run.json fields, the scene
model's inputs, the motion model's start, the scene figure, generation from an observation and
the files a generation writes.

2-D::  Dataset --perceive--> SceneInputs (colorized images, masks); image + prompts --> search --> z
3-D::  Dataset.scans --occupancy (distance < epsilon), slot boxes--> VolumeInputs;
       scan --occupancy--> search_volume --> z
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import numpy as np

from langcompo.config import Config
from langcompo.data.dataset import Dataset
from langcompo.errors import LangcompoError
from langcompo.pipeline.config import (
    AnyPipelineConfig,
    PipelineConfig,
    VolumePipelineConfig,
    recipe_of,
    torch_threads,
    with_inputs,
    with_recipe,
)
from langcompo.pipeline.inputs import MotionInputs, inputs_layer
from langcompo.pipeline.perception import (
    Observation,
    ViewImage,
    observable_demos,
    scene_inputs,
    segmented_scan,
    volume_inputs,
)
from langcompo.pipeline.results import Generation, VolumeResult
from langcompo.scene import SceneModel
from langcompo.segment.base import Segmenter
from langcompo.sim.spec import TaskSpec, load_task
from langcompo.types import Latents

if TYPE_CHECKING:
    from langcompo.pipeline.run import Run
    from langcompo.sim.scan import Scan


@dataclass
class TrainingInputs:
    """A representation's training material: the demonstrations used, the scene model's inputs
    (SceneInputs or VolumeInputs) and what the scene figure shows of them."""

    dataset: Dataset
    inputs: Any
    shown: list[Any]


class Representation(Protocol):
    """The 2-D / 3-D difference of configuration, training, generation and evaluation."""

    name: str
    config_type: ClassVar[type[Config]]
    # whether the image baselines (evaluate/baselines) see what this representation's runs see
    compares_with_baselines: ClassVar[bool]

    def config(self, config: AnyPipelineConfig | None) -> AnyPipelineConfig: ...

    def ground_truth_perception(self) -> dict[str, Any]: ...

    def scan_capture(self, env: Any, spec: TaskSpec, ids: np.ndarray) -> Callable[[], Scan] | None: ...

    def header(self, spec: TaskSpec) -> dict[str, Any]: ...

    def training_inputs(self, dataset: Dataset, spec: TaskSpec, config: Any,
                        metrics: dict) -> TrainingInputs: ...

    def initial_scores(self, dataset: Dataset, config: Any) -> np.ndarray | None: ...

    def mixes(self, config: Any) -> int: ...

    def write_scene_figure(
        self, path: Path, scene: SceneModel, latents: Latents, prepared: TrainingInputs, spec: TaskSpec
    ) -> None: ...

    def generate(self, run: Run, obs: Observation, segmenter: Segmenter | None, seed: int,
                 view_segmenters: list[Segmenter | None] | None = None) -> Generation: ...

    def write_generation(
        self, out_dir: Path, generation: Any, spec: TaskSpec, image: np.ndarray, prompts: list[str]
    ) -> dict[str, Path]: ...


class ImageRepresentation:
    """Colour fields over image coordinates, learnt from the demonstrations' (colorized) images."""

    name = "image"
    config_type = PipelineConfig
    compares_with_baselines = True

    def config(self, config: AnyPipelineConfig | None) -> PipelineConfig:
        """``config`` (default: PipelineConfig's defaults); a 3-D config is a one-line error."""
        if config is None:
            return PipelineConfig()
        if not isinstance(config, PipelineConfig):
            raise LangcompoError(f"an image task trains with a PipelineConfig, got a {type(config).__name__}")
        return config

    def ground_truth_perception(self) -> dict[str, Any]:
        """The config fields that segment the training images with the simulator's ground truth."""
        return {"perception": "segmenter", "segmenter": "oracle"}

    def scan_capture(self, env: Any, spec: TaskSpec, ids: np.ndarray) -> None:
        """Nothing to capture: an image run observes the scene camera's picture alone."""
        return None

    def header(self, spec: TaskSpec) -> dict[str, Any]:
        return {}

    def training_inputs(self, dataset: Dataset, spec: TaskSpec, config: PipelineConfig,
                        metrics: dict) -> TrainingInputs:
        dataset, hidden = observable_demos(dataset)
        if hidden:
            metrics["skipped_demos"] = hidden
        inputs, perceived = scene_inputs(dataset, spec, config)
        return TrainingInputs(dataset, inputs, perceived)

    def initial_scores(self, dataset: Dataset, config: PipelineConfig) -> None:
        return None

    def mixes(self, config: PipelineConfig) -> int:
        return 0

    def write_scene_figure(
        self, path: Path, scene: SceneModel, latents: Latents, prepared: TrainingInputs, spec: TaskSpec
    ) -> None:
        """The first demonstration's perceived image beside its reconstruction and masks."""
        from langcompo.scene import render, write_scene_figure

        demo0 = prepared.dataset.demos[0]
        recon, masks = render(scene, latents.z[0, 0], demo0.image.shape[:2])
        write_scene_figure(path, prepared.shown[0].image, recon, masks)

    def generate(self, run: Run, obs: Observation, segmenter: Segmenter | None, seed: int,
                 view_segmenters: list[Segmenter | None] | None = None) -> Generation:
        """From every view of ``obs``, each further one with its segmenter from ``view_segmenters``."""
        segs = list(view_segmenters or [None] * len(obs.views))
        views = [ViewImage(v.image, s, v.coarse_masks) for v, s in zip(obs.views, segs, strict=True)]
        return run.generate(obs.image, obs.prompts, segmenter, coarse=obs.coarse, seed=seed, views=views)

    def write_generation(
        self, out_dir: Path, generation: Any, spec: TaskSpec, image: np.ndarray, prompts: list[str]
    ) -> dict[str, Path]:
        from langcompo.pipeline.outputs import write_generation

        return write_generation(out_dir, generation, spec, image, prompts)


class VolumeRepresentation:
    """Occupancy fields over xyz, learnt from the demonstrations' scans (tasks with a ``scan:`` spec)."""

    name = "volume"
    config_type = VolumePipelineConfig
    compares_with_baselines = False  # the baselines see images, not scans

    def config(self, config: AnyPipelineConfig | None) -> VolumePipelineConfig:
        """``config`` (default: VolumePipelineConfig's defaults); a 2-D config is a one-line error
        (rather than keeping some of its fields)."""
        if config is None:
            return VolumePipelineConfig()
        if not isinstance(config, VolumePipelineConfig):
            raise LangcompoError(f"a task scanned in 3-D trains with a VolumePipelineConfig, got a "
                                 f"{type(config).__name__}")
        return config

    def ground_truth_perception(self) -> dict[str, Any]:
        """Nothing: a scan's slots come from the simulator's labels already."""
        return {}

    def scan_capture(self, env: Any, spec: TaskSpec, ids: np.ndarray) -> Callable[[], Scan]:
        """Takes the env's 3-D scan when called (after the picture; slots by actor ``ids`` [N]), keeping
        its camera views for a segmenter."""
        from langcompo.sim.scan import capture_scan

        return lambda: capture_scan(env, spec.scan, ids, keep_views=True)

    def header(self, spec: TaskSpec) -> dict[str, Any]:
        from langcompo.sim.scan import grid_of

        origin, shape = grid_of(spec.scan)
        grid = {"origin": origin.tolist(), "voxel_size": spec.scan.voxel_size, "shape": list(shape)}
        return {"representation": "volume", "grid": grid}

    def training_inputs(
        self, dataset: Dataset, spec: TaskSpec, config: VolumePipelineConfig, metrics: dict
    ) -> TrainingInputs:
        from langcompo.sim.scan import grid_of

        inputs = volume_inputs(dataset)
        shape = grid_of(spec.scan)[1]
        if inputs.shape != tuple(shape):
            raise LangcompoError(
                f"the dataset's scans are {inputs.shape} voxels, the task's grid {tuple(shape)}: recollect it"
            )
        return TrainingInputs(dataset, inputs, dataset.scans)

    def initial_scores(self, dataset: Dataset, config: VolumePipelineConfig) -> np.ndarray | None:
        if config.gating_init != "proximity":
            return None
        from langcompo.motion import proximity_scores

        # [T, N]
        return proximity_scores(dataset.stack("tcp_pos"), dataset.stack("object_pos"), config.proximity_scale)

    def mixes(self, config: VolumePipelineConfig) -> int:
        return config.mix_demos

    def write_scene_figure(
        self, path: Path, scene: SceneModel, latents: Latents, prepared: TrainingInputs, spec: TaskSpec
    ) -> None:
        """Meshes of up to three demonstrations' scans beside their reconstructions."""
        from langcompo.pipeline.outputs import write_scan_figure
        from langcompo.scene.volume import render_volume

        rows = []
        for k in range(min(3, len(prepared.dataset))):
            recon, _ = render_volume(scene, latents.z[k, 0], prepared.inputs.shape)
            rows.append((f"demo {k}", prepared.shown[k], recon))
        write_scan_figure(path, rows, spec)

    def generate(self, run: Run, obs: Observation, segmenter: Segmenter | None, seed: int,
                 view_segmenters: list[Segmenter | None] | None = None) -> Generation:
        """From the observation's scan: its slot boxes the simulator's labels, or with ``segmenter`` its
        masks of the prompts in the scan cameras' images (:func:`segmented_scan`)."""
        scan = obs.scan()
        if segmenter is not None:
            scan = segmented_scan(scan, obs.prompts, segmenter, run.spec)
        return generate_from_scan(run, scan, seed)

    def write_generation(
        self, out_dir: Path, generation: Any, spec: TaskSpec, image: np.ndarray, prompts: list[str]
    ) -> dict[str, Path]:
        from langcompo.pipeline.outputs import write_volume_generation

        return write_volume_generation(out_dir, generation, spec)


IMAGE = ImageRepresentation()
VOLUME = VolumeRepresentation()


def representation_for(spec: TaskSpec) -> Representation:
    """A task with a ``scan:`` spec trains occupancy fields; every other task image fields."""
    return IMAGE if spec.scan is None else VOLUME


def representation_of(header: dict) -> Representation:
    """The representation a run folder's run.json records (absent: an image run)."""
    return VOLUME if header.get("representation") == "volume" else IMAGE


def task_config(spec: TaskSpec, overrides: dict[str, Any] | None = None,
                recipe: str | None = None) -> AnyPipelineConfig:
    """The config a task trains with: its representation's config class's defaults, then its recipe
    (``recipe``, else the spec's ``recipe:``; :mod:`langcompo.pipeline.recipes`), then ``overrides``
    (a partial, nested dict: a ``--config`` file, the CLI's options, a sweep's ``ours:``; fields it
    does not name keep the recipe's). A key the representation's config lacks (``perception`` for a
    3-D task) raises ValueError.

    What the motion model reads is named in either layer's ``inputs`` (:mod:`langcompo.pipeline.inputs`;
    the overrides' ``read`` and ``noise`` each replace the recipe's whole) and resolved here into the
    motion config's ``read_from``, ``read_to`` and ``noise_from`` on the slots of ``spec``."""
    base = with_recipe(representation_for(spec).config_type(), spec, recipe)
    recipe_inputs, _ = inputs_layer(recipe_of(spec, recipe).settings(), "inputs")
    given, rest = inputs_layer(overrides or {}, "inputs")
    return with_inputs(base, rest, MotionInputs.from_dict({**recipe_inputs, **given}), spec)


def pipeline_config(task: str, overrides: dict[str, Any] | None = None,
                    recipe: str | None = None) -> AnyPipelineConfig:
    """:func:`task_config` of the task named ``task`` (or the path of its spec)."""
    return task_config(load_task(task), overrides, recipe)


def generate_from_scan(run: Run, scan: Scan, seed: int = 0) -> VolumeResult:
    """Trajectory for a scanned scene (a :class:`~langcompo.sim.scan.Scan` on the task's grid).

    The scan's slot boxes, where it has them (a simulator scan, or a file's ``boxes``), order the
    search, and an anchored model's anchors are their centres: it needs them.
    """
    from langcompo.scene.volume import render_volume_result, search_volume_latents

    if not run.volume:
        raise LangcompoError(f"{run.folder} is a 2-D (image) model: generate from an image, not a scan")
    shape = tuple(run.header["grid"]["shape"])
    if tuple(scan.distance.shape) != shape:
        raise LangcompoError(f"the scan's grid is {tuple(scan.distance.shape)}, the model's {shape}")
    boxes = np.asarray(scan.slot_boxes)
    hint = scan.box_masks() if len(boxes) == len(run.spec.slots) and not np.isnan(boxes).any() else None
    if hint is None and run.scene.config.anchored:
        raise LangcompoError(f"{run.folder} is anchored at each object's 3-D box: the scan needs its "
                             f"{len(run.spec.slots)} slot boxes ('boxes' [N, 2, 3] in a scan .npz)")
    with torch_threads():
        t0 = time.perf_counter()
        occupancy = scan.occupancy()
        latents = search_volume_latents(run.scene, occupancy, run.corners, run.config.search,
                                        masks_hint=hint, seed=seed)
        t1 = time.perf_counter()
        trajectory = run.motion.generate(latents.latents[0])
        t2 = time.perf_counter()
        found = render_volume_result(run.scene, latents, occupancy.shape)
        t3 = time.perf_counter()
    n = len(run.spec.slots)
    return VolumeResult(trajectory, scan, found.reconstruction, found.masks, found.latents, found.errors,
                        {"search_s": t1 - t0, "generate_s": t2 - t1, "render_s": t3 - t2,
                         "per_object_s": (t1 - t0) / n})
