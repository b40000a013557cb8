"""Plain-English instructions to per-slot prompts, on the sentence set in data/instructions.yaml."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from langcompo.errors import InstructionError, LangcompoError
from langcompo.segment.instruction import instruction_prompts, parse_phrases
from langcompo.sim.spec import load_task

SET = yaml.safe_load((Path(__file__).parent / "data" / "instructions.yaml").read_text())["sentences"]
MAPPED = [s for s in SET if not s.get("refuse")]
REFUSED = [s for s in SET if s.get("refuse")]


def _outcome(entry: dict) -> list[str] | str:
    try:
        return instruction_prompts(load_task(entry["task"]), entry["text"])
    except InstructionError as exc:
        return f"refused: {exc}"


def test_the_set_is_large_and_covers_every_pick_and_place_task() -> None:
    assert len(MAPPED) >= 60
    assert {s["task"] for s in MAPPED} >= {
        "ball_in_box",
        "cup_on_paper",
        "pick_to_bowl",
        "stack_cube",
        "box_in_drawer",
    }


def test_at_least_95_percent_of_the_sentences_map_exactly() -> None:
    wrong = [(s["text"], s["prompts"], got) for s in MAPPED if (got := _outcome(s)) != s["prompts"]]
    share = 1 - len(wrong) / len(MAPPED)
    assert share >= 0.95, wrong


@pytest.mark.parametrize("entry", REFUSED, ids=[s["text"] for s in REFUSED])
def test_refusals_are_one_line_and_say_what_was_understood(entry: dict) -> None:
    with pytest.raises(InstructionError) as info:
        instruction_prompts(load_task(entry["task"]), entry["text"])
    message = str(info.value)
    assert isinstance(info.value, LangcompoError) and "\n" not in message
    assert message.startswith("understood")


def test_colour_and_kind_words_stay_and_roles_follow_the_prepositions() -> None:
    phrases = parse_phrases("Into the light blue bin, please toss the tennis ball")
    assert [(p.text, p.role) for p in phrases] == [("light blue bin", "place"), ("tennis ball", "pick")]
    assert [
        p.text for p in parse_phrases("pick up the red mug from the table and put it on the playing card")
    ] == ["red mug", "playing card"]


def test_slot_order_is_the_tasks_not_the_sentences() -> None:
    assert instruction_prompts(load_task("box_in_drawer"), "put the box in the drawer") == ["drawer", "box"]
    assert instruction_prompts(load_task("ball_in_box"), "into the box, the ball") == ["ball", "box"]


def test_a_typed_line_is_the_comma_form_or_a_sentence() -> None:
    from langcompo.segment.instruction import line_prompts

    stack = load_task("stack_cube")
    assert line_prompts(stack, "red cube, green cube") == ["red cube", "green cube"]  # slot order, as typed
    assert line_prompts(stack, "put the red cube on the green cube") == ["red cube", "green cube"]
    assert line_prompts(load_task("ball_in_box"), "into the box, put the red ball") == ["red ball", "box"]
    with pytest.raises(InstructionError, match="understood no object"):
        line_prompts(load_task("ball_in_box"), "put it there")
