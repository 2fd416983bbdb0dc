"""ex05 — the linear-quadratic (LQ) problem behind every torque optimization of Ch. 3 (eqs. 3.1-3.9).

All Ch. 3 methods (MTN, MTND, MBP, MBPD) are instances of

    min ½ q̈ᵀQq̈ + rᵀq̈ + s   s.t.   A q̈ = b                                   (3.1)

with Q symmetric positive definite and A of full row rank. The Lagrange conditions
Qq̈ + r + Aᵀλ = 0 (3.3) and Aq̈ = b (3.4) have the unique solution

    q̈* = A#_Q (b + A Q⁻¹ r) − Q⁻¹ r,   A#_Q = Q⁻¹Aᵀ(AQ⁻¹Aᵀ)⁻¹               (3.8)

which is also A#_Q b − (I − A#_Q A) Q⁻¹ r (3.9): a task part plus a null-space part. The
steps: the Lagrangian L = H + λᵀ(Aq̈ − b) (3.2); (3.3) gives q̈ = −Q⁻¹(r + Aᵀλ) (3.5); put into
(3.4), λ = −(AQ⁻¹Aᵀ)⁻¹(b + AQ⁻¹r) (3.6); back into (3.5), the solution (3.7), written as (3.8).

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

from labkit.errors import InfeasibleError, SingularityError
from labkit.validate import RANK_RTOL, SYM_RTOL, all_finite, full_row_rank, lq_problem, spd  # noqa: F401

#: what makes Q of (3.1) positive definite in the methods that build it
_SPD_WHY = "for MBP/MBPD both weights w_k, w_k1 must be > 0, App. C"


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
    Q, r, A, b = lq_problem(Q, r, A, b)
    spd(Q, "Q", _SPD_WHY)
    full_row_rank(A, "A", RANK_RTOL)
    n, m = Q.shape[0], A.shape[0]
    # (3.8) is the q̈-block of the solution of (3.3)-(3.4); one LU solve of that system avoids
    # Q⁻¹ and (AQ⁻¹Aᵀ)⁻¹, is as accurate as the Cholesky route, and calls LAPACK directly: at these
    # sizes the numpy.linalg/scipy.linalg wrappers' checks and copies cost more than the solve.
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
        all_finite(Q=Q, r=r, A=A, b=b)
        if info != 0 or not np.all(np.isfinite(x)):
            raise SingularityError(what="the KKT system (3.3)-(3.4)",
                                   hint="the configuration is (close to) singular: move away from it")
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

    Q, r, A, b = lq_problem(Q, r, A, b)
    all_finite(Q=Q, r=r, A=A, b=b)
    spd(Q, "Q", _SPD_WHY)
    full_row_rank(A, "A", RANK_RTOL)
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
