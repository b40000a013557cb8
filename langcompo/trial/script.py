"""The trial script: its dataclasses, the parser (every problem a one-line TaskError) and the writer.

The format is described in :mod:`langcompo.trial`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from langcompo.errors import TaskError
from langcompo.io import atomic_path
from langcompo.sim.layout import ObjectEntry
from langcompo.sim.spec import TaskSpec, load_task

SPLITS = ("train", "unseen")


@dataclass(frozen=True)
class StepScript:
    """One step: a prompt per task slot, optionally with its own segmenter."""

    prompts: tuple[str, ...]
    segmenter: str | None = None

    def to_yaml(self) -> list[str] | dict[str, Any]:
        if self.segmenter is None:
            return list(self.prompts)
        return {"prompts": list(self.prompts), "segmenter": self.segmenter}


@dataclass(frozen=True)
class SceneScript:
    """A scene: its objects (empty: the task's own layout drawn from ``seed``) and its steps."""

    objects: tuple[ObjectEntry, ...]
    steps: tuple[StepScript, ...]
    seed: int


@dataclass(frozen=True)
class TrialScript:
    task: str
    scenes: tuple[SceneScript, ...]
    model: str | None = None
    segmenter: str | None = None
    seed: int = 0
    split: str = "unseen"
    source: str = "<script>"

    def to_yaml(self) -> dict[str, Any]:
        out: dict[str, Any] = {"task": self.task}
        if self.model is not None:
            out["model"] = self.model
        if self.segmenter is not None:
            out["segmenter"] = self.segmenter
        out.update(seed=self.seed, split=self.split)
        out["scenes"] = [
            {"seed": s.seed, **({"objects": [o.to_yaml() for o in s.objects]} if s.objects else {}),
             "steps": [st.to_yaml() for st in s.steps]}
            for s in self.scenes
        ]
        return out


def _fail(source: str, where: str, message: str) -> TaskError:
    return TaskError(f"trial script {source}: {where}: {message}")


def parse_object(source: str, where: str, raw: Any) -> ObjectEntry:
    if not isinstance(raw, dict):
        raise _fail(source, where,
                    "an object is a mapping {instance: ID[, x, y]} or {category: NAME, count: K}")
    unknown = set(raw) - {"instance", "category", "count", "x", "y"}
    if unknown:
        raise _fail(source, where, f"unknown keys {sorted(unknown)}")
    if ("instance" in raw) == ("category" in raw):
        raise _fail(source, where, "give either 'instance' or 'category'")
    if ("x" in raw) != ("y" in raw):
        raise _fail(source, where, "give both x and y, or neither")
    if "instance" in raw:
        if "count" in raw:
            raise _fail(source, where, "'count' goes with 'category', not 'instance'")
        xy = (float(raw["x"]), float(raw["y"])) if "x" in raw else (None, None)
        return ObjectEntry(instance=str(raw["instance"]), x=xy[0], y=xy[1])
    if "x" in raw:
        raise _fail(source, where, "drawn objects ({category, count}) take no x, y")
    count = raw.get("count", 1)
    if not isinstance(count, int) or count < 1:
        raise _fail(source, where, f"count must be a positive integer, got {count!r}")
    return ObjectEntry(category=str(raw["category"]), count=count)


def _parse_step(source: str, where: str, raw: Any, spec: TaskSpec) -> StepScript:
    """A step: a list of prompts, a plain-English instruction, or a mapping of either with a segmenter."""
    from langcompo.segment.instruction import InstructionError, instruction_prompts

    n_slots = len(spec.slots)
    segmenter = None
    if isinstance(raw, dict):
        keys = set(raw) - {"segmenter"}
        if keys not in ({"prompts"}, {"instruction"}):
            raise _fail(source, where, "a step is a list of prompts, an instruction, or {prompts: [...] | "
                                       "instruction: TEXT, segmenter: NAME}")
        segmenter = None if raw.get("segmenter") is None else str(raw["segmenter"])
        raw = raw.get("prompts", raw.get("instruction"))
    if isinstance(raw, str):
        try:
            raw = instruction_prompts(spec, raw)
        except InstructionError as exc:
            raise _fail(source, where, str(exc)) from None
    if not isinstance(raw, list) or not all(isinstance(p, str) and p.strip() for p in raw):
        raise _fail(source, where, "prompts must be a list of non-empty strings")
    if len(raw) != n_slots:
        raise _fail(source, where, f"needs {n_slots} prompts, one per task slot; got {len(raw)}")
    return StepScript(tuple(" ".join(p.split()) for p in raw), segmenter)


def parse_trial_script(data: Any, source: str = "<script>") -> TrialScript:
    """Validate a loaded trial-script mapping; every problem is a one-line :class:`TaskError`."""
    if not isinstance(data, dict):
        raise TaskError(f"trial script {source}: expected a mapping with 'task' and 'scenes'")
    unknown = set(data) - {"task", "model", "segmenter", "seed", "split", "scenes"}
    if unknown:
        raise _fail(source, "top level", f"unknown keys {sorted(unknown)}")
    if "task" not in data:
        raise _fail(source, "top level", "missing 'task'")
    spec = load_task(str(data["task"]))
    seed = data.get("seed", 0)
    if not isinstance(seed, int):
        raise _fail(source, "seed", f"must be an integer, got {seed!r}")
    split = str(data.get("split", "unseen"))
    if split not in SPLITS:
        raise _fail(source, "split", f"must be one of {SPLITS}")
    scenes_raw = data.get("scenes")
    if not isinstance(scenes_raw, list) or not scenes_raw:
        raise _fail(source, "scenes", "must be a non-empty list")
    scenes = []
    for i, scene in enumerate(scenes_raw):
        where = f"scene {i + 1}"
        if not isinstance(scene, dict) or set(scene) - {"seed", "objects", "steps"}:
            raise _fail(source, where, "a scene is a mapping with 'objects', 'steps' and an optional 'seed'")
        objects = scene.get("objects") or []  # none: the task's own layout of the scene's seed
        steps = scene.get("steps")
        if not isinstance(objects, list):
            raise _fail(source, where, "'objects' must be a list")
        if not isinstance(steps, list) or not steps:
            raise _fail(source, where, "'steps' must be a non-empty list")
        scene_seed = scene.get("seed", seed + i)
        if not isinstance(scene_seed, int):
            raise _fail(source, f"{where} seed", f"must be an integer, got {scene_seed!r}")
        scenes.append(SceneScript(
            tuple(parse_object(source, f"{where} object {k + 1}", o) for k, o in enumerate(objects)),
            tuple(_parse_step(source, f"{where} step {k + 1}", s, spec) for k, s in enumerate(steps)),
            scene_seed,
        ))
    model = None if data.get("model") is None else str(data["model"])
    segmenter = None if data.get("segmenter") is None else str(data["segmenter"])
    return TrialScript(spec.name, tuple(scenes), model, segmenter, seed, split, source)


def load_trial_script(path: str | Path) -> TrialScript:
    """Read a trial script (format: module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise TaskError(f"no trial script at {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise TaskError(f"trial script {path} is not valid YAML: {' '.join(str(exc).split())}") from None
    return parse_trial_script(data, str(path))


def save_trial_script(script: TrialScript, path: str | Path) -> Path:
    """Write ``script`` as YAML (atomically) so that ``langcompo trial`` replays it."""
    path = Path(path)
    header = (
        f"# A langcompo trial script ({script.task}), replayed by `langcompo trial {path.name}`.\n"
        "# Format: see langcompo/trial/__init__.py. Objects are listed with their positions, slot objects "
        "first;\n# a scene without objects is the task's own layout of its seed.\n"
    )
    with atomic_path(path) as tmp:
        tmp.write_text(header + yaml.safe_dump(script.to_yaml(), sort_keys=False,
                                               default_flow_style=None, width=120))
    return path
