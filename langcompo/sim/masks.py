"""Coarse object masks, as the paper annotates them: one or two rectangles per object."""

from __future__ import annotations

import numpy as np

DILATE_PX = 2
SPLIT_FILL = 0.5  # below this fill ratio of its bounding box, an object gets two rectangles


def _bbox(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        return None
    return int(ys.min()), int(ys.max()), int(xs.min()), int(xs.max())


def _rect(shape: tuple[int, int], box: tuple[int, int, int, int], pad: int) -> np.ndarray:
    y0, y1, x0, x1 = box
    out = np.zeros(shape, bool)
    out[max(y0 - pad, 0) : y1 + pad + 1, max(x0 - pad, 0) : x1 + pad + 1] = True
    return out


def coarse_mask(mask: np.ndarray, pad: int = DILATE_PX) -> np.ndarray:
    """bool [H, W]: the bounding rectangle of ``mask`` dilated by ``pad`` pixels, or two rectangles
    (the mask split at its median along its longer side) when one would be mostly empty."""
    box = _bbox(mask)
    if box is None:
        return np.zeros_like(mask, bool)
    y0, y1, x0, x1 = box
    area = (y1 - y0 + 1) * (x1 - x0 + 1)
    if mask.sum() / area >= SPLIT_FILL:
        return _rect(mask.shape, box, pad)
    ys, xs = np.nonzero(mask)
    halves = np.zeros_like(mask, bool), np.zeros_like(mask, bool)
    if (x1 - x0) >= (y1 - y0):
        cut = np.median(xs)
        halves[0][ys[xs <= cut], xs[xs <= cut]] = True
        halves[1][ys[xs > cut], xs[xs > cut]] = True
    else:
        cut = np.median(ys)
        halves[0][ys[ys <= cut], xs[ys <= cut]] = True
        halves[1][ys[ys > cut], xs[ys > cut]] = True
    out = np.zeros_like(mask, bool)
    for half in halves:
        b = _bbox(half)
        if b is not None:
            out |= _rect(mask.shape, b, pad)
    return out


def coarse_masks(segmentation: np.ndarray, slot_ids: np.ndarray, pad: int = DILATE_PX) -> np.ndarray:
    """bool [N, H, W]: one coarse mask per slot id in a segmentation image."""
    return np.stack([coarse_mask(segmentation == i, pad) for i in slot_ids])
