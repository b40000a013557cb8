"""One writer per output: a second ``train``, ``collect`` or ``sweep`` on the ``--out`` another live
process writes is refused in one line (exit 2) before it writes anything; the lock dies with its
process (SIGKILL included) and never sits inside the output."""

from __future__ import annotations

import errno
import json
import os
import signal
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from cli_data import fake_dataset

from langcompo import io as lio
from langcompo.app import main
from langcompo.errors import OutputBusyError
from langcompo.io import lock_file, output_lock

ROOT = Path(__file__).resolve().parents[2]

HOLDER = """
import sys, time
from contextlib import ExitStack
from langcompo.io import output_lock
with ExitStack() as stack:
    for path in sys.argv[1:]:
        stack.enter_context(output_lock(path))
    print("locked", flush=True)
    time.sleep(120)
"""


def _hold(*paths: Path) -> subprocess.Popen:
    """A second process holding the locks of ``paths`` (it has them once it printed "locked")."""
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, *map(str, paths)], stdout=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


@pytest.fixture
def holder(tmp_path: Path) -> Iterator[tuple[subprocess.Popen, dict[str, Path]]]:
    outs = {"collect": tmp_path / "d.h5", "train": tmp_path / "runs" / "r", "sweep": tmp_path / "sweep"}
    proc = _hold(*outs.values())
    try:
        yield proc, outs
    finally:
        proc.kill()
        proc.wait()


def _run(args: list[str], capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as info:
        main(args)
    captured = capsys.readouterr()
    return info.value.code, captured.out + captured.err


def test_a_second_writer_of_the_same_output_is_refused_in_one_line(holder, tmp_path, capsys,
                                                                     monkeypatch) -> None:
    proc, outs = holder
    monkeypatch.chdir(tmp_path)
    data = fake_dataset(tmp_path / "train.h5")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    commands = {
        "collect": ["collect", "ball_in_box", "--demos", "1", "--out", str(outs["collect"])],
        "train": ["train", "ball_in_box", "--data", str(data), "--out", str(outs["train"])],
        "sweep": ["sweep", str(ROOT / "tasks" / "sweeps" / "ci.yaml"), "--out", str(outs["sweep"])],
    }
    for name, args in commands.items():
        code, output = _run(args, capsys)
        assert code == 2, (name, output)
        assert output.strip() == (f"error: {outs[name]} is being written by another langcompo process "
                                  f"(pid {proc.pid}); wait for it or choose another --out"), output
    # nothing written: no output, no .partial, no data collected for the sweep, no run folder
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_a_killed_writer_leaves_the_output_free(holder, tmp_path) -> None:
    proc, outs = holder
    with pytest.raises(OutputBusyError, match=f"pid {proc.pid}"):
        with output_lock(outs["collect"]):
            pass
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    for out in outs.values():
        assert lock_file(out).exists()  # left behind by the killed process, but held by nobody
        with output_lock(out) as lock:
            assert json.loads(lock.read_text())["pid"] == os.getpid()
        assert not lock.exists()


def test_the_lock_sits_beside_the_output_and_nests_in_one_process(tmp_path) -> None:
    run = tmp_path / "run"
    with output_lock(run) as lock:
        assert lock == tmp_path / ".run.lock" and not run.exists()
        with output_lock(tmp_path / "." / "run"):  # the same output, entered again: not refused
            pass
        assert lock.exists()
        holder = json.loads(lock.read_text())
        assert holder["pid"] == os.getpid() and holder["host"] == socket.gethostname()
    assert list(tmp_path.iterdir()) == []


def test_without_flock_a_dead_holders_lock_is_stale(tmp_path, monkeypatch) -> None:
    """A file system without flock: the lock file is the lock, taken over when its PID is gone."""
    def no_flock(fd: int, op: int) -> None:
        raise OSError(errno.ENOLCK, "no locks available")

    monkeypatch.setattr(lio.fcntl, "flock", no_flock)
    out = tmp_path / "d.h5"
    dead = subprocess.Popen(["true"])
    dead.wait()
    lock_file(out).write_text(json.dumps({"pid": dead.pid, "host": socket.gethostname()}))
    with output_lock(out) as lock:
        assert json.loads(lock.read_text())["pid"] == os.getpid()
    assert not lock.exists()
    alive = os.getppid()
    lock_file(out).write_text(json.dumps({"pid": alive, "host": socket.gethostname()}))
    with pytest.raises(OutputBusyError, match=f"pid {alive}\\)"):
        with output_lock(out):
            pass
    lock_file(out).write_text(json.dumps({"pid": alive, "host": "elsewhere"}))
    with pytest.raises(OutputBusyError, match=f"pid {alive} on elsewhere"):
        with output_lock(out):
            pass
