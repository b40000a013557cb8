"""The paper's Fig. 1 middle row: input image, reconstruction, and one panel per object mask."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from langcompo.io import atomic_path
from langcompo.scene.config import SearchConfig
from langcompo.scene.model import SceneModel
from langcompo.scene.search import SearchResult, search


def write_scene_figure(
    path: str | Path,
    image: np.ndarray,
    reconstruction: np.ndarray,
    masks: np.ndarray,
    names: list[str] | None = None,
) -> Path:
    """Write a PNG: input [H, W, 3], reconstruction [H, W, 3] (floats in [0, 1]), masks [N, H, W] in [0, 1].

    Each mask panel shows the input dimmed outside the mask, so the reader sees what the expert
    explains. ``names`` label the mask panels (default "object i"). Returns the path.
    """
    path = Path(path)
    masks = np.asarray(masks, dtype=np.float32)
    names = names or [f"object {i}" for i in range(len(masks))]
    panels = [("input", np.clip(image, 0, 1)), ("reconstruction", np.clip(reconstruction, 0, 1))]
    for name, mask in zip(names, masks):
        panels.append((f"mask: {name}", np.clip(image, 0, 1) * (0.15 + 0.85 * mask[..., None])))
    fig, axes = plt.subplots(1, len(panels), figsize=(2.4 * len(panels), 2.6))
    for ax, (title, panel) in zip(np.atleast_1d(axes), panels):
        ax.imshow(panel, interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)
    return path


def search_and_write_figure(
    path: str | Path,
    model: SceneModel,
    image: np.ndarray,
    corners: list[np.ndarray],
    config: SearchConfig | None = None,
    masks_hint: np.ndarray | None = None,
    names: list[str] | None = None,
    seed: int = 0,
) -> SearchResult:
    """The whole figure command: search ``image`` [H, W, 3] and write its Fig. 1 panel to ``path``."""
    result = search(model, image, corners, config, masks_hint, seed)
    write_scene_figure(path, image, result.reconstruction, result.masks, names)
    return result
