"""Test helpers that interrupt a sweep for real: kill Ray workers by their task, start and signal
a sweep driver in its own process."""

import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psutil
import yaml

from langcompo.evaluate.jobs import SweepConfig


class WorkerKiller(threading.Thread):
    """SIGKILLs the Ray worker running the task ``name`` ``after`` seconds into it, up to ``times``
    times (the worker's process title is ``ray::<name>`` only while it runs the task, so a worker
    killed is one killed mid-job). Only descendants of this process are looked at."""

    def __init__(self, name: str, times: int = 1, after: float = 2.0) -> None:
        super().__init__(daemon=True)
        self.name, self.times, self.after = name, times, after
        self.killed: list[int] = []
        self.halt = threading.Event()

    def run(self) -> None:
        seen: dict[int, float] = {}
        while not self.halt.is_set() and len(self.killed) < self.times:
            for proc in psutil.Process().children(recursive=True):
                try:
                    title = proc.cmdline()
                except psutil.Error:
                    continue
                busy = bool(title) and title[0] == f"ray::{self.name}" and proc.pid not in self.killed
                if busy and time.monotonic() - seen.setdefault(proc.pid, time.monotonic()) >= self.after:
                    proc.kill()
                    self.killed.append(proc.pid)
            time.sleep(0.1)


@contextmanager
def killing(name: str, times: int = 1, after: float = 2.0) -> Iterator[WorkerKiller]:
    """A :class:`WorkerKiller` watching while the block runs."""
    killer = WorkerKiller(name, times, after)
    killer.start()
    try:
        yield killer
    finally:
        killer.halt.set()
        killer.join()


def start_driver(config: SweepConfig, root: Path, *args: str, env: dict | None = None) -> subprocess.Popen:
    """``langcompo sweep`` on ``config`` (written as a manifest beside ``root``) in a new process."""
    manifest = root.parent / f"{root.name}.yaml"
    manifest.write_text(yaml.safe_dump(config.to_dict()))
    # Ctrl-C raises KeyboardInterrupt as at a terminal, also when this process runs in the background
    # (there SIGINT is ignored, and a child inherits that)
    entry = "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); import cli; cli.main()"
    command = [sys.executable, "-c", entry, "sweep", str(manifest), "--out", str(root), *args]
    with open(
        root.parent / f"{root.name}.log", "wb"
    ) as log:  # a file, not a pipe: a full pipe would block the driver
        return subprocess.Popen(
            command, env={**os.environ, **(env or {})}, stdout=log, stderr=subprocess.STDOUT
        )


def _log(driver: subprocess.Popen) -> str:
    out = Path(driver.args[driver.args.index("--out") + 1])
    return (out.parent / f"{out.name}.log").read_text(errors="replace")[-3000:]


def interrupt_when(driver: subprocess.Popen, ready, sig: signal.Signals, timeout: float = 900) -> int:
    """Send ``sig`` to the driver once ``ready()`` holds (polled every 0.1 s); returns its exit code."""
    deadline = time.monotonic() + timeout
    while not ready():
        assert driver.poll() is None, f"the driver ended before it could be interrupted: {_log(driver)}"
        assert time.monotonic() < deadline, "the sweep never reached the state to interrupt it in"
        time.sleep(0.1)
    driver.send_signal(sig)
    return driver.wait(timeout=120)


def job_states(root: Path, keys: list[str]) -> tuple[list[str], list[str]]:
    """The jobs with a ``result.json`` and those whose folder has a ``job.json`` but no result
    (half-written)."""
    finished = [k for k in keys if (root / "jobs" / k / "result.json").is_file()]
    half = [k for k in keys if (root / "jobs" / k / "job.json").is_file() and k not in finished]
    return finished, half
