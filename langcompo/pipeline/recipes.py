"""Named training recipes: how the method is set up, apart from the task it is set up for.

A task spec (``tasks/*.yaml``) describes the environment: slots, ranges, phases, cameras, the
demonstrator. How ours trains on it is a *recipe*: a partial pipeline config (nested mappings, what
the motion model reads named by ``inputs``, :mod:`langcompo.pipeline.inputs`) applied on the
representation's defaults, before a run's own overrides (``--config``, a sweep's ``ours:``). A spec
names its recipe with ``recipe: NAME``; without one it trains with :data:`DEFAULT_RECIPE`, the
paper's design, which is what a user's new task gets. ``langcompo train --recipe NAME`` trains any
task with another. The other recipes are the presets the shipped tasks' measurements call for
(BENCHMARKS.md, Design evidence, gives each one's figures against the paper's design), and the
Keypoint MP baseline's:

    paper            the paper's design: the motion model reads every object's latent z_i.
    paper_all_demos  the paper's design, its motion model trained on every demonstration: at 10
                     demonstrations (Wall Avoidance's Low size) the early-stopping split would hold 2
                     out, a fifth of the goal's coverage.
    centres          object frames anchored at each mask's box centre; the motion model reads the
                     centres alone, not the latents, trained on every demonstration.
    moments          anchored frames whose anchors also hold each mask's extent (log sqrt of its area
                     share: how far along the camera ray the object is, PickCube's goal height) and its
                     four shape moments (which turn with a cube); all of it read, under training noise
                     of half their spread on the moments; two motion models from two seeds, their mean
                     trajectory generated. The trajectory does not depend on the search then (no latent
                     is read), only the masks and the reconstruction do: 32 Dirichlet samples, 10
                     refinement steps.
    pick_moments     as moments for the picked object (its category sets its grasp height) and the
                     place's box centre alone (its extent and moments change with unseen instances),
                     one motion model, the default search.
    keypoints        Keypoint MP, the baseline of hand-designed features: the same temporal mixture of
                     experts on every mask's box centre, extent and shape moments (input noise on the
                     moments), with no neural field: the scene model is not trained (0 steps) and
                     its latents are not read; the search scores two samples without refinement.
    scan_centres     a 3-D task's occupancy fields anchored at each slot box's centre, read alone,
                     trained on the demonstrations without convex mixes; 8 Dirichlet samples, no
                     refinement (the trajectory does not depend on the search).

Imports: nothing of langcompo (recipes are plain data, checked where a config is built from them).
"""

from __future__ import annotations

from copy import deepcopy
from dataclasses import dataclass, field
from typing import Any

DEFAULT_RECIPE = "paper"


@dataclass(frozen=True)
class Recipe:
    """A named partial pipeline config."""

    name: str  # the name a spec's ``recipe:`` or ``--recipe`` gives
    summary: str  # one line: what it sets up
    # the representation it is for: True 3-D (scanned) tasks, whose config is a VolumePipelineConfig;
    # False 2-D (image) tasks; None either
    volume: bool | None = False
    layer: dict[str, Any] = field(default_factory=dict)  # the partial config (``inputs`` by name)

    def settings(self) -> dict[str, Any]:
        """A copy of the partial config, safe to update."""
        return deepcopy(self.layer)


_NO_VALIDATION = {"val_fraction": 0.0}
_MOMENTS = {"anchored": True, "anchor_extent": True, "anchor_shape": True}
# An anchored object's search window: its mask's box grown by half its larger side on every side
# (SearchConfig.window_margin). Its anchor pins it at its mask, so its expert is evaluated only there;
# an unanchored object's latent could move it out of any window, where it would cost nothing.
_WINDOWED = {"window_margin": 0.5}

RECIPES: dict[str, Recipe] = {r.name: r for r in (
    Recipe("paper", "the paper's design: the motion model reads every object's latent z_i (Eq. 3)",
           volume=None),
    Recipe("paper_all_demos", "the paper's design, its motion model trained on every demonstration "
                              "(no validation split)", layer={"motion": _NO_VALIDATION}),
    Recipe("centres", "object frames anchored at each mask's box centre; the motion model reads the "
                      "centres, trained on every demonstration",
           layer={"scene_model": {"anchored": True}, "motion": _NO_VALIDATION,
                  "inputs": {"read": {"*": ["centre"]}}, "search": _WINDOWED}),
    Recipe("moments", "anchored frames holding each mask's extent and shape moments, all read, input noise "
                      "on the moments, two motion models averaged, a lighter search",
           layer={"scene_model": _MOMENTS,
                  "motion": {**_NO_VALIDATION, "input_noise": 0.5, "members": 2},
                  "inputs": {"read": {"*": ["centre", "extent", "shape"]}, "noise": {"*": ["shape"]}},
                  "search": {"num_samples": 32, "refine_steps": 10, **_WINDOWED}}),
    Recipe("pick_moments", "anchored frames holding each mask's extent and shape moments; the motion model "
                           "reads the picked object's centre and moments and the place's centre",
           layer={"scene_model": _MOMENTS, "motion": {**_NO_VALIDATION, "input_noise": 0.5},
                  "inputs": {"read": {"pick": ["centre", "extent", "shape"], "place": ["centre"]},
                             "noise": {"*": ["shape"]}}, "search": _WINDOWED}),
    Recipe("keypoints", "Keypoint MP: the temporal mixture of experts on every mask's box centre, extent and "
                        "shape moments, with no neural field (the scene model untrained and unread)",
           layer={"scene_model": _MOMENTS,
                  "scene_train": {stage: {"steps": 0} for stage in ("background", "objects", "joint")},
                  "motion": {**_NO_VALIDATION, "input_noise": 0.5},
                  "inputs": {"read": {"*": ["centre", "extent", "shape"]}, "noise": {"*": ["shape"]}},
                  "search": {"num_samples": 2, "refine_steps": 0, **_WINDOWED}}),
    Recipe("scan_centres", "a 3-D task's object frames anchored at each slot box's centre, read alone, "
                           "trained on its demonstrations unmixed, a light search", volume=True,
           layer={"scene_model": {"anchored": True}, "inputs": {"read": {"*": ["centre"]}},
                  "mix_demos": 0, "search": {"num_samples": 8, "refine_steps": 0}}),
)}


def recipe(name: str, volume: bool | None = None) -> Recipe:
    """The recipe called ``name``; an unknown name, or one made for the other representation
    (``volume``: the task's is 3-D; None: not checked), raises ValueError naming the known ones."""
    if name not in RECIPES:
        raise ValueError(f"unknown recipe {name!r} (the recipes: {', '.join(RECIPES)})")
    found = RECIPES[name]
    if volume is not None and found.volume is not None and found.volume != volume:
        kind = "3-D (scanned)" if found.volume else "2-D (image)"
        raise ValueError(f"recipe {name!r} is for {kind} tasks")
    return found
