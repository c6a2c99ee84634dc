# aspiration: set up, test, benchmark.  `make setup && make test` is all CI runs.
SHELL := /bin/bash
VENV  := .venv
PY    := $(VENV)/bin/python
MPIRUN := $(VENV)/bin/mpirun
# MUMPS/BLAS threads would oversubscribe the two cores under mpirun
export OMP_NUM_THREADS ?= 1

.PHONY: setup test test-fast lint test-serial test-mpi test-hard bench figures lock clean

setup: $(VENV)/.installed

$(VENV)/.installed: requirements.lock pyproject.toml
	@PY_FOUND=$$(scripts/find-python.sh) || exit 1; \
	echo "using $$PY_FOUND"; \
	"$$PY_FOUND" -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	@touch $@

test: lint test-serial test-mpi

# ruff (lint and format) everywhere; mypy on forms/, meshes/ and the API (pyproject.toml)
lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

# under a minute: the unit tests (no finite-element solve) and one small scene
test-fast: setup
	$(PY) -m pytest -q -m fast tests --ignore=tests/hard

test-serial: setup
	$(PY) -m pytest -q tests --ignore=tests/hard
	$(PY) -m pytest -q tests/hard -m ci

test-hard: setup
	$(PY) -m pytest -q -s tests/hard
	$(MPIRUN) -n 2 $(PY) -m pytest -q -s -m mpi -p no:cacheprovider tests/hard

test-mpi: setup
	$(MPIRUN) -n 2 $(PY) -m pytest -q -m mpi -p no:cacheprovider tests --ignore=tests/hard
	$(MPIRUN) -n 2 $(PY) -m pytest -q -m "mpi and ci" -p no:cacheprovider tests/hard

bench: setup
	$(PY) benchmarks/bench.py

figures: setup
	$(PY) docs/figures/make_figures.py --out docs/figures

lock: setup
	$(PY) -m pip freeze --exclude-editable > requirements.lock.new && mv requirements.lock.new requirements.lock

clean:
	rm -rf $(VENV) .pytest_cache
