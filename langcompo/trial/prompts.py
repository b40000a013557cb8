"""Prompt sets: ``prompts/<task>.yaml``, each slot's default prompt and alternative phrasings, and
the multi-object scene ``langcompo shell`` opens by default."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from langcompo.errors import TaskError
from langcompo.resources import prompts_dir
from langcompo.sim.layout import ObjectEntry
from langcompo.sim.spec import load_task
from langcompo.trial.script import parse_object

PROMPTS_DIR = prompts_dir()


@dataclass(frozen=True)
class PromptSet:
    """``prompts/<task>.yaml``: per slot a default prompt and alternative phrasings, and the
    multi-object scene ``langcompo shell`` opens by default."""

    task: str
    defaults: tuple[str, ...]  # [N] in slot order
    alternatives: tuple[tuple[str, ...], ...]  # [N][*]
    scene: tuple[ObjectEntry, ...]

    def phrases(self) -> list[str]:
        """Every prompt of the set, defaults first, without repeats."""
        return list(dict.fromkeys([*self.defaults, *(p for alts in self.alternatives for p in alts)]))


def load_prompt_set(task: str, path: str | Path | None = None) -> PromptSet:
    """Read a task's prompt set (default ``prompts/<task>.yaml``); the slots must be the spec's, in order."""
    spec = load_task(task)
    path = Path(path) if path is not None else PROMPTS_DIR / f"{task}.yaml"
    if not path.is_file():
        raise TaskError(f"no prompt set for task {task} at {path}")
    data = yaml.safe_load(path.read_text())
    source = str(path)
    if not isinstance(data, dict) or data.get("task") != task or not isinstance(data.get("slots"), dict):
        raise TaskError(f"prompt set {source}: needs 'task: {task}' and a 'slots' mapping")
    if list(data["slots"]) != spec.slot_names:
        raise TaskError(f"prompt set {source}: slots {list(data['slots'])} are not the task's "
                        f"{spec.slot_names}")
    defaults = tuple(str(data["slots"][n]["default"]) for n in spec.slot_names)
    alternatives = tuple(tuple(str(p) for p in data["slots"][n].get("alternatives",
                                                                    [])) for n in spec.slot_names)
    scene = tuple(parse_object(source, f"scene object {k + 1}",
                               o) for k, o in enumerate(data.get("scene") or []))
    if not scene:
        raise TaskError(f"prompt set {source}: 'scene' must list the shell's default objects")
    return PromptSet(task, defaults, alternatives, scene)
