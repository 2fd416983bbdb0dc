"""Scenarios of thesis Ch. 3 (see labkit.scenarios)."""
from .scenarios import scenario  # noqa: F401
