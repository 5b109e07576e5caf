# Two commands on a fresh machine (see README):
#   make demo   set up the environment and run the main job on a built-in example
#   make test   set up the environment, then ruff, mypy and the whole test suite
PYTHON ?= python3
# handdyn's hot paths are compiled kernels on matrices of at most a few dozen rows; BLAS threads on such sizes only
# add synchronisation cost (and oversubscribe a 2-core machine), so tests, benchmarks and the demo run single-threaded.
export OPENBLAS_NUM_THREADS ?= 1
export OMP_NUM_THREADS ?= 1
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.handdyn-installed

.PHONY: demo test lint typecheck pytest bench clean venv

venv: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade "pip>=24"
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/handdyn demo

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

typecheck: $(STAMP)
	$(VENV)/bin/mypy

pytest: $(STAMP)
	MPLBACKEND=Agg $(PY) -m pytest -q

test: lint typecheck pytest

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
