"""Prompt sets and trial scripts of a task: the written ones (``prompts/<task>.yaml``,
``prompts/trials/<task>.yaml``), else ones derived from the task spec.

A prompt set holds each slot's default prompt and alternative phrasings, and the multi-object
scene ``langcompo shell`` opens by default. Where none is written, :func:`derive_prompt_set`
builds it from the spec's slots, its instance file and the vocabulary (``prompts/vocabulary.yaml``):
the defaults are the spec's prompts; the alternatives are the slot's instance names ("dark red
cube") and the vocabulary's phrasings of its categories, with the slot's colours ("red block");
the scene is up to three instances of each slot's categories, or, for a task whose env holds only
its own objects (:func:`~langcompo.trial.objects.holds_extra_objects`), empty: the task's own
layout of each seed. :func:`derive_trial_script` makes a trial script the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from langcompo.errors import TaskError
from langcompo.resources import prompts_dir
from langcompo.segment.vocabulary import Vocabulary, shared_vocabulary
from langcompo.sim.layout import ObjectEntry, scene_layout
from langcompo.sim.objects import InstanceSet, ObjectInstance, load_instances
from langcompo.sim.spec import SlotSpec, TaskSpec, load_task, spec_file
from langcompo.trial.objects import holds_extra_objects, slot_description
from langcompo.trial.script import SceneScript, StepScript, TrialScript, load_trial_script, parse_object

PROMPTS_DIR = prompts_dir()
TRIALS_DIR = PROMPTS_DIR / "trials"
MAX_ALTERNATIVES = 12  # per slot in a derived prompt set
SCENE_COUNT = 3  # instances per slot category in a derived multi-object scene
TRIAL_SCENES = 5  # scenes of a derived trial script


@dataclass(frozen=True)
class PromptSet:
    """A task's prompt set: per slot a default prompt and alternative phrasings, and the
    multi-object scene ``langcompo shell`` opens by default (empty: the task's own layout)."""

    task: str
    defaults: tuple[str, ...]  # [N] in slot order
    alternatives: tuple[tuple[str, ...], ...]  # [N][*]
    scene: tuple[ObjectEntry, ...]
    source: str = "derived from the task spec"

    def phrases(self) -> list[str]:
        """Every prompt of the set, defaults first, without repeats."""
        return list(dict.fromkeys([*self.defaults, *(p for alts in self.alternatives for p in alts)]))


def load_prompt_set(task: str, path: str | Path | None = None,
                    instances: InstanceSet | None = None) -> PromptSet:
    """A task's prompt set: ``path`` (default ``prompts/<task>.yaml``) if written, else the one
    derived from the spec. A named ``path`` that is missing, or a malformed file, is a TaskError."""
    spec = load_task(task)
    if path is None and not (PROMPTS_DIR / f"{spec.name}.yaml").is_file():
        return derive_prompt_set(spec, instances)
    return read_prompt_set(spec, Path(path) if path is not None else PROMPTS_DIR / f"{spec.name}.yaml")


def read_prompt_set(spec: TaskSpec, path: Path) -> PromptSet:
    """Read a written prompt set; its slots must be the spec's, in order."""
    task = spec.name
    if not path.is_file():
        raise TaskError(f"no prompt set for task {task} at {path}")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise TaskError(f"prompt set {path} is not valid YAML: {' '.join(str(exc).split())}") from None
    source = str(path)
    if not isinstance(data, dict) or data.get("task") != task or not isinstance(data.get("slots"), dict):
        raise TaskError(f"prompt set {source}: needs 'task: {task}' and a 'slots' mapping")
    if list(data["slots"]) != spec.slot_names:
        raise TaskError(f"prompt set {source}: slots {list(data['slots'])} are not the task's "
                        f"{spec.slot_names}")
    if not all(isinstance(data["slots"][n], dict) and "default" in data["slots"][n] for n in spec.slot_names):
        raise TaskError(f"prompt set {source}: every slot needs a 'default' prompt")
    defaults = tuple(str(data["slots"][n]["default"]) for n in spec.slot_names)
    alternatives = tuple(tuple(str(p) for p in data["slots"][n].get("alternatives") or [])
                         for n in spec.slot_names)
    scene = tuple(parse_object(source, f"scene object {k + 1}",
                               o) for k, o in enumerate(data.get("scene") or []))
    if not scene and holds_extra_objects(spec):
        raise TaskError(f"prompt set {source}: 'scene' must list the shell's default objects")
    return PromptSet(task, defaults, alternatives, scene, source)


# -- derivation ----------------------------------------------------------------------------------
def slot_pool(spec: TaskSpec, slot: SlotSpec, instances: InstanceSet, split: str) -> list[ObjectInstance]:
    """The ``split`` instances a slot may hold: of its categories and, if it names any, its colours."""
    pool = instances.select(slot.categories, split)
    return [i for i in pool if not slot.colors or i.color_name in slot.colors]


def _slot_colours(spec: TaskSpec, k: int, pool: list[ObjectInstance], vocab: Vocabulary,
                  stock: bool) -> list[str]:
    """The colour words a slot's phrasings take: the slot's colours, else its prompt's, else (tasks
    that list instances; a stock task's object has no other known colour) those of its instances."""
    slot = spec.slots[k]
    if slot.colors:
        return [c for c in slot.colors if c in vocab.colours]
    own = slot_description(spec, k, vocab)[1]
    if own or stock:
        return [own] if own else []
    return list(dict.fromkeys(i.color_name for i in pool if i.color_name in vocab.colours))


def _slot_phrases(spec: TaskSpec, k: int, pool: list[ObjectInstance], vocab: Vocabulary,
                  stock: bool) -> list[str]:
    """A slot's alternative phrasings: its instance names (tasks that list instances), its
    categories' vocabulary phrasings (bare only where the slot's object has no colour of its own),
    then those phrasings with its colours, the category's first phrasing first."""
    slot = spec.slots[k]
    categories = [slot_description(spec, k, vocab)[0]] if stock else list(slot.categories)
    colours = _slot_colours(spec, k, pool, vocab, stock)
    coloured_only = bool(slot.colors) or (stock and bool(slot_description(spec, k, vocab)[1]))
    phrasings = [p for c in categories if c in vocab.train for p in (*vocab.train[c], *vocab.held_out[c])]
    phrases = [] if stock else [i.id.replace("_", " ") for i in pool]
    phrases += [] if coloured_only else phrasings
    phrases += [f"{c} {p}" for p in phrasings for c in colours]
    return [p for p in dict.fromkeys(phrases) if p != slot.prompt][:MAX_ALTERNATIVES]


def _derived_scene(spec: TaskSpec, instances: InstanceSet) -> tuple[ObjectEntry, ...]:
    """Up to :data:`SCENE_COUNT` unseen instances of each slot's categories, as counts per category."""
    counts: dict[str, int] = {}
    for slot in spec.slots:
        for category in slot.categories:
            available = len(instances.select([category], "unseen"))
            counts[category] = min(SCENE_COUNT, max(counts.get(category, 0), available))
    return tuple(ObjectEntry(category=c, count=n) for c, n in counts.items() if n > 0)


def derive_prompt_set(spec: TaskSpec, instances: InstanceSet | None = None,
                      vocabulary: Vocabulary | None = None) -> PromptSet:
    """The prompt set of a task that has none written (rules: module docstring)."""
    instances = instances or load_instances(spec.instances_path())
    vocab = vocabulary or shared_vocabulary()
    stock = spec.demonstrator == "mplib"  # ManiSkill builds its own objects: no instance names
    pools = [slot_pool(spec, s, instances, "unseen") + slot_pool(spec, s, instances, "train")
             for s in spec.slots]
    alternatives = tuple(tuple(_slot_phrases(spec, k, pool, vocab, stock)) for k, pool in enumerate(pools))
    scene = _derived_scene(spec, instances) if holds_extra_objects(spec) else ()
    return PromptSet(spec.name, tuple(spec.prompts), alternatives, scene)


def _trial_scene(spec: TaskSpec, instances: InstanceSet, seed: int, count: int,
                 split: str) -> SceneScript | None:
    """A multi-object scene of ``count`` instances per slot (fewer where the split has fewer), each
    step naming one instance per slot by name; None when they do not fit in the slot ranges."""
    rng = np.random.default_rng(seed)
    taken: set[str] = set()
    per_slot: list[list[ObjectInstance]] = []
    for slot in spec.slots:
        pool = [i for i in slot_pool(spec, slot, instances, split) if i.id not in taken]
        chosen = [pool[int(j)] for j in rng.permutation(len(pool))[:count]]
        if not chosen:
            return None
        taken |= {i.id for i in chosen}
        per_slot.append(chosen)
    objects = tuple(ObjectEntry(instance=i.id) for chosen in per_slot for i in chosen)
    try:
        scene_layout(spec, instances, objects, seed, split)
    except TaskError:
        return None
    steps = max(len(c) for c in per_slot)
    return SceneScript(objects, tuple(
        StepScript(tuple(c[j % len(c)].id.replace("_", " ") for c in per_slot)) for j in range(steps)), seed)


def derive_trial_script(spec: TaskSpec, instances: InstanceSet | None = None, seed: int = 0,
                        split: str = "unseen") -> TrialScript:
    """The trial script of a task that has none written: :data:`TRIAL_SCENES` scenes.

    A task whose env holds extra objects gets scenes of up to three instances per slot, each step
    naming one instance per slot; any other one step per scene on the task's own layout of the
    scene's seed, with the spec's prompts.
    """
    instances = instances or load_instances(spec.instances_path())
    scenes: list[SceneScript] = []
    for i in range(TRIAL_SCENES):
        scene = None
        if holds_extra_objects(spec):
            scene = next((s for n in range(SCENE_COUNT, 0, -1)
                          if (s := _trial_scene(spec, instances, seed + i, n, split)) is not None), None)
            if scene is None:
                raise TaskError(f"task {spec.name}: no multi-object scene of its {split} instances fits "
                                f"its slot ranges")
        scenes.append(scene or SceneScript((), (StepScript(tuple(spec.prompts)),), seed + i))
    return TrialScript(spec.name, tuple(scenes), None, None, seed, split,
                       f"the trial script derived from task {spec.name}")


def find_trial_script(target: str | Path, instances: InstanceSet | None = None) -> TrialScript:
    """A trial script file, or for a task name its ``prompts/trials/<task>.yaml``, else the one
    derived from its spec. Anything else is a one-line TaskError."""
    path = Path(target)
    if path.is_file():
        return load_trial_script(path)
    name = str(target)
    if path.suffix in (".yaml", ".yml") or spec_file(name) is None:
        raise TaskError(f"no trial script at {target} (nor a task of that name)")
    written = TRIALS_DIR / f"{name}.yaml"
    if written.is_file():
        return load_trial_script(written)
    spec = load_task(name)
    return derive_trial_script(spec, instances)
