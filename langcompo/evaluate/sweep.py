"""Run a sweep's job manifest on a backend, then write its report.

Backends:
- ``local`` (default): a process pool of ``workers`` processes (spawned, one torch thread each);
  ``workers=1`` runs the jobs in this process, one after another.
- ``ray``: one Ray task per job on the cluster that ``ray.init()`` connects to (``RAY_ADDRESS``, or a
  local Ray instance). Ray is not a dependency: ``pip install ray`` on the cluster; every node needs
  this repository and the sweep's data folder at the same path (a shared file system).

Data are collected first, in this process (ManiSkill collection is not parallelised here); jobs
run in two waves so the second reuses the models of the first (see :func:`jobs.waves`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from langcompo.errors import LangcompoError
from langcompo.evaluate.data import ensure_task_data
from langcompo.evaluate.jobs import Job, SweepConfig, manifest, run_job, waves
from langcompo.evaluate.report import write_report
from langcompo.progress import progress_bar

BACKENDS = ("local", "ray")


def _worker_init() -> None:
    import torch

    torch.set_num_threads(1)
    os.environ.setdefault("LANGCOMPO_THREADS", "1")


def _run_local(jobs: list[Job], config: SweepConfig, root: Path, workers: int, done: Callable[[Job, dict], None]) -> None:
    if workers == 1:
        for job in jobs:
            done(job, run_job(job, config, root))
        return
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_worker_init) as pool:
        futures = {pool.submit(run_job, job, config, root): job for job in jobs}
        for future in as_completed(futures):
            done(futures[future], future.result())


def _run_ray(jobs: list[Job], config: SweepConfig, root: Path, done: Callable[[Job, dict], None]) -> None:
    try:
        import ray
    except ImportError as exc:
        raise LangcompoError("the ray backend needs Ray: pip install ray (and a cluster to connect to via RAY_ADDRESS)") from exc
    ray.init(ignore_reinit_error=True)
    remote = ray.remote(num_cpus=1)(run_job)
    pending = {remote.remote(job, config, str(root.resolve())): job for job in jobs}
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1)
        for ref in ready:
            done(pending.pop(ref), ray.get(ref))


def finished_results(config: SweepConfig, root: Path) -> tuple[list[dict], list[Job]]:
    """The results of the manifest's jobs found in ``root`` and the jobs still missing."""
    from langcompo.io import read_json

    done, missing = [], []
    for job in manifest(config):
        path = root / "jobs" / job.key / "result.json"
        (done.append(read_json(path)) if path.is_file() else missing.append(job))
    return done, missing


def write_sweep_report(config: SweepConfig, root: str | Path) -> Path:
    """The report of every job of the manifest finished in ``root`` so far (runs nothing)."""
    results, missing = finished_results(config, Path(root))
    return write_report(config, results, Path(root) / "report", missing=[j.key for j in missing])


def run_sweep(config: SweepConfig, root: str | Path, backend: str = "local", workers: int = 1, tasks: tuple[str, ...] | None = None) -> Path:
    """Collect the data, run every job not run before, and write the report; returns the report folder.

    ``tasks`` restricts this invocation to some of the manifest's tasks; the report covers every
    job of the manifest finished so far and lists the missing ones.
    """
    if backend not in BACKENDS:
        raise LangcompoError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if workers < 1:
        raise LangcompoError("--workers must be at least 1")
    root = Path(root)
    unknown = sorted(set(tasks or ()) - set(config.tasks))
    if unknown:
        raise LangcompoError(f"tasks {unknown} are not in the sweep {config.name} ({', '.join(config.tasks)})")
    selected = tuple(tasks or config.tasks)
    for task in selected:
        ensure_task_data(task, config.pool_size, config.heldout, Path(config.data_dir))
    jobs = [j for j in manifest(config) if j.task in selected]
    with progress_bar(f"sweep {config.name}", len(jobs)) as advance:
        def done(job: Job, result: dict) -> None:
            advance(1, last=job.key)

        for wave in waves(jobs):
            if backend == "ray":
                _run_ray(wave, config, root, done)
            else:
                _run_local(wave, config, root, workers, done)
    return write_sweep_report(config, root)
