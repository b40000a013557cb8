"""The prompt vocabulary: phrasings per category (train vs held out) and colour words.

The paper (Sec. V, real-world Tasks 2-3) prompts a language segmenter with category nouns ("ball",
"box", "cup", "rectangle paper") and with instance descriptions ("tennis ball", "blue ball", "glass
cup", "mug"). The embedded segmenter learns that mapping from a vocabulary: a prompt is an optional
colour word followed by a phrasing of a category. ``prompts/vocabulary.yaml`` holds it; held-out
phrasings are never trained on and measure generalisation over wordings.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml

from langcompo.errors import LangcompoError
from langcompo.resources import vocabulary_file

DEFAULT_VOCABULARY = vocabulary_file()


@dataclass(frozen=True)
class PromptSpec:
    """What a prompt refers to: every object of ``category``, restricted to ``colour`` if given."""

    text: str
    category: str
    colour: str | None = None

    def matches(self, category: str, colour: str) -> bool:
        return category == self.category and (self.colour is None or colour == self.colour)


@dataclass(frozen=True)
class Vocabulary:
    """Categories with their train and held-out phrasings, colour words with nominal RGB, groups
    of categories that look alike (hard negatives for each other), and the categories whose
    objects show as separate pieces (``pieces``: a wall either side of its opening)."""

    train: dict[str, tuple[str, ...]]
    held_out: dict[str, tuple[str, ...]]
    colours: dict[str, tuple[int, int, int]]
    confusable: tuple[tuple[str, ...], ...] = ()
    pieces: tuple[str, ...] = ()

    def confusable_with(self, categories: set[str] | list[str]) -> set[str]:
        """Every category sharing a ``confusable`` group with one of ``categories`` (not those themselves)."""
        wanted = set(categories)
        return {c for group in self.confusable if wanted & set(group) for c in group} - wanted

    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(self.train)

    def default_prompt(self, category: str) -> str:
        """The category's first train phrasing, e.g. ``"ball"``."""
        return self.train[category][0]

    def sample(
        self, category: str, rng: np.random.Generator, split: str = "train", colour: str | None = None
    ) -> PromptSpec:
        """A random phrasing of ``category`` from ``split``, prefixed by ``colour`` when given."""
        phrasings = self.train[category] if split == "train" else self.held_out[category]
        phrase = phrasings[int(rng.integers(len(phrasings)))]
        text = f"{colour} {phrase}" if colour else phrase
        return PromptSpec(text=text, category=category, colour=colour)

    def parse(self, prompt: str) -> PromptSpec | None:
        """Resolve a prompt written in this vocabulary (any split); ``None`` if it is not one.

        Used to score held-out phrasings and by callers that map prompts to ground-truth actors.
        """
        colour, phrase = self.split_colour(prompt)
        for category in self.categories:
            if phrase in self.train[category] or phrase in self.held_out[category]:
                return PromptSpec(text=prompt, category=category, colour=colour)
        return None

    def split_colour(self, prompt: str) -> tuple[str | None, str]:
        """(its leading colour word(s) or None, the rest), lower-cased: "Light blue cup" -> ("light
        blue", "cup"); the longest colour name that starts it wins."""
        text = " ".join(prompt.strip().lower().split())
        by_length = sorted(self.colours, key=len, reverse=True)
        colour = next((c for c in by_length if text.startswith(c + " ")), None)
        return colour, text[len(colour) + 1:] if colour else text

    def phrasing_category(self, phrase: str) -> str | None:
        """The category whose train or held-out phrasings hold ``phrase`` (no colour word), if any."""
        return next((c for c in self.categories if phrase in self.train[c] + self.held_out[c]), None)

    def extended(self, phrasings: dict[str, list[str]]) -> Vocabulary:
        """This vocabulary with new categories, each with its train ``phrasings`` (the first is its
        default prompt); a phrasing another category already has is dropped, a category with none
        left is a one-line error."""
        train, held = dict(self.train), dict(self.held_out)
        for category, phrases in phrasings.items():
            if category in train:
                raise LangcompoError(f"category {category!r} is in the vocabulary already")
            kept = tuple(dict.fromkeys(p for p in (" ".join(x.lower().split()) for x in phrases)
                                       if p and self.phrasing_category(p) is None))
            if not kept:
                raise LangcompoError(f"new category {category!r}: every phrasing ({', '.join(phrases)}) "
                                     "belongs to another category")
            train[category], held[category] = kept, ()
        return replace(self, train=train, held_out=held)

    def restricted(self, categories: tuple[str, ...] | list[str]) -> Vocabulary:
        """This vocabulary with only ``categories`` (and the look-alike groups among them)."""
        keep = [c for c in self.categories if c in categories]
        return replace(self, train={c: self.train[c] for c in keep},
                       held_out={c: self.held_out[c] for c in keep},
                       confusable=tuple(g for g in self.confusable if set(g) <= set(keep)),
                       pieces=tuple(c for c in self.pieces if c in keep))

    def to_dict(self) -> dict:
        """The YAML layout of ``prompts/vocabulary.yaml``."""
        return {"version": 1,
                "categories": {c: {"train": list(self.train[c]), "held_out": list(self.held_out[c])}
                               for c in self.categories},
                "confusable": [list(g) for g in self.confusable],
                "pieces": list(self.pieces),
                "colours": {k: list(v) for k, v in self.colours.items()}}

    def all_prompts(self, split: str = "train", with_colours: bool = True) -> list[str]:
        """Every prompt of ``split``: bare phrasings, then colour-prefixed ones if asked."""
        table = self.train if split == "train" else self.held_out
        bare = [p for phrases in table.values() for p in phrases]
        coloured = [f"{c} {p}" for p in bare for c in self.colours] if with_colours else []
        return bare + coloured


def load_vocabulary(path: str | Path = DEFAULT_VOCABULARY) -> Vocabulary:
    """Read and validate a vocabulary YAML (layout: see ``prompts/vocabulary.yaml``)."""
    path = Path(path)
    if not path.is_file():
        raise LangcompoError(f"no prompt vocabulary at {path}")
    data = yaml.safe_load(path.read_text())
    try:
        cats = data["categories"]
        train = {c: tuple(str(p).lower() for p in v["train"]) for c, v in cats.items()}
        held = {c: tuple(str(p).lower() for p in v.get("held_out", [])) for c, v in cats.items()}
        colours = {str(k): tuple(int(x) for x in rgb) for k, rgb in data["colours"].items()}
        confusable = tuple(tuple(str(c) for c in group) for group in data.get("confusable", []))
        pieces = tuple(str(c) for c in data.get("pieces", []))
    except (KeyError, TypeError, AttributeError) as exc:
        raise LangcompoError(f"malformed vocabulary {path}: {exc!r}") from exc
    seen: dict[str, str] = {}
    for table in (train, held):
        for category, phrases in table.items():
            for phrase in phrases:
                if seen.setdefault(phrase, category) != category:
                    raise LangcompoError(f"vocabulary {path}: phrasing {phrase!r} is in two categories")
    overlap = {p for c in train for p in set(train[c]) & set(held[c])}
    if overlap:
        raise LangcompoError(f"vocabulary {path}: phrasings both train and held out: {sorted(overlap)}")
    if any(len(v) == 0 for v in train.values()):
        raise LangcompoError(f"vocabulary {path}: every category needs at least one train phrasing")
    unknown = sorted(({c for group in confusable for c in group} | set(pieces)) - set(train))
    if unknown:
        raise LangcompoError(f"vocabulary {path}: confusable or pieces name unknown categories {unknown}")
    return Vocabulary(train=train, held_out=held, colours=colours, confusable=confusable, pieces=pieces)


def save_vocabulary(vocab: Vocabulary, path: str | Path) -> None:
    """Write ``vocab`` as a vocabulary YAML that :func:`load_vocabulary` reads back, atomically."""
    from langcompo.io import atomic_path

    with atomic_path(Path(path)) as tmp:
        Path(tmp).write_text(yaml.safe_dump(vocab.to_dict(), sort_keys=False, allow_unicode=True))


_SHARED: Vocabulary | None = None


def shared_vocabulary() -> Vocabulary:
    """The default vocabulary, read once per process (every generation's instance selection uses it)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = load_vocabulary()
    return _SHARED
