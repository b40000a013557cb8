"""Figures a person would rather look at: the paper's Fig. 1-style panel of one generation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from langcompo.io import atomic_path
from langcompo.types import Trajectory


def write_panel(
    path: str | Path,
    image: np.ndarray,
    colorized: np.ndarray,
    reconstruction: np.ndarray,
    masks: np.ndarray,
    trajectory: Trajectory,
    uv: np.ndarray,
    slot_names: list[str],
    phases: np.ndarray | None = None,
    title: str = "",
) -> None:
    """One PNG: input, colorized image, reconstruction, model masks, gating w_i(t), and the
    predicted TCP path projected into the input image (open gripper blue, closed red).

    image, colorized, reconstruction: [H, W, 3] (uint8 or float in [0, 1]); masks: [N, H, W];
    uv: float [T, 2] pixel coordinates of the mean trajectory; phases: step index of phase starts.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = masks.shape[0]
    fig = plt.figure(figsize=(3.0 * (4 + n) / 1.6, 5.6), dpi=110)
    grid = fig.add_gridspec(2, 3 + n, height_ratios=[1.0, 0.8])
    tiles = [("input", image), ("colorized", colorized), ("reconstruction", reconstruction)]
    tiles += [(f"mask: {slot_names[i]}", masks[i]) for i in range(n)]
    for k, (name, tile) in enumerate(tiles):
        ax = fig.add_subplot(grid[0, k])
        ax.imshow(tile, cmap="gray" if tile.ndim == 2 else None, vmin=0, vmax=1 if tile.ndim == 2 else None)
        ax.set_title(name, fontsize=9)
        ax.axis("off")
    ax = fig.add_subplot(grid[1, : 2 + (n + 1) // 2])
    T = len(trajectory.t)
    steps = np.arange(T)
    for i in range(trajectory.gating.shape[1]):
        ax.plot(steps, trajectory.gating[:, i], label=slot_names[i], lw=2)
    for p in phases if phases is not None else []:
        ax.axvline(p, color="k", ls=":", lw=0.8)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("time step t")
    ax.set_ylabel("gating $w_i(t)$")
    ax.legend(loc="upper right", fontsize=8)
    ax = fig.add_subplot(grid[1, 2 + (n + 1) // 2 :])
    ax.imshow(image)
    closed = trajectory.mu[:, -1] < 0
    ax.plot(uv[:, 0], uv[:, 1], color="white", lw=0.8, alpha=0.7)
    ax.scatter(uv[~closed, 0], uv[~closed, 1], s=6, c="tab:blue", label="open")
    ax.scatter(uv[closed, 0], uv[closed, 1], s=6, c="tab:red", label="closed")
    ax.set_xlim(0, image.shape[1])
    ax.set_ylim(image.shape[0], 0)
    ax.set_title("predicted TCP path", fontsize=9)
    ax.axis("off")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
