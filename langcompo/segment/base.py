"""The one interface every segmentation backend implements, and the objects it exchanges.

A backend maps an RGB image and P text prompts to one mask per prompt (design.md: "(images,
prompts) -> masks"); the masks then give the colorized image and the object masks the scene model
learns from (paper Sec. V, Tasks 2-3). Arrays only: torch stays inside a backend.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from langcompo.errors import LangcompoError


class PromptNotFoundError(LangcompoError):
    """A prompt matched nothing in the image; the message names the prompts (one line)."""


@dataclass
class SegmentationResult:
    """One mask per prompt.

    masks: bool [P, H, W]; scores: float32 [P] (the backend's confidence, in [0, 1]);
    found: bool [P], False where the prompted object is absent (its mask is then all False);
    probabilities: optional float32 [P, H, W], the per-pixel confidence behind the masks (backends
    that have one), which ranks the objects of a mask (:mod:`langcompo.segment.instances`);
    ambiguous: per prompt, why an object that is there was not taken (a kind word such as "glass"
    where several cups are in view), else None.
    """

    masks: np.ndarray
    scores: np.ndarray
    found: np.ndarray
    probabilities: np.ndarray | None = None
    ambiguous: tuple[str | None, ...] | None = None

    def __post_init__(self) -> None:
        if self.masks.ndim != 3 or self.masks.dtype != np.bool_:
            raise ValueError(f"masks must be bool [P, H, W], got {self.masks.dtype} {self.masks.shape}")
        p = self.masks.shape[0]
        if self.scores.shape != (p,) or self.found.shape != (p,):
            raise ValueError(f"scores and found must be [{p}], got {self.scores.shape}, {self.found.shape}")
        if self.probabilities is not None and self.probabilities.shape != self.masks.shape:
            raise ValueError(f"probabilities must be [P, H, W] like the masks, got "
                             f"{self.probabilities.shape}")

    def missing(self, prompts: list[str]) -> list[str]:
        """The prompts whose object was not found."""
        return [prompt for prompt, ok in zip(prompts, self.found) if not ok]

    def require_found(self, prompts: list[str]) -> SegmentationResult:
        """Return self, or raise :class:`PromptNotFoundError` naming every prompt that matched nothing."""
        why = [w for w, ok in zip(self.ambiguous or (), self.found) if w is not None and not ok]
        if why:
            raise PromptNotFoundError(why[0])
        missing = self.missing(prompts)
        if missing:
            names = ", ".join(repr(p) for p in missing)
            raise PromptNotFoundError(f"no object found for prompt {names} in the image")
        return self


@dataclass
class SegmentationSample:
    """A labelled scene for training and evaluating a segmenter, from any source.

    image: uint8 [H, W, 3]; masks: bool [M, H, W], one per object (M may be 0);
    categories, colours: M names each, in the vocabulary's words (``prompts/vocabulary.yaml``);
    instances: M instance names (to keep unseen instances out of training).
    Every vocabulary object in the image must be listed, distractors included: an unlisted object
    counts as background, which teaches the segmenter to miss it when its category is prompted.
    """

    image: np.ndarray
    masks: np.ndarray
    categories: list[str]
    colours: list[str]
    instances: list[str]

    def __post_init__(self) -> None:
        h, w = self.image.shape[:2]
        if self.image.dtype != np.uint8 or self.image.shape != (h, w, 3):
            raise ValueError(f"image must be uint8 [H, W, 3], got {self.image.dtype} {self.image.shape}")
        if self.masks.dtype != np.bool_ or self.masks.shape[1:] != (h, w):
            raise ValueError(f"masks must be bool [M, {h}, {w}], got {self.masks.dtype} {self.masks.shape}")
        m = self.masks.shape[0]
        if not len(self.categories) == len(self.colours) == len(self.instances) == m:
            raise ValueError(f"need {m} categories, colours and instances")

    def target(self, category: str, colour: str | None) -> np.ndarray:
        """bool [H, W]: union of the objects a prompt (category, optional colour) refers to."""
        keep = [c == category and (colour is None or k == colour) for c, k in zip(self.categories,
                                                                                  self.colours)]
        if not any(keep):
            return np.zeros(self.image.shape[:2], bool)
        return self.masks[np.asarray(keep)].any(axis=0)


@runtime_checkable
class Segmenter(Protocol):
    """Text-grounded segmentation: ``segment(image uint8 [H, W, 3], prompts) -> SegmentationResult``."""

    def segment(self, image: np.ndarray, prompts: list[str]) -> SegmentationResult: ...


def check_image(image: np.ndarray) -> None:
    """Raise :class:`LangcompoError` unless ``image`` is uint8 [H, W, 3]."""
    if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
        raise LangcompoError(f"expected an RGB uint8 image [H, W, 3], got {image.dtype} {image.shape}")
