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
    from langcompo.segment.builder import BACKENDS

    if name not in BACKENDS:
        raise LangcompoError(f"unknown segmenter {name!r}; choose one of {', '.join(BACKENDS)}")
    return name


def train_config(task: str, data: Path, config: Path | None, perception: str, segmenter: str, seed: int):
    """The config ``langcompo train`` runs with, every input checked first: the task, the dataset
    file, the config file's JSON and keys, the perception and the segmenter name."""
    from langcompo.sim.spec import load_task

    load_task(task)
    if not data.is_file():
        from langcompo.sim.dataset import partial_path

        hint = " (collection unfinished: rerun collect to resume)" if partial_path(data).exists() else ""
        raise LangcompoError(f"no dataset at {data}{hint}")
    base = read_config_file(config) if config is not None else {}
    if perception not in PERCEPTIONS:
        raise LangcompoError(f"unknown --perception {perception!r}; choose one of {', '.join(PERCEPTIONS)}")
    segmenter_name(segmenter)
    if "segmenter" in base:
        segmenter_name(str(base["segmenter"]))
    return pipeline_config(
        task,
        {**base, "perception": perception, "segmenter": segmenter, "seed": seed},
        str(config) if config else "the options",
    )


def pipeline_config(task: str, overrides: dict[str, Any], source: str):
    """``langcompo.pipeline.pipeline_config``; a ValueError/TypeError (unknown, mistyped keys): one line."""
    from langcompo.pipeline import pipeline_config as build

    try:
        return build(task, overrides)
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
    from langcompo.sim.objects import load_instances

    existing_file(path, "instance file")
    return load_instances(path)


def dataset_instances(task: str, data: Path, override=None):
    """The instance set the dataset at ``data`` is used with: ``override`` (a loaded ``--instances``
    file), else the definitions the dataset carries, else the task's instance file; every instance
    id its demonstrations name must be in it (one line naming the first missing one)."""
    from langcompo.sim.dataset import dataset_instances as recorded
    from langcompo.sim.dataset import used_instance_ids
    from langcompo.sim.objects import load_instances
    from langcompo.sim.spec import load_task

    instances = override or recorded(data) or load_instances(load_task(task).instances_path())
    missing = [i for i in used_instance_ids(data) if i not in instances.instances]
    if missing:
        hint = "" if override else "; pass the instance file it was collected with as --instances FILE"
        raise LangcompoError(
            f"{data} names instance {missing[0]!r}, which {instances.source} does not define{hint}"
        )
    return instances
