"""ex02 — projected gradient at the velocity level, PGV (thesis eqs. 2.12-2.14).

q' = J# x' − δ (I − J#J) ∇k (2.12) follows the path x(s) and, in the null space, descends
k(q) = tᵀ(M J#)ᵀ(M J#) t (2.14): the squared torque norm needed (q̇ = 0, no gravity) for a unit
Cartesian acceleration along the path tangent t, i.e. the inverse squared radius of the dynamic
manipulability ellipsoid (2.13) along t.

Hints: write v = J# t and u = M v, so k = uᵀu and ∂k/∂q_i = 2 uᵀ(∂M/∂q_i v + M ∂v/∂q_i).
For a full-row-rank J the pseudoinverse J# = Jᵀ(JJᵀ)⁻¹ has the derivative
    d(J#) = −J# dJ J# + (I − J#J) dJᵀ (JJᵀ)⁻¹,   with (JJᵀ)⁻¹ = J#ᵀ J#,
so ∂v/∂q_i = (I − J#J) ∂Jᵀ/∂q_i J#ᵀv − J# ∂J/∂q_i v. ``robot.dM_dq(q)[i]`` and
``robot.dJ_dq(q)[i]`` are ∂M/∂q_i and ∂J/∂q_i. Stack the n derivatives in arrays and let numpy do
the loop over i. Check your gradient against central finite differences of k_dyn.
"""
from __future__ import annotations

import numpy as np

from labkit.validate import UNIT_TOL  # noqa: F401 - the ‖t‖ tolerance, named as in the stub
from labkit.validate import number as _number, tangent as _tangent, vector as _vector

from .ex01_pinv import weighted_pinv


def k_dyn(robot, q, t) -> float:
    """Dynamic-manipulability objective k = tᵀ(M J#)ᵀ(M J#) t = ‖M J# t‖² (2.14).

    ``t`` is the unit tangent of the path (m,). A smaller k means less torque per unit
    Cartesian acceleration along t.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> round(k_dyn(r, [np.pi / 4] * 3, [0.6, -0.8]), 4)
        2.8913
    """
    q = _vector(q, robot.dof, "q")
    t = _tangent(t, robot.m)
    u = robot.M(q) @ (weighted_pinv(robot.J(q)) @ t)
    return float(u @ u)


def _grad_k_dyn(M, J, dM, dJ, t):
    """∇k of (2.14) from precomputed M, J, ∂M/∂q (n,n,n), ∂J/∂q (n,m,n); also J# and I − J#J."""
    Jp = weighted_pinv(J)
    P = np.eye(J.shape[1]) - Jp @ J
    v = Jp @ t
    u = M @ v
    Gt = Jp.T @ v  # (JJᵀ)⁻¹ t, since (JJᵀ)⁻¹ = J#ᵀJ#
    a = np.einsum("imk,m->ik", dJ, Gt)  # row i: ∂Jᵀ/∂q_i (JJᵀ)⁻¹ t
    c = dJ @ v  # row i: ∂J/∂q_i v
    dv = a @ P.T - c @ Jp.T  # row i: ∂(J# t)/∂q_i
    grad = 2.0 * ((dM @ v) @ u + dv @ (M @ u))
    return grad, Jp, P


def grad_k_dyn(robot, q, t) -> np.ndarray:
    """Exact gradient ∇_q k of (2.14), shape (n,), from ∂M/∂q and ∂J/∂q (no finite differences):
    ∂k/∂q_i = 2 uᵀ(∂M/∂q_i J#t + M ∂(J#)/∂q_i t), u = M J# t, with
    d(J#) = −J# dJ J# + (I − J#J) dJᵀ(JJᵀ)⁻¹.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> grad_k_dyn(r, [np.pi / 4] * 3, [0.6, -0.8]).round(4).tolist()
        [-2.3317, -4.0161, -2.7758]
    """
    q = _vector(q, robot.dof, "q")
    t = _tangent(t, robot.m)
    grad, _, _ = _grad_k_dyn(robot.M(q), robot.J(q), robot.dM_dq(q), robot.dJ_dq(q), t)
    return grad


def pgv_qp(robot, q, xp, t, delta) -> np.ndarray:
    """PGV pseudo-velocity q' = J# x' − δ (I − J#J) ∇k (2.12), shape (n,).

    ``xp`` is x'(s), ``t`` the unit tangent, ``delta`` ≥ 0 the gradient gain (δ = 0 gives the
    plain pseudoinverse solution (2.11)).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> xp = np.array([0.75, -1.0])
        >>> qp = pgv_qp(r, [np.pi / 4] * 3, xp, xp / 1.25, 0.005)
        >>> bool(np.allclose(r.J([np.pi / 4] * 3) @ qp, xp))
        True
    """
    q = _vector(q, robot.dof, "q")
    xp = _vector(xp, robot.m, "x' (path derivative)")
    t = _tangent(t, robot.m)
    delta = _number(delta, "delta", why="the gradient gain of (2.12)")
    J = robot.J(q)
    if delta == 0.0:
        return weighted_pinv(J) @ xp
    grad, Jp, P = _grad_k_dyn(robot.M(q), J, robot.dM_dq(q), robot.dJ_dq(q), t)
    return Jp @ xp - delta * (P @ grad)
