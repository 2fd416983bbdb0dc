"""Scenarios of thesis Ch. 2 (see labkit.scenarios)."""
from .scenarios import scenario  # noqa: F401
