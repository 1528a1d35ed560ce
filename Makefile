# Two commands on a fresh machine: `make run` (the console) and `make test` (the suite).
# Both create .venv when it is missing and (re)install the project only when pyproject.toml changed.

PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
OUT    ?= out/paper

.PHONY: run test lint paper bench clean

$(BIN)/python:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) on PATH"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

## run: set up, then run the console (until the backend lands: the paper study)
run: $(STAMP)
	$(BIN)/uvms paper --out $(OUT)

## test: set up, lint, then run the whole test suite
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

paper: run

## bench: print the benchmark figures
bench: $(STAMP)
	$(BIN)/python benchmarks/bench_reduced.py

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
