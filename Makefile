# hmps-vv: see README.md.  All targets use the project's virtual environment.
VENV   ?= .venv
PYTHON := $(VENV)/bin/python

.PHONY: install test test-regression test-slow studies-quick studies bench clean

$(PYTHON):
	python3 -m venv $(VENV)
	$(PYTHON) -m pip install --upgrade pip

install: $(PYTHON)
	$(PYTHON) -m pip install -e '.[test]'

test: install
	$(PYTHON) -m pytest

test-regression: install
	$(PYTHON) -m pytest -m "regression and not slow"

test-slow: install
	$(PYTHON) -m pytest -m slow

studies-quick: install
	$(PYTHON) -m studies run --quick

studies: install
	$(PYTHON) -m studies run

bench: install
	$(PYTHON) -m benchmarks.step_throughput
	$(PYTHON) -m benchmarks.fem_reference_bench
	$(PYTHON) -m benchmarks.static_solvers
	$(PYTHON) -m benchmarks.svk_assembly

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
