"""The RK4 loops of labkit.ch2.joint_path over the solutions' own PGV, WPV and ACC, compiled with them
and :mod:`labkit.ch2.fast.chain` by :func:`labkit.jit.as_written` (the names imported below are their
compiled versions there); a right-hand side calls the solution's function of arrays with the chain's
model terms, as the robot-facing wrappers do with ``robot``. The loops take the steps, stage points,
updates and checks of ``integrate_first_order`` / ``integrate_second_order``, on the path sampled
before (``G``, ``H``, ``E``: x, x', x'' at the grid, half steps and step ends, (N, 3, m) each), and
return (status, k): OK, DIVERGED or WORKSPACE and the step; ``at[0]`` is the step a raised error stopped.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from labkit.ch2.fast.chain import model_terms, task_point, unpack
from labkit.solutions.ex02_pgv import pgv
from labkit.solutions.ex03_wpv import wpv
from labkit.solutions.ex04_acc import acc

OK, DIVERGED, WORKSPACE = 0, 1, 2
PGV, WPV, ACC = 1, 2, 3


class Params(NamedTuple):
    """A method and its parameters, as the solutions' functions take them."""

    method: int
    mode: str
    gamma: float
    delta: float
    delta2: float
    delta1_max: float
    D: np.ndarray
    Kp: np.ndarray
    Kd: np.ndarray


def velocity(ch, par, q, xp):
    """q' of PGV (2.12) or WPV (2.15) at q, for the path derivative x'(s)."""
    x, J, M, dM, dJ = model_terms(ch, q)
    if par.method == PGV:
        return pgv(M, J, dM, dJ, xp, xp / np.linalg.norm(xp), par.delta)
    return wpv(M, J, ch.tau_max, xp, par.gamma, par.mode)


def acceleration(ch, par, q, qp, x, xp, xpp):
    """q'' of ACC (2.28) at (q, q'), for the path point x(s) and its derivatives."""
    f, J, M, dM, dJ = model_terms(ch, q)
    Jpqp = (qp @ dJ.reshape(ch.n, ch.m * ch.n)).reshape(ch.m, ch.n) @ qp  # J'q' = Σ_r q'_r ∂J/∂q_r q' (2.26)
    return acc(M, J, dM, dJ, ch.tau_max, f, Jpqp, qp, x, xp, xpp, xp / np.linalg.norm(xp), par.gamma,
               par.delta2, par.delta1_max, par.D, par.Kp, par.Kd, par.mode)


def rhs(ch, par, q, qp, x, xp, xpp):
    """The method's right-hand side: q' (PGV, WPV; ``qp`` and ``x``, ``xpp`` unused) or q'' (ACC)."""
    if par.method == ACC:
        return acceleration(ch, par, q, qp, x, xp, xpp)
    return velocity(ch, par, q, xp)


def rhs_packed(geo, tool_link, pf, method, elementwise, q, qp, x, xp, xpp):
    """:func:`rhs` with the chain packed (``chain.pack``) and the parameters in one vector (γ, δ,
    δ2, δ1,max, then D, Kp, Kd row by row): the arguments of one call from Python."""
    n, m = q.size, x.size
    D, Kp, Kd = pf[4:4 + n * n], pf[4 + n * n:4 + n * n + m * m], pf[4 + n * n + m * m:]
    par = Params(method, "elementwise" if elementwise else "matrix", pf[0], pf[1], pf[2], pf[3], D.reshape((n, n)),
                 Kp.reshape((m, m)), Kd.reshape((m, m)))
    return rhs(unpack(geo, n, m, tool_link), par, q, qp, x, xp, xpp)


def _finite(v):
    return np.isfinite(v @ v)  # one dot product: a NaN, an inf or an overflow makes it not


def _off_path(ch, q, x, limit, worst):
    """The task error at this sample against ``limit``; ``worst[0]`` keeps the largest one."""
    e = x - task_point(ch, q)
    d = np.sqrt(e @ e)
    if d > worst[0]:
        worst[0] = d
    return d > limit


def first_order(ch, par, q0, h, G, H, E, check, xs, limit, Q, QP, worst, at):
    """q' = f(s, q) by RK4 from q(0) = q0 (PGV, WPV); fills Q, QP (N+1 rows). Returns (status, k)."""
    N = Q.shape[0] - 1
    h2, h6 = 0.5 * h, h / 6.0
    q = q0.copy()
    Q[0] = q
    k1 = velocity(ch, par, q, G[0, 1])
    for k in range(N):
        at[0] = k
        if not _finite(k1):
            return DIVERGED, k
        QP[k] = k1
        k2 = velocity(ch, par, q + h2 * k1, H[k, 1])
        k3 = velocity(ch, par, q + h2 * k2, H[k, 1])
        k4 = velocity(ch, par, q + h * k3, E[k, 1])
        q = q + h6 * (k1 + 2.0 * (k2 + k3) + k4)
        if not _finite(q):
            return DIVERGED, k
        Q[k + 1] = q
        if check and _off_path(ch, q, xs[k + 1], limit, worst):
            return WORKSPACE, k + 1
        at[0] = k + 1
        k1 = velocity(ch, par, q, G[k + 1, 1])
    if not _finite(k1):
        return DIVERGED, N
    QP[N] = k1
    return OK, N


def second_order(ch, par, q0, qp0, h, G, H, E, check, xs, limit, Q, QP, QPP, worst, at):
    """q'' = f(s, q, q') by RK4 from (q0, q'0) (ACC); fills Q, QP, QPP (N+1 rows); returns (status, k)."""
    N = Q.shape[0] - 1
    h2, h6 = 0.5 * h, h / 6.0
    q, v = q0.copy(), qp0.copy()
    Q[0], QP[0] = q, v
    a1 = acceleration(ch, par, q, v, G[0, 0], G[0, 1], G[0, 2])
    for k in range(N):
        at[0] = k
        if not _finite(a1):
            return DIVERGED, k
        QPP[k] = a1
        v2 = v + h2 * a1
        a2 = acceleration(ch, par, q + h2 * v, v2, H[k, 0], H[k, 1], H[k, 2])
        v3 = v + h2 * a2
        a3 = acceleration(ch, par, q + h2 * v2, v3, H[k, 0], H[k, 1], H[k, 2])
        v4 = v + h * a3
        a4 = acceleration(ch, par, q + h * v3, v4, E[k, 0], E[k, 1], E[k, 2])
        q = q + h6 * (v + 2.0 * (v2 + v3) + v4)
        v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4)
        if not (_finite(q) and _finite(v)):
            return DIVERGED, k
        Q[k + 1], QP[k + 1] = q, v
        if check and _off_path(ch, q, xs[k + 1], limit, worst):
            return WORKSPACE, k + 1
        at[0] = k + 1
        a1 = acceleration(ch, par, q, v, G[k + 1, 0], G[k + 1, 1], G[k + 1, 2])
    if not _finite(a1):
        return DIVERGED, N
    QPP[N] = a1
    return OK, N


def rhs_repeat(ch, par, Qs, QPs, Xs, out):
    """The right-hand side at every row of Qs / QPs / Xs ((R, 3, m): x, x', x''), in one call:
    the cost of the method itself, without the Python call (``labkit bench``)."""
    for r in range(Qs.shape[0]):
        out[r] = rhs(ch, par, Qs[r], QPs[r], Xs[r, 0], Xs[r, 1], Xs[r, 2])
