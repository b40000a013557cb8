"""One progress helper for every long loop: a rich progress bar, quiet when not on a terminal."""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

console = Console(stderr=True)
# Bars open at once (training's scene and motion models on two threads) share one live display: rich
# draws one at a time. _live is that display while _users > 0 bars use it.
_lock = threading.Lock()
_live: Progress | None = None
_users = 0


def _enabled() -> bool:
    return sys.stderr.isatty()


@contextmanager
def progress_bar(description: str, total: int) -> Iterator[Callable[..., None]]:
    """Yield ``advance(n=1, **fields)``; draws a bar on a terminal, nothing otherwise.

    ``fields`` are shown after the bar (e.g. ``loss=0.01``), so training loops report their metric.
    """
    if not _enabled():
        yield lambda n=1, **fields: None
        return
    global _live, _users
    with _lock:
        if _live is None:
            _live = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                             TimeElapsedColumn(), TimeRemainingColumn(), TextColumn("{task.fields[info]}"),
                             console=console, transient=False)
            _live.start()
        _users += 1
        progress = _live
    task = progress.add_task(description, total=total, info="")

    def advance(n: int = 1, **fields: float | str) -> None:
        info = "  ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in fields.items())
        progress.update(task, advance=n, info=info)

    try:
        yield advance
    finally:
        with _lock:
            _users -= 1
            if _users == 0:
                progress.stop()
                _live = None
