"""A procedural 2-D scene generator for developing and testing the embedded segmenter.

Stands in for the ManiSkill renders until those exist: cv2-drawn balls, boxes, cups and mugs,
sheets of paper, bowls, cubes and cylinders of the vocabulary's colours on a table-like background,
with distractors of other categories and unlabelled clutter. Every category has
``INSTANCES_PER_CATEGORY`` procedural instances (shape variants); the last ``UNSEEN_INSTANCES`` of
them are "unseen" and appear only in the ``unseen`` split, mirroring the issue's held-out instances.

Scene ``i`` of a generator is a pure function of ``(seed, i)``, so training can resume exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from langcompo.config import Config, check
from langcompo.segment.base import SegmentationSample
from langcompo.segment.vocabulary import Vocabulary, load_vocabulary

INSTANCES_PER_CATEGORY = 6
UNSEEN_INSTANCES = 2
SPLITS = ("train", "unseen")


@dataclass
class SyntheticConfig(Config):
    """Scene statistics. ``split`` picks train instances (0..3) or unseen ones (4..5)."""

    size: int = 128  # image side, pixels
    split: str = "train"  # instances drawn: train (0..3) or unseen (4..5)
    min_objects: int = 1  # fewest labelled objects a scene holds
    max_objects: int = 5  # most labelled objects a scene holds
    max_clutter: int = 2  # most unlabelled clutter shapes a scene holds
    scale: tuple[float, float] = (0.07, 0.12)  # object radius as a fraction of the image side

    def validate(self) -> None:
        check(self.size >= 32, "size must be >= 32")
        check(self.split in SPLITS, f"split must be one of {SPLITS}")
        check(1 <= self.min_objects <= self.max_objects <= 8, "need 1 <= min_objects <= max_objects <= 8")
        check(self.max_clutter >= 0, "max_clutter must be >= 0")
        check(0.0 < self.scale[0] <= self.scale[1] < 0.3, "scale must satisfy 0 < lo <= hi < 0.3")


def instance_ids(split: str) -> range:
    """The procedural instance ids a split draws from."""
    cut = INSTANCES_PER_CATEGORY - UNSEEN_INSTANCES
    return range(cut) if split == "train" else range(cut, INSTANCES_PER_CATEGORY)


def _shade(rgb: np.ndarray, factor: float) -> tuple[int, int, int]:
    return tuple(int(v) for v in np.clip(rgb * factor, 0, 255))


def _rotated_box(cx: float, cy: float, w: float, h: float, angle: float) -> np.ndarray:
    pts = cv2.boxPoints(((cx, cy), (w, h), angle))
    return np.round(pts).astype(np.int32)


class _Canvas:
    """An RGB layer and a mask drawn together, so every primitive lands in both."""

    def __init__(self, size: int):
        self.rgb = np.zeros((size, size, 3), np.uint8)
        self.mask = np.zeros((size, size), np.uint8)

    def poly(self, pts: np.ndarray, colour: tuple[int, int, int], in_mask: bool = True) -> None:
        cv2.fillPoly(self.rgb, [pts], colour, lineType=cv2.LINE_AA)
        if in_mask:
            cv2.fillPoly(self.mask, [pts], 255)

    def ellipse(self, c, axes, angle, colour, start=0, end=360, thickness=-1, in_mask=True) -> None:
        c = (round(c[0]), round(c[1]))
        axes = (max(1, round(axes[0])), max(1, round(axes[1])))
        cv2.ellipse(self.rgb, c, axes, angle, start, end, colour, thickness, lineType=cv2.LINE_AA)
        if in_mask:
            cv2.ellipse(self.mask, c, axes, angle, start, end, 255, thickness)

    def line(self, p0, p1, colour, thickness=1) -> None:
        p0 = (round(p0[0]), round(p0[1]))
        p1 = (round(p1[0]), round(p1[1]))
        cv2.line(self.rgb, p0, p1, colour, thickness, lineType=cv2.LINE_AA)


def _draw_ball(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    r = r * (0.65 + 0.05 * inst)
    cv.ellipse((cx, cy), (r, r), 0, _shade(rgb, 0.75))
    cv.ellipse((cx - 0.12 * r, cy - 0.12 * r), (0.85 * r, 0.85 * r), 0, _shade(rgb, 1.0))
    if inst in (1, 4):  # tennis-ball seam
        cv.ellipse((cx - r, cy), (0.9 * r, 0.9 * r), 0, (245, 245, 240), -60, 60, 1, in_mask=False)
    if inst in (2, 5):  # a stripe round the equator
        cv.ellipse((cx, cy), (r, 0.3 * r), 0, _shade(rgb, 0.5), 0, 180, 2, in_mask=False)
    cv.ellipse((cx - 0.35 * r, cy - 0.35 * r), (0.2 * r, 0.2 * r), 0, (250, 250, 250), in_mask=False)


def _draw_box(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    aspect = (1.0, 1.3, 1.6, 1.15, 1.8, 1.45)[inst]
    w, h = 2.0 * r * aspect / np.sqrt(aspect), 2.0 * r / np.sqrt(aspect)
    angle = float(rng.uniform(-25, 25))
    cv.poly(_rotated_box(cx, cy, w * 1.1, h * 1.1, angle), _shade(rgb, 0.9))
    inset = (0.72, 0.8, 0.65, 0.85, 0.75, 0.6)[inst]
    cv.poly(_rotated_box(cx, cy, w * 1.1 * inset, h * 1.1 * inset, angle), _shade(rgb, 0.5))
    if inst in (3, 4):  # open flaps
        flap = _rotated_box(cx, cy - h * 0.75, w * 1.0, h * 0.25, angle)
        cv.poly(flap, _shade(rgb, 1.1))


def _draw_cup(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    top, bottom = r * (0.75 + 0.03 * inst), r * (0.55 + 0.06 * (inst % 3))
    height = r * (1.5 + 0.1 * inst)
    y0, y1 = cy - height / 2, cy + height / 2
    body = np.array([[cx - top, y0], [cx + top, y0], [cx + bottom, y1], [cx - bottom, y1]], np.int32)
    if inst in (1, 3, 4):  # a mug: handle on one side
        side = 1 if inst != 3 else -1
        cv.ellipse((cx + side * (top + bottom) / 2, cy), (0.45 * r, 0.5 * r), 0, _shade(rgb, 0.8),
                   thickness=3)
    cv.poly(body, _shade(rgb, 0.85))
    cv.ellipse((cx, y1), (bottom, 0.25 * bottom), 0, _shade(rgb, 0.7), 0, 180)
    cv.ellipse((cx, y0), (top, 0.3 * top), 0, _shade(rgb, 1.05))
    cv.ellipse((cx, y0), (0.8 * top, 0.22 * top), 0, _shade(rgb, 0.45), in_mask=False)


def _draw_paper(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    aspect = (1.41, 1.3, 1.6, 1.0, 1.2, 1.8)[inst]
    w, h = 2.4 * r * np.sqrt(aspect), 2.4 * r / np.sqrt(aspect)
    angle = float(rng.uniform(-40, 40))
    pts = _rotated_box(cx, cy, w, h, angle)
    cv.poly(pts, _shade(rgb, 1.0))
    if inst in (2, 5):  # a folded corner
        cv.poly(np.array([pts[0], (pts[0] * 0.8 + pts[1] * 0.2), (pts[0] * 0.8 + pts[3] * 0.2)], np.int32),
                _shade(rgb, 0.8))
    if inst in (1, 4):  # printed lines
        for k in range(1, 4):
            a, b = pts[1] + (pts[0] - pts[1]) * k / 4, pts[2] + (pts[3] - pts[2]) * k / 4
            cv.line(a * 0.9 + b * 0.1, a * 0.1 + b * 0.9, _shade(rgb, 0.6))


def _draw_bowl(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    w = r * (1.1 + 0.06 * inst)
    depth = r * (0.6 + 0.05 * (inst % 3))
    cv.ellipse((cx, cy), (w, depth), 0, _shade(rgb, 0.75), 0, 180)
    cv.ellipse((cx, cy), (w, 0.35 * w), 0, _shade(rgb, 1.0))
    cv.ellipse((cx, cy), (0.85 * w, 0.27 * w), 0, _shade(rgb, 0.55), in_mask=False)
    if inst in (2, 4):  # a foot ring
        cv.ellipse((cx, cy + depth), (0.4 * w, 0.12 * w), 0, _shade(rgb, 0.6))


def _draw_cube(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    s = r * (0.85 + 0.04 * inst)
    d = s * (0.35 + 0.05 * (inst % 3))  # depth offset of the top face
    front = np.array([[cx - s / 2, cy - s / 2 + d / 2], [cx + s / 2, cy - s / 2 + d / 2],
                      [cx + s / 2, cy + s / 2 + d / 2], [cx - s / 2, cy + s / 2 + d / 2]])
    top = np.array([front[0], front[1], front[1] + [d, -d], front[0] + [d, -d]])
    side = np.array([front[1], front[1] + [d, -d], front[2] + [d, -d], front[2]])
    cv.poly(front.astype(np.int32), _shade(rgb, 0.85))
    cv.poly(top.astype(np.int32), _shade(rgb, 1.1))
    cv.poly(side.astype(np.int32), _shade(rgb, 0.6))
    if inst in (1, 5):  # a letter-block square
        cv.poly((front * 0.6 + front.mean(0) * 0.4).astype(np.int32), _shade(rgb, 1.2), in_mask=False)


def _draw_cylinder(cv: _Canvas, cx, cy, r, rgb, inst, rng) -> None:
    w = r * (0.5 + 0.05 * inst)
    h = r * (1.6 + 0.12 * (inst % 4))
    y0, y1 = cy - h / 2, cy + h / 2
    cv.poly(np.array([[cx - w, y0], [cx + w, y0], [cx + w, y1], [cx - w, y1]], np.int32), _shade(rgb, 0.85))
    cv.ellipse((cx, y1), (w, 0.3 * w), 0, _shade(rgb, 0.7), 0, 180)
    cv.ellipse((cx, y0), (w, 0.3 * w), 0, _shade(rgb, 1.15))
    if inst in (0, 3, 5):  # a label band
        band = np.array([[cx - w, cy - 0.15 * h], [cx + w, cy - 0.15 * h], [cx + w, cy + 0.15 * h],
                         [cx - w, cy + 0.15 * h]], np.int32)
        cv.poly(band, (230, 230, 225), in_mask=False)


DRAWERS = {
    "ball": _draw_ball,
    "box": _draw_box,
    "cup": _draw_cup,
    "paper": _draw_paper,
    "bowl": _draw_bowl,
    "cube": _draw_cube,
    "cylinder": _draw_cylinder,
}


def _background(size: int, rng: np.random.Generator) -> np.ndarray:
    """A table: a tinted wood-or-laminate colour, a lighting gradient, grain lines and noise."""
    base = np.array(rng.choice([(150, 110, 75), (175, 165, 150), (120, 120, 125), (195, 180, 160)]), float)
    base = base + rng.uniform(-20, 20, 3)
    yy, xx = np.mgrid[0:size, 0:size] / size
    gx, gy = rng.uniform(-0.25, 0.25, 2)
    light = 1.0 + gx * (xx - 0.5) + gy * (yy - 0.5)  # [S, S]
    img = base[None, None, :] * light[..., None]
    freq, phase = rng.uniform(20, 60), rng.uniform(0, 6.28)
    img = img * (1.0 + 0.04 * np.sin(freq * yy + 3.0 * np.sin(4 * xx) + phase))[..., None]
    if rng.random() < 0.5:  # a back wall above the table edge
        edge = int(size * rng.uniform(0.05, 0.2))
        img[:edge] = np.array(rng.uniform(60, 220, 3))
    img = img + rng.normal(0, 3.0, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def _clutter(cv: _Canvas, cx, cy, r, rng) -> None:
    """An unlabelled distractor no prompt refers to: a star or a thin stick."""
    rgb = tuple(int(v) for v in rng.uniform(30, 230, 3))
    if rng.random() < 0.5:
        n = int(rng.integers(5, 8))
        ang = np.linspace(0, 2 * np.pi, 2 * n, endpoint=False) + rng.uniform(0, 1)
        rad = np.where(np.arange(2 * n) % 2 == 0, r, 0.45 * r)
        pts = np.stack([cx + rad * np.cos(ang), cy + rad * np.sin(ang)], 1).astype(np.int32)
        cv.poly(pts, rgb)
    else:
        a = rng.uniform(0, np.pi)
        d = np.array([np.cos(a), np.sin(a)]) * r * 1.4
        cv2.line(cv.rgb, tuple(int(v) for v in (cx - d[0], cy - d[1])),
                 tuple(int(v) for v in (cx + d[0], cy + d[1])),
                 rgb, max(2, int(r * 0.25)), lineType=cv2.LINE_AA)
        cv2.line(cv.mask, tuple(int(v) for v in (cx - d[0], cy - d[1])),
                 tuple(int(v) for v in (cx + d[0], cy + d[1])),
                 255, max(2, int(r * 0.25)))


class SyntheticScenes:
    """``scenes(i) -> SegmentationSample``: scene ``i`` of an endless, seeded procedural stream."""

    def __init__(self, config: SyntheticConfig | None = None, seed: int = 0,
                 vocabulary: Vocabulary | None = None):
        self.config = config or SyntheticConfig()
        self.seed = seed
        # the default vocabulary's categories that have a drawer (not the tasks' fixtures)
        self.vocabulary = vocabulary or load_vocabulary().restricted(tuple(DRAWERS))
        missing = set(self.vocabulary.categories) - set(DRAWERS)
        if missing:
            raise ValueError(f"no synthetic drawer for categories {sorted(missing)}")

    def __call__(self, index: int) -> SegmentationSample:
        cfg, vocab = self.config, self.vocabulary
        rng = np.random.default_rng([self.seed, index, SPLITS.index(cfg.split)])
        size = cfg.size
        image = _background(size, rng)
        n_obj = int(rng.integers(cfg.min_objects, cfg.max_objects + 1))
        n_clutter = int(rng.integers(0, cfg.max_clutter + 1))
        categories = list(vocab.categories)
        colour_names = list(vocab.colours)
        instances = list(instance_ids(cfg.split))
        placed: list[tuple[float, float, float]] = []
        layers: list[tuple[np.ndarray, str, str, str] | None] = []
        for k in range(n_obj + n_clutter):
            r = size * rng.uniform(*cfg.scale)
            for _ in range(30):  # rejection-sample a spot that overlaps nothing much
                cx, cy = rng.uniform(1.6 * r, size - 1.6 * r, 2)
                if all(np.hypot(cx - x, cy - y) > 0.9 * (r + q) for x, y, q in placed):
                    break
            else:
                continue
            placed.append((cx, cy, r))
            cv = _Canvas(size)
            cv2.ellipse(image, (int(cx + 0.2 * r), int(cy + 1.1 * r)),
                        (int(1.0 * r), int(0.3 * r)), 0, 0, 360,
                        # shadow
                        tuple(int(v) for v in image[int(cy), int(cx)] * 0.75), -1, lineType=cv2.LINE_AA)
            if k < n_obj:
                category = categories[int(rng.integers(len(categories)))]
                colour = colour_names[int(rng.integers(len(colour_names)))]
                inst = instances[int(rng.integers(len(instances)))]
                rgb = np.array(vocab.colours[colour], float) + rng.uniform(-18, 18, 3)
                DRAWERS[category](cv, cx, cy, r, rgb, inst, rng)
                layers.append((cv, category, colour, f"{category}_{inst}"))
            else:
                _clutter(cv, cx, cy, r, rng)
                layers.append((cv, "", "", ""))
        masks, cats, cols, insts = [], [], [], []
        for cv, category, colour, inst in layers:
            on = cv.mask > 127
            image[on] = cv.rgb[on]
            for m in masks:  # later objects occlude earlier ones
                m &= ~on
            if category:
                masks.append(on.copy())
                cats.append(category)
                cols.append(colour)
                insts.append(inst)
        image = cv2.GaussianBlur(image, (3, 3), 0.6)
        image = np.clip(image + rng.normal(0, 2.0, image.shape), 0, 255).astype(np.uint8)
        stack = np.stack(masks) if masks else np.zeros((0, size, size), bool)
        return SegmentationSample(image=image, masks=stack, categories=cats, colours=cols, instances=insts)
