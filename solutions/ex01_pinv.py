"""ex01 — the weighted pseudoinverse and the null-space projector (thesis eqs. 1.12, 1.13).

The minimum weighted-norm solution of x' = J q' (problem (1.3)) is q' = J#_W x' with
J#_W = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (1.12); adding (I − J#_W J) q'_0 (1.13) moves the joints without
moving the task point, because J (I − J#_W J) = 0.

Hints: never form W⁻¹ or (J W⁻¹ Jᵀ)⁻¹ explicitly — solve W A = Jᵀ, then (J A) X = Aᵀ and
J#_W = Xᵀ (J A is symmetric). Before solving, look at the eigenvalues of J A: the smallest one
is σ_min(J W^{-1/2})²; when it is zero (up to rounding) J has lost row rank and you must raise
a SingularityError instead of returning huge numbers.
"""
from __future__ import annotations

import math

import numpy as np

from labkit.errors import InputError, SingularityError
from labkit.validate import matrix as _matrix

#: J W⁻¹ Jᵀ counts as singular when λ_min ≤ RCOND · λ_max, i.e. when J W^{-1/2} has a
#: condition number above RCOND^{-1/2} = 1e7: below that, rounding dominates J#.
RCOND = 1e-14  # do not modify


def weighted_pinv(J, W=None) -> np.ndarray:
    """Weighted pseudoinverse J#_W = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (1.12), n x m.

    ``W`` (n x n, symmetric positive definite) weighs the joint-velocity norm of (1.3);
    ``None`` means W = I, the Moore–Penrose pseudoinverse Jᵀ(JJᵀ)⁻¹. Raises SingularityError
    when J W⁻¹ Jᵀ is singular (J lost row rank), InputError on bad shapes, a singular W or a
    J W⁻¹ Jᵀ with a clearly negative eigenvalue. Of "W positive definite" only that consequence
    is checked (a full test would cost one more factorization per call, and this runs once per
    path sample): pass a symmetric positive definite W.

    Example:
        >>> import numpy as np
        >>> J = np.array([[1.0, 0.0, 1.0]])
        >>> weighted_pinv(J).ravel().tolist()
        [0.5, 0.0, 0.5]
        >>> weighted_pinv(J, np.diag([1.0, 1.0, 3.0])).ravel().round(4).tolist()
        [0.75, 0.0, 0.25]
    """
    J = _matrix(J, "J")
    m, n = J.shape
    if not 1 <= m <= n:
        raise InputError(f"J is {m} x {n}: " + ("it has no rows; pass the m x n task Jacobian" if m == 0 else
                         "a redundant task Jacobian has at most as many rows (task dimensions) as "
                         "columns (joints)"), name="J", value=(m, n), expected="an m x n matrix, 1 <= m <= n")
    if W is None:
        A = J.T
    else:
        W = _matrix(W, "W", (n, n))
        try:
            A = np.linalg.solve(W, J.T)  # W⁻¹Jᵀ without forming W⁻¹
        except np.linalg.LinAlgError:
            raise InputError("W is singular; the weight of (1.3) must be symmetric positive "
                             "definite", name="W", expected="a symmetric positive definite matrix") from None
    B = J @ A
    B = 0.5 * (B + B.T)  # J W⁻¹ Jᵀ is symmetric up to rounding
    # one eigendecomposition of the small m x m matrix gives both the rank test and its inverse
    lam, U = np.linalg.eigh(B)
    if W is not None and lam[0] < -1e-8 * abs(lam[-1]):
        raise InputError("W is not positive definite (J W⁻¹ Jᵀ has a negative eigenvalue); "
                         "the weight of (1.3) must be symmetric positive definite", name="W",
                         expected="a symmetric positive definite matrix")
    if not lam[-1] > 0.0 or lam[0] <= RCOND * lam[-1]:
        raise SingularityError(what="J", sigma_min=math.sqrt(max(lam[0], 0.0)),
                               hint="move the robot away from this singular configuration or change "
                                    "the path")
    return A @ ((U / lam) @ U.T)


def null_space_projector(J, W=None) -> np.ndarray:
    """Null-space projector P = I − J#_W J of (1.13), n x n; J P = 0 and P² = P.

    Example:
        >>> import numpy as np
        >>> P = null_space_projector(np.array([[1.0, 0.0, 1.0]]))
        >>> P.round(2).tolist()
        [[0.5, 0.0, -0.5], [0.0, 1.0, 0.0], [-0.5, 0.0, 0.5]]
    """
    J = _matrix(J, "J")
    return np.eye(J.shape[1]) - weighted_pinv(J, W) @ J
