# The two entry points of labkit: `make demo` and `make test`. Each sets up .venv from nothing.
SHELL := /bin/bash
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test setup clean

$(STAMP): pyproject.toml constraints.txt
	@echo "== setting up $(VENV): labkit and its pinned dependencies (constraints.txt); a few minutes the first time, seconds after"
	@start=$$(date +%s); \
	  test -x $(BIN)/python || $(PY) -m venv $(VENV) && \
	  $(BIN)/pip install --disable-pip-version-check --progress-bar off -c constraints.txt -e ".[dev]" \
	    | grep -E "^(Successfully|ERROR)" ; \
	  test "$${PIPESTATUS[0]}" = 0 || exit 1; \
	  echo "== $(VENV) ready in $$(( $$(date +%s) - start )) s"
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/labkit demo --out demo-output

test: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m pytest

clean:
	rm -rf $(VENV) demo-output
