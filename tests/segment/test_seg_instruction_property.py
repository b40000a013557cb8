"""No text gives a traceback: every input to the instruction parser, on every shipped task, maps to
one prompt per slot or is refused with the one-line InstructionError."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from langcompo.errors import InstructionError, LangcompoError
from langcompo.segment.instruction import MAX_WORDS, instruction_prompts, line_prompts
from langcompo.sim.spec import TaskSpec, available_tasks, load_task, task_dirs

TASKS = sorted({p.stem for p in task_dirs()[0].glob("*.yaml") if not p.stem.startswith("instances")})

# Words the parser treats specially, so that garbled sentences reach its rules and not only the
# "no object" refusal: verbs, prepositions, pronouns, colours, nouns of every kind of slot.
WORDS = (
    "put place move the a red green blue grey brown yellow it one ones in into on onto to from off "
    "through between past and then , . ; ? ! please could you can can't ball box cup mug glass paper bowl "
    "cube cubes block can cylinder drawer carton cuboid platform wall walls goal target marker container "
    "small large bigger other top of on_top_of reach go touch stack open both three gripper thing object "
    "zorblax flibber xyzzy étagère 立方体 🙂"
).split()

texts = st.one_of(
    st.text(max_size=80),  # random unicode, the empty string included
    st.lists(st.sampled_from(WORDS), max_size=14).map(" ".join),  # garbled sentences of known words
    st.lists(st.sampled_from(WORDS), min_size=MAX_WORDS - 2, max_size=MAX_WORDS + 40).map(" ".join),
    st.text(alphabet=st.characters(codec="utf-8"), min_size=300, max_size=3000),  # very long
    st.sampled_from(["", " ", "\n", "\t\t", ",,,", "the", "one", "it", "of", "'s", "-", "_", "put", "\x00"]),
)


@lru_cache(maxsize=None)
def _spec(task: str) -> TaskSpec:
    return load_task(task)


def _check(spec: TaskSpec, call: Callable[[TaskSpec, str], list[str]], text: str) -> None:
    try:
        prompts = call(spec, text)
    except InstructionError as exc:
        message = str(exc)
        assert isinstance(exc, LangcompoError) and message and "\n" not in message and "\r" not in message
        return
    assert len(prompts) == len(spec.slots), (text, prompts)
    assert all(isinstance(p, str) and p.strip() and "\n" not in p for p in prompts), (text, prompts)


def test_every_shipped_task_is_covered() -> None:
    assert len(TASKS) >= 13 and set(TASKS) <= set(available_tasks())


@pytest.mark.parametrize("task", TASKS)
@settings(max_examples=40, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=texts)
def test_any_text_maps_or_is_refused_on_one_line(task: str, text: str) -> None:
    spec = _spec(task)
    _check(spec, instruction_prompts, text)
    _check(spec, line_prompts, text)


@pytest.mark.parametrize(("task", "text"), [
    ("incline_pick_place", "put the zorblax on the platform"),
    ("incline_pick_place", "place the cuboid on the flibbertigibbet"),
    ("wall_avoidance", "reach the shiny thingamajig"),
    ("wall_avoidance", "go to the orb"),
])
def test_nouns_no_table_knows_go_to_the_encoder_without_a_crash(task: str, text: str) -> None:
    """Categories without vocabulary phrasings (platform, wall, goal) once left the encoder no noun
    to compare with."""
    _check(load_task(task), instruction_prompts, text)
