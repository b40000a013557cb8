"""Atomic file writes and the checkpoint folder format shared by every trained artefact.

A checkpoint is a folder::

    config.json         {"kind": ..., "version": ..., "config": {...}, "meta": {...}}
    weights.safetensors the module's state dict (fp32 tensors)
    metrics.json        optional, whatever the trainer measured

Writes go to a temporary sibling and are renamed into place, so an interrupted job never leaves a
half-written file under the final name.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from langcompo.errors import CheckpointError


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
