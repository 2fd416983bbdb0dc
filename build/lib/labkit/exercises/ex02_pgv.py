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

import numpy as np  # noqa: F401

from labkit.errors import InputError  # noqa: F401

from .ex01_pinv import weighted_pinv  # noqa: F401

#: how far ‖t‖ may be from 1 before t is refused as "not a unit tangent"
UNIT_TOL = 1e-6  # do not modify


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
    raise NotImplementedError("ex02: implement k_dyn (eq. 2.14)")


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
    raise NotImplementedError("ex02: implement grad_k_dyn (eq. 2.14)")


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
    raise NotImplementedError("ex02: implement pgv_qp (eq. 2.12)")
