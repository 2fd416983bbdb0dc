"""Time-optimal parameterization of a joint path under torque and velocity bounds (Sec. 2.2).

:func:`solve` runs TOPP-RA with the setup the pitfalls note (part B) found fast and faithful:
``JointTorqueConstraint`` on the rigid-body inverse dynamics with ``Interpolation``,
``JointVelocityConstraint`` (2.7), the seidel solver, ``ParametrizeConstAccel``. TOPP-RA imposes
the bounds at its grid points only, so the result is resampled and, where it exceeds a bound in
between, solved again on a refined grid (:func:`refinement_text`). An infeasible path raises
:class:`~labkit.errors.InfeasibleError` saying where and which joint (:mod:`labkit.ch2.topp.diagnose`).
"""
from __future__ import annotations

import logging
import math
import time

import numpy as np
import toppra.algorithm as ta
import toppra.constraint as tc
from toppra.algorithm import ParameterizationReturnCode

from labkit.ch2.topp.constraints import constraints, limits, path_of
from labkit.ch2.topp.diagnose import describe_joint, fail
from labkit.ch2.topp.phase import mvc_t, mvc_velocity
from labkit.ch2.topp.result import ToppResult
from labkit.errors import InfeasibleError, InputError, Param

_log = logging.getLogger("toppra")

#: the docs' promise (docs/results.md): the resampled trajectory keeps |τ| ≤ 1.01 τ_lim and |q̇| ≤ 1.01 q̇_lim
BOUND_TOL = 1.01
#: how many times :func:`solve` re-solves with tightened bounds before giving up
MAX_REFINEMENTS = 4


def solve(robot, jpath, tau_scale=1.0, qd_scale=1.0, velocity_limits=True, grid=1000,
          sd_start=0.0, sd_end=0.0, n_per_grid=10, refine=True) -> ToppResult:
    """Minimum-time s(t) of ``jpath`` under |τ| ≤ tau_scale·τ_max and (``velocity_limits``) |q̇| ≤
    qd_scale·q̇_max (2.5)-(2.8), ṡ(0) = sd_start, ṡ(1) = sd_end, on ``grid`` + 1 gridpoints.

    Between gridpoints |q̇_i| = |q_i'(s)| ṡ can pass q̇_i^max (the UR10 circle with ACC does): where the
    resampled trajectory exceeds a bound by more than :data:`BOUND_TOL` and ``refine`` is on, it is solved
    again, up to :data:`MAX_REFINEMENTS` − 1 times with the offending segments split (:func:`_subdivide`),
    then once with those joints' bounds divided by their excess (``ToppResult.refinements``). MVC_t and
    MVC_v are those of the pass returned. InfeasibleError (where along s, which joint) when none is feasible.
    """
    path = path_of(jpath)
    if robot.dof != path.dof:
        raise InputError(f"the joint path has {path.dof} joints but {robot.name} has {robot.dof}")
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 2:
        raise InputError(f"grid must be an integer ≥ 2 (number of TOPP segments; 1000 is the "
                         f"default), got {grid!r}")
    for name, v in (("sd_start", sd_start), ("sd_end", sd_end)):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v >= 0):
            raise InputError(f"{name} must be a finite number ≥ 0 (0 = at rest), got {v!r}")
    tau_lim, qd_lim = limits(robot, tau_scale, qd_scale)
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
            raise InfeasibleError((f"after {len(refinements)} refinement(s) to keep the bounds between "
                                   f"the grid points ({refinement_text(refinements)}): ", e),
                                  hint=e.hint_parts, **e.fields()) from None
        res.refinements = refinements
        over = _excess(res)
        if not over or not refine:
            return _add_mvcs(res)
        kind, j, r, s_at = max(over, key=lambda o: o[2])
        if attempt == MAX_REFINEMENTS:
            bound = "torque" if kind == "|τ|" else "velocity"
            raise InfeasibleError(
                f"TOPP could not keep {kind} of {describe_joint(robot, j)} within {BOUND_TOL:g}× its bound "
                f"between the grid points: still {r:.4f}× at s = {s_at:.3f} after "
                f"{MAX_REFINEMENTS} refinements ({refinement_text(refinements)})",
                hint=("try a finer ", Param("grid"), " or a smoother joint path"), s=s_at, joint=j + 1,
                bound=bound, value=r, limit=BOUND_TOL)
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
    """Split each segment exceeding a bound by more than half the tolerance into k = ceil(sqrt(excess /
    half)) pieces (2 ≤ k ≤ 8: the excess shrinks as the square of the length), its neighbours into 2.
    Returns (new grid, segments split)."""
    half = 0.5 * (BOUND_TOL - 1.0)
    r = res.saturation()
    nseg = gridpoints.size - 1
    seg = np.clip(np.searchsorted(gridpoints, res.s_t, side="right") - 1, 0, nseg - 1)
    e = np.zeros(nseg)
    np.maximum.at(e, seg, r - 1.0)
    k = np.where(e > half, np.clip(np.ceil(np.sqrt(np.maximum(e, half) / half)), 2, 8), 1).astype(int)
    near = np.zeros(nseg, bool)
    near[1:] |= k[:-1] > 1
    near[:-1] |= k[1:] > 1
    k = np.where((k == 1) & near, 2, k)
    pts = [np.linspace(gridpoints[i], gridpoints[i + 1], k[i] + 1)[1:] for i in range(nseg)]
    return np.concatenate([gridpoints[:1], *pts]), int(np.count_nonzero(k > 1))


def _excess(res) -> list:
    """(kind, joint, ratio, s of the worst sample) of each joint whose resampled |τ| or |q̇| passes BOUND_TOL."""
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
    """One TOPP-RA solve imposing ``tau_topp``, ``qd_topp``, ratios against the user's ``tau_lim``, ``qd_lim``."""
    t0 = time.perf_counter()
    cons = constraints(robot, tau_topp, qd_topp, velocity_limits,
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
        fail(robot, path, inst, gridpoints, tau_topp, qd_topp, velocity_limits, sd_start, sd_end)
    sd = np.asarray(pd.sd_vec, float)
    sdd = np.asarray(pd.sdd_vec, float)
    if not np.all(np.isfinite(sd)):
        fail(robot, path, inst, gridpoints, tau_topp, qd_topp, velocity_limits, sd_start, sd_end)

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
    """MVC_t (a torque-only TOPPRA instance) and MVC_v of the bounds ``res`` imposed, on its grid."""
    t1 = time.perf_counter()
    res.mvc_t, res.mvc_t_capped = mvc_t(res.robot, res.path, res.grid, res.tau_lim_topp)
    res.mvc_v = mvc_velocity(res.path(res.grid, 1), res.qd_lim_topp)
    res.timing["mvc_s"] = time.perf_counter() - t1
    return res
