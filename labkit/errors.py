"""Errors labkit raises on bad input or on a problem it cannot solve.

Every message says what is wrong and what to do. The CLI prints them without a traceback
and exits with code 2.
"""
from __future__ import annotations


class LabkitError(Exception):
    """Base class of every error labkit raises on purpose."""


class InputError(LabkitError, ValueError):
    """A value the user gave is malformed (wrong length, NaN, unknown name, bad sign)."""


class UnknownNameError(InputError):
    """A name (robot, task, method, scenario) is not one labkit knows."""

    def __init__(self, kind: str, name: str, known, plural: str | None = None):
        known = sorted(known)
        self.kind, self.name, self.known = kind, name, known
        plural = plural or kind + "s"
        listed = ", ".join(known) if known else "(none)"
        super().__init__(f"unknown {kind} {name!r}; known {plural}: {listed}")


class SingularityError(LabkitError):
    """A Jacobian / task matrix lost full row rank."""


class InfeasibleError(LabkitError):
    """A path cannot be time-parameterized (or a problem has no solution) under the bounds."""


class DivergenceError(LabkitError):
    """A simulation blew up (velocities far beyond their limits)."""


class WorkspaceError(LabkitError):
    """A path leaves the robot's reachable workspace."""
