"""Where labkit's data files live: the URDFs as package data (``labkit.urdf``), read by :mod:`importlib.resources`."""
from __future__ import annotations

import importlib.resources
from pathlib import Path


def _urdf_dir() -> Path:
    try:
        found = Path(str(importlib.resources.files("labkit.urdf")))
    except ModuleNotFoundError:
        found = None
    if found is not None and any(found.glob("*.urdf")):
        return found
    # a source checkout that was not installed: the folder beside the package
    return Path(__file__).resolve().parents[2] / "urdf"


#: the folder holding the built-in robots' URDF files
URDF_DIR = _urdf_dir()
