# The two entry points of labkit: `make demo` and `make test`. Each sets up .venv from nothing.
SHELL := /bin/bash
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint setup sysdeps clean

$(STAMP): pyproject.toml constraints.txt
	@echo "== setting up $(VENV): labkit and its pinned dependencies (constraints.txt); a few minutes the first time, seconds after"
	@start=$$(date +%s); \
	  test -x $(BIN)/python || $(PY) -m venv $(VENV) && \
	  $(BIN)/pip install --disable-pip-version-check --progress-bar off -c constraints.txt -e ".[dev]" \
	    | grep -E "^(Successfully|ERROR)" ; \
	  test "$${PIPESTATUS[0]}" = 0 || exit 1; \
	  $(BIN)/python -m labkit.ch2.fast || exit 1; \
	  echo "== $(VENV) ready in $$(( $$(date +%s) - start )) s"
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

# `make demo DEMO_ARGS=--force` replaces an earlier demo-output/ (refused otherwise, like every command)
demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/labkit demo --out demo-output $(DEMO_ARGS)

# The lint and the type check of the core packages first ([tool.ruff], [tool.mypy] in pyproject.toml),
# then the suite.
lint: $(STAMP)
	$(BIN)/ruff check
	$(BIN)/mypy

test: sysdeps $(STAMP) lint
	MPLBACKEND=Agg $(BIN)/python -m pytest

clean:
	rm -rf $(VENV) demo-output
