# Two entry points for a newcomer: `make demo` and `make test`.
# Both install the exact, tested set of packages from requirements.lock (pip-compile);
# `make lock` refreshes that file from pyproject.toml's ranges, deliberately.
PYTHON    ?= python3
VENV      ?= .venv
BIN       := $(VENV)/bin
LOCK      := requirements.lock
PIP_TOOLS := pip-tools==7.7.0

$(BIN)/ujtool: pyproject.toml $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check -r $(LOCK)
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

.PHONY: setup demo test test-fast lint bench pictures lock
setup: $(BIN)/ujtool

demo: setup
	$(BIN)/ujtool estimate designs/ujtdcr-170.yaml --tendon h1=3 --tendon h2=3 --plot demo-shape.png

test: setup
	$(BIN)/python -m pytest

# The developer's loop: every test but the slow ones (the confusion matrix, the round
# trips, the emulator chains, the design files), about a minute.
test-fast: setup
	$(BIN)/python -m pytest -m "not slow"

lint: setup
	$(BIN)/ruff check ujtool tests benchmarks
	$(BIN)/mypy ujtool

# Every benchmark, written into docs/performance.md (machine, versions, date, commit).
bench: setup
	$(BIN)/python benchmarks/report.py

# The README's and docs' pictures, made again by the commands they show (tools/pictures.sh).
pictures: setup
	sh tools/pictures.sh

# Resolve pyproject.toml's ranges (runtime, the test extra and the build backend) to exact
# versions for this Python, keeping the present pins where they still fit; `make lock
# UPGRADE=1` moves every pin to the newest release in range. Review the diff, run
# `make test`, commit both files together.
lock:
	$(PYTHON) -m venv $(VENV)-lock
	$(VENV)-lock/bin/python -m pip install -q --disable-pip-version-check $(PIP_TOOLS)
	$(VENV)-lock/bin/pip-compile -q $(if $(UPGRADE),--upgrade) --extra test --all-build-deps --allow-unsafe \
	  --strip-extras --no-emit-index-url --no-emit-find-links -o $(LOCK) pyproject.toml
