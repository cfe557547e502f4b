# The two commands of the README. Each creates .venv itself on a fresh machine.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast lint guard

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e ".[dev,plot,bench,peers]"
	touch $(STAMP)

# The main job: plan a paper world, write the path, a picture and a rerun recording.
demo: $(STAMP)
	$(BIN)/pgpp world check worlds/paper/*
	$(BIN)/pgpp plan worlds/paper/circles-1.toml --seed 1 --out out/demo --rerun out/demo/plan.rrd

# Lint, format check, type check (mypy, configured in pyproject.toml) and the whole test
# suite (the tests and the docstring examples).
test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

# The fast tier, while developing: every test but those marked `slow` (fuzzing, signals,
# sweeps, whole benchmarks), under 90 s on 2 cores. `make test` above runs them all.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

# The benchmark guard (benchmarks/guard.py): work counters and time ratios of 23 checks
# against benchmarks/guard_baseline.json; fails a change that makes a planner several times
# slower. And the command's start-up against `python -c "import numpy, shapely, fcl"`
# (benchmarks/bench_startup.py). CI runs both after the tests.
guard: $(STAMP)
	$(BIN)/python benchmarks/guard.py
	$(BIN)/python benchmarks/bench_startup.py --check
