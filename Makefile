# Everything runs inside a local virtual environment created on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-stamp
# numba's on-disk cache lives in an ignored folder of the work tree.
export NUMBA_CACHE_DIR := $(CURDIR)/.cache/numba
export MPLBACKEND := Agg

.PHONY: venv test test-all reproduce bench bench-ensemble docs clean

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), "heli2dof needs Python >= 3.11"'
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# Test processes (pytest-xdist): the tests are independent and mostly one core each, so two
# processes halve the wall time on a 2-core machine (tests/conftest.py compiles the kernels once
# before they start). `make test PYTEST_WORKERS=0` runs them in this one process.
PYTEST_WORKERS ?= 2

# The representative subset: everything except the full-length end-to-end runs.
test: $(STAMP)
	$(PY) -m pytest -m "not slow" -q -n $(PYTEST_WORKERS)

# The whole suite, including the full-length runs.
test-all: $(STAMP)
	$(PY) -m pytest -q -n $(PYTEST_WORKERS)

reproduce: $(STAMP)
	$(VENV)/bin/heli2dof reproduce --out results

# The documentation site, built into site/ (ignored) in strict mode: a broken link, a missing page
# or a docstring reference that does not resolve fails the build. The tutorials are executed.
DOCS_STAMP := $(VENV)/.docs-stamp
$(DOCS_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(PY) -m mkdocs build --strict

bench: $(STAMP)
	$(PY) benchmarks/closed_loop.py
	$(PY) benchmarks/python_controller.py
	$(PY) benchmarks/sweep.py
	$(PY) benchmarks/ensemble.py
	$(PY) benchmarks/lane_loop.py
	$(PY) benchmarks/compile_time.py

# Issue 23's figures: heli2dof's batch of 64 runs beside the C anchor (built with CC, default cc,
# when there is one), simulate one by one, and 1000 runs through the sweep engine on all cores;
# then the continuous lane loop alone in CPU time (the figure that compares two trees).
bench-ensemble: $(STAMP)
	$(PY) benchmarks/ensemble.py
	$(PY) benchmarks/lane_loop.py

clean:
	rm -rf results .cache .pytest_cache .hypothesis build site src/*.egg-info
