"""A sweep as a job manifest: tasks x methods x training sizes x seeds (x robustness variants).

Each :class:`Job` owns one idempotent output folder under ``<root>/jobs/``::

    jobs/<task>/<method>/<variant>/n<size>_s<seed>/
        job.json      the job and the sweep settings it depends on (a folder holding another job's
                      settings is an error, not silently overwritten)
        model/        the trained run folder (ours) or baseline checkpoint; resumable
        result.json   written last and atomically: MED and success per test segmenter

A job whose ``result.json`` exists is not run again, so an interrupted sweep resumes where it
stopped, and a sweep over more seeds reuses the jobs it shares with a smaller one. A sweep that
names other sweep folders in ``reuse`` adopts their finished jobs with the same settings (hard
links, no rerun): the data-efficiency and robustness sweeps share their 20- and 50-demonstration
jobs with Table I.
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from langcompo.config import Config, check
from langcompo.data.dataset import Dataset, load_dataset
from langcompo.errors import LangcompoError
from langcompo.evaluate import robustness
from langcompo.evaluate.data import grid_path, grid_size, heldout_path, load_subset, train_path
from langcompo.evaluate.methods import GRID, METHODS, OURS, method
from langcompo.evaluate.metrics import heldout_med, success_episodes
from langcompo.evaluate.policies import load_policies
from langcompo.io import read_json, write_json
from langcompo.pipeline.inputs import one_span_form
from langcompo.segment.instances import SELECTION_VERSION
from langcompo.sim.spec import load_task

if TYPE_CHECKING:
    from langcompo.pipeline.representation import Representation

EMBEDDED_MARKS = ("embedded_weights_sha256", "instance_selection")  # the keys of _embedded_marks()


@dataclass
class SweepConfig(Config):
    """What a sweep runs (``tasks/sweeps/*.yaml``) and how each job is measured.

    episodes: unseen-instance scenes executed per job, seeds ``episode_seed ...``; heldout: unseen
    demonstrations MED is measured on; segmenters: the test-time segmenters ours is evaluated with
    (baselines see raw RGB); variants: ``none`` plus robustness perturbations, run at
    ``robustness_size`` demonstrations; ours / baselines: config overrides (nested dicts) for
    ``PipelineConfig`` and per baseline method; dino_path: local DINOv2 weights (dino_film jobs are
    skipped without them); reuse: other sweep folders whose finished jobs with the same settings
    are adopted instead of rerun (a job measured with more test segmenters counts as the same).
    train_sizes and pool hold for every task, or map each task of the sweep to its own (the paper's
    Low / High sizes differ per task); read them through :meth:`sizes_for` and :meth:`pool_for`.
    grid_tasks: the tasks a grid method (NFMP) runs on, all of the sweep's when empty (a grid holds
    3^n demonstrations for n task parameters, so the paper runs NFMP on Wall Avoidance only).
    baseline_passes: the least passes over a baseline job's N training demonstrations: the job
    trains ``max(max_steps, ceil(baseline_passes N / batch))`` steps, its config's ``max_steps``
    where that is more (0: ``max_steps`` at every size). The baselines' ``max_steps`` are sized
    for 50 demonstrations, and at the paper's High sizes a fixed step count trains each
    demonstration fewer times the more there are (BENCHMARKS.md, Design evidence, "The baselines' training
    budget").
    """

    name: str = "sweep"  # the sweep's name: its folder is runs/sweeps/<name>
    tasks: tuple[str, ...] = ("ball_in_box",)  # tasks the sweep runs
    # Methods each task runs: ours, ours_no_gating, the baselines.
    methods: tuple[str, ...] = ("ours", "ours_no_gating", "cnn_film", "cnn_cnmp", "diffusion_policy")
    # Training set sizes, or {task: sizes}.
    train_sizes: tuple[int, ...] | dict[str, tuple[int, ...]] = (20, 50)
    seeds: tuple[int, ...] = (0, 1, 2)  # training seeds
    episodes: int = 20  # unseen-instance scenes executed per job
    episode_seed: int = 100  # scene seed of the first episode
    heldout: int = 10  # unseen demonstrations MED is measured on
    segmenters: tuple[str, ...] = ("oracle",)  # test-time segmenters ours is evaluated with
    variants: tuple[str, ...] = ("none",)  # "none" and robustness perturbations
    robustness_size: int = 20  # training demonstrations of the robustness variants
    incomplete_k: int = 5  # incomplete_masks: demonstrations with one mask cut in half
    warp_strength: float = 0.5  # temporal_warp: the warp strength, below 1
    distractors: int = 2  # distractors: extra objects in the test scenes
    dino_path: str = ""  # local DINOv2 weights (without them dino_film jobs are skipped)
    ours: dict = field(default_factory=dict)  # overrides (nested) of ours' PipelineConfig
    baselines: dict = field(default_factory=dict)  # {method: overrides} of the baselines' configs
    data_dir: str = "data"  # folder of the sweep's datasets
    pool: int | dict[str, int] = 50  # demonstrations in a task's training pool, or {task: count}
    reuse: tuple[str, ...] = ()  # sweep folders whose finished jobs with the same settings are adopted
    grid_tasks: tuple[str, ...] = ()  # tasks a grid method (nfmp) runs on (empty: all)
    baseline_passes: float = 0.0  # least passes over a baseline job's demonstrations (0: max_steps)

    def __post_init__(self) -> None:
        # A manifest's lists (YAML, JSON) become tuples, in a mapping too, so both forms compare and
        # serialise alike.
        if isinstance(self.train_sizes, dict):
            self.train_sizes = {t: _sizes(v) for t, v in self.train_sizes.items()}
        else:
            self.train_sizes = _sizes(self.train_sizes)
        super().__post_init__()

    def validate(self) -> None:
        check(len(self.tasks) > 0 and len(self.methods) > 0, "a sweep needs tasks and methods")
        bad = [m for m in self.methods if m not in METHODS]
        extra = sorted(set(self.grid_tasks) - set(self.tasks))
        check(not extra, f"grid_tasks {extra} are not among the sweep's tasks")
        check(not bad, f"unknown methods {bad}; known: {list(METHODS)}")
        bad = [v for v in self.variants if v not in robustness.VARIANTS]
        check(not bad, f"unknown variants {bad}; known: {list(robustness.VARIANTS)}")
        for name in ("train_sizes", "pool"):
            value = getattr(self, name)
            if isinstance(value, dict):
                extra, lacking = sorted(set(value) - set(self.tasks)), sorted(set(self.tasks) - set(value))
                check(not extra, f"{name} names tasks {extra} the sweep does not run ({list(self.tasks)})")
                check(not lacking, f"{name} names no value for the sweep's tasks {lacking}")
        pools = self.pool.values() if isinstance(self.pool, dict) else [self.pool]
        check(all(isinstance(p, int) for p in pools), "pool must be an integer or a mapping {task: integer}")
        check(
            all(n >= 1 for t in self.tasks for n in self.sizes_for(t)) and self.robustness_size >= 1,
            "training sizes must be >= 1",
        )
        check(self.episodes >= 0 and self.heldout >= 1, "episodes must be >= 0 and heldout >= 1")
        check(
            all(s in ("oracle", "embedded", "grounded-sam") for s in self.segmenters) and self.segmenters,
            "segmenters: oracle, embedded, grounded-sam",
        )
        check(0 <= self.warp_strength < 1, "warp_strength must be in [0, 1)")
        check(self.baseline_passes >= 0, f"baseline_passes must be >= 0, got {self.baseline_passes}")
        robust = self.robustness_size if set(self.variants) - {"none"} else 0
        per_task = isinstance(self.pool, dict) or isinstance(self.train_sizes, dict)
        for task in self.tasks:
            largest, pool = max([*self.sizes_for(task), robust]), self.pool_for(task)
            where = f" of {task}" if per_task else ""
            check(pool >= largest, f"pool{where} ({pool}) must hold the largest training size ({largest})")

    def sizes_for(self, task: str) -> tuple[int, ...]:
        """The training sizes the sweep runs ``task`` at."""
        return self.train_sizes[task] if isinstance(self.train_sizes, dict) else self.train_sizes

    def runs_pool(self) -> bool:
        """Whether any listed method trains on the tasks' corners-first training pools."""
        return any(m not in GRID for m in self.methods)

    def runs_grid(self, task: str) -> bool:
        """Whether a grid method (NFMP) has jobs on ``task``: one is listed and ``task`` is among
        ``grid_tasks`` (all of the sweep's tasks when that is empty)."""
        return any(m in GRID for m in self.methods) and task in (self.grid_tasks or self.tasks)

    def pool_for(self, task: str) -> int:
        """Demonstrations in ``task``'s training pool (shared by sweeps with the same pool); every
        training set of the task is a prefix of it."""
        return self.pool[task] if isinstance(self.pool, dict) else self.pool

    @classmethod
    def load(cls, path: str | Path) -> SweepConfig:
        import yaml

        path = Path(path)
        if not path.is_file():
            raise LangcompoError(f"no sweep manifest at {path}")
        try:
            return cls.from_dict(yaml.safe_load(path.read_text()) or {})
        except (ValueError, TypeError) as exc:
            raise LangcompoError(f"{path}: {exc}") from exc


def _sizes(value) -> tuple[int, ...]:
    """A manifest's training sizes as a tuple; a bare number or string is a ``ValueError``."""
    if not isinstance(value, list | tuple) or not all(isinstance(n, int) for n in value):
        raise ValueError(f"train_sizes must be a list of integers or a mapping {{task: list}}, not {value!r}")
    return tuple(value)


@dataclass(frozen=True)
class Job:
    task: str
    method: str
    train_size: int
    seed: int
    variant: str = "none"

    @property
    def key(self) -> str:
        return f"{self.task}/{self.method}/{self.variant}/n{self.train_size}_s{self.seed}"


def manifest(config: SweepConfig) -> list[Job]:
    """Every job of the sweep; ``ours`` comes before ``ours_no_gating`` so the latter reuses its scene
    model. A grid method (NFMP (Grid)) has one job per task and seed, at the grid's size, and no
    robustness variants: ``train_sizes`` are sizes of the training pool, which it does not use.
    A task scanned in 3-D runs ours alone: the baselines see images, and would not see what ours does."""
    from langcompo.pipeline import representation_for

    methods = [m for m in config.methods if m != "dino_film" or config.dino_path]
    pooled = [m for m in methods if m not in GRID]
    jobs = []
    for task in config.tasks:
        if not representation_for(load_task(task)).compares_with_baselines and (
                others := [m for m in methods if m not in OURS]):
            raise LangcompoError(f"{task} is scanned in 3-D and only ours reads scans: sweep {others} on "
                                 "its image task")
        for seed in config.seeds:
            for size in config.sizes_for(task):
                jobs += [Job(task, m, size, seed) for m in pooled]
            if config.runs_grid(task):
                jobs += [Job(task, m, grid_size(task), seed) for m in methods if m in GRID]
            for variant in config.variants:
                if variant != "none":
                    jobs += [Job(task, m, config.robustness_size, seed, variant) for m in pooled]
    return sorted(
        jobs,
        key=lambda j: (
            j.task, j.seed, robustness.VARIANTS.index(j.variant), j.train_size, METHODS.index(j.method)
        ),
    )


def waves(jobs: list[Job]) -> list[list[Job]]:
    """Jobs in two waves: the second (``ours_no_gating``, distractor tests) reuses the first's models."""
    first = [j for j in jobs if j.method != "ours_no_gating" and j.variant != "distractors"]
    return [w for w in (first, [j for j in jobs if j not in first]) if w]


def _job_settings(job: Job, config: SweepConfig) -> dict:
    """What a job's result depends on: the job and the sweep fields it reads."""
    keys = (
        "episodes", "episode_seed", "heldout", "segmenters", "ours", "data_dir", "pool", "incomplete_k",
        "warp_strength", "distractors",
    )
    # "pool" is the job's task's pool, an integer in either manifest form, so a job of a per-task
    # manifest and the same job of a manifest mapping tasks to pools have the same settings.
    settings = {"job": asdict(job), **{k: config.pool_for(job.task) if k == "pool" else getattr(
        config, k) for k in keys}}
    settings["baseline"] = config.baselines.get(job.method, {})
    if job.method == "dino_film":
        settings["dino_path"] = config.dino_path
    settings["resolved_config"] = _method_config(job, config).to_dict()  # a changed default is a changed job
    return settings


def _ours_overrides(job: Job, config: SweepConfig, representation: Representation) -> dict:
    """The sweep's ``ours`` overrides with the job's seed; training perceives with the simulator's
    ground truth (an image run's oracle segmenter; a 3-D run's scans are labelled already)."""
    overrides = {**config.ours, "seed": job.seed, **representation.ground_truth_perception()}
    if job.method == "ours_no_gating":
        motion = dict(overrides.get("motion", {}))
        motion["model"] = {**motion.get("model", {}), "gating": False}
        overrides["motion"] = motion
    return overrides


def _method_config(job: Job, config: SweepConfig):
    """The full config the job trains with: PipelineConfig for ours (VolumePipelineConfig on a task
    scanned in 3-D; with the task spec's recipe), the baseline's config otherwise; the
    sweep's overrides on top of its defaults (nested fields it does not name keep them, e.g. the
    FiLM baselines' ungated motion head)."""
    from langcompo.evaluate.baselines.registry import config_class
    from langcompo.pipeline import representation_for, task_config

    if job.method in OURS:  # the method's or task spec's recipe, then the sweep's overrides
        spec, recipe = load_task(job.task), method(job.method).recipe
        return task_config(spec, _ours_overrides(job, config, representation_for(spec)), recipe)
    overrides = dict(config.baselines.get(job.method, {}))
    if job.method == "dino_film":
        overrides["dino_path"] = config.dino_path
    method_config = config_class(job.method)().with_overrides(overrides)
    # at least baseline_passes passes over the training set; a job below that keeps its config
    # as it is, so its settings (and its finished result) stay those of a sweep without the field
    steps = math.ceil(config.baseline_passes * job.train_size / min(method_config.batch_size, job.train_size))
    if steps > method_config.max_steps:
        return method_config.with_overrides({"max_steps": steps})
    return method_config


def training_pool(job: Job, config: SweepConfig) -> Path:
    """The dataset whose first ``train_size`` demonstrations a job trains on: the task's grid for a
    grid method, its corners-first training pool otherwise."""
    if job.method in GRID:
        return grid_path(job.task, Path(config.data_dir))
    return train_path(job.task, config.pool_for(job.task), Path(config.data_dir))


def _training_data(job: Job, config: SweepConfig) -> Dataset:
    data = load_subset(training_pool(job, config), job.task, job.train_size)
    if job.variant == "incomplete_masks":
        return robustness.incomplete_masks(data, config.incomplete_k, seed=job.seed)
    if job.variant == "temporal_warp":
        return robustness.temporal_warp(data, config.warp_strength, seed=job.seed)
    return data


def _train_ours(job: Job, config: SweepConfig, data: Dataset, model_dir: Path, root: Path) -> None:
    from langcompo.pipeline import train

    if job.method == "ours_no_gating":
        # Same data and scene settings as the ``ours`` job: reuse its scene model and relabeling.
        variant = "none" if job.variant == "distractors" else job.variant
        sibling = root / "jobs" / Job(job.task, "ours", job.train_size, job.seed, variant).key / "model"
        if (sibling / "relabel.safetensors").is_file() and not (model_dir / "scene").exists():
            model_dir.mkdir(parents=True, exist_ok=True)
            shutil.copytree(sibling / "scene", model_dir / "scene")
            shutil.copy2(sibling / "relabel.safetensors", model_dir / "relabel.safetensors")
    train(job.task, data, model_dir, _method_config(job, config))


def _train_baseline(job: Job, config: SweepConfig, data: Dataset, model_dir: Path) -> None:
    from langcompo.evaluate.baselines import train_baseline
    from langcompo.evaluate.baselines.base import tiled_views
    from langcompo.pipeline import observable_demos

    if (model_dir / "config.json").is_file():
        return  # trained before (checkpoints are written atomically)
    data, _ = observable_demos(data)  # as ours: an image that misses a slot object teaches nothing
    # every scene camera's image, as ours sees them (one view: the image itself)
    images = np.stack([tiled_views([d.view(v).image for v in range(d.num_views)]) for d in data.demos])
    train_baseline(
        job.method, images, data.stack("tcp_pos"), data.stack("tcp_quat"), data.stack("gripper"),
        _method_config(job, config), out_dir=model_dir, seed=job.seed,
    )


# The sweep file's override dicts as written: what they change is in ``resolved_config``, so
# spelling out a value equal to the default (e.g. pinning an older default) is the same job.
_RAW_OVERRIDES = ("ours", "baseline")


def _same_job(stored: dict, wanted: dict) -> bool:
    """Whether a job folder's ``job.json`` holds the job of ``wanted`` (JSON form)."""
    stored, wanted = ({k: one_span_form(v) if k == "resolved_config" else v for k, v in s.items()
                       if k not in _RAW_OVERRIDES} for s in (stored, wanted))
    return stored == wanted


def _same_settings(finished: dict, wanted: dict) -> bool:
    """Whether a finished job's settings give ``wanted``'s result: the same job, except that it
    may have been measured with more test segmenters than asked for."""
    rest = lambda s: {k: v for k, v in s.items() if k != "segmenters"}  # noqa: E731
    return _same_job(rest(finished), rest(wanted)) and set(wanted["segmenters"]) <= set(
        finished["segmenters"]
    )


def _adopt(job: Job, config: SweepConfig, folder: Path, settings: dict) -> bool:
    """Hard-link a finished job with the same settings from one of ``config.reuse`` into ``folder``.

    The adopted ``job.json`` and ``result.json`` are rewritten (atomically, which replaces the links
    and leaves the source untouched) to this sweep's settings and test segmenters.
    """
    import os

    wanted = read_json_roundtrip(settings)
    for source in config.reuse:
        other = Path(source) / "jobs" / job.key
        if not ((other / "result.json").is_file() and (other / "job.json").is_file()):
            continue
        if not _same_settings(read_json(other / "job.json"), wanted):
            continue
        if folder.exists():
            shutil.rmtree(folder)  # an unfinished attempt of this job
        try:
            shutil.copytree(other, folder, copy_function=os.link)
        except OSError:  # another file system: copy instead
            shutil.rmtree(folder, ignore_errors=True)
            shutil.copytree(other, folder)
        result = read_json(other / "result.json")
        for key in ("med_cm", "success"):
            result[key] = {s: v for s, v in result[key].items() if s in config.segmenters or s == "rgb"}
        if "embedded" not in config.segmenters:
            result = {k: v for k, v in result.items() if k not in EMBEDDED_MARKS}
        result["adopted_from"] = str(other)
        write_json(folder / "job.json", settings)
        write_json(folder / "result.json", result)
        return True
    return False


def finished_result(job: Job, config: SweepConfig, root: str | Path) -> dict | None:
    """The job's earlier (or adopted) result in ``root``, or None when it has to run.

    A finished job of ours measured with embedded segmenter weights other than the shipped ones
    is measured again for that segmenter only (:func:`_remeasure_embedded`). A folder holding
    another job's settings is a :class:`LangcompoError`.
    """
    root = Path(root)
    folder = root / "jobs" / job.key
    settings = _job_settings(job, config)
    if not (folder / "result.json").is_file() and _adopt(job, config, folder, settings):
        return _remeasure_embedded(job, config, root, read_json(folder / "result.json"))
    if (folder / "job.json").is_file():
        if not _same_job(read_json(folder / "job.json"), read_json_roundtrip(settings)):
            raise LangcompoError(
                f"{folder} holds a job with other settings; use another sweep name or delete it"
            )
        if (folder / "result.json").is_file():
            return _remeasure_embedded(job, config, root, read_json(folder / "result.json"))
    return None


def run_job(job: Job, config: SweepConfig, root: str | Path) -> dict:
    """Train and measure one job in its folder, or return its earlier (or adopted) result
    (:func:`finished_result`)."""
    earlier = finished_result(job, config, root)
    if earlier is not None:
        return earlier
    root = Path(root)
    folder = root / "jobs" / job.key
    settings = _job_settings(job, config)
    folder.mkdir(parents=True, exist_ok=True)
    write_json(folder / "job.json", settings)
    t0 = time.perf_counter()
    data = _training_data(job, config)
    model_dir = _model_dir(job, root)
    if job.method in OURS:
        _train_ours(job, config, data, model_dir, root)
    else:
        _train_baseline(job, config, data, model_dir)
    result: dict = {"job": asdict(job), "train_s": time.perf_counter() - t0, "med_cm": {}, "success": {}}
    if job.method in OURS and "embedded" in config.segmenters:
        result.update(_embedded_marks())
    _measure(job, config, model_dir, config.segmenters, result)
    result["seconds"] = time.perf_counter() - t0
    write_json(folder / "result.json", result)
    return result


def attempt(job: Job, config: SweepConfig, root: str | Path) -> dict:
    """:func:`run_job`, with an exception of the job turned into a failure record
    ``{"job", "error", "traceback", "seconds"}`` so that a sweep records it and goes on."""
    import traceback

    t0 = time.perf_counter()
    try:
        return run_job(job, config, root)
    except Exception as exc:  # noqa: BLE001 - any error of one job is that job's failure
        return failure(job, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0, traceback.format_exc())


def failure(job: Job, error: str, seconds: float, trace: str = "") -> dict:
    """The record of a job that failed after ``seconds`` (``failed.json`` in its folder)."""
    return {"job": asdict(job), "error": error, "seconds": seconds, "traceback": trace}


def _model_dir(job: Job, root: Path) -> Path:
    """Where the job's model lives: its own folder, or (distractor test) the plain job's."""
    if job.variant == "distractors":  # trained as without them: share the plain job's model
        return root / "jobs" / Job(job.task, job.method, job.train_size, job.seed).key / "model"
    return root / "jobs" / job.key / "model"


def _measure(job: Job, config: SweepConfig, model_dir: Path, segmenters, result: dict) -> None:
    """Held-out MED and success on unseen scenes for each test segmenter, into ``result``."""
    spec = load_task(job.task)
    heldout = load_dataset(heldout_path(job.task, config.heldout, Path(config.data_dir)), task=job.task)
    test_spec = (
        robustness.with_distractors(spec, config.distractors) if job.variant == "distractors" else spec
    )
    seeds = list(range(config.episode_seed, config.episode_seed + config.episodes))
    for segmenter, policy in load_policies(job.method, model_dir, segmenters).items():
        if job.variant != "distractors":  # the held-out demonstrations hold no distractors: MED as without
            result["med_cm"][segmenter] = heldout_med(policy, spec, heldout, seed=job.seed)
        if seeds:
            result["success"][segmenter] = success_episodes(policy, test_spec, seeds, "unseen")


def _remeasure_embedded(job: Job, config: SweepConfig, root: Path, result: dict) -> dict:
    """``result``, its embedded-segmenter numbers measured again if measured with other weights or
    another rule of instance selection (:func:`_embedded_marks`): the model is the same, its perception
    is not. The earlier numbers are kept under ``embedded_before``."""
    if job.method not in OURS or "embedded" not in config.segmenters:
        return result
    marks = _embedded_marks()
    if {key: result.get(key) for key in marks} == marks:
        return result
    t0 = time.perf_counter()
    before = {**{key: result.get(key) for key in marks}, "med_cm": result["med_cm"].pop("embedded", None),
              "success": result["success"].pop("embedded", None)}
    result.setdefault("embedded_before", []).append(before)
    _measure(job, config, _model_dir(job, root), ["embedded"], result)
    result.update(marks, embedded_remeasure_s=time.perf_counter() - t0)
    write_json(root / "jobs" / job.key / "result.json", result)
    return result


def _embedded_marks() -> dict:
    """What embedded numbers depend on besides the model: the weights' SHA256, the selection rule version."""
    from langcompo.segment.builder import DEFAULT_EMBEDDED_WEIGHTS
    from langcompo.segment.text_encoder import file_sha256

    return dict(zip(EMBEDDED_MARKS, (file_sha256(DEFAULT_EMBEDDED_WEIGHTS / "weights.safetensors"),
                                     SELECTION_VERSION), strict=True))


def read_json_roundtrip(data: dict) -> dict:
    """``data`` as it reads back from JSON (tuples become lists), for comparing with a file."""
    import json

    return json.loads(json.dumps(data))
