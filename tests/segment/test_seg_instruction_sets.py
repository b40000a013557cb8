"""The instruction parser on the sentence sets of prompts/instructions/ (every shipped task), and
the rules those sets stand for, one sentence each."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from langcompo.errors import InstructionError
from langcompo.segment.instruction import instruction_prompts
from langcompo.sim.spec import load_task

SETS = Path(__file__).resolve().parents[2] / "prompts" / "instructions"
TASKS = sorted(p.stem for p in (SETS.parents[1] / "tasks").glob("*.yaml")
               if not p.stem.startswith("instances"))


def _part(name: str) -> list[dict]:
    return yaml.safe_load((SETS / f"{name}.yaml").read_text())["sentences"]


def _outcome(entry: dict) -> list[str] | str:
    try:
        return instruction_prompts(load_task(entry["task"]), entry["text"])
    except InstructionError as exc:
        return f"refused: {exc}"


def test_the_sets_are_large_and_cover_every_task() -> None:
    dev, heldout = _part("dev"), _part("heldout")
    assert len(dev) + len(heldout) >= 150 and len(heldout) >= 50
    for part in (dev, heldout):
        assert {s["task"] for s in part} == set(TASKS)
        assert sum(bool(s.get("refuse")) for s in part) >= 10
        for s in part:
            if not s.get("refuse"):
                assert len(s["prompts"]) == len(load_task(s["task"]).slots), s


@pytest.mark.parametrize("name", ["dev", "heldout"])
def test_at_least_95_percent_map_right_and_every_refusal_is_refused(name: str) -> None:
    part = _part(name)
    mapped = [s for s in part if not s.get("refuse")]
    wrong = [(s["text"], s["prompts"], got) for s in mapped if (got := _outcome(s)) != s["prompts"]]
    assert 1 - len(wrong) / len(mapped) >= 0.95, wrong
    accepted = [(s["text"], got) for s in part if s.get("refuse") and not isinstance(got := _outcome(s), str)]
    assert not accepted


def test_a_sentence_may_name_every_slot_of_a_multi_step_task() -> None:
    spec = load_task("cube_stacking")
    text = "stack the green cube on the red one, then the blue one on the green"
    assert instruction_prompts(spec, text) == ["red cube", "green cube", "blue cube"]
    assert instruction_prompts(spec, "put the blue block on the green block") == ["red cube", "green block",
                                                                                  "blue block"]


def test_a_task_of_places_alone_takes_go_to_and_reach() -> None:
    spec = load_task("wall_avoidance")
    assert instruction_prompts(spec, "go to the goal") == ["grey wall", "brown wall", "goal"]
    assert instruction_prompts(spec, "reach the orange goal between the walls") == ["grey wall", "brown wall",
                                                                                    "orange goal"]


@pytest.mark.parametrize(("task", "text"), [
    ("ball_in_box", "put the cup in the box"),
    ("cup_on_paper", "put the tennis ball on the paper"),
    ("pick_cube", "move the mug to the goal"),
    ("incline_pick_place", "put the cuboid in the bowl"),
])
def test_an_object_no_slot_takes_is_refused_on_one_line(task: str, text: str) -> None:
    with pytest.raises(InstructionError, match="^understood [^\n]*none of") as info:
        instruction_prompts(load_task(task), text)
    assert "\n" not in str(info.value)


def test_an_instance_named_by_kind_or_colour_keeps_its_naming() -> None:
    paper = load_task("cup_on_paper")
    assert instruction_prompts(paper, "put the glass on the card") == ["glass", "card"]
    assert instruction_prompts(paper, "put the red mug on the paper") == ["red mug", "paper"]
    cups = load_task("cup_stacking")
    assert instruction_prompts(cups, "nest the small red cup in the large blue cup") == ["small red cup",
                                                                                        "large blue cup"]
    assert instruction_prompts(cups, "put the smaller cup in the bigger one") == ["red cup", "blue cup"]


@pytest.mark.parametrize(("task", "text", "says"), [
    ("pick_to_bowl", "put the red one in the bowl", "could be any"),
    ("pick_to_bowl", "put the thing in the bowl", "could be any"),
    ("pick_to_bowl", "drop the object into the bowl", "could be any"),  # the slot's name, of 3 kinds
    ("cube_stacking", "put the cube on the red cube", "could be middle_cube or top_cube"),
    ("cube_stacking", "put the yellow cube on the red cube", "is yellow"),
    ("cup_stacking", "put the blue cup in the red cup", "is blue"),
])
def test_a_phrase_that_picks_no_one_object_is_refused(task: str, text: str, says: str) -> None:
    with pytest.raises(InstructionError, match=says):
        instruction_prompts(load_task(task), text)


def test_role_nouns_give_the_default_prompt_and_verbs_outside_the_tables_are_verbs() -> None:
    assert instruction_prompts(load_task("pick_to_bowl"), "stow the purple can in the container") == [
        "purple can", "bowl"]
    assert instruction_prompts(load_task("pick_cube"), "relocate the cube to the green target") == [
        "cube", "green sphere"]
    bowl = load_task("pick_to_bowl")
    assert instruction_prompts(bowl, "can you put the can in the bowl") == ["can", "bowl"]
