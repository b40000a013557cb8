"""Perturbations for the robustness study at the end of the paper's Sec. V-A.

- ``incomplete_masks``: k of the N demonstrations get one object's mask cut in half (the pixels on
  one side of a random line through its centre are dropped from the ground-truth segmentation and
  the coarse masks), as a careless annotator or a failing segmenter would leave them.
- ``temporal_warp``: every phase of every demonstration is re-timed by a random monotone warp
  ``w(s) = s + (a / pi) sin(pi s)``, |a| <= strength < 1, which keeps the phase boundaries (so the
  demonstrations stay aligned phase by phase) but moves the timing inside each phase.
- ``with_distractors``: the task spec with extra objects at test time (``Run`` and baselines are
  trained without them).
"""

from __future__ import annotations

from dataclasses import replace
from itertools import pairwise

import numpy as np

from langcompo.data.dataset import Dataset
from langcompo.sim.masks import coarse_masks
from langcompo.sim.spec import TaskSpec
from langcompo.types import Demo

VARIANTS = ("none", "incomplete_masks", "temporal_warp", "distractors")
DEFAULT_DISTRACTORS = ("cube", "cylinder", "cup")


def _cut_mask(demo: Demo, slot: int, rng: np.random.Generator) -> Demo:
    """Drop the pixels of ``slot`` on one side of a random line through its centroid."""
    seg = demo.segmentation.copy()
    ys, xs = np.nonzero(seg == demo.slot_ids[slot])
    if len(xs) == 0:
        return demo
    angle = rng.uniform(0, 2 * np.pi)
    side = (xs - xs.mean()) * np.cos(angle) + (ys - ys.mean()) * np.sin(angle) > 0
    seg[ys[side], xs[side]] = 0
    return replace(demo, segmentation=seg, coarse_masks=coarse_masks(seg, demo.slot_ids))


def incomplete_masks(dataset: Dataset, k: int, seed: int) -> Dataset:
    """``k`` randomly chosen demonstrations with one random object's mask cut in half."""
    rng = np.random.default_rng(seed)
    chosen = set(rng.choice(len(dataset), size=min(k, len(dataset)), replace=False).tolist())
    demos = [_cut_mask(d, int(rng.integers(len(d.slot_ids))),
                       rng) if i in chosen else d for i, d in enumerate(dataset.demos)]
    return replace(dataset, demos=demos,
                   meta={**dataset.meta,
                         "source": f"{dataset.meta.get('source', '')}+incomplete_masks(k={k},seed={seed})"})


def warp_indices(phases: np.ndarray, T: int, strength: float, rng: np.random.Generator) -> np.ndarray:
    """float [T]: the source time of every step after warping each phase (boundaries kept)."""
    bounds = [*phases.tolist(), T]
    out = np.arange(T, dtype=np.float64)
    for start, stop in pairwise(bounds):
        n = stop - start
        if n < 2:
            continue
        a = rng.uniform(-strength, strength)
        span = n if stop < T else n - 1  # the last phase ends on step T - 1, the others on the next start
        s = np.arange(n) / span
        out[start:stop] = start + span * (s + a / np.pi * np.sin(np.pi * s))
    return np.clip(out, 0, T - 1)


def _resample(x: np.ndarray, src: np.ndarray) -> np.ndarray:
    """x [T, ...] at fractional indices src [T] by linear interpolation."""
    lo = np.floor(src).astype(int)
    hi = np.minimum(lo + 1, len(x) - 1)
    f = (src - lo).reshape(-1, *([1] * (x.ndim - 1)))
    return (1 - f) * x[lo] + f * x[hi]


def warp_demo(demo: Demo, strength: float, rng: np.random.Generator) -> Demo:
    """The demonstration re-timed within each phase; quaternions renormalised after interpolation."""
    src = warp_indices(demo.phases, demo.T, strength, rng)
    quat = _resample(demo.tcp_quat.astype(np.float64), src)
    quat /= np.linalg.norm(quat, axis=-1, keepdims=True)
    grip = demo.gripper[np.floor(src).astype(int)]  # a step keeps the command it came from
    return replace(demo, tcp_pos=_resample(demo.tcp_pos.astype(np.float64), src).astype(np.float32),
                   tcp_quat=quat.astype(np.float32), gripper=grip.astype(np.float32))


def temporal_warp(dataset: Dataset, strength: float, seed: int) -> Dataset:
    """Every demonstration warped within its phases (see :func:`warp_indices`)."""
    if not 0 <= strength < 1:
        raise ValueError(f"warp strength must be in [0, 1) to stay monotone, got {strength}")
    rng = np.random.default_rng(seed)
    demos = [warp_demo(d, strength, rng) for d in dataset.demos]
    return replace(dataset, demos=demos,
                   meta={**dataset.meta,
                         "source": f"{dataset.meta.get('source', '')}+temporal_warp({strength},seed={seed})"})


def with_distractors(spec: TaskSpec, count: int,
                     categories: tuple[str, ...] = DEFAULT_DISTRACTORS) -> TaskSpec:
    """``spec`` with ``count`` distractor objects drawn from ``categories`` (other than the slots')."""
    slot_categories = {c for s in spec.slots for c in s.categories}
    keep = tuple(c for c in categories if c not in slot_categories)
    return replace(spec, distractors=spec.distractors + count,
                   distractor_categories=tuple(dict.fromkeys((*spec.distractor_categories, *keep))))
