# langcompo: `make demo` and `make test` set everything up on a fresh machine.
VENV   ?= .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
export XDG_RUNTIME_DIR ?= /tmp/langcompo-xdg
export HF_HUB_OFFLINE := 1
export TRANSFORMERS_OFFLINE := 1
export MS_SKIP_ASSET_DOWNLOAD_PROMPT := 1
PYTEST_ARGS ?=
# `make test` and `make test-slow` spread their tests over this many pytest-xdist workers (the CI
# machine has 2 cores; 1 runs them in one process)
TEST_WORKERS ?= 2

.PHONY: setup test test-slow demo bench bench-quick docs doctor clean

$(STAMP): pyproject.toml scripts/setup_system.sh
	bash scripts/setup_system.sh
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q torch==2.13.0
	$(PY) -m pip install -q -e '.[dev,ray]'
	touch $@

setup: $(STAMP)
	@mkdir -p -m 700 $(XDG_RUNTIME_DIR)

test: setup
	$(VENV)/bin/ruff check .
	$(PY) -m pytest -m "not slow" -q -n $(TEST_WORKERS) --dist loadgroup $(PYTEST_ARGS)

test-slow: setup
	$(PY) -m pytest -m slow -q -n $(TEST_WORKERS) --dist loadgroup $(PYTEST_ARGS)

demo: setup
	$(VENV)/bin/langcompo demo

# every benchmark at full size (results in bench/results/; long), or at toy size to check the suite runs
bench: setup
	$(PY) -m bench

bench-quick: setup
	$(PY) -m bench --quick

# the generated reference pages must be current, and the site must build without a warning
docs: setup
	$(PY) -m langcompo.reference --check
	$(VENV)/bin/mkdocs build --strict -q

doctor: setup
	$(VENV)/bin/langcompo doctor

clean:
	rm -rf $(VENV) .pytest_cache runs
