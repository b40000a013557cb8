"""Where the toolkit's own files are: task specs, instance files, prompts, the shipped model and
example, the shipped segmenter weights.

In a checkout, ``tasks/`` and ``prompts/`` sit at the repository's top level next to the package;
an installed wheel carries them as package data inside the package (``langcompo/tasks``,
``langcompo/prompts``: ``pyproject.toml`` maps them with setuptools' ``package-dir``). Both are found
with :func:`importlib.resources.files`, the installed copy first. Wheels install unzipped, so each
answer is a plain :class:`~pathlib.Path`.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from langcompo.errors import LangcompoError

# The shipped ball_in_box model and the example scene it is demonstrated on (``make demo``).
SHIPPED_TASK = "ball_in_box"


def _data_dir(name: str) -> Path:
    """``langcompo/<name>`` of an installed wheel, else ``<name>/`` of the checkout the package is in."""
    package = Path(str(files("langcompo")))
    for folder in (package / name, package.parent / name):
        if folder.is_dir():
            return folder
    raise LangcompoError(
        f"the langcompo installation at {package} has no {name}/ folder: reinstall the package"
    )


def tasks_dir() -> Path:
    """The task specs (``<task>.yaml``), instance files, sweeps, shipped models and examples."""
    return _data_dir("tasks")


def prompts_dir() -> Path:
    """The prompt vocabulary, per-task prompt sets and trial scripts."""
    return _data_dir("prompts")


def default_instances() -> Path:
    """``tasks/instances.yaml``: the instances every task draws from unless its spec names another file."""
    return tasks_dir() / "instances.yaml"


def vocabulary_file() -> Path:
    return prompts_dir() / "vocabulary.yaml"


def sweeps_dir() -> Path:
    return tasks_dir() / "sweeps"


def shipped_model() -> Path:
    """The run folder of the shipped model (``tasks/models/ball_in_box``)."""
    return tasks_dir() / "models" / SHIPPED_TASK


def example_dir() -> Path:
    """The shipped example scene (``tasks/examples/ball_in_box``: scene.png, scene.json, panel.png)."""
    return tasks_dir() / "examples" / SHIPPED_TASK


def embedded_weights() -> Path:
    """The shipped embedded segmenter checkpoint folder (``langcompo/segment/weights/embedded``)."""
    return Path(str(files("langcompo.segment"))) / "weights" / "embedded"
