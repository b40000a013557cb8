"""The ``--search FIELD=VALUE`` option the scene benchmarks share: override a run's SearchConfig
for one measurement, leaving the trained run as it is."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any


def add_search_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--search", action="append", default=[], metavar="FIELD=VALUE",
                        help="override a SearchConfig field of the run's search (repeatable), e.g. "
                             "refine_steps=60")


def with_search_overrides(run: Any, items: list[str]) -> dict[str, Any]:
    """Replace ``run.config.search`` by a copy with the ``FIELD=VALUE`` items applied (each value
    cast to the field's type); returns the overrides, for the results file."""
    search = run.config.search
    overrides = {k: type(getattr(search, k))(v) for k, v in (item.split("=", 1) for item in items)}
    run.config = dataclasses.replace(run.config, search=dataclasses.replace(search, **overrides))
    return overrides
