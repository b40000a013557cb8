"""Training: ``train(task, dataset, out) -> Run``, one skeleton for 2-D and 3-D runs, resumable stage by
stage::

    Dataset --representation--> scene inputs --train_scene_model--> SceneModel
            --find_corner_sets/relabel--> Latents [K, L, N, d_z] --train_motion_model--> MotionModel

The :class:`~langcompo.pipeline.representation.Representation` of the task's spec supplies the
inputs (images or scans), the motion model's start and the scene figure. A motion model that reads
no latent number (the anchored recipes) needs none of the scene model: it trains on the masks'
anchors (:func:`anchor_latents`) on a second thread while the scene model trains on the first.
"""

from __future__ import annotations

import dataclasses
import json
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import torch

from langcompo.config import Config
from langcompo.data.dataset import Dataset, load_dataset
from langcompo.errors import LangcompoError
from langcompo.io import output_lock, read_json, write_json
from langcompo.motion import MotionModel, convex_mixes, train_motion_model, write_gating_figure
from langcompo.motion.modeling import read_starts
from langcompo.pipeline.config import AnyPipelineConfig, torch_threads
from langcompo.pipeline.representation import representation_for, task_config
from langcompo.pipeline.run import RUN_KIND, RUN_VERSION, Run, keep_user_spec, load_relabel, save_relabel
from langcompo.scene import (
    SceneModel,
    find_corner_sets,
    relabel,
    train_scene_model,
    trained_latents,
    training_anchors,
)
from langcompo.sim.spec import TaskSpec, load_task
from langcompo.types import Latents

# The run.json fields a resumed run must share with the one in its folder.
RUN_SETTINGS = ("task", "spec_digest", "config", "dataset", "demos", "representation")


def train(
    task: str,
    dataset: str | Path | Dataset,
    out: str | Path,
    config: AnyPipelineConfig | None = None,
    resume: bool = True,
) -> Run:
    """Train the whole pipeline on a dataset into the run folder ``out``; resumable stage by stage.

    ``dataset`` is an HDF5 path or an in-memory :class:`Dataset` (a subset or a perturbed copy, as
    the evaluation builds them); its ``meta['source']`` then names it in ``run.json``. ``config``
    must be the task's representation's (a 3-D task's a VolumePipelineConfig); none: the task's
    defaults (:func:`~langcompo.pipeline.representation.task_config`).
    """
    with torch_threads(training=True):
        return _train(load_task(task), dataset, Path(out), config, resume)


def _train(spec: TaskSpec, dataset: str | Path | Dataset, out: Path, config: AnyPipelineConfig | None,
           resume: bool) -> Run:
    representation = representation_for(spec)
    # no config: the task's own defaults (its spec's recipe)
    config = representation.config(config if config is not None else task_config(spec))
    for name, starts in (("motion.model.read_from", config.motion.model.read_from),
                         ("motion.model.read_to", config.motion.model.read_to),
                         ("motion.noise_from", config.motion.noise_from)):
        try:  # the motion model's own check, before any training, as a one-line error naming the task
            read_starts(starts, len(spec.slots), name)
        except ValueError as exc:
            raise LangcompoError(f"{exc} ({spec.name} has {len(spec.slots)} slots)") from None
    dataset, source = _resolve_dataset(dataset, spec)
    config = _with_views(config, dataset)
    header = _run_header(spec, config, dataset, source, **representation.header(spec))
    # one writer per run folder, from reading its run.json to the last file (langcompo.io.output_lock)
    with output_lock(out):
        finished = _open_run(out, header, resume)
        if finished is not None:
            return finished
        metrics: dict = read_json(out / "metrics.json") if (out / "metrics.json").is_file() else {}
        prepared = representation.training_inputs(dataset, spec, config, metrics)
        dataset = prepared.dataset
        scores, mixes = representation.initial_scores(dataset, config), representation.mixes(config)
        stop = threading.Event()
        with ThreadPoolExecutor(max_workers=1) as pool:
            # A motion model that reads no latent number reads the anchors alone, which the masks give:
            # it trains on a second core while the scene model does.
            beside = None if reads_latents(config, len(spec.slots)) else pool.submit(
                _motion_thread, anchor_latents(prepared.inputs, config), dataset, config, out, metrics,
                scores, mixes, stop)
            try:
                t = time.perf_counter()
                scene = train_scene_model(prepared.inputs, config.scene_model, config.scene_train,
                                          out / "scene", seed=config.seed, resume=resume)
                metrics.setdefault("scene_s", time.perf_counter() - t)
                latents = _corners_and_latents(scene, prepared.inputs, len(spec.slots), config, out, metrics)
            except BaseException:
                stop.set()  # the motion thread ends at its next step, saving nothing
                raise
            motion = beside.result() if beside is not None else _motion_stage(
                latents, dataset, config, out, metrics, scores, mixes)
        # Figures: the gating over time of the first demonstration's latents, and its reconstruction.
        figures = out / "figures"
        figures.mkdir(exist_ok=True)
        traj0 = motion.generate(latents.z[0, 0])
        write_gating_figure(figures / "gating.png", traj0, spec.slot_names, dataset.demos[0].phases)
        representation.write_scene_figure(figures / "scene.png", scene, latents, prepared, spec)
        write_json(out / "metrics.json", metrics)
        keep_user_spec(spec, out)
        header["complete"] = True
        write_json(out / "run.json", header)
        return Run.load(out)


def _corners_and_latents(scene: SceneModel, inputs: Any, slots: int, config: AnyPipelineConfig, out: Path,
                         metrics: dict) -> Latents:
    """The stage after the scene model, resumed from ``relabel.safetensors``: corner sets and the
    relabeled latents. ``inputs``: SceneInputs or VolumeInputs.

    A motion model that reads no latent number of any object (``read_from`` at d_z for every slot)
    gets each image's trained state as its candidates (:func:`trained_latents`) and relabeling's
    search is skipped: its candidates would give the same motion inputs. The corner sets, which the
    inference search needs, are found either way."""
    relabel_path = out / "relabel.safetensors"
    if relabel_path.is_file():
        return load_relabel(relabel_path, slots)[1]
    t = time.perf_counter()
    corners = find_corner_sets(scene, inputs, config.search, seed=config.seed)
    metrics["corners_s"] = time.perf_counter() - t
    if reads_latents(config, slots):
        latents = relabel(scene, inputs, corners, config.search, seed=config.seed)
    else:
        latents = trained_latents(scene, inputs, config.search, seed=config.seed)
        metrics["relabel"] = "trained states: the motion model reads no latent number"
    save_relabel(relabel_path, corners, latents)
    metrics["relabel_s"] = time.perf_counter() - t  # corner sets and relabeling together
    metrics["corners"] = [len(c) for c in corners]
    return latents


def anchor_latents(inputs: Any, config: AnyPipelineConfig) -> Latents:
    """Motion inputs for a model that reads no latent number: every image's anchors (the training
    masks' box centres and features, :func:`training_anchors`) after d_z zeros, L times, as
    :func:`trained_latents` shapes them. The motion model zeroes the numbers it does not read after
    normalising, so it trains on these exactly as on the trained states."""
    anchors = training_anchors(inputs, config.scene_model).numpy()  # [K, N, anchor_dim]
    k, n, _ = anchors.shape
    states = np.concatenate([np.zeros((k, n, config.scene_model.latent_dim), np.float32), anchors], axis=-1)
    candidates = config.search.for_relabel().max_candidates
    return Latents(z=np.repeat(states[:, None], candidates, axis=1).astype(np.float32),
                   errors=np.zeros((k, candidates), np.float32))


def _motion_stage(latents: Latents, dataset: Dataset, config: AnyPipelineConfig, out: Path, metrics: dict,
                  initial_scores: np.ndarray | None, mixes: int, stop: threading.Event | None = None
                  ) -> MotionModel:
    """The motion model (``motion/``, resumed from it), its relevance scores started at
    ``initial_scores`` [T, N] if given, trained with ``mixes`` convex mixes of the demonstrations added
    (:func:`convex_mixes`)."""
    if (out / "motion" / "config.json").is_file():
        return MotionModel.load(out / "motion")
    t = time.perf_counter()
    demos = (latents, dataset.stack("tcp_pos"), dataset.stack("tcp_quat"), dataset.stack("gripper"))
    if mixes:
        demos = convex_mixes(*demos, count=mixes, seed=config.seed)
    motion = train_motion_model(*demos, config.motion, out / "motion", seed=config.seed,
                                initial_scores=initial_scores, stop=stop)
    metrics["motion_s"] = time.perf_counter() - t
    return motion


def _motion_thread(*args: Any) -> MotionModel:
    """:func:`_motion_stage` on a thread of its own, running torch on one thread (OpenMP's setting is
    per thread)."""
    torch.set_num_threads(1)
    return _motion_stage(*args)


def reads_latents(config: AnyPipelineConfig, slots: int) -> bool:
    """Whether the motion model reads any number of some object's latent z_i (a ``read_from`` start
    below the scene model's d_z; the empty default reads whole states)."""
    d_z = config.scene_model.latent_dim
    return any(r < d_z for r in read_starts(config.motion.model.read_from, slots))


def _with_views(config: AnyPipelineConfig, dataset: Dataset) -> AnyPipelineConfig:
    """The config with the scene model seeing the dataset's scene cameras (``num_views``): a task's
    views come with its data, not with a training config."""
    if dataset.num_views == config.scene_model.num_views:
        return config
    if config.scene_model.coord_dim != 2:
        raise LangcompoError(f"a 3-D run learns from scans: its dataset must hold one view, not "
                             f"{dataset.num_views}")
    return dataclasses.replace(config, scene_model=dataclasses.replace(config.scene_model,
                                                                       num_views=dataset.num_views))


def _resolve_dataset(dataset: str | Path | Dataset, spec: TaskSpec) -> tuple[Dataset, str]:
    if not isinstance(dataset, Dataset):
        return load_dataset(dataset, task=spec.name, spec_digest=spec.digest), str(dataset)
    if dataset.task != spec.name or dataset.spec_digest != spec.digest:
        raise LangcompoError(
            f"the dataset holds demonstrations of {dataset.task} (another spec version?), not {spec.name}"
        )
    return dataset, str(dataset.meta.get("source", "in-memory"))


def _run_header(spec: TaskSpec, config: Config, dataset: Dataset, source: str, **extra: Any) -> dict:
    """run.json of a run being trained (``extra``: the representation's fields, e.g. the 3-D grid)."""
    return {"kind": RUN_KIND, "version": RUN_VERSION, "task": spec.name, "spec_digest": spec.digest,
            "config": config.to_dict(), "dataset": source, "demos": len(dataset),
            "slot_names": spec.slot_names,
            "prompts": spec.prompts, "image_size": list(dataset.demos[0].image.shape[:2]),
            "phases": dataset.demos[0].phases.tolist(), **extra, "complete": False}


def _open_run(out: Path, header: dict, resume: bool) -> Run | None:
    """Start or resume the run folder ``out``: the finished :class:`Run` if it holds one with the
    same settings, else None after writing ``header`` (training goes on, resuming stage by stage)."""
    if (out / "run.json").is_file():
        old = read_json(out / "run.json")
        # JSON turns tuples to lists
        same = all(old.get(k) == json.loads(json.dumps(header.get(k))) for k in RUN_SETTINGS)
        if not same or not resume:
            raise LangcompoError(f"{out} already holds a run with other settings; choose another --out or "
                                 f"delete it")
        if old.get("complete"):
            return Run.load(out)  # finished with the same settings: nothing to do
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "run.json", header)
    return None
