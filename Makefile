# Two entry points for a newcomer: `make demo` and `make test`.
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

$(BIN)/ujtool: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	@touch $@

.PHONY: setup demo test lint bench
setup: $(BIN)/ujtool

demo: setup
	$(BIN)/ujtool estimate designs/ujtdcr-170.yaml --tendon h1=3 --tendon h2=3 --plot demo-shape.png

test: setup
	$(BIN)/python -m pytest

lint: setup
	$(BIN)/ruff check ujtool tests benchmarks
	$(BIN)/mypy ujtool/model

bench: setup
	$(BIN)/python benchmarks/bench_estimate.py
