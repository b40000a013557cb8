"""The objects of a trial's scene as prompts name them, and which scenes a task's env can hold.

A prompt names *instances*, not only a category: "glass" in a scene of a glass cup, a red mug and
a blue mug is the glass cup, "red mug" the red mug, "mug" either mug, "cup" any of the three.
:func:`named_objects` resolves a prompt that way, in this order:

1. an instance's own name ("glass cup" for ``glass_cup``, "baseball");
2. a vocabulary prompt (``prompts/vocabulary.yaml``: optional colour, then a phrasing of a category)
   names the objects of that category and colour; a word of the phrasing that is part of some of
   their instance names ("glass", "mug", "tray") keeps just those (none of that category and
   colour: the next rules);
3. a slot's own prompt in the task spec ("grey wall", "platform") names that slot's object;
4. otherwise the objects whose instance name holds the prompt's last word ("cuboid"), of the
   prompt's colour if it names one.

ManiSkill's stock tasks (pick_cube, stack_cube, place_sphere) list no instances: there each slot's
object is described by the spec's prompt for it ("red cube"), its category the slot's.

Some envs build only their task's own objects (the stock tasks, the paper's four tasks,
box_in_drawer): :func:`holds_extra_objects` says which can hold a multi-object scene.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from langcompo.segment.vocabulary import Vocabulary, shared_vocabulary
from langcompo.sim.objects import InstanceSet, ObjectInstance
from langcompo.sim.spec import TaskSpec


@dataclass(frozen=True)
class SceneObject:
    """One object of a scene: its instance id (a stock task's: the slot name), category, colour name,
    actor id in the segmentation image, and the slot it fills (None: an extra object)."""

    id: str
    category: str
    color_name: str
    actor_id: int
    slot: int | None = None

    @property
    def name(self) -> str:
        """The instance's name as a prompt writes it: ``glass_cup`` -> "glass cup"."""
        return self.id.replace("_", " ")


def holds_extra_objects(spec: TaskSpec) -> bool:
    """Whether the task's env builds a layout's extra objects beside its slots (the tabletop envs of
    ball_in_box, cup_on_paper, pick_to_bowl and a user's spec-only task).

    The others (ManiSkill's stock tasks, the paper's four tasks, box_in_drawer) build their own
    scene alone, so their trials and shell steps each run on a fresh layout of the task.
    """
    from mani_skill.utils.registration import REGISTERED_ENVS

    from langcompo.sim import drawer, envs, paper_envs  # noqa: F401 - registers the environments

    entry = REGISTERED_ENVS.get(spec.env_id)
    if entry is None:
        return False
    cls, tabletop = entry.cls, envs.LangcompoTabletopEnv
    return issubclass(cls, tabletop) and cls._load_scene is tabletop._load_scene


def slot_description(spec: TaskSpec, k: int, vocabulary: Vocabulary | None = None) -> tuple[str, str]:
    """(category, colour name) of slot ``k``'s object as the spec's prompt describes it ("red cube"),
    for envs that list no instances: the prompt's vocabulary category (else the slot's first) and
    colour ("" if it names none)."""
    vocab = vocabulary or shared_vocabulary()
    slot = spec.slots[k]
    parsed = vocab.parse(slot.prompt)
    if parsed is None:
        return slot.categories[0], slot.colors[0] if slot.colors else ""
    return parsed.category, parsed.colour or (slot.colors[0] if slot.colors else "")


def scene_objects(env: Any) -> list[SceneObject]:
    """Every object of a live env: its listed instances (``objects()``), else the slot actors
    described by the spec's prompts (ManiSkill's stock tasks)."""
    base = env.unwrapped
    slot_ids = [int(a.per_scene_id[0]) for a in base.slot_actors]
    listed = getattr(base, "objects", None)
    if listed is None:
        return [SceneObject(slot.name, *slot_description(base.task_spec, k), slot_ids[k], k)
                for k, slot in enumerate(base.task_spec.slots)]
    out = []
    for inst, actor in listed():
        actor_id = int(actor.per_scene_id[0])
        slot = slot_ids.index(actor_id) if actor_id in slot_ids else None
        out.append(SceneObject(inst.id, inst.category, inst.color_name, actor_id, slot))
    return out


def layout_scene_objects(instances: InstanceSet, slot_ids: Sequence[str],
                         extra_ids: Sequence[str] = ()) -> list[SceneObject]:
    """The objects of a layout's instances (slots first, then extras) with actor ids 1, 2, ...: what
    :func:`scene_objects` gives for its scene, without a simulator."""
    insts: list[ObjectInstance] = [instances[i] for i in (*slot_ids, *extra_ids)]
    return [SceneObject(inst.id, inst.category, inst.color_name, k + 1, k if k < len(slot_ids) else None)
            for k, inst in enumerate(insts)]


def _text(prompt: str) -> str:
    return " ".join(prompt.lower().split())


def _kind_narrowed(words: list[str], candidates: list[SceneObject]) -> list[SceneObject]:
    """The candidates whose instance name holds a kind word of the prompt ("glass" -> the glass cup);
    the category's own name ("cup" in ``glass_cup``) names every candidate, so it never narrows."""
    categories = {c.category for c in candidates}
    kinds = [w for w in words if w not in categories]
    narrowed = [c for c in candidates if any(w in c.id.split("_") for w in kinds)]
    return narrowed or candidates


def named_objects(prompt: str, objects: Sequence[SceneObject], spec: TaskSpec,
                  vocabulary: Vocabulary | None = None) -> list[SceneObject]:
    """The objects of the scene that ``prompt`` names (rules: module docstring); [] when none."""
    vocab = vocabulary or shared_vocabulary()
    text = _text(prompt)
    exact = [o for o in objects if o.name == text]
    if exact:
        return exact
    parsed = vocab.parse(text)
    if parsed is not None:
        candidates = [o for o in objects if parsed.matches(o.category, o.color_name)]
        phrase = text[len(parsed.colour) + 1:] if parsed.colour else text
        if candidates:
            return _kind_narrowed(phrase.split(), candidates)
    for k, slot in enumerate(spec.slots):
        if _text(slot.prompt) == text:
            return [o for o in objects if o.slot == k]
    colour = next((c for c in sorted(vocab.colours, key=len, reverse=True) if text.startswith(c + " ")), None)
    head = text.split()[-1] if text else ""
    return [o for o in objects if (head in o.id.split("_") or head == o.category)
            and (colour is None or o.color_name == colour)]


def named_resolver(env: Any, spec: TaskSpec) -> Callable[[str], list[int]]:
    """prompt -> the actor ids of the env's objects it names (:func:`named_objects`), for the oracle
    segmenter and the judges."""
    objects = scene_objects(env)
    return lambda prompt: [o.actor_id for o in named_objects(prompt, objects, spec)]


def mask_object(mask: np.ndarray, segmentation: np.ndarray,
                objects: Sequence[SceneObject]) -> SceneObject | None:
    """The object that holds most of ``mask``'s pixels (bool [H, W]) in the ground-truth
    ``segmentation`` (int [H, W] actor ids), or None when the mask covers no object."""
    ids = segmentation[mask]
    counts = [(int(np.count_nonzero(ids == o.actor_id)), k) for k, o in enumerate(objects)]
    best, k = max(counts, default=(0, -1))
    return objects[k] if best > 0 else None
