"""Scene layouts: which instance sits in which slot, and where.

A :class:`Layout` fully determines a scene, so demonstrations and evaluations are reproducible
from it (and it is stored with each demonstration). :func:`sample_layouts` draws the layouts of a
dataset. For the training split it covers the boundary values of every slot's position range first
(its four corners), then a jittered grid over the range, as the paper requires: convex combinations
of training latents cannot reach configurations outside their hull. A slot whose range is a line
(one axis a single point, like the drawer's opening) instead spreads its first four points evenly
along the line, ends first: its corners would hold only the two ends. The unseen split draws
uniformly from the whole range.

A spec's ``layout_design: halton`` puts a scrambled Halton sequence after the corners instead of
the grid. The grid is sized for the dataset: the first 20 layouts of a 50-demonstration pool (a
sweep's 20-demonstration jobs) are the corners and cells drawn at random from a finer grid, not the
design 20 would get. The Halton sequence spreads every prefix, and the first 20 of a pool are the
20 layouts collected alone. :func:`grid_layouts` gives the alternative training design of the
NFMP (Grid) baseline: every combination of {minimum, midpoint, maximum} of the n task parameters
(each slot coordinate whose range is not a point), 3^n layouts.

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
from typing import Any

import numpy as np

from langcompo.config import Config, check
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
        return json.dumps(
            {
                "slots": [p.to_dict() for p in self.slots],
                "distractors": [p.to_dict() for p in self.distractors],
            }
        )

    @classmethod
    def from_json(cls, text: str) -> "Layout":
        data = json.loads(text)
        return cls(
            tuple(Placement(**p) for p in data["slots"]), tuple(Placement(**p) for p in data["distractors"])
        )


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


def _unit_design(n: int, rng: np.random.Generator, boundary_first: bool, dims: int = 2,
                 design: str = "grid") -> np.ndarray:
    """``n`` points in [0, 1]^dims: corners then a jittered grid or (``design`` "halton") a scrambled
    Halton sequence (train), or uniform (unseen, x/y only)."""
    if not boundary_first:
        return rng.uniform(0.0, 1.0, size=(n, 2))
    corners = _corners(dims)
    points = [corners[: min(n, len(corners))]]
    rest = n - len(points[0])
    if rest > 0 and design == "halton":
        from scipy.stats import qmc

        points.append(qmc.Halton(dims, scramble=True, seed=rng).random(rest))
    elif rest > 0:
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
    spec: TaskSpec,
    instances: InstanceSet,
    n: int,
    split: str,
    seed: int,
    max_tries: int = 200,
    uniform: bool | None = None,
) -> list[Layout]:
    """Draw ``n`` layouts of ``spec`` from ``split`` instances, deterministically for ``seed``.

    Positions cover the range boundaries first for the train split and are uniform for unseen;
    ``uniform=True`` draws training instances at uniform positions (held-out scenes of the
    training objects).
    """
    boundary_first = split == "train" if uniform is None else not uniform
    rng = np.random.default_rng(seed)
    pools = _pools(spec, instances, split)
    # Per slot an independent design; a different corner order per slot pairs the corners differently.
    designs: list[np.ndarray | None] = []
    lines: dict[int, int] = {}  # slot -> the axis its range varies along, for slots whose range is a line
    for s, slot in enumerate(spec.slots):
        flat = [slot.x[0] == slot.x[1], slot.y[0] == slot.y[1]]
        if boundary_first and sum(flat) == 1:  # e.g. the drawer's opening: designed after the others
            lines[s] = flat.index(False)
            designs.append(None)
            continue
        d = _unit_design(n, rng, boundary_first=boundary_first, dims=2 + len(slot.extra_ranges),
                         design=spec.layout_design)
        if boundary_first:
            for start in range(0, min(n, 2 ** (2 + len(slot.extra_ranges))), 4):  # each block of corners
                d[start : min(n, start + 4)] = np.roll(d[start : min(n, start + 4)], s, axis=0)
        designs.append(d)
    for s, axis in lines.items():
        designs[s] = _line_design(n, rng, axis, [d for d in designs if d is not None])
    radix = _radix(pools)
    layouts = []
    for k in range(n):
        placements: list[Placement] = []
        for s, slot in enumerate(spec.slots):
            u = designs[s][k]
            pool = pools[s]
            inst = pool[(k // radix[s]) % len(pool)] if split == "train" else pool[rng.integers(len(pool))]
            for _ in range(max_tries):  # slots whose ranges overlap (stock tasks) must not collide
                x = float(slot.x[0] + u[0] * (slot.x[1] - slot.x[0]))
                y = float(slot.y[0] + u[1] * (slot.y[1] - slot.y[0]))
                if all(
                    math.hypot(x - p.x, y - p.y) > inst.footprint + instances[p.instance].footprint + 0.02
                    for p in placements
                ):
                    break
                u = np.concatenate([rng.uniform(0.0, 1.0, size=2), u[2:]])  # keep z/yaw: they do not collide
            extra = {name: float(r[0] + v * (r[1] - r[0])) for (name, r), v in zip(slot.extra_ranges, u[2:])}
            placements.append(Placement(inst.id, x, y, **extra))
        distractors = _sample_distractors(spec, instances, split, placements, rng, max_tries)
        layouts.append(Layout(tuple(placements), tuple(distractors)))
    return layouts


def _pools(spec: TaskSpec, instances: InstanceSet, split: str) -> list[list[ObjectInstance]]:
    """Per slot, the ``split`` instances of its categories (and colours); ``TaskError`` if one has none."""
    pools = []
    for slot in spec.slots:
        pool = instances.select(slot.categories, split)
        pool = [i for i in pool if not slot.colors or i.color_name in slot.colors]
        if not pool:
            raise TaskError(
                f"task {spec.name}: no {split} instances of {'/'.join(slot.categories)} in {instances.source}"
            )
        pools.append(pool)
    return pools


def _radix(pools: list[list[ObjectInstance]]) -> np.ndarray:
    """Training instances: slot s takes digit s of k in the mixed radix of the pool sizes, so the
    first prod(sizes) demonstrations hold every combination (cup_stacking: both cups' sizes at
    both ends); with one multi-instance slot this is k % len(pool)."""
    return np.cumprod([1, *[len(p) for p in pools[:-1]]])


GRID_LEVELS = (0.0, 0.5, 1.0)  # a grid parameter's range minimum, midpoint and maximum


def grid_parameters(spec: TaskSpec) -> list[tuple[str, str]]:
    """The task parameters a grid spans, as (slot name, coordinate): every x, y (and z / yaw) range
    of a slot that is not a single point, in slot order (wall_avoidance: both openings' x and the
    goal's x and y, n = 4)."""
    return [
        (slot.name, name)
        for slot in spec.slots
        for name, r in (("x", slot.x), ("y", slot.y), *slot.extra_ranges)
        if r[0] != r[1]
    ]


def grid_layouts(spec: TaskSpec, instances: InstanceSet, seed: int = 0) -> list[Layout]:
    """The 3^n training layouts of the NFMP (Grid) baseline: every combination of
    :data:`GRID_LEVELS` of the n :func:`grid_parameters`, the first parameter varying slowest.

    Training instances as :func:`sample_layouts` assigns them (mixed radix over the pools);
    ``seed`` only places distractors. No collision resampling: the grid points are exact.
    """
    pools = _pools(spec, instances, "train")
    radix = _radix(pools)
    params = grid_parameters(spec)
    rng = np.random.default_rng(seed)
    layouts = []
    for k, levels in enumerate(itertools.product(GRID_LEVELS, repeat=len(params))):
        level = dict(zip(params, levels))
        placements = []
        for s, slot in enumerate(spec.slots):
            ranges = {"x": slot.x, "y": slot.y, **dict(slot.extra_ranges)}
            coords = {c: float(r[0] + level.get((slot.name, c), 0.0) * (r[1] - r[0]))
                      for c, r in ranges.items()}
            inst = pools[s][(k // radix[s]) % len(pools[s])]
            placements.append(Placement(inst.id, **coords))
        distractors = _sample_distractors(spec, instances, "train", placements, rng, 200)
        layouts.append(Layout(tuple(placements), tuple(distractors)))
    return layouts


def _sample_distractors(
    spec: TaskSpec,
    instances: InstanceSet,
    split: str,
    placed: list[Placement],
    rng: np.random.Generator,
    max_tries: int,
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
                math.hypot(x - p.x, y - p.y) > inst.footprint + instances[p.instance].footprint + 0.035
                for p in [*placed, *out]
            )
            if clear:
                out.append(Placement(inst.id, float(x), float(y)))
                break
    return out


# ------------------------------------------------------------------------------------------------
# Multi-object scenes: listed objects (several instances per category) placed without overlap
# ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ObjectEntry:
    """One ``objects:`` entry: an instance id (optional ``x``, ``y``) or ``count`` of a category."""

    instance: str | None = None
    category: str | None = None
    count: int = 1
    x: float | None = None
    y: float | None = None

    def to_yaml(self) -> dict[str, Any]:
        if self.instance is not None:
            out: dict[str, Any] = {"instance": self.instance}
            if self.x is not None:
                out.update(x=self.x, y=self.y)
            return out
        return {"category": self.category, "count": self.count}


@dataclass
class SceneDrawConfig(Config):
    """How drawn objects are placed: slot ranges widened by ``margin``, footprints kept ``gap`` apart (m)."""

    VERSION = 1

    margin: float = 0.03  # widening of the slot ranges, m
    gap: float = 0.01  # least distance between two objects' footprints, m
    max_tries: int = 100  # position draws per object
    restarts: int = 50  # whole re-draws when an object finds no room

    def validate(self) -> None:
        check(self.margin >= 0 and self.gap >= 0, "margin and gap must be non-negative")
        check(self.max_tries >= 1 and self.restarts >= 1, "max_tries and restarts must be at least 1")


def half_extent(inst: ObjectInstance) -> tuple[float, float]:
    """Axis-aligned half extent (x, y) of an object's footprint; targets are never rotated."""
    if inst.category in ("box", "paper"):
        return float(inst.params["half_x"]), float(inst.params["half_y"])
    return inst.footprint, inst.footprint


def _overlaps(
    a: ObjectInstance, pa: tuple[float, float], b: ObjectInstance, pb: tuple[float, float], gap: float
) -> bool:
    (ax, ay), (bx, by) = half_extent(a), half_extent(b)
    return abs(pa[0] - pb[0]) < ax + bx + gap and abs(pa[1] - pb[1]) < ay + by + gap


def _slot_for(spec: TaskSpec, inst: ObjectInstance) -> int:
    """The slot whose categories hold ``inst`` (objects of other categories: the pick slot)."""
    for k, slot in enumerate(spec.slots):
        if inst.category in slot.categories:
            return k
    return next(k for k, s in enumerate(spec.slots) if s.role == "pick")


def scene_layout(
    spec: TaskSpec,
    instances: InstanceSet,
    objects: tuple[ObjectEntry, ...] | list[ObjectEntry],
    seed: int,
    split: str = "unseen",
    config: SceneDrawConfig | None = None,
) -> Layout:
    """The :class:`Layout` of a multi-object scene, deterministic for ``seed``.

    Slot ``k`` holds the first listed object of slot ``k``'s categories; every other object is a
    distractor. ``count`` entries draw distinct instances of ``split`` not named elsewhere.
    """
    config = config or SceneDrawConfig()
    config.validate()
    rng = np.random.default_rng(seed)
    named = {o.instance for o in objects if o.instance is not None}
    chosen: list[tuple[ObjectInstance, tuple[float, float] | None]] = []
    for entry in objects:
        if entry.instance is not None:
            chosen.append((instances[entry.instance], None if entry.x is None else (entry.x, entry.y)))
            continue
        taken = named | {inst.id for inst, _ in chosen}
        pool = [i for i in instances.select([entry.category], split) if i.id not in taken]
        if len(pool) < entry.count:
            raise TaskError(f"scene needs {entry.count} {split} instances of {entry.category!r}, "
                            f"{instances.source} has {len(pool)} left")
        for k in rng.permutation(len(pool))[: entry.count]:
            chosen.append((pool[int(k)], None))
    ids = [inst.id for inst, _ in chosen]
    if len(set(ids)) != len(ids):
        raise TaskError(f"scene lists an instance twice: {sorted({i for i in ids if ids.count(i) > 1})}")
    # Fixed positions first, then drawn ones (largest first: they are the hardest to fit).
    placed: list[tuple[ObjectInstance, tuple[float, float]]] = [(i, p) for i, p in chosen if p is not None]
    for a, (inst, p) in enumerate(placed):
        for other, q in placed[:a]:
            if _overlaps(inst, p, other, q, 0.0):
                raise TaskError(f"scene: {inst.id} at {p} overlaps {other.id} at {q}")
    drawn = sorted((i for i, p in chosen if p is None), key=lambda i: -math.prod(half_extent(i)))
    placed = _draw_positions(spec, drawn, placed, rng, config, seed)
    where = {inst.id: p for inst, p in placed}
    slots: list[Placement] = []
    for k, slot in enumerate(spec.slots):
        taken = {s.instance for s in slots}
        inst = next((i for i, _ in chosen if i.category in slot.categories and i.id not in taken), None)
        if inst is None:
            raise TaskError(f"scene has no object for slot {slot.name!r} ({'/'.join(slot.categories)})")
        slots.append(Placement(inst.id, *where[inst.id]))
    in_slots = {s.instance for s in slots}
    distractors = tuple(Placement(i.id, *where[i.id]) for i, _ in chosen if i.id not in in_slots)
    return Layout(tuple(slots), distractors)


def _draw_positions(
    spec: TaskSpec,
    drawn: list[ObjectInstance],
    fixed: list[tuple[ObjectInstance, tuple[float, float]]],
    rng: np.random.Generator,
    config: SceneDrawConfig,
    seed: int,
) -> list[tuple[ObjectInstance, tuple[float, float]]]:
    """Place ``drawn`` one by one by rejection; start over (up to ``restarts`` times) when one has no room."""
    for _ in range(config.restarts):
        placed = list(fixed)
        for inst in drawn:
            slot = spec.slots[_slot_for(spec, inst)]
            lo = (slot.x[0] - config.margin, slot.y[0] - config.margin)
            hi = (slot.x[1] + config.margin, slot.y[1] + config.margin)
            for _ in range(config.max_tries):
                p = (float(rng.uniform(lo[0], hi[0])), float(rng.uniform(lo[1], hi[1])))
                if not any(_overlaps(inst, p, other, q, config.gap) for other, q in placed):
                    placed.append((inst, p))
                    break
            else:
                break
        else:
            return placed
    names = ", ".join(i.id for i in drawn)
    raise TaskError(f"scene: no room for {names} without overlap in the task's slot ranges (seed {seed}); "
                    "give x, y or fewer objects")


def layout_objects(layout: Layout) -> tuple[ObjectEntry, ...]:
    """The explicit object list (slots first, with positions) that reproduces ``layout``."""
    return tuple(ObjectEntry(instance=p.instance, x=p.x, y=p.y) for p in (*layout.slots, *layout.distractors))
