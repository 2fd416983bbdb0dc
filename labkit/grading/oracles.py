"""The grader's independent copies of the math: each equation computed otherwise than the
reference does, from the robot model and numpy alone, so a property check does not trust the
reference it backs up. Where installed (not in a handout, never to graded code) property checks
also compare with these.

Example:
    >>> import numpy as np
    >>> Q = np.array([[4.0, 1.0], [1.0, 3.0]])
    >>> bool(np.allclose(spd_power(Q, 0.5) @ spd_power(Q, 0.5), Q))
    True
"""
from __future__ import annotations

import contextlib
import numpy as np


def pinv_w(J, W=None) -> np.ndarray:
    """J#_W = W⁻¹Jᵀ(J W⁻¹Jᵀ)⁻¹ (1.12), by two linear solves."""
    WiJt = J.T if W is None else np.linalg.solve(W, J.T)
    return WiJt @ np.linalg.solve(J @ WiJt, np.eye(J.shape[0]))


def spd_power(Q, gamma: float) -> np.ndarray:
    """Q^γ = exp(γ ln Q) (2.17) for symmetric positive definite Q, by eigen-decomposition."""
    w, V = np.linalg.eigh((Q + Q.T) / 2)
    return (V * w**gamma) @ V.T


def torque_weight(M, tau_max) -> np.ndarray:
    """Q = (L⁻¹M)ᵀ(L⁻¹M) with L = diag(τ_max) (2.16)."""
    A = M / np.asarray(tau_max, float)[:, None]
    return A.T @ A


def k_dyn(rob, q, t) -> float:
    """k of (2.14): ‖M J⁺ t‖² with J⁺ from numpy's SVD pseudoinverse."""
    v = rob.M(q) @ (np.linalg.pinv(rob.J(q)) @ t)
    return float(v @ v)


def k1(rob, q, t, gamma) -> float:
    """k1 of (2.23): tᵀ J#_Qγᵀ Q J#_Qγ t."""
    Q = torque_weight(rob.M(q), rob.tau_max)
    v = pinv_w(rob.J(q), spd_power(Q, gamma)) @ t
    return float(v @ Q @ v)


def fd_gradient(f, q, h: float = 1e-6) -> np.ndarray:
    """Central finite-difference gradient of a scalar function."""
    return np.array([(f(q + e) - f(q - e)) / (2 * h) for e in h * np.eye(q.size)])


def kkt(Q, r, A, b):
    """Minimizer of ½xᵀQx + rᵀx s.t. Ax = b (3.1) from the KKT system (3.3)-(3.4), or None when the
    system is singular."""
    n, m = Q.shape[0], A.shape[0]
    K = np.block([[(Q + Q.T) / 2, A.T], [A, np.zeros((m, m))]])
    with contextlib.suppress(np.linalg.LinAlgError):
        return np.linalg.solve(K, np.concatenate([-r, b]))[:n]
    return None


def plus_model(rob, d, T):
    """The k+ quantities of (3.15)-(3.16) from the model at q_k + q̇_k T (S with q̇_k)."""
    qp = d.q + d.qd * T
    Jp = rob.J(qp)
    return rob.M(qp), rob.S(qp, d.qd), rob.g(qp), Jp, (Jp - d.J) @ d.qd / T


def preview_terms(d, xdd_k, xdd_k1, T, Dk, Dk1, wk, wk1, plus):
    """(H, task) of (3.17) / (3.27) written out from the model: H(z) the previewed (damped) torque
    cost up to a constant, task(z) the two task residuals, for z = (q̈_k, q̈_k+1), with the k+
    quantities ``plus`` (M, S, g, J, h) the problem was given."""
    Mp, Sp, gp, Jp, hp = plus
    # τ_k − τ_D,k = M_k q̈_k + n_k + D_k M_k q̇_k and, with q̇_k+1 = q̇_k + T q̈_k,
    # τ_k+1 − τ_D,k+1 = M_k+ q̈_k+1 + (S_k+ + D_k+1 M_k+) q̇_k+1 + g_k+
    Sd = Sp + Dk1 @ Mp
    H = preview_cost_terms(d.M, d.n + Dk @ d.M @ d.qd, Mp, Sd, Sd @ d.qd + gp, T, wk, wk1)
    return H, lambda z: preview_rows(d.J, Jp, d.h, hp, xdd_k, xdd_k1, z)


def preview_cost_terms(Mk, ck, Mkp, Skp, ckp, T, wk, wk1):
    """H2(z) of (3.17) written out from preview_cost's inputs:
    ½(w_k‖M_k q̈_k + c_k‖² + w_k+1‖M_k+ q̈_k+1 + T S_k+ q̈_k + c_k+‖²)."""
    n = Mk.shape[0]

    def H2(z):
        t0 = Mk @ z[:n] + ck
        t1 = Mkp @ z[n:] + T * (Skp @ z[:n]) + ckp
        return 0.5 * (wk * t0 @ t0 + wk1 * t1 @ t1)

    return H2


def preview_rows(Jk, Jkp, hk, hkp, xk, xk1, z):
    """The task rows of (3.21) at z: J_k q̈_k + h_k − ẍ_k and J_k+ q̈_k+1 + (J_k+ − J_k) q̈_k + h_k+ − ẍ_k+1."""
    n = Jk.shape[1]
    a, a1 = z[:n], z[n:]
    return np.concatenate([Jk @ a + hk - xk, Jkp @ a1 + (Jkp - Jk) @ a + hkp - xk1])
