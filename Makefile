# Two commands on a fresh machine: `make run` (the console) and `make test` (the suite).
# Both create .venv when it is missing, (re)install the project only when pyproject.toml
# changed, install the dashboard's npm packages only when its lock file changed, and rebuild
# the dashboard only when its sources changed.

PYTHON ?= python3.11
NPM    ?= npm
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
COMPILED := $(VENV)/.compiled
FE     := frontend
FE_STAMP := $(FE)/node_modules/.installed
FE_DIST  := $(FE)/dist/index.html
FE_SRC   := $(shell find $(FE)/src $(FE)/index.html $(FE)/vite.config.ts $(FE)/tsconfig.json -type f 2>/dev/null)
CHROMIUM ?= /usr/bin/chromium
# the Python suite runs on this many pytest-xdist workers: 3 on the 2-core machine the suite is
# sized for, since its tests wait for wall time (failsafe timeouts, command deadlines, killed
# and restarted processes) for about a third of theirs, and a third worker fills those waits
# (`/usr/bin/time -v`: 119 % of a core busy with 2 workers, 382 s; 138 %, 292 s with 3);
# a test file stays on one worker (its module fixtures start a physics process once), and the
# files go out longest first (tests/conftest.py LONGEST_FILES; --no-loadscope-reorder keeps that
# order instead of xdist's by number of tests, which started 30-40 s files last)
PYTEST_WORKERS ?= 3

.PHONY: run test test-python test-frontend test-frontend-unit test-e2e lint paper bench bench-quick chromium clean api-types

$(BIN)/python:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) on PATH (make PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet uv || echo "no uv here: pip installs the project"

# the project and its dependencies by uv (from PyPI, as pip would): it downloads, installs
# and byte-compiles in parallel, ~10 s on a fresh clone where pip took 50-60 s of the
# suite's 10 minutes (without --compile-bytecode every process of the suite's first minute
# compiles the same modules again); pip when uv cannot (no uv wheel for the platform)
$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python -e '.[dev]' \
	  || $(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

$(FE_STAMP): $(FE)/package.json $(FE)/package-lock.json
	cd $(FE) && $(NPM) ci --no-audit --no-fund
	@touch $(FE_STAMP)

$(FE_DIST): $(FE_STAMP) $(FE_SRC)
	cd $(FE) && $(NPM) run build

## run: set up, build the dashboard if its sources changed, start the console
run: $(STAMP) $(FE_DIST)
	$(BIN)/uvms serve

## test: set up, lint, run the Python suite, the dashboard's unit and browser tests
# First, side by side (make -j2): the Python install and then the compiled plant's machine code
# (numba, 41-56 s on a fresh clone, cached in sim/uvms/__pycache__), and the npm
# install, the dashboard's build and its unit tests. Without this step pytest's workers would
# each compile the same kernels at once in their first test, and the installs would run one
# after the other. Then the Python suite, then the browser tests.
test:
	@$(MAKE) --no-print-directory -j2 $(COMPILED) test-frontend-unit
	@$(MAKE) --no-print-directory test-python test-e2e

# the compiled plant's kernels (sim/uvms/fastplant.py, chain.py, arm_kernel.py) and the
# batches' libm functions (sim/control/libm.py), compiled or loaded once by
# sim/uvms/precompile.py: the single run's step, the batched step, fast_accelerations and a
# recorded tick's coupling wrench (otherwise each pytest worker and campaign worker that first
# uses one compiles it), the shared accelerations first and then the rest in two processes
# (56 s on a fresh clone, 66 s in one). numba's cache checks only the file of the function it
# caches, not the files of the functions it calls: when any of the three kernels changes,
# all their caches go first.
KERNELS := sim/uvms/fastplant.py sim/uvms/chain.py sim/uvms/arm_kernel.py
$(COMPILED): $(STAMP) $(KERNELS) sim/uvms/precompile.py
	rm -f $(foreach k,$(KERNELS),$(dir $(k))__pycache__/$(basename $(notdir $(k)))*.nb[ic])
	$(BIN)/python -m sim.uvms.precompile
	@touch $(COMPILED)

test-python: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q -n $(PYTEST_WORKERS) --dist loadfile --no-loadscope-reorder \
	  --durations=15

## test-frontend: the dashboard's unit tests, then its browser tests against a real backend
test-frontend: test-frontend-unit test-e2e

test-frontend-unit: $(FE_DIST)
	cd $(FE) && $(NPM) test

test-e2e: $(STAMP) $(FE_DIST) chromium
	cd $(FE) && UVMS_E2E_REQUIRE_CHROMIUM=1 UVMS_CHROMIUM=$(CHROMIUM) $(NPM) run e2e

## chromium: Debian's chromium for the browser tests (installed when missing and root)
chromium:
	@if [ ! -x $(CHROMIUM) ]; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else echo "browser tests need Debian's chromium at $(CHROMIUM): sudo apt-get install chromium"; exit 1; fi; \
	fi

## api-types: after an API or signal-catalogue change, rewrite docs/openapi.json, the files
## generated from sim/uvms/signals.py (uvms generate), the dashboard's generated types and
## the capabilities its unit tests use
api-types: $(STAMP) $(FE_STAMP)
	$(BIN)/uvms openapi
	$(BIN)/uvms generate
	cd $(FE) && $(NPM) run gen:api
	$(BIN)/python -W ignore -c "import json; from fastapi.testclient import TestClient; \
	  from backend.app import create_app; from backend.settings import Settings; \
	  print(json.dumps(TestClient(create_app(Settings(viewer_port=0)), base_url='http://localhost').get('/api/capabilities').json(), indent=1))" \
	  > $(FE)/tests/capabilities.fixture.json

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

## paper: the paper's simulation study (Figs 5-8) into out/paper
paper: $(STAMP)
	$(BIN)/uvms paper --out out/paper

## bench: run what the README's performance table reports and write that table (about 35 min
## on an idle 2-core machine, +9 min when bench_export must record its one-hour session again)
# benchmarks/run_all.py runs one benchmark per row of README.md "Performance", in its order, with
# the settings its "conditions" column states (its BENCHES list maps each to its row); every
# figure is the median and range of 3 runs (bench_plant: 5; bench_soak: one 10-minute soak, its
# counts over the whole span). It writes out/bench/table.md (the rows, to paste into the README),
# out/bench/figures.json (every figure: median, range, each run's value, the conditions) and
# out/bench/<name>.txt (each benchmark's output). `make bench-quick`: the same chain on tiny
# sizes (about 4 min), a check that it runs end to end, not figures.
bench: $(STAMP)
	$(BIN)/python benchmarks/run_all.py

bench-quick: $(STAMP)
	$(BIN)/python benchmarks/run_all.py --quick

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache $(FE)/node_modules $(FE)/dist
