"""Input validators shared by the solution steps (``solutions/ex0*.py``).

Validation is not method math: these helpers only turn user input into float arrays of the
expected shape, or raise an :class:`~labkit.errors.InputError` that says what was expected. Each
keeps, word for word, the message and the check of the copy it replaces; where the steps'
copies differed, the difference is a parameter (see :func:`square_gain`).
"""
from __future__ import annotations

import math

import numpy as np

from labkit.errors import InputError

#: how far ‖t‖ may be from 1 before t is refused as "not a unit tangent"
UNIT_TOL = 1e-6


def finite_sum(a: np.ndarray) -> bool:
    """True if every entry of ``a`` is finite: one Python sum (a NaN or inf makes it non-finite,
    and unlike numpy's it never warns on overflow; entries that large are refused too).

    Example:
        >>> finite_sum(np.array([1.0, 2.0])), finite_sum(np.array([1e308, 1e308]))
        (True, False)
    """
    return math.isfinite(sum(a.ravel().tolist()))


def vector(a, size: int, what: str) -> np.ndarray:
    """``a`` flattened to a float vector of ``size`` finite entries, or an InputError naming
    ``what`` (ex02-ex04: q, x', τ_max, ...).

    Example:
        >>> vector([[1, 2]], 2, "q").tolist()
        [1.0, 2.0]
        >>> vector([1, 2], 3, "q")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: q must have 3 entries, got 2
    """
    try:
        v = np.asarray(a, dtype=float)
        if v.ndim != 1:
            v = v.reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be {size} numbers, got {a!r}") from None
    if v.size != size:
        raise InputError(f"{what} must have {size} entries, got {v.size}")
    if not math.isfinite(v.sum()):  # one reduction: this runs once per path sample
        raise InputError(f"{what} has NaN or infinite entries: {v.tolist()}")
    return v


def tangent(t, m: int) -> np.ndarray:
    """``t`` as the unit path tangent (m,), ‖t‖ = 1 within :data:`UNIT_TOL`, or an InputError
    (the t of (2.14) and (2.23)).

    Example:
        >>> tangent([0.6, -0.8], 2).tolist()
        [0.6, -0.8]
        >>> tangent([0.75, -1.0], 2)
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: t must be the unit tangent of the path (‖t‖ = 1), got ‖t‖ = 1.25; pass x'(s)/‖x'(s)‖
    """
    t = vector(t, m, "t (unit path tangent)")
    nt = math.sqrt(t @ t)
    if abs(nt - 1.0) > UNIT_TOL:
        raise InputError(f"t must be the unit tangent of the path (‖t‖ = 1), got ‖t‖ = {nt:.6g}; "
                         f"pass x'(s)/‖x'(s)‖")
    return t


def gain(A, size: int, what: str) -> np.ndarray:
    """A gain matrix (size x size); a scalar s means s·I and a vector d means diag(d) (ex04's
    D, Kp, Kd of (2.24) and (2.28)). Entries must be finite.

    Example:
        >>> gain(2.0, 2, "Kp").tolist()
        [[2.0, 0.0], [0.0, 2.0]]
        >>> gain([1, 3], 2, "Kp").tolist()
        [[1.0, 0.0], [0.0, 3.0]]
    """
    try:
        a = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a {size}x{size} matrix, got {A!r}") from None
    if a.shape == (size, size) and math.isfinite(a.sum()):
        return a
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.ndim == 1 and a.size == size:
        a = np.diag(a)
    if a.shape != (size, size):
        raise InputError(f"{what} must be a {size}x{size} matrix (or a scalar / {size} diagonal "
                         f"entries), got shape {a.shape}")
    if not math.isfinite(a.sum()):
        raise InputError(f"{what} has NaN or infinite entries")
    return a


def task_vector(v, m: int, what: str) -> np.ndarray:
    """``v`` as a float vector of shape exactly (m,) with finite entries (a Python sum: see
    :func:`finite_sum`), or an InputError saying what was expected (ex06's ẍ_d, ẋ_d, x_d, ...).
    Unlike :func:`vector`, nothing is flattened.

    Example:
        >>> task_vector([1, 2], 2, "x_d").tolist()
        [1.0, 2.0]
        >>> task_vector([[1, 2]], 2, "x_d")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: x_d must have shape (2,), got (1, 2)
    """
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be {m} numbers, got {v!r}") from None
    if a.shape != (m,):
        raise InputError(f"{what} must have shape ({m},), got {a.shape}")
    if not finite_sum(a):
        raise InputError(f"{what} has NaN or infinite entries: {a.tolist()}")
    return a


def square_gain(K, n: int, what: str, noun: str = "matrix", overflow_ok: bool = False) -> np.ndarray:
    """``K`` as an n x n matrix with finite entries, or an InputError (ex06's Kp, Kd of (3.12);
    ex07's damping D of (3.23) with ``noun="damping matrix"``). No scalar or diagonal shorthand.

    ``overflow_ok=False`` tests finiteness with one Python sum (:func:`finite_sum`), so entries
    whose sum overflows are refused too; ``overflow_ok=True`` tests each entry (ex07, whose
    caller checks the product D M q̇ for overflow itself).

    Example:
        >>> square_gain(10 * np.eye(2), 2, "Kp").tolist()
        [[10.0, 0.0], [0.0, 10.0]]
        >>> square_gain(1.0, 2, "D", noun="damping matrix")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: D must be an 2 x 2 damping matrix (e.g. 10*np.eye(2)), got shape ()
    """
    try:
        a = np.asarray(K, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be an {n} x {n} matrix, got {K!r}") from None
    if a.shape != (n, n):
        raise InputError(f"{what} must be an {n} x {n} {noun} (e.g. 10*np.eye({n})), got shape "
                         f"{a.shape}")
    if not (np.all(np.isfinite(a)) if overflow_ok else finite_sum(a)):
        raise InputError(f"{what} has NaN or infinite entries")
    return a
