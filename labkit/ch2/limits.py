"""Joint position ranges along a Ch. 2 joint path: reported, not imposed (the thesis' Ch. 2 imposes
torque (2.4) and velocity (2.7) bounds only). The remedy the thesis names, the joint-range objective
of (1.15), is every method's ``joint_range`` weight (:func:`labkit.ch2.methods.with_joint_range`).
"""
from __future__ import annotations

import numpy as np

#: why joint ranges are reported and not imposed (said in every warning about them)
Q_LIMITS_WHY = ("the thesis' Ch. 2 experiments do not impose joint position limits, so labkit "
                "reports them and does not enforce them; --joint-range K adds the joint-range objective "
                "k(q) of (1.15) in the null space")


def has_ranges(robot) -> bool:
    """Whether any joint of ``robot`` has a finite position range (a planar arm's have none)."""
    return bool(np.any(np.isfinite(robot.q_min) & np.isfinite(robot.q_max)))


def beyond(violations) -> float:
    """How far [rad] the farthest joint of :func:`q_limit_violations` goes outside its range (0: within).

        >>> round(beyond([{"worst": 3.2, "q_min": -2.97, "q_max": 2.97}]), 3)
        0.23
    """
    return max((max(v["worst"] - v["q_max"], v["q_min"] - v["worst"]) for v in violations), default=0.0)


def q_limit_violations(robot, jpath) -> list:
    """The joints whose q_i(s) leave [q_min,i, q_max,i], a dict each: joint (1-based), name, worst,
    q_min, q_max, s (where it first leaves), as labkit.ch3.metrics.joint_limit_violations finds them.

    Example:
        >>> from labkit.model.robot import load
        >>> from labkit.ch2.joint_path import JointPath
        >>> r = load("lwr4"); s = np.linspace(0, 1, 11)
        >>> v = q_limit_violations(r, JointPath(s, np.outer(s, [0, 0, 0, 0, 4.0, 0])))
        >>> [(d["joint"], d["worst"], round(d["s"], 1)) for d in v]
        [(5, 4.0, 0.8)]
    """
    from labkit.ch3.metrics import joint_limit_violations  # the same test along t

    return [{"joint": v["joint"], "name": robot.active_joint_names[v["joint"] - 1], "worst": v["worst"],
             "q_min": v["range"][0], "q_max": v["range"][1], "s": v["first_t"]}
            for v in joint_limit_violations(jpath.s, jpath.q, robot.q_min, robot.q_max)]


def range_text(lo: float, hi: float) -> str:
    """'±2.967' for a symmetric range, '[a, b]' otherwise.

    Example:
        >>> range_text(-2.967, 2.967), range_text(-1.0, 2.0)
        ('±2.967', '[-1, 2]')
    """
    return f"±{hi:.4g}" if abs(lo + hi) < 1e-9 else f"[{lo:.4g}, {hi:.4g}]"


def ranges_text(violations) -> str:
    """A summary's line: 'within', or per joint where it first leaves its range and how far it goes
    (the dicts of :func:`q_limit_violations`, along s, or joint_limit_violations', along t).

    Example:
        >>> ranges_text([{"joint": 5, "worst": 4.964, "q_min": -2.967, "q_max": 2.967, "s": 0.224}])
        'joint 5 leaves ±2.967 rad at s = 0.224, reaches 4.964 rad'
        >>> ranges_text([])
        'within'
    """
    if not violations:
        return "within"
    out = []
    for v in violations:
        lo, hi = v["range"] if "range" in v else (v["q_min"], v["q_max"])
        at = f"t = {v['first_t']:.3f} s" if "first_t" in v else f"s = {v['s']:.3f}"
        out.append(f"joint {v['joint']} leaves {range_text(lo, hi)} rad at {at}, reaches {v['worst']:.4g} rad")
    return "; ".join(out)


def q_limit_warnings(robot, q0, violations, joint_range: float = 0.0) -> list:
    """The warning lines for q0 outside the joint ranges and for each joint of ``violations``;
    ``joint_range``: the weight of k(q) (1.15) the plan ran with (then the remedy was on)."""
    q0 = np.asarray(q0, float)
    bad0 = [i for i in range(q0.size) if not robot.q_min[i] <= q0[i] <= robot.q_max[i]]
    out = []
    if bad0:
        out.append("q0 is outside the joint range: " + ", ".join(
            f"joint {i + 1} = {q0[i]:.4g} rad (range {range_text(robot.q_min[i], robot.q_max[i])} rad)"
            for i in bad0))
    for v in violations:
        where = "is outside it from s = 0 (q0)" if v["s"] == 0 else f"leaves it at s = {v['s']:.3f}"
        out.append(f"joint {v['joint']} ({v['name']}) range {range_text(v['q_min'], v['q_max'])} rad: q(s) {where} "
                   f"and reaches {v['worst']:.4g} rad")
    if out and joint_range:
        out[0] += (f" (the joint-range objective k(q) of (1.15) was on, joint_range = {joint_range:g}, and did not "
                   f"keep the path within; a larger weight pulls harder at a cost in t_f, docs/results.md)")
    elif out:  # the reason once, not on every line
        out[0] += f" ({Q_LIMITS_WHY})"
    return out
