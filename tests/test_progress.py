"""Progress bars: bars open at once on two threads share one live display (rich draws one at a time)."""

import io
import threading

from rich.console import Console

from langcompo import progress


def test_bars_open_at_once_share_one_display_and_close_it(monkeypatch):
    out = io.StringIO()
    monkeypatch.setattr(progress, "_enabled", lambda: True)
    monkeypatch.setattr(progress, "console", Console(file=out, force_terminal=True, width=100))
    inside, release, errors = threading.Event(), threading.Event(), []

    def second() -> None:
        try:
            inside.wait(5)
            with progress.progress_bar("motion", 3) as advance:
                advance(3, nll=0.5)
                release.set()
        except Exception as exc:  # a second live display would raise rich's LiveError
            errors.append(exc)
            release.set()

    thread = threading.Thread(target=second)
    thread.start()
    with progress.progress_bar("scene: objects", 2) as advance:
        inside.set()
        release.wait(5)
        advance(2, loss=0.1)
        assert progress._users == 1  # the second bar closed; the display stays for this one
    thread.join(5)
    assert not errors and progress._live is None and progress._users == 0
    text = out.getvalue()
    assert "scene: objects" in text and "motion" in text and "nll=0.5" in text
    with progress.progress_bar("again", 1) as advance:  # a later bar opens a display of its own
        advance()
    assert progress._live is None
