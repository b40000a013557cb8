"""Shared test set-up: offline hub libraries, a private XDG_RUNTIME_DIR, the hypothesis profiles and the
pytest-xdist groups."""

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import settings

# The property and fuzz tests draw the same examples on every run (``derandomize``), so a CI run
# cannot fail on an example the last one never drew; ``HYPOTHESIS_PROFILE=explore`` draws 25x as
# many, at random, to look for new failures.
settings.register_profile("repeatable", max_examples=20, derandomize=True, database=None)
settings.register_profile("explore", max_examples=500, derandomize=False, database=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")
# two test workers share the 2 cores: one torch thread each, as sweep workers
os.environ.setdefault("LANGCOMPO_THREADS", "1")
if not os.environ.get("XDG_RUNTIME_DIR"):
    _xdg = os.path.join(tempfile.gettempdir(), f"langcompo-test-xdg-{os.getuid()}")
    os.makedirs(_xdg, mode=0o700, exist_ok=True)
    os.environ["XDG_RUNTIME_DIR"] = _xdg

# `make test` runs two pytest-xdist workers (one per core of the 2-core CI machine) with
# ``--dist loadgroup``: a worker runs each group whole. A group is a test file, or every file that
# uses one of these session fixtures (built once per worker: the CI sweep of tasks/sweeps/ci.yaml,
# the trained synthetic scene model, the tiny ball_in_box run, the tiny Grounded-SAM).
SHARED_SESSION_FIXTURES = {
    "sweep": "ci-sweep", "ci_config": "ci-sweep", "tiny_dino": "ci-sweep",
    "scenes": "synthetic-scenes", "trained": "synthetic-scenes", "corners": "synthetic-scenes",
    "tiny": "tiny-run",
    "tiny_grounded_sam": "tiny-grounded-sam",
}


def pytest_collection_modifyitems(config, items):
    groups: dict[Path, str] = {}
    for item in items:
        path = Path(str(item.fspath))
        groups.setdefault(path, str(path))
        for name in item.fixturenames:
            if name in SHARED_SESSION_FIXTURES:
                groups[path] = SHARED_SESSION_FIXTURES[name]
    for item in items:
        item.add_marker(pytest.mark.xdist_group(groups[Path(str(item.fspath))]))
