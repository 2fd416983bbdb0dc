"""The right-hand sides of PGV (2.12)-(2.14), WPV (2.15)-(2.17) and ACC (2.23)-(2.28), compiled.

Each kernel computes what its readable solution (``solutions/ex02_pgv.py``, ``ex03_wpv.py``,
``ex04_acc.py``) computes, in the same order of operations where that order matters for
rounding, from the model terms of :mod:`labkit.ch2.fast.chain`. Where the solution raises
(J has lost rank, Q of (2.16) not positive definite, λ^γ out of range, Q.^γ not positive
definite or not differentiable, a non-finite result, x' = 0) the kernel returns a status code
instead (:data:`REASONS`); the integrator then hands the path to the readable solution, which
raises its own error with its own words. Thresholds (RCOND, the λ^γ range) are read from the
solution when a scheme is built, so both decide alike.

Argument packing (few arguments make the Python-to-compiled call cheap):

* ``geo``: the chain (:func:`pack_chain`; :func:`unpack` gives its arrays back), ``ints`` =
  (method, mode, tool link, m);
* ``par``: γ, δ, δ2, δ1,max, RCOND, the λ^γ range, then D (n x n), Kp, Kd (m x m) row by row.
"""
from __future__ import annotations

import math

import numpy as np

from labkit.ch2.fast import chain as C
from labkit.ch2.fast import linalg as la
from labkit.ch2.fast.jit import njit

PGV, WPV, ACC = 1, 2, 3
METHOD_CODES = {"pgv": PGV, "wpv": WPV, "acc": ACC}
MATRIX, ELEMENTWISE = 0, 1
MODE_CODES = {"matrix": MATRIX, "elementwise": ELEMENTWISE}

OK = 0
Q_NOT_PD = 1
POWER = 2
J_SINGULAR = 3
W_NOT_PD = 4
EW_GAMMA0 = 5
EW_OVERFLOW = 6
EW_NOT_PD = 7
EW_SINGULAR = 8
EW_NOT_DIFFERENTIABLE = 9
NONFINITE = 10
TANGENT = 11
EIGEN = 12
DIVERGED = 20
WORKSPACE = 21

#: what each status means (the fallback note says it; the readable solution then says it better)
REASONS = {
    OK: "ok",
    Q_NOT_PD: "Q of (2.16) is not positive definite",
    POWER: "λ^γ of (2.17) out of range or Q_γ numerically singular",
    J_SINGULAR: "J Q_γ⁻¹ Jᵀ is singular (J has lost rank)",
    W_NOT_PD: "the weight is not positive definite (J W⁻¹ Jᵀ has a negative eigenvalue)",
    EW_GAMMA0: "elementwise Q.^γ with γ = 0 is singular",
    EW_OVERFLOW: "elementwise |Q_ij|^γ overflows",
    EW_NOT_PD: "elementwise Q.^γ is not positive definite",
    EW_SINGULAR: "elementwise Q.^γ is numerically singular",
    EW_NOT_DIFFERENTIABLE: "elementwise |Q_ij|^γ with γ < 1 is not differentiable at a zero entry",
    NONFINITE: "the method returned a non-finite value",
    TANGENT: "x'(s) = 0: the tangent t(s) is undefined",
    EIGEN: "the Jacobi eigen-decomposition did not converge",
    DIVERGED: "the joint path became non-finite",
    WORKSPACE: "the task point left the path",
}

#: entries of ``par`` before the gain matrices
N_SCALARS = 7


def pack_chain(ch: C.Chain) -> np.ndarray:
    """The chain's arrays in one flat vector (see :func:`_unpack`)."""
    return np.ascontiguousarray(np.concatenate([
        ch.rot.ravel(), ch.pos.ravel(), ch.axis.ravel(), ch.mass, ch.lever.ravel(),
        ch.inertia.ravel(), ch.tool, ch.armature, ch.tau_max]), dtype=float)


def pack_params(n: int, m: int, gamma, delta, delta2, delta1_max, D, Kp, Kd, rcond, pow_range):
    D, Kp, Kd = (np.asarray(a, float) for a in (D, Kp, Kd))
    return np.ascontiguousarray(np.concatenate([
        [gamma, delta, delta2, delta1_max, rcond, pow_range[0], pow_range[1]],
        D.reshape(n * n), Kp.reshape(m * m), Kd.reshape(m * m)]), dtype=float)


@njit
def unpack(geo, n):
    """The chain's arrays (views of ``geo``), once per compiled call: the kernels pass the tuple."""
    o = 0
    rot = geo[o:o + 9 * n].reshape((n, 3, 3)); o += 9 * n
    pos = geo[o:o + 3 * n].reshape((n, 3)); o += 3 * n
    axis = geo[o:o + 3 * n].reshape((n, 3)); o += 3 * n
    mass = geo[o:o + n]; o += n
    lever = geo[o:o + 3 * n].reshape((n, 3)); o += 3 * n
    inertia = geo[o:o + 9 * n].reshape((n, 3, 3)); o += 9 * n
    tool = geo[o:o + 3]; o += 3
    armature = geo[o:o + n]; o += n
    tau_max = geo[o:o + n]
    return rot, pos, axis, mass, lever, inertia, tool, armature, tau_max


@njit
def model_terms(mdl, tool_link, m, q, x, J, M, dM, Z, J3):
    """Kinematics (x, J, the world axes Z and 3-row Jacobian J3), M and ∂M/∂q (skipped when
    ``dM`` has no rows); ``mdl`` is the chain unpacked by :func:`unpack`."""
    n = q.shape[0]
    rot, pos, axis, mass, lever, inertia, tool, armature, tau_max = mdl
    R = np.empty((n, 3, 3))
    P = np.empty((n, 3))
    xw = np.empty(3)
    C.kinematics(rot, pos, axis, tool, tool_link, q, R, P, Z, xw, J3)
    for a in range(m):
        x[a] = xw[a]
        for j in range(n):
            J[a, j] = J3[a, j]
    S = np.empty((n, 6))
    C.spatial_axes(P, Z, S)
    mc = np.empty(n)
    hc = np.empty((n, 3))
    Ic = np.empty((n, 3, 3))
    C.composite_inertias(mass, lever, inertia, R, P, mc, hc, Ic)
    F = np.empty((n, 6))
    C.inertia_matrix(S, mc, hc, Ic, armature, M, F)
    if dM.shape[0] == n:
        C.inertia_derivative(S, mc, hc, Ic, F, dM)


# -- (1.12): the weighted pseudoinverse, as ex01 computes it ----------------------------------------
@njit
def _spd_inverse_eig(B, rcond, Binv):
    """B⁻¹ of a symmetric m x m matrix from its eigen-decomposition; False when singular in the
    sense of ex01 (λ_min ≤ RCOND λ_max) or not positive."""
    m = B.shape[0]
    mu = np.empty(m)
    U = np.empty((m, m))
    la.jacobi_eigh(B, mu, U)
    if not (mu[m - 1] > 0.0 and mu[0] > rcond * mu[m - 1]):
        return False
    for i in range(m):
        for j in range(m):
            v = 0.0
            for k in range(m):
                v += U[i, k] * U[j, k] / mu[k]
            Binv[i, j] = v
    return True


@njit
def _pinv_of(J, A, neg_tol, rcond, out):
    """J#_W = A (J A)⁻¹ with A = W⁻¹Jᵀ, as ex01: the eigen-decomposition of J A gives both the
    rank test and the inverse; a status. An eigenvalue below ``neg_tol`` λ_max means W is not
    positive definite (−inf: no such test, W = I)."""
    m, n = J.shape
    B = np.empty((m, m))
    la.mm(J, A, B)
    for a in range(m):
        for b in range(a):
            v = 0.5 * (B[a, b] + B[b, a])
            B[a, b] = v
            B[b, a] = v
    mu = np.empty(m)
    U = np.empty((m, m))
    la.jacobi_eigh(B, mu, U)
    if mu[0] < neg_tol * abs(mu[m - 1]):
        return W_NOT_PD
    if not mu[m - 1] > 0.0 or mu[0] <= rcond * mu[m - 1]:
        return J_SINGULAR
    Binv = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            v = 0.0
            for k in range(m):
                v += U[i, k] * U[j, k] / mu[k]
            Binv[i, j] = v
    la.mm(A, Binv, out)
    return OK


@njit
def pinv(J, rcond, out):
    """J# = Jᵀ(JJᵀ)⁻¹, n x m (ex01's weighted_pinv with W = I); a status."""
    m, n = J.shape
    A = np.empty((n, m))
    for i in range(n):
        for a in range(m):
            A[i, a] = J[a, i]
    return _pinv_of(J, A, -math.inf, rcond, out)


@njit
def weighted_pinv(J, W, rcond, out):
    """J#_W = W⁻¹Jᵀ(J W⁻¹ Jᵀ)⁻¹ (1.12), n x m, as ex01: W⁻¹Jᵀ by a solve; a status."""
    m, n = J.shape
    JT = np.empty((n, m))
    for i in range(n):
        for a in range(m):
            JT[i, a] = J[a, i]
    A = np.empty((n, m))
    if not la.lu_solve(W, JT, A):
        return W_NOT_PD
    return _pinv_of(J, A, -1e-8, rcond, out)


# -- (2.16)-(2.17): the weight Q and its power --------------------------------------------------
@njit
def torque_weight(M, tau_max, Q):
    """Q = (L⁻¹M)ᵀ L⁻¹M, L = diag(τ_max) (2.16), symmetrized as ex03's q_gamma does."""
    n = M.shape[0]
    A = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            A[i, j] = M[i, j] / tau_max[i]
    la.mtm(A, A, Q)
    for i in range(n):
        for j in range(i):
            v = 0.5 * (Q[i, j] + Q[j, i])
            Q[i, j] = v
            Q[j, i] = v


@njit
def power_ok(lmin, lmax, g, rcond, pow_lo, pow_hi):
    """ex03's _power_error is None: λ^γ inside the float range and Q_γ not numerically singular."""
    lo = lmin ** g
    hi = lmax ** g
    return lo > rcond * hi and pow_lo < lo and hi < pow_hi


@njit
def elementwise_power(Q, g, rcond, pow_lo, pow_hi, Qg):
    """Q.^γ as sign(Q)|Q|^γ (ex03's elementwise reading of (2.17)) with its checks; a status."""
    n = Q.shape[0]
    if g == 0.0:
        return EW_GAMMA0
    tot = 0.0
    for i in range(n):
        for j in range(n):
            v = Q[i, j]
            a = abs(v) ** g
            Qg[i, j] = a if v > 0.0 else (-a if v < 0.0 else 0.0)
            tot += Qg[i, j]
    if not math.isfinite(tot):
        return EW_OVERFLOW
    L = np.empty((n, n))
    if not la.cholesky(Qg, L):
        return EW_NOT_PD
    piv = L[0, 0]
    dia = Qg[0, 0]
    for i in range(1, n):
        piv = min(piv, L[i, i])
        dia = max(dia, Qg[i, i])
    piv = piv * piv
    if not (piv > rcond * dia and pow_lo < piv and dia < pow_hi):
        return EW_SINGULAR
    return OK


@njit
def q_gamma(Q, g, mode, rcond, pow_lo, pow_hi, Qg):
    """Q_γ = exp(γ ln Q) (2.17) (mode MATRIX) or Q.^γ (ELEMENTWISE), as ex03; a status."""
    n = Q.shape[0]
    if mode == ELEMENTWISE:
        return elementwise_power(Q, g, rcond, pow_lo, pow_hi, Qg)
    lam = np.empty(n)
    V = np.empty((n, n))
    if la.jacobi_eigh(Q, lam, V) > la.JACOBI_SWEEPS:
        return EIGEN
    if not lam[0] > 0.0:
        return Q_NOT_PD
    if g == 0.0:
        for i in range(n):
            for j in range(n):
                Qg[i, j] = 1.0 if i == j else 0.0
        return OK
    if not power_ok(lam[0], lam[n - 1], g, rcond, pow_lo, pow_hi):
        return POWER
    lg = np.empty(n)
    for k in range(n):
        lg[k] = lam[k] ** g
    for i in range(n):
        for j in range(n):
            v = 0.0
            for k in range(n):
                v += V[i, k] * lg[k] * V[j, k]
            Qg[i, j] = v
    return OK


# -- PGV (2.12)-(2.14) --------------------------------------------------------------------------
@njit
def pgv(mdl, ints, par, q, xp, out):
    """q' = J# x' − δ (I − J#J) ∇k (2.12), with ∇k of (2.14) as ex02's _grad_k_dyn."""
    n = q.shape[0]
    tool_link, m = ints[2], ints[3]
    delta, rcond = par[1], par[4]
    # plan's PGV takes t = x'/‖x'‖ at every s, also for δ = 0
    nt = math.sqrt(la.dot(xp, xp))
    if nt < 1e-12:
        return TANGENT
    x = np.empty(m)
    J = np.empty((m, n))
    M = np.empty((n, n))
    Z = np.empty((n, 3))
    J3 = np.empty((3, n))
    dM = np.empty((n if delta != 0.0 else 0, n, n))
    model_terms(mdl, tool_link, m, q, x, J, M, dM, Z, J3)
    Jp = np.empty((n, m))
    st = pinv(J, rcond, Jp)
    if st != OK:
        return st
    if delta == 0.0:
        la.mv(Jp, xp, out)
        return OK
    t = xp / nt
    dJ = np.empty((n, m, n))
    C.jacobian_derivative(Z, J3, tool_link, m, dJ)
    P = np.empty((n, n))
    la.mm(Jp, J, P)
    for i in range(n):
        for j in range(n):
            P[i, j] = (1.0 if i == j else 0.0) - P[i, j]
    v = np.empty(n)
    la.mv(Jp, t, v)
    u = np.empty(n)
    la.mv(M, v, u)
    Gt = np.empty(m)
    la.mtv(Jp, v, Gt)
    Mu = np.empty(n)
    la.mv(M, u, Mu)
    grad = np.empty(n)
    a = np.empty(n)
    c = np.empty(m)
    dv = np.empty(n)
    for i in range(n):
        # a_i = ∂Jᵀ/∂q_i (JJᵀ)⁻¹ t, c_i = ∂J/∂q_i v, dv_i = P a_i − J# c_i
        for k in range(n):
            s = 0.0
            for mm_ in range(m):
                s += dJ[i, mm_, k] * Gt[mm_]
            a[k] = s
        for mm_ in range(m):
            s = 0.0
            for k in range(n):
                s += dJ[i, mm_, k] * v[k]
            c[mm_] = s
        for k in range(n):
            s = 0.0
            for l in range(n):
                s += a[l] * P[k, l]
            for mm_ in range(m):
                s -= c[mm_] * Jp[k, mm_]
            dv[k] = s
        # 2 ((∂M/∂q_i v)ᵀ u + dv_iᵀ M u)
        s1 = 0.0
        for k in range(n):
            dMv = 0.0
            for l in range(n):
                dMv += dM[i, k, l] * v[l]
            s1 += dMv * u[k]
        grad[i] = 2.0 * (s1 + la.dot(dv, Mu))
    Pg = np.empty(n)
    la.mv(P, grad, Pg)
    la.mv(Jp, xp, out)
    for i in range(n):
        out[i] -= delta * Pg[i]
    return OK


# -- WPV (2.15)-(2.17) --------------------------------------------------------------------------
@njit
def wpv(mdl, ints, par, q, xp, out):
    """q' = J#_{Qγ} x' (2.15), Q of (2.16), Q_γ of (2.17), as ex03's wpv_qp."""
    n = q.shape[0]
    mode, tool_link, m = ints[1], ints[2], ints[3]
    gamma, rcond, pow_lo, pow_hi = par[0], par[4], par[5], par[6]
    tau_max = mdl[8]
    x = np.empty(m)
    J = np.empty((m, n))
    M = np.empty((n, n))
    dM = np.empty((0, n, n))
    Z = np.empty((n, 3))
    J3 = np.empty((3, n))
    model_terms(mdl, tool_link, m, q, x, J, M, dM, Z, J3)
    Q = np.empty((n, n))
    torque_weight(M, tau_max, Q)
    W = np.empty((n, n))
    st = q_gamma(Q, gamma, mode, rcond, pow_lo, pow_hi, W)
    if st != OK:
        return st
    Jw = np.empty((n, m))
    st = weighted_pinv(J, W, rcond, Jw)
    if st != OK:
        return st
    la.mv(Jw, xp, out)
    return OK


# -- ACC (2.23)-(2.28) --------------------------------------------------------------------------
@njit
def _dk_ratio(lam, g, F):
    """F_ij / λ_j^(γ−1) of the Daleckii–Krein derivative of Q_γ: (λ_i^γ − λ_j^γ)/(λ_i − λ_j)
    over λ_j^(γ−1) = expm1(γx)/expm1(x), x = ln(λ_i/λ_j) (no cancellation when λ_i ≈ λ_j), γ
    where x = 0."""
    n = lam.shape[0]
    lnl = np.empty(n)
    for i in range(n):
        lnl[i] = math.log(lam[i])
    for i in range(n):
        for j in range(n):
            x = lnl[i] - lnl[j]
            F[i, j] = g if (i == j or x == 0.0) else math.expm1(g * x) / math.expm1(x)


@njit
def _k1_matrix(mdl, tool_link, m, q, t, g, rcond, pow_lo, pow_hi, M, J, dM, Z, J3, Jw, P, grad):
    """J#_{Qγ}, P = I − J#_{Qγ}J and ∇k1 of (2.23) for the matrix power, in the eigenbasis of
    Q = V diag(λ) Vᵀ, as ex04's _k1_parts_eig and _grad_k1_eig; a status."""
    n = q.shape[0]
    tau_max = mdl[8]
    A = np.empty((n, n))
    L2M = np.empty((n, n))
    for i in range(n):
        it = 1.0 / tau_max[i]
        for j in range(n):
            A[i, j] = M[i, j] * it
            L2M[i, j] = M[i, j] * (it * it)
    Q = np.empty((n, n))
    la.mtm(A, A, Q)
    lam = np.empty(n)
    V = np.empty((n, n))
    if la.jacobi_eigh(Q, lam, V) > la.JACOBI_SWEEPS:
        return EIGEN
    if not lam[0] > 0.0:
        return Q_NOT_PD
    if not power_ok(lam[0], lam[n - 1], g, rcond, pow_lo, pow_hi):
        return POWER
    lg = np.empty(n)
    for i in range(n):
        lg[i] = lam[i] ** g
    Jh = np.empty((m, n))
    la.mm(J, V, Jh)
    Jhs = np.empty((m, n))
    for a in range(m):
        for i in range(n):
            Jhs[a, i] = Jh[a, i] / lg[i]
    B = np.empty((m, m))
    la.mmt(Jhs, Jh, B)
    Binv = np.empty((m, m))
    if m == 2:
        a_, b_, d_ = B[0, 0], B[0, 1], B[1, 1]
        det = a_ * d_ - b_ * b_
        mu_max = 0.5 * (a_ + d_) + math.sqrt(0.25 * (a_ - d_) ** 2 + b_ * b_)
        if not (mu_max > 0.0 and det > rcond * mu_max * mu_max):
            return J_SINGULAR
        Binv[0, 0] = d_ / det
        Binv[0, 1] = -b_ / det
        Binv[1, 0] = -b_ / det
        Binv[1, 1] = a_ / det
    elif not _spd_inverse_eig(B, rcond, Binv):
        return J_SINGULAR
    Jwh = np.empty((n, m))  # Vᵀ J#_{Qγ}
    la.mtm(Jhs, Binv, Jwh)
    la.mm(V, Jwh, Jw)
    bt = np.empty(m)
    la.mv(Binv, t, bt)
    vh = np.empty(n)
    la.mtv(Jhs, bt, vh)
    lvh = np.empty(n)
    for i in range(n):
        lvh[i] = lam[i] * vh[i]
    la.mm(Jw, J, P)
    for i in range(n):
        for j in range(n):
            P[i, j] = (1.0 if i == j else 0.0) - P[i, j]
    # ∇k1 (ex04's _grad_k1_eig): 2 ⟨∂M_i, V H (L⁻²M V)ᵀ⟩ + 2 (B⁻¹t)ᵀ ∂J_i V w − 2 w₂ᵀ ∂J_i v
    w2 = np.empty(m)
    la.mtv(Jwh, lvh, w2)
    w = np.empty(n)
    la.mtv(Jh, w2, w)
    for i in range(n):
        w[i] = (lvh[i] - w[i]) / lg[i]
    F = np.empty((n, n))
    _dk_ratio(lam, g, F)
    H = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            H[i, j] = vh[i] * vh[j]
    for i in range(n):
        for j in range(n):
            G = F[i, j] * (w[i] * (vh[j] * (lg[j] / lam[j])))
            H[i, j] -= G
            H[j, i] -= G
    VH = np.empty((n, n))
    la.mm(V, H, VH)
    LV = np.empty((n, n))
    la.mm(L2M, V, LV)
    ZM = np.empty((n, n))
    la.mmt(VH, LV, ZM)
    Vw = np.empty(n)
    la.mv(V, w, Vw)
    Vv = np.empty(n)
    la.mv(V, vh, Vv)
    Jd1 = np.empty((m, n))
    C.jacobian_rate(Z, J3, tool_link, m, Vw, Jd1)
    Jd2 = np.empty((m, n))
    C.jacobian_rate(Z, J3, tool_link, m, Vv, Jd2)
    for i in range(n):
        s = 0.0
        for a in range(n):
            for b in range(n):
                s += dM[i, a, b] * ZM[a, b]
        gJ = 0.0
        for a in range(m):
            gJ += bt[a] * Jd1[a, i] - w2[a] * Jd2[a, i]
        grad[i] = 2.0 * (s + gJ)
    return OK


@njit
def _k1_general(mdl, tool_link, m, q, t, g, rcond, pow_lo, pow_hi, M, J, dM, Z, J3, Jw, P, grad):
    """J#_{Qγ}, P and ∇k1 of (2.23) for the elementwise power Q.^γ, in joint coordinates, as
    ex04's _k1_parts_general; a status."""
    n = q.shape[0]
    tau_max = mdl[8]
    Q = np.empty((n, n))
    A = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            A[i, j] = M[i, j] / tau_max[i]
    la.mtm(A, A, Q)  # ex04 weighs with this Q; q_gamma symmetrizes its own copy
    Qs = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            Qs[i, j] = 0.5 * (Q[i, j] + Q[j, i])
    Qg = np.empty((n, n))
    st = elementwise_power(Qs, g, rcond, pow_lo, pow_hi, Qg)
    if st != OK:
        return st
    fac = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            a = abs(Q[i, j])
            if a == 0.0:
                if g < 1.0:
                    return EW_NOT_DIFFERENTIABLE
                fac[i, j] = g * (0.0 if g > 1.0 else 1.0)
            else:
                fac[i, j] = g * a ** (g - 1.0)
    st = weighted_pinv(J, Qg, rcond, Jw)
    if st != OK:
        return st
    v = np.empty(n)
    la.mv(Jw, t, v)
    Qv = np.empty(n)
    la.mv(Q, v, Qv)
    la.mm(Jw, J, P)
    for i in range(n):
        for j in range(n):
            P[i, j] = (1.0 if i == j else 0.0) - P[i, j]
    eye = np.eye(n)
    Winv = np.empty((n, n))
    if not la.lu_solve(Qg, eye, Winv):
        return EW_NOT_PD
    PW = np.empty((n, n))
    la.mm(P, Winv, PW)
    L2M = np.empty((n, n))
    for i in range(n):
        t2 = tau_max[i] ** 2
        for j in range(n):
            L2M[i, j] = M[i, j] / t2
    Qgv = np.empty(n)
    la.mv(Qg, v, Qgv)
    Gt = np.empty(m)
    la.mtv(Jw, Qgv, Gt)
    dJ = np.empty((n, m, n))
    C.jacobian_derivative(Z, J3, tool_link, m, dJ)
    X = np.empty((n, n))
    dQ = np.empty((n, n))
    ab = np.empty(n)
    c = np.empty(m)
    dv = np.empty(n)
    dQv = np.empty(n)
    for i in range(n):
        la.mm(dM[i], L2M, X)
        for a in range(n):
            for b in range(n):
                dQ[a, b] = X[a, b] + X[b, a]
        # a_i − b_i: ∂Jᵀ/∂q_i (JW⁻¹Jᵀ)⁻¹ t − ∂Q_γ/∂q_i v
        for k in range(n):
            s = 0.0
            for mm_ in range(m):
                s += Gt[mm_] * dJ[i, mm_, k]
            bk = 0.0
            for l in range(n):
                bk += fac[k, l] * dQ[k, l] * v[l]
            ab[k] = s - bk
        for mm_ in range(m):
            s = 0.0
            for k in range(n):
                s += dJ[i, mm_, k] * v[k]
            c[mm_] = s
        for k in range(n):
            s = 0.0
            for l in range(n):
                s += ab[l] * PW[k, l]
            for mm_ in range(m):
                s -= c[mm_] * Jw[k, mm_]
            dv[k] = s
        la.mv(dQ, v, dQv)
        grad[i] = la.dot(dQv, v) + 2.0 * la.dot(dv, Qv)
    return OK


@njit
def acc(mdl, ints, par, q, qp, x, xp, xpp, out):
    """q'' = J#_{Qγ}(x'' − J'q' + K_d e' + K_p e) + (I − J#_{Qγ}J)(−δ1∇k1 − D q') (2.24)-(2.28),
    δ1 at its bound (2.25), as ex04's acc_qpp; a status."""
    n = q.shape[0]
    mode, tool_link, m = ints[1], ints[2], ints[3]
    g, d2, d1max = par[0], par[2], par[3]
    rcond, pow_lo, pow_hi = par[4], par[5], par[6]
    o = N_SCALARS
    D = par[o:o + n * n].reshape((n, n)); o += n * n
    Kp = par[o:o + m * m].reshape((m, m)); o += m * m
    Kd = par[o:o + m * m].reshape((m, m))
    nt = math.sqrt(la.dot(xp, xp))
    if nt < 1e-12:
        return TANGENT
    t = xp / nt
    fq = np.empty(m)
    J = np.empty((m, n))
    M = np.empty((n, n))
    dM = np.empty((n, n, n))
    Z = np.empty((n, 3))
    J3 = np.empty((3, n))
    model_terms(mdl, tool_link, m, q, fq, J, M, dM, Z, J3)
    Jw = np.empty((n, m))
    P = np.empty((n, n))
    grad = np.empty(n)
    if mode == MATRIX:
        st = _k1_matrix(mdl, tool_link, m, q, t, g, rcond, pow_lo, pow_hi, M, J, dM, Z, J3, Jw, P, grad)
    else:
        st = _k1_general(mdl, tool_link, m, q, t, g, rcond, pow_lo, pow_hi, M, J, dM, Z, J3, Jw, P, grad)
    if st != OK:
        return st
    # J'q' = J̇(q, q')q' (2.26)
    Jd = np.empty((m, n))
    C.jacobian_rate(Z, J3, tool_link, m, qp, Jd)
    r = np.empty(m)
    for a in range(m):
        s = 0.0
        for j in range(n):
            s += Jd[a, j] * qp[j]
        r[a] = xpp[a] - s
    task = np.empty(n)
    la.mv(Jw, r, task)
    null = np.empty(n)
    la.mv(P, grad, null)
    na = math.sqrt(la.dot(task, task))
    nb = math.sqrt(la.dot(null, null))
    # (2.25), as ex04's _delta1
    if nb == 0.0 or d2 * na >= d1max * nb:
        d1 = d1max
    else:
        d1 = d2 * na / nb
    e = np.empty(m)
    ep = np.empty(m)
    for a in range(m):
        e[a] = x[a] - fq[a]
        s = 0.0
        for j in range(n):
            s += J[a, j] * qp[j]
        ep[a] = xp[a] - s
    pd = np.empty(m)
    for a in range(m):
        s = 0.0
        for b in range(m):
            s += Kd[a, b] * ep[b] + Kp[a, b] * e[b]
        pd[a] = s
    Jpd = np.empty(n)
    la.mv(Jw, pd, Jpd)
    Dq = np.empty(n)
    la.mv(D, qp, Dq)
    PD = np.empty(n)
    la.mv(P, Dq, PD)
    tot = 0.0
    for i in range(n):
        out[i] = task[i] + Jpd[i] - d1 * null[i] - PD[i]
        tot += out[i]
    if not math.isfinite(tot):
        return NONFINITE
    return OK


@njit
def first_order_rhs(mdl, ints, par, q, xp, out):
    """q' of PGV or WPV (the first-order loop compiles only these two); a status."""
    if ints[0] == PGV:
        return pgv(mdl, ints, par, q, xp, out)
    return wpv(mdl, ints, par, q, xp, out)


@njit
def rhs(mdl, ints, par, q, qp, x, xp, xpp, out):
    """The scheme's right-hand side: q' (PGV, WPV; ``qp``, ``x``, ``xpp`` unused) or q'' (ACC)
    at one point of the path; a status. ``mdl`` is the chain unpacked by :func:`unpack`."""
    method = ints[0]
    if method == PGV:
        return pgv(mdl, ints, par, q, xp, out)
    if method == WPV:
        return wpv(mdl, ints, par, q, xp, out)
    return acc(mdl, ints, par, q, qp, x, xp, xpp, out)


@njit
def rhs_packed(geo, ints, par, q, qp, x, xp, xpp, out):
    """:func:`rhs` on the packed chain (one call from Python)."""
    return rhs(unpack(geo, q.shape[0]), ints, par, q, qp, x, xp, xpp, out)
