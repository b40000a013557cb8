"""The instruction parser's lexicon: each category's nouns, the task's instance names, colour words,
and the sentence encoder's reading of a noun no table holds.

The nouns of a category are the prompt vocabulary's phrasings (``prompts/vocabulary.yaml``),
:data:`~langcompo.segment.instruction_words.EXTRA_NOUNS` and the category's own name.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from langcompo.errors import LangcompoError
from langcompo.segment.instruction_words import COLOUR_EXTRAS, EXTRA_NOUNS
from langcompo.sim.spec import SlotSpec, TaskSpec

ENCODER_MIN_SIMILARITY = 0.5  # all-MiniLM-L6-v2 cosine: "orb"~"sphere" 0.53, "banana"~"ball" 0.40
ENCODER_MIN_MARGIN = 0.05


def colour_of(text: str) -> str:
    colours = colour_words()
    return " ".join(w for w in text.split() if w in colours)


def strip_colour(text: str) -> str:
    colours = colour_words()
    return " ".join(w for w in text.split() if w not in colours) or text


@lru_cache(maxsize=None)
def nouns_of(category: str) -> frozenset[str]:
    """The nouns of a category: the vocabulary's phrasings, :data:`EXTRA_NOUNS` and its own name."""
    from langcompo.segment.vocabulary import shared_vocabulary

    vocabulary = shared_vocabulary()
    known = set(vocabulary.train.get(category, ())) | set(vocabulary.held_out.get(category, ()))
    return frozenset(known | set(EXTRA_NOUNS.get(category, ())) | {category})


@lru_cache(maxsize=1)
def known_categories() -> tuple[str, ...]:
    """Every category the parser knows nouns for: the vocabulary's and :data:`EXTRA_NOUNS`'."""
    from langcompo.segment.vocabulary import shared_vocabulary

    return tuple(sorted(set(shared_vocabulary().categories) | set(EXTRA_NOUNS)))


@lru_cache(maxsize=1)
def all_nouns() -> frozenset[str]:
    return frozenset(n for c in known_categories() for n in nouns_of(c))


def category_nouns(slot: SlotSpec) -> set[str]:
    return {n for c in slot.categories for n in nouns_of(c)}


def slot_nouns(slot: SlotSpec) -> set[str]:
    """Every noun the slot answers to: its categories' nouns, its name and its default prompt's head."""
    return category_nouns(slot) | {slot.name.replace("_", " "), strip_colour(slot.prompt)}


def known(head: str, nouns: set[str] | frozenset[str]) -> bool:
    """A suffix of ``head`` is one of ``nouns`` ("tennis ball" ends in "ball")."""
    words = head.split()
    return any(" ".join(words[i:]) in nouns for i in range(len(words)))


@lru_cache(maxsize=4096)
def encoder_category(head: str) -> str | None:
    """The category whose nouns are nearest ``head`` in the sentence encoder, if clearly so."""
    import numpy as np

    from langcompo.segment.text_encoder import shared_encoder

    pairs = [(c, n) for c in known_categories() for n in sorted(nouns_of(c))]
    encoder = shared_encoder()
    scores = encoder.encode([n for _, n in pairs]) @ encoder.encode([head])[0]  # [N]
    best: dict[str, float] = {}
    for (category, _), score in zip(pairs, scores):
        best[category] = max(best.get(category, -1.0), float(score))
    ranked = sorted(best.items(), key=lambda kv: -kv[1])
    (top, score), runner_up = ranked[0], ranked[1][1] if len(ranked) > 1 else -1.0
    clear = np.isfinite(score) and score >= ENCODER_MIN_SIMILARITY and score - runner_up >= ENCODER_MIN_MARGIN
    return top if clear else None


@lru_cache(maxsize=32)
def instance_names_in(path: Path) -> dict[str, str]:
    from langcompo.sim.objects import load_instances

    try:
        instances = load_instances(path).instances
    except LangcompoError:
        return {}
    return {i.id.replace("_", " "): i.category for i in instances.values()}


def instance_names(spec: TaskSpec) -> dict[str, str]:
    """Instance name ("small red cup") -> category, for the instances of the task's own categories."""
    categories = {c for s in spec.slots for c in s.categories}
    names = instance_names_in(spec.instances_path())
    return {n: c for n, c in names.items() if c in categories}


@lru_cache(maxsize=1)
def colour_words() -> frozenset[str]:
    from langcompo.segment.vocabulary import shared_vocabulary

    words = {w for colour in shared_vocabulary().colours for w in colour.split()}
    return frozenset(words | COLOUR_EXTRAS)


def singular(head: str) -> str | None:
    """``head`` as one object where it is the plural of a known noun ("cubes", "boxes"), else None."""
    nouns = all_nouns()
    if known(head, nouns):
        return None
    for cut in ("es", "s"):
        if head.endswith(cut) and known(head[: -len(cut)], nouns):
            return head[: -len(cut)]
    return None


def ends_with(head: str, tail: str) -> bool:
    """Whether the words of ``tail`` end ``head`` ("tennis ball" ends with "ball")."""
    words, end = head.split(), tail.split()
    return bool(end) and words[-len(end):] == end


def with_colour(colour: str, head: str) -> str:
    return f"{colour} {head}" if colour else head
