"""The bang-bang property of the optimal profile (Sec. 2.2, Fig. 2.5): each segment's bound, the gaps between."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from labkit.ch2.topp.phase import abc
from labkit.ch2.topp.result import ToppResult


#: per-segment kinds of the discrete TOPP-RA profile (:func:`profile_arcs`)
ARC_KINDS = ("accel", "decel", "velocity", "switch")


@dataclass
class ProfileArcs:
    """The bound of each TOPP segment [s_k, s_k+1] (``kind[k]``): ``accel`` (a torque capping s̈ from above,
    β of (2.6)), ``decel`` (from below, α), ``velocity`` (MVC_v (2.8)), ``switch`` (none at either end);
    ``start_sat``/``end_sat``: max_i |τ_i|/τ_i^max at both ends with the segment's s̈."""

    grid: np.ndarray
    kind: np.ndarray
    start_sat: np.ndarray
    end_sat: np.ndarray
    a: np.ndarray  # (N+1, n) inertia coefficients a_i(s) of (2.3)

    def switch_runs(self) -> list:
        """(first, last, kind before, kind after) for each run of consecutive switch segments."""
        idx = np.flatnonzero(self.kind == "switch")
        runs = [[k for _, k in g] for _, g in itertools.groupby(enumerate(idx), lambda t: t[1] - t[0])]
        n = self.kind.size
        return [(r[0], r[-1], self.kind[r[0] - 1] if r[0] > 0 else "start",
                 self.kind[r[-1] + 1] if r[-1] + 1 < n else "end") for r in runs]


def profile_arcs(robot, topp, tol: float = 1e-4) -> ProfileArcs:
    """Classify each segment of the optimal profile by the bound that fixes its s̈. Time-optimal control
    along a path (Sec. 2.2) is bang-bang (s̈ = β or α) or slides on the velocity MVC; with s̈ piecewise
    constant (TOPP-RA) a β → α switch falls inside one segment whose s̈ is intermediate (``switch``).
    ``tol``: the relative distance to a bound that counts as active (toppra's sets are good to ~1e-6).

    Example:
        >>> from labkit.model.robot import load
        >>> from labkit.ch2.joint_path import JointPath
        >>> s = np.linspace(0, 1, 11)
        >>> from labkit.ch2.topp import solve
        >>> res = solve(load("planar3r"), JointPath(s, np.outer(s, [1.0, -0.5, 0.8])), grid=100)
        >>> arcs = profile_arcs(load("planar3r"), res)
        >>> [(r[2], r[3]) for r in arcs.switch_runs()]
        [('accel', 'decel')]
    """
    g, u = np.asarray(topp.grid, float), np.asarray(topp.sdd, float)
    x = np.asarray(topp.sd, float) ** 2
    a, b, c = abc(robot, topp.path, g)
    L = np.asarray(topp.tau_lim_topp, float)  # the bounds TOPP imposed (tighter after a refinement)
    ts = a[:-1] * u[:, None] + b[:-1] * x[:-1, None] + c[:-1]
    te = a[1:] * u[:, None] + b[1:] * x[1:, None] + c[1:]
    rs, re = np.abs(ts) / L, np.abs(te) / L
    kind = np.full(u.size, "switch", dtype=object)
    for k in range(u.size):
        for tau, r, aa in ((ts[k], rs[k], a[k]), (te[k], re[k], a[k + 1])):
            i = int(np.argmax(r))
            if r[i] >= 1.0 - tol:
                # at +τ_max with a_i > 0 (or −τ_max with a_i < 0) joint i caps s̈ from above: β
                kind[k] = "accel" if np.sign(tau[i]) == np.sign(aa[i]) else "decel"
                break
    if topp.velocity_limits:
        qp = topp.path(g, 1)
        v = np.max(np.abs(qp) * np.sqrt(x)[:, None] / np.asarray(topp.qd_lim_topp, float), axis=1)
        at_v = (v[:-1] >= 1.0 - tol) | (v[1:] >= 1.0 - tol)
        kind[(kind == "switch") & at_v] = "velocity"
    return ProfileArcs(grid=g, kind=kind, start_sat=rs.max(axis=1), end_sat=re.max(axis=1), a=a)


def bang_bang_report(robot, topp, margin: float = 0.02, level: float = 0.98, tol: float = 1e-4) -> dict:
    """The bang-bang property of Sec. 2.2 / Fig. 2.5 checked on a TOPP result: ``gap_all`` (largest
    1 − saturation over s ∈ [margin, 1 − margin]), ``gap`` (without :func:`profile_arcs`' switch
    segments), ``switches`` (s and the arcs beside each switch run), ``unbounded`` (interior segments
    without an active bound that are no β → α switch: should be empty) and, at the worst remaining
    sample, its s, saturation, kind and why it is short of ``level``: ``"zero-inertia"`` (some a_i(s)
    changes sign within two segments) or ``"grid lag"`` (s̈ constant while the active bound moves, by
    ``lag`` = largest |Δτ_i|/τ_i^max across the segment); both shrink with the segment length."""
    # a ToppResult keeps its labels (ToppResult.arcs); another robot model gets its own
    same = isinstance(topp, ToppResult) and robot is topp.robot
    arcs = topp.arcs(tol) if same else profile_arcs(robot, topp, tol=tol)
    g = arcs.grid
    sat = topp.saturation()
    s_t = np.asarray(topp.s_t, float)
    seg = np.clip(np.searchsorted(g, s_t, side="right") - 1, 0, arcs.kind.size - 1)
    inner = (s_t >= g[0] + margin) & (s_t <= g[-1] - margin)
    rep = {"gap_all": float(np.max(1.0 - sat[inner])) if inner.any() else 0.0}
    keep = inner & (arcs.kind[seg] != "switch")
    runs = arcs.switch_runs()
    lo, hi = g[0] + margin, g[-1] - margin
    interior = [r for r in runs if g[r[1] + 1] > lo and g[r[0]] < hi]
    rep["switches"] = [{"s": float(g[a0]), "segments": int(b0 - a0 + 1), "from": k0, "to": k1}
                       for a0, b0, k0, k1 in interior]
    rep["unbounded"] = [d for d in rep["switches"]
                        if not (d["segments"] == 1 and d["from"] == "accel" and d["to"] == "decel")]
    if not keep.any():
        rep.update(gap=0.0, worst_s=None, worst_sat=None, worst_kind=None, cause=None, lag=0.0)
        return rep
    i = np.flatnonzero(keep)[int(np.argmin(sat[keep]))]
    k = int(seg[i])
    rep.update(gap=float(1.0 - sat[i]), worst_s=float(s_t[i]), worst_sat=float(sat[i]),
               worst_kind=str(arcs.kind[k]))
    a = arcs.a
    win = a[max(k - 2, 0):min(k + 4, a.shape[0])]
    zero = bool(np.any(np.sign(win.min(axis=0)) != np.sign(win.max(axis=0))))
    # the active joint's torque at both ends of the segment, with the segment's constant s̈
    aa, bb, cc = abc(robot, topp.path, g[k:k + 2])
    x = np.asarray(topp.sd[k:k + 2], float) ** 2
    tau = aa * topp.sdd[k] + bb * x[:, None] + cc
    lag = float(np.max(np.abs(tau[1] - tau[0]) / topp.tau_lim_topp))
    rep["lag"] = lag
    rep["cause"] = None if rep["gap"] <= 1.0 - level else ("zero-inertia" if zero else "grid lag")
    return rep
