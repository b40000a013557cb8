"""Datasets the benchmarks need, collected on first use (``data/`` is not versioned)."""

from __future__ import annotations

from pathlib import Path

from langcompo.evaluate.data import ensure_dataset as collect_missing


def ensure_dataset(path: str | Path, task: str, split: str, seed: int, uniform: bool,
                   demos: int = 20) -> Path:
    """Collect ``demos`` demonstrations into ``path`` unless it exists (resumes a partial one)."""
    if not Path(path).is_file():
        print(f"collecting {path} ({task}, {split}, seed {seed}{', uniform' if uniform else ''})", flush=True)
    return collect_missing(path, task, demos, split, seed, uniform=uniform)


