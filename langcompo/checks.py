"""Checks of command-line input that run before a command writes anything.

Each raises a one-line :class:`~langcompo.errors.LangcompoError` naming the file or option and the
problem, so a corrected command is never refused because a first, failed one left files behind.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from langcompo.errors import LangcompoError

SPLITS = ("train", "unseen")
PERCEPTIONS = ("segmenter", "rgb")


def existing_file(path: Path, what: str) -> Path:
    """``path`` if it is a file; else the error "<what> <path> not found"."""
    if not path.is_file():
        raise LangcompoError(f"{what} {path} not found" + (" (it is a folder)" if path.is_dir() else ""))
    return path


def read_config_file(path: Path) -> dict[str, Any]:
    """A ``--config`` file: a JSON object, possibly partial; malformed JSON is one line with its position."""
    existing_file(path, "config file")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise LangcompoError(
            f"config file {path} is not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise LangcompoError(f"cannot read config file {path}: {exc}") from None
    if not isinstance(data, dict):
        raise LangcompoError(
            f"config file {path} must hold a JSON object of PipelineConfig fields, not {type(data).__name__}"
        )
    return data


def segmenter_name(name: str) -> str:
    """A backend name, or the folder of an embedded segmenter's weights (one line otherwise)."""
    from langcompo.segment.builder import check_backend

    return check_backend(name)


def train_config(task: str, data: Path, config: Path | None, perception: str | None, segmenter: str | None,
                 seed: int, recipe: str | None = None):
    """The config ``langcompo train`` runs with, every input checked first: the task, the dataset
    file, the config file's JSON and keys, the recipe, the perception and the segmenter name. ``perception``
    and ``segmenter`` (None: not given) override the config file's; a task scanned in 3-D, which
    segments no images, refuses either in one line (its config's own check)."""
    task_spec(task)
    if not data.is_file():
        from langcompo.data.dataset import partial_path

        hint = " (collection unfinished: rerun collect to resume)" if partial_path(data).exists() else ""
        raise LangcompoError(f"no dataset at {data}{hint}")
    base = read_config_file(config) if config is not None else {}
    options = {k: v for k, v in (("perception", perception), ("segmenter", segmenter)) if v is not None}
    if perception is not None and perception not in PERCEPTIONS:
        raise LangcompoError(f"unknown --perception {perception!r}; choose one of {', '.join(PERCEPTIONS)}")
    built = pipeline_config(task, {**base, **options, "seed": seed}, str(config) if config else "the options",
                            recipe)
    if built.perception == "segmenter":  # the backend that segments the demonstration images exists
        segmenter_name(built.segmenter)
    return built


def pipeline_config(task: str, overrides: dict[str, Any], source: str, recipe: str | None = None):
    """``langcompo.pipeline.pipeline_config``; a ValueError/TypeError (unknown, mistyped keys): one line."""
    from langcompo.pipeline import pipeline_config as build

    try:
        return build(task, overrides, recipe)
    except (ValueError, TypeError) as exc:
        raise LangcompoError(f"config from {source}: {' '.join(str(exc).split())}") from None


def execute_options(episodes: int, split: str) -> None:
    """``langcompo execute``: at least one episode, a known split."""
    if episodes < 1:
        raise LangcompoError(f"--episodes must be at least 1, got {episodes}")
    if split not in SPLITS:
        raise LangcompoError(f"unknown --split {split!r}; choose one of {', '.join(SPLITS)}")


def instances_file(path: Path | None):
    """A user's ``--instances`` YAML loaded (so checked) up front: one line naming file and problem."""
    if path is None:
        return None
    from langcompo.errors import TaskError
    from langcompo.sim.objects import load_instances

    text_file(path, "instance file")
    try:
        return load_instances(path)
    except MALFORMED as exc:
        raise TaskError(f"instance file {path}: {type(exc).__name__}: {' '.join(str(exc).split())}") from None


def dataset_instances(task: str, data: Path, override=None):
    """The instance set the dataset at ``data`` is used with (``data.dataset.checked_instances``):
    ``override``, else the dataset's own record, else the task's instance file."""
    from langcompo.data.dataset import checked_instances
    from langcompo.sim.objects import load_instances
    from langcompo.sim.spec import load_task

    return checked_instances(data, load_instances(load_task(task).instances_path()), override)


# What a hostile but parseable user file (a task spec, a trial script, a sweep manifest, a run folder's
# JSON) makes the loaders raise when a value has the wrong type or shape; at the command line that is
# the file's fault, so one line naming it.
MALFORMED = (AttributeError, IndexError, KeyError, TypeError, ValueError, RecursionError)


def text_file(path: Path, what: str) -> str:
    """The text of the user file ``path`` (a spec, a script, a manifest): a missing or unreadable file
    or one that is not UTF-8 text is one line naming it."""
    existing_file(path, what)
    try:
        return path.read_text()
    except UnicodeDecodeError as exc:
        raise LangcompoError(f"{what} {path} is not UTF-8 text (byte {exc.start}): is it the right file?"
                             ) from None
    except OSError as exc:
        raise LangcompoError(f"cannot read {what} {path}: {exc.strerror or exc}") from None


def yaml_file(path: Path, what: str) -> Any:
    """The YAML document of the user file ``path``: malformed YAML is one line with its position."""
    import yaml

    text = text_file(path, what)
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise LangcompoError(f"{what} {path} is not valid YAML: {' '.join(str(exc).split())}") from None


def task_spec(task: str):
    """``load_task(task)`` with a user's spec file checked as text first, and a spec whose values have
    the wrong type or shape (which the spec loader does not all catch) as one line naming it."""
    from langcompo.errors import TaskError
    from langcompo.sim.spec import load_task, spec_file

    by_path = task.endswith((".yaml", ".yml")) or "/" in task
    path = Path(task) if by_path else spec_file(task)
    if path is not None and path.is_file():
        try:
            text_file(path, "task spec")
        except LangcompoError as exc:
            raise TaskError(str(exc)) from None
    try:
        return load_task(task)
    except MALFORMED as exc:
        raise TaskError(f"invalid task spec {path or task}: {type(exc).__name__}: {exc}") from None


def task_specs_in(folder: Path) -> None:
    """``langcompo tasks --dir``: every spec file of ``folder`` loads (:func:`task_spec`)."""
    from langcompo.sim.spec import available_tasks

    for name in available_tasks(folder):
        path = folder / f"{name}.yaml"
        task_spec(str(path) if path.is_file() else name)


def sweep_manifest(path: Path):
    """A sweep manifest loaded as :class:`~langcompo.evaluate.jobs.SweepConfig`: not UTF-8, not YAML,
    not a mapping, or values of the wrong type are one line naming the file."""
    from langcompo.evaluate.jobs import SweepConfig

    if not path.is_file():
        return SweepConfig.load(path)  # its own "no sweep manifest at" error
    data = yaml_file(path, "sweep manifest")
    if data is not None and not isinstance(data, dict):
        raise LangcompoError(f"sweep manifest {path} must hold a mapping of SweepConfig fields, "
                             f"not {type(data).__name__}")
    try:
        return SweepConfig.load(path)
    except MALFORMED as exc:
        raise LangcompoError(f"{path}: {type(exc).__name__}: {' '.join(str(exc).split())}") from None


def trial_script(script: str, instances: Path | None) -> None:
    """``langcompo trial SCRIPT``: a script file is UTF-8 YAML whose values the trial loader takes
    (checked here, as one line naming it, before the trial loads a run or builds a scene)."""
    from langcompo.trial.prompts import find_trial_script

    path = Path(script)
    if not path.is_file():
        return  # a task name, or a missing file: the trial command's own one-line errors
    yaml_file(path, "trial script")
    loaded = instances_file(instances)
    try:
        find_trial_script(script, loaded)
    except MALFORMED as exc:
        raise LangcompoError(f"trial script {path}: {type(exc).__name__}: {' '.join(str(exc).split())}"
                             ) from None


def run_folder(folder: Path, task: str | None = None):
    """``Run.load(folder)``, a corrupted file of the run folder as one line: safetensors files that do
    not open name the file; values of the wrong type or shape in its JSON or tensors name the folder."""
    from langcompo.errors import CheckpointError
    from langcompo.pipeline import Run

    for name in ("relabel.safetensors", "scene/weights.safetensors", "motion/weights.safetensors"):
        safetensors_file(folder / name)
    try:
        return Run.load(folder, task)
    except LangcompoError:
        raise
    except (*MALFORMED, RuntimeError, OSError) as exc:
        raise CheckpointError(f"{folder} is not a loadable run (a file in it is corrupted or of another "
                              f"layout): {type(exc).__name__}: {' '.join(str(exc).split())}") from None


def search_settings(run, path: Path | None):
    """``run`` generating with the ``--search`` file's latent-search settings (a JSON object of
    SearchConfig fields, e.g. ``{"window_margin": null}``); unknown keys or bad values: one line."""
    if path is None:
        return run
    data = read_config_file(path)
    try:
        return run.with_search(data)
    except (ValueError, TypeError) as exc:
        raise LangcompoError(f"--search {path}: {' '.join(str(exc).split())}") from None


def safetensors_file(path: Path) -> None:
    """A safetensors file that exists must open and list its tensors (a truncated or foreign file does
    not); else one line naming it."""
    from langcompo.errors import CheckpointError

    if not path.is_file():
        return  # the loaders' own "missing" errors
    from safetensors import safe_open

    try:
        with safe_open(str(path), framework="np") as f:
            for key in f.keys():
                f.get_slice(key).get_dtype()
    except Exception as exc:  # noqa: BLE001 - safetensors raises several types for corrupt files
        raise CheckpointError(f"corrupted {path}: {' '.join(str(exc).split())}") from None


def maniskill_file(trajectory: Path) -> Path:
    """``import maniskill``'s input, checked before the env is built or the dataset opened: the
    ``.json`` beside it is UTF-8 ManiSkill metadata, and the ``.h5`` opens and holds, for each episode
    the metadata lists, a ``traj_<id>`` group with ``actions`` and ``env_states``."""
    import h5py

    from langcompo.errors import DatasetError
    from langcompo.importers.maniskill import read_metadata

    existing_file(trajectory, "ManiSkill trajectory file")
    meta = trajectory.with_suffix(".json")
    if meta.is_file():
        text_file(meta, "ManiSkill metadata")
    source = read_metadata(trajectory)
    try:
        with h5py.File(trajectory, "r") as h5:
            for episode in source.episodes:
                name = f"traj_{episode['episode_id']}" if isinstance(episode, dict) else None
                if name is None or not isinstance(h5.get(name), h5py.Group):
                    raise DatasetError(f"{trajectory} has no group {name or '(an episode without an id)'} "
                                       f"that its metadata {meta.name} lists")
                if not all(isinstance(h5[name].get(k), h5py.Dataset if k == "actions" else h5py.Group)
                           for k in ("actions", "env_states")):
                    raise DatasetError(f"{trajectory}: {name} lacks the actions or env_states ManiSkill "
                                       "records")
    except (OSError, KeyError, TypeError, ValueError) as exc:
        raise DatasetError(f"{trajectory} is not a readable ManiSkill trajectory file: "
                           f"{' '.join(str(exc).split())}") from None
    return trajectory
