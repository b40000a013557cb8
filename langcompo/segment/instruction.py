"""Plain-English instructions to one segmentation prompt per task slot.

``instruction_prompts(spec, "put the red ball in the green box")`` gives ``["red ball", "green box"]``
for ball_in_box: the object that is moved fills the task's ``pick`` slot, the object it goes
into or onto fills the ``place`` slot, in the task's slot order. The parser is a small rule set,
not a language model, because the sentences it serves are short imperative orders (spaCy's small
English tagger, tried for finding the verbs, read the noun of "the purple can" as a modal):

1. Lower-case, split off punctuation, drop polite filler ("please", "could you", "for me").
2. Every word is either a *function word* (verbs, pronouns, determiners, conjunctions,
   prepositions, words for the robot or the way it goes: :mod:`~langcompo.segment.instruction_words`)
   or part of a noun phrase. A verb the tables lack is known by its place: the first word of a
   clause followed by a determiner, pronoun, colour or preposition ("stow the box", "head to").
   Maximal runs of the other words are the noun phrases, kept verbatim ("red mug", "sheet of paper").
3. A phrase after a place preposition (in, onto, to, on top of) is where something goes; after a
   source preposition (from, off) it is dropped; after a route preposition (through, between,
   avoiding) or an opening verb ("open the drawer") it is placed by its kind alone; any other is
   what is moved. A sentence without any place preposition ("red ball, green box") and a task
   whose slots are all places (wall_avoidance: "reach the goal") place every phrase by kind.
4. Each phrase is read as a noun of a category (the vocabulary's phrasings, ``prompts/vocabulary.yaml``,
   and :data:`~langcompo.segment.instruction_words.EXTRA_NOUNS`), a task's instance name ("small red
   cup"), a slot's name ("the large cup"), a role noun ("the target"), a pronoun ("the red one", "the
   green"), a plural naming several slots ("the walls") or a generic object ("the thing"). A noun no
   table knows is matched with the shipped sentence encoder against every category's nouns.
5. A slot takes a phrase of its categories, in its role (a place phrase may fill a pick slot of a
   task with several: cube_stacking's green cube is moved, then built on), and of one of its colours
   where the spec lists them. Slots the sentence leaves unnamed get their default prompts, as long
   as it names something the task moves.

The prompt keeps the user's words, so the segmenter can pick the instance they name ("the glass",
"the red mug"). Where those words name the slot but not what it looks like (a role noun, the slot's
name, a plural, a pronoun without antecedent) the slot's default prompt is used, with the phrase's
colour in place of its own ("the red goal"). Where two slots share a category, a phrase without a
colour takes its slot's default colour, since a bare "cube" cannot tell them apart.

Everything else is refused with a one-line :class:`~langcompo.errors.InstructionError` that says what
was understood: no object named, an object no slot takes, two objects for one slot, the moved object
named as the target, a colour none of the slot's objects has, a phrase that could be several objects.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from langcompo.errors import InstructionError
from langcompo.segment.instruction_words import (
    CONJUNCTIONS,
    DETERMINERS,
    FILLER,
    IGNORED,
    JOINED,
    OBJECT_NOUNS,
    OPEN_VERBS,
    PLACE_PREPS,
    PRONOUN_HEADS,
    PRONOUNS,
    ROLE_NOUNS,
    ROUTE_PREPS,
    SIZE_SYNONYMS,
    SOURCE_PREPS,
    VERBS,
)
from langcompo.segment.lexicon import (
    all_nouns,
    category_nouns,
    colour_of,
    colour_words,
    encoder_category,
    ends_with,
    instance_names,
    known,
    singular,
    slot_nouns,
    strip_colour,
    with_colour,
)
from langcompo.sim.spec import SlotSpec, TaskSpec

__all__ = ["InstructionError", "Phrase", "instruction_prompts", "line_prompts", "parse_phrases"]

FUNCTION_WORDS = (VERBS | DETERMINERS | PRONOUNS | CONJUNCTIONS | PLACE_PREPS | SOURCE_PREPS | ROUTE_PREPS
                  | IGNORED)
MAX_WORDS = 60  # longer texts are no instruction: refused before parsing
MAX_CHARS = 1000


@dataclass(frozen=True)
class Phrase:
    """A noun phrase of the sentence: its words and its role (``pick``: moved; ``place``: target;
    ``any``: placed by its kind alone)."""

    words: tuple[str, ...]
    role: str

    @property
    def text(self) -> str:
        return " ".join(self.words)


@dataclass(frozen=True)
class Reading:
    """What a phrase names. ``kind``: ``noun`` (an object's own noun), ``instance`` (an instance name),
    ``name`` (a slot's name), ``role`` (a role noun), ``pronoun`` ("the red one", "the green"),
    ``plural`` ("the walls") or ``generic`` ("the thing"). ``colour``: its colour words;
    ``head``: its other words ("tennis ball"), singular for a plural."""

    phrase: Phrase
    kind: str
    colour: str
    head: str
    slot: str | None = None  # the slot a ``name`` reading names


Assigned = dict[str, list[Reading]]  # slot name -> the readings it holds


# ---------------------------------------------------------------------------------------------
# Entry points


def instruction_prompts(spec: TaskSpec, text: str) -> list[str]:
    """One prompt per slot of ``spec`` (slot order) for the sentence ``text``; refusals: InstructionError."""
    phrases = parse_phrases(text)
    if not phrases:
        raise InstructionError(f"understood no object in {_quote(text)}: name what to move and where, "
                               f"e.g. {_example(spec)!r}")
    readings = [_read(spec, p) for p in phrases]
    assigned = _assign(spec, readings, text)
    _require_moved(spec, assigned, readings, text)
    return [_prompt(spec, slot, assigned.get(slot.name), readings, text) for slot in spec.slots]


def line_prompts(spec: TaskSpec, line: str) -> list[str]:
    """A typed line (shell, trial script): one comma-separated prompt per slot in slot order, as
    before ("red cube, green cube"), when every part is a bare noun phrase; else a sentence."""
    parts = [" ".join(p.split()) for p in line.split(",")]
    verbs = VERBS | PLACE_PREPS | SOURCE_PREPS | PRONOUNS
    if len(parts) == len(spec.slots) and all(p and not set(_tokens(p)) & verbs for p in parts):
        return parts
    return instruction_prompts(spec, line)


def parse_phrases(text: str) -> list[Phrase]:
    """The sentence's noun phrases with their roles, in sentence order (repeats in one role merged)."""
    if len(text) > MAX_CHARS:
        raise InstructionError(f"understood no instruction in a text of {len(text)} characters "
                               f"(an instruction has at most {MAX_CHARS})")
    tokens = _tokens(text)
    if len(tokens) > MAX_WORDS:
        raise InstructionError(f"understood no instruction in a text of {len(tokens)} words "
                               f"(an instruction has at most {MAX_WORDS})")
    phrases: list[Phrase] = []
    words: list[str] = []
    role = pending = "pick"  # pending: the role a phrase starting now gets
    for i, token in enumerate([*tokens, ","]):
        if token not in FUNCTION_WORDS and not _is_verb(tokens, i):
            if not words:
                role = pending
            words.append(token)
            continue
        words = _trim(words)
        if words and role != "source":
            phrase = Phrase(tuple(words), role)
            if phrase not in phrases:
                phrases.append(phrase)
        words = []
        pending = _next_role(token, pending)
    return phrases


# ---------------------------------------------------------------------------------------------
# Words and phrases


def _tokens(text: str) -> list[str]:
    """Lower-case words with commas as tokens, filler removed and multi-word prepositions joined."""
    cleaned = text.lower().replace("’", "'").replace("‘", "'")
    cleaned = re.sub(r"[.!?;:()\[\]\"]", " , ", cleaned)
    cleaned = " " + re.sub(r",", " , ", cleaned) + " "
    cleaned = re.sub(r"\bgr[ae]y\b", "grey", cleaned)
    for phrase in _FILLER_BY_LENGTH:
        cleaned = re.sub(rf"(?<![\w']){re.escape(phrase)}(?![\w'])", " ", cleaned)
    for phrase in JOINED:
        cleaned = re.sub(rf"\b{re.escape(phrase)}\b", phrase.replace(" ", "_"), cleaned)
    words = re.sub(r"'s\b", " ", re.sub(r"[^\w,' -]", " ", cleaned)).split()
    return _squeeze_commas([w.strip("'-") for w in words if w.strip("'-")])


_FILLER_BY_LENGTH = tuple(sorted(FILLER, key=len, reverse=True))


def _squeeze_commas(tokens: list[str]) -> list[str]:
    """Runs of commas (a sentence's full stop then a comma) as one; none at the ends."""
    out: list[str] = []
    for token in tokens:
        if token == "," and (not out or out[-1] == ","):
            continue
        out.append(token)
    return out[:-1] if out and out[-1] == "," else out


def _trim(words: list[str]) -> list[str]:
    """A phrase without a dangling "of" ("the opening of the wall" leaves "of" before "the")."""
    while words and words[0] in ("of", "'"):
        words = words[1:]
    while words and words[-1] in ("of", "'"):
        words = words[:-1]
    return words


def _is_verb(tokens: list[str], i: int) -> bool:
    """A word not in the verb table that is still a verb: the first of a clause, followed by a
    determiner, pronoun, colour, size word or preposition ("stow the box", "head to the goal"), and
    not itself an object's noun where a preposition follows ("can in the bowl")."""
    if i >= len(tokens) or (i > 0 and tokens[i - 1] not in CONJUNCTIONS):
        return False
    word, after = tokens[i], tokens[i + 1] if i + 1 < len(tokens) else ""
    if word in colour_words() or word in SIZE_SYNONYMS or word in FUNCTION_WORDS:
        return False
    if after in DETERMINERS or after in PRONOUNS or after in colour_words() or after in SIZE_SYNONYMS:
        return True
    preposition = after in PLACE_PREPS or after in ROUTE_PREPS or after in SOURCE_PREPS
    return preposition and not known(word, all_nouns()) and word not in ROLE_NOUNS | OBJECT_NOUNS


def _next_role(token: str, pending: str) -> str:
    """The role of the next phrase after the function word ``token``."""
    if token in PLACE_PREPS:
        return "place"
    if token in SOURCE_PREPS:
        return "source" if token != "with" else "pick"
    if token in ROUTE_PREPS:
        return "any"
    if token in OPEN_VERBS:
        return "any"
    if token in DETERMINERS or token in PRONOUNS or token in IGNORED:
        return pending
    return "pick"  # a verb, a conjunction, a comma


def _read(spec: TaskSpec, phrase: Phrase) -> Reading:
    """What ``phrase`` names (see :class:`Reading`)."""
    colours = colour_words()
    colour = " ".join(w for w in phrase.words if w in colours)
    rest = [w for w in phrase.words if w not in colours]
    if phrase.text in instance_names(spec):
        return Reading(phrase, "instance", colour, " ".join(rest))
    slot = _named_slot(spec, rest)
    if slot is not None:
        return Reading(phrase, "name", colour, " ".join(rest), slot.name)
    if not rest or rest[-1] in PRONOUN_HEADS:
        return Reading(phrase, "pronoun", colour, " ".join(rest[:-1]) if rest else "")
    head = " ".join(rest)
    if rest[-1] in OBJECT_NOUNS:
        return Reading(phrase, "generic", colour, head)
    one = singular(head)
    if one is not None:
        return Reading(phrase, "plural", colour, one)
    return Reading(phrase, "role" if rest[-1] in ROLE_NOUNS else "noun", colour, head)


def _named_slot(spec: TaskSpec, rest: list[str]) -> SlotSpec | None:
    """The slot whose name the words are, size words read alike ("bigger one" for large_cup)."""
    words = [SIZE_SYNONYMS.get(w, w) for w in rest]
    for slot in spec.slots:
        name = slot.name.split("_")
        if words == name and " ".join(rest) not in category_nouns(slot):  # "sphere" is a ball noun
            return slot
        sized = name[0] in SIZE_SYNONYMS.values() and len(words) == 2 and words[0] == name[0]
        if sized and (words[1] in PRONOUN_HEADS or known(words[1], slot_nouns(slot))):
            return slot
    return None


# ---------------------------------------------------------------------------------------------
# Slots


def _assign(spec: TaskSpec, readings: list[Reading], text: str) -> Assigned:
    """Slot name -> the readings it takes (several when they name one object: "the green cube" ...
    "the green")."""
    all_places = all(s.role == "place" for s in spec.slots)
    by_kind = all_places or not any(r.phrase.role == "place" for r in readings)
    assigned: Assigned = {}
    for reading in readings:
        role = "any" if by_kind else reading.phrase.role
        if reading.kind == "plural":
            for slot in _plural_slots(spec, reading, assigned, text):
                assigned[slot.name] = [reading]
            continue
        slot = _choose(spec, reading, role, assigned, text)
        held = assigned.setdefault(slot.name, [])
        if any(not _same_object(reading, other) for other in held):
            raise InstructionError(f"understood {held[0].phrase.text!r} and {reading.phrase.text!r} in "
                                   f"{_quote(text)} for the one {slot.name} slot of {spec.name}: name one")
        held.append(reading)
    return assigned


def _choose(spec: TaskSpec, reading: Reading, role: str, assigned: Assigned, text: str) -> SlotSpec:
    """The one slot that takes ``reading`` in ``role``, or a refusal that says why none or several do."""
    taking = [s for s in spec.slots if _takes(spec, s, reading)]
    if not taking:
        raise InstructionError(_not_taken(spec, reading, text))
    in_role = [s for s in taking if _role_fits(spec, s, role)]
    if not in_role:
        raise InstructionError(_misfit(spec, reading, role, text))
    coloured = [s for s in in_role if _colour_fits(s, reading.colour)]
    if not coloured:
        raise InstructionError(f"understood {reading.phrase.text!r} in {_quote(text)}, but no "
                               f"{_kinds(in_role[0])} of {spec.name} is {reading.colour} "
                               f"({' or '.join(c for s in in_role for c in s.colors)})")
    best = _prefer(coloured, reading, assigned)
    if len(best) > 1:
        raise InstructionError(f"understood {reading.phrase.text!r} in {_quote(text)}, which could be "
                               f"{' or '.join(s.name for s in best)} of {spec.name}: say which "
                               f"(e.g. by colour: {', '.join(s.prompt for s in best)})")
    return best[0]


def _prefer(slots: list[SlotSpec], reading: Reading, assigned: Assigned) -> list[SlotSpec]:
    """Among several slots that take ``reading``: one already holding the same object (a colour or
    pronoun naming it again), one that knows a role noun as its own noun ("the goal" of
    wall_avoidance) or is named goal, else the free ones."""
    if len(slots) == 1:
        return slots
    again = [s for s in slots if assigned.get(s.name)
             and all(_same_object(reading, r) for r in assigned[s.name])]
    if again and (reading.colour or reading.kind == "pronoun"):
        return again
    if reading.kind == "role":
        own = [s for s in slots if known(reading.head, category_nouns(s))]
        goal = [s for s in slots if "goal" in s.name or "goal" in s.categories]
        for tier in (own, goal):
            if tier:
                return tier
    free = [s for s in slots if not assigned.get(s.name)]
    return free or slots


def _plural_slots(spec: TaskSpec, reading: Reading, assigned: Assigned, text: str) -> list[SlotSpec]:
    """The free slots a plural names ("the walls": both walls), of its colour if it has one."""
    one = Reading(reading.phrase, "noun", reading.colour, reading.head)
    slots = [s for s in spec.slots if _takes(spec, s, one) and _colour_fits(s, reading.colour)]
    if not slots:
        raise InstructionError(_not_taken(spec, one, text))
    return [s for s in slots if s.name not in assigned]


def _takes(spec: TaskSpec, slot: SlotSpec, reading: Reading) -> bool:
    """Whether ``slot`` can hold what ``reading`` names, whatever its role."""
    if reading.kind == "name":
        return reading.slot == slot.name
    if reading.kind == "instance":
        return instance_names(spec)[reading.phrase.text] in slot.categories
    if reading.kind == "pronoun":
        return True
    if reading.kind == "generic":
        return slot.role == "pick" or all(s.role == "place" for s in spec.slots)
    if known(reading.head, slot_nouns(slot)):
        return True
    if reading.kind == "role":
        return slot.role == "place"
    if any(known(reading.head, slot_nouns(s)) for s in spec.slots) or known(reading.head, all_nouns()):
        return False
    return encoder_category(reading.head) in slot.categories


def _role_fits(spec: TaskSpec, slot: SlotSpec, role: str) -> bool:
    """A moved phrase fills a pick slot; a target fills a place slot, or a pick slot of a task that
    moves several objects (each later one is put on an earlier one)."""
    if role in ("any", "pick"):
        return role == "any" or slot.role == "pick"
    return slot.role == "place" or sum(s.role == "pick" for s in spec.slots) > 1


def _colour_fits(slot: SlotSpec, colour: str) -> bool:
    return not colour or not slot.colors or any(c in colour.split() or c == colour for c in slot.colors)


def _same_object(a: Reading, b: Reading) -> bool:
    """Whether two readings for one slot name one object: no clashing colours, and one colour for
    both, or nouns one of which ends the other ("ball", "tennis ball"), or one of them a pronoun, role
    noun, slot name or generic noun ("the green cube" ... "the green", "the red block" ... "it")."""
    if a.colour and b.colour:
        return a.colour == b.colour
    loose = {"pronoun", "role", "name", "generic"}
    return ends_with(a.head, b.head) or ends_with(b.head, a.head) or a.kind in loose or b.kind in loose


def _require_moved(spec: TaskSpec, assigned: Assigned, readings: list[Reading], text: str) -> None:
    """A task that moves something must be told what: some pick slot must be named."""
    picks = [s for s in spec.slots if s.role == "pick"]
    if picks and not any(s.name in assigned for s in picks):
        named = ", ".join(repr(r.phrase.text) for r in readings)
        raise InstructionError(f"understood {named} in {_quote(text)} but not which {_kinds(picks[0])} "
                               f"to move (the {picks[0].name} slot of {spec.name})")


# ---------------------------------------------------------------------------------------------
# Prompts


def _prompt(spec: TaskSpec, slot: SlotSpec, held: list[Reading] | None, readings: list[Reading],
            text: str) -> str:
    """The slot's prompt from the readings it holds (the most specific one), or its default."""
    if not held:
        return slot.prompt
    reading = max(held, key=_specificity)
    colour = reading.colour or next((r.colour for r in held if r.colour), "")
    if reading.kind == "instance":
        return reading.phrase.text
    own_noun = reading.kind == "noun" or (
        reading.kind == "role" and known(reading.head, category_nouns(slot)))
    if own_noun:
        words = reading.phrase.text
    elif reading.kind == "pronoun":
        words = with_colour(colour, _antecedent(spec, slot, readings, reading, text))
    elif reading.kind in ("generic", "name") and len(slot.categories) > 1:
        raise _ambiguous(spec, slot, reading, text)  # "the object" of pick_to_bowl: cube, ball or can?
    else:  # a role noun, the slot's name, a plural, a generic noun: what the slot is by default
        words = with_colour(colour, strip_colour(slot.prompt)) if colour else slot.prompt
    return _shared_colour(spec, slot, words)


def _specificity(reading: Reading) -> int:
    return {"instance": 4, "noun": 3, "name": 2, "role": 1}.get(reading.kind, 0) * 2 + bool(reading.colour)


def _antecedent(spec: TaskSpec, slot: SlotSpec, readings: list[Reading], reading: Reading, text: str) -> str:
    """The noun "one" stands for: the sentence's noun of the slot's kind, else the slot's default."""
    nouns = [r.head for r in readings
             if r.kind in ("noun", "instance") and known(r.head, category_nouns(slot))]
    if nouns:
        return nouns[0]
    if len(slot.categories) > 1:
        raise _ambiguous(spec, slot, reading, text)
    return strip_colour(slot.prompt)


def _shared_colour(spec: TaskSpec, slot: SlotSpec, words: str) -> str:
    """``words`` with the slot's default colour in front where another slot shares its category and
    ``words`` has no colour of its own: a bare "cube" could be either cube."""
    shared = any(set(s.categories) & set(slot.categories) for s in spec.slots if s is not slot)
    default = colour_of(slot.prompt)
    if shared and default and not colour_of(words):
        return f"{default} {words}"
    return words


# ---------------------------------------------------------------------------------------------
# Refusals


def _quote(text: str, limit: int = 80) -> str:
    """The sentence on one line for a message, cut to ``limit`` characters."""
    one_line = " ".join(text.split())
    return repr(one_line if len(one_line) <= limit else one_line[: limit - 3] + "...")


def _not_taken(spec: TaskSpec, reading: Reading, text: str) -> str:
    return (f"understood {reading.phrase.text!r} in {_quote(text)}, which is none of {spec.name}'s objects "
            f"({', '.join(_kinds(s) for s in spec.slots)})")


def _misfit(spec: TaskSpec, reading: Reading, role: str, text: str) -> str:
    """The refusal for a phrase its role's slots do not take, naming what it was understood as."""
    what = "the object to move" if role == "pick" else "where it goes"
    other = [s for s in spec.slots if _takes(spec, s, reading)]
    return (f"understood {reading.phrase.text!r} in {_quote(text)} as {what}, but in {spec.name} the "
            f"{_kinds(other[0])} is {'the target' if role == 'pick' else 'what is moved'}: "
            f"say e.g. {_example(spec)!r}")


def _ambiguous(spec: TaskSpec, slot: SlotSpec, reading: Reading, text: str) -> InstructionError:
    return InstructionError(f"understood {reading.phrase.text!r} in {_quote(text)}, which could be any "
                            f"{_kinds(slot)} ({slot.name} of {spec.name}): name which")


def _kinds(slot: SlotSpec) -> str:
    """How a refusal names what a slot takes: "ball", or "cube or ball or cylinder"."""
    return slot.prompt if len(slot.categories) == 1 else " or ".join(slot.categories)


def _example(spec: TaskSpec) -> str:
    pick = next((s for s in spec.slots if s.role == "pick"), None)
    place = next((s for s in reversed(spec.slots) if s.role == "place"), None)
    if pick is None:
        return f"go to the {place.prompt}" if place else "go to the goal"
    return f"put the {pick.prompt} in the {place.prompt}" if place else f"pick up the {pick.prompt}"
