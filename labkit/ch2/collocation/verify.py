"""What the optimum of (2.31) gives the rest of Ch. 2 and how well it holds: an independent check
(:func:`check_solution`), its Cartesian curve and joint path (:func:`cartesian_path_of`,
:func:`joint_path_of`) for the two-step methods (Fig. 2.3), TOPP on it (:func:`topp_gap`)."""
from __future__ import annotations

from typing import Optional

import numpy as np

from labkit.ch2.collocation.nlp import CollocationResult
from labkit.errors import InputError


def check_solution(robot, res: CollocationResult, per_interval: int = 8, integrate: bool = True) -> dict:
    """How well a solution of (2.31) holds, measured apart from the NLP: ``knot_tau_excess`` /
    ``knot_qd_excess`` (worst |τ_i|/τ_bound,i − 1, |q̇_i|/q̇_bound,i − 1 at the knots) and ``tau_excess``
    / ``qd_excess`` (on the interpolants, ``per_interval`` samples an interval); ``q0_error``,
    ``qd0_error``, ``qdf_error``, ``terminal_error``; ``residual`` (max |M q̈ + n − τ| at the knots,
    Pinocchio's M, n); with ``integrate``, q̈ = aba(q, q̇, τ(t)) driven open loop by the interpolated τ,
    per interval (``defect_q``, ``defect_qd``) and over the horizon (``end_q_error``, ``end_qd_error``)."""
    from scipy.integrate import solve_ivp

    tb, vb = res.tau_bound, res.qd_bound  # inf where a joint has no bound
    ts = np.linspace(0, res.tf, res.N * per_interval + 1)
    q_s, qd_s, u_s = res.sample(ts)
    out = {
        "knot_tau_excess": float(np.max(np.abs(res.tau) / tb) - 1),
        "knot_qd_excess": float(np.max(np.abs(res.qd) / vb) - 1),
        "tau_excess": float(np.max(np.abs(u_s) / tb) - 1),
        "qd_excess": float(np.max(np.abs(qd_s) / vb) - 1),
        "q0_error": float(np.max(np.abs(res.q[0] - res.q0))),
        "qd0_error": float(np.max(np.abs(res.qd[0]))),
        "qdf_error": float(np.max(np.abs(res.qd[-1]))),
        "residual": float(max(np.max(np.abs(robot.rnea(q, v, a) - u))
                              for q, v, a, u in zip(res.q, res.qd, res.qdd, res.tau))),
    }
    if res.terminal == "xf":
        out["terminal_error"] = float(np.linalg.norm(robot.fk(res.q[-1]) - res.target))
    else:
        out["terminal_error"] = float(np.linalg.norm(res.q[-1] - res.target))
    out["q_limit_excess"] = float(max(np.max(robot.q_min - q_s), np.max(q_s - robot.q_max), -np.inf))
    if not integrate:
        return out
    n = robot.dof

    def rhs(t, y):
        _, _, u = res.sample([t])
        return np.concatenate([y[n:], robot.aba(y[:n], y[n:], u[0])])

    dq = dv = 0.0
    y = np.concatenate([res.q[0], res.qd[0]])
    for k in range(res.N):
        span = (res.t[k], res.t[k + 1])
        y1 = solve_ivp(rhs, span, np.concatenate([res.q[k], res.qd[k]]), rtol=1e-10, atol=1e-12).y[:, -1]
        dq = max(dq, float(np.max(np.abs(y1[:n] - res.q[k + 1]))))
        dv = max(dv, float(np.max(np.abs(y1[n:] - res.qd[k + 1]))))
        # the knots of τ are kinks of the interpolant: the horizon piece by piece so the step control sees them
        y = solve_ivp(rhs, span, y, rtol=1e-10, atol=1e-12).y[:, -1]
    out["defect_q"], out["defect_qd"] = dq, dv
    out["end_q_error"] = float(np.max(np.abs(y[:n] - res.q[-1])))
    out["end_qd_error"] = float(np.max(np.abs(y[n:] - res.qd[-1])))
    if res.terminal == "xf":
        out["end_task_error"] = float(np.linalg.norm(robot.fk(y[:n]) - res.target))
    return out


def _knots_or_samples(res: CollocationResult, samples: Optional[int]):
    """(t, q) at the knots (``samples=None``) or at ``samples`` instants of the scheme's interpolant."""
    if samples is None:
        return res.t, res.q
    if int(samples) < 2:
        raise InputError(f"samples must be ≥ 2 (or None for the knots), got {samples!r}")
    t = np.linspace(0, res.tf, int(samples))
    return t, res.sample(t)[0]


def cartesian_path_of(robot, res: CollocationResult, samples: Optional[int] = None):
    """The optimum's task-space curve (Fig. 2.3), f(q*(t_k)) joined by a chord-length :class:`labkit.paths.Spline`;
    ``samples=None``: the knots, as the thesis; an integer resamples the scheme's interpolant first."""
    from labkit.paths import Spline

    pts = np.array([robot.fk(q) for q in _knots_or_samples(res, samples)[1]])
    # a knot where the arm is at rest in task space (e.g. a pure self-motion step) would repeat a point
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9]
    keep[-1] = True
    pts = pts[keep]
    if len(pts) > 2 and np.linalg.norm(pts[-1] - pts[-2]) <= 1e-9:
        pts = np.delete(pts, -2, axis=0)
    return Spline(pts)


def joint_path_of(res: CollocationResult, param: str = "chord", samples: Optional[int] = None):
    """The optimum's joint path (a not-a-knot spline, the thesis' TOPP input); ``param`` "chord" (joint chord
    length) or "time" (s = t / t_f); ``samples`` as in :func:`cartesian_path_of`."""
    from labkit.ch2.joint_path import JointPath

    if param not in ("chord", "time"):
        raise InputError(f"param must be 'chord' or 'time', got {param!r}")
    t, q = _knots_or_samples(res, samples)
    if param == "time":
        s = t / res.tf
    else:
        step = np.linalg.norm(np.diff(q, axis=0), axis=1)
        keep = np.r_[True, step > 1e-12]
        q, step = q[keep], step[step > 1e-12]
        s = np.concatenate([[0.0], np.cumsum(step)]) / step.sum()
    return JointPath(s, q, info={"source": "collocation", "param": param, "tf": res.tf})


def topp_gap(robot, res: CollocationResult, grid: int = 1000, param: str = "chord",
             samples: Optional[int] = None) -> dict:
    """TOPP's t_f (same bounds, rest to rest) on the collocation joint path beside the collocation t_f.
    The thesis found them "exactly equal"; TOPP enforces the bounds all along the spline, collocation at
    its points only, so TOPP's is a little longer and the gap shrinks as N grows."""
    from labkit.ch2 import topp

    jp = joint_path_of(res, param=param, samples=samples)
    tr = topp.solve(robot, jp, tau_scale=res.tau_scale, qd_scale=res.qd_scale,
                    velocity_limits=bool(np.all(np.isfinite(res.qd_bound))), grid=int(grid))
    return {"tf_collocation": res.tf, "tf_topp": float(tr.tf), "gap": float(tr.tf) - res.tf,
            "gap_rel": (float(tr.tf) - res.tf) / res.tf, "param": param, "grid": int(grid),
            "N": res.N, "scheme": res.scheme}
