"""Scripted multi-object trials: the paper's multi-object, language-conditioned setting (Sec. V-B).

In the paper's real-robot Tasks 2 and 3 a scene holds several objects per category; a language
prompt per object slot ("tennis ball", "blue ball") selects the object to pick and the target, the
prompts give the segmentation masks and the colorized image (Sec. V-B, Fig. "perception
pipeline"), latent search (Algorithm 1) recovers the object latents from it, and the temporal MoE
(Sec. IV-D) generates the trajectory. Each trial performs three executions on one scene, each with
different prompts, and the scene carries on from one execution to the next.

This module scripts that protocol. A *trial script* (YAML) lists scenes; each scene lists its
objects and its steps; each step is one prompt per task slot. :class:`TrialSession` holds one live
ManiSkill scene and runs steps on it (``langcompo shell`` drives the same session interactively);
:func:`run_trial` plays a whole script and :func:`trial_command` is the ``langcompo trial`` command.

Trial script format::

    task: ball_in_box            # a task of tasks/ with a pick slot and a place slot
    model: runs/ball_in_box      # optional: a run folder (the command's --model overrides it)
    segmenter: oracle            # optional: embedded | grounded-sam | oracle (default: the run's)
    seed: 0                      # scene i uses seed + i unless it names its own
    split: unseen                # instances that ``count`` entries draw from (default unseen)
    scenes:
      - seed: 11                 # optional: this scene's seed (position draws, env reset, search)
        objects:                 # slot objects are the first of each slot's categories, in order
          - {instance: red_ball, x: -0.06, y: -0.12}   # an instance id (tasks/instances.yaml) ...
          - {instance: blue_ball}                      # ... its position drawn if x, y are absent
          - {category: box, count: 2}                  # or instances of a category drawn
        steps:                   # one prompt per task slot, in slot order
          - [red ball, blue box]
          - {prompts: [blue ball, green box], segmenter: embedded}   # a step may switch segmenter

Drawn positions lie in the range of the task slot whose categories hold the object (objects of
other categories: the pick slot's range), widened by :attr:`SceneDrawConfig.margin` so that two
containers fit side by side, and never overlap (axis-aligned footprints plus a gap).

A step's success is judged on the *prompted* pair, not the task's slot actors: the prompts are
resolved to ground-truth objects (:func:`langcompo.pipeline.oracle_resolver`, whatever segmenter
made the masks) and the step succeeds when a named object that was not already placed on a named
target before the step rests placed on it afterwards (``placement_success``).
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from langcompo.config import Config, check
from langcompo.errors import LangcompoError, TaskError
from langcompo.io import atomic_path, write_json
from langcompo.segment.base import SegmentationResult
from langcompo.segment.instances import one_per_prompt
from langcompo.sim.layout import Layout, Placement
from langcompo.sim.objects import InstanceSet, ObjectInstance, load_instances
from langcompo.sim.spec import TaskSpec, load_task

SPLITS = ("train", "unseen")


# ------------------------------------------------------------------------------------------------
# The script
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectEntry:
    """One ``objects:`` entry: an instance id (optional ``x``, ``y``) or ``count`` of a category."""

    instance: str | None = None
    category: str | None = None
    count: int = 1
    x: float | None = None
    y: float | None = None

    def to_yaml(self) -> dict[str, Any]:
        if self.instance is not None:
            out: dict[str, Any] = {"instance": self.instance}
            if self.x is not None:
                out.update(x=self.x, y=self.y)
            return out
        return {"category": self.category, "count": self.count}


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
            {"seed": s.seed, "objects": [o.to_yaml() for o in s.objects], "steps": [st.to_yaml() for st in s.steps]}
            for s in self.scenes
        ]
        return out


def _fail(source: str, where: str, message: str) -> TaskError:
    return TaskError(f"trial script {source}: {where}: {message}")


def _parse_object(source: str, where: str, raw: Any) -> ObjectEntry:
    if not isinstance(raw, dict):
        raise _fail(source, where, "an object is a mapping {instance: ID[, x, y]} or {category: NAME, count: K}")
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


def _parse_step(source: str, where: str, raw: Any, n_slots: int) -> StepScript:
    segmenter = None
    if isinstance(raw, dict):
        if set(raw) - {"prompts", "segmenter"} or "prompts" not in raw:
            raise _fail(source, where, "a step is a list of prompts or {prompts: [...], segmenter: NAME}")
        segmenter = None if raw.get("segmenter") is None else str(raw["segmenter"])
        raw = raw["prompts"]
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
        objects = scene.get("objects")
        steps = scene.get("steps")
        if not isinstance(objects, list) or not objects:
            raise _fail(source, where, "'objects' must be a non-empty list")
        if not isinstance(steps, list) or not steps:
            raise _fail(source, where, "'steps' must be a non-empty list")
        scene_seed = scene.get("seed", seed + i)
        if not isinstance(scene_seed, int):
            raise _fail(source, f"{where} seed", f"must be an integer, got {scene_seed!r}")
        scenes.append(SceneScript(
            tuple(_parse_object(source, f"{where} object {k + 1}", o) for k, o in enumerate(objects)),
            tuple(_parse_step(source, f"{where} step {k + 1}", s, len(spec.slots)) for k, s in enumerate(steps)),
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
        "# Format: see langcompo/trial.py. Objects are listed with their positions, slot objects first.\n"
    )
    with atomic_path(path) as tmp:
        tmp.write_text(header + yaml.safe_dump(script.to_yaml(), sort_keys=False, default_flow_style=None, width=120))
    return path


PROMPTS_DIR = Path(__file__).resolve().parents[1] / "prompts"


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
        raise TaskError(f"prompt set {source}: slots {list(data['slots'])} are not the task's {spec.slot_names}")
    defaults = tuple(str(data["slots"][n]["default"]) for n in spec.slot_names)
    alternatives = tuple(tuple(str(p) for p in data["slots"][n].get("alternatives", [])) for n in spec.slot_names)
    scene = tuple(_parse_object(source, f"scene object {k + 1}", o) for k, o in enumerate(data.get("scene") or []))
    if not scene:
        raise TaskError(f"prompt set {source}: 'scene' must list the shell's default objects")
    return PromptSet(task, defaults, alternatives, scene)


# ------------------------------------------------------------------------------------------------
# Scenes: several instances per category in one layout
# ------------------------------------------------------------------------------------------------


@dataclass
class SceneDrawConfig(Config):
    """How drawn objects are placed: slot ranges widened by ``margin``, footprints kept ``gap`` apart (m)."""

    VERSION = 1

    margin: float = 0.03
    gap: float = 0.01
    max_tries: int = 100  # position draws per object
    restarts: int = 50  # whole re-draws when an object finds no room

    def validate(self) -> None:
        check(self.margin >= 0 and self.gap >= 0, "margin and gap must be non-negative")
        check(self.max_tries >= 1 and self.restarts >= 1, "max_tries and restarts must be at least 1")


def _half_extent(inst: ObjectInstance) -> tuple[float, float]:
    """Axis-aligned half extent (x, y) of an object's footprint; targets are never rotated."""
    if inst.category in ("box", "paper"):
        return float(inst.params["half_x"]), float(inst.params["half_y"])
    return inst.footprint, inst.footprint


def _overlaps(a: ObjectInstance, pa: tuple[float, float], b: ObjectInstance, pb: tuple[float, float], gap: float) -> bool:
    (ax, ay), (bx, by) = _half_extent(a), _half_extent(b)
    return abs(pa[0] - pb[0]) < ax + bx + gap and abs(pa[1] - pb[1]) < ay + by + gap


def _slot_for(spec: TaskSpec, inst: ObjectInstance) -> int:
    """The slot whose categories hold ``inst`` (objects of other categories: the pick slot)."""
    for k, slot in enumerate(spec.slots):
        if inst.category in slot.categories:
            return k
    return next(k for k, s in enumerate(spec.slots) if s.role == "pick")


def scene_layout(
    spec: TaskSpec,
    instances: InstanceSet,
    objects: tuple[ObjectEntry, ...] | list[ObjectEntry],
    seed: int,
    split: str = "unseen",
    config: SceneDrawConfig | None = None,
) -> Layout:
    """The :class:`Layout` of a multi-object scene, deterministic for ``seed``.

    Slot ``k`` holds the first listed object of slot ``k``'s categories; every other object is a
    distractor. ``count`` entries draw distinct instances of ``split`` not named elsewhere.
    """
    config = config or SceneDrawConfig()
    config.validate()
    rng = np.random.default_rng(seed)
    named = {o.instance for o in objects if o.instance is not None}
    chosen: list[tuple[ObjectInstance, tuple[float, float] | None]] = []
    for entry in objects:
        if entry.instance is not None:
            chosen.append((instances[entry.instance], None if entry.x is None else (entry.x, entry.y)))
            continue
        taken = named | {inst.id for inst, _ in chosen}
        pool = [i for i in instances.select([entry.category], split) if i.id not in taken]
        if len(pool) < entry.count:
            raise TaskError(f"scene needs {entry.count} {split} instances of {entry.category!r}, {instances.source} has {len(pool)} left")
        for k in rng.permutation(len(pool))[: entry.count]:
            chosen.append((pool[int(k)], None))
    ids = [inst.id for inst, _ in chosen]
    if len(set(ids)) != len(ids):
        raise TaskError(f"scene lists an instance twice: {sorted({i for i in ids if ids.count(i) > 1})}")
    # Fixed positions first, then drawn ones (largest first: they are the hardest to fit).
    placed: list[tuple[ObjectInstance, tuple[float, float]]] = [(i, p) for i, p in chosen if p is not None]
    for a, (inst, p) in enumerate(placed):
        for other, q in placed[:a]:
            if _overlaps(inst, p, other, q, 0.0):
                raise TaskError(f"scene: {inst.id} at {p} overlaps {other.id} at {q}")
    drawn = sorted((i for i, p in chosen if p is None), key=lambda i: -math.prod(_half_extent(i)))
    placed = _draw_positions(spec, drawn, placed, rng, config, seed)
    where = {inst.id: p for inst, p in placed}
    slots: list[Placement] = []
    for k, slot in enumerate(spec.slots):
        inst = next((i for i, _ in chosen if i.category in slot.categories and i.id not in {s.instance for s in slots}), None)
        if inst is None:
            raise TaskError(f"scene has no object for slot {slot.name!r} ({'/'.join(slot.categories)})")
        slots.append(Placement(inst.id, *where[inst.id]))
    in_slots = {s.instance for s in slots}
    distractors = tuple(Placement(i.id, *where[i.id]) for i, _ in chosen if i.id not in in_slots)
    return Layout(tuple(slots), distractors)


def _draw_positions(
    spec: TaskSpec,
    drawn: list[ObjectInstance],
    fixed: list[tuple[ObjectInstance, tuple[float, float]]],
    rng: np.random.Generator,
    config: SceneDrawConfig,
    seed: int,
) -> list[tuple[ObjectInstance, tuple[float, float]]]:
    """Place ``drawn`` one by one by rejection; start over (up to ``restarts`` times) when one has no room."""
    for _ in range(config.restarts):
        placed = list(fixed)
        for inst in drawn:
            slot = spec.slots[_slot_for(spec, inst)]
            lo = (slot.x[0] - config.margin, slot.y[0] - config.margin)
            hi = (slot.x[1] + config.margin, slot.y[1] + config.margin)
            for _ in range(config.max_tries):
                p = (float(rng.uniform(lo[0], hi[0])), float(rng.uniform(lo[1], hi[1])))
                if not any(_overlaps(inst, p, other, q, config.gap) for other, q in placed):
                    placed.append((inst, p))
                    break
            else:
                break
        else:
            return placed
    names = ", ".join(i.id for i in drawn)
    raise TaskError(f"scene: no room for {names} without overlap in the task's slot ranges (seed {seed}); give x, y or fewer objects")


def layout_objects(layout: Layout) -> tuple[ObjectEntry, ...]:
    """The explicit object list (slots first, with positions) that reproduces ``layout``."""
    return tuple(ObjectEntry(instance=p.instance, x=p.x, y=p.y) for p in (*layout.slots, *layout.distractors))


def step_seed(scene_seed: int, index: int) -> int:
    """The latent-search seed of step ``index`` of a scene: one seed per scene, passed down."""
    return int(np.random.SeedSequence([scene_seed, index]).generate_state(1)[0])


# ------------------------------------------------------------------------------------------------
# Running steps on a live scene
# ------------------------------------------------------------------------------------------------


@dataclass
class StepResult:
    """One executed (or refused) step of a scene."""

    scene: int  # 1-based
    step: int  # 1-based within the scene
    prompts: list[str]
    segmenter: str
    seed: int
    found: list[bool]
    success: bool
    seconds: float
    error: str | None = None
    poses_before: dict[str, list[float]] = field(default_factory=dict)  # instance id -> [x, y, z]
    poses_after: dict[str, list[float]] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)

    @property
    def all_found(self) -> bool:
        return all(self.found)

    def to_json(self) -> dict[str, Any]:
        return {
            "scene": self.scene, "step": self.step, "prompts": self.prompts, "segmenter": self.segmenter, "seed": self.seed,
            "found": self.found, "success": self.success, "seconds": round(self.seconds, 3), "error": self.error,
            "poses_before": self.poses_before, "poses_after": self.poses_after, "files": self.files,
        }


@dataclass
class SceneRecord:
    """A scene as it was reset, and the steps run on it."""

    seed: int
    layout: Layout
    steps: list[StepResult] = field(default_factory=list)
    interrupted: bool = False  # an execution was cut short: the scene's state is not replayable


class _Fixed:
    """A segmenter that answers with a result already computed for the same image and prompts."""

    def __init__(self, result: SegmentationResult):
        self.result = result

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult:
        return self.result


class TrialSession:
    """One live ManiSkill scene of a trained run, reset to multi-object layouts and prompted step by step.

    The env is made once; :meth:`reset` rebuilds its scene; :meth:`step` observes the *current*
    scene (the objects where the previous step left them), segments it with the step's prompts,
    generates (Algorithm 1 search, then the temporal MoE) and executes.
    """

    def __init__(self, run, segmenter: str | None = None, instances_file: str | Path | None = None, split: str = "unseen"):
        if run.config.perception != "segmenter":
            raise LangcompoError(f"{run.folder} was trained on rgb images with dataset masks; prompted trials need a segmenter-trained run")
        if not any(s.role == "pick" for s in run.spec.slots) or not any(s.role == "place" for s in run.spec.slots):
            raise LangcompoError(f"task {run.task} has no pick and place slots to prompt")
        self.run = run
        self.spec: TaskSpec = run.spec
        self.instances_file = instances_file
        self.instances = load_instances(instances_file or self.spec.instances_path())
        self.split = split
        self.pick = next(k for k, s in enumerate(self.spec.slots) if s.role == "pick")
        self.place = next(k for k, s in enumerate(self.spec.slots) if s.role == "place")
        self._segmenters: dict[str, Any] = {}
        self.segmenter_name = self.set_segmenter(segmenter or run.config.segmenter)
        self.env = None
        self.scenes: list[SceneRecord] = []
        self.last_masks: tuple[list[str], np.ndarray] | None = None  # prompts and bool [N, H, W]

    # -- segmenters ------------------------------------------------------------------------------
    def set_segmenter(self, name: str) -> str:
        """Switch backend (built once and kept); an unknown one or missing weights is a LangcompoError."""
        from langcompo.segment.builder import BACKENDS, build_segmenter

        if name not in BACKENDS:
            raise LangcompoError(f"unknown segmenter {name!r}; choose one of {', '.join(BACKENDS)}")
        if name != "oracle" and name not in self._segmenters:
            self._segmenters[name] = build_segmenter(name)
        self.segmenter_name = name
        return name

    def _segmenter(self, name: str, segmentation: np.ndarray):
        from langcompo.pipeline import oracle_resolver
        from langcompo.segment import build_segmenter

        if name == "oracle":
            return build_segmenter("oracle", segmentation=segmentation, resolve=oracle_resolver(self.env))
        if name not in self._segmenters:
            self.set_segmenter(name)
        return self._segmenters[name]

    # -- scene -----------------------------------------------------------------------------------
    @property
    def scene(self) -> SceneRecord:
        if not self.scenes:
            raise LangcompoError("no scene yet: reset one first")
        return self.scenes[-1]

    def reset(self, objects: tuple[ObjectEntry, ...] | list[ObjectEntry], seed: int) -> Layout:
        """Build a new scene from ``objects`` (drawn positions from ``seed``) and start recording it."""
        from langcompo.pipeline import make_task_env

        layout = scene_layout(self.spec, self.instances, objects, seed, self.split)
        if self.env is None:
            env = make_task_env(self.spec, self.split, self.instances_file)
            if not hasattr(env.unwrapped, "placement_success"):
                env.close()
                raise LangcompoError(f"task {self.spec.name} has no multi-object scenes (it is a stock ManiSkill task)")
            self.env = env
        self.env.reset(seed=seed, options={"layout": layout, "reconfigure": True})
        self.scenes.append(SceneRecord(seed, layout))
        self.last_masks = None
        return layout

    def object_poses(self) -> dict[str, list[float]]:
        """instance id -> world position [x, y, z] of every object in the scene."""
        return {inst.id: [round(float(v), 5) for v in actor.pose.p[0].tolist()] for inst, actor in self.env.unwrapped.objects()}

    def observe(self) -> tuple[np.ndarray, np.ndarray]:
        """The scene camera now (robot hidden): rgb uint8 [H, W, 3], segmentation int32 [H, W]."""
        from langcompo.sim.envs import capture_scene

        return capture_scene(self.env)

    def segment(self, prompts: list[str], segmenter: str | None = None) -> tuple[np.ndarray, SegmentationResult]:
        """Segment the current scene image with ``prompts``; remembers the masks for :meth:`scene`."""
        image, seg = self.observe()
        result = one_per_prompt(self._segmenter(segmenter or self.segmenter_name, seg)).segment(image, list(prompts))
        self.last_masks = (list(prompts), result.masks)
        return image, result

    def _placed(self, prompts: list[str]) -> set[tuple[int, int]]:
        """The (object, target) actor-id pairs named by the prompts that are placed right now."""
        from langcompo.pipeline import oracle_resolver

        resolve = oracle_resolver(self.env)
        by_id = {int(a.per_scene_id[0]): (inst, a) for inst, a in self.env.unwrapped.objects()}
        pairs = set()
        for o in resolve(prompts[self.pick]):
            for t in resolve(prompts[self.place]):
                if o == t:
                    continue
                (oi, oa), (ti, ta) = by_id[o], by_id[t]
                if ti.category not in ("box", "bowl", "paper"):
                    continue
                if bool(self.env.unwrapped.placement_success(oa, oi, ta, ti)["success"][0]):
                    pairs.add((o, t))
        return pairs

    def step(self, prompts: list[str], segmenter: str | None = None, out_dir: Path | None = None, video: bool = False) -> StepResult:
        """Segment the current scene, generate and execute; the scene carries on from here.

        A prompt that matches nothing is answered (``found`` False, ``error`` set) without moving
        the robot. With ``out_dir`` the generation's files (panel.png, trajectory, masks) and, with
        ``video``, ``rollout.mp4`` are written there. Ctrl-C (KeyboardInterrupt) during execution
        marks the scene interrupted and propagates.
        """
        from langcompo.sim.executor import execute, executor_config

        if len(prompts) != len(self.spec.slots):
            raise LangcompoError(
                f"task {self.spec.name} takes {len(self.spec.slots)} prompts, one per slot ({', '.join(self.spec.slot_names)}); got {len(prompts)}"
            )
        scene = self.scene
        name = segmenter or self.segmenter_name
        index = len(scene.steps) + 1
        seed = step_seed(scene.seed, index)
        t0 = time.perf_counter()
        before = self.object_poses()
        image, seg_result = self.segment(prompts, name)
        row = StepResult(len(self.scenes), index, list(prompts), name, seed, [bool(f) for f in seg_result.found], False, 0.0, poses_before=before)
        if not row.all_found:
            row.error = f"no object found for prompt {', '.join(repr(p) for p in seg_result.missing(list(prompts)))} in the scene"
        else:
            result = self.run.generate(image, list(prompts), _Fixed(seg_result), seed=seed)
            placed_before = self._placed(list(prompts))
            pos, quat, grip = result.poses()
            try:
                done = execute(self.env, pos, quat, grip, executor_config(self.spec), record_video=video and out_dir is not None)
            except KeyboardInterrupt:
                scene.interrupted = True
                raise
            row.success = bool(self._placed(list(prompts)) - placed_before)
            if out_dir is not None:
                from langcompo.pipeline import write_generation

                files = write_generation(out_dir, result, self.spec, image, list(prompts))
                row.files = {"panel": str(files["panel.png"]), "trajectory": str(files["trajectory.json"])}
                if video:
                    from langcompo.pipeline import write_video

                    write_video(Path(out_dir) / "rollout.mp4", done.frames)
                    row.files["video"] = str(Path(out_dir) / "rollout.mp4")
        row.poses_after = self.object_poses()
        row.seconds = time.perf_counter() - t0
        scene.steps.append(row)
        return row

    def script(self, model: str | None = None) -> TrialScript:
        """The session so far as a trial script: each scene with its explicit layout and its steps."""
        scenes = tuple(
            SceneScript(layout_objects(s.layout), tuple(StepScript(tuple(r.prompts), r.segmenter) for r in s.steps), s.seed)
            for s in self.scenes if s.steps
        )
        if not scenes:
            raise LangcompoError("nothing to save yet: no step has been run")
        segmenters = {st.segmenter for s in scenes for st in s.steps}
        default = segmenters.pop() if len(segmenters) == 1 else None
        if default is not None:
            scenes = tuple(SceneScript(s.objects, tuple(StepScript(st.prompts) for st in s.steps), s.seed) for s in scenes)
        return TrialScript(self.spec.name, scenes, model, default, scenes[0].seed, self.split)

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None


# ------------------------------------------------------------------------------------------------
# Whole trials and the `langcompo trial` command
# ------------------------------------------------------------------------------------------------


def step_summary(rows: list[StepResult]) -> dict[str, Any]:
    """Success per step index across scenes (the paper reports 3 executions x 5 trials) and overall."""
    by_step: dict[int, list[bool]] = {}
    for r in rows:
        by_step.setdefault(r.step, []).append(r.success)
    return {
        "per_step": [{"step": k, "successes": int(sum(v)), "trials": len(v), "success_rate": float(np.mean(v))} for k, v in sorted(by_step.items())],
        "successes": int(sum(r.success for r in rows)),
        "steps": len(rows),
        "not_found": int(sum(not r.all_found for r in rows)),
        "success_rate": float(np.mean([r.success for r in rows])) if rows else 0.0,
    }


def run_trial(
    script: TrialScript,
    run,
    segmenter: str | None = None,
    instances_file: str | Path | None = None,
    out_dir: Path | None = None,
    video: bool = False,
) -> dict[str, Any]:
    """Play every scene and step of ``script``; returns the report (also ``out_dir/results.json``)."""
    from langcompo.progress import progress_bar

    if run.task != script.task:
        raise LangcompoError(f"{run.folder} is a model of task {run.task}, not {script.task} (the trial script's)")
    session = TrialSession(run, segmenter or script.segmenter, instances_file, script.split)
    rows: list[StepResult] = []
    total = sum(len(s.steps) for s in script.scenes)
    try:
        with progress_bar(f"trial {script.task}", total) as advance:
            for i, scene in enumerate(script.scenes, start=1):
                session.reset(scene.objects, scene.seed)
                for j, st in enumerate(scene.steps, start=1):
                    step_dir = None if out_dir is None else Path(out_dir) / f"scene_{i:02d}" / f"step_{j:02d}"
                    rows.append(session.step(list(st.prompts), st.segmenter, step_dir, video))
                    advance(1, success=float(np.mean([r.success for r in rows])))
    finally:
        session.close()
    report = {"task": script.task, "script": script.source, "model": str(run.folder), "segmenter": session.segmenter_name,
              "summary": step_summary(rows), "steps": [r.to_json() for r in rows]}
    if out_dir is not None:
        write_json(Path(out_dir) / "results.json", report)
    return report


def results_table(rows: list[dict[str, Any]], title: str):
    """A rich table of step rows (``StepResult.to_json`` dicts): scene, step, prompts, found, success, seconds."""
    from rich.table import Table

    table = Table(title=title)
    for col, justify in (("scene", "right"), ("step", "right"), ("prompts", "left"), ("found", "left"), ("success", "left"), ("seconds", "right")):
        table.add_column(col, justify=justify)
    for r in rows:
        missing = [p for p, f in zip(r["prompts"], r["found"]) if not f]
        found = "[green]found[/]" if not missing else "[red]not found: " + ", ".join(missing) + "[/]"
        success = "[green]success[/]" if r["success"] else "[red]failure[/]"
        table.add_row(str(r["scene"]), str(r["step"]), ", ".join(r["prompts"]), found, success, f"{r['seconds']:.1f}")
    return table


def trial_command(
    script: Path,
    model: Path | None = None,
    segmenter: str | None = None,
    out_dir: Path | None = None,
    instances: Path | None = None,
    video: bool = False,
    console=None,
) -> int:
    """``langcompo trial SCRIPT [--model RUN] [--segmenter NAME] [--out DIR] [--instances FILE] [--video]``.

    Plays the script, prints the per-step table and the success per step index, writes
    ``DIR/results.json`` (and per step ``DIR/scene_XX/step_YY/`` with panel.png, trajectory and,
    with ``video``, rollout.mp4). Returns the exit code: 0 when every step succeeded, 1 when some
    failed or matched nothing, 2 on bad input (a one-line ``error: ...`` on stderr, nothing written).
    """
    from rich.console import Console

    from langcompo.pipeline import Run

    console = console or Console()
    try:
        parsed = load_trial_script(script)
        folder = model if model is not None else parsed.model
        if folder is None:
            raise LangcompoError(f"{script} names no model: pass --model RUN")
        if out_dir is not None and Path(out_dir).exists() and any(Path(out_dir).iterdir()):
            raise LangcompoError(f"{out_dir} exists and is not empty; choose another --out")
        run = Run.load(folder, task=parsed.task)
        instance_set = load_instances(instances or run.spec.instances_path())
        for scene in parsed.scenes:  # every scene must be buildable before anything runs
            scene_layout(run.spec, instance_set, scene.objects, scene.seed, parsed.split)
        report = run_trial(parsed, run, segmenter, instances, out_dir, video)
    except LangcompoError as exc:
        print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    console.print(results_table(report["steps"], f"trial {parsed.task}: {script}"))
    summary = report["summary"]
    per_step = "  ".join(f"step {s['step']}: {s['successes']}/{s['trials']}" for s in summary["per_step"])
    console.print(f"{per_step}  |  all: {summary['successes']}/{summary['steps']} = {summary['success_rate']:.2f}")
    if out_dir is not None:
        console.print(f"wrote {Path(out_dir) / 'results.json'}")
    return 0 if summary["successes"] == summary["steps"] else 1

