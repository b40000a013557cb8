"""Plain-English instructions to one segmentation prompt per task slot.

``instruction_prompts(spec, "put the red ball in the green box")`` gives ``["red ball", "green box"]``
for ball_in_box: the object that is moved fills the task's ``pick`` slot, the object it goes
into or onto fills the ``place`` slot, in the task's slot order. The parser is a small rule set,
not a language model, because the sentences it serves are short imperative pick-and-place orders:

1. Lower-case, split off punctuation, drop polite filler ("please", "could you", "for me").
2. Every word is either a *function word* (verbs such as put/place/drop/move/set/toss, "pick up",
   pronouns, determiners, conjunctions, prepositions) or part of a noun phrase. Maximal runs of
   the other words are the noun phrases, kept verbatim, so colour and kind words stay ("red mug",
   "playing card").
3. A phrase right after a place preposition (in, into, on, onto, inside, to, on top of) is where
   the object goes; one after a source preposition (from, off, out of) is dropped; any other is the
   object that is moved. This covers "put X in Y", "pick up X and put it in Y", "X goes into Y"
   and the place phrase first ("into Y, put X").
4. Each phrase's head noun is checked against the slot's categories: the vocabulary's phrasings
   (``prompts/vocabulary.yaml``), a few more nouns per category below, the slot's name and its
   default prompt. A head noun none of these know is matched with the shipped sentence encoder
   against the task's category nouns (cosine >= ``ENCODER_MIN_SIMILARITY``, a margin of
   ``ENCODER_MIN_MARGIN`` over the runner-up category), loaded only then.
5. Without a place preposition ("red ball, green box") phrases go to slots by category alone.
   A place slot the sentence does not name gets the task's default prompt ("pick up the cube").

Everything else is refused with an :class:`~langcompo.errors.InstructionError` that says what was
understood: no object named, an object none of the task's slots takes, two objects for one slot,
the moved object named as the target.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from langcompo.errors import InstructionError
from langcompo.sim.spec import SlotSpec, TaskSpec

# Filler removed before parsing: longest phrases first so "would you mind" wins over "would you".
FILLER = (
    "would you please", "could you please", "can you please", "would you mind", "do you mind",
    "i want you to", "i would like you to", "i'd like you to", "id like you to", "i need you to",
    "go ahead and", "make sure to", "be so kind as to", "if you would", "if you could", "if you can",
    "thank you", "hey robot", "for me", "could you", "can you", "would you", "will you", "you should",
    "you can", "let's", "lets", "needs to", "need to", "has to", "have to", "ought to", "is to", "please",
    "kindly", "thanks", "now", "just", "carefully", "gently", "quickly", "slowly", "then", "hey", "ok",
    "okay", "robot", "cheers", "finally", "first",
)
VERBS = {
    "put", "place", "drop", "move", "set", "toss", "throw", "stick", "lay", "carry", "bring", "transfer",
    "take", "grab", "pick", "lift", "get", "stack", "insert", "position", "slide", "deposit", "load", "go",
    "goes", "should", "must", "belongs", "belong", "be", "is", "are", "will", "up", "down", "back", "over",
    "away", "there", "gets", "placed", "placing", "putting", "moving", "dropping", "setting", "tossing",
    "picking", "stacking", "taking", "dropped", "moved", "lowered", "lower", "pop", "open", "pull",
}
DETERMINERS = {"the", "a", "an", "this", "that", "my", "your", "its", "some"}
PRONOUNS = {"it", "them", "him", "her"}
CONJUNCTIONS = {"and", "so", "after", "before", "while", ","}
# Multi-word prepositions are joined to one token (see _tokens) before the single-word ones apply.
PLACE_PREPS = {
    "in", "into", "on", "onto", "inside", "to", "atop", "within", "on_top_of", "inside_of", "in_to", "on_to",
    "into_the_inside_of", "on_the_top_of",
}
SOURCE_PREPS = {"from", "off", "out_of", "off_of", "with"}
JOINED = (
    "into the inside of", "on the top of", "on top of", "inside of", "out of", "off of", "in to", "on to",
)
FUNCTION_WORDS = VERBS | DETERMINERS | PRONOUNS | CONJUNCTIONS | PLACE_PREPS | SOURCE_PREPS

# Nouns per category beyond the vocabulary's phrasings (which are the segmenter's training set):
# the carton and cabinet of box_in_drawer have no vocabulary entry of their own.
EXTRA_NOUNS: dict[str, tuple[str, ...]] = {
    "ball": ("marble",),
    "box": ("basket", "bin", "tray", "crate", "container", "case"),
    "cup": ("mug", "glass", "tumbler", "beaker"),
    "paper": ("sheet", "card", "page", "note", "mat", "napkin"),
    "bowl": ("dish", "basin", "pot"),
    "cube": ("block", "die", "dice", "brick"),
    "cylinder": ("can", "tin", "tube", "canister", "cylinder"),
    "carton": ("box", "carton", "package", "parcel", "packet", "crate"),
    "cabinet": ("drawer", "cabinet", "cupboard", "chest of drawers", "dresser"),
}
ENCODER_MIN_SIMILARITY = 0.5  # all-MiniLM-L6-v2 cosine: "orb"~"sphere" 0.53, "banana"~"ball" 0.40
ENCODER_MIN_MARGIN = 0.05


@dataclass(frozen=True)
class Phrase:
    """A noun phrase of the sentence: its words and its role (``pick``: moved; ``place``: target; ``any``)."""

    words: tuple[str, ...]
    role: str

    @property
    def text(self) -> str:
        return " ".join(self.words)


def instruction_prompts(spec: TaskSpec, text: str) -> list[str]:
    """One prompt per slot of ``spec`` (slot order) for the sentence ``text``; refusals: InstructionError."""
    phrases = parse_phrases(text)
    if not phrases:
        raise InstructionError(f"understood no object in {text.strip()!r}: name what to move and where, "
                               f"e.g. {_example(spec)!r}")
    with_role = any(p.role == "place" for p in phrases)
    assigned = _assign_by_role(spec, phrases, text) if with_role else _assign_by_category(spec, phrases, text)
    prompts = []
    for slot in spec.slots:
        phrase = assigned.get(slot.name)
        if phrase is None:
            if slot.role == "pick":
                named = ", ".join(repr(p.text) for p in phrases)
                raise InstructionError(f"understood {named} in {text.strip()!r} but not which {_kinds(slot)} "
                                       f"to move "
                                       f"(the {slot.name} slot of {spec.name})")
            prompts.append(slot.prompt)
            continue
        prompts.append(_prompt(spec, slot, phrase))
    return prompts


def line_prompts(spec: TaskSpec, line: str) -> list[str]:
    """A typed line (shell, trial script): one comma-separated prompt per slot in slot order, as
    before ("red cube, green cube"), when every part is a bare noun phrase; else a sentence."""
    parts = [p.strip() for p in line.split(",")]
    verbs = VERBS | PLACE_PREPS | SOURCE_PREPS | PRONOUNS
    if len(parts) == len(spec.slots) and all(p and not set(_tokens(p)) & verbs for p in parts):
        return parts
    return instruction_prompts(spec, line)


def parse_phrases(text: str) -> list[Phrase]:
    """The sentence's noun phrases with their roles, in sentence order (duplicates merged)."""
    tokens = _tokens(text)
    phrases: list[Phrase] = []
    words: list[str] = []
    role = pending = "pick"  # pending: the role a phrase starting now gets
    for token in tokens + [","]:
        if token not in FUNCTION_WORDS:
            if not words:
                role = pending
            words.append(token)
            continue
        if words:
            if role != "source":
                phrase = Phrase(tuple(words), role)
                if all(p.words != phrase.words for p in phrases):
                    phrases.append(phrase)
            words = []
        if token in PLACE_PREPS:
            pending = "place"
        elif token in SOURCE_PREPS:
            pending = "source" if token != "with" else "pick"
        elif token in VERBS or token in CONJUNCTIONS:
            pending = "pick"
    return _resolve_one(phrases)


def _tokens(text: str) -> list[str]:
    """Lower-case words with commas as tokens, filler removed and multi-word prepositions joined."""
    cleaned = re.sub(r"[.!?;:]", " ", text.lower().replace("’", "'"))
    cleaned = " " + re.sub(r",", " , ", cleaned) + " "
    cleaned = re.sub(r"\bgr[ae]y\b", "grey", cleaned)
    for phrase in sorted(FILLER, key=len, reverse=True):
        cleaned = re.sub(rf"(?<![\w']){re.escape(phrase)}(?![\w'])", " ", cleaned)
    for phrase in JOINED:
        cleaned = re.sub(rf"\b{phrase}\b", phrase.replace(" ", "_"), cleaned)
    return [w for w in re.sub(r"[^\w,' -]", " ", cleaned).split() if w not in ("'s",)]


def _resolve_one(phrases: list[Phrase]) -> list[Phrase]:
    """"the green one": ``one`` takes the head noun of the sentence's other phrase."""
    heads = [p.words[-1] for p in phrases if p.words[-1] not in ("one", "ones")]
    out = []
    for p in phrases:
        if p.words[-1] in ("one", "ones") and heads:
            p = Phrase(p.words[:-1] + (heads[0],), p.role)
        out.append(p)
    return out


def _assign_by_role(spec: TaskSpec, phrases: list[Phrase], text: str) -> dict[str, Phrase]:
    """Moved phrases to pick slots, target phrases to place slots; categories decide within a role."""
    assigned: dict[str, Phrase] = {}
    for role in ("pick", "place"):
        slots = [s for s in spec.slots if s.role == role]
        for phrase in (p for p in phrases if p.role == role):
            taking = [s for s in slots if _fits(spec, s, phrase)]
            fits = [s for s in taking if s.name not in assigned]
            if taking and not fits:
                raise InstructionError(f"understood {assigned[taking[0].name].text!r} and {phrase.text!r} in "
                                       f"{text.strip()!r} for the one {taking[0].name} slot of {spec.name}: "
                                       f"name one")
            if not fits:
                raise InstructionError(_misfit(spec, phrase, role, text))
            if len(fits) > 1 and len({s.categories for s in fits}) > 1:
                raise InstructionError(f"understood {phrase.text!r} in {text.strip()!r}, which could be "
                                       f"{' or '.join(s.name for s in fits)}")
            assigned[fits[0].name] = phrase
    return assigned


def _assign_by_category(spec: TaskSpec, phrases: list[Phrase], text: str) -> dict[str, Phrase]:
    """No preposition: each phrase to the one slot whose categories take it."""
    assigned: dict[str, Phrase] = {}
    for phrase in phrases:
        fits = [s for s in spec.slots if s.name not in assigned and _fits(spec, s, phrase)]
        if not fits:
            raise InstructionError(f"understood {phrase.text!r} in {text.strip()!r}, which is none of "
                                   f"{spec.name}'s "
                                   f"objects ({', '.join(_kinds(s) for s in spec.slots)})")
        if len(fits) > 1:
            raise InstructionError(f"understood {phrase.text!r} in {text.strip()!r} but not whether it is "
                                   f"moved or "
                                   f"the target: say e.g. {_example(spec)!r}")
        assigned[fits[0].name] = phrase
    return assigned


def _misfit(spec: TaskSpec, phrase: Phrase, role: str, text: str) -> str:
    """The refusal for a phrase its role's slots do not take, naming what it was understood as."""
    what = "the object to move" if role == "pick" else "where it goes"
    other = [s for s in spec.slots if s.role != role and _fits(spec, s, phrase)]
    if other:
        return (f"understood {phrase.text!r} in {text.strip()!r} as {what}, but in {spec.name} the "
                f"{_kinds(other[0])} "
                f"is {'the target' if role == 'pick' else 'what is moved'}: say e.g. {_example(spec)!r}")
    slots = [s for s in spec.slots if s.role == role]
    return (f"understood {phrase.text!r} in {text.strip()!r} as {what}, which is not a "
            f"{' or '.join(_kinds(s) for s in slots)} ({spec.name})")


def _head(phrase: Phrase) -> str:
    """The phrase without its colour words: ``"light blue mug"`` -> ``"mug"``."""
    colours = _colour_words()
    words = [w for w in phrase.words if w not in colours]
    return " ".join(words) or phrase.text


def _nouns(category: str) -> set[str]:
    from langcompo.segment.vocabulary import shared_vocabulary

    vocabulary = shared_vocabulary()
    known = set(vocabulary.train.get(category, ())) | set(vocabulary.held_out.get(category, ()))
    own = {category} if category in vocabulary.train else set()
    return known | set(EXTRA_NOUNS.get(category, ())) | own


def _slot_nouns(slot: SlotSpec) -> set[str]:
    """Every noun the slot answers to: its categories' nouns, its name and its default prompt's head."""
    nouns = {n for c in slot.categories for n in _nouns(c)}
    return nouns | {slot.name.replace("_", " "), _head(Phrase(tuple(slot.prompt.split()), "any"))}


def _known(head: str, nouns: set[str]) -> bool:
    """A suffix of ``head`` is one of ``nouns`` ("tennis ball" ends in "ball")."""
    words = head.split()
    return any(" ".join(words[i:]) in nouns for i in range(len(words)))


def _fits(spec: TaskSpec, slot: SlotSpec, phrase: Phrase) -> bool:
    head = _head(phrase)
    if _known(head, _slot_nouns(slot)):
        return True
    if any(_known(head, _slot_nouns(s)) for s in spec.slots):
        return False
    return _encoder_category(spec, head) in slot.categories


def _encoder_category(spec: TaskSpec, head: str) -> str | None:
    """The task category whose nouns are nearest ``head`` in the sentence encoder, if clearly so."""
    import numpy as np

    categories = sorted({c for s in spec.slots for c in s.categories})
    nouns = [(c, n) for c in categories for n in sorted(_nouns(c))]
    from langcompo.segment.text_encoder import shared_encoder

    encoder = shared_encoder()
    scores = encoder.encode([n for _, n in nouns]) @ encoder.encode([head])[0]  # [N]
    best = {c: max(float(s) for (cc, _), s in zip(nouns, scores) if cc == c) for c in categories}
    ranked = sorted(best.items(), key=lambda kv: -kv[1])
    top, score = ranked[0]
    margin = score - (ranked[1][1] if len(ranked) > 1 else -1.0)
    clear = score >= ENCODER_MIN_SIMILARITY and margin >= ENCODER_MIN_MARGIN and np.isfinite(score)
    return top if clear else None


def _prompt(spec: TaskSpec, slot: SlotSpec, phrase: Phrase) -> str:
    """The phrase itself, or the slot's default prompt when the phrase only names the slot ("the goal")."""
    head = _head(phrase)
    nouns = {n for c in slot.categories for n in _nouns(c)}
    nouns |= {_head(Phrase(tuple(slot.prompt.split()), "any"))}
    if head == slot.name.replace("_", " ") and not _known(head, nouns):
        return slot.prompt
    return phrase.text


def _kinds(slot: SlotSpec) -> str:
    """How a refusal names what a slot takes: "ball", or "cube or ball or cylinder"."""
    return slot.prompt if len(slot.categories) == 1 else " or ".join(slot.categories)


def _example(spec: TaskSpec) -> str:
    pick = next(s for s in spec.slots if s.role == "pick")
    place = next((s for s in spec.slots if s.role == "place"), None)
    return f"put the {pick.prompt} in the {place.prompt}" if place else f"pick up the {pick.prompt}"


@lru_cache(maxsize=1)
def _colour_words() -> frozenset[str]:
    from langcompo.segment.vocabulary import shared_vocabulary

    words = {w for colour in shared_vocabulary().colours for w in colour.split()}
    return frozenset(words | {"dark", "light", "pink", "beige", "silver", "gold", "tan"})
