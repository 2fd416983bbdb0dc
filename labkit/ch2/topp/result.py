"""What :func:`labkit.ch2.topp.solve` finds (:class:`ToppResult`): profile, phase plane, resampled trajectory."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from labkit.ch2.topp.constraints import inv_dyn
from labkit.ch2.topp.phase import segment_times
from labkit.errors import InputError

if TYPE_CHECKING:
    from labkit.ch2.topp.profile import ProfileArcs


@dataclass
class ToppResult:
    """What :func:`solve` found: phase-plane arrays on ``grid`` (N+1,), sampled arrays on ``t`` (10 a
    segment, uniform in time, plus t_f). Ratios are to the user's bounds (``tau_lim``, ``qd_lim``); TOPP
    imposed ``tau_lim_topp``, ``qd_lim_topp`` (tighter for the joints in ``refinements``), and the MVCs
    and profile are theirs. ``mvc_t``: the torque-only MVC from toppra's sets (pointwise as (2.5)),
    where toppra's cap ṡ = 100 was hit (``mvc_t_capped``) the closed form of (2.6), inf where no torque
    binds. ``K``: controllable sets as squared velocities (N+1, 2)."""

    tf: float
    traj: object
    grid: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    K: np.ndarray
    mvc_t: np.ndarray
    mvc_t_capped: np.ndarray
    mvc_v: np.ndarray
    tau_lim: np.ndarray
    qd_lim: np.ndarray
    velocity_limits: bool
    robot: object = field(repr=False)
    path: object = field(repr=False)
    timing: dict = field(default_factory=dict)
    # resampled trajectory (filled by sample())
    t: np.ndarray = field(default=None, repr=False)
    s_t: np.ndarray = field(default=None, repr=False)
    sd_t: np.ndarray = field(default=None, repr=False)
    q: np.ndarray = field(default=None, repr=False)
    qd: np.ndarray = field(default=None, repr=False)
    qdd: np.ndarray = field(default=None, repr=False)
    tau: np.ndarray = field(default=None, repr=False)
    max_tau_ratio: float = math.nan
    max_qd_ratio: float = math.nan
    #: the bounds TOPP imposed (= tau_lim, qd_lim unless :func:`solve` tightened them)
    tau_lim_topp: np.ndarray = field(default=None, repr=False)
    qd_lim_topp: np.ndarray = field(default=None, repr=False)
    #: one dict per tightening :func:`solve` needed (pass, bound, joint, ratio, s, imposed_fraction)
    refinements: list = field(default_factory=list)
    #: :func:`profile_arcs` per ``tol``, computed on first use (three RNEA passes over the grid)
    _arcs: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        if self.tau_lim_topp is None:
            self.tau_lim_topp = np.asarray(self.tau_lim, float)
        if self.qd_lim_topp is None:
            self.qd_lim_topp = np.asarray(self.qd_lim, float)

    @property
    def mvc(self) -> np.ndarray:
        """MVC = min(MVC_t, MVC_v) (MVC_t alone without velocity limits)."""
        return np.minimum(self.mvc_t, self.mvc_v) if self.velocity_limits else self.mvc_t

    def sample(self, n_per_grid: int = 10):
        """Resample ``n_per_grid`` times a segment (uniform in time) with q̇ = q' ṡ, q̈ = q' s̈ + q'' ṡ² (2.2)
        and τ = M q̈ + n by RNEA; sets t, s_t, sd_t, q, qd, qdd, tau and the max ratios. Returns self."""
        if not isinstance(n_per_grid, (int, np.integer)) or n_per_grid < 1:
            raise InputError(f"n_per_grid must be an integer ≥ 1, got {n_per_grid!r}")
        g, sd = self.grid, self.sd
        dt = segment_times(g, sd)
        t0 = np.concatenate([[0.0], np.cumsum(dt)])
        u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * np.diff(g))  # constant s̈ per segment
        frac = np.arange(n_per_grid) / n_per_grid
        tau_in = (dt[:, None] * frac[None, :]).reshape(-1)
        seg = np.repeat(np.arange(dt.size), n_per_grid)
        t = np.concatenate([t0[seg] + tau_in, [t0[-1]]])
        s = np.concatenate([g[seg] + sd[seg] * tau_in + 0.5 * u[seg] * tau_in ** 2, [g[-1]]])
        sdt = np.concatenate([sd[seg] + u[seg] * tau_in, [sd[-1]]])
        sddt = np.concatenate([u[seg], [u[-1]]])
        s = np.minimum(s, g[-1])
        p = self.path
        q, qp, qpp = p(s), p(s, 1), p(s, 2)
        qd = qp * sdt[:, None]  # (2.2)
        qdd = qp * sddt[:, None] + qpp * (sdt ** 2)[:, None]
        rnea = inv_dyn(self.robot)
        tau = np.array([rnea(a, b, c) for a, b, c in zip(q, qd, qdd)])
        self.t, self.s_t, self.sd_t = t, s, sdt
        self.q, self.qd, self.qdd, self.tau = q, qd, qdd, tau
        self.max_tau_ratio = float(np.max(np.abs(tau) / self.tau_lim))
        self.max_qd_ratio = float(np.max(np.abs(qd) / self.qd_lim))
        return self

    def saturation(self, s=None) -> np.ndarray:
        """Per sample, max over joints of |τ_i|/τ_i^max and (with velocity limits) |q̇_i|/q̇_i^max, interpolated
        at the path points ``s`` if given. Sec. 2.2's bang-bang property: away from the ends it is ≥ 0.98."""
        r = np.max(np.abs(self.tau) / self.tau_lim, axis=1)
        if self.velocity_limits:
            r = np.maximum(r, np.max(np.abs(self.qd) / self.qd_lim, axis=1))
        if s is None:
            return r
        return np.interp(np.asarray(s, float), self.s_t, r)

    def arcs(self, tol: float = 1e-4) -> "ProfileArcs":
        """:func:`profile_arcs` for ``tol``, computed once and kept (:attr:`switch_segments`, :meth:`bang_bang_gap`)."""
        if tol not in self._arcs:
            from labkit.ch2.topp import profile

            self._arcs[tol] = profile.profile_arcs(self.robot, self, tol=tol)
        return self._arcs[tol]

    @property
    def switch_segments(self) -> np.ndarray:
        """Segments with no bound active at either end: β → α switches of s̈ (:func:`profile_arcs`, not s̈'s sign)."""
        return np.flatnonzero(self.arcs().kind == "switch")

    def bang_bang_gap(self, margin: float = 0.02, skip_switches: bool = True) -> float:
        """Largest 1 − saturation over s in [margin, 1 − margin] (0: some joint always at a bound, Sec.
        2.2, Fig. 2.5); ``skip_switches`` leaves out :attr:`switch_segments`. The rest is grid lag, which
        halves when N doubles (tests/cli/test_plan.py measures it)."""
        from labkit.ch2.topp.profile import bang_bang_report

        rep = bang_bang_report(self.robot, self, margin=margin)
        return rep["gap"] if skip_switches else rep["gap_all"]

    def summary(self) -> dict:
        return {"tf": self.tf, "grid": int(self.grid.size - 1),
                "max_tau_ratio": self.max_tau_ratio, "max_qd_ratio": self.max_qd_ratio,
                "velocity_limits": self.velocity_limits, "refinements": list(self.refinements),
                "timing": dict(self.timing)}
