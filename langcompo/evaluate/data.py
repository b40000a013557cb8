"""The datasets an evaluation trains and measures on, collected once and shared by every job.

Per task (``data/`` is not versioned; files are collected on first use and resumed if cut off)::

    data/<task>_train<N>_s<seed>.h5    N demonstrations of the *training* instances (corners-first
                                       layouts); a job with training size n takes the first n, so
                                       every method and size sees nested subsets of the same demos
    data/<task>_unseen<M>_s<seed>.h5   M demonstrations of *unseen* instances: the held-out set that
                                       MED is measured on (category generalisation)
    data/<task>_grid_s<seed>.h5        the 3^n grid over the task parameters (training instances),
                                       the training data of the grid methods (NFMP (Grid))
"""

from __future__ import annotations

from pathlib import Path

from langcompo.data.dataset import Dataset, load_dataset
from langcompo.errors import LangcompoError
from langcompo.sim.collect import collect
from langcompo.sim.layout import grid_parameters
from langcompo.sim.spec import load_task

DATA_DIR = Path("data")
TRAIN_SEED = 0
HELDOUT_SEED = 1


def train_path(task: str, size: int, data_dir: Path = DATA_DIR, seed: int = TRAIN_SEED) -> Path:
    return Path(data_dir) / f"{task}_train{size}_s{seed}.h5"


def heldout_path(task: str, size: int, data_dir: Path = DATA_DIR, seed: int = HELDOUT_SEED) -> Path:
    return Path(data_dir) / f"{task}_unseen{size}_s{seed}.h5"


def grid_path(task: str, data_dir: Path = DATA_DIR, seed: int = TRAIN_SEED) -> Path:
    return Path(data_dir) / f"{task}_grid_s{seed}.h5"


def grid_size(task: str) -> int:
    """3^n: the demonstrations of ``task``'s grid over its n task parameters."""
    return 3 ** len(grid_parameters(load_task(task)))


def ensure_dataset(path: str | Path, task: str, n: int, split: str, seed: int, uniform: bool = False,
                   grid: bool = False) -> Path:
    """Collect ``n`` demonstrations of ``task`` into ``path`` unless a finished file is there
    (a partial one is resumed); ``uniform``: held-out layouts of the training split; ``grid``: the
    grid layouts (``n`` the grid's size)."""
    path = Path(path)
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        collect(task, n, split, seed, path, uniform=uniform, grid=grid)
    return path


def ensure_grid_data(task: str, data_dir: Path = DATA_DIR) -> Path:
    """The grid training pool of ``task`` (collected if missing)."""
    return ensure_dataset(grid_path(task, data_dir), task, grid_size(task), "train", TRAIN_SEED, grid=True)


def ensure_task_data(task: str, train_size: int, heldout: int, data_dir: Path = DATA_DIR,
                     pool: bool = True) -> tuple[Path, Path]:
    """The training pool and the unseen held-out set of ``task`` (collected if missing; the pool
    only if ``pool``: a sweep of grid methods alone does not use it)."""
    train = train_path(task, train_size, data_dir)
    if pool:
        ensure_dataset(train, task, train_size, "train", TRAIN_SEED)
    held = ensure_dataset(heldout_path(task, heldout, data_dir), task, heldout, "unseen", HELDOUT_SEED)
    return train, held


def subset(dataset: Dataset, n: int, source: str) -> Dataset:
    """The first ``n`` demonstrations (``source`` names the subset in run folders)."""
    if n > len(dataset):
        raise LangcompoError(f"a training size of {n} needs {n} demonstrations; {source} holds "
                             f"{len(dataset)}")
    return dataset.select(list(range(n)), source=source)


def load_subset(path: Path, task: str, n: int) -> Dataset:
    """Load the training pool at ``path`` and keep its first ``n`` demonstrations."""
    return subset(load_dataset(path, task=task), n, f"{path}[:{n}]")
