"""Errors labkit raises on bad input or on a problem it cannot solve.

Every error carries its context as fields (as pink's ``NotWithinConfigurationLimits(joint,
value, lower, upper)`` does): where along the path, at which configuration, which joint and
bound. The message is built from the fields when none is given, and callers read the fields,
never the text. Core code names parameters by their Python names (``name="ds"``); only
:mod:`labkit.cli` turns a name into ``--option`` advice. The CLI prints one line and exits
with code 2, never a traceback.

Example:
    >>> e = InputError(name="ds", value=-1.0, expected="a number in (0, 0.1]")
    >>> str(e), e.name, e.value
    ('ds = -1: expected a number in (0, 0.1]', 'ds', -1.0)
    >>> e = SingularityError(s=0.25, q=[1.0, 0.0], sigma_min=0.0, what="J")
    >>> str(e)
    'J lost row rank at s = 0.25, q = [1, 0] (smallest singular value 0)'
    >>> e.s, e.sigma_min
    (0.25, 0.0)
"""
from __future__ import annotations

import math


def _fmt(v) -> str:
    """A field value in a message: numbers with up to 4 significant digits, vectors as lists."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, (int, float)) or type(v).__name__.startswith(("float", "int")):
        x = float(v)
        return f"{x:.4g}" if math.isfinite(x) else str(x)
    if hasattr(v, "tolist"):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


class LabkitError(Exception):
    """Base class of every error labkit raises on purpose.

    ``LabkitError(message)`` keeps a hand-written message; subclasses also take keyword fields
    (see each class), stored as attributes, from which the message is built when none is given.
    ``hint`` is what to do about it, appended after a semicolon."""

    #: the fields a subclass knows, in message order
    FIELDS: tuple = ()

    def __init__(self, message: str | None = None, *, hint: str | None = None, **fields):
        unknown = set(fields) - set(self.FIELDS)
        if unknown:
            raise TypeError(f"{type(self).__name__} has no field(s) {', '.join(sorted(unknown))}")
        for k in self.FIELDS:
            setattr(self, k, fields.get(k))
        self.hint = hint
        if message is None:
            message = self.describe()
        if hint:
            message = f"{message}; {hint}"
        super().__init__(message)

    def describe(self) -> str:
        """The message built from the fields (subclasses say it in their words)."""
        parts = [f"{k} = {_fmt(getattr(self, k))}" for k in self.FIELDS if getattr(self, k) is not None]
        return type(self).__name__ + (": " + ", ".join(parts) if parts else "")

    def fields(self) -> dict:
        """The fields that are set, by name."""
        return {k: getattr(self, k) for k in self.FIELDS if getattr(self, k) is not None}

    @property
    def message(self) -> str:
        return str(self)


class InputError(LabkitError, ValueError):
    """A value the user gave is malformed (wrong length, NaN, unknown name, bad sign).

    Fields: ``name`` (the Python parameter name, e.g. ``"ds"``, or a task file's key),
    ``value`` (what was given), ``expected`` (what would be accepted)."""

    FIELDS = ("name", "value", "expected")

    def describe(self) -> str:
        head = self.name if self.value is None else f"{self.name} = {_fmt(self.value)}"
        return f"{head}: expected {self.expected}" if self.expected else f"{head} is not valid"


class UnknownNameError(InputError):
    """A name (robot, task, method, scenario) is not one labkit knows."""

    def __init__(self, kind: str, name: str, known, plural: str | None = None):
        known = sorted(known)
        self.kind, self.known = kind, known
        plural = plural or kind + "s"
        listed = ", ".join(known) if known else "(none)"
        super().__init__(f"unknown {kind} {name!r}; known {plural}: {listed}")
        self.name, self.value, self.expected = kind, name, listed


class SingularityError(LabkitError):
    """A Jacobian / task matrix lost full row rank.

    Fields: ``s`` (path parameter, Ch. 2) or ``t`` (time, Ch. 3), ``q`` (configuration),
    ``sigma_min`` (its smallest singular value), ``what`` (which matrix: "J", "A", ...)."""

    FIELDS = ("what", "s", "t", "q", "sigma_min")

    def describe(self) -> str:
        where = ", ".join(f"{k} = {_fmt(getattr(self, k))}" for k in ("s", "t", "q")
                          if getattr(self, k) is not None)
        msg = f"{self.what or 'the task matrix'} lost row rank" + (f" at {where}" if where else "")
        if self.sigma_min is not None:
            msg += f" (smallest singular value {_fmt(self.sigma_min)})"
        return msg


class InfeasibleError(LabkitError):
    """A path cannot be time-parameterized (or a problem has no solution) under the bounds.

    Fields: ``s`` (where along the path), ``joint`` (1-based joint number), ``bound``
    (``"torque"`` or ``"velocity"``), ``value`` (what the joint would need there), ``limit``."""

    FIELDS = ("s", "joint", "bound", "value", "limit")

    def describe(self) -> str:
        msg = "no feasible time parameterization"
        if self.s is not None:
            msg += f" at s = {_fmt(self.s)}"
        if self.joint is not None:
            msg += f": joint {self.joint} {self.bound or ''} bound".rstrip()
        if self.value is not None and self.limit is not None:
            msg += f" ({_fmt(self.value)} needed, {_fmt(self.limit)} allowed)"
        return msg


class DivergenceError(LabkitError):
    """A simulation blew up (velocities far beyond their limits).

    Fields: ``t`` (time, or ``s`` along a path), ``q``, ``cause`` (what grew: "‖q̇‖ > 10 q̇_max", ...)."""

    FIELDS = ("t", "s", "q", "cause")

    def describe(self) -> str:
        where = ", ".join(f"{k} = {_fmt(getattr(self, k))}" for k in ("t", "s", "q")
                          if getattr(self, k) is not None)
        return f"the simulation diverged{' at ' + where if where else ''}" + (
            f": {self.cause}" if self.cause else "")


class WorkspaceError(LabkitError):
    """A path leaves the robot's reachable workspace.

    Fields: ``s``, ``q``, ``x`` (the path point), ``error`` (task error there, m), ``singular``
    (True when the cause is a singular configuration rather than drift)."""

    FIELDS = ("s", "q", "x", "error", "singular")

    def describe(self) -> str:
        msg = "the path leaves the workspace"
        if self.s is not None:
            msg += f" at s = {_fmt(self.s)}"
        if self.x is not None:
            msg += f" (path point {_fmt(self.x)} m)"
        return msg
