"""The lint `make test` runs before pytest, also run by pytest, so a developer who runs only the suite
sees a lint failure before landing (the rules and their reasons are in pyproject.toml's [tool.ruff])."""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_is_clean():
    # ruff is a dev dependency (pinned in constraints.txt): a venv made before it was added lacks it
    assert importlib.util.find_spec("ruff") is not None, "ruff is not installed in this venv: run `make setup`"
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise"],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"ruff check found problems (fix them, or `ruff check --fix`):\n{r.stdout}{r.stderr}"
