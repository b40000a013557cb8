"""Colorized images: each prompt's mask filled with its slot's fixed colour.

In the paper's language-conditioned tasks (Sec. V, Tasks 2-3, Fig. "perception pipeline") the
scene model is trained on, and searched with, these colorized images rather than the RGB photo, so
unseen instances of a category look like the demonstrated ones. The colour depends only on the
slot index (the task spec's slot order), never on the prompt or the object.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from langcompo.io import atomic_path
from langcompo.segment.base import SegmentationResult

# Slot colours, RGB, by slot index: well separated hues that stay distinct from a grey background.
PALETTE: tuple[tuple[int, int, int], ...] = (
    (230, 25, 75),  # 0 red
    (60, 180, 75),  # 1 green
    (0, 130, 200),  # 2 blue
    (255, 225, 25),  # 3 yellow
    (145, 30, 180),  # 4 purple
    (245, 130, 48),  # 5 orange
    (70, 240, 240),  # 6 cyan
    (240, 50, 230),  # 7 magenta
)
BACKGROUND: tuple[int, int, int] = (128, 128, 128)  # the plain background of a colorized image


def slot_colors(n: int) -> np.ndarray:
    """uint8 [n, 3]: the palette colour of slots 0..n-1 (the palette repeats past 8 slots)."""
    return np.array([PALETTE[i % len(PALETTE)] for i in range(n)], np.uint8)


def colorize(
    image: np.ndarray, masks: np.ndarray, colors: np.ndarray | None = None, keep_background: bool = False
) -> np.ndarray:
    """uint8 [H, W, 3]: mask i filled with ``colors[i]`` on a plain background (or on ``image``).

    image: uint8 [H, W, 3]; masks: bool [N, H, W]; colors: uint8 [N, 3], default :func:`slot_colors`.
    Where masks overlap, the later slot wins.
    """
    masks = np.asarray(masks, bool)
    colors = slot_colors(len(masks)) if colors is None else np.asarray(colors, np.uint8)
    if colors.shape != (len(masks), 3):
        raise ValueError(f"colors must be [{len(masks)}, 3], got {colors.shape}")
    out = image.copy() if keep_background else np.empty_like(image)
    if not keep_background:
        out[:] = BACKGROUND
    for mask, color in zip(masks, colors):
        out[mask] = color
    return out


def overlay(image: np.ndarray, masks: np.ndarray, colors: np.ndarray | None = None,
            alpha: float = 0.5) -> np.ndarray:
    """uint8 [H, W, 3]: the image with each mask alpha-blended in its colour and outlined."""
    masks = np.asarray(masks, bool)
    colors = slot_colors(len(masks)) if colors is None else np.asarray(colors, np.uint8)
    out = image.astype(np.float32)
    for mask, color in zip(masks, colors):
        out[mask] = (1.0 - alpha) * out[mask] + alpha * color.astype(np.float32)
    out = np.clip(out, 0, 255).astype(np.uint8)
    for mask, color in zip(masks, colors):
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(out, contours, -1, tuple(int(c) for c in color), 1)
    return out


VIEW_SIZE = 512  # the long side, in pixels, of pictures meant for a person (the scene camera renders 128)


def overlay_view(image: np.ndarray, masks: np.ndarray, labels: list[str] | None = None,
                 colors: np.ndarray | None = None, size: int = VIEW_SIZE) -> np.ndarray:
    """uint8 [H', W', 3], long side >= ``size``: :func:`overlay` drawn on the image scaled up (bicubic,
    masks nearest), outlines 2 px, each mask labelled with its prompt just above it when ``labels``."""
    masks = np.asarray(masks, bool)  # [P, H, W]
    h, w = image.shape[:2]
    scale = max(1, int(np.ceil(size / max(h, w))))
    size_wh = (w * scale, h * scale)
    big = cv2.resize(image, size_wh, interpolation=cv2.INTER_CUBIC)
    big_masks = np.zeros((0, h * scale, w * scale), bool)  # [P, H', W']
    if len(masks):
        big_masks = np.stack([cv2.resize(m.astype(np.uint8), size_wh, interpolation=cv2.INTER_NEAREST)
                              for m in masks])
        big_masks = big_masks.astype(bool)
    colors = slot_colors(len(masks)) if colors is None else np.asarray(colors, np.uint8)
    out = overlay(big, big_masks, colors)
    for mask, color in zip(big_masks, colors):
        contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        cv2.drawContours(out, contours, -1, tuple(int(c) for c in color), 2)
    for label, mask in zip(labels or [], big_masks):
        if mask.any():
            ys, xs = np.nonzero(mask)
            org = (max(2, int(xs.mean()) - 5 * len(label)), max(14, int(ys.min()) - 6))  # just above the mask
            cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 3, cv2.LINE_AA)
            cv2.putText(out, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def _slug(prompt: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", prompt.lower()).strip("_") or "prompt"


def write_png(path: Path, rgb: np.ndarray) -> None:
    """Write an RGB (or single-channel) uint8 array as PNG, atomically."""
    data = rgb[..., ::-1] if rgb.ndim == 3 else rgb
    ok, buffer = cv2.imencode(".png", np.ascontiguousarray(data))
    if not ok:
        raise RuntimeError(f"PNG encoding failed for {path}")
    with atomic_path(path) as tmp:
        tmp.write_bytes(buffer.tobytes())


def write_segmentation_outputs(
    out_dir: str | Path,
    image: np.ndarray,
    result: SegmentationResult,
    prompts: list[str],
    colors: np.ndarray | None = None,
    keep_background: bool = False,
) -> dict[str, Path]:
    """Write ``colorized.png``, ``mask_<i>_<prompt>.png`` (0/255) per prompt and ``overlay.png``
    (:func:`overlay_view`: at least 512 px, labelled, for a person to look at).

    Returns the written paths by role (``colorized``, ``overlay``, ``mask_<i>``). Every file is
    written atomically. Prompts that were not found get an all-black mask file.
    """
    out_dir = Path(out_dir)
    if len(prompts) != len(result.masks):
        raise ValueError(f"{len(prompts)} prompts for {len(result.masks)} masks")
    colors = slot_colors(len(prompts)) if colors is None else np.asarray(colors, np.uint8)
    paths = {"colorized": out_dir / "colorized.png", "overlay": out_dir / "overlay.png"}
    write_png(paths["colorized"], colorize(image, result.masks, colors, keep_background))
    write_png(paths["overlay"], overlay_view(image, result.masks, prompts, colors))
    for i, (prompt, mask) in enumerate(zip(prompts, result.masks)):
        paths[f"mask_{i}"] = out_dir / f"mask_{i}_{_slug(prompt)}.png"
        write_png(paths[f"mask_{i}"], mask.astype(np.uint8) * 255)
    return paths


def read_mask_png(path: str | Path) -> np.ndarray:
    """bool [H, W] from a mask PNG written by :func:`write_segmentation_outputs`."""
    data = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if data is None:
        raise FileNotFoundError(path)
    return data > 127


def read_image(path: str | Path) -> np.ndarray:
    """uint8 [H, W, 3] RGB from an image file; a one-line :class:`LangcompoError` if unreadable."""
    from langcompo.errors import LangcompoError

    data = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if data is None:
        raise LangcompoError(f"cannot read an image from {path}")
    return np.ascontiguousarray(data[..., ::-1])
