"""Datasets the benchmarks need, collected on first use (``data/`` is not versioned)."""

from __future__ import annotations

from pathlib import Path

from langcompo.sim.collect import collect


def ensure_dataset(path: str | Path, task: str, split: str, seed: int, uniform: bool, demos: int = 20) -> Path:
    """Collect ``demos`` demonstrations into ``path`` unless it exists (resumes a partial one)."""
    path = Path(path)
    if not path.is_file():
        print(f"collecting {path} ({task}, {split}, seed {seed}{', uniform' if uniform else ''})", flush=True)
        collect(task, demos, split, seed, path, uniform=uniform)
    return path


