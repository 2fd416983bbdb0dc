"""Why a plan takes the time it takes, for the tables where ACC is not the fastest: Sec. 2.4 explains
its orderings by the joint paths and the MVCs; these are the same quantities, measured.

Example:
    >>> from labkit.ch2.plan import plan
    >>> r = plan("planar3r", task="line", method="pgv", ds=0.01, grid=100)
    >>> d = explain(r)
    >>> sorted(d)[:4], d["dominant"].split()[0]
    (['bound_shares', 'dominant', 'joint_path_length', 'max_qp'], 'torque')
"""
from __future__ import annotations

import numpy as np

#: a bound counts as holding the motion back where the joint is within this fraction of it
LEVEL = 0.98
#: samples of the joint path :func:`null_space_share` evaluates J at
NULL_SAMPLES = 201


def _weights(t: np.ndarray) -> np.ndarray:
    """The time each resampled instant stands for (half the gaps to its neighbours)."""
    dt = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    return w


def bound_shares(topp, level: float = LEVEL) -> dict:
    """Share of t_f each bound holds the motion back: ``tau<i>``, ``qd<i>`` (1-based) and ``none`` (no joint
    within ``level`` of a bound); at every instant the bound nearest to active (of those TOPP imposed) counts."""
    t = np.asarray(topp.t, float)
    r = [np.abs(np.asarray(topp.tau, float)) / np.asarray(topp.tau_lim_topp, float)]
    keys = [f"tau{i + 1}" for i in range(r[0].shape[1])]
    if topp.velocity_limits:
        r.append(np.abs(np.asarray(topp.qd, float)) / np.asarray(topp.qd_lim_topp, float))
        keys += [f"qd{i + 1}" for i in range(r[1].shape[1])]
    ratio = np.hstack(r)
    top = np.argmax(ratio, axis=1)
    active = ratio[np.arange(t.size), top] >= level
    w = _weights(t)
    total = float(w.sum()) or 1.0
    out = {k: share for j, k in enumerate(keys) if (share := float(w[active & (top == j)].sum()) / total) > 0}
    out["none"] = float(w[~active].sum()) / total
    return out


def shares_text(shares: dict, top: int = 3) -> str:
    """'q̇5 71 %, τ2 20 %' from :func:`bound_shares` (the largest ``top``, 'none' left out).

    Example:
        >>> shares_text({"qd5": 0.71, "tau2": 0.2, "none": 0.09})
        'q̇5 71 %, τ2 20 %'
    """
    named = sorted(((v, k) for k, v in shares.items() if k != "none"), reverse=True)[:top]

    def label(k):
        return ("q̇" + k[2:]) if k.startswith("qd") else ("τ" + k[3:])

    return ", ".join(f"{label(k)} {100 * v:.0f} %" for v, k in named) or "no bound active"


def dominant(shares: dict, top: int = 3) -> str:
    """The kind of bound that holds the motion back longest (summed over joints), with the largest ``top`` bounds,
    that kind's first and the other's after a semicolon (so a large bound of the other kind seems no contradiction).

    Example:
        >>> dominant({"tau2": 0.32, "qd3": 0.32, "qd2": 0.14, "none": 0.22})
        'velocity (q̇3 32 %, q̇2 14 %; τ2 32 %)'
    """
    tau = sum(v for k, v in shares.items() if k.startswith("tau"))
    qd = sum(v for k, v in shares.items() if k.startswith("qd"))
    kind = "velocity" if qd > tau else "torque"
    named = sorted(((v, k) for k, v in shares.items() if k != "none"), reverse=True)[:top]
    prefix = "qd" if kind == "velocity" else "tau"
    groups = [{k: shares[k] for _, k in named if k.startswith(prefix) == first} for first in (True, False)]
    text = "; ".join(shares_text(g, top) for g in groups if g)
    return f"{kind} ({text or 'no bound active'})"


def null_space_share(robot, jpath, samples: int = NULL_SAMPLES) -> float:
    """∫‖(I − J⁺J) q'‖ ds / ∫‖q'‖ ds (0: no self-motion; near 1: mostly), J⁺ the plain pseudoinverse, on ``samples``."""
    s = np.linspace(float(jpath.s[0]), float(jpath.s[-1]), int(samples))
    q, qp = jpath(s), jpath(s, 1)
    null = np.empty(s.size)
    for k in range(s.size):
        J = robot.J(q[k])
        null[k] = np.linalg.norm(qp[k] - np.linalg.pinv(J) @ (J @ qp[k]))
    total = np.trapezoid(np.linalg.norm(qp, axis=1), s)
    return float(np.trapezoid(null, s) / total) if total > 0 else 0.0


def explain(result) -> dict:
    """A plan's t_f and its causes: path length, max |q'_i|, :func:`bound_shares`, :func:`dominant`, self-motion."""
    shares = bound_shares(result.topp)
    return {"tf": float(result.tf), "joint_path_length": float(result.jpath.length),
            "max_qp": float(np.abs(result.jpath.qp).max()), "bound_shares": shares,
            "dominant": dominant(shares), "null_space_share": null_space_share(result.robot, result.jpath)}


def contrast(slow_label: str, slow: dict, fast_label: str, fast: dict) -> str:
    """One sentence on why ``slow`` (an :func:`explain` dict) takes longer than ``fast``.

    Example:
        >>> a = {"tf": 2.0, "joint_path_length": 9.0, "null_space_share": 0.6, "dominant": "velocity (q̇3 80 %)"}
        >>> b = {"tf": 1.0, "joint_path_length": 3.0, "null_space_share": 0.1, "dominant": "torque (τ1 90 %)"}
        >>> contrast("ACC", a, "PGV", b)
        'ACC 2 s against PGV 1 s (+100 %): joint path 9.00 rad against 3.00 (×3.00), 60 % of it null-space motion against 10 %; ACC held by velocity (q̇3 80 %), PGV by torque (τ1 90 %)'
    """
    ratio = slow["joint_path_length"] / fast["joint_path_length"] if fast["joint_path_length"] > 0 else float("inf")
    return (f"{slow_label} {slow['tf']:.4g} s against {fast_label} {fast['tf']:.4g} s "
            f"(+{100 * (slow['tf'] / fast['tf'] - 1):.0f} %): joint path {slow['joint_path_length']:.2f} rad against "
            f"{fast['joint_path_length']:.2f} (×{ratio:.2f}), {100 * slow['null_space_share']:.0f} % of it null-space "
            f"motion against {100 * fast['null_space_share']:.0f} %; {slow_label} held by {slow['dominant']}, "
            f"{fast_label} by {fast['dominant']}")
