"""ex01 — the weighted pseudoinverse, the null-space projector and the joint-range objective (thesis
eqs. 1.12, 1.13, 1.15).

The minimum weighted-norm solution of x' = J q' (problem (1.3)) is q' = J#_W x' with
J#_W = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (1.12); adding (I − J#_W J) q'_0 (1.13) moves the joints without
moving the task point, because J (I − J#_W J) = 0.

Hints: W⁻¹Jᵀ is ``np.linalg.solve(W, J.T)``. Before inverting J W⁻¹ Jᵀ look at its eigenvalues
(``np.linalg.eigh`` gives the inverse too): the smallest one is σ_min(J W^{-1/2})²; when it is
zero up to rounding (λ_min ≤ RCOND λ_max) J has lost row rank and you must raise a
SingularityError instead of returning huge numbers. (The reference raises its errors with a
constant message: labkit's compiled path compiles it with numba as written.)
"""
from __future__ import annotations

import numpy as np

from labkit.errors import SingularityError

#: J W⁻¹ Jᵀ counts as singular when λ_min ≤ RCOND · λ_max, i.e. when J W^{-1/2} has a
#: condition number above RCOND^{-1/2} = 1e7: below that, rounding dominates J#.
RCOND = 1e-14  # do not modify


def weighted_pinv(J, W=None) -> np.ndarray:
    """Weighted pseudoinverse J#_W = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (1.12), n x m.

    ``W`` (n x n, symmetric positive definite) weighs the joint-velocity norm of (1.3);
    ``None`` means W = I, the Moore–Penrose pseudoinverse Jᵀ(JJᵀ)⁻¹. Raises SingularityError
    when J W⁻¹ Jᵀ is singular (J lost row rank).

    Example:
        >>> import numpy as np
        >>> J = np.array([[1.0, 0.0, 1.0]])
        >>> weighted_pinv(J).ravel().tolist()
        [0.5, 0.0, 0.5]
        >>> weighted_pinv(J, np.diag([1.0, 1.0, 3.0])).ravel().round(4).tolist()
        [0.75, 0.0, 0.25]
    """
    WiJt = J.T if W is None else np.linalg.solve(W, J.T)  # W⁻¹Jᵀ
    lam, U = np.linalg.eigh(J @ WiJt)  # J W⁻¹ Jᵀ = U diag(λ) Uᵀ
    if not lam[0] > RCOND * lam[-1]:
        raise SingularityError("J has lost row rank (its smallest singular value is 0 up to rounding: "
                               "J W⁻¹ Jᵀ of (1.12) is singular)")
    return WiJt @ ((U / lam) @ U.T)


def null_space_projector(J, W=None) -> np.ndarray:
    """Null-space projector P = I − J#_W J of (1.13), n x n; J P = 0 and P² = P.

    Example:
        >>> import numpy as np
        >>> P = null_space_projector(np.array([[1.0, 0.0, 1.0]]))
        >>> P.round(2).tolist()
        [[0.5, 0.0, -0.5], [0.0, 1.0, 0.0], [-0.5, 0.0, 0.5]]
    """
    return np.eye(J.shape[1]) - weighted_pinv(J, W) @ J


def joint_range_gradient(q, q_min, q_max) -> np.ndarray:
    """∇k(q) of the joint-range objective, the q'_0 of (1.15) that keeps the joints near the
    middle of their ranges: k(q) = −1/(2n) Σ_i ((q_i − q̄_i)/(q_M,i − q_m,i))², q̄ the middle of
    [q_m, q_M], so ∇k_i = −(q_i − q̄_i)/(n (q_M,i − q_m,i)²). A joint without a finite range
    (a planar arm's) adds nothing.

    Example (``+ 0.0`` turns a −0.0, which −(q − q̄) gives at the middle, into 0.0):
        >>> import numpy as np
        >>> g = joint_range_gradient(np.array([1.0, 0.0, 5.0]), np.array([-2.0, -2.0, -np.inf]),
        ...                          np.array([2.0, 2.0, np.inf]))
        >>> (g.round(4) + 0.0).tolist()
        [-0.0208, 0.0, 0.0]
    """
    q, lo, hi = np.asarray(q, float), np.asarray(q_min, float), np.asarray(q_max, float)
    finite = np.isfinite(lo) & np.isfinite(hi)
    lo, hi = np.where(finite, lo, q - 1.0), np.where(finite, hi, q + 1.0)  # no range: q is its middle
    return ((hi + lo) / 2.0 - q) / (q.size * (hi - lo) ** 2)


def joint_range_term(J, q, q_min, q_max, weight) -> np.ndarray:
    """(I − J#J) q'_0 of (1.13) with q'_0 = weight · ∇k(q) of (1.15): what a method adds to its
    q' (or q'') to stay nearer the middle of the joint ranges without moving the task point.

    Example:
        >>> import numpy as np
        >>> J = np.array([[1.0, 0.0, 1.0]])
        >>> v = joint_range_term(J, np.array([1.0, 0.0, 0.0]), -np.full(3, 2.0), np.full(3, 2.0), 100.0)
        >>> (v.round(4) + 0.0).tolist(), bool(abs(J @ v).max() < 1e-12)
        ([-1.0417, 0.0, 1.0417], True)
    """
    return null_space_projector(J).dot(weight * joint_range_gradient(q, q_min, q_max))
