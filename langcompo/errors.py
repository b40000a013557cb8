"""User-facing errors and the one function that prints them.

Anything a user can cause (a bad file, an unknown task, a prompt that matches nothing) raises a
:class:`LangcompoError`; the CLI, trial scripts and the shell print its message on one line with
:func:`print_error` and the CLI exits with code 2. Other exceptions are bugs and keep their traceback.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rich.console import Console


class LangcompoError(Exception):
    """An error caused by the user's input, reported as one line and exit code 2."""


class DatasetError(LangcompoError):
    """A dataset file is missing, corrupted, or belongs to another task."""


class CheckpointError(LangcompoError):
    """A checkpoint folder is missing, incomplete, or does not match what loads it."""


class TaskError(LangcompoError):
    """An unknown task or an invalid task spec or instance file."""


class OutputBusyError(LangcompoError):
    """Another live langcompo process is writing the output a command was asked to write."""


class InstructionError(LangcompoError):
    """A plain-English instruction names no object, or one the task's slots cannot take unambiguously."""


def error_line(error: BaseException | str) -> str:
    """``error: <message>`` on one line (newlines and runs of spaces in the message collapsed)."""
    return "error: " + " ".join(str(error).split())


def print_error(error: BaseException | str, console: Console | None = None) -> None:
    """Print :func:`error_line` on ``console`` (default: a stderr console), red where it is a terminal."""
    if console is None:
        from rich.console import Console

        console = Console(stderr=True)
    console.print(error_line(error), style="red", markup=False, highlight=False, soft_wrap=True)
