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

.PHONY: demo demo-all test lint typecheck pytest bench clean venv browser docs docs-strict

venv: $(STAMP)

# The report's browser tests drive Debian's chromium (/usr/bin/chromium) with playwright (never
# `playwright install`: it downloads a browser). Installed here when missing and we are root (a fresh CI machine);
# otherwise the tests say how to install it, and fail under CI (CI=true).
CHROMIUM ?= /usr/bin/chromium
browser:
	@if [ -x "$(CHROMIUM)" ]; then :; \
	elif [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
		echo "installing chromium for the report's browser tests"; \
		apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium; \
	else echo "note: $(CHROMIUM) is missing (as root: apt-get install -y chromium); the browser tests need it"; fi

$(STAMP): requirements.txt pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade "pip>=24"
	$(PY) -m pip install --quiet -r requirements.txt
	$(PY) -m pip install --quiet --no-deps --no-build-isolation -e .
	touch $(STAMP)

# The main job: the TriFinger hand moves a cube on MuJoCo; the run folder and its HTML report (path printed).
demo: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/handdyn demo --section report

demo-all: $(STAMP)
	MPLBACKEND=Agg $(VENV)/bin/handdyn demo

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks

typecheck: $(STAMP)
	$(VENV)/bin/mypy

# The documentation site (Sphinx, docs/conf.py): the API reference from the docstrings and the tutorials executed.
# `make docs` builds it into docs/_build/html (open docs/_build/html/index.html); `make test` rebuilds it from
# scratch with warnings as errors (a broken cross-reference, an undocumented public name, a docstring that does not
# parse, a tutorial block that fails), then tests/test_docs_site.py checks that build.
DOCS_OUT := docs/_build
SPHINX := MPLBACKEND=Agg $(PY) -m sphinx -b html -q docs $(DOCS_OUT)/html -d $(DOCS_OUT)/doctrees
docs: $(STAMP)
	$(SPHINX)
	@echo "the site: $(DOCS_OUT)/html/index.html"

docs-strict: $(STAMP)
	$(SPHINX) -W --keep-going -E

# Both cores: pytest-xdist with one test file per worker at a time (a file's tests keep their order and share their
# module-level fixtures); TEST_WORKERS=0 runs in one process.
TEST_WORKERS ?= 2
pytest: $(STAMP) browser docs-strict
	HANDDYN_DOCS_SITE=$(DOCS_OUT)/html MPLBACKEND=Agg $(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

test: lint typecheck pytest

bench: $(STAMP)
	$(PY) benchmarks/run_all.py

clean:
	rm -rf $(VENV) docs/_build docs/api build *.egg-info src/*.egg-info .pytest_cache .mypy_cache .ruff_cache
