# The two entry points of labkit: `make demo` and `make test`. Each sets up .venv from nothing.
SHELL := /bin/bash
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test check compiled prepared lint setup sysdeps clean lab

# --no-compile: no .pyc of every installed package up front (Python writes each at its first import)
$(STAMP): pyproject.toml constraints.txt
	@echo "== setting up $(VENV): labkit and its pinned dependencies (constraints.txt); a few minutes the first time, seconds after"
	@start=$$(date +%s); \
	  test -x $(BIN)/python || { echo "== creating $(VENV) with $$($(PY) --version)"; $(PY) -m venv $(VENV); } || exit 1; \
	  echo "== pip install: one line per package as pip collects it, then the install (the longest step)"; \
	  PYTHONUNBUFFERED=1 $(BIN)/pip install --disable-pip-version-check --progress-bar off --no-compile -c constraints.txt -e ".[dev]" \
	    | awk '/^Collecting /{ print "   " $$2; fflush(); next } \
	           /^Installing collected/{ print "== installing the collected packages (a minute or two without output)"; fflush(); next } \
	           /^Successfully installed/{ print "== installed " NF - 2 " packages"; fflush() }'; \
	  test "$${PIPESTATUS[0]}" = 0 || exit 1; \
	  echo "== $(VENV) ready in $$(( $$(date +%s) - start )) s (the install compiles nothing)"
	touch $(STAMP)

setup: $(STAMP)

# System packages the tests use, from Debian (CI runs as root on a fresh machine): headless
# Chromium for the report and replay pages. Without root or apt-get those tests are skipped.
sysdeps:
	@if ! command -v chromium >/dev/null 2>&1; then \
	  if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	    echo "== installing Debian's chromium for the browser tests (apt-get; about a minute)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null; \
	  else \
	    echo "== chromium not found and apt-get needs root: the browser tests will be skipped (apt-get install chromium)"; \
	  fi; \
	fi

# The lab book (labbook/): the notebook extra labkit[lab] installed once, the .ipynb written from
# the jupytext sources (a handout carries them built), JupyterLab opened on it. `make lab
# LAB_ARGS=--no-browser` on a remote machine; LABKIT_IMPL=PATH runs the notebooks on another folder.
LAB_STAMP := $(VENV)/.lab-installed
$(LAB_STAMP): $(STAMP)
	@echo "== installing the lab book's extra (JupyterLab, jupytext, ...: labkit[lab], pinned in constraints.txt)"
	@$(BIN)/pip install --disable-pip-version-check -q -c constraints.txt -e ".[lab]"
	@touch $(LAB_STAMP)

lab: $(LAB_STAMP)
	@$(BIN)/python -m labkit.labbook
	$(BIN)/jupyter lab --ServerApp.root_dir=labbook $$([ "$$(id -u)" = 0 ] && echo --allow-root) $(LAB_ARGS)

# `make demo DEMO_ARGS=--force` replaces an earlier demo-output/ (refused otherwise, like every command).
# The demo compiles nothing: its joint paths run readable unless the compiled path was built before.
demo: $(STAMP)
	@echo "MPLBACKEND=Agg $(BIN)/labkit demo --out demo-output $(DEMO_ARGS)"
	@MPLBACKEND=Agg $(BIN)/labkit demo --out demo-output $(DEMO_ARGS) || { rc=$$?; \
	  case " $(DEMO_ARGS) " in *" --force "*) ;; *) if [ $$rc = 2 ] && [ -e demo-output ]; then \
	    echo "(under make, --force goes in DEMO_ARGS: make demo DEMO_ARGS=--force)"; fi;; esac; exit $$rc; }

# The lint and the type check of the core packages ([tool.ruff], [tool.mypy] in pyproject.toml) and
# (where labkit has its compiled joint path: not in a student's handout) that path, built once up
# front (a minute or two the first time, seconds after: it is cached) so that no test pays it, side
# by side (`prepared`), then the suite.
lint: $(STAMP)
	$(BIN)/ruff check
	$(BIN)/mypy

# pytest-xdist, one worker a core (a worker more measured 449 s against 492 s on a warm checkout but
# 507 s against 486 s on a fresh clone); a file's tests stay on one worker, so its module fixtures
# run once, and the files go out in tests/conftest.py's order (the longest first), not by their count
WORKERS ?= $(shell nproc)
# the compiled paths of --impl solutions built (or loaded from their cache) once, before the tests;
# the two are independent, one a core
compiled: $(STAMP)
	@$(BIN)/python -m labkit.ch3.compiled & ch3=$$!; $(BIN)/python -m labkit.ch2.fast; ch2=$$?; \
	  wait $$ch3 && test $$ch2 = 0

# what the suite needs first, side by side: the Ch. 3 steps on one core; the lint, then the Ch. 2 build
# on the other (the Ch. 3 build is the longer, so the lint costs no wall time; a lint error still
# shows within seconds, and fails the target once the builds are done)
prepared: $(STAMP)
	@$(BIN)/python -m labkit.ch3.compiled & ch3=$$!; \
	  echo "$(BIN)/ruff check" && $(BIN)/ruff check && echo "$(BIN)/mypy" && $(BIN)/mypy; lint=$$?; \
	  $(BIN)/python -m labkit.ch2.fast; ch2=$$?; \
	  wait $$ch3 && test $$ch2 = 0 && test $$lint = 0

test: sysdeps $(STAMP) prepared
	MPLBACKEND=Agg $(BIN)/python -m pytest -n $(WORKERS) --dist loadfile --no-loadscope-reorder

# the edit loop's quick lane: the lint, then every test but the slow files (tests/conftest.py SLOW_FILES)
check: $(STAMP) prepared
	MPLBACKEND=Agg $(BIN)/python -m pytest -n $(WORKERS) --dist loadfile --no-loadscope-reorder -m "not slow"

clean:
	rm -rf $(VENV) demo-output
