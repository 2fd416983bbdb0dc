"""The Cartesian tracking tasks of thesis Sec. 3.5, with the thesis' parameters as defaults.

Each task is a path x(σ) (labkit.paths) with a rest-to-rest timing law (3.28)-(3.33), a start
configuration q0 with f(q0) = x(0), and the controller settings the thesis used for it.
What the thesis leaves out (q0, the path's placement and direction) is labkit's choice and is
documented in each task's ``note``.

Example:
    >>> from labkit.ch3.tasks import get
    >>> task = get("planar3r-hs", "long")
    >>> round(task.length, 4), round(task.tf, 3), task.ts
    (1.1738, 1.822, 0.001)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from labkit.errors import UnknownNameError

SQRT2 = math.sqrt(2.0)


@dataclass
class TrackTask:
    """One tracking task and its thesis defaults (gains as scalars: K = k I)."""

    name: str
    robot: str
    title: str
    path: object  # labkit.paths path
    law: object  # labkit.paths TimingLaw
    q0: np.ndarray
    ts: float
    kp: float
    kd: float
    preview: float  # T of MBP/MBPD [s]
    damping_mtnd: float  # D of MTND
    damping_k: float  # D_k of MBPD
    damping_k1: float  # D_{k+1} of MBPD
    weights: tuple = (1.0, 1.0)
    note: str = ""
    thesis: dict = field(default_factory=dict)  # the thesis' numbers for this task

    @property
    def tf(self) -> float:
        return float(self.law.tf)

    @property
    def length(self) -> float:
        return float(self.path.length)

    def desired(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_d, ẋ_d, ẍ_d (3.28)-(3.29) at the times ``t`` (shape (N, m) each); before 0 and
        after t_f the timing law holds the end points at rest."""
        from labkit import paths

        t = np.atleast_1d(np.asarray(t, float))
        x, xd, xdd = paths.desired(self.path, self.law, t)
        return np.atleast_2d(x), np.atleast_2d(xd), np.atleast_2d(xdd)


# -- path construction (thin adapters onto labkit.paths) ------------------------------------------
def line_from(p0, direction, length):
    """Straight segment from p0 along ``direction`` (normalized) of the given length."""
    from labkit import paths

    p0 = np.asarray(p0, float)
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    return paths.Line(p0, p0 + length * u)


def arc_from(p0, center, normal, angle):
    """Arc starting at p0 around ``center`` (in the plane ⟂ ``normal``; None in 2-D), turning
    ``angle`` rad right-handed about ``normal``."""
    from labkit import paths

    return paths.Arc(np.asarray(center, float), normal, np.asarray(p0, float), angle)


# -- the registry ---------------------------------------------------------------------------------
# 3R (Hollerbach & Suh case). The thesis prints neither q0 nor the direction. The line runs at 45°
# (Δx = Δy; the arm's data: labkit/model/urdfgen.py, README "Robots"); q0 was picked by search_3r below (grid q1 ∈ {0, π/4, ..}, q2 ∈
# {π/6, .., 5π/6}, q3 ∈ {−5π/6, .., π}, all four methods on both paths, model plant): of the 480
# starts it is one of the few where every claim of Sec. 3.5 shows (MTN's late torque peak ≥ 5× the
# first half's, no such peak for MBP/MTND/MBPD, MTND and MBPD end with ‖q̇‖ ≤ 0.05 rad/s, the short
# path ends near rest for all four, task error ~1e-4..1e-3 m) and the one where MBP also has the
# lowest mean torque of the four, as the thesis reports.
Q0_3R = (math.pi, math.pi / 2, -2 * math.pi / 3)
DIR_3R = (1.0, 1.0)  # 45°: Δx = Δy = +0.2 / +0.83 m

_NOTE_3R = ("planar3r-hs: the thesis prints neither q0 nor the direction. The 45° line (Δx = Δy = 0.2 / "
            "0.83 m) is inferred from L1 = 0.2√2, L2 = 0.83√2 and a_max = √2 (1 m/s² per axis); "
            "q0 = (π, π/2, −2π/3) was chosen by a scripted grid search (track_tasks.search_3r) as a "
            "start where all the claims of Sec. 3.5 show.")


def claims_3r(long_runs: dict, short_runs: dict) -> dict:
    """The thesis' claims on the 3R arm (Sec. 3.5, Figs. 3.2-3.3) as booleans, from the
    metrics.summary dicts of the four methods on the long and the short path."""
    L, S = long_runs, short_runs
    others = ("mtnd", "mbp", "mbpd")
    return {
        "mtn_late_peak_5x": L["mtn"]["peak_ratio_2nd_1st_half"] >= 5.0,
        "others_no_late_peak": all(L[m]["peak_ratio_2nd_1st_half"] < 2.0 for m in others),
        "damped_end_at_rest": all(L[m]["final_qd_norm"] <= 0.05 for m in ("mtnd", "mbpd")),
        "short_all_near_rest": all(S[m]["final_qd_norm"] <= 0.05 for m in S),
        # completed = not stopped by the divergence rule (MTN's late peak exceeds the torque
        # limits, a warning, not a failure: the thesis' runs have no torque limits)
        "all_complete": all(r["completed"] for r in list(L.values()) + list(S.values())),
    }


def search_3r(q1s=None, q2s=None, q3s=None, impl="solutions", plant="model", progress=None) -> list[dict]:
    """The search that chose Q0_3R: every start q0 of the grid, the path from f(q0) along
    DIR_3R, all four methods on both paths; rows sorted with the starts meeting every claim
    (:func:`claims_3r`) first, then by the short path's worst final ‖q̇‖. The default grid is
    8 × 5 × 12 starts (about 15 min on one core); pass coarser lists to try it.

    Example:
        >>> rows = search_3r([math.pi], [math.pi / 2], [-2 * math.pi / 3])  # doctest: +SKIP
    """
    import dataclasses

    from labkit import paths
    from labkit.ch3.loop import METHODS, simulate
    from labkit.errors import LabkitError
    from labkit.ch3.metrics import summary
    from labkit.model.robot import load

    q1s = np.arange(8) * math.pi / 4 if q1s is None else q1s
    q2s = np.arange(1, 6) * math.pi / 6 if q2s is None else q2s
    q3s = np.arange(-5, 7) * math.pi / 6 if q3s is None else q3s
    r = load("planar3r-hs")
    rows = []
    grid = [(a, b, c) for a in q1s for b in q2s for c in q3s]
    for i, q0 in enumerate(grid):
        q0 = np.array(q0, float)
        res = {}
        try:
            for which in ("long", "short"):
                base = get("planar3r-hs", which)
                path = line_from(r.fk(q0), DIR_3R, base.length)
                tk = dataclasses.replace(base, path=path, law=paths.bang_bang(base.length, SQRT2), q0=q0)
                res[which] = {m: summary(simulate(r, tk, m, impl=impl, plant=plant)) for m in METHODS}
            c = claims_3r(res["long"], res["short"])
            rows.append({"q0": q0.tolist(), "all_claims": all(c.values()), **c,
                         "mtn_peak_ratio": res["long"]["mtn"]["peak_ratio_2nd_1st_half"],
                         "short_worst_final_qd": max(s["final_qd_norm"] for s in res["short"].values()),
                         "mbp_lowest_mean_tau": min(res["long"], key=lambda m: res["long"][m]["mean_tau_norm"]) == "mbp"})
        except LabkitError as e:
            rows.append({"q0": q0.tolist(), "all_claims": False, "error": str(e)})
        if progress is not None:
            progress(i + 1, len(grid))
    rows.sort(key=lambda x: (not x["all_claims"], x.get("short_worst_final_qd", np.inf)))
    return rows


def _planar3r(which: str) -> TrackTask:
    from labkit import paths
    from labkit.model.robot import load

    r = load("planar3r-hs")
    q0 = np.array(Q0_3R, float)
    d = 0.2 if which == "short" else 0.83
    L = d * SQRT2
    path = line_from(r.fk(q0), DIR_3R, L)
    law = paths.bang_bang(L, SQRT2)
    return TrackTask(
        name=which, robot="planar3r-hs",
        title=f"3R planar arm, {'short' if which == 'short' else 'long'} line L = {L:.4f} m, bang-bang a_max = √2",
        path=path, law=law, q0=q0, ts=1e-3, kp=10.0, kd=1.0, preview=0.1,
        damping_mtnd=10.0, damping_k=10.0, damping_k1=10.0, note=_NOTE_3R,
        thesis={"figure": "Fig. 3.2" if which == "short" else "Fig. 3.3",
                "task_error": "order 1e-4 m"})


# UR10 / LWR starts: the thesis prints none. Starting at the registry home pose (q0(a) of Tables
# 2.4 / 2.6) puts the arm far from a null-space equilibrium, and every method then begins with a
# violent null-space swing under gravity. So q0 is where the home pose *settles* when the arm
# holds f(home) at rest under MTND (D = 10 I, 10 s, model plant): the momentum damping takes the
# self-motion to a stable rest, from which no method gets a kick at t = 0 (see settle_start).
Q0_UR10 = (0.7403, -0.2906, -1.1742, -2.9084, -1.5525)
Q0_LWR = (-0.5578, 1.9693, 0.0196, 1.7259, 2.3962, 0.1938)


def _ur10() -> TrackTask:
    from labkit import paths
    from labkit.model.robot import load

    r = load("ur10")
    q0 = np.array(Q0_UR10)
    x0 = r.fk(q0)
    R = 0.6
    # centre towards the base axis: the half circle sweeps around the base at constant height
    u = -x0[:2] / np.linalg.norm(x0[:2])
    c = x0 + R * np.array([u[0], u[1], 0.0])
    path = arc_from(x0, c, (0, 0, 1), math.pi)
    law = paths.trapezoid(path.length, 0.2, 0.2)
    return TrackTask(
        name="half-circle", robot="ur10",
        title="UR10 half circle R = 0.6 m (1.885 m), trapezoid v_max = a_max = 0.2 (t_f = 10.4 s)",
        path=path, law=law, q0=q0, ts=0.01, kp=300.0, kd=50.0, preview=50 * 0.01,
        damping_mtnd=10.0, damping_k=1.0, damping_k1=1.0,
        note="ur10: the thesis gives no q0, centre or task gains. q0 = the settled home pose "
             "(settle_start), the half circle in the horizontal plane through f(q0) with its centre "
             "0.6 m towards the base axis; Kp = 300, Kd = 50 (the thesis' LWR gains, same V-REP setup "
             "at T_s = 10 ms).",
        thesis={"mean_tau_norm": {"mtn": 63.5, "mtnd": 63.0, "mbp": 63.2, "mbpd": 63.1},
                "peak_tau_norm": {"mtn": 63.9, "mtnd": 63.7, "mbp": 63.7, "mbpd": 63.7},
                "table": "Table 3.1"})


def _lwr(which: str) -> TrackTask:
    from labkit import paths
    from labkit.model.robot import load

    r = load("lwr4")
    q0 = np.array(Q0_LWR)
    x0 = r.fk(q0)
    if which == "line":
        path = line_from(x0, (0.0, -1.0, 0.0), 0.5)
        title = "LWR line 0.5 m, trapezoid v_max = a_max = 0.2 (t_f = 3.5 s)"
        thesis = {"mean_tau_norm": {"mtn": 35.9, "mtnd": 35.8, "mbp": 35.9, "mbpd": 35.8},
                  "experiment": {"mtn": 36.3, "mtnd": 36.6, "mbp": 36.4, "mbpd": 36.6},
                  "table": "Table 3.2"}
    else:
        u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
        path = arc_from(x0, x0 + 0.2 * u, (0, 0, 1), 2 * math.pi)
        title = "LWR circle R = 0.2 m (1.256 m), trapezoid v_max = a_max = 0.2 (t_f = 7.28 s)"
        thesis = {"mean_tau_norm": {"mtn": 34.1, "mtnd": 34.1, "mbp": 34.1, "mbpd": 34.1},
                  "experiment": {"mtn": 35.0, "mtnd": 35.0, "mbp": 35.0, "mbpd": 35.0},
                  "table": "Table 3.3"}
    law = paths.trapezoid(path.length, 0.2, 0.2)
    return TrackTask(
        name=which, robot="lwr4", title=title, path=path, law=law, q0=q0, ts=0.01, kp=300.0,
        kd=50.0, preview=0.01, damping_mtnd=5.0, damping_k=5.0, damping_k1=1.0,
        note="lwr4: the thesis gives no q0 or placement. q0 = the settled home pose (settle_start); "
             "the line runs 0.5 m along −y, the circle's centre is 0.2 m from f(q0) at 45° in the "
             "horizontal plane (of the 8 directions tried, ones where every method completes and "
             "MTN's oscillation stands out; the other directions run into the workspace boundary or "
             "the wrist alignment q6 ≈ 0)." + (" The circle takes joint 4 to 2.19 rad (limit 2.09) and, "
             "except under MTN, joint 5 to 3.0-3.3 rad (limit 2.97): reported as a warning "
             "(q_limit_violations); the plants do not enforce position limits." if which == "circle" else ""),
        thesis=thesis)


class _Hold(TrackTask):
    """Hold one point at rest (used by settle_start)."""

    def desired(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        x = np.tile(self.x_hold, (t.size, 1))
        return x, np.zeros_like(x), np.zeros_like(x)


def settle_start(robot: str, q_guess, seconds: float = 10.0, damping: float = 10.0, ts: float = 0.01,
                 impl: str = "solutions"):
    """Where ``q_guess`` comes to rest when the arm holds f(q_guess) under MTND (3.26) with
    D = damping·I: a start on a stable null-space rest, used for Q0_UR10 and Q0_LWR.
    Returns (q, ‖q̇‖ at the end, ‖f(q) − f(q_guess)‖)."""
    from labkit.ch3.loop import simulate
    from labkit.model.robot import load

    r = load(robot)
    q_guess = r.check_q(q_guess, "q_guess")
    base = get(r.name, names(r.name)[0])
    h = _Hold(**{**base.__dict__, "q0": q_guess})
    h.x_hold = r.fk(q_guess)
    run = simulate(r, h, "mtnd", impl=impl, plant="model", tf=seconds, damping=damping, ts=ts)
    return run.q[-1], float(np.linalg.norm(run.qd[-1])), float(np.linalg.norm(run.x[-1] - h.x_hold))


_BUILDERS: dict[str, dict[str, Callable[[], TrackTask]]] = {
    "planar3r-hs": {"short": lambda: _planar3r("short"), "long": lambda: _planar3r("long")},
    "ur10": {"half-circle": _ur10},
    "lwr4": {"line": lambda: _lwr("line"), "circle": lambda: _lwr("circle")},
}
_CACHE: dict[tuple, TrackTask] = {}


def names(robot: str | None = None) -> list[str]:
    if robot is None:
        return [f"{r} {t}" for r, ts in _BUILDERS.items() for t in ts]
    return list(_BUILDERS.get(robot, {}))


def get(robot: str, task: str) -> TrackTask:
    """The task registered for ``robot`` under ``task`` (e.g. ``get("planar3r-hs", "long")``)."""
    from labkit.model.robot import spec

    rname = spec(robot).name
    if rname not in _BUILDERS:
        e = UnknownNameError("robot with tracking tasks", robot, _BUILDERS, plural="robots with tracking tasks")
        if rname == "planar3r":
            # the Ch. 2 arm (0.5 m / 1 kg) has no Ch. 3 task: the thesis tracks with the heavier one
            e.args = (f"{e.args[0]} (the 3R arm of Ch. 3 is planar3r-hs: --robot planar3r-hs)",)
        raise e
    if task not in _BUILDERS[rname]:
        raise UnknownNameError(f"task for {rname}", task, _BUILDERS[rname], plural=f"tasks for {rname}")
    key = (rname, task)
    if key not in _CACHE:
        _CACHE[key] = _BUILDERS[rname][task]()
    return _CACHE[key]
