"""Why a path cannot be time-parameterized: where, which joint and bound, needed against allowed torque."""
from __future__ import annotations

import logging
import math

import numpy as np

from labkit.ch2.topp.constraints import inv_dyn
from labkit.ch2.topp.phase import abc, mvc_torque, mvc_velocity
from labkit.errors import InfeasibleError, Param

_log = logging.getLogger("toppra")


def _gravity_violations(robot, path, gridpoints, tau_lim):
    """|c_i(s)|/τ_i^max at the gridpoints: > 1 means joint i cannot even hold the arm still."""
    q = path(gridpoints)
    z = np.zeros(q.shape[1])
    rnea = inv_dyn(robot)
    c = np.array([rnea(q[k], z, z) for k in range(len(gridpoints))])
    return c, np.abs(c) / tau_lim[None, :]


def describe_joint(robot, i):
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


def fail(robot, path, inst, gridpoints, tau_lim, qd_lim, velocity_limits, sd_start, sd_end):
    """Raise the InfeasibleError of TOPP-RA's failure on ``inst``: where along s (the first empty
    controllable set of the backward pass, or the start), joint, bound, torque needed and allowed."""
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
        """(message parts, fields) when some joint cannot even hold the arm still, else None."""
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
        parts = (f"{describe_joint(robot, j)} limits it: holding the arm on the path against gravity "
                 f"needs |τ| = {abs(c[k, j]):.4g} N·m at s = {gridpoints[k]:.3f} but its bound is "
                 f"{tau_lim[j]:.4g} N·m (at rest the bound is exceeded on "
                 f"{_interval(bad[:, j], gridpoints)}, worst {abs(c[kw, j]):.4g} N·m at "
                 f"s = {gridpoints[kw]:.3f}; moving, the inertial torques can help only part of "
                 f"the way). Raise ", Param("tau_scale"), ", or choose a path/method whose joint path needs "
                 "less torque there")
        return parts, {"joint": j + 1, "bound": "torque", "value": float(abs(c[k, j])), "limit": float(tau_lim[j])}

    def pair_note(k):
        """(message parts, fields): the joints whose torque bounds set MVC_t at grid point k."""
        a, b, cc = abc(robot, path, gridpoints[k:k + 1])
        mvc, pair = mvc_torque(a, b, cc, tau_lim, return_pair=True)
        i, j = (int(v) for v in pair[0])
        if i < 0:
            return ((f"{describe_joint(robot, worst_joint)} is closest to its torque bound along the path "
                     f"(|g| up to {ratio[:, worst_joint].max():.0%} of τ_max)",),
                    {"joint": worst_joint + 1, "bound": "torque"})
        who = describe_joint(robot, i) if i == j else f"{describe_joint(robot, i)} and {describe_joint(robot, j)}"
        return ((f"the torque bounds of {who} limit it there (MVC_t = {mvc[0]:.4g} at s = {gridpoints[k]:.3f})",),
                {"joint": i + 1, "bound": "torque"})

    nan_rows = np.flatnonzero(np.isnan(K).any(axis=1))
    empty = np.flatnonzero(K[:, 0] > K[:, 1] + 1e-9)
    bad_rows = np.union1d(nan_rows, empty)
    if bad_rows.size:
        k = int(bad_rows.max())  # the backward pass runs from s = 1 and stops at the first failure
        why, fields = gravity_note(near=k) or pair_note(k)
        raise InfeasibleError(
            (f"the path is not time-parameterizable: no controllable velocity at s = "
             f"{gridpoints[k]:.3f} (TOPP backward pass, grid point {k} of {len(gridpoints) - 1}; "
             f"from there to s = 1 no motion within the bounds ends at ṡ = {sd_end:g}). ", *why),
            s=float(gridpoints[k]), **fields)
    x0 = float(sd_start) ** 2
    if x0 + 1e-5 < K[0, 0] or K[0, 1] + 1e-5 < x0:
        lo, hi = math.sqrt(max(K[0, 0], 0.0)), math.sqrt(max(K[0, 1], 0.0))
        if x0 > K[0, 1] and velocity_limits:
            mv = mvc_velocity(path(gridpoints[:1], 1), qd_lim)[0]
            if sd_start > mv:
                j = int(np.argmax(np.abs(path(gridpoints[:1], 1)[0]) / qd_lim))
                why, fields = ((f"{describe_joint(robot, j)}'s velocity bound {qd_lim[j]:.4g} rad/s caps ṡ(0) "
                                f"at {mv:.4g}",), {"joint": j + 1, "bound": "velocity", "limit": float(qd_lim[j])})
            else:
                why, fields = pair_note(0)
        else:
            why, fields = gravity_note(near=0) or pair_note(0)
        raise InfeasibleError(
            (f"start velocity not controllable: ṡ(0) = {sd_start:g} but only ṡ(0) ∈ "
             f"[{lo:.4g}, {hi:.4g}] can reach s = 1 within the bounds (at s = 0.000). ", *why), s=0.0, **fields)
    sd = pd.sd_vec
    if sd is not None and np.isnan(sd).any():
        k = int(np.flatnonzero(np.isnan(sd))[0])
        why, fields = gravity_note(near=k) or pair_note(k)
        raise InfeasibleError(
            (f"the TOPP forward pass broke down numerically at s = {gridpoints[k]:.3f} (grid point {k}); ",
             *why, ". Try another grid size"), s=float(gridpoints[k]), **fields)
    why, fields = gravity_note() or pair_note(0)
    raise InfeasibleError((f"TOPP failed ({pd.return_code}) with no empty controllable set; ", *why), **fields)
