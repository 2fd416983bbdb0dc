"""The RK4 loops of labkit.ch2.joint_path, compiled, over a compiled right-hand side.

The same steps in the same order as ``integrate_first_order`` / ``integrate_second_order``
(stage points s_k, s_k + Δs/2, s_k + Δs; the same update expressions, so the same rounding), the
same checks after every step (a non-finite state; the task error ‖x(s) − f(q(s))‖ against
‖e(0)‖ + tol at every sample). The path is sampled before the loop: x, x', x'' at the grid, at
the half steps and at the step ends (``G``, ``H``, ``E``, each (N, 3, m) with rows x, x', x'').

A loop returns (status, k): status OK, a kernel status of :mod:`labkit.ch2.fast.kernels`, or
DIVERGED / WORKSPACE; k the step where it stopped. It never raises: the caller hands a failed
path to the readable integrator, whose errors say what happened.
"""
from __future__ import annotations

import math

import numpy as np

from labkit.ch2.fast import chain as C
from labkit.ch2.fast import kernels as K
from labkit.ch2.fast.jit import njit


@njit
def _task_error(mdl, tool_link, m, q, xs):
    n = q.shape[0]
    rot, pos, axis, mass, lever, inertia, tool, armature, tau_max = mdl
    R = np.empty((n, 3, 3))
    P = np.empty((n, 3))
    Z = np.empty((n, 3))
    xw = np.empty(3)
    J3 = np.empty((3, n))
    C.kinematics(rot, pos, axis, tool, tool_link, q, R, P, Z, xw, J3)
    d = 0.0
    for a in range(m):
        e = xs[a] - xw[a]
        d += e * e
    return math.sqrt(d)


@njit
def _finite_dot(v):
    """v·v is finite (a NaN or inf entry, or an overflow, makes it not), as joint_path's _bad."""
    s = 0.0
    for i in range(v.shape[0]):
        s += v[i] * v[i]
    return math.isfinite(s)


@njit
def first_order(geo, ints, par, q0, h, G, H, E, check, xs, limit, Q, QP, worst):
    """q' = f(s, q) by RK4 from q(0) = q0 (PGV, WPV); fills Q, QP (N+1 rows); worst[0] = the
    largest task error seen. Returns (status, k)."""
    n = q0.shape[0]
    mdl = K.unpack(geo, n)
    N = Q.shape[0] - 1
    m = ints[3]
    h2 = 0.5 * h
    h6 = h / 6.0
    tool_link = ints[2]
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    y = np.empty(n)
    q = q0.copy()
    Q[0] = q
    st = K.first_order_rhs(mdl, ints, par, q, G[0, 1], k1)
    if st != K.OK:
        return st, 0
    for k in range(N):
        if not _finite_dot(k1):
            return K.DIVERGED, k
        QP[k] = k1
        for i in range(n):
            y[i] = q[i] + h2 * k1[i]
        st = K.first_order_rhs(mdl, ints, par, y, H[k, 1], k2)
        if st != K.OK:
            return st, k
        for i in range(n):
            y[i] = q[i] + h2 * k2[i]
        st = K.first_order_rhs(mdl, ints, par, y, H[k, 1], k3)
        if st != K.OK:
            return st, k
        for i in range(n):
            y[i] = q[i] + h * k3[i]
        st = K.first_order_rhs(mdl, ints, par, y, E[k, 1], k4)
        if st != K.OK:
            return st, k
        for i in range(n):
            q[i] = q[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        if not _finite_dot(q):
            return K.DIVERGED, k
        Q[k + 1] = q
        if check:
            d = _task_error(mdl, tool_link, m, q, xs[k + 1])
            if d > worst[0]:
                worst[0] = d
                if d > limit:
                    return K.WORKSPACE, k + 1
        st = K.first_order_rhs(mdl, ints, par, q, G[k + 1, 1], k1)
        if st != K.OK:
            return st, k + 1
    if not _finite_dot(k1):
        return K.DIVERGED, N
    QP[N] = k1
    return K.OK, N


@njit
def second_order(geo, ints, par, q0, qp0, h, G, H, E, check, xs, limit, Q, QP, QPP, worst):
    """q'' = f(s, q, q') by RK4 from (q0, q'0) (ACC); fills Q, QP, QPP (N+1 rows); worst[0] =
    the largest task error seen. Returns (status, k)."""
    n = q0.shape[0]
    mdl = K.unpack(geo, n)
    N = Q.shape[0] - 1
    m = ints[3]
    tool_link = ints[2]
    h2 = 0.5 * h
    h6 = h / 6.0
    a1 = np.empty(n)
    a2 = np.empty(n)
    a3 = np.empty(n)
    a4 = np.empty(n)
    v2 = np.empty(n)
    v3 = np.empty(n)
    v4 = np.empty(n)
    y = np.empty(n)
    q = q0.copy()
    v = qp0.copy()
    Q[0] = q
    QP[0] = v
    st = K.acc(mdl, ints, par, q, v, G[0, 0], G[0, 1], G[0, 2], a1)
    if st != K.OK:
        return st, 0
    for k in range(N):
        if not _finite_dot(a1):
            return K.DIVERGED, k
        QPP[k] = a1
        for i in range(n):
            v2[i] = v[i] + h2 * a1[i]
            y[i] = q[i] + h2 * v[i]
        st = K.acc(mdl, ints, par, y, v2, H[k, 0], H[k, 1], H[k, 2], a2)
        if st != K.OK:
            return st, k
        for i in range(n):
            v3[i] = v[i] + h2 * a2[i]
            y[i] = q[i] + h2 * v2[i]
        st = K.acc(mdl, ints, par, y, v3, H[k, 0], H[k, 1], H[k, 2], a3)
        if st != K.OK:
            return st, k
        for i in range(n):
            v4[i] = v[i] + h * a3[i]
            y[i] = q[i] + h * v3[i]
        st = K.acc(mdl, ints, par, y, v4, E[k, 0], E[k, 1], E[k, 2], a4)
        if st != K.OK:
            return st, k
        for i in range(n):
            q[i] = q[i] + h6 * (v[i] + 2.0 * (v2[i] + v3[i]) + v4[i])
            v[i] = v[i] + h6 * (a1[i] + 2.0 * (a2[i] + a3[i]) + a4[i])
        if not (_finite_dot(q) and _finite_dot(v)):
            return K.DIVERGED, k
        Q[k + 1] = q
        QP[k + 1] = v
        if check:
            d = _task_error(mdl, tool_link, m, q, xs[k + 1])
            if d > worst[0]:
                worst[0] = d
                if d > limit:
                    return K.WORKSPACE, k + 1
        st = K.acc(mdl, ints, par, q, v, G[k + 1, 0], G[k + 1, 1], G[k + 1, 2], a1)
        if st != K.OK:
            return st, k + 1
    if not _finite_dot(a1):
        return K.DIVERGED, N
    QPP[N] = a1
    return K.OK, N


@njit
def rhs_repeat(geo, ints, par, Qs, QPs, Xs, out):
    """The right-hand side at every row of Qs / QPs / Xs ((R, 3, m): x, x', x''), in one call:
    the cost of the method itself, without the Python call (``labkit bench``). Returns the
    number of calls that did not return OK."""
    bad = 0
    mdl = K.unpack(geo, Qs.shape[1])
    for r in range(Qs.shape[0]):
        if K.rhs(mdl, ints, par, Qs[r], QPs[r], Xs[r, 0], Xs[r, 1], Xs[r, 2], out[r]) != K.OK:
            bad += 1
    return bad
