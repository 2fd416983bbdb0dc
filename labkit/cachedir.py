"""Where labkit keeps compiled code (:mod:`labkit.jit`'s cache): a module of its own, so that the
grader can hide it from graded code without importing numba (:func:`labkit.grading.hidden_paths`)."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def cache_root() -> Path:
    """Where compiled code is kept: ``$LABKIT_CACHE_DIR``, else beside the Python environment
    (``<sys.prefix>/share/labkit/numba``, removed with the venv), else ``~/.cache/labkit/numba``."""
    given = os.environ.get("LABKIT_CACHE_DIR")
    if given:
        return Path(given)
    venv = Path(sys.prefix) / "share" / "labkit" / "numba"
    try:
        venv.mkdir(parents=True, exist_ok=True)
        if os.access(venv, os.W_OK):
            return venv
    except OSError:
        pass
    return Path.home() / ".cache" / "labkit" / "numba"
