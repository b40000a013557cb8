"""The ``ray`` sweep backend: one Ray task per job, with no file system shared with the driver.

The driver sends each task what the job reads (the task's training pool and held-out set, and
the model folders of other jobs it builds on: the ``ours`` scene model an ``ours_no_gating`` job
starts from, the plain job's model a distractor test measures) as bytes through Ray. The worker
runs the job in a temporary folder of its own and sends back the result and the model folder it
trained, packed; the driver writes both into the sweep folder (``job.json`` first, the model,
``result.json`` last and atomically), so the sweep folder looks as after a local run and every
model lives on the driver. ``result.json`` records where the job ran (``ran_on``: host, pid).

A worker that dies mid-job (killed, out of memory, its node lost) is retried by Ray on another
worker, :data:`TRIES` attempts in all; an exception raised by the job is not retried but recorded
as the job's failure. A job is written only when its task returns, so a retried job is written
once.
"""

from __future__ import annotations

import io
import os
import shutil
import socket
import tarfile
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from langcompo.errors import LangcompoError
from langcompo.evaluate.data import grid_path, heldout_path, train_path
from langcompo.evaluate.jobs import Job, SweepConfig, _job_settings, _model_dir, attempt, failure
from langcompo.io import atomic_dir, write_json

TRIES = 3  # attempts of a job whose worker dies; a dead worker is rare, three in a row is a broken node


def task_name(job: Job) -> str:
    """The Ray task's name (``ray list tasks``; a busy worker's process title is ``ray::<name>``)."""
    return f"langcompo:{job.key}"


def needed_models(job: Job) -> list[str]:
    """The model folders of other jobs (relative to the sweep folder) that ``job`` reads."""
    needed = []
    if job.method == "ours_no_gating":  # starts from the ``ours`` job's scene model and relabeling
        variant = "none" if job.variant == "distractors" else job.variant
        needed.append(_model_dir(Job(job.task, "ours", job.train_size, job.seed, variant), Path()))
    if job.variant == "distractors":  # measures the plain job's model
        needed.append(_model_dir(job, Path()))
    return [str(p) for p in needed]


def pack(root: Path, folders: list[str]) -> bytes:
    """The folders (relative to ``root``) that exist, as an uncompressed tar archive."""
    buffer = io.BytesIO()
    with tarfile.open(fileobj=buffer, mode="w") as tar:
        for folder in folders:
            if (root / folder).is_dir():
                tar.add(root / folder, arcname=folder)
    return buffer.getvalue()


def unpack(archive: bytes, root: Path, folders: list[str]) -> list[str]:
    """Extract those of ``folders`` that a :func:`pack` archive holds under ``root``, each
    atomically (a folder is replaced whole, never half-written); returns them."""
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar, tempfile.TemporaryDirectory() as tmp:
        tar.extractall(tmp, filter="data")
        found = [f for f in folders if (Path(tmp) / f).is_dir()]
        for folder in found:
            with atomic_dir(root / folder) as target:
                shutil.copytree(Path(tmp) / folder, target, dirs_exist_ok=True)
    return found


def relocate(folder: Path, old: str, new: str) -> None:
    """Rewrite the paths under the data folder ``old`` that the model's JSON files record (a run's
    ``dataset``) as under ``new``: a model travels between the driver's data folder and a worker's
    copy of it, and a run resumed or measured elsewhere checks that it is the same dataset."""
    for path in folder.rglob("*.json"):
        text = path.read_text()
        if f'"{old}/' in text:
            path.write_text(text.replace(f'"{old}/', f'"{new}/'))


def run_remote_job(job: Job, config: SweepConfig, data: dict[str, bytes], models: bytes) -> dict:
    """A job on a Ray worker, in a temporary folder: ``{"outcome", "model", "ran_on"}``.

    ``outcome`` is the result (or failure record) of :func:`attempt`; ``model`` the packed model
    folder the job trained (None when it read another job's or failed).
    """
    import torch

    torch.set_num_threads(1)  # as the local pool: one torch thread per job
    os.environ.setdefault("LANGCOMPO_THREADS", "1")
    stage = Path(tempfile.mkdtemp(prefix="langcompo-job-"))
    try:
        (stage / "data").mkdir()
        for name, blob in data.items():
            (stage / "data" / name).write_bytes(blob)
        (stage / "out").mkdir()
        staged = unpack(models, stage / "out", needed_models(job))
        here, there = str(stage / "data"), str(Path(config.data_dir))
        for folder in staged:
            relocate(stage / "out" / folder, there, here)
        outcome = attempt(job, replace(config, data_dir=here, reuse=()), stage / "out")
        own = str(_model_dir(job, Path()))
        model = None
        if own not in staged and "error" not in outcome:
            relocate(stage / "out" / own, here, there)
            model = pack(stage / "out", [own])
        return {
            "outcome": outcome,
            "model": model,
            "ran_on": {"host": socket.gethostname(), "pid": os.getpid()},
        }
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _task_data(config: SweepConfig, task: str) -> dict[str, bytes]:
    """The task's datasets the sweep's jobs read: held-out set, training pool and / or grid pool."""
    data_dir = Path(config.data_dir)
    paths = [heldout_path(task, config.heldout, data_dir)]
    if config.runs_pool():
        paths.append(train_path(task, config.pool_for(task), data_dir))
    if config.runs_grid(task):
        paths.append(grid_path(task, data_dir))
    return {p.name: p.read_bytes() for p in paths}


def _write(job: Job, config: SweepConfig, root: Path, reply: dict) -> dict:
    """Write a finished remote job into the driver's sweep folder; returns its result."""
    folder = root / "jobs" / job.key
    folder.mkdir(parents=True, exist_ok=True)
    write_json(folder / "job.json", _job_settings(job, config))
    if reply["model"]:
        unpack(reply["model"], root, [str(_model_dir(job, Path()))])
    result = {**reply["outcome"], "ran_on": reply["ran_on"]}
    write_json(folder / "result.json", result)
    return result


class RayRunner:
    """Runs jobs as Ray tasks on the cluster this process is connected to (see :func:`ray_session`)."""

    def __init__(self, ray: object, config: SweepConfig, root: Path) -> None:
        self.ray, self.config, self.root = ray, config, root
        self.remote = ray.remote(num_cpus=1, max_retries=TRIES - 1, retry_exceptions=False)(run_remote_job)
        self._data: dict[str, object] = {}

    def run(self, jobs: list[Job], done: Callable[[Job, dict], None]) -> None:
        """Run ``jobs`` on the cluster; ``done(job, outcome)`` as each one finishes or fails."""
        ray = self.ray
        pending = {}
        for job in jobs:
            if job.task not in self._data:
                self._data[job.task] = ray.put(_task_data(self.config, job.task))
            models = pack(self.root, needed_models(job))
            task = self.remote.options(name=task_name(job))  # a worker's process title: ray::<name>
            pending[task.remote(job, self.config, self._data[job.task], models)] = (job, time.perf_counter())
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            job, t0 = pending.pop(ready[0])
            try:
                reply = ray.get(ready[0])
            except ray.exceptions.RayError as exc:  # its worker died TRIES times, or Ray lost it
                done(
                    job,
                    failure(job, f"{type(exc).__name__}: {exc}".splitlines()[0], time.perf_counter() - t0),
                )
                continue
            outcome = reply["outcome"]
            done(job, outcome if "error" in outcome else _write(job, self.config, self.root, reply))


@contextmanager
def ray_session(config: SweepConfig, root: Path) -> Iterator[RayRunner]:
    """A :class:`RayRunner` for one sweep: connects (``RAY_ADDRESS``, a running local instance, or a
    new local one) unless this process is connected already, and disconnects after if it connected."""
    try:
        import ray
    except ImportError as exc:
        raise LangcompoError(
            "the ray backend needs Ray: pip install 'langcompo[ray]' (and RAY_ADDRESS for a cluster)"
        ) from exc
    connect = not ray.is_initialized()
    if connect:
        ray.init()
    try:
        yield RayRunner(ray, config, root)
    finally:
        if connect:
            ray.shutdown()
