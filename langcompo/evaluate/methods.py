"""Every evaluated method, declared once: its name, the label the tables print, and its family.

``ours``, ``ours_no_gating``, ``ours_paper`` and ``keypoint_mp`` train the pipeline
(:func:`langcompo.pipeline.train`), the last two with a recipe of their own; the
baselines come from their own registry (:data:`langcompo.evaluate.baselines.REGISTRY`), in its
order. The sweep (:mod:`langcompo.evaluate.jobs`), the policies and the report read
:data:`METHODS`, :data:`OURS`, :data:`GRID` and :data:`METHOD_LABELS` from here.
"""

from __future__ import annotations

from dataclasses import dataclass

from langcompo.evaluate.baselines.registry import REGISTRY as BASELINE_REGISTRY


@dataclass(frozen=True)
class Method:
    """One row of Table I: the method's name, its table label, whether it is ours (a pipeline run),
    whether it trains on the grid over the task parameters instead of the training pool, and for a
    pipeline run the recipe it trains with in place of the task spec's
    (:mod:`langcompo.pipeline.recipes`; None: the spec's)."""

    name: str
    label: str
    ours: bool
    grid: bool = False
    recipe: str | None = None


REGISTRY: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Add ``method``; a second method of the same name is a ``ValueError``."""
    if method.name in REGISTRY:
        raise ValueError(f"method {method.name!r} is registered twice")
    REGISTRY[method.name] = method
    return method


register(Method("ours", "Ours", ours=True))
register(Method("ours_no_gating", "Ours w/o gating", ours=True))
# the paper's design whatever the task's recipe: what the latents of its reading give
register(Method("ours_paper", "Ours, the paper's reading", ours=True, recipe="paper"))
# the motion model on the masks' features alone: what the neural field adds, by its absence
register(Method("keypoint_mp", "Keypoint MP", ours=True, recipe="keypoints"))
for _spec in BASELINE_REGISTRY.values():
    register(Method(_spec.name, _spec.label, ours=False, grid=_spec.grid))

METHODS: tuple[str, ...] = tuple(REGISTRY)
OURS: tuple[str, ...] = tuple(m.name for m in REGISTRY.values() if m.ours)
GRID: tuple[str, ...] = tuple(m.name for m in REGISTRY.values() if m.grid)
METHOD_LABELS: dict[str, str] = {m.name: m.label for m in REGISTRY.values()}


def method(name: str) -> Method:
    """The method called ``name``; ``KeyError`` naming the known ones otherwise."""
    if name not in REGISTRY:
        raise KeyError(f"unknown method {name!r}; known: {list(REGISTRY)}")
    return REGISTRY[name]
