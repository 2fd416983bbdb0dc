"""ex05 — the linear-quadratic (LQ) problem behind every torque optimization of Ch. 3 (eqs. 3.1-3.9).

All Ch. 3 methods (MTN, MTND, MBP, MBPD) are instances of

    min ½ q̈ᵀQq̈ + rᵀq̈ + s   s.t.   A q̈ = b                                   (3.1)

with Q symmetric positive definite and A of full row rank. The Lagrange conditions
Qq̈ + r + Aᵀλ = 0 (3.3) and Aq̈ = b (3.4) have the unique solution

    q̈* = A#_Q (b + A Q⁻¹ r) − Q⁻¹ r,   A#_Q = Q⁻¹Aᵀ(AQ⁻¹Aᵀ)⁻¹               (3.8)

which is also A#_Q b − (I − A#_Q A) Q⁻¹ r (3.9): a task part plus a null-space part.

Hints: (3.8) *is* the solution of the linear system of (3.3)-(3.4),
[[Q, Aᵀ], [A, 0]] [q̈; λ] = [−r; b]. Either solve that system in one call, or follow (3.8)
with a Cholesky factor of Q (never an explicit inverse). Before solving, check that Q is
symmetric positive definite (a Cholesky factorization fails otherwise) and that A has full row
rank (its smallest singular value is not ~0); raise InputError / SingularityError with a message
that says which, instead of returning NaN or huge numbers.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

from labkit.errors import InfeasibleError, InputError, SingularityError

#: A counts as rank deficient when σ_min(A) ≤ RANK_RTOL · σ_max(A) (condition number > 1e7,
#: the same bound ex01 puts on J): beyond it rounding, not the task, decides q̈*.
RANK_RTOL = 1e-7
#: Q counts as symmetric when max|Q − Qᵀ| ≤ SYM_RTOL · max|Q| (M² built in floating point is
#: symmetric only up to rounding).
SYM_RTOL = 1e-9


def _lq_arrays(Q, r, A, b):
    """(Q, r, A, b) as float arrays of consistent shapes, or an InputError naming the shapes."""
    try:
        Q = np.asarray(Q, dtype=float)
        r = np.asarray(r, dtype=float)
        A = np.asarray(A, dtype=float)
        b = np.asarray(b, dtype=float)
    except (TypeError, ValueError):
        raise InputError("Q, r, A, b must be arrays of numbers") from None
    if A.ndim == 1:  # a single constraint row
        A = A[None, :]
    if r.ndim == 2 and 1 in r.shape:
        r = r.reshape(-1)
    if b.ndim != 1:
        b = b.reshape(-1) if b.ndim == 0 or (b.ndim == 2 and 1 in b.shape) else b
    if (Q.ndim != 2 or Q.shape[0] != Q.shape[1] or r.shape != (Q.shape[0],) or A.ndim != 2
            or A.shape[1] != Q.shape[0] or b.shape != (A.shape[0],)):
        raise InputError(
            f"LQ problem shapes disagree: Q {Q.shape}, r {r.shape}, A {A.shape}, b {b.shape}; "
            f"need Q (n, n), r (n,), A (m, n), b (m,)")
    n, m = Q.shape[0], A.shape[0]
    if m > n or m == 0:
        raise InputError(f"A is {m} x {n}: the LQ problem needs 1 <= m <= n constraints "
                         f"(no more task rows than unknowns)")
    return Q, r, A, b


def _check_finite(Q, r, A, b) -> None:
    """InputError naming the first of Q, r, A, b that holds a NaN or an infinity."""
    for name, v in (("Q", Q), ("r", r), ("A", A), ("b", b)):
        if not np.all(np.isfinite(v)):
            raise InputError(f"{name} has NaN or infinite entries; check the robot state and "
                             f"the commanded task acceleration")


def _check_spd(Q) -> None:
    """InputError unless Q is symmetric positive definite (3.1a)."""
    d = Q - Q.T
    # Frobenius norms via vdot: a NaN makes the comparison False and lands here too
    if not np.vdot(d, d) <= SYM_RTOL ** 2 * np.vdot(Q, Q):
        if not np.all(np.isfinite(Q)):
            raise InputError("Q has NaN or infinite entries; check the robot state")
        raise InputError(f"Q is not symmetric (max|Q - Q^T| = {np.abs(d).max():.3g}); the "
                         f"weight of (3.1) must be symmetric positive definite")
    if lapack.dpotrf(Q, lower=1, clean=0)[1] != 0:
        lam = np.linalg.eigvalsh(0.5 * (Q + Q.T))[0]
        raise InputError(f"Q is not positive definite (smallest eigenvalue {lam:.3g}); the weight "
                         f"of (3.1) must be symmetric positive definite (for MBP/MBPD both "
                         f"weights w_k, w_k1 must be > 0, App. C)")


def _check_full_row_rank(A) -> None:
    """SingularityError unless A has full row rank (3.1c)."""
    sv, info = lapack.dgesdd(A, compute_uv=0)[1::2]
    if info != 0 or not sv[-1] > RANK_RTOL * sv[0]:
        if not np.all(np.isfinite(A)):
            raise InputError("A has NaN or infinite entries; check the robot state")
        raise SingularityError(
            f"the task matrix A ({A.shape[0]} x {A.shape[1]}) has lost full row rank: smallest "
            f"singular value {sv[-1]:.3g}, largest {sv[0]:.3g}; the configuration is singular — "
            f"move the robot away from it or change the task")


def lq_solve(Q, r, A, b) -> np.ndarray:
    """Closed-form solution (3.8) of the LQ problem (3.1): min ½xᵀQx + rᵀx s.t. Ax = b.

    q̈* = A#_Q (b + A Q⁻¹ r) − Q⁻¹ r with A#_Q = Q⁻¹Aᵀ(AQ⁻¹Aᵀ)⁻¹; equivalently the q̈-part
    of the solution of the Lagrange conditions (3.3)-(3.4). Q (n x n) must be symmetric
    positive definite (else InputError), A (m x n) of full row rank (else SingularityError,
    when σ_min(A) ≤ 1e-7 σ_max(A)); shapes that disagree raise InputError.

    Example:
        >>> import numpy as np
        >>> lq_solve(np.eye(2), np.zeros(2), np.array([[1.0, 1.0]]), np.array([1.0])).tolist()
        [0.5, 0.5]
        >>> lq_solve(np.diag([1.0, 3.0]), np.array([0.0, 1.0]), [[1.0, 1.0]], [1.0]).tolist()
        [1.0, 0.0]
    """
    Q, r, A, b = _lq_arrays(Q, r, A, b)
    _check_spd(Q)
    _check_full_row_rank(A)
    n, m = Q.shape[0], A.shape[0]
    # (3.8) is the q̈-block of the solution of (3.3)-(3.4); one LU solve of that system avoids
    # Q⁻¹ and (AQ⁻¹Aᵀ)⁻¹, is as accurate as the Cholesky route and, through LAPACK directly
    # rather than numpy.linalg/scipy.linalg wrappers, several times faster (measured).
    K = np.zeros((n + m, n + m))
    K[:n, :n] = Q
    K[:n, n:] = A.T
    K[n:, :n] = A
    rhs = np.empty(n + m)
    rhs[:n] = -r
    rhs[n:] = b
    x, info = lapack.dgesv(K, rhs, overwrite_a=1, overwrite_b=1)[2:]
    x = x[:n]
    if info != 0 or not math.isfinite(x @ x):
        _check_finite(Q, r, A, b)
        if info != 0 or not np.all(np.isfinite(x)):
            raise SingularityError("the KKT system (3.3)-(3.4) is numerically singular; the "
                                   "configuration is (close to) singular — move away from it")
    return x


def lq_solve_qp(Q, r, A, b, eps=1e-10) -> np.ndarray:
    """The LQ problem (3.1) solved numerically as a QP with OSQP: min ½xᵀQx + rᵀx s.t. Ax = b.

    An independent check of :func:`lq_solve` (3.8): OSQP's ADMM iterations with tolerances
    ``eps`` (absolute and relative) and solution polishing. Raises InfeasibleError when OSQP
    does not report "solved"; the same shape / definiteness / rank checks as lq_solve.

    Example:
        >>> import numpy as np
        >>> x = lq_solve_qp(np.eye(2), np.zeros(2), np.array([[1.0, 1.0]]), np.array([1.0]))
        >>> x.round(8).tolist()
        [0.5, 0.5]
    """
    import osqp
    import scipy.sparse as sp

    Q, r, A, b = _lq_arrays(Q, r, A, b)
    _check_finite(Q, r, A, b)
    _check_spd(Q)
    _check_full_row_rank(A)
    solver = osqp.OSQP()
    solver.setup(P=sp.triu(sp.csc_matrix(0.5 * (Q + Q.T)), format="csc"), q=r,
                 A=sp.csc_matrix(A), l=b, u=b, eps_abs=eps, eps_rel=eps, polishing=True,
                 verbose=False, max_iter=200_000)
    res = solver.solve(raise_error=False)  # we check the status ourselves, with a message
    if res.info.status != "solved":
        raise InfeasibleError(f"OSQP did not solve the LQ problem: status {res.info.status!r} "
                              f"after {res.info.iter} iterations; check Q, A, b or loosen eps "
                              f"(now {eps:g})")
    return np.asarray(res.x, dtype=float)
