"""Atomic file writes and the checkpoint folder format shared by every trained artefact.

A checkpoint is a folder::

    config.json         {"kind": ..., "version": ..., "config": {...}, "meta": {...}}
    weights.safetensors the module's state dict (fp32 tensors)
    metrics.json        optional, whatever the trainer measured

Writes go to a temporary sibling and are renamed into place, so an interrupted job never leaves a
half-written file under the final name. :func:`output_lock` makes sure one process at a time writes
an output (a run folder, a dataset, a sweep folder).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
import socket
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from langcompo.errors import CheckpointError, LangcompoError, OutputBusyError


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # writers pick formats by suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o644)  # mkstemp creates 0600; a result file should be readable like any other
        os.replace(tmp_path, path)
    finally:
        if tmp_path.exists():
            tmp_path.unlink()


@contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``path``; it replaces ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        yield tmp
        if path.exists():
            old = path.with_name(f".{path.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            os.replace(path, old)
            os.replace(tmp, path)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, path)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def lock_file(path: str | Path) -> Path:
    """The lock file of the output ``path``: the hidden ``.<name>.lock`` beside it (not inside), so a
    run folder's files, a dataset's ``.partial`` resume and a sweep folder's jobs never include it."""
    path = Path(os.path.abspath(path))
    return path.parent / f".{path.name or 'root'}.lock"


# Lock files this process holds, with how often each was entered: a command that locks its output
# and then calls a writer that locks the same output again (``train`` both in the CLI and in
# ``pipeline.train``) must not refuse itself (flock locks conflict between file descriptors).
_held: dict[Path, int] = {}
_held_guard = threading.Lock()
# The file systems where flock(2) fails with these (some network mounts) fall back to PID checks.
_NO_FLOCK = (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL)
_UNREADABLE_GRACE_S = 10.0  # a fallback lock file without a readable holder is that young: being written


@contextmanager
def output_lock(path: str | Path) -> Iterator[Path]:
    """Hold the lock of the output ``path`` (file or folder) for the block; yields the lock file.

    The lock is an exclusive ``flock`` on :func:`lock_file`, which the OS drops when its process
    dies however it dies (SIGKILL included), so a crashed writer never blocks the next one; the file
    records the holder's PID and host for the refusal's message, and is removed when the block ends.
    On a file system without ``flock`` the file itself is the lock (created exclusively), and one
    whose PID is not alive on this host is stale and taken over. A second process asking for the lock
    while it is held gets :class:`OutputBusyError`; the same process may nest the lock freely.
    """
    lock = lock_file(path)
    with _held_guard:
        nested = lock in _held
        _held[lock] = _held.get(lock, 0) + 1
    if nested:
        try:
            yield lock
        finally:
            with _held_guard:
                _held[lock] -= 1
        return
    try:
        fd, flocked = _acquire(lock, Path(path))
    except BaseException:
        with _held_guard:
            del _held[lock]
        raise
    try:
        yield lock
    finally:
        with _held_guard:
            del _held[lock]
        _release(lock, fd, flocked)


def _acquire(lock: Path, output: Path) -> tuple[int, bool]:
    """Take ``lock`` for ``output``: its open file descriptor and whether it is flock-ed."""
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LangcompoError(f"cannot write {output}: {exc.strerror or exc}") from None
    for _ in range(100):  # each round loses only to a holder that removed the file as we opened it
        fd = _open_lock(lock, output, os.O_CREAT)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(os.pread(fd, 4096, 0))
            os.close(fd)
            raise OutputBusyError(_busy_message(output, holder)) from None
        except OSError as exc:
            os.close(fd)
            if exc.errno not in _NO_FLOCK:
                raise LangcompoError(f"cannot lock {lock} to write {output}: {exc.strerror or exc}") from None
            return _acquire_by_pid(lock, output), False
        if _same_file(fd, lock):
            _write_holder(fd)
            return fd, True
        os.close(fd)
    raise OutputBusyError(_busy_message(output, None))


def _acquire_by_pid(lock: Path, output: Path) -> int:
    """The fallback lock: create ``lock`` exclusively; an existing one whose process is gone is stale."""
    for _ in range(100):
        try:
            fd = _open_lock(lock, output, os.O_CREAT | os.O_EXCL)
        except FileExistsError:
            try:
                holder, age = _holder(lock.read_bytes()), time.time() - lock.stat().st_mtime
            except FileNotFoundError:
                continue  # released meanwhile
            if holder is None and age < _UNREADABLE_GRACE_S or holder is not None and _alive(holder):
                raise OutputBusyError(_busy_message(output, holder)) from None
            lock.unlink(missing_ok=True)  # stale: its writer died without removing it
            continue
        _write_holder(fd)
        return fd
    raise OutputBusyError(_busy_message(output, None))


def _open_lock(lock: Path, output: Path, flags: int) -> int:
    try:
        return os.open(lock, os.O_RDWR | os.O_CLOEXEC | flags, 0o644)
    except FileExistsError:
        raise
    except OSError as exc:
        raise LangcompoError(f"cannot write {output}: cannot create {lock}: {exc.strerror or exc}") from None


def _same_file(fd: int, lock: Path) -> bool:
    """Whether ``fd`` is still the file at ``lock`` (a holder releasing removes it before unlocking)."""
    try:
        st, here = os.fstat(fd), os.stat(lock)
    except FileNotFoundError:
        return False
    return (st.st_dev, st.st_ino) == (here.st_dev, here.st_ino)


def _write_holder(fd: int) -> None:
    data = json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}).encode()
    os.ftruncate(fd, 0)
    os.pwrite(fd, data + b"\n", 0)


def _holder(data: bytes) -> dict | None:
    """The ``{"pid", "host"}`` a lock file records, or None where it is empty or unreadable."""
    try:
        holder = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    ok = isinstance(holder, dict) and isinstance(holder.get("pid"), int)
    return holder if ok else None


def _alive(holder: dict) -> bool:
    """Whether the holder may still be running: a live PID on this host; a PID of another host (a
    shared folder) cannot be checked from here and counts as alive."""
    if holder.get("host") != socket.gethostname():
        return True
    try:
        os.kill(holder["pid"], 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def _busy_message(output: Path, holder: dict | None) -> str:
    if holder is None:
        who = ""
    else:
        host = holder.get("host")
        where = f" on {host}" if host and host != socket.gethostname() else ""
        who = f" (pid {holder['pid']}{where})"
    return f"{output} is being written by another langcompo process{who}; wait for it or choose another --out"


def _release(lock: Path, fd: int, flocked: bool) -> None:
    """Remove ``lock`` while still holding it, then close (so unlock) it."""
    try:
        if not flocked or _same_file(fd, lock):
            lock.unlink(missing_ok=True)
    except OSError:
        pass  # a lock file left behind is not held by anyone: the next writer takes it over
    finally:
        os.close(fd)


def write_json(path: str | Path, data: Any) -> None:
    """Write ``data`` as indented JSON, atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=False) + "\n")


def read_json(path: str | Path, expect: type | None = dict) -> Any:
    """The JSON document at ``path``; an unreadable, corrupted or (with ``expect``) mistyped file is
    a one-line :class:`CheckpointError` naming it (a run folder's ``run.json``, ``metrics.json``)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except OSError as exc:
        raise CheckpointError(f"cannot read {path}: {exc.strerror or exc}") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"corrupted {path}: not valid JSON ({exc})") from exc
    if expect is not None and not isinstance(data, expect):
        raise CheckpointError(f"corrupted {path}: expected a JSON {expect.__name__}, "
                              f"got {type(data).__name__}")
    return data


def save_checkpoint(
    folder: str | Path,
    kind: str,
    version: int,
    config: dict[str, Any],
    state: dict[str, torch.Tensor],
    meta: dict[str, Any] | None = None,
) -> None:
    """Write a checkpoint folder atomically (see module docstring for the layout)."""
    folder = Path(folder)
    with atomic_dir(folder) as tmp:
        save_file({k: v.detach().contiguous().cpu() for k, v in state.items()},
                  str(tmp / "weights.safetensors"))
        (tmp / "config.json").write_text(
            json.dumps({"kind": kind, "version": version, "config": config, "meta": meta or {}},
                       indent=2) + "\n"
        )


def load_checkpoint(folder: str | Path, kind: str, version: int) -> tuple[dict[str, Any],
                                                                          dict[str, torch.Tensor], dict]:
    """Read a checkpoint folder, checking it holds a ``kind`` checkpoint of ``version``.

    Returns ``(config, state, meta)``. Raises :class:`CheckpointError` naming what is wrong.
    """
    folder = Path(folder)
    config_file, weights_file = folder / "config.json", folder / "weights.safetensors"
    if not folder.is_dir():
        raise CheckpointError(f"no checkpoint at {folder}")
    if not config_file.is_file() or not weights_file.is_file():
        raise CheckpointError(f"incomplete checkpoint at {folder}: needs config.json and weights.safetensors")
    header = read_json(config_file)
    if header.get("kind") != kind:
        raise CheckpointError(f"{folder} holds a {header.get('kind')!r} checkpoint, expected {kind!r}")
    if header.get("version") != version:
        raise CheckpointError(f"{folder} is {kind} version {header.get('version')}, this langcompo reads "
                              f"{version}")
    try:
        state = load_file(str(weights_file))
    except Exception as exc:  # noqa: BLE001 - safetensors raises several types for corrupt files
        raise CheckpointError(f"corrupted weights in {weights_file}: {exc}") from exc
    return header["config"], state, header.get("meta", {})


class BackgroundWriter:
    """Runs file writers on one worker thread, in the order they were submitted.

    The shell hands a step's panel and video to it so that the result is printed before they are
    written; every writer still writes atomically (see :func:`atomic_dir`), so a file is either
    complete or absent. :meth:`flush` waits for everything submitted and raises the first writer's
    error; :meth:`close` flushes and stops the thread.
    """

    def __init__(self) -> None:
        self._pool: ThreadPoolExecutor | None = None
        self._pending: list[Future] = []

    def submit(self, write: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="langcompo-writer")
        self._pending.append(self._pool.submit(write, *args, **kwargs))

    @property
    def busy(self) -> bool:
        """True while a submitted writer has not finished."""
        return any(not f.done() for f in self._pending)

    def check(self) -> None:
        """Raise the first error of the writers finished so far, without waiting for the others."""
        done = [f for f in self._pending if f.done()]
        self._pending = [f for f in self._pending if not f.done()]
        first = next((f.exception() for f in done if f.exception() is not None), None)
        if first is not None:
            raise first

    def flush(self) -> None:
        pending, self._pending = self._pending, []
        errors = [f.exception() for f in pending]
        first = next((e for e in errors if e is not None), None)
        if first is not None:
            raise first

    def close(self) -> None:
        try:
            self.flush()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None
