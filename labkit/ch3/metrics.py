"""Performance indices of a closed-loop run (thesis Sec. 3.5): the mean torque norm (1/t_f) ∫ ‖τ‖ dt
of Tables 3.1-3.3; the peak ‖τ‖ and its late/early ratio (Fig. 3.3: MTN's "sudden and high peak ...
near the end"); ‖q̇‖ over time and at the end (Figs. 3.2-3.3); the Cartesian error; an oscillation
number of ‖q̇‖ (Figs. 3.7, 3.12, 3.15, :func:`oscillation`).

Example:
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.0, 101)
    >>> tau = np.column_stack([np.full_like(t, 3.0), np.full_like(t, 4.0)])
    >>> round(mean_tau_norm(t, tau), 12), peak_tau_norm(tau)
    (5.0, 5.0)
"""
from __future__ import annotations

import numpy as np

from labkit.errors import InputError

#: default low-pass window of :func:`oscillation` [s]
OSC_WINDOW = 0.1


def norms(a) -> np.ndarray:
    """Row-wise Euclidean norm: ‖τ(t_k)‖ or ‖q̇(t_k)‖ for every sample."""
    return np.linalg.norm(np.atleast_2d(np.asarray(a, float)), axis=1)


def mean_tau_norm(t, tau) -> float:
    """(1/t_f) ∫_0^{t_f} ‖τ‖₂ dt (text before Table 3.1), trapezoid rule over the samples.

    Example:
        >>> mean_tau_norm([0.0, 1.0, 2.0], [[0.0], [2.0], [0.0]])
        1.0
    """
    t = np.asarray(t, float)
    if t.size < 2 or t[-1] <= t[0]:
        raise InputError("mean torque norm needs at least two samples spanning a positive time")
    return float(np.trapezoid(norms(tau), t)) / float(t[-1] - t[0])


def peak_tau_norm(tau) -> float:
    """max_k ‖τ_k‖₂ (Table 3.1, second row)."""
    return float(norms(tau).max())


def peak_ratio(t, tau) -> float:
    """max ‖τ‖ of the second half / of the first: ≫ 1 for a late peak (MTN, Fig. 3.3), ~1 if symmetric (Fig. 3.2)."""
    return norm_peak_ratio(t, norms(tau))


def norm_peak_ratio(t, tn) -> float:
    """:func:`peak_ratio` of the torque norms ``tn`` = ‖τ(t_k)‖ themselves."""
    t = np.asarray(t, float)
    half = t <= t[0] + 0.5 * (t[-1] - t[0])
    first = float(tn[half].max())
    return float(tn[~half].max()) / first if first > 0 else float("inf")


def task_error(x, x_d) -> np.ndarray:
    """‖x_d(t_k) − f(q_k)‖ at every sample."""
    return norms(np.asarray(x_d, float) - np.asarray(x, float))


def tau_limit_ratio(tau, tau_max) -> tuple[float, int, int]:
    """max_{k,i} |τ_i(t_k)| / τ_max,i with its sample k and joint i (> 1: beyond the bounds (2.3)).

    Example:
        >>> tau_limit_ratio([[10.0, -5.0], [30.0, 80.0]], [20.0, 100.0])
        (1.5, 1, 0)
    """
    tau = np.atleast_2d(np.asarray(tau, float))
    lim = np.asarray(tau_max, float)
    if lim.shape != (tau.shape[1],) or not np.all(lim > 0):
        raise InputError(f"tau_max must be {tau.shape[1]} positive limits, got {lim.tolist()}")
    u = np.abs(tau) / lim
    k, i = np.unravel_index(int(np.argmax(u)), u.shape)
    return float(u[k, i]), int(k), int(i)


def joint_limit_violations(t, q, q_min, q_max) -> list[dict]:
    """Joints whose q_i(t_k) leaves [q_min,i, q_max,i] (infinite bounds never trip): per joint
    ``joint`` (1-based), ``worst`` value, ``range``, ``excess`` [rad] and ``first_t``.

    Example:
        >>> joint_limit_violations([0.0, 0.1, 0.2], [[0.0, 1.0], [0.5, 2.5], [0.2, 3.0]],
        ...                        [-1.0, -2.0], [1.0, 2.0])
        [{'joint': 2, 'worst': 3.0, 'range': [-2.0, 2.0], 'excess': 1.0, 'first_t': 0.1}]
    """
    t = np.asarray(t, float)
    q = np.atleast_2d(np.asarray(q, float))
    lo, hi = np.broadcast_to(np.asarray(q_min, float), q.shape[1:]), np.broadcast_to(np.asarray(q_max, float), q.shape[1:])
    out = []
    for i in range(q.shape[1]):
        below, above = lo[i] - q[:, i], q[:, i] - hi[i]  # > 0 outside
        over = np.maximum(below, above)
        if not np.any(over > 0):
            continue
        k = int(np.argmax(over))
        out.append({"joint": i + 1, "worst": float(q[k, i]), "range": [float(lo[i]), float(hi[i])],
                    "excess": float(over[k]), "first_t": float(t[int(np.argmax(over > 0))])})
    return out


def moving_average(y, width: int) -> np.ndarray:
    """Centred moving average over ``width`` (odd) samples, the ends padded by point reflection
    (2 y_0 − y_i): a ramp has no residual, so rest-to-rest starts and ends are no oscillation.

    Example:
        >>> moving_average([0.0, 1.0, 2.0, 3.0, 4.0], 3).tolist()
        [0.0, 1.0, 2.0, 3.0, 4.0]
    """
    y = np.asarray(y, float)
    w = max(1, int(width)) | 1
    h = min(w // 2, y.size - 1)
    if h < 1:
        return y.copy()
    w = 2 * h + 1
    pad = np.concatenate([2 * y[0] - y[h:0:-1], y, 2 * y[-1] - y[-2:-h - 2:-1]])
    c = np.cumsum(np.concatenate([[0.0], pad]))
    return (c[w:] - c[:-w]) / w


def oscillation(t, qd, window: float = OSC_WINDOW) -> float:
    """Oscillation number of ‖q̇(t)‖ [rad/s], osc = sqrt((1/t_f) ∫ (v − v̄_w)² dt), v = ‖q̇‖, v̄_w its
    centred moving average over ``window`` s: the energy faster than about 1/window Hz. A smooth
    rest-to-rest profile scores near 0, MTN's oscillations on the UR10 and LWR (Figs. 3.7, 3.12) far above.

    Example:
        >>> t = np.linspace(0, 2, 201)
        >>> smooth = np.column_stack([np.sin(np.pi * t / 2), 0 * t])
        >>> wiggly = smooth + 0.1 * np.column_stack([np.sin(2 * np.pi * 25 * t), 0 * t])
        >>> oscillation(t, smooth) < 1e-3 < 0.05 < oscillation(t, wiggly)
        True
    """
    t = np.asarray(t, float)
    v = norms(qd)
    if t.size < 3:
        return 0.0
    ts = float(np.median(np.diff(t)))
    width = int(round(window / ts)) | 1
    res = v - moving_average(v, width)
    return float(np.sqrt(float(np.trapezoid(res ** 2, t)) / float(t[-1] - t[0])))


def summary(run, window: float = OSC_WINDOW) -> dict:
    """All indices of one :class:`labkit.ch3.loop.Run` (the ``--json`` fields)."""
    v = norms(run.qd)
    e = task_error(run.x, run.x_d)
    out = {
        "robot": run.robot, "task": run.task, "method": run.method,
        "mean_tau_norm": mean_tau_norm(run.t, run.tau),
        "peak_tau_norm": peak_tau_norm(run.tau),
        "peak_ratio_2nd_1st_half": peak_ratio(run.t, run.tau),
        "final_qd_norm": float(v[-1]),
        "max_qd_norm": float(v.max()),
        "max_task_error": float(e.max()),
        "mean_task_error": float(np.trapezoid(e, run.t)) / float(run.t[-1] - run.t[0]),
        "oscillation": oscillation(run.t, run.qd, window),
        "status": run.status,
        "completed": run.ok,  # False only when the divergence rule stopped the run
        # the first sample whose state was invalid (None: completed); t_end is the last valid one
        "diverged_at": getattr(run, "diverged_at", None),
        "warnings": list(getattr(run, "warnings", [])),
        "tau_limit_ratio": getattr(run, "tau_limit_ratio", None),
        "q_limit_violations": list(getattr(run, "q_limit_violations", [])),
        "t_end": float(run.t[-1]),
        # ‖f(q0) − x_d(0)‖ [m]: how far the start was from the path (after shift_path: ~0)
        "start_offset": float(getattr(run, "start_offset", 0.0)),
    }
    if run.qp_gap is not None:
        out["qp_gap"] = run.qp_gap
    out["params"] = run.params
    out["us_per_step"] = {k: round(float(x), 2) for k, x in run.timings.items()}
    out["real_time_factor"] = run.real_time_factor
    return out
