"""Scene layouts: which instance sits in which slot, and where.

A :class:`Layout` fully determines a scene, so demonstrations and evaluations are reproducible
from it (and it is stored with each demonstration). :func:`sample_layouts` draws the layouts of a
dataset. For the training split it covers the boundary values of every slot's position range first
(its four corners), then a jittered grid over the range, as the paper requires: convex combinations
of training latents cannot reach configurations outside their hull. A slot whose range is a line
(one axis a single point, like the drawer's opening) instead spreads its first four points evenly
along the line, ends first: its corners would hold only the two ends. The unseen split draws
uniformly from the whole range.

A slot with ``z`` or ``yaw`` ranges (the stock tasks: PickCube's goal height, the cubes' turn) is
designed in those dimensions too for the train split: the corners of its whole (x, y, z/yaw) box
come first, the first four being the xy corners with the extra coordinate balanced against x and
y, the next four the same xy corners with it flipped. The unseen split leaves them unset
(``None``): the env then draws them as ManiSkill does, so the test scenes are ManiSkill's own.
"""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from langcompo.errors import TaskError
from langcompo.sim.objects import InstanceSet, ObjectInstance
from langcompo.sim.spec import TaskSpec


@dataclass(frozen=True)
class Placement:
    """One object's place: its instance, centre x/y (metres), and optionally its centre height and yaw
    (radians about z); ``None`` leaves those to the env."""

    instance: str
    x: float
    y: float
    z: float | None = None
    yaw: float | None = None

    def to_dict(self) -> dict:
        """The fields, without unset z/yaw (a layout of a task without them reads as it always did)."""
        return {k: v for k, v in asdict(self).items() if v is not None or k not in ("z", "yaw")}


@dataclass(frozen=True)
class Layout:
    """Slot placements in spec order, then distractor placements."""

    slots: tuple[Placement, ...]
    distractors: tuple[Placement, ...] = ()

    def to_json(self) -> str:
        return json.dumps({"slots": [p.to_dict() for p in self.slots], "distractors": [p.to_dict() for p in self.distractors]})

    @classmethod
    def from_json(cls, text: str) -> "Layout":
        data = json.loads(text)
        return cls(tuple(Placement(**p) for p in data["slots"]), tuple(Placement(**p) for p in data["distractors"]))


XY_CORNERS = np.array([[0.0, 0.0], [1.0, 1.0], [0.0, 1.0], [1.0, 0.0]])


def _corners(dims: int) -> np.ndarray:
    """The 2^dims corners of [0, 1]^dims in blocks of four: each block is :data:`XY_CORNERS` in x/y,
    and every further coordinate is x XOR y (uncorrelated with x and y within the block), flipped
    by the block's index bits so that all corners appear."""
    blocks = []
    parity = np.logical_xor(XY_CORNERS[:, 0], XY_CORNERS[:, 1]).astype(float)  # [4]
    for b in range(2 ** (dims - 2)):
        flips = [(b >> j) & 1 for j in range(dims - 2)]
        extra = [np.abs(parity - f) for f in flips]
        blocks.append(np.column_stack([XY_CORNERS, *extra]) if extra else XY_CORNERS)
    return np.concatenate(blocks)


def _unit_design(n: int, rng: np.random.Generator, boundary_first: bool, dims: int = 2) -> np.ndarray:
    """``n`` points in [0, 1]^dims: corners then a jittered grid (train), or uniform (unseen, x/y only)."""
    if not boundary_first:
        return rng.uniform(0.0, 1.0, size=(n, 2))
    corners = _corners(dims)
    points = [corners[: min(n, len(corners))]]
    rest = n - len(points[0])
    if rest > 0:
        g = math.ceil(rest ** (1.0 / dims) - 1e-9)
        cells = np.array(list(itertools.product(range(g), repeat=dims)), dtype=float)
        cells = cells[rng.permutation(len(cells))[:rest]]
        points.append((cells + rng.uniform(0.15, 0.85, size=cells.shape)) / g)
    return np.concatenate(points)


def _line_design(n: int, rng: np.random.Generator, axis: int, others: list[np.ndarray]) -> np.ndarray:
    """``n`` points in [0, 1]^2 varying along ``axis`` only, for a slot whose other range is a point.

    The unit-square corners would collapse to two values there (both ends, twice), so the first
    m = min(n, 4) points are evenly spaced over the line (0, 1/3, 2/3, 1: four demos hold four
    distinct values, e.g. four drawer openings), in the order least correlated with the first m
    points of the ``others`` slots' designs (so no other object's coordinate moves with this one
    across the demonstrations; ties keep ends first); the rest is a jittered 1-D grid.
    """
    m = min(n, 4)
    ends_first = np.linspace(0.0, 1.0, m)[[0, m - 1, *range(1, m - 1)]] if m > 1 else np.zeros(1)

    def cost(order: tuple[int, ...]) -> tuple[float, float]:
        v = ends_first[list(order)] - ends_first.mean()
        corr = []
        for d in others:
            for a in range(2):
                w = d[:m, a] - d[:m, a].mean()
                if np.linalg.norm(v) > 0 and np.linalg.norm(w) > 0:
                    corr.append(abs(float(v @ w)) / (np.linalg.norm(v) * np.linalg.norm(w)))
        return (round(max(corr, default=0.0), 9), round(sum(corr), 9))

    best = min(itertools.permutations(range(m)), key=cost)  # min keeps the first of equal costs
    values = [ends_first[list(best)]]
    rest = n - m
    if rest > 0:
        cells = rng.permutation(rest).astype(float)
        values.append((cells + rng.uniform(0.15, 0.85, size=rest)) / rest)
    points = np.zeros((n, 2))
    points[:, axis] = np.concatenate(values)
    return points


def sample_layouts(
    spec: TaskSpec, instances: InstanceSet, n: int, split: str, seed: int, max_tries: int = 200, uniform: bool | None = None
) -> list[Layout]:
    """Draw ``n`` layouts of ``spec`` from ``split`` instances, deterministically for ``seed``.

    Positions cover the range boundaries first for the train split and are uniform for unseen;
    ``uniform=True`` draws training instances at uniform positions (held-out scenes of the
    training objects).
    """
    boundary_first = split == "train" if uniform is None else not uniform
    rng = np.random.default_rng(seed)
    pools: list[list[ObjectInstance]] = []
    for slot in spec.slots:
        pool = instances.select(slot.categories, split)
        if not pool:
            raise TaskError(f"task {spec.name}: no {split} instances of {'/'.join(slot.categories)} in {instances.source}")
        pools.append(pool)
    # Per slot an independent design; a different corner order per slot pairs the corners differently.
    designs: list[np.ndarray | None] = []
    lines: dict[int, int] = {}  # slot -> the axis its range varies along, for slots whose range is a line
    for s, slot in enumerate(spec.slots):
        flat = [slot.x[0] == slot.x[1], slot.y[0] == slot.y[1]]
        if boundary_first and sum(flat) == 1:  # e.g. the drawer's opening: designed after the others
            lines[s] = flat.index(False)
            designs.append(None)
            continue
        d = _unit_design(n, rng, boundary_first=boundary_first, dims=2 + len(slot.extra_ranges))
        if boundary_first:
            for start in range(0, min(n, 2 ** (2 + len(slot.extra_ranges))), 4):  # each block of corners
                d[start : min(n, start + 4)] = np.roll(d[start : min(n, start + 4)], s, axis=0)
        designs.append(d)
    for s, axis in lines.items():
        designs[s] = _line_design(n, rng, axis, [d for d in designs if d is not None])
    layouts = []
    for k in range(n):
        placements: list[Placement] = []
        for s, slot in enumerate(spec.slots):
            u = designs[s][k]
            inst = pools[s][k % len(pools[s])] if split == "train" else pools[s][rng.integers(len(pools[s]))]
            for _ in range(max_tries):  # slots whose ranges overlap (stock tasks) must not collide
                x = float(slot.x[0] + u[0] * (slot.x[1] - slot.x[0]))
                y = float(slot.y[0] + u[1] * (slot.y[1] - slot.y[0]))
                if all(math.hypot(x - p.x, y - p.y) > inst.footprint + instances[p.instance].footprint + 0.02 for p in placements):
                    break
                u = np.concatenate([rng.uniform(0.0, 1.0, size=2), u[2:]])  # keep z/yaw: they do not collide
            extra = {name: float(r[0] + v * (r[1] - r[0])) for (name, r), v in zip(slot.extra_ranges, u[2:])}
            placements.append(Placement(inst.id, x, y, **extra))
        distractors = _sample_distractors(spec, instances, split, placements, rng, max_tries)
        layouts.append(Layout(tuple(placements), tuple(distractors)))
    return layouts


def _sample_distractors(
    spec: TaskSpec, instances: InstanceSet, split: str, placed: list[Placement], rng: np.random.Generator, max_tries: int
) -> list[Placement]:
    """Distractors of other categories than the picked one, placed clear of every other object."""
    if spec.distractors == 0:
        return []
    picked = {instances[p.instance].category for p, s in zip(placed, spec.slots) if s.role == "pick"}
    pool = [i for i in instances.select(spec.distractor_categories, split) if i.category not in picked]
    if not pool:
        raise TaskError(f"task {spec.name}: no {split} distractor instances in {instances.source}")
    pick_slot = next(s for s in spec.slots if s.role == "pick")
    x_range = (pick_slot.x[0] - 0.03, pick_slot.x[1] + 0.04)
    y_range = (pick_slot.y[0] - 0.05, pick_slot.y[1] + 0.06)
    out: list[Placement] = []
    for _ in range(spec.distractors):
        inst = pool[rng.integers(len(pool))]
        for _ in range(max_tries):
            x, y = rng.uniform(*x_range), rng.uniform(*y_range)
            clear = all(
                math.hypot(x - p.x, y - p.y) > inst.footprint + instances[p.instance].footprint + 0.035 for p in [*placed, *out]
            )
            if clear:
                out.append(Placement(inst.id, float(x), float(y)))
                break
    return out
