"""Time-optimal parameterization of a joint path under torque and velocity bounds (Sec. 2.2).

:func:`solve` runs TOPP-RA (toppra 0.6.10) with exactly the setup the pitfalls note (part B)
measured to be fast and to keep the bounds: ``JointTorqueConstraint`` on the robot's rigid-body
inverse dynamics with ``DiscretizationType.Interpolation``, ``JointVelocityConstraint`` (2.7),
the seidel solver, ``ParametrizeConstAccel`` output, rest to rest by default. It returns a
:class:`ToppResult` with t_f, the trajectory, the phase-plane data (MVC_t, MVC_v (2.8), the
optimal ṡ(s), the controllable sets) and the trajectory resampled at 10× the grid density with
its torques and the largest ratios to the bounds. It never returns None: an infeasible path
raises :class:`~labkit.errors.InfeasibleError` saying where along s and which joint.

:func:`mvc_torque` is the torque MVC of (2.5)-(2.6) in closed form (pairs of joints' α_i, β_j),
used to fill the values toppra caps at ṡ = 100 and to explain failures.

Measured (planar3r, the PGV δ = 0 joint path of (2.33), grid 1000, torque only, 2-core VM):
TOPP 19-21 ms (t_f = 0.60854 s), MVC_t 8 ms, resampling with RNEA at 10 001 samples 12 ms. On the
pitfalls note's vertical 3R test path it gives t_f = 0.91221 s (N = 1000) and 0.91498 s (N = 100),
as the note measured. The α ↔ β switch falls inside one grid segment, whose constant s̈ is
intermediate (no bound active at either end): :func:`profile_arcs` labels every segment by its
active bound (β, α, MVC_v or switch), :func:`bang_bang_report` checks the bang-bang property with
it, and :meth:`ToppResult.bang_bang_gap` / :attr:`ToppResult.switch_segments` use the same labels.

Example:
    >>> from labkit.model.robot import load
    >>> from labkit.ch2.joint_path import JointPath
    >>> import numpy as np
    >>> s = np.linspace(0, 1, 11)
    >>> jp = JointPath(s, np.outer(s, [1.0, -0.5, 0.8]))
    >>> res = solve(load("planar3r"), jp, grid=100)
    >>> bool(res.max_tau_ratio <= 1.000001), bool(res.tf > 0)
    (True, True)
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field

import numpy as np
import toppra.algorithm as ta
import toppra.constraint as tc
from toppra.algorithm import ParameterizationReturnCode
from toppra.constants import CVXPY_MAXX

from labkit.errors import InfeasibleError, InputError

__all__ = ["solve", "ToppResult", "mvc_torque", "mvc_velocity", "segment_times", "BOUND_TOL",
           "MAX_REFINEMENTS", "refinement_text",
           "profile_arcs", "ProfileArcs", "bang_bang_report", "ARC_KINDS"]

_CAP_X = float(CVXPY_MAXX)  # toppra's feasible sets stop at x = ṡ² = 1e4 (ṡ = 100)
_UNBOUNDED_X = 1e12  # ṡ = 1e6
_log = logging.getLogger("toppra")


def _path_of(jpath):
    """The toppra geometric path of a JointPath (or a toppra path given directly)."""
    p = getattr(jpath, "spline", jpath)
    if not hasattr(p, "path_interval") or not callable(p):
        raise InputError("TOPP needs a labkit JointPath (or a toppra geometric path), got "
                         f"{type(jpath).__name__}")
    return p


def _limits(robot, tau_scale, qd_scale):
    for name, v in (("tau_scale", tau_scale), ("qd_scale", qd_scale)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or \
                not math.isfinite(v) or v <= 0:
            raise InputError(f"{name} must be a number > 0 (the thesis' experiments use 0.95), "
                             f"got {v!r}")
    tau = float(tau_scale) * np.asarray(robot.tau_max, float)
    qd = float(qd_scale) * np.asarray(robot.qd_max, float)
    if np.any(tau <= 0) or np.any(qd <= 0):
        raise InputError(f"{robot.name}: torque and velocity limits must be positive, got "
                         f"tau_max={tau.tolist()}, qd_max={qd.tolist()}")
    return tau, qd


def mvc_velocity(qp: np.ndarray, qd_lim: np.ndarray) -> np.ndarray:
    """MVC_v(s) = min_i q̇_i^max / |q_i'(s)| (2.7)-(2.8); inf where q' = 0.

    Example:
        >>> mvc_velocity(np.array([[1.0, -4.0], [0.0, 0.0]]), np.array([2.0, 2.0])).tolist()
        [0.5, inf]
    """
    with np.errstate(divide="ignore"):
        r = np.asarray(qd_lim, float)[None, :] / np.abs(np.atleast_2d(qp))
    return r.min(axis=1)


def _inv_dyn(robot):
    """τ = rnea(q, q̇, q̈) as a bare Pinocchio call when the robot is a labkit Robot (Pinocchio
    returns a fresh array, so no copy is needed; this is 3x cheaper than the checked wrapper and
    TOPP calls it 3(N+1) times per solve, the resampling 10N more)."""
    model, data = getattr(robot, "model", None), getattr(robot, "data", None)
    if model is not None and data is not None and hasattr(model, "nv"):
        import pinocchio as pin

        rnea = pin.rnea
        return lambda q, v, a: rnea(model, data, q, v, a)
    return robot.rnea


def _abc(robot, path, s):
    """Coefficients of τ(s) = a(s) s̈ + b(s) ṡ² + c(s) (2.3)-(2.4) at the points s, by RNEA
    the way toppra builds them: c = ID(q, 0, 0), a = ID(q, 0, q') − c, b = ID(q, q', q'') − c."""
    q, qp, qpp = path(s), path(s, 1), path(s, 2)
    z = np.zeros(q.shape[1])
    rnea = _inv_dyn(robot)
    c = np.array([rnea(q[k], z, z) for k in range(len(s))])
    a = np.array([rnea(q[k], z, qp[k]) for k in range(len(s))]) - c
    b = np.array([rnea(q[k], qp[k], qpp[k]) for k in range(len(s))]) - c
    return a, b, c


def mvc_torque(a, b, c, tau_lim, return_pair=False):
    """Torque MVC_t(s) of (2.5)-(2.6) in closed form, from the coefficients a, b, c (N, n).

    With x = ṡ², joint i bounds s̈ between α_i(x) and β_i(x), both linear in x (2.6). MVC_t is
    the smallest ṡ where max_i α_i = min_j β_j: the smallest crossing x_ij of the lines
    α_i(x) = β_j(x) over all pairs (i, j), and 0 where α(s, 0) > β(s, 0). A joint with
    a_i ≈ 0 (zero-inertia point) bounds x directly through b_i x + c_i. inf where nothing binds
    (or only beyond ṡ = 1e6, where the crossing is rounding noise).

    With ``return_pair`` also the limiting joints (i, j) per point (−1 where unbounded).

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


@dataclass
class ToppResult:
    """What :func:`solve` found. Phase-plane arrays are on ``grid`` (N+1,); sampled arrays on
    ``t`` (10 samples per grid segment, uniform in time within each segment, plus t_f).

    Ratios are to the user's bounds (``tau_lim`` = tau_scale·τ_max, ``qd_lim`` = qd_scale·q̇_max).
    TOPP imposed ``tau_lim_topp``, ``qd_lim_topp``: the same, or tighter for the joints listed in
    ``refinements`` (see :func:`solve`); the MVCs and the profile are those of the imposed bounds.
    ``mvc_t``: torque MVC from toppra's feasible sets with only the torque constraint
    (Collocation, i.e. pointwise as in (2.5)); where toppra's cap ṡ = 100 was hit
    (``mvc_t_capped``) the closed form of (2.6) (:func:`mvc_torque`) replaces it, inf where no
    torque bound binds. ``K``: controllable sets as squared velocities (N+1, 2).
    """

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
        """Resample the trajectory, n_per_grid samples per grid segment (uniform in time in each),
        compute τ = M q̈ + n by RNEA, and set t, s_t, sd_t, q, qd, qdd, tau, max_tau_ratio,
        max_qd_ratio. Returns self."""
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
        rnea = _inv_dyn(self.robot)
        tau = np.empty_like(q)
        for k in range(s.size):
            tau[k] = rnea(q[k], qd[k], qdd[k])
        self.t, self.s_t, self.sd_t = t, s, sdt
        self.q, self.qd, self.qdd, self.tau = q, qd, qdd, tau
        self.max_tau_ratio = float(np.max(np.abs(tau) / self.tau_lim))
        self.max_qd_ratio = float(np.max(np.abs(qd) / self.qd_lim))
        return self

    def saturation(self, s=None) -> np.ndarray:
        """Per sample, max over joints of |τ_i|/τ_i^max and (with velocity limits) |q̇_i|/q̇_i^max.

        The bang-bang property of Sec. 2.2: away from the ends some joint is at a bound, i.e.
        saturation ≥ 0.98. Given ``s``, the values are interpolated at those path points."""
        r = np.max(np.abs(self.tau) / self.tau_lim, axis=1)
        if self.velocity_limits:
            r = np.maximum(r, np.max(np.abs(self.qd) / self.qd_lim, axis=1))
        if s is None:
            return r
        return np.interp(np.asarray(s, float), self.s_t, r)

    def arcs(self, tol: float = 1e-4) -> "ProfileArcs":
        """The bound that fixes s̈ on each grid segment (:func:`profile_arcs`), computed once per
        ``tol`` and kept: :attr:`switch_segments` and :meth:`bang_bang_gap` share it."""
        if tol not in self._arcs:
            self._arcs[tol] = profile_arcs(self.robot, self, tol=tol)
        return self._arcs[tol]

    @property
    def switch_segments(self) -> np.ndarray:
        """Indices of the grid segments where no bound is active at either end: the β → α
        switches of s̈ (the discrete profile puts one intermediate s̈ there, the switch falling
        inside the segment), found by :func:`profile_arcs` from the torques and velocities at
        the segment's ends, not from sign changes of s̈ (a switch need not change its sign)."""
        return np.flatnonzero(self.arcs().kind == "switch")

    def bang_bang_gap(self, margin: float = 0.02, skip_switches: bool = True) -> float:
        """Largest 1 − saturation over samples with s in [margin, 1 − margin]: 0 means some joint
        is always at a bound (Sec. 2.2, Fig. 2.5). With ``skip_switches`` the samples of the
        :attr:`switch_segments` are left out (``gap`` of :func:`bang_bang_report`, else
        ``gap_all``). What is left is grid lag, the drift of the active torque across one
        segment of constant s̈, and halves when N doubles. Measured on planar3r, path (2.33),
        torque only: PGV δ = 5 (Table 2.1) 0.0075 at N = 1000, 0.0019 at N = 4000 (so a 0.002
        tolerance holds only from N = 4000); PGV δ = 0: 0.0022 at N = 1000, 0.00056 at N = 4000.
        The switch segments themselves fall 0.38-0.73 short (``skip_switches=False``).
        """
        rep = bang_bang_report(self.robot, self, margin=margin)
        return rep["gap"] if skip_switches else rep["gap_all"]

    def summary(self) -> dict:
        return {"tf": self.tf, "grid": int(self.grid.size - 1),
                "max_tau_ratio": self.max_tau_ratio, "max_qd_ratio": self.max_qd_ratio,
                "velocity_limits": self.velocity_limits, "refinements": list(self.refinements),
                "timing": dict(self.timing)}


def _constraints(robot, tau_lim, qd_lim, velocity_limits, scheme):
    n = tau_lim.size
    pc_tau = tc.JointTorqueConstraint(_inv_dyn(robot), np.vstack([-tau_lim, tau_lim]).T,
                                      np.zeros(n),
                                      discretization_scheme=scheme)
    cons = [pc_tau]
    if velocity_limits:
        cons.insert(0, tc.JointVelocityConstraint(np.vstack([-qd_lim, qd_lim]).T))
    return cons


#: the README's promise: the resampled trajectory keeps |τ| ≤ 1.01 τ_lim and |q̇| ≤ 1.01 q̇_lim
BOUND_TOL = 1.01
#: how many times :func:`solve` re-solves with tightened bounds before giving up
MAX_REFINEMENTS = 4


def solve(robot, jpath, tau_scale=1.0, qd_scale=1.0, velocity_limits=True, grid=1000,
          sd_start=0.0, sd_end=0.0, n_per_grid=10, refine=True) -> ToppResult:
    """Minimum-time parameterization s(t) of ``jpath`` under |τ| ≤ tau_scale·τ_max and (unless
    ``velocity_limits=False``) |q̇| ≤ qd_scale·q̇_max (2.5)-(2.8), ṡ(0) = sd_start,
    ṡ(1) = sd_end (rest to rest by default), on ``grid`` + 1 uniform gridpoints.

    TOPP-RA imposes the bounds at the gridpoints only; between them (s̈ constant per segment)
    |q̇_i| = |q_i'(s)| ṡ can pass q̇_i^max where q_i' grows inside a segment (measured: 1.063× on
    the UR10 circle with ACC at N = 1000; 1.017× at N = 2000, 1.005× at N = 4000). So the
    trajectory is resampled (``n_per_grid`` per segment) and, where a joint exceeds its bound by
    more than 1 % (:data:`BOUND_TOL`) and ``refine`` is on, TOPP is solved again: first (up to
    :data:`MAX_REFINEMENTS` − 1 passes) with the offending segments split (:func:`_subdivide`,
    which leaves t_f as it is up to the discretization), then once with the offending joints'
    bounds divided by their measured excess. Each pass is recorded in
    ``ToppResult.refinements`` (:func:`refinement_text` words it); when the bounds still cannot
    be met, InfeasibleError says so. On the UR10 circle one pass splits 31 segments (grid 1042),
    max |q̇|/q̇_max 1.0630 → 1.0054, t_f 7.5344 → 7.5418 s (uniform N = 4000: 7.5374 s).

    MVC_t and MVC_v (a second, torque-only TOPPRA instance) are computed once, for the pass
    returned, on its grid and under the bounds it imposed.

    Raises InfeasibleError (where along s, which joint) when no parameterization exists.
    """
    path = _path_of(jpath)
    if robot.dof != path.dof:
        raise InputError(f"the joint path has {path.dof} joints but {robot.name} has {robot.dof}")
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 2:
        raise InputError(f"grid must be an integer ≥ 2 (number of TOPP segments; 1000 is the "
                         f"default), got {grid!r}")
    for name, v in (("sd_start", sd_start), ("sd_end", sd_end)):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v >= 0):
            raise InputError(f"{name} must be a finite number ≥ 0 (0 = at rest), got {v!r}")
    tau_lim, qd_lim = _limits(robot, tau_scale, qd_scale)
    s0, s1 = (float(v) for v in path.path_interval)
    gridpoints = np.linspace(s0, s1, int(grid) + 1)

    tau_topp, qd_topp = tau_lim.copy(), qd_lim.copy()
    refinements = []
    for attempt in range(MAX_REFINEMENTS + 1):
        try:
            res = _solve_once(robot, path, gridpoints, tau_lim, qd_lim, tau_topp, qd_topp,
                              velocity_limits, sd_start, sd_end, n_per_grid)
        except InfeasibleError as e:
            if not refinements:
                raise
            raise InfeasibleError(f"after {len(refinements)} refinement(s) to keep the bounds between "
                                  f"the grid points ({refinement_text(refinements)}): {e}") from None
        res.refinements = refinements
        over = _excess(res)
        if not over or not refine:
            return _add_mvcs(res)
        kind, j, r, s_at = max(over, key=lambda o: o[2])
        if attempt == MAX_REFINEMENTS:
            raise InfeasibleError(
                f"TOPP could not keep {kind} of {_joint(robot, j)} within {BOUND_TOL:g}× its bound "
                f"between the grid points: still {r:.4f}× at s = {s_at:.3f} after "
                f"{MAX_REFINEMENTS} refinements ({refinement_text(refinements)}); try a finer grid "
                f"or a smoother joint path")
        entry = {"pass": attempt + 1, "bound": "torque" if kind == "|τ|" else "velocity",
                 "joint": j + 1, "ratio": r, "s": s_at}
        if attempt < MAX_REFINEMENTS - 1:
            # the excess is second order in the segment length: split the offending segments
            gridpoints, n_split = _subdivide(gridpoints, res)
            entry.update(action="grid", segments=n_split, grid=int(gridpoints.size - 1))
        else:
            # last resort: impose the offending joints' bounds divided by their measured excess
            imposed = {}
            for kd, jj, rr, _ in over:
                torque = kd == "|τ|"
                lim, ref = (tau_topp, tau_lim) if torque else (qd_topp, qd_lim)
                lim[jj] /= rr  # rr is against the user's bound: the excess over what TOPP imposed
                imposed[f"{'torque' if torque else 'velocity'} joint {jj + 1}"] = float(lim[jj] / ref[jj])
            entry.update(action="bound", imposed=imposed)
        refinements.append(entry)


def _subdivide(gridpoints, res):
    """Split each segment whose resampled trajectory exceeds a bound by more than half the
    tolerance into k = ceil(sqrt(excess / half)) pieces (2 ≤ k ≤ 8; the excess shrinks as the
    square of the segment length), and its neighbours into 2. Returns (new grid, segments split)."""
    half = 0.5 * (BOUND_TOL - 1.0)
    r = np.max(np.abs(res.tau) / res.tau_lim, axis=1)
    if res.velocity_limits:
        r = np.maximum(r, np.max(np.abs(res.qd) / res.qd_lim, axis=1))
    nseg = gridpoints.size - 1
    seg = np.clip(np.searchsorted(gridpoints, res.s_t, side="right") - 1, 0, nseg - 1)
    e = np.zeros(nseg)
    np.maximum.at(e, seg, r - 1.0)
    k = np.where(e > half, np.clip(np.ceil(np.sqrt(np.maximum(e, half) / half)), 2, 8), 1).astype(int)
    near = np.zeros(nseg, bool)
    near[1:] |= k[:-1] > 1
    near[:-1] |= k[1:] > 1
    k = np.where((k == 1) & near, 2, k)
    pts = [gridpoints[:1]]
    for i in range(nseg):
        pts.append(np.linspace(gridpoints[i], gridpoints[i + 1], k[i] + 1)[1:])
    return np.concatenate(pts), int(np.count_nonzero(k > 1))


def _excess(res) -> list:
    """(kind, joint, ratio to the user's bound, s of the worst sample) of each joint whose
    resampled |τ| or |q̇| exceeds :data:`BOUND_TOL` times its bound."""
    over = []
    checks = [("|τ|", res.tau, res.tau_lim)]
    if res.velocity_limits:
        checks.append(("|q̇|", res.qd, res.qd_lim))
    for kind, v, lim in checks:
        r = np.abs(v) / lim[None, :]
        peak = r.max(axis=0)
        for j in np.flatnonzero(peak > BOUND_TOL):
            over.append((kind, int(j), float(peak[j]), float(res.s_t[int(np.argmax(r[:, j]))])))
    return over


def refinement_text(refinements) -> str:
    """One line per refinement pass of :func:`solve` (``labkit plan`` prints it)."""
    out = []
    for d in refinements:
        why = f"{d['bound']} of joint {d['joint']} reached {d['ratio']:.4f}× its bound at s = {d['s']:.3f}"
        if d["action"] == "grid":
            out.append(f"pass {d['pass']}: {why}; split {d['segments']} segments (grid {d['grid']})")
        else:
            imp = ", ".join(f"{k} at {v:.4f} of its bound" for k, v in d["imposed"].items())
            out.append(f"pass {d['pass']}: {why}; imposed {imp}")
    return "; ".join(out)


def _solve_once(robot, path, gridpoints, tau_lim, qd_lim, tau_topp, qd_topp, velocity_limits,
                sd_start, sd_end, n_per_grid) -> ToppResult:
    """One TOPP-RA solve imposing ``tau_topp``, ``qd_topp``; ratios are reported against the
    user's ``tau_lim``, ``qd_lim``."""
    t0 = time.perf_counter()
    cons = _constraints(robot, tau_topp, qd_topp, velocity_limits,
                        tc.DiscretizationType.Interpolation)
    inst = ta.TOPPRA(cons, path, gridpoints=gridpoints, solver_wrapper="seidel",
                     parametrizer="ParametrizeConstAccel")
    level = _log.level
    _log.setLevel(logging.ERROR)  # failures are reported by our InfeasibleError, not log noise
    try:
        traj = inst.compute_trajectory(float(sd_start), float(sd_end))
    finally:
        _log.setLevel(level)
    pd = inst.problem_data
    t_topp = time.perf_counter() - t0
    if traj is None or pd.return_code != ParameterizationReturnCode.Ok:
        _fail(robot, path, inst, gridpoints, tau_topp, qd_topp, velocity_limits, sd_start, sd_end)
    sd = np.asarray(pd.sd_vec, float)
    sdd = np.asarray(pd.sdd_vec, float)
    if not np.all(np.isfinite(sd)):
        _fail(robot, path, inst, gridpoints, tau_topp, qd_topp, velocity_limits, sd_start, sd_end)

    # the MVCs are left for :func:`_add_mvcs`: only the final pass of :func:`solve` needs them
    res = ToppResult(tf=float(traj.duration), traj=traj, grid=gridpoints, sd=sd, sdd=sdd,
                     K=np.asarray(pd.K, float), mvc_t=None, mvc_t_capped=None, mvc_v=None,
                     tau_lim=tau_lim, qd_lim=qd_lim, velocity_limits=bool(velocity_limits),
                     robot=robot, path=path, tau_lim_topp=tau_topp.copy(), qd_lim_topp=qd_topp.copy())
    t2 = time.perf_counter()
    res.sample(n_per_grid)
    res.timing = {"topp_s": t_topp, "sample_s": time.perf_counter() - t2}
    return res


def _add_mvcs(res) -> "ToppResult":
    """MVC_t (a second, torque-only TOPPRA instance) and MVC_v of the bounds ``res`` imposed, on
    its grid; computed once, for the pass :func:`solve` returns."""
    t1 = time.perf_counter()
    res.mvc_t, res.mvc_t_capped = _mvc_t(res.robot, res.path, res.grid, res.tau_lim_topp)
    res.mvc_v = mvc_velocity(res.path(res.grid, 1), res.qd_lim_topp)
    res.timing["mvc_s"] = time.perf_counter() - t1
    return res


def _mvc_t(robot, path, gridpoints, tau_lim):
    """Torque-only MVC from toppra's feasible sets (Collocation = pointwise, as (2.5) defines
    it); values at toppra's cap are replaced by the closed form of (2.6)."""
    cons = _constraints(robot, tau_lim, None, False, tc.DiscretizationType.Collocation)
    inst = ta.TOPPRA(cons, path, gridpoints=gridpoints, solver_wrapper="seidel")
    X = inst.compute_feasible_sets()
    xu = X[:, 1]
    capped = ~np.isfinite(xu) | (xu >= _CAP_X * (1 - 1e-9))
    mvc = np.sqrt(np.maximum(np.where(np.isfinite(xu), xu, 0.0), 0.0))
    if capped.any():
        idx = np.flatnonzero(capped)
        a, b, c = _abc(robot, path, gridpoints[idx])
        mvc[idx] = mvc_torque(a, b, c, tau_lim)
    return mvc, capped


# ---------------------------------------------------------------------------------------------
# the bang-bang property of the optimal profile (Sec. 2.2, Fig. 2.5)
# ---------------------------------------------------------------------------------------------
#: per-segment kinds of the discrete TOPP-RA profile (:func:`profile_arcs`)
ARC_KINDS = ("accel", "decel", "velocity", "switch")


@dataclass
class ProfileArcs:
    """What bounds the optimal profile on each TOPP grid segment (``kind[k]`` for [s_k, s_k+1]).

    ``accel``: some joint's torque is at its bound on the side that limits s̈ from above (β of
    (2.6)); ``decel``: on the side that limits it from below (α); ``velocity``: a joint velocity is
    at its bound (the profile slides on MVC_v (2.8)); ``switch``: no bound is active at either end
    of the segment. ``start_sat``/``end_sat`` are max_i |τ_i|/τ_i^max at s_k and at s_k+1 with the
    segment's own constant s̈ (TOPP-RA's interpolation scheme imposes the bounds at both ends).
    """

    grid: np.ndarray
    kind: np.ndarray
    start_sat: np.ndarray
    end_sat: np.ndarray
    a: np.ndarray  # (N+1, n) inertia coefficients a_i(s) of (2.3)

    def switch_runs(self) -> list:
        """(first, last, kind before, kind after) for each run of consecutive switch segments."""
        idx = np.flatnonzero(self.kind == "switch")
        runs = []
        for k in idx:
            if runs and runs[-1][1] == k - 1:
                runs[-1][1] = k
            else:
                runs.append([k, k])
        n = self.kind.size
        return [(a, b, self.kind[a - 1] if a > 0 else "start", self.kind[b + 1] if b + 1 < n else "end")
                for a, b in runs]


def profile_arcs(robot, topp, tol: float = 1e-4) -> ProfileArcs:
    """Classify each segment of the discrete optimal profile by the bound that fixes its s̈.

    Time-optimal control along a path (Sec. 2.2) is bang-bang: s̈ = β(s, ṡ) (maximum acceleration)
    or α(s, ṡ) (maximum deceleration), or the profile slides along the velocity MVC. With the
    profile piecewise constant in s̈ (TOPP-RA), the switch from a β-arc to the following α-arc falls
    inside one segment, whose s̈ lands the profile on the controllable set and is intermediate:
    no bound is active there (``switch``). ``tol`` is the relative distance to a bound that counts
    as active (toppra's controllable sets are accurate to about 1e-6).

    Example:
        >>> from labkit.model.robot import load
        >>> from labkit.ch2.joint_path import JointPath
        >>> s = np.linspace(0, 1, 11)
        >>> res = solve(load("planar3r"), JointPath(s, np.outer(s, [1.0, -0.5, 0.8])), grid=100)
        >>> arcs = profile_arcs(load("planar3r"), res)
        >>> [(r[2], r[3]) for r in arcs.switch_runs()]
        [('accel', 'decel')]
    """
    g, u = np.asarray(topp.grid, float), np.asarray(topp.sdd, float)
    x = np.asarray(topp.sd, float) ** 2
    a, b, c = _abc(robot, topp.path, g)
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
    """The bang-bang property of Sec. 2.2 / Fig. 2.5 checked on a TOPP result.

    Returns ``gap_all`` (largest 1 − saturation of the resampled trajectory over s ∈ [margin,
    1 − margin]), ``gap`` (the same with the switch segments of :func:`profile_arcs` left out),
    ``switches`` (s and the arcs on either side of each run of switch segments), ``unbounded``
    (interior segments with no active bound that are not an isolated β → α switch: should be
    empty) and, at the worst remaining sample, its s, saturation, segment kind and why it falls
    short of ``level``: ``"zero-inertia"`` when some a_i(s) changes sign within two segments (the
    α/β of that joint jump there), else ``"grid lag"``: s̈ is constant on each segment while the
    active bound moves, so the torque sits at the bound at one end of the segment and drifts from
    it by ``lag`` (largest |Δτ_i|/τ_i^max of the active joint across the segment); both shrink
    in proportion to the segment length.
    """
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
    aa, bb, cc = _abc(robot, topp.path, g[k:k + 2])
    x = np.asarray(topp.sd[k:k + 2], float) ** 2
    tau = aa * topp.sdd[k] + bb * x[:, None] + cc
    lag = float(np.max(np.abs(tau[1] - tau[0]) / topp.tau_lim_topp))
    rep["lag"] = lag
    rep["cause"] = None if rep["gap"] <= 1.0 - level else ("zero-inertia" if zero else "grid lag")
    return rep


# ---------------------------------------------------------------------------------------------
# failure diagnosis
# ---------------------------------------------------------------------------------------------
def _gravity_violations(robot, path, gridpoints, tau_lim):
    """|c_i(s)|/τ_i^max at the gridpoints: > 1 means joint i cannot even hold the arm still."""
    q = path(gridpoints)
    z = np.zeros(q.shape[1])
    rnea = _inv_dyn(robot)
    c = np.array([rnea(q[k], z, z) for k in range(len(gridpoints))])
    return c, np.abs(c) / tau_lim[None, :]


def _joint(robot, i):
    names = getattr(robot, "active_joint_names", None)
    nm = f" ({names[i]})" if names and i < len(names) else ""
    return f"joint {i + 1}{nm}"


def _interval(mask, gridpoints):
    """'s ∈ [a, b]' for each run of True in mask (at most three, then '…')."""
    idx = np.flatnonzero(mask)
    breaks = np.flatnonzero(np.diff(idx) > 1)
    starts, ends = np.r_[idx[0], idx[breaks + 1]], np.r_[idx[breaks], idx[-1]]
    runs = [f"[{gridpoints[a]:.3f}, {gridpoints[b]:.3f}]" for a, b in zip(starts, ends)]
    return "s ∈ " + " ∪ ".join(runs[:3]) + (" ∪ …" if len(runs) > 3 else "")


def _fail(robot, path, inst, gridpoints, tau_lim, qd_lim, velocity_limits, sd_start, sd_end):
    pd = inst.problem_data
    K = pd.K
    level = _log.level
    _log.setLevel(logging.CRITICAL)
    try:
        if K is None:  # toppra drops K when the backward pass breaks: recompute it
            K = inst.compute_controllable_sets(float(sd_end), float(sd_end))
    finally:
        _log.setLevel(level)
    K = np.asarray(K, float)
    c, ratio = _gravity_violations(robot, path, gridpoints, tau_lim)
    worst_joint = int(np.argmax(ratio.max(axis=0)))

    def gravity_note(near=None):
        bad = ratio > 1.0
        if not bad.any():
            return None
        if near is None:
            j = int(np.argmax(ratio.max(axis=0)))
            k = int(np.argmax(ratio[:, j]))
        else:  # the violating joint closest to where the backward pass broke
            rows = np.flatnonzero(bad.any(axis=1))
            k = int(rows[np.argmin(np.abs(rows - near))])
            j = int(np.argmax(ratio[k]))
        kw = int(np.argmax(ratio[:, j]))
        return (f"{_joint(robot, j)} limits it: holding the arm on the path against gravity "
                f"needs |τ| = {abs(c[k, j]):.4g} N·m at s = {gridpoints[k]:.3f} but its bound is "
                f"{tau_lim[j]:.4g} N·m (at rest the bound is exceeded on "
                f"{_interval(bad[:, j], gridpoints)}, worst {abs(c[kw, j]):.4g} N·m at "
                f"s = {gridpoints[kw]:.3f}; moving, the inertial torques can help only part of "
                f"the way). Raise tau_scale, or choose a path/method whose joint path needs less "
                f"torque there")

    def pair_note(k):
        a, b, cc = _abc(robot, path, gridpoints[k:k + 1])
        mvc, pair = mvc_torque(a, b, cc, tau_lim, return_pair=True)
        i, j = (int(v) for v in pair[0])
        if i < 0:
            return (f"{_joint(robot, worst_joint)} is closest to its torque bound along the path "
                    f"(|g| up to {ratio[:, worst_joint].max():.0%} of τ_max)")
        who = _joint(robot, i) if i == j else f"{_joint(robot, i)} and {_joint(robot, j)}"
        return (f"the torque bounds of {who} limit it there (MVC_t = {mvc[0]:.4g} at "
                f"s = {gridpoints[k]:.3f})")

    nan_rows = np.flatnonzero(np.isnan(K).any(axis=1))
    empty = np.flatnonzero(K[:, 0] > K[:, 1] + 1e-9)
    bad_rows = np.union1d(nan_rows, empty)
    if bad_rows.size:
        k = int(bad_rows.max())  # the backward pass runs from s = 1 and stops at the first failure
        why = gravity_note(near=k) or pair_note(k)
        raise InfeasibleError(
            f"the path is not time-parameterizable: no controllable velocity at s = "
            f"{gridpoints[k]:.3f} (TOPP backward pass, grid point {k} of {len(gridpoints) - 1}; "
            f"from there to s = 1 no motion within the bounds ends at ṡ = {sd_end:g}). {why}")
    x0 = float(sd_start) ** 2
    if x0 + 1e-5 < K[0, 0] or K[0, 1] + 1e-5 < x0:
        lo, hi = math.sqrt(max(K[0, 0], 0.0)), math.sqrt(max(K[0, 1], 0.0))
        if x0 > K[0, 1] and velocity_limits:
            mv = mvc_velocity(path(gridpoints[:1], 1), qd_lim)[0]
            if sd_start > mv:
                j = int(np.argmax(np.abs(path(gridpoints[:1], 1)[0]) / qd_lim))
                why = (f"{_joint(robot, j)}'s velocity bound {qd_lim[j]:.4g} rad/s caps ṡ(0) "
                       f"at {mv:.4g}")
            else:
                why = pair_note(0)
        else:
            why = gravity_note(near=0) or pair_note(0)
        raise InfeasibleError(
            f"start velocity not controllable: ṡ(0) = {sd_start:g} but only ṡ(0) ∈ "
            f"[{lo:.4g}, {hi:.4g}] can reach s = 1 within the bounds (at s = 0.000). {why}")
    sd = pd.sd_vec
    if sd is not None and np.isnan(sd).any():
        k = int(np.flatnonzero(np.isnan(sd))[0])
        raise InfeasibleError(
            f"the TOPP forward pass broke down numerically at s = {gridpoints[k]:.3f} (grid "
            f"point {k}); {gravity_note(near=k) or pair_note(k)}. Try another grid size")
    raise InfeasibleError(
        f"TOPP failed ({pd.return_code}) with no empty controllable set; "
        f"{gravity_note() or pair_note(0)}")
