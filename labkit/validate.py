"""Input validators shared by the solution steps (``solutions/ex0*.py``).

Validation is not method math: these helpers only turn user input into float arrays of the
expected shape, or raise an :class:`~labkit.errors.InputError` that says what was expected. Each
keeps, word for word, the message and the check of the copy it replaces; where the steps'
copies differed, the difference is a parameter (see :func:`square_gain`).

A caller that checks a run's inputs once at its boundary and then builds every argument of the
steps itself (the Ch. 3 loop, thousands of steps a run) runs the steps inside
:func:`checked_by_caller`: the argument checks of the Ch. 3 steps then hand their arguments
back as given. The checks of the problem itself (:func:`spd`, :func:`full_row_rank`) and the
steps' own tests of their results stay on.
"""
from __future__ import annotations

import contextlib
import contextvars
import math

import numpy as np

from labkit.errors import InputError, SingularityError

#: True inside :func:`checked_by_caller`
_CHECKED = contextvars.ContextVar("labkit_arguments_checked_by_caller", default=False)


@contextlib.contextmanager
def checked_by_caller():
    """The argument checks of the Ch. 3 steps off inside: for a caller that checked its inputs
    once and builds the steps' arguments itself (labkit.ch3.loop, once per run).

    Example:
        >>> with checked_by_caller():
        ...     task_vector([1.0, float("nan")], 2, "x_d")  # not checked: handed back
        [1.0, nan]
        >>> task_vector([1.0, float("nan")], 2, "x_d")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: x_d has NaN or infinite entries: [1.0, nan]
    """
    token = _CHECKED.set(True)
    try:
        yield
    finally:
        _CHECKED.reset(token)

_LAPACK = None


def _lapack():
    """scipy's LAPACK wrappers, imported at the first check that needs them: importing
    scipy.linalg costs more than the rest of this module, and most commands (and every graded
    step file, which imports this module) never check a matrix's definiteness or rank."""
    global _LAPACK
    if _LAPACK is None:
        from scipy.linalg import lapack

        _LAPACK = lapack
    return _LAPACK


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
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return v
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
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return K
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


def number(x, name: str, lo: float = 0.0, hi: float = math.inf, why: str = "") -> float:
    """``x`` as a finite float in [lo, hi], or an InputError with fields ``name``, ``value`` and
    ``expected`` (ex02's δ, ex03's γ, ex04's δ2, δ1,max, dt, t_max, ...). ``why`` says what the
    number is ("the gradient gain of (2.12)").

    Example:
        >>> number("0.5", "delta")
        0.5
        >>> number(-1, "gamma", why="the exponent of (2.17)")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: gamma = -1: expected a finite number ≥ 0 (the exponent of (2.17))
    """
    rng = f"in [{lo:g}, {hi:g}]" if math.isfinite(hi) else f"≥ {lo:g}"
    expected = f"a finite number {rng}" + (f" ({why})" if why else "")
    if isinstance(x, bool):
        raise InputError(name=name, value=x, expected=expected)
    try:
        v = float(x)
    except (TypeError, ValueError, OverflowError):
        raise InputError(name=name, value=repr(x), expected=expected) from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise InputError(name=name, value=v, expected=expected)
    return v


def choice(x, name: str, choices, why: str = "") -> str:
    """``x`` if it is one of ``choices``, else an InputError listing them (ex03's mode).

    Example:
        >>> choice("matrix", "mode", ("matrix", "elementwise"))
        'matrix'
        >>> choice("exp", "mode", ("matrix", "elementwise"))
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: mode = exp: expected one of matrix, elementwise
    """
    if isinstance(x, str) and x in choices:
        return x
    expected = "one of " + ", ".join(choices) + (f" ({why})" if why else "")
    raise InputError(name=name, value=x if isinstance(x, str) else repr(x), expected=expected)


def matrix(A, what: str, shape=None) -> np.ndarray:
    """``A`` as a finite 2-D float array (of ``shape`` if given), or an InputError naming
    ``what`` (ex01's J and W).

    Example:
        >>> matrix([[1, 0, 1]], "J").tolist()
        [[1.0, 0.0, 1.0]]
        >>> matrix([1, 0, 1], "J")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: J must be a 2-D array, got shape (3,)
    """
    try:
        a = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a matrix of numbers, got {A!r}", name=what,
                         expected="a matrix of numbers") from None
    if a.ndim != 2 or (shape is not None and a.shape != shape):
        want = f"shape {shape}" if shape is not None else "a 2-D array"
        raise InputError(f"{what} must be {want}, got shape {a.shape}", name=what, value=a.shape,
                         expected=want)
    if not math.isfinite(a.sum()):  # one reduction, not an isfinite array: this runs per sample
        raise InputError(f"{what} has NaN or infinite entries", name=what, expected="finite entries")
    return a


def square(A, what: str) -> np.ndarray:
    """``A`` as a finite square float matrix, or an InputError naming ``what`` (ex03's M, Q).

    Example:
        >>> square([[1, 2], [3, 4]], "Q").shape
        (2, 2)
        >>> square([[1, 2, 3]], "Q")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: Q must be a square matrix, got shape (1, 3)
    """
    try:
        a = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a square matrix of numbers, got {A!r}", name=what,
                         expected="a square matrix of numbers") from None
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise InputError(f"{what} must be a square matrix, got shape {a.shape}", name=what,
                         value=a.shape, expected="a square matrix")
    if not math.isfinite(a.sum()):
        raise InputError(f"{what} has NaN or infinite entries", name=what, expected="finite entries")
    return a


def any_vector(a, what: str) -> np.ndarray:
    """``a`` as a 1-D float array of any length ≥ 1, or an InputError naming ``what`` (ex04's
    (2.25) vectors; their finiteness is the caller's test).

    Example:
        >>> any_vector([3, 4], "task_term").tolist()
        [3.0, 4.0]
    """
    try:
        v = np.asarray(a, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a vector of numbers, got {a!r}", name=what.split()[0],
                         expected="a vector of numbers") from None
    if v.ndim != 1 or v.size == 0:
        raise InputError(f"{what} must be a vector of shape (n,), got shape {v.shape}",
                         name=what.split()[0], value=v.shape, expected="a vector of shape (n,)")
    return v


def arguments(values, shapes, checks) -> list:
    """Several arguments as float arrays of the given ``shapes``: one shape test and one
    finiteness test when all is well (ex04's acc_qpp runs four times per RK4 step), and
    otherwise each argument through its own check (``checks[i](value)``), so the error names
    the argument that is wrong.

    Example:
        >>> [a.tolist() for a in arguments(([1, 2], 3.0), ((2,), ()), (None, None))]
        [[1.0, 2.0], 3.0]
        >>> arguments(([1, 2],), ((3,),), (lambda v: vector(v, 3, "q"),))
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: q must have 3 entries, got 2
    """
    try:
        arrs = [np.asarray(a, dtype=float) for a in values]
    except (TypeError, ValueError):
        arrs = None
    if arrs is not None and tuple(a.shape for a in arrs) == tuple(shapes) \
            and np.isfinite(np.concatenate([a.ravel() for a in arrs])).all():
        return arrs
    out = [check(v) if check is not None else np.asarray(v, dtype=float) for v, check in zip(values, checks)]
    return out


# -- Chapter 3 (ex05-ex09): the LQ problem (3.1) and the inputs of the torque-optimization steps --
# These raise errors with fields (name = the argument, value, expected): a student's code can
# read e.name; the message is built from the fields.

#: A counts as rank deficient when σ_min(A) ≤ RANK_RTOL · σ_max(A) (condition number > 1e7,
#: the same bound ex01 puts on J): beyond it rounding, not the task, decides q̈*.
RANK_RTOL = 1e-7
#: Q counts as symmetric when max|Q − Qᵀ| ≤ SYM_RTOL · max|Q| (M² built in floating point is
#: symmetric only up to rounding).
SYM_RTOL = 1e-9


def _shown(a: np.ndarray):
    """What a message shows of an argument: a short vector in full, otherwise nothing."""
    return a.tolist() if a.ndim == 1 and a.size <= 12 else None


def array(v, name: str) -> np.ndarray:
    """``v`` as a float array, or an InputError naming the argument.

    Example:
        >>> array([[1, 2]], "J").shape
        (1, 2)
        >>> array("x", "J")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: J = x: expected an array of numbers
    """
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name=name, value=v, expected="an array of numbers") from None


def shaped(a: np.ndarray, shape: tuple, name: str, why: str = "") -> np.ndarray:
    """``a`` if it has ``shape``, else an InputError (``why`` says where the shape comes from).

    Example:
        >>> shaped(np.zeros(3), (2,), "xdd_k", "(m = 2 task coordinates)")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: xdd_k: expected shape (2,) (m = 2 task coordinates), got (3,)
    """
    if a.shape != tuple(shape):
        raise InputError(name=name, expected=f"shape {tuple(shape)}{' ' + why if why else ''}, got {a.shape}")
    return a


def all_finite(**arrays) -> None:
    """An InputError naming the first argument with a NaN or an infinite entry (none: returns).
    Called only once a cheap test of a result has failed, so the hot path pays nothing.

    Example:
        >>> all_finite(hk=np.zeros(2), xdd_k=np.array([np.nan, 0.0]))
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: xdd_k = [nan, 0]: expected finite numbers (no NaN or infinity)
    """
    for name, a in arrays.items():
        a = np.asarray(a, dtype=float)
        if not np.all(np.isfinite(a)):
            raise InputError(name=name, value=_shown(a), expected="finite numbers (no NaN or infinity)")


def positive(v, name: str, why: str = "") -> float:
    """``v`` as a finite float > 0, or an InputError (``why``: what needs it).

    Example:
        >>> positive(0.1, "T")
        0.1
        >>> positive(0.0, "wk", "Q of (3.19) is positive definite only for w_k > 0, App. C")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: wk = 0: expected a finite number > 0 (Q of (3.19) is positive definite only for w_k > 0, App. C)
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return float(v)
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise InputError(name=name, value=v, expected="a number") from None
    if not (math.isfinite(f) and f > 0.0):
        raise InputError(name=name, value=f, expected="a finite number > 0" + (f" ({why})" if why else ""))
    return f


def lq_problem(Q, r, A, b):
    """(Q, r, A, b) of (3.1) as float arrays of consistent shapes (a single constraint row and
    column vectors are accepted): Q (n, n), r (n,), A (m, n), b (m,) with 1 ≤ m ≤ n, or an
    InputError naming the shapes.

    Example:
        >>> [a.shape for a in lq_problem(np.eye(2), [0, 0], [1, 1], [1])]
        [(2, 2), (2,), (1, 2), (1,)]
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return Q, r, A, b
    Q, r, A, b = array(Q, "Q"), array(r, "r"), array(A, "A"), array(b, "b")
    if A.ndim == 1:  # a single constraint row
        A = A[None, :]
    if r.ndim == 2 and 1 in r.shape:
        r = r.reshape(-1)
    if b.ndim != 1 and (b.ndim == 0 or (b.ndim == 2 and 1 in b.shape)):
        b = b.reshape(-1)
    if (Q.ndim != 2 or Q.shape[0] != Q.shape[1] or r.shape != (Q.shape[0],) or A.ndim != 2
            or A.shape[1] != Q.shape[0] or b.shape != (A.shape[0],)):
        raise InputError(name="Q, r, A, b", value=None,
                         expected=f"shapes Q (n, n), r (n,), A (m, n), b (m,); the LQ problem shapes disagree: "
                                  f"Q {Q.shape}, r {r.shape}, A {A.shape}, b {b.shape}")
    n, m = Q.shape[0], A.shape[0]
    if m > n or m == 0:
        raise InputError(name="A", value=None, expected=f"1 <= m <= n constraint rows (no more task rows than "
                                                        f"unknowns), got {m} x {n}")
    return Q, r, A, b


def spd(Q: np.ndarray, name: str = "Q", why: str = "") -> np.ndarray:
    """``Q`` if it is symmetric positive definite (a Cholesky factorization succeeds), else an
    InputError saying which property fails (``why``: what makes it so).

    Example:
        >>> spd(np.diag([1.0, -1.0]))
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: Q: expected a symmetric positive definite matrix (smallest eigenvalue -1)
    """
    d = Q - Q.T
    # Frobenius norms via vdot: a NaN makes the comparison False and lands here too
    if not np.vdot(d, d) <= SYM_RTOL ** 2 * np.vdot(Q, Q):
        all_finite(**{name: Q})
        raise InputError(name=name, expected=f"a symmetric positive definite matrix (it is not symmetric: "
                                             f"max|{name} - {name}^T| = {np.abs(d).max():.3g})")
    if _lapack().dpotrf(Q, lower=1, clean=0)[1] != 0:
        lam = np.linalg.eigvalsh(0.5 * (Q + Q.T))[0]
        raise InputError(name=name, expected=f"a symmetric positive definite matrix (smallest eigenvalue "
                                             f"{lam:.3g}{'; ' + why if why else ''})")
    return Q


def full_row_rank(A: np.ndarray, name: str = "A", rtol: float = RANK_RTOL) -> np.ndarray:
    """``A`` if σ_min(A) > rtol · σ_max(A), else a SingularityError with ``sigma_min``.

    Example:
        >>> full_row_rank(np.array([[1.0, 0.0], [2.0, 0.0]]))
        Traceback (most recent call last):
        ...
        labkit.errors.SingularityError: A lost row rank (smallest singular value 0); the configuration is singular: move the robot away from it or change the task
    """
    sv, info = _lapack().dgesdd(A, compute_uv=0)[1::2]
    if info != 0 or not sv[-1] > rtol * sv[0]:
        all_finite(**{name: A})
        raise SingularityError(what=name, sigma_min=float(sv[-1]),
                               hint="the configuration is singular: move the robot away from it or change the task")
    return A


def task_dim(v, name: str) -> int:
    """The task dimension m of a task vector ``v`` (its length), or an InputError.

    Example:
        >>> task_dim([0.0, 1.0], "xdd_d")
        2
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return len(v)
    a = array(v, name)
    if a.ndim != 1 or a.size < 1:
        raise InputError(name=name, expected=f"a task vector (m,), got shape {a.shape}")
    return a.shape[0]


def inertia_and_velocity(M, qd):
    """(M, q̇) as an n x n matrix and an n-vector of numbers, or an InputError naming which.

    Example:
        >>> [a.shape for a in inertia_and_velocity(np.eye(2), [1.0, 2.0])]
        [(2, 2), (2,)]
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return M, qd
    M, qd = array(M, "M"), array(qd, "qd")
    if M.ndim != 2 or M.shape[0] != M.shape[1] or M.size == 0:
        raise InputError(name="M", expected=f"a square inertia matrix, got shape {M.shape}")
    return M, shaped(qd, (M.shape[0],), "qd", f"to match M {M.shape}")


def damping_matrix(D, n: int, name: str = "D") -> np.ndarray:
    """``D`` as a finite n x n damping matrix, or an InputError. One sum tests finiteness (this
    runs every control step in MBPD); np.isfinite only when it fails.

    Example:
        >>> damping_matrix(np.eye(2), 3, "D_k")
        Traceback (most recent call last):
        ...
        labkit.errors.InputError: D_k: expected a finite 3 x 3 damping matrix (e.g. np.eye(3)), got shape (2, 2)
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return D
    a = array(D, name)
    if a.shape != (n, n) or not (math.isfinite(a.sum()) or np.all(np.isfinite(a))):
        raise InputError(name=name, expected=f"a finite {n} x {n} damping matrix (e.g. np.eye({n})), got shape {a.shape}")
    return a


def preview_cost_args(Mk, ck, Mkp, Skp, ckp, T):
    """The arguments of (3.19) as float arrays of the shapes n x n / n (n from ``Mk``) and T as a
    finite float ≥ 0 (T = 0 is the decoupled limit), or an InputError naming the first that is
    not. The usual case costs one conversion and one shape test (it runs every control step).

    Example:
        >>> args = preview_cost_args(np.eye(2), [1, 1], np.eye(2), np.zeros((2, 2)), [1, 1], 0.1)
        >>> [a.shape for a in args[:5]], args[5]
        ([(2, 2), (2,), (2, 2), (2, 2), (2,)], 0.1)
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return Mk, ck, Mkp, Skp, ckp, float(T)
    names = ("Mk", "ck", "Mkp", "Skp", "ckp")
    try:  # written out (no loop, no generator): this runs every control step of MBP/MBPD
        a0, a1, a2 = np.asarray(Mk, dtype=float), np.asarray(ck, dtype=float), np.asarray(Mkp, dtype=float)
        a3, a4, Tf = np.asarray(Skp, dtype=float), np.asarray(ckp, dtype=float), float(T)
        sh = a0.shape
        if (len(sh) == 2 and sh[0] == sh[1] > 0 and a2.shape == a3.shape == sh and a1.shape == a4.shape == sh[:1]
                and math.isfinite(Tf) and Tf >= 0.0):
            return a0, a1, a2, a3, a4, Tf
    except (TypeError, ValueError):
        pass
    # the slow path: say which argument is malformed
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise InputError(name="T", value=T, expected="a number (the preview window)") from None
    if not (math.isfinite(T) and T >= 0.0):
        raise InputError(name="T", value=T, expected="a finite preview window T ≥ 0 (T = T_s is one sample)")
    arrs = [array(v, k) for v, k in zip((Mk, ck, Mkp, Skp, ckp), names)]
    if arrs[0].ndim != 2 or arrs[0].shape[0] != arrs[0].shape[1] or arrs[0].size == 0:
        raise InputError(name="Mk", expected=f"the n x n inertia matrix M_k, got shape {arrs[0].shape}")
    n = arrs[0].shape[0]
    for a, k, shape in zip(arrs, names, ((n, n), (n,), (n, n), (n, n), (n,))):
        shaped(a, shape, k, f"(n = {n} joints, from Mk)")
    raise AssertionError("unreachable: the arguments of (3.19) passed the detailed checks")


def preview_constraint_args(Jk, Jkp, hk, hkp, xdd_k, xdd_k1):
    """The arguments of (3.21) as float arrays: J_k and J_k+ of shape m x n, the four task
    vectors of shape (m,), or an InputError naming the first that is not (one conversion and
    one shape test in the usual case).

    Example:
        >>> [a.shape for a in preview_constraint_args(np.ones((1, 2)), np.ones((1, 2)), [0], [0], [0], [0])]
        [(1, 2), (1, 2), (1,), (1,), (1,), (1,)]
    """
    if _CHECKED.get():  # the caller checked them once per run (checked_by_caller)
        return [Jk, Jkp, hk, hkp, xdd_k, xdd_k1]
    names = ("Jk", "Jkp", "hk", "hkp", "xdd_k", "xdd_k1")
    try:  # written out (no loop, no generator): this runs every control step of MBP/MBPD
        a0, a1 = np.asarray(Jk, dtype=float), np.asarray(Jkp, dtype=float)
        a2, a3 = np.asarray(hk, dtype=float), np.asarray(hkp, dtype=float)
        a4, a5 = np.asarray(xdd_k, dtype=float), np.asarray(xdd_k1, dtype=float)
        sh = a0.shape
        if len(sh) == 2 and sh[1] > 0 and a1.shape == sh and a2.shape == a3.shape == a4.shape == a5.shape == sh[:1]:
            return [a0, a1, a2, a3, a4, a5]
    except (TypeError, ValueError):
        pass
    Jk, Jkp = array(Jk, "Jk"), array(Jkp, "Jkp")
    if Jk.ndim != 2 or Jk.size == 0:
        raise InputError(name="Jk", expected=f"the m x n task Jacobian J_k, got shape {Jk.shape}")
    m, n = Jk.shape
    shaped(Jkp, (m, n), "Jkp", "(that of Jk)")
    for v, name in zip((hk, hkp, xdd_k, xdd_k1), names[2:]):
        shaped(array(v, name), (m,), name, f"(m = {m} task coordinates, from Jk)")
    raise AssertionError("unreachable: the arguments of (3.21) passed the detailed checks")
