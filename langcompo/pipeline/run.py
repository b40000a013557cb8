"""A trained run folder and what it generates.

Run folder layout::

    run.json               {"kind": "langcompo-run", "version", "task", "spec_digest", "config", ...}
    scene/                 the scene model checkpoint (config.json, weights.safetensors, metrics.json)
    relabel.safetensors    corner_<i> [C_i, d_z] per slot, z [K, L, N, d_z], errors [K, L]
                           (an anchored scene model: z [K, L, N, d_z + 2], each z_i then its anchor a_i;
                           with mask features d_z + 2 + F, the anchor then the object's
                           extent and/or shape moments)
    motion/                the motion model checkpoint
    metrics.json           what training measured; figures/ PNGs
    task.yaml              only for a user's task spec (not one of tasks/): a copy, so the run loads anywhere

A 3-D run's run.json adds ``"representation": "volume"`` and the scan grid, and its ``config`` is a
:class:`~langcompo.pipeline.config.VolumePipelineConfig`; the representation
(:mod:`langcompo.pipeline.representation`) holds everything that differs between the two.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from safetensors.numpy import load_file, save_file

from langcompo.errors import CheckpointError, LangcompoError
from langcompo.io import atomic_path, read_json
from langcompo.motion import MotionModel
from langcompo.pipeline.config import AnyPipelineConfig, torch_threads
from langcompo.pipeline.perception import Observation, ViewImage, perceive, training_masks
from langcompo.pipeline.representation import Representation, generate_from_scan, representation_of
from langcompo.pipeline.results import Generation, Result, VolumeResult
from langcompo.scene import SceneModel
from langcompo.scene.data import mask_features
from langcompo.scene.search import SceneView, render_views, search_latents
from langcompo.segment.base import Segmenter
from langcompo.sim.spec import TASKS_DIR, TaskSpec, load_task, spec_file
from langcompo.types import Latents

if TYPE_CHECKING:
    from langcompo.sim.scan import Scan

RUN_KIND = "langcompo-run"
RUN_VERSION = 1


USER_SPEC = "task.yaml"  # a copy of a user's task spec (not one of tasks/), so the run loads anywhere


def keep_user_spec(spec: TaskSpec, folder: Path) -> None:
    """Copy ``spec``'s YAML into the run ``folder`` when it is a user's (a path, LANGCOMPO_TASKS_PATH)."""
    path = spec_file(spec.name)
    if path is not None and path.resolve().parent != TASKS_DIR.resolve():
        with atomic_path(folder / USER_SPEC) as tmp:
            tmp.write_text(path.read_text())


class Run:
    """A trained run folder: the scene model, corner sets, relabeled latents and motion model."""

    def __init__(
        self,
        folder: Path,
        header: dict,
        scene: SceneModel,
        corners: list[np.ndarray],
        latents: Latents,
        motion: MotionModel,
    ) -> None:
        self.folder = folder
        self.header = header
        self.representation: Representation = representation_of(header)
        self.config: AnyPipelineConfig = self.representation.config_type.from_dict(header["config"])
        self.spec = load_task(header["task"])
        self.scene = scene
        self.corners = corners
        self.latents = latents
        self.motion = motion

    @property
    def task(self) -> str:
        return self.header["task"]

    def with_search(self, overrides: dict) -> Run:
        """This run, generating with its latent search's settings updated by ``overrides`` (a partial
        :class:`~langcompo.scene.config.SearchConfig` dict; the folder is not written). Unknown keys and
        values out of range raise ``ValueError``."""
        self.config = replace(self.config, search=self.config.search.with_overrides(overrides))
        return self

    @property
    def volume(self) -> bool:
        """True for a 3-D (occupancy) run, generated from scans rather than images."""
        return self.representation.name == "volume"

    @classmethod
    def load(cls, folder: str | Path, task: str | None = None) -> Run:
        folder = Path(folder)
        if not (folder / "run.json").is_file():
            raise CheckpointError(f"no trained model at {folder} (run.json missing): train one with "
                                  f"`langcompo train`")
        header = read_json(folder / "run.json")
        if header.get("kind") != RUN_KIND or header.get("version") != RUN_VERSION:
            raise CheckpointError(f"{folder} is not a langcompo run of version {RUN_VERSION}")
        if task is not None and header["task"] != task:
            raise CheckpointError(f"{folder} is a model of task {header['task']}, not {task}")
        own = folder / USER_SPEC
        if own.is_file() and spec_file(header["task"]) is None:  # a user's task, its spec kept in the run
            load_task(str(own))
        spec = load_task(header["task"])
        if header.get("spec_digest") != spec.digest:
            raise CheckpointError(f"{folder} was trained on another version of the {spec.name} task spec")
        if not header.get("complete"):
            raise CheckpointError(
                f"{folder} is unfinished: rerun `langcompo train` with the same arguments to resume"
            )
        corners, latents = load_relabel(folder / "relabel.safetensors", len(spec.slots))
        scene, motion = SceneModel.load(folder / "scene"), MotionModel.load(folder / "motion")
        return cls(folder, header, scene, corners, latents, motion)

    def plan(self, obs: Observation, segmenter: Segmenter | None, seed: int = 0,
             view_segmenters: list[Segmenter | None] | None = None) -> Generation:
        """Trajectory for an observed scene: from its images (2-D runs) or its scan (3-D runs).

        ``view_segmenters``: the segmenter of each further view of ``obs`` (None: ``segmenter``)."""
        return self.representation.generate(self, obs, segmenter, seed, view_segmenters)

    def generate_scan(self, scan: Scan, seed: int = 0) -> VolumeResult:
        """Trajectory for a scanned scene (3-D runs); see :func:`generate_from_scan`."""
        return generate_from_scan(self, scan, seed)

    def check_views(self, count: int) -> None:
        """A one-line error unless ``count`` images are what the model sees of a scene: one per scene
        camera of its task (``camera``, then ``views``)."""
        if count != self.scene.num_views:
            raise LangcompoError(f"{self.folder} was trained on {self.scene.num_views} view(s) of each scene "
                                 f"(task {self.task}'s scene cameras); got {count} image(s)")

    def generate(
        self,
        image: np.ndarray,
        prompts: list[str] | None = None,
        segmenter: Segmenter | None = None,
        coarse: np.ndarray | None = None,
        seed: int = 0,
        views: list[ViewImage] | None = None,
    ) -> Result:
        """Trajectory for a new image (uint8 [H, W, 3] at the task camera's size) and prompts.

        A model of a task with several scene cameras takes the further views' images in ``views``
        (views 1 .. V-1, the task's ``views`` order); a wrong number of images is a one-line error.
        """
        if self.volume:
            raise LangcompoError(
                f"{self.folder} is a 3-D model of {self.task}: generate from a scan (generate_from_scan, "
                f"`generate --scan`)"
            )
        prompts = prompts or self.spec.prompts
        if len(prompts) != len(self.spec.slots):
            raise LangcompoError(
                f"task {self.task} has {len(self.spec.slots)} slots ({', '.join(self.spec.slot_names)}); "
                f"got {len(prompts)} prompts"
            )
        views = list(views or [])
        self.check_views(1 + len(views))
        if self.config.perception == "segmenter" and segmenter is None:
            from langcompo.segment import build_segmenter

            segmenter = build_segmenter(self.config.segmenter)
        every = [ViewImage(image, segmenter, coarse), *views]
        with torch_threads():
            t0 = time.perf_counter()
            perceived = [perceive(v.image, prompts, self.config.perception, v.segmenter or segmenter,
                                  v.coarse) for v in every]
            t1 = time.perf_counter()
            # an anchored model's anchors are box centres of coarse masks (and the perceived masks'
            # features), as in training
            anchored = self.scene.config.anchored
            scene_views = [SceneView(p.image, training_masks(p.masks) if anchored else p.masks,
                                     mask_features(p.masks, self.scene.config)) for p in perceived]
            latents = search_latents(self.scene, scene_views, self.corners, self.config.search, seed)
            t2 = time.perf_counter()
            trajectory = self.motion.generate(latents.latents[0])
            t3 = time.perf_counter()
            found = render_views(self.scene, latents, [v.image.shape[:2] for v in scene_views])
            t4 = time.perf_counter()
        timings = {"segment_s": t1 - t0, "search_s": t2 - t1, "generate_s": t3 - t2, "render_s": t4 - t3,
                   "per_object_s": (t2 - t1) / len(prompts)}
        return Result(trajectory, perceived[0], found.reconstruction, found.masks, found.latents,
                      found.errors, timings,
                      [(p, recon, masks) for p, (recon, masks) in zip(perceived[1:], found.views)])


def save_relabel(path: Path, corners: list[np.ndarray], latents: Latents) -> None:
    """relabel.safetensors: corner_<i> [C_i, d_z] per slot, z [K, L, N, d_z], errors [K, L]."""
    tensors = {f"corner_{i}": np.ascontiguousarray(c, np.float32) for i, c in enumerate(corners)}
    tensors["z"] = np.ascontiguousarray(latents.z, np.float32)
    tensors["errors"] = np.ascontiguousarray(latents.errors, np.float32)
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp))


def load_relabel(path: Path, n: int) -> tuple[list[np.ndarray], Latents]:
    """The corner sets of ``n`` slots and the relabeled latents of :func:`save_relabel`."""
    if not path.is_file():
        raise CheckpointError(f"missing {path}")
    t = load_file(str(path))
    if any(f"corner_{i}" not in t for i in range(n)):
        raise CheckpointError(f"{path} does not hold corner sets for {n} slots")
    return [t[f"corner_{i}"] for i in range(n)], Latents(t["z"], t["errors"])

