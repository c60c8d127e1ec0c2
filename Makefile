# rotorlab: the commands a newcomer runs. See README.md.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin

.PHONY: demo test test-compiled test-slow bench lint docs docs-check clean

# Small matrices: threaded BLAS only adds contention on a shared 2-core machine.
export OPENBLAS_NUM_THREADS ?= 1

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Runtime install (no test extras).
$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

# Install with test extras; re-run whenever pyproject.toml changes.
$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@ $(VENV)/.installed

# Install with test and bench extras (peers measured by bench/*.py).
$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	touch $@ $(VENV)/.installed-test $(VENV)/.installed

# Install with the docs extra (Sphinx, numpydoc, myst-parser).
$(VENV)/.installed-docs: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[docs]"
	touch $@ $(VENV)/.installed

demo: $(VENV)/.installed
	$(BIN)/rotorlab run quad-course --out out

lint: $(VENV)/.installed-test
	$(BIN)/ruff check src tests bench tools
	$(BIN)/ruff format --check src tests bench tools

test: $(VENV)/.installed-test
	$(BIN)/ruff check src tests bench tools
	$(BIN)/python -m pytest -q

# The compiled-loop equality matrices (every kernel, compiled == NumPy): each case
# compiles a new loop, 10-60 s on a cold cache, so they are kept out of make test.
test-compiled: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q -m compiled

# The long tests (whole-course flights on many courses, every scenario's generated C
# flown in the loop, heli-all's figures, the examples, 50 varied courses): about 10 minutes, kept out of
# make test.
test-slow: $(VENV)/.installed-test
	$(BIN)/python -m pytest -q -m slow

bench: $(VENV)/.installed-bench
	@set -e; for f in bench/[!_]*.py; do echo "== $$f"; $(BIN)/python $$f; done
	$(BIN)/python tools/bench_table.py

# The API reference site, HTML in docs/_build/html. A fresh build (-E) every time, so that
# every warning (a malformed or missing docstring) is seen, and any warning fails it.
docs: $(VENV)/.installed-docs
	$(BIN)/python -m sphinx -b html -E -W --keep-going -q docs docs/_build/html
	@echo "docs: open docs/_build/html/index.html"

# The built site in headless Chromium (Debian's chromium): the index and an API page load
# with their headings; no internal link is broken; every package's __all__ is documented.
docs-check: docs
	$(BIN)/python tools/docs_check.py docs/_build/html

clean:
	rm -rf $(VENV) build docs/_build docs/api docs/scenarios docs/examples src/*.egg-info .pytest_cache .ruff_cache .mypy_cache
