"""User-facing errors.

Anything a user can cause (a bad file, an unknown task, a prompt that matches nothing) raises a
:class:`LangcompoError`; the CLI prints its message on one line and exits with code 2. Other
exceptions are bugs and keep their traceback.
"""


class LangcompoError(Exception):
    """An error caused by the user's input, reported as one line and exit code 2."""


class DatasetError(LangcompoError):
    """A dataset file is missing, corrupted, or belongs to another task."""


class CheckpointError(LangcompoError):
    """A checkpoint folder is missing, incomplete, or does not match what loads it."""


class TaskError(LangcompoError):
    """An unknown task or an invalid task spec or instance file."""
