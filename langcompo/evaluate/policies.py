"""Every evaluated method behind one interface: an observation in, a trajectory out.

The methods (``METHODS``, declared in :mod:`langcompo.evaluate.methods`) are the paper's Table I
rows: ours (the spatial and temporal mixtures of experts of :mod:`langcompo.pipeline`), ours without
gating, and the end-to-end baselines of :mod:`langcompo.evaluate.baselines`. They are trained on the
same demonstrations and executed by the same episode runner (:func:`langcompo.pipeline.run_episode`);
only :meth:`Policy.plan` differs.

An :class:`Observation` carries what each method may use: the scene image for all of them, plus,
for ours, the prompts and a resolver of prompts to ground-truth actor ids (used only when the test
segmenter is the oracle; the embedded segmenter sees the image alone).
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

from langcompo.evaluate.baselines import BaselinePolicy
from langcompo.evaluate.baselines.base import tiled_views
from langcompo.evaluate.methods import METHOD_LABELS, METHODS, OURS, method
from langcompo.pipeline import Generation, Observation, Planned, Run, RunPlanner
from langcompo.types import Trajectory

__all__ = ["METHODS", "METHOD_LABELS", "OURS", "BaselineAdapter", "Observation", "OursPolicy", "Policy",
           "load_policies"]


class Policy(Protocol):
    """A method under evaluation: a :class:`~langcompo.pipeline.Planner` with a name."""

    name: str

    def plan(self, obs: Observation, seed: int = 0) -> Generation: ...

    def predict(self, obs: Observation, seed: int = 0) -> Trajectory: ...


class OursPolicy(RunPlanner):
    """A trained :class:`Run`, segmenting test images with the oracle or the embedded segmenter."""

    def __init__(self, run: Run, name: str, segmenter: str) -> None:
        super().__init__(run, segmenter)
        self.name = name

    def predict(self, obs: Observation, seed: int = 0) -> Trajectory:
        return self.plan(obs, seed).trajectory


class BaselineAdapter:
    """An end-to-end baseline: the raw RGB image is all it sees."""

    def __init__(self, policy: BaselinePolicy, name: str) -> None:
        self.policy, self.name = policy, name

    def plan(self, obs: Observation, seed: int = 0) -> Planned:
        return Planned(self.predict(obs, seed))

    def predict(self, obs: Observation, seed: int = 0) -> Trajectory:
        """From every view of ``obs`` side by side (:func:`tiled_views`), as it was trained."""
        return self.policy.generate(tiled_views(obs.images), seed=seed)


def load_policies(name: str, folder: Path, segmenters: tuple[str, ...]) -> dict[str, Policy]:
    """The trained method ``name`` in ``folder`` (a run folder for ours, a checkpoint for baselines), read
    once: ours once per test segmenter, a baseline once under the key ``rgb`` (it sees raw images)."""
    if method(name).ours:
        run = Run.load(folder)
        return {seg: OursPolicy(run, name, seg) for seg in segmenters}
    return {"rgb": BaselineAdapter(BaselinePolicy.load(folder), name)}
