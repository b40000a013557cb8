"""Run a sweep's job manifest on a backend, then write its report.

Backends:
- ``local`` (default): a process pool of ``workers`` processes (spawned, one torch thread each);
  ``workers=1`` runs the jobs in this process, one after another. Jobs write into the sweep folder.
- ``ray``: one Ray task per job on the cluster that ``ray.init()`` connects to (``RAY_ADDRESS``, or a
  local Ray instance; ``pip install 'langcompo[ray]'``). Workers share no file system with this
  process: inputs and results travel through Ray (:mod:`langcompo.evaluate.ray_backend`).

Data are collected first, in this process (ManiSkill collection is not parallelised here); jobs
run in two waves so the second reuses the models of the first (see :func:`jobs.waves`). Finished
jobs are found here, before anything is dispatched: an interrupted sweep run again adopts them and
redoes the jobs whose folders hold no ``result.json``. A job that raises is recorded as failed
(``failed.json`` in its folder: error, traceback, seconds) and the sweep goes on; the report lists
it, and the next run of the sweep tries it again.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import nullcontext
from multiprocessing import get_context
from pathlib import Path

from langcompo.errors import LangcompoError
from langcompo.evaluate.data import ensure_grid_data, ensure_task_data
from langcompo.evaluate.jobs import Job, SweepConfig, attempt, finished_result, manifest, waves
from langcompo.evaluate.report import write_report
from langcompo.io import output_lock, read_json, write_json
from langcompo.progress import progress_bar

BACKENDS = ("local", "ray")


def _worker_init() -> None:
    """A pool worker: one torch thread, and (Linux) killed with its driver, so that a driver
    killed outright leaves no worker behind writing into a sweep folder run again."""
    import torch

    torch.set_num_threads(1)
    os.environ.setdefault("LANGCOMPO_THREADS", "1")
    if sys.platform == "linux":
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG


def _run_local(
    jobs: list[Job], config: SweepConfig, root: Path, workers: int, done: Callable[[Job, dict], None]
) -> None:
    if workers == 1:
        for job in jobs:
            done(job, attempt(job, config, root))
        return
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init
    ) as pool:
        futures = {pool.submit(attempt, job, config, root): job for job in jobs}
        for future in as_completed(futures):
            done(futures[future], future.result())


def finished_results(config: SweepConfig, root: Path) -> tuple[list[dict], list[Job], list[dict]]:
    """The results of the manifest's jobs found in ``root``, the jobs still missing, and the
    failure records of those of them whose last attempt failed."""
    results, missing, failed = [], [], []
    for job in manifest(config):
        folder = root / "jobs" / job.key
        if (folder / "result.json").is_file():
            results.append(read_json(folder / "result.json"))
            continue
        missing.append(job)
        if (folder / "failed.json").is_file():
            failed.append(read_json(folder / "failed.json"))
    return results, missing, failed


def write_sweep_report(config: SweepConfig, root: str | Path) -> Path:
    """The report of every job of the manifest finished in ``root`` so far (runs nothing)."""
    results, missing, failed = finished_results(config, Path(root))
    # its own lock, not the sweep folder's: --report-only may run beside a running sweep, but two
    # processes must not replace the report folder at once
    with output_lock(Path(root) / "report"):
        return write_report(
            config, results, Path(root) / "report", missing=[j.key for j in missing], failed=failed
        )


def _record(job: Job, outcome: dict, root: Path) -> None:
    """Keep a failed attempt's record in the job's folder; a finished job drops an earlier one."""
    path = root / "jobs" / job.key / "failed.json"
    if "error" in outcome:
        write_json(path, outcome)
    else:
        path.unlink(missing_ok=True)


def run_sweep(
    config: SweepConfig,
    root: str | Path,
    backend: str = "local",
    workers: int = 1,
    tasks: tuple[str, ...] | None = None,
    methods: tuple[str, ...] | None = None,
    seeds: tuple[int, ...] | None = None,
) -> Path:
    """Collect the data, run every job not run before, and write the report; returns the report
    folder.

    ``tasks``, ``methods`` and ``seeds`` restrict this invocation to some of the manifest's tasks,
    methods and training seeds (e.g. one job of a finished sweep, run again to look into it); the
    report covers every job of the manifest finished so far and lists the missing and failed ones.
    """
    if backend not in BACKENDS:
        raise LangcompoError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if workers < 1:
        raise LangcompoError("--workers must be at least 1")
    root = Path(root)
    jobs = manifest(config)
    for what, asked, listed in (("tasks", tasks, config.tasks), ("seeds", seeds, config.seeds),
                                ("methods", methods, {j.method for j in jobs})):
        unknown = sorted(set(asked or ()) - set(listed))
        if unknown:
            raise LangcompoError(f"{what} {unknown} are not in the sweep {config.name} "
                                 f"({', '.join(map(str, sorted(listed)))})")
    selected = tuple(tasks or config.tasks)
    with output_lock(root):  # one process at a time runs the jobs of a sweep folder
        return _run_locked(config, root, backend, workers, jobs, selected, methods, seeds)


def _run_locked(config: SweepConfig, root: Path, backend: str, workers: int, jobs: list[Job],
                selected: tuple[str, ...], methods: tuple[str, ...] | None,
                seeds: tuple[int, ...] | None) -> Path:
    """:func:`run_sweep` once the sweep folder's lock is held: the data, the ``selected`` tasks'
    jobs of ``jobs`` (with ``methods`` and ``seeds``, if given), the report."""
    for task in selected:
        ensure_task_data(task, config.pool_for(task), config.heldout, Path(config.data_dir),
                         pool=config.runs_pool())
        if config.runs_grid(task):
            ensure_grid_data(task, Path(config.data_dir))
    jobs = [j for j in jobs if j.task in selected and (not methods or j.method in methods)
            and (not seeds or j.seed in seeds)]
    if backend == "ray":
        from langcompo.evaluate.ray_backend import ray_session

        session = ray_session(config, root)
    else:
        session = nullcontext()
    with progress_bar(f"sweep {config.name}", len(jobs)) as advance, session as ray:
        def done(job: Job, outcome: dict) -> None:
            _record(job, outcome, root)
            advance(1, last=job.key)

        for wave in waves(jobs):
            todo = []
            for job in wave:
                if finished_result(job, config, root) is None:
                    todo.append(job)
                else:
                    advance(1, last=job.key)
            if ray is not None:
                ray.run(todo, done)
            else:
                _run_local(todo, config, root, workers, done)
    return write_sweep_report(config, root)
