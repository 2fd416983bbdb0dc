"""ex04 — redundancy resolution at the pseudo-acceleration level, ACC (thesis eqs. 2.23-2.30).

q'' = J#_{Qγ}(x'' − J'q' + K_d e' + K_p e) + (I − J#_{Qγ}J) q0''   (2.28)
q0'' = −δ1 ∇k1 − D q'                                              (2.24)
k1(q) = tᵀ J#_{Qγ}ᵀ Q J#_{Qγ} t                                      (2.23)
0 ≤ δ1 ≤ min{δ2 ‖J#_{Qγ}(x'' − J'q')‖ / ‖(I − J#_{Qγ}J)∇k1‖, δ1,max}  (2.25)

k1 is the squared norm of the torque, normalised by τ_max, that a unit Cartesian acceleration
along the tangent t costs (q̇ = 0, no gravity): (2.21)-(2.22). Q is the weight (2.16) and Q_γ its
power (2.17); as written in (2.23), Q_γ enters through the pseudoinverse only and Q itself sits
in the middle. The path starts from the configuration (2.29) finds and the pseudo-velocity (2.30).
The reference solutions write (2.23)-(2.28) out plainly a second time, as ``k1_reference``,
``grad_k1_reference`` and ``acc_qpp_reference``: those are the ones to read; their ``k1``,
``grad_k1`` and ``acc_qpp`` are a fast path that gives the same numbers.

Hints: with W = Q_γ, v = J#_W t and P = I − J#_W J, the derivative of the weighted pseudoinverse
for a full-row-rank J is
    d(J#_W) = P W⁻¹ (dJᵀ (JW⁻¹Jᵀ)⁻¹ − dW J#_W) − J#_W dJ J#_W,   (JW⁻¹Jᵀ)⁻¹ = J#_Wᵀ W J#_W,
and ∂k1/∂q_i = vᵀ ∂Q/∂q_i v + 2 (Q v)ᵀ ∂v/∂q_i, with ∂Q/∂q_i = ∂M/∂q_i L⁻²M + M L⁻² ∂M/∂q_i.
For ∂Q_γ of the matrix power use the Daleckii–Krein formula: with Q = V diag(λ) Vᵀ,
    d(Q_γ)[E] = V (F ∘ (Vᵀ E V)) Vᵀ,  F_ij = (λ_i^γ − λ_j^γ)/(λ_i − λ_j),  F_ii = γ λ_i^(γ−1);
for the element-wise power it is γ|Q|^(γ−1) ∘ E. Compute M, J, ∂M/∂q, ∂J/∂q once per call,
get J' = Σ ∂J/∂q_i q'_i from ∂J/∂q, and check ∇k1 against central finite differences of k1.
For (2.29) integrate q̇ += dt q̈, q += dt q̇ (semi-implicit Euler) from rest.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from labkit.errors import (DivergenceError, InfeasibleError, InputError, LabkitError, Param,
                           SingularityError)
from labkit.validate import UNIT_TOL, any_vector as _any_vector, arguments as _arguments, gain as _gain
from labkit.validate import number as _scalar, tangent as _tangent, vector as _vector

from .ex01_pinv import RCOND, weighted_pinv
from .ex03_wpv import _power_error, q_gamma, torque_weight

try:  # the LAPACK kernel behind np.linalg.eigh: same routine, same bits, without the wrapper's
    # checks, which cost more than a 3 x 3 decomposition itself; NaN in gives NaN
    # out (callers test the eigenvalues) instead of a LinAlgError
    from numpy.linalg._umath_linalg import eigh_lo as _eigh
except ImportError:  # pragma: no cover - another numpy layout
    _eigh = np.linalg.eigh

_EYE: dict = {}


def _eye(n: int) -> np.ndarray:
    """A shared read-only identity (np.eye costs as much as a 3 x 3 product)."""
    if n not in _EYE:
        _EYE[n] = np.eye(n)
        _EYE[n].flags.writeable = False
    return _EYE[n]


# -- input checks ----------------------------------------------------------------------------------
def _acc_inputs(n, m, q, qp, x, xp, xpp, t, D, Kp, Kd):
    """The arguments of acc_qpp as checked float arrays (labkit.validate.arguments: one shape
    and one finiteness test when all is well, the argument's own check otherwise)."""
    arrs = _arguments(
        (q, qp, x, xp, xpp, t, D, Kp, Kd), ((n,), (n,), (m,), (m,), (m,), (m,), (n, n), (m, m), (m, m)),
        (lambda v: _vector(v, n, "q"), lambda v: _vector(v, n, "q' (pseudo-velocity)"),
         lambda v: _vector(v, m, "x (path point)"), lambda v: _vector(v, m, "x' (path derivative)"),
         lambda v: _vector(v, m, "x'' (second path derivative)"), None,
         lambda v: _gain(v, n, "D"), lambda v: _gain(v, m, "Kp"), lambda v: _gain(v, m, "Kd")))
    arrs[5] = _tangent(t, m)
    return arrs


# -- the equations, plainly: read these first -------------------------------------------------------
# k1_reference, grad_k1_reference and acc_qpp_reference compute (2.23)-(2.28) as the thesis writes
# them, in joint coordinates, from ex01 and ex03. The public k1, grad_k1 and acc_qpp below give the
# same numbers (tests/test_ch2_methods.py checks it) through a fast path: the eigenbasis of Q, a
# closed-form 2 x 2 inverse, cached scalings, and checks that cost one shape test when all is well.
def dq_gamma_reference(Q, gamma, mode="matrix"):
    """The derivative of Q_γ (2.17) as a map E ↦ dQ_γ[E] (E symmetric, the change of Q).

    ``mode="matrix"``: the Daleckii–Krein formula, with Q = V diag(λ) Vᵀ,
    dQ_γ[E] = V (F ∘ (Vᵀ E V)) Vᵀ, F_ij = (λ_i^γ − λ_j^γ)/(λ_i − λ_j), F_ii = γ λ_i^(γ−1).
    ``mode="elementwise"``: d(Q.^γ)[E] = γ |Q|^(γ−1) ∘ E (labkit's sign(Q)|Q|^γ).

    Example:
        >>> import numpy as np
        >>> Q, E = np.array([[4.0, 1.0], [1.0, 3.0]]), np.array([[1.0, 0.0], [0.0, 0.0]])
        >>> h = 1e-6
        >>> fd = (q_gamma(Q + h * E, 0.5) - q_gamma(Q - h * E, 0.5)) / (2 * h)
        >>> bool(np.allclose(dq_gamma_reference(Q, 0.5)(E), fd, atol=1e-8))
        True
    """
    if mode == "elementwise":
        return lambda E: gamma * np.abs(Q) ** (gamma - 1.0) * E
    lam, V = np.linalg.eigh(Q)
    li, lj = lam[:, None], lam[None, :]
    same = np.isclose(li, lj, rtol=1e-12, atol=0.0)
    F = np.where(same, gamma * li ** (gamma - 1.0), (li ** gamma - lj ** gamma) / np.where(same, 1.0, li - lj))
    return lambda E: V @ (F * (V.T @ E @ V)) @ V.T


def k1_reference(robot, q, t, gamma, mode="matrix") -> float:
    """k1 = tᵀ J#_{Qγ}ᵀ Q J#_{Qγ} t (2.23), the norm (2.22) of the normalized torque (2.21)
    τ̃ = L⁻¹M J#_{Qγ} ẍ per unit Cartesian acceleration along t, written plainly (:func:`k1` is
    the fast path with the same value).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> round(k1_reference(r, [np.pi / 4] * 3, [0.6, -0.8], 1.0), 6)
        0.00722
    """
    q, t = _vector(q, robot.dof, "q"), _tangent(t, robot.m)
    Q = torque_weight(robot.M(q), robot.tau_max)  # (2.16)
    Jw = weighted_pinv(robot.J(q), q_gamma(Q, gamma, mode))  # J#_{Qγ}, (1.12) with W = Q_γ (2.17)
    v = Jw @ t
    return float(v @ Q @ v)


def grad_k1_reference(robot, q, t, gamma, mode="matrix") -> np.ndarray:
    """∇k1 of (2.23), written plainly (:func:`grad_k1` is the fast path with the same value).

    With W = Q_γ, v = J#_W t, P = I − J#_W J and B = J W⁻¹ Jᵀ:
    ∂k1/∂q_i = vᵀ ∂Q_i v + 2 (Q v)ᵀ ∂v_i,
    ∂v_i = P W⁻¹ (∂J_iᵀ B⁻¹ t − ∂W_i v) − J#_W ∂J_i v,
    ∂Q_i = ∂M_iᵀ L⁻² M + Mᵀ L⁻² ∂M_i,  ∂W_i = dQ_γ[∂Q_i] (:func:`dq_gamma_reference`).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> (1e3 * grad_k1_reference(r, [np.pi / 4] * 3, [0.6, -0.8], 1.0)).round(3).tolist()
        [-5.735, -9.991, -5.067]
    """
    q, t = _vector(q, robot.dof, "q"), _tangent(t, robot.m)
    M, J, dM, dJ = robot.M(q), robot.J(q), robot.dM_dq(q), robot.dJ_dq(q)
    L2 = np.diag(1.0 / np.asarray(robot.tau_max, float) ** 2)  # L⁻²
    Q = torque_weight(M, robot.tau_max)
    W = q_gamma(Q, gamma, mode)
    dW = dq_gamma_reference(Q, gamma, mode)
    Winv = np.linalg.inv(W)
    Jw = weighted_pinv(J, W)
    P = np.eye(robot.dof) - Jw @ J
    Binv_t = np.linalg.solve(J @ Winv @ J.T, t)
    v = Jw @ t
    grad = np.empty(robot.dof)
    for i in range(robot.dof):
        dQ = dM[i].T @ L2 @ M + M.T @ L2 @ dM[i]
        dv = P @ Winv @ (dJ[i].T @ Binv_t - dW(dQ) @ v) - Jw @ (dJ[i] @ v)
        grad[i] = v @ dQ @ v + 2.0 * (Q @ v) @ dv
    return grad


def acc_qpp_reference(robot, q, qp, x, xp, xpp, t, gamma, delta2, delta1_max, D, Kp, Kd,
                      mode="matrix") -> np.ndarray:
    """ACC's pseudo-acceleration (2.28), written as the thesis derives it: the task term of (2.19)
    with the PD of (2.26)-(2.27) on the task error, and the null-space term (2.20) with q0'' of
    (2.24) at the δ1 bound (2.25); J' = dJ/ds of (2.18). This is the version to read and to
    write in ex04: :func:`acc_qpp` is a fast path that returns the same numbers.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> q, qp = np.full(3, np.pi / 4), np.array([0.2, -0.4, 0.3]); xp = np.array([0.75, -1.0])
        >>> args = (r, q, qp, r.fk(q), xp, np.zeros(2), xp / 1.25, 0.8, 0.1, 100.0, 0.5 * np.eye(3),
        ...         400 * np.eye(2), 40 * np.eye(2))
        >>> bool(np.allclose(acc_qpp_reference(*args), acc_qpp(*args), rtol=1e-10, atol=1e-12))
        True
    """
    n, m = robot.dof, robot.m
    q, qp, x, xp, xpp, t, D, Kp, Kd = _acc_inputs(n, m, q, qp, x, xp, xpp, t, D, Kp, Kd)
    J = robot.J(q)
    Jw = weighted_pinv(J, q_gamma(torque_weight(robot.M(q), robot.tau_max), gamma, mode))  # J#_{Qγ}
    P = np.eye(n) - Jw @ J  # (I − J#_{Qγ} J)
    grad = grad_k1_reference(robot, q, t, gamma, mode)  # ∇k1 (2.23)
    task = Jw @ (xpp - robot.Jp(q, qp) @ qp)  # J#_{Qγ}(x'' − J'q') (2.19), J' of (2.18)
    delta1 = delta1_bound(task, P @ grad, delta2, delta1_max)  # (2.25)
    qpp0 = -delta1 * grad - D @ qp  # (2.24)
    e, ep = x - robot.fk(q), xp - J @ qp  # (2.26)
    return task + Jw @ (Kd @ ep + Kp @ e) + P @ qpp0  # (2.28)


# -- the fast path: the kernels behind k1, grad_k1 and acc_qpp (same numbers as the *_reference) -----
# -- the weight Q_γ and its derivative ------------------------------------------------------------
def _weight(Q, gamma: float, mode: str):
    """Q_γ of (2.17), its inverse (None: not known cheaply) and a map (E, v) ↦ dQ_γ[E_i] v for E
    stacked along axis 0, all from one eigendecomposition of Q. The "matrix" branch is the
    joint-coordinate form of what _k1_parts_eig does; the tests use it to cross-check that one."""
    if mode == "matrix":
        lam, V = np.linalg.eigh(Q)
        if not lam[0] > 0.0:
            q_gamma(Q, gamma, mode)  # raises the InputError that explains it
        if gamma == 0.0:
            n = lam.size
            return np.eye(n), np.eye(n), lambda E, v: np.zeros((E.shape[0], n))
        err = _power_error(float(lam[0]), float(lam[-1]), gamma)
        if err is not None:
            raise err
        lnl = np.log(lam)
        x = lnl[:, None] - lnl[None, :]  # ln(λ_i/λ_j)
        # (λ_i^γ − λ_j^γ)/(λ_i − λ_j) = λ_j^(γ−1) expm1(γx)/expm1(x): no cancellation when λ_i ≈ λ_j
        ratio = np.divide(np.expm1(gamma * x), np.expm1(x), out=np.full_like(x, gamma),
                          where=x != 0.0)
        F = np.exp((gamma - 1.0) * lnl) * ratio  # Daleckii–Krein divided differences
        lg = np.exp(gamma * lnl)
        Qg = (V * lg) @ V.T
        Winv = (V / lg) @ V.T
        Vt = V.T
        return Qg, Winv, lambda E, v: (F * (Vt @ E @ V)) @ (Vt @ v) @ Vt
    Qg = q_gamma(Q, gamma, mode)
    A = np.abs(Q)
    zero = A == 0.0
    if gamma < 1.0 and zero.any():
        raise InputError((Param("mode", "elementwise"), " with ", Param("gamma", gamma), " < 1 is not differentiable "
                          "where Q has a zero entry (|Q_ij|^γ has an infinite slope at 0)"),
                         hint=("use ", Param("mode", "matrix"), " or ", Param("gamma"), " ≥ 1"),
                         name="gamma", value=gamma, expected="γ ≥ 1 where Q has a zero entry")
    with np.errstate(divide="ignore"):
        fac = gamma * np.where(zero, 0.0 if gamma > 1.0 else 1.0, A ** (gamma - 1.0))
    return Qg, None, lambda E, v: (fac * E) @ v


def _k1_parts(M, J, dM, dJ, t, tau_max, gamma, mode, want_grad=True, want_k=True):
    """k1 (2.23), ∇k1, J#_{Qγ} and P = I − J#_{Qγ}J from precomputed M, J, ∂M/∂q, ∂J/∂q
    (k is None if not ``want_k`` in mode "matrix": (2.28) needs only the gradient)."""
    if mode == "matrix":
        return _k1_parts_eig(M, J, dM, dJ, t, np.asarray(tau_max, float), gamma, want_grad,
                             want_k)
    return _k1_parts_general(M, J, dM, dJ, t, tau_max, gamma, mode, want_grad)


def _k1_parts_eig(M, J, dM, dJ, t, tau_max, gamma, want_grad=True, want_k=True):
    """_k1_parts for the matrix power, computed in the eigenbasis of Q = V diag(λ) Vᵀ.

    There Q_γ = diag(λ^γ) is diagonal, so J#_{Qγ} needs no n x n solve, and the Daleckii–Krein
    derivative is F ∘ (Vᵀ ∂Q V) with no basis change back: one eigendecomposition of Q and one
    of the m x m matrix J Q_γ⁻¹ Jᵀ per call (this runs four times per RK4 step of a path).
    Hatted names are components in that basis (ŷ = Vᵀy). Products are ``a.dot(b)``: the same
    BLAS call as ``a @ b`` for 1-D/2-D operands (same bits) at half the call overhead."""
    Linv, L2 = _scalings(tau_max)
    A = M * Linv  # L⁻¹M
    Q = A.T.dot(A)  # (2.16)
    lam, V = _eigh(Q)
    if not lam[0] > 0.0:
        q_gamma(Q, gamma, "matrix")  # raises the InputError that explains it
        raise InputError(f"Q of (2.16) is not positive definite (eigenvalues {lam.tolist()}); "
                         f"check M and tau_max", name="Q", expected="a positive definite matrix")
    # λ^γ must neither under- nor overflow (that, not J, is what a large γ breaks): two Python
    # powers of the extreme eigenvalues, before numpy's, which would only warn
    err = _power_error(lam.item(0), lam.item(-1), gamma)
    if err is not None:
        raise err
    lg = lam**gamma  # eigenvalues of Q_γ (2.17)
    Jh = J.dot(V)
    Jhs = Jh / lg  # Ĵ Λ^-γ
    Binv = _spd_inv(Jhs.dot(Jh.T))  # (J Q_γ⁻¹ Jᵀ)⁻¹, or None if it is singular
    if Binv is None:
        weighted_pinv(J, (V * lg).dot(V.T))  # raises the SingularityError of ex01
        raise SingularityError(what="J Q_γ⁻¹ Jᵀ", hint="move away from this singular configuration")
    Jwh = Jhs.T.dot(Binv)  # Vᵀ J#_{Qγ}
    Jw = V.dot(Jwh)
    bt = Binv.dot(t)
    vh = Jhs.T.dot(bt)  # v̂, v = J#_{Qγ} t
    lvh = lam * vh  # (Qv)^
    k = float(vh.dot(lvh)) if want_k or not want_grad else None
    if not want_grad:
        return k, None, Jw, None
    P = _eye(lam.size) - Jw.dot(J)
    grad = _grad_k1_eig(M * L2, dM, dJ, bt, lam, lg, V, Jh, Jwh, vh, lvh, gamma)
    return k, grad, Jw, P


def _spd_inv(B):
    """B⁻¹ of a symmetric positive definite m x m matrix, or None when B is singular in the
    sense of ex01 (λ_min ≤ RCOND λ_max). m = 2 (the planar arms) in closed form, which costs a
    third of the eigendecomposition; m = 3 from B = U diag(μ) Uᵀ."""
    if B.shape[0] == 2:
        (a, b), (_, d) = B.tolist()
        det = a * d - b * b
        mu_max = 0.5 * (a + d) + math.sqrt(0.25 * (a - d) ** 2 + b * b)
        # λ_min = det / λ_max, without the cancellation of (a + d)/2 − √…
        if not (mu_max > 0.0 and det > RCOND * mu_max * mu_max):
            return None
        return np.array([[d, -b], [-b, a]]) / det
    mu, U = _eigh(B)
    if not (mu[-1] > 0.0 and mu[0] > RCOND * mu[-1]):
        return None
    return (U / mu).dot(U.T)


def _grad_k1_eig(L2M, dM, dJ, bt, lam, lg, V, Jh, Jwh, vh, lvh, gamma):
    """∇k1 of (2.23) in the eigenbasis, from the pieces _k1_parts_eig already has.

    With v = J#_{Qγ}t, P̂ = I − Ĵ#Ĵ and the derivative of the weighted pseudoinverse (module hints)

        ∂v̂_i = P̂Λ^-γ(Vᵀ∂J_iᵀ B⁻¹t − F∘(Vᵀ∂Q_iV) v̂) − Ĵ# ∂J_i v,   B = J Q_γ⁻¹ Jᵀ,
        ∂k1/∂q_i = 2 v̂ᵀ Y_i v̂ + 2 (Λv̂)ᵀ ∂v̂_i,   Vᵀ∂Q_iV = Y_i + Y_iᵀ,  Y_i = Vᵀ ∂M_i L⁻²M V.

    Every term is a bilinear form in ∂M_i or ∂J_i, so with w = P̂ᵀΛv̂ / λ^γ (elementwise),
    G = F ∘ w v̂ᵀ, H = v̂v̂ᵀ − G − Gᵀ and w₂ = Ĵ#ᵀΛv̂:

        ∂k1/∂q_i = 2 ⟨∂M_i, V H (L⁻²M V)ᵀ⟩ + 2 (B⁻¹t)ᵀ ∂J_i V w − 2 w₂ᵀ ∂J_i v

    (⟨A, B⟩ = Σ A_ab B_ab): a few matrix-vector products for all i at once. ``bt`` = B⁻¹t."""
    n = lam.size
    w2 = Jwh.T.dot(lvh)
    w = (lvh - Jh.T.dot(w2)) / lg  # P̂ᵀΛv̂ / λ^γ, since P̂ᵀ = I − Ĵᵀ Ĵ#ᵀ
    vc = vh[:, None]
    # a[:, None].dot(b[None, :]) = a bᵀ: a k = 1 product, each entry the one product a_i b_j
    G = _dk_ratio(lam, gamma) * w[:, None].dot((vh * (lg / lam))[None, :])  # F ∘ w v̂ᵀ
    H = vc.dot(vc.T) - G - G.T
    ZM = V.dot(H).dot(L2M.dot(V).T)
    # ⟨∂J_i, a bᵀ⟩ = aᵀ ∂J_i b: two (n, m, n)·(n,) products instead of forming the m x n weight
    gJ = _dJ_form(dJ, bt, V.dot(w)) - _dJ_form(dJ, w2, V.dot(vh))
    return 2.0 * (dM.reshape(n, -1).dot(ZM.ravel()) + gJ)


def _dk_ratio(lam, gamma):
    """F_ij / λ_j^(γ−1) of the Daleckii–Krein derivative: (λ_i^γ − λ_j^γ)/(λ_i − λ_j) =
    λ_j^(γ−1) expm1(γx)/expm1(x) with x = ln(λ_i/λ_j), which has no cancellation when λ_i ≈ λ_j;
    the limit γ where λ_i = λ_j."""
    lnl = np.log(lam)
    # x_ii = 1e-200 instead of 0: expm1(γx)/expm1(x) = γx/x there, i.e. the limit γ to 1 ulp,
    # with no 0/0 (the off-diagonal entries are unchanged)
    x = lnl[:, None] - lnl + _tiny_diag(lam.size)
    den = np.expm1(x)
    if np.count_nonzero(den) == den.size:  # distinct eigenvalues: no x_ij = 0 off the diagonal
        return np.expm1(gamma * x) / den
    x = lnl[:, None] - lnl
    return np.divide(np.expm1(gamma * x), np.expm1(x), out=np.full_like(x, gamma),
                     where=x != 0.0)


_TINY: dict = {}


def _tiny_diag(n: int) -> np.ndarray:
    if n not in _TINY:
        _TINY[n] = 1e-200 * np.eye(n)
    return _TINY[n]


_SCALINGS: dict = {}


def _scalings(tau_max):
    """(L⁻¹ 1ᵀ, L⁻² 1ᵀ) for L = diag(τ_max): M * L⁻¹1ᵀ = L⁻¹M, the same products as
    M * (1/τ_max)[:, None] without the broadcast. Kept per τ_max value."""
    key = tau_max.tobytes()
    s = _SCALINGS.get(key)
    if s is None:
        if len(_SCALINGS) > 64:
            _SCALINGS.clear()
        itau = 1.0 / tau_max
        n = itau.size
        s = _SCALINGS[key] = (np.repeat(itau[:, None], n, axis=1),
                              np.repeat((itau * itau)[:, None], n, axis=1))
    return s


def _k1_parts_general(M, J, dM, dJ, t, tau_max, gamma, mode, want_grad=True):
    """_k1_parts for any weight mode, in joint coordinates, on ex01's weighted_pinv."""
    Q = torque_weight(M, tau_max)
    Qg, Winv, dWv = _weight(Q, gamma, mode)
    Jw = weighted_pinv(J, Qg)
    v = Jw @ t
    Qv = Q @ v
    k = float(v @ Qv)
    if not want_grad:
        return k, None, Jw, None
    n = J.shape[1]
    P = np.eye(n) - Jw @ J
    if Winv is None:
        Winv = np.linalg.solve(Qg, np.eye(n))
    L2M = M / np.asarray(tau_max, float)[:, None] ** 2  # L⁻²M
    X = dM @ L2M  # ∂M/∂q_i L⁻²M
    dQ = X + X.transpose(0, 2, 1)  # ∂Q/∂q_i: the two products are transposes of each other
    Gt = Jw.T @ (Qg @ v)  # (JW⁻¹Jᵀ)⁻¹ t
    a = Gt @ dJ  # row i: ∂Jᵀ/∂q_i (JW⁻¹Jᵀ)⁻¹ t
    b = dWv(dQ, v)  # row i: ∂Q_γ/∂q_i v
    c = dJ @ v  # row i: ∂J/∂q_i v
    dv = (a - b) @ (P @ Winv).T - c @ Jw.T  # row i: ∂(J#_{Qγ} t)/∂q_i
    grad = (dQ @ v) @ v + 2.0 * (dv @ Qv)
    return k, grad, Jw, P


def _robot_terms(robot, q, mode="matrix"):
    """M, J, ∂M/∂q and ∂J/∂q at q. For mode "matrix", ∂J/∂q comes as the map u ↦ J̇(q, u):
    column i of J̇(q, u) is (∂J/∂q_i) u, because ∂J_aj/∂q_i = ∂²f_a/∂q_i∂q_j is symmetric in i, j,
    and the eigenbasis form uses ∂J/∂q only in such products (see _dJ_times): three J̇
    evaluations per call of acc_qpp instead of the n of robot.dJ_dq plus the contractions."""
    if mode == "matrix":
        return robot.M(q), robot.J(q), robot.dM_dq(q), functools.partial(robot.Jdot, q)
    return robot.M(q), robot.J(q), robot.dM_dq(q), robot.dJ_dq(q)


def _dJ_form(dJ, a, u) -> np.ndarray:
    """aᵀ (∂J/∂q_i) u for every i, shape (n,) (see _dJ_times)."""
    return a.dot(dJ(u)) if callable(dJ) else dJ.dot(u).dot(a)


def _dJ_times(dJ, u) -> np.ndarray:
    """The (n, m) stack of (∂J/∂q_i) u over i, from ∂J/∂q as an (n, m, n) array or as the map
    u ↦ J̇(q, u) of _robot_terms (whose column i is (∂J/∂q_i) u)."""
    return dJ(u).T if callable(dJ) else dJ.dot(u)


# -- the public functions -----------------------------------------------------------------------
def k1(robot, q, t, gamma, mode="matrix") -> float:
    """Objective k1 = tᵀ J#_{Qγ}ᵀ Q J#_{Qγ} t (2.23): the squared torque norm, normalised by τ_max,
    per unit Cartesian acceleration along the unit tangent ``t`` (Q of 2.16 in the middle, Q_γ of
    2.17 in the pseudoinverse, as written).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> round(k1(r, [np.pi / 4] * 3, [0.6, -0.8], 1.0), 6)
        0.00722
    """
    q = _vector(q, robot.dof, "q")
    t = _tangent(t, robot.m)
    gamma = _scalar(gamma, "gamma")
    M, J = robot.M(q), robot.J(q)
    return _k1_parts(M, J, None, None, t, robot.tau_max, gamma, mode, want_grad=False)[0]


def grad_k1(robot, q, t, gamma, mode="matrix") -> np.ndarray:
    """Exact gradient ∇_q k1 of (2.23), shape (n,), from ∂M/∂q, ∂J/∂q, the derivative of the
    weighted pseudoinverse and (mode "matrix") the Daleckii–Krein derivative of Q_γ:
    ∂k1/∂q_i = vᵀ ∂Q/∂q_i v + 2 (Qv)ᵀ ∂v/∂q_i,  v = J#_{Qγ} t.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> (1e3 * grad_k1(r, [np.pi / 4] * 3, [0.6, -0.8], 1.0)).round(3).tolist()
        [-5.735, -9.991, -5.067]
    """
    q = _vector(q, robot.dof, "q")
    t = _tangent(t, robot.m)
    gamma = _scalar(gamma, "gamma")
    return _k1_parts(*_robot_terms(robot, q, mode), t, robot.tau_max, gamma, mode)[1]


def delta1_bound(task_term, null_grad, delta2, delta1_max) -> float:
    """Largest admissible gain δ1 = min{δ2 ‖task_term‖ / ‖null_grad‖, δ1,max} (2.25).

    ``task_term`` = J#_{Qγ}(x'' − J'q'), ``null_grad`` = (I − J#_{Qγ}J)∇k1, δ2 ∈ [0, 1],
    δ1,max ≥ 0. A zero ``null_grad`` (k1 already stationary in the null space) gives δ1,max.

    Example:
        >>> delta1_bound([3.0, 4.0], [0.0, 1.0], 0.1, 100.0)
        0.5
        >>> delta1_bound([3.0, 4.0], [0.0, 0.0], 0.1, 100.0)
        100.0
    """
    delta2 = _scalar(delta2, "delta2", 0.0, 1.0)
    delta1_max = _scalar(delta1_max, "delta1_max")
    a = _any_vector(task_term, "task_term (J#_Qγ(x'' − J'q') of 2.25)")
    b = _any_vector(null_grad, "null_grad ((I − J#_Qγ J)∇k1 of 2.25)")
    if a.size != b.size:
        raise InputError(f"task_term and null_grad must have the same length n (2.25), got "
                         f"{a.size} and {b.size}", name="null_grad", value=b.size, expected=f"{a.size} entries")
    with np.errstate(over="ignore"):  # an overflowing norm is refused just below
        a, b = math.sqrt(a @ a), math.sqrt(b @ b)
    if not (math.isfinite(a) and math.isfinite(b)):
        raise InputError("task_term and null_grad must be finite vectors (2.25)", name="task_term",
                         expected="finite vectors")
    return _delta1(a, b, delta2, delta1_max)


def _delta1(a: float, b: float, delta2: float, delta1_max: float) -> float:
    """(2.25) from the two norms a = ‖task_term‖, b = ‖null_grad‖, arguments already checked."""
    if b == 0.0 or delta2 * a >= delta1_max * b:  # the second test avoids overflow of a/b
        return delta1_max
    return delta2 * a / b


def acc_qpp(robot, q, qp, x, xp, xpp, t, gamma, delta2, delta1_max, D, Kp, Kd,
            mode="matrix") -> np.ndarray:
    """ACC pseudo-acceleration (2.28), shape (n,):
    q'' = J#_{Qγ}(x'' − J'q' + K_d e' + K_p e) + (I − J#_{Qγ}J) q0'',
    q0'' = −δ1 ∇k1 − D q' (2.24), δ1 at its bound (2.25), e = x − f(q), e' = x' − J q' (2.26).

    ``x, xp, xpp`` are x(s), x'(s), x''(s); ``t`` the unit tangent; ``D`` is n x n, ``Kp`` and
    ``Kd`` m x m (a scalar or a vector of diagonal entries is accepted too).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> q = np.full(3, np.pi / 4); xp = np.array([0.75, -1.0])
        >>> qpp = acc_qpp(r, q, np.zeros(3), r.fk(q), xp, np.zeros(2), xp / 1.25,
        ...               0.8, 0.1, 100.0, 0.5 * np.eye(3), np.eye(2), np.eye(2))
        >>> bool(np.allclose(r.J(q) @ qpp, np.eye(2) @ xp))  # J q'' + J'q' = x'' + Kd e' + Kp e
        True
    """
    n, m = robot.dof, robot.m
    raw = q, qp, x, xp, xpp, t, D, Kp, Kd
    fast, arrs = _acc_arguments(n, m, raw)
    gamma = _scalar(gamma, "gamma")
    delta2 = _scalar(delta2, "delta2", 0.0, 1.0)
    delta1_max = _scalar(delta1_max, "delta1_max")
    try:
        qpp = _acc_qpp_fast(robot, *arrs[:6], gamma, delta2, delta1_max, *arrs[6:], mode)
    except (LabkitError, np.linalg.LinAlgError):
        if fast:
            _acc_inputs(n, m, *raw)  # a bad argument is the better explanation
        raise
    if not math.isfinite(sum(qpp.tolist())):  # a NaN/inf entry makes the sum non-finite
        raise _non_finite_qpp(n, m, raw)
    return qpp


def _acc_arguments(n, m, raw):
    """(fast, arrays) of acc_qpp's arguments. This runs four times per RK4 step: arrays of the
    right shape with a finite q go straight to the computation, and a NaN/inf elsewhere shows
    up as a non-finite q'' (or an error), after which :func:`_non_finite_qpp` names the culprit.
    q's finiteness as a Python sum: q·q would overflow (with a numpy RuntimeWarning) for a
    finite |q| ≳ 1e154, and a Python float sum never warns."""
    arrs = [np.asarray(a, dtype=float) for a in raw]
    fast = [a.shape for a in arrs] == _acc_shapes(n, m) and math.isfinite(sum(arrs[0].tolist()))
    if not fast:
        return False, _acc_inputs(n, m, *raw)
    arrs[5] = _tangent_fast(arrs[5], raw[5], m)
    return True, arrs


def _non_finite_qpp(n, m, raw):
    """The error for a non-finite q'': the argument too large for (2.28), else a singular weight."""
    arrs = _acc_inputs(n, m, *raw)
    names = ("q' (pseudo-velocity)", "x (path point)", "x' (path derivative)",
             "x'' (second path derivative)", "t", "D", "Kp", "Kd")
    for a, name in zip(arrs[1:], names):
        big = float(np.abs(a).max())
        if big > 1e150:  # finite, but (2.28) squares or multiplies it out of the float range
            return InputError(f"{name} has entries as large as {big:.3g}: (2.28) overflows",
                              hint="pass values of a physical size", name=name.split()[0], value=big,
                              expected="values of a physical size")
    return SingularityError("(2.28) gave a non-finite q''", what="Q_γ or J",
                            hint=("the weight Q_γ or J is numerically singular at this q: lower ",
                                  Param("gamma"), " or move away from the singularity"))


_SHAPES: dict = {}


def _acc_shapes(n: int, m: int) -> list:
    """The shapes of (q, q', x, x', x'', t, D, Kp, Kd) for an n-joint arm with an m-D task."""
    if (n, m) not in _SHAPES:
        _SHAPES[n, m] = [(n,), (n,), (m,), (m,), (m,), (m,), (n, n), (m, m), (m, m)]
    return _SHAPES[n, m]


def _tangent_fast(t: np.ndarray, raw, m: int) -> np.ndarray:
    """_tangent for an array already of shape (m,): only the unit-norm test (a NaN fails it)."""
    nt = math.sqrt(t.dot(t))
    if not abs(nt - 1.0) <= UNIT_TOL:
        return _tangent(raw, m)  # raises the InputError that explains it
    return t


def _acc_qpp_fast(robot, q, qp, x, xp, xpp, t, gamma, delta2, delta1_max, D, Kp, Kd, mode):
    """(2.28) on checked arguments (arrays of the right shapes, scalars in range)."""
    M, J, dM, dJ = _robot_terms(robot, q, mode)
    _, grad, Jw, P = _k1_parts(M, J, dM, dJ, t, robot.tau_max, gamma, mode, want_k=False)
    Jpqp = robot.h(q, qp)  # J'q' = J̇(q, q')q' (2.26): h = J̇q̇ of (1.29) with q̇ = q'
    task = Jw.dot(xpp - Jpqp)
    null = P.dot(grad)
    delta1 = _delta1(math.sqrt(task.dot(task)), math.sqrt(null.dot(null)), delta2, delta1_max)
    e = x - robot.fk(q)
    ep = xp - J.dot(qp)
    return task + Jw.dot(Kd.dot(ep) + Kp.dot(e)) - delta1 * null - P.dot(D.dot(qp))


def initial_configuration(robot, q_start, x0, t0, gamma, delta1, D, Kp, Kd, dt=1e-3, eps=1e-3,
                          t_max=20.0, mode="matrix") -> np.ndarray:
    """Preliminary optimisation of the start configuration (2.29), in time, from q_start at rest:
    q̈ = J#_{Qγ}(−J̇q̇ − K_d ẋ + K_p e0) + (I − J#_{Qγ}J)(−δ1 ∇k1 − D q̇), ẋ = J q̇, e0 = x0 − f(q),
    integrated by semi-implicit Euler (q̇ += dt q̈, q += dt q̇). As in the thesis the PD acts on
    −ẋ (the target x0 is fixed) and k1 uses the tangent ``t0`` of the path at s = 0.

    It stops when ‖q̇‖ < eps after the arm has moved (‖q̇‖ ≥ eps once) and the task error
    ‖e0‖ < eps, or at once when the start is already stationary (‖q̇‖ < eps and ‖q̈‖ < eps);
    it returns that q0. Raises InfeasibleError if it has not settled within ``t_max`` seconds and
    DivergenceError if the joint velocity blows up (lower dt or delta1, raise D).

    Two properties of (2.29) as written, worth knowing when you tune it: for γ > 0 the
    projector I − J#_{Qγ}J is oblique (not symmetric), so −δ1(I − J#_{Qγ}J)∇k1 need not descend
    k1, and the rest point satisfies (I − J#_{Qγ}J)∇k1 = 0, which is not a constrained minimum
    of k1 (for γ = 0 it is). And ‖q̇‖ < eps can also hold at a turning point of an under-damped
    self-motion; a larger D avoids that.

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> qs = np.full(3, np.pi / 4); x0 = r.fk(qs)
        >>> q0 = initial_configuration(r, qs, x0, [0.6, -0.8], 0.8, 1e3, 20 * np.eye(3),
        ...                            400 * np.eye(2), 40 * np.eye(2), dt=2e-3)
        >>> bool(np.linalg.norm(r.fk(q0) - x0) < 1e-3)
        True
    """
    n, m = robot.dof, robot.m
    q = _vector(q_start, n, "q_start").copy()
    x0 = _vector(x0, m, "x0 (start point of the path)")
    t0 = _tangent(t0, m)
    gamma = _scalar(gamma, "gamma")
    delta1 = _scalar(delta1, "delta1")
    dt = _scalar(dt, "dt")
    eps = _scalar(eps, "eps")
    t_max = _scalar(t_max, "t_max")
    if dt == 0.0 or eps == 0.0:
        raise InputError(name="dt" if dt == 0.0 else "eps", value=0.0, expected="a positive number")
    D, Kp, Kd = _gain(D, n, "D"), _gain(Kp, m, "Kp"), _gain(Kd, m, "Kd")
    qd_lim = np.asarray(robot.qd_max, float)
    qd_lim = qd_lim[np.isfinite(qd_lim)]
    blowup = max(1e3, 100.0 * float(qd_lim.max())) if qd_lim.size else 1e3
    qd = np.zeros(n)
    moved = False
    steps = int(np.ceil(t_max / dt))
    for k in range(steps + 1):
        M, J, dM, dJ = _robot_terms(robot, q, mode)
        _, grad, Jw, P = _k1_parts(M, J, dM, dJ, t0, robot.tau_max, gamma, mode)
        e0 = x0 - robot.fk(q)
        Jdqd = qd.dot(_dJ_times(dJ, qd))  # J̇q̇
        qdd = Jw @ (-Jdqd - Kd @ (J @ qd) + Kp @ e0) - P @ (delta1 * grad + D @ qd)
        vnorm = float(np.linalg.norm(qd))
        if vnorm < eps and ((moved and np.linalg.norm(e0) < eps) or np.linalg.norm(qdd) < eps):
            return q
        qd += dt * qdd
        q += dt * qd
        vnorm = float(np.linalg.norm(qd))
        if not np.isfinite(vnorm) or vnorm > blowup:
            raise DivergenceError(f"(2.29) diverged after {k * dt:.3g} s (‖q̇‖ = {vnorm:.3g} rad/s)",
                                  hint=("lower ", Param("dt"), " or ", Param("delta1"), ", or raise the damping ",
                                        Param("D")), t=k * dt, q=q.copy(), cause=f"‖q̇‖ = {vnorm:.3g} rad/s")
        moved = moved or vnorm >= eps
    raise InfeasibleError(("(2.29) did not settle within ", Param("t_max", t_max), f" s: ‖q̇‖ = {vnorm:.3g} "
                           f"rad/s is still ≥ eps = {eps:g}"),
                          hint=("raise ", Param("D"), " or ", Param("t_max"), ", or lower ", Param("delta1")),
                          value=vnorm, limit=eps)


def initial_pseudo_velocity(robot, q0, xp0, t0, gamma, delta, mode="matrix") -> np.ndarray:
    """Initial pseudo-velocity (2.30), shape (n,):
    q'(0) = J#_{Qγ}(q0) x'(0) − δ (I − J#_{Qγ}(q0) J(q0)) ∇k1(q0).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> q0 = np.full(3, np.pi / 4); xp0 = np.array([0.75, -1.0])
        >>> qp0 = initial_pseudo_velocity(r, q0, xp0, xp0 / 1.25, 0.8, 10.0)
        >>> bool(np.allclose(r.J(q0) @ qp0, xp0))
        True
    """
    q0 = _vector(q0, robot.dof, "q0")
    xp0 = _vector(xp0, robot.m, "x'(0)")
    t0 = _tangent(t0, robot.m)
    gamma = _scalar(gamma, "gamma")
    delta = _scalar(delta, "delta")
    _, grad, Jw, P = _k1_parts(*_robot_terms(robot, q0, mode), t0, robot.tau_max, gamma, mode)
    return Jw @ xp0 - delta * (P @ grad)
