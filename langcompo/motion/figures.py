"""The gating figure: w_i(t) over time with the phase boundaries (the paper's Fig. 1, bottom row)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from langcompo.io import atomic_path
from langcompo.motion.trajectory import gripper_edges
from langcompo.types import Trajectory


def write_gating_figure(
    path: str | Path,
    trajectory: Trajectory,
    slot_names: Sequence[str],
    phase_boundaries: Sequence[int] | np.ndarray = (),
    title: str | None = None,
) -> Path:
    """Plot each object's gating weight w_i(t) and write the figure to ``path`` (PNG/PDF by suffix).

    phase_boundaries: step indices drawn as vertical dotted lines (e.g. a demonstration's
    ``phases``, or gripper edges); the predicted gripper edges are marked on the top axis.
    """
    gating = np.asarray(trajectory.gating)  # [T, N]
    if gating.shape[1] != len(slot_names):
        raise ValueError(f"{len(slot_names)} slot names for {gating.shape[1]} gating weights")
    t = np.asarray(trajectory.t)  # [T]
    fig, ax = plt.subplots(figsize=(7.0, 2.6), constrained_layout=True)
    for i, name in enumerate(slot_names):
        ax.plot(t, gating[:, i], lw=2, label=name)
    for b in phase_boundaries:
        if 0 < int(b) < len(t):
            ax.axvline(t[int(b)], color="0.4", ls=":", lw=1)
    edges = gripper_edges(trajectory.mu[:, 6])
    ax.set_xticks(t[edges], minor=True)
    ax.tick_params(axis="x", which="minor", length=8, color="black", top=True, bottom=False)
    ax.set_xlim(t[0], t[-1])
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("normalised time t")
    ax.set_ylabel("gating weight $w_i(t)$")
    ax.legend(loc="center right", frameon=False)
    if title:
        ax.set_title(title)
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", dpi=150)
    plt.close(fig)
    return path
