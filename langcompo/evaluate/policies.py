"""Every evaluated method behind one interface: an observation in, a trajectory out.

The methods (``METHODS``) are the paper's Table I rows: ours (the spatial and temporal mixtures of
experts of ``pipeline.py``), ours without gating, and the end-to-end baselines of
:mod:`langcompo.evaluate.baselines`. They are trained on the same demonstrations and executed by the
same executor; only :meth:`Policy.predict` differs.

An :class:`Observation` carries what each method may use: the scene image for all of them, plus,
for ours, the prompts and a resolver of prompts to ground-truth actor ids (used only when the test
segmenter is the oracle; the embedded segmenter sees the image alone).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from langcompo.evaluate.baselines import BASELINES, BaselinePolicy
from langcompo.pipeline import Run
from langcompo.types import Demo, Trajectory

OURS = ("ours", "ours_no_gating")
METHODS = (*OURS, *BASELINES)
METHOD_LABELS = {
    "ours": "Ours",
    "ours_no_gating": "Ours w/o gating",
    "cnn_film": "CNN-FiLM",
    "cnn_cnmp": "CNN-CNMP",
    "diffusion_policy": "Diffusion Policy",
    "dino_film": "DINO-FiLM",
}


@dataclass
class Observation:
    """One scene as a method sees it.

    image uint8 [H, W, 3]; segmentation int32 [H, W] (ground truth, for the oracle); prompts, one
    per slot; resolve: prompt -> actor ids in ``segmentation``.
    """

    image: np.ndarray
    segmentation: np.ndarray
    prompts: list[str]
    resolve: Callable[[str], list[int]]

    @classmethod
    def of_demo(cls, demo: Demo, prompts: list[str]) -> Observation:
        ids = dict(zip(prompts, demo.slot_ids.tolist()))
        return cls(demo.image, demo.segmentation, prompts, lambda p: [ids[p]] if p in ids else [])


class Policy(Protocol):
    name: str

    def predict(self, obs: Observation, seed: int = 0) -> Trajectory: ...


class OursPolicy:
    """A trained :class:`Run`, segmenting test images with the oracle or the embedded segmenter."""

    def __init__(self, run: Run, name: str, segmenter: str) -> None:
        from langcompo.segment import build_segmenter

        self.run, self.name, self.segmenter = run, name, segmenter
        self._shared = None if segmenter == "oracle" else build_segmenter(segmenter)

    def predict(self, obs: Observation, seed: int = 0) -> Trajectory:
        from langcompo.segment import build_segmenter

        seg = build_segmenter("oracle", segmentation=obs.segmentation, resolve=obs.resolve) if self._shared is None else self._shared
        return self.run.generate(obs.image, obs.prompts, seg, seed=seed).trajectory


class BaselineAdapter:
    """An end-to-end baseline: the raw RGB image is all it sees."""

    def __init__(self, policy: BaselinePolicy, name: str) -> None:
        self.policy, self.name = policy, name

    def predict(self, obs: Observation, seed: int = 0) -> Trajectory:
        return self.policy.generate(obs.image, seed=seed)


def load_policies(method: str, folder: Path, segmenters: tuple[str, ...]) -> dict[str, Policy]:
    """The trained ``method`` in ``folder`` (a run folder for ours, a checkpoint for baselines), read
    once: ours once per test segmenter, a baseline once under the key ``rgb`` (it sees raw images)."""
    if method in OURS:
        run = Run.load(folder)
        return {seg: OursPolicy(run, method, seg) for seg in segmenters}
    return {"rgb": BaselineAdapter(BaselinePolicy.load(folder), method)}
