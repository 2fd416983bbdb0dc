"""The phase plane (s, ṡ) (Sec. 2.2, Fig. 2.1): a, b, c of (2.3)-(2.4), MVC_t (2.5)-(2.6), MVC_v (2.7)-(2.8)."""
from __future__ import annotations

import numpy as np
import toppra.algorithm as ta
import toppra.constraint as tc
from toppra.constants import CVXPY_MAXX

from labkit.ch2.topp.constraints import constraints, inv_dyn

_CAP_X = float(CVXPY_MAXX)  # toppra's feasible sets stop at x = ṡ² = 1e4 (ṡ = 100)
_UNBOUNDED_X = 1e12  # ṡ = 1e6


def mvc_velocity(qp: np.ndarray, qd_lim: np.ndarray) -> np.ndarray:
    """MVC_v(s) = min_i q̇_i^max / |q_i'(s)| (2.7)-(2.8); inf where q' = 0.

    Example:
        >>> mvc_velocity(np.array([[1.0, -4.0], [0.0, 0.0]]), np.array([2.0, 2.0])).tolist()
        [0.5, inf]
    """
    with np.errstate(divide="ignore"):
        r = np.asarray(qd_lim, float)[None, :] / np.abs(np.atleast_2d(qp))
    return r.min(axis=1)


def abc(robot, path, s):
    """Coefficients of τ(s) = a(s) s̈ + b(s) ṡ² + c(s) (2.3)-(2.4) at the points s, by RNEA
    the way toppra builds them: c = ID(q, 0, 0), a = ID(q, 0, q') − c, b = ID(q, q', q'') − c."""
    q, qp, qpp = path(s), path(s, 1), path(s, 2)
    z = np.zeros(q.shape[1])
    rnea = inv_dyn(robot)
    c = np.array([rnea(q[k], z, z) for k in range(len(s))])
    a = np.array([rnea(q[k], z, qp[k]) for k in range(len(s))]) - c
    b = np.array([rnea(q[k], qp[k], qpp[k]) for k in range(len(s))]) - c
    return a, b, c


def mvc_torque(a, b, c, tau_lim, return_pair=False):
    """Torque MVC_t(s) of (2.5)-(2.6) in closed form from the coefficients a, b, c (N, n): with x = ṡ²
    joint i bounds s̈ between the lines α_i(x), β_i(x) (2.6), so MVC_t is the smallest crossing of
    α_i(x) = β_j(x) over all pairs, 0 where α(s, 0) > β(s, 0); a joint with a_i ≈ 0 (zero-inertia
    point) bounds x by b_i x + c_i; inf where nothing binds (or only beyond ṡ = 1e6: rounding noise).
    ``return_pair``: also the limiting joints (i, j) per point (−1 where unbounded).

    Example:
        >>> a = np.array([[1.0, 1.0]]); b = np.array([[1.0, -1.0]]); c = np.zeros((1, 2))
        >>> float(mvc_torque(a, b, c, np.array([1.0, 1.0]))[0])  # u + x ≤ 1, u − x ≥ −1
        1.0
    """
    a, b, c = (np.atleast_2d(np.asarray(v, float)) for v in (a, b, c))
    L = np.asarray(tau_lim, float)
    N, n = a.shape
    scale = np.maximum(np.abs(a).max(axis=1, keepdims=True), 1e-300)
    zero = np.abs(a) <= 1e-12 * scale
    sa = np.where(zero, 1.0, a)
    # α_i(x) = (lo_i − c_i − b_i x)/a_i, β_i(x) = (hi_i − c_i − b_i x)/a_i for a_i > 0, swapped
    # for a_i < 0: write both as p + r x
    lo, hi = -L[None, :] - c, L[None, :] - c
    pa = np.where(a > 0, lo, hi) / sa
    pb = np.where(a > 0, hi, lo) / sa
    r = -b / sa
    big = np.inf
    pa = np.where(zero, -big, pa)  # a zero-inertia joint does not bound s̈
    pb = np.where(zero, big, pb)
    r = np.where(zero, 0.0, r)
    # pair (i, j): d(x) = α_i(x) − β_j(x) = (pa_i − pb_j) + (r_i − r_j) x; infeasible where d > 0
    with np.errstate(invalid="ignore", divide="ignore"):
        p = pa[:, :, None] - pb[:, None, :]
        slope = r[:, :, None] - r[:, None, :]
        xc = np.where(slope > 0, -p / np.where(slope > 0, slope, 1.0), np.inf)
        xc = np.where(p > 0, 0.0, xc)  # infeasible already at rest
        xc = np.where(np.isnan(xc), np.inf, xc)
        # zero-inertia joints bound x itself: lo ≤ b x + c ≤ hi
        bz = np.where(zero, b, 0.0)
        xz = np.where(bz > 0, hi / np.where(bz > 0, bz, 1.0),
                      np.where(bz < 0, lo / np.where(bz < 0, bz, 1.0), np.inf))
        xz = np.where(zero & ((c > L) | (c < -L)), 0.0, xz)
    flat = xc.reshape(N, n * n)
    kmin = flat.argmin(axis=1)
    x = flat[np.arange(N), kmin]
    xzmin = xz.min(axis=1)
    use_z = xzmin < x
    x = np.maximum(np.where(use_z, xzmin, x), 0.0)
    # crossings beyond ṡ = 1e6 come from rounding in b (e.g. b ≈ 1e-18 where q' is straight
    # through q = 0): report them as unbounded
    mvc = np.where(x > _UNBOUNDED_X, np.inf, np.sqrt(x))
    if not return_pair:
        return mvc
    pair = np.stack([kmin // n, kmin % n], axis=1)
    zj = xz.argmin(axis=1)
    pair[use_z] = np.stack([zj[use_z], zj[use_z]], axis=1)
    pair[~np.isfinite(mvc)] = -1
    return mvc, pair


def segment_times(grid, sd) -> np.ndarray:
    """Duration of each grid segment under constant s̈: Δt_i = 2Δs_i/(ṡ_i + ṡ_{i+1})."""
    return 2.0 * np.diff(grid) / (sd[1:] + sd[:-1])


def mvc_t(robot, path, gridpoints, tau_lim):
    """Torque-only MVC from toppra's pointwise feasible sets (as (2.5)), its capped values by the closed form (2.6)."""
    cons = constraints(robot, tau_lim, None, False, tc.DiscretizationType.Collocation)
    inst = ta.TOPPRA(cons, path, gridpoints=gridpoints, solver_wrapper="seidel")
    X = inst.compute_feasible_sets()
    xu = X[:, 1]
    capped = ~np.isfinite(xu) | (xu >= _CAP_X * (1 - 1e-9))
    mvc = np.sqrt(np.maximum(np.where(np.isfinite(xu), xu, 0.0), 0.0))
    if capped.any():
        idx = np.flatnonzero(capped)
        a, b, c = abc(robot, path, gridpoints[idx])
        mvc[idx] = mvc_torque(a, b, c, tau_lim)
    return mvc, capped
