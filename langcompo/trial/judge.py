"""The step judges of trials and the shell: success needs the *named* instance, not its category.

A prompt may name one instance among several of a category ("glass" in a scene of a glass cup and
two mugs). A segmenter that answers with another object of the category, a mask of the blue mug,
makes the robot move the blue mug; judging the category would call that a success. Here a step
succeeds only when the mask of every prompt is an object the prompt names
(:func:`~langcompo.trial.objects.named_objects`, the object holding most of the mask's pixels
in the ground-truth segmentation) and that object is where the task wants it:

- multi-object scenes (:func:`judge_placement`): the pick prompt's object rests placed on the
  place prompt's object after the step and did not before (``placement_success``: in a box or a
  bowl, upright on paper, released and at rest);
- a task's own scene (:func:`judge_own_scene`): the task's own success test passed, and each
  slot's mask is that slot's object (the success test judges the slot objects; a prompt naming
  another object asked for something it does not judge).

Both are functions of what was observed and of the placed pairs, so they are tested without a
simulator; :func:`placed_pairs` reads those from a live env.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from langcompo.trial.objects import SceneObject

TARGET_CATEGORIES = ("box", "bowl", "paper")  # the categories ``placement_success`` can judge
Pair = tuple[str, str]  # (object id, target id)


@dataclass(frozen=True)
class Verdict:
    """A step's success and, for a failure, why (one line; None when it succeeded)."""

    success: bool
    reason: str | None = None


def _named(prompt: str, named: Sequence[SceneObject]) -> str:
    names = ", ".join(o.name for o in named) or "nothing in the scene"
    return f"{prompt!r} names {names}"


def mask_mismatch(prompts: Sequence[str], named: Sequence[Sequence[SceneObject]],
                  segmented: Sequence[SceneObject | None]) -> str | None:
    """Why a mask is not an object its prompt names (the first such prompt), or None when all are."""
    for prompt, wanted, got in zip(prompts, named, segmented):
        if got is None:
            return f"the mask of {prompt!r} covers no object"
        if got.id not in {o.id for o in wanted}:
            return f"the mask of {prompt!r} is the {got.name}, but {_named(prompt, wanted)}"
    return None


def judge_placement(prompts: Sequence[str], named: Sequence[Sequence[SceneObject]],
                    segmented: Sequence[SceneObject | None], pick: int, place: int,
                    placed_before: set[Pair], placed_after: set[Pair]) -> Verdict:
    """A multi-object step: every mask is a named object, and the pick mask's object went from not
    placed to placed on the place mask's object.

    ``named[i]``: the objects prompt i names; ``segmented[i]``: the object its mask is;
    ``placed_*``: the (object, target) id pairs placed before and after the step.
    """
    mismatch = mask_mismatch(prompts, named, segmented)
    if mismatch is not None:
        return Verdict(False, mismatch)
    obj, target = segmented[pick], segmented[place]
    pair = (obj.id, target.id)
    if pair in placed_before:
        return Verdict(False, f"the {obj.name} was already on the {target.name} before the step")
    if pair not in placed_after:
        return Verdict(False, f"the {obj.name} is not placed on the {target.name}")
    return Verdict(True)


def judge_own_scene(prompts: Sequence[str], named: Sequence[Sequence[SceneObject]],
                    segmented: Sequence[SceneObject | None], slot_objects: Sequence[SceneObject],
                    task_success: bool) -> Verdict:
    """A step on the task's own scene: each prompt names its slot's object, each mask is it, and the
    task's own success test passed."""
    for prompt, wanted, slot_object in zip(prompts, named, slot_objects):
        if slot_object.id not in {o.id for o in wanted}:
            return Verdict(False, f"{_named(prompt, wanted)}, not the {slot_object.name} the task moves")
    mismatch = mask_mismatch(prompts, named, segmented)
    if mismatch is not None:
        return Verdict(False, mismatch)
    for prompt, got, slot_object in zip(prompts, segmented, slot_objects):
        if got.id != slot_object.id:  # a prompt naming several objects, its mask another one
            return Verdict(False, f"the mask of {prompt!r} is the {got.name}, not the {slot_object.name}")
    return Verdict(True) if task_success else Verdict(False, "the task's success test failed")


def placed_pairs(env: Any, objects: Sequence[SceneObject]) -> set[Pair]:
    """The (object, target) id pairs of the env whose object rests placed on the target right now
    (targets: boxes, bowls, paper; the env's ``placement_success``)."""
    base = env.unwrapped
    by_id = {int(a.per_scene_id[0]): (inst, a) for inst, a in base.objects()}
    pairs = set()
    for target in objects:
        if target.category not in TARGET_CATEGORIES:
            continue
        ti, ta = by_id[target.actor_id]
        for obj in objects:
            if obj.id == target.id:
                continue
            oi, oa = by_id[obj.actor_id]
            if bool(base.placement_success(oa, oi, ta, ti)["success"][0]):
                pairs.add((obj.id, target.id))
    return pairs
