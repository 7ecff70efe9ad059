# vtlab tasks. `make help` lists them. Everything runs inside .venv, created on first use.
VENV ?= .venv
PY := $(VENV)/bin/python
EXTRAS ?= test,dask,rl
# `make run` needs only the server's own dependencies; the tests (and lint) need every extra
SERVER_STAMP := $(VENV)/.installed-server
ALL_STAMP := $(VENV)/.installed

.PHONY: help setup run test test-python test-js lint services screenshots clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/' | expand -t 16

$(PY):
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

$(SERVER_STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q -e .
	touch $@

$(ALL_STAMP): pyproject.toml | $(PY)
	$(PY) -m pip install -q -e '.[$(EXTRAS)]'
	touch $@ $(SERVER_STAMP)

setup: $(ALL_STAMP)  ## create .venv and install vtlab with all extras (what the tests and lint need)

run: $(SERVER_STAMP)  ## install the server only, serve the demo experiment on SQLite (var/vtlab.db) at http://127.0.0.1:8000
	$(VENV)/bin/vtlab serve

services:  ## make sure PostgreSQL runs and Chromium + node are installed (used by the tests)
	bash scripts/ensure-services.sh

test-python: setup services  ## the Python test suite (game, server, analysis, browser)
	$(VENV)/bin/python -m pytest

test-js: services  ## the JavaScript unit tests (node's built-in runner)
	node --test static/tests/

test: test-python test-js  ## everything CI runs

lint: setup  ## ruff and mypy (strict on game/ and server/)
	$(VENV)/bin/ruff check game server analysis vtlab tests benchmarks
	$(VENV)/bin/mypy

screenshots: setup  ## regenerate the README's screenshots in docs/screenshots/ (drives Debian's Chromium)
	$(PY) scripts/screenshots.py

clean:  ## remove the venv and caches
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache
