"""The ``langcompo`` command line's top-level entry (``python cli.py ...``); the Typer app is
:mod:`langcompo.app`, which the installed ``langcompo`` console script runs."""

from langcompo.app import app, main

__all__ = ["app", "main"]

if __name__ == "__main__":
    main()
