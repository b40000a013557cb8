"""Synthetic 2-D scenes for developing and testing the scene model without the simulator.

A fixed textured background, a red disc and a blue square of varying side. The disc lives in the
upper band and the square in the lower band, so the objects occupy distinct regions (the paper's
assumption, Sec. III). Training positions lie on a jittered grid that includes the corners of the
range (the paper's boundary-value requirement; uniformly random training positions left a
quadrant uncovered in the prototype); held-out positions are uniform. Coarse masks are the
bounding boxes dilated by ``dilate`` px, as a rectangle annotation would be.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from langcompo.config import Config, check
from langcompo.types import SceneInputs

DISC, SQUARE = 0, 1
DISC_COLOUR = np.array([0.9, 0.15, 0.1], np.float32)
SQUARE_COLOUR = np.array([0.1, 0.25, 0.9], np.float32)


@dataclass
class SyntheticSceneConfig(Config):
    """Ranges in pixels of a ``size`` x ``size`` image; a range with lo == hi fixes that axis.

    The default disc moves along a horizontal line (1-D variation, used by the weight sweep) while
    the square varies in x, y and side.
    """

    size: int = 64  # image side, px
    disc_radius: float = 6.0  # the disc's radius, px
    disc_x: tuple[float, float] = (12.0, 52.0)  # range of the disc centre's x, px
    disc_y: tuple[float, float] = (16.0, 16.0)  # range of the disc centre's y, px
    square_x: tuple[float, float] = (14.0, 50.0)  # range of the square centre's x, px
    square_y: tuple[float, float] = (36.0, 50.0)  # range of the square centre's y, px
    square_side: tuple[float, float] = (9.0, 15.0)  # range of the square's side, px
    dilate: int = 2  # px the coarse masks reach beyond the object
    jitter: float = 0.25  # jitter of the inner layout grid points, in grid spacings
    supersample: int = 4  # subsamples per pixel axis of the anti-aliased coverage

    def validate(self) -> None:
        check(self.size >= 16, "size must be >= 16")
        for name in ("disc_x", "disc_y", "square_x", "square_y", "square_side"):
            lo, hi = getattr(self, name)
            check(lo <= hi, f"{name} must be (lo, hi) with lo <= hi")
        check(0.0 <= self.jitter < 0.5, "jitter must be in [0, 0.5)")
        check(self.supersample >= 1 and self.dilate >= 0, "supersample >= 1 and dilate >= 0")


@dataclass
class SyntheticScenes:
    """Scene inputs plus ground truth: true_masks bool [K, 2, H, W]; positions [K, 2, 2] (x, y px); sides
    [K]."""

    inputs: SceneInputs
    true_masks: np.ndarray
    positions: np.ndarray
    sides: np.ndarray


def _background(size: int) -> np.ndarray:
    """A fixed smooth texture [H, W, 3] (the same in every image, as the paper assumes)."""
    ys, xs = np.mgrid[0:size, 0:size].astype(np.float32) / size
    base = np.array([0.55, 0.5, 0.42], np.float32)
    tex = 0.08 * np.sin(2 * np.pi * (2 * xs + ys))[..., None] * np.array([1.0, 0.8, 0.6], np.float32)
    tex += 0.05 * np.cos(2 * np.pi * 3 * ys)[..., None] * np.array([0.3, 0.6, 1.0], np.float32)
    return np.clip(base + tex, 0, 1)


def _coverage(size: int, ss: int, inside) -> np.ndarray:
    """Anti-aliased coverage [H, W] of the shape ``inside(x, y)`` by ``ss`` x ``ss`` supersampling."""
    c = (np.arange(size * ss, dtype=np.float32) + 0.5) / ss
    ys, xs = np.meshgrid(c, c, indexing="ij")
    return inside(xs, ys).astype(np.float32).reshape(size, ss, size, ss).mean(axis=(1, 3))


def render_scene(
    config: SyntheticSceneConfig, disc: tuple[float, float], square: tuple[float, float], side: float
):
    """One image float32 [H, W, 3], true masks bool [2, H, W], coarse masks bool [2, H, W]."""
    s, r = config.size, config.disc_radius
    cov_disc = _coverage(s, config.supersample, lambda x, y: (x - disc[0]) ** 2 + (y - disc[1]) ** 2 <= r * r)
    h = side / 2
    cov_sq = _coverage(
        s, config.supersample, lambda x, y: (np.abs(x - square[0]) <= h) & (np.abs(y - square[1]) <= h)
    )
    image = _background(s)
    for cov, colour in ((cov_disc, DISC_COLOUR), (cov_sq, SQUARE_COLOUR)):
        image = image * (1 - cov[..., None]) + colour * cov[..., None]
    true = np.stack([cov_disc >= 0.5, cov_sq >= 0.5])
    coarse = np.zeros_like(true)
    for n, m in enumerate(cov > 0 for cov in (cov_disc, cov_sq)):
        rows, cols = np.flatnonzero(m.any(axis=1)), np.flatnonzero(m.any(axis=0))
        d = config.dilate
        coarse[n, max(rows[0] - d, 0) : rows[-1] + d + 1, max(cols[0] - d, 0) : cols[-1] + d + 1] = True
    return image.astype(np.float32), true, coarse


def _grid_1d(lo: float, hi: float, count: int, jitter: float, rng: np.random.Generator) -> np.ndarray:
    """``count`` points on linspace(lo, hi) jittered by +-``jitter`` spacing, endpoints kept at the range
    ends."""
    if count == 1 or hi == lo:
        return np.full(count, (lo + hi) / 2)
    pts = np.linspace(lo, hi, count)
    step = (hi - lo) / (count - 1)
    pts[1:-1] += rng.uniform(-jitter, jitter, count - 2) * step
    return pts


def _grid_2d(xr, yr, count: int, jitter: float, rng: np.random.Generator) -> np.ndarray:
    """``count`` jittered grid points [count, 2] over the box xr x yr; the four corners always included."""
    cols = int(np.ceil(np.sqrt(count * max(xr[1] - xr[0], 1e-6) / max(yr[1] - yr[0], 1e-6))))
    cols = min(max(cols, 2), count)
    rows = max(int(np.ceil(count / cols)), 1 if yr[0] == yr[1] else 2)
    gx = np.linspace(*xr, cols) if cols > 1 else np.array([(xr[0] + xr[1]) / 2])
    gy = np.linspace(*yr, rows) if rows > 1 else np.array([(yr[0] + yr[1]) / 2])
    cells = np.array([(x, y) for y in gy for x in gx])
    corners = [0, cols - 1, (rows - 1) * cols, rows * cols - 1]
    rest = [i for i in range(len(cells)) if i not in corners]
    chosen = sorted(set(corners))[:count] + list(rng.permutation(rest)[: max(count - len(set(corners)), 0)])
    pts = cells[np.array(chosen)]
    step = np.array([(xr[1] - xr[0]) / max(cols - 1, 1), (yr[1] - yr[0]) / max(rows - 1, 1)])
    interior = ~np.isin(np.array(chosen), corners)
    pts[interior] += rng.uniform(-jitter, jitter, (int(interior.sum()), 2)) * step
    return np.clip(pts, [xr[0], yr[0]], [xr[1], yr[1]])


def make_scenes(config: SyntheticSceneConfig, count: int, split: str, seed: int) -> SyntheticScenes:
    """``count`` scenes; ``split`` "train" (jittered grid with the range corners) or "test" (uniform)."""
    check(split in ("train", "test"), f"split must be 'train' or 'test', got {split!r}")
    rng = np.random.default_rng(seed)
    c = config
    if split == "train":
        if c.disc_y[0] == c.disc_y[1]:
            disc = np.stack([_grid_1d(*c.disc_x, count, c.jitter, rng), np.full(count, c.disc_y[0])], axis=1)
        else:
            disc = _grid_2d(c.disc_x, c.disc_y, count, c.jitter, rng)
        disc = disc[rng.permutation(count)]
        square = _grid_2d(c.square_x, c.square_y, count, c.jitter, rng)
        # Stratified sides: every training set spans the side range, extremes included.
        sides = c.square_side[0] + (c.square_side[1] - c.square_side[0]) * rng.permutation(
            np.linspace(0, 1, count)
        )
    else:
        disc = np.stack([rng.uniform(*c.disc_x, count), rng.uniform(*c.disc_y, count)], axis=1)
        square = np.stack([rng.uniform(*c.square_x, count), rng.uniform(*c.square_y, count)], axis=1)
        sides = rng.uniform(*c.square_side, count)
    return scenes_at(config, disc, square, sides)


def scenes_at(
    config: SyntheticSceneConfig, disc: np.ndarray, square: np.ndarray, sides: np.ndarray
) -> SyntheticScenes:
    """Scenes with the given disc centres [K, 2], square centres [K, 2] and sides [K] (pixels)."""
    rendered = [render_scene(config, tuple(d), tuple(s), float(a)) for d, s, a in zip(disc, square, sides)]
    images, true, coarse = (np.stack(x) for x in zip(*rendered))
    return SyntheticScenes(
        inputs=SceneInputs(images=images, masks=coarse),
        true_masks=true,
        positions=np.stack([disc, square], axis=1).astype(np.float32),
        sides=np.asarray(sides, np.float32),
    )
