"""How labkit chose what the thesis leaves out of its Ch. 3 tasks (:mod:`labkit.ch3.tasks`):
the 3R arm's start configuration (:func:`search_3r`, judged by the thesis' claims,
:func:`claims_3r`) and the UR10 / LWR starts (:func:`settle_start`). These run the closed loop,
so they sit above it: ``tasks`` holds data only, and the loop never imports this module.

Example:
    >>> from labkit.ch3.research import claims_3r
    >>> long = {"mtn": {"peak_ratio_2nd_1st_half": 6.0, "final_qd_norm": 1.0, "completed": True}}
    >>> sorted(claims_3r(long, {}))[:2]
    ['all_complete', 'damped_end_at_rest']
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from labkit import thesis
from labkit.ch3.tasks import DIR_3R, TrackTask, get, names

#: a late torque peak: the peak ‖τ‖ of the second half at least this many times the first's
#: (MTN on the long path, Fig. 3.3); the others' stay below :data:`NO_PEAK`
LATE_PEAK = 5.0
NO_PEAK = 2.0
#: "zero final joint velocities in practice" (Sec. 3.5): ‖q̇(t_f)‖ at most this [rad/s]
AT_REST = 0.05


def claims_3r(long_runs: dict, short_runs: dict) -> dict:
    """The 3R claims of Sec. 3.5 (:data:`labkit.thesis.CH3_3R_CLAIMS`) as booleans from the metrics.summary dicts."""
    c = thesis.CH3_3R_CLAIMS
    L, S = long_runs, short_runs
    peak = c["late_peak"]
    return {
        "mtn_late_peak_5x": L[peak]["peak_ratio_2nd_1st_half"] >= LATE_PEAK if peak in L else False,
        "others_no_late_peak": all(L[m]["peak_ratio_2nd_1st_half"] < NO_PEAK for m in c["no_late_peak"] if m in L),
        "damped_end_at_rest": all(L[m]["final_qd_norm"] <= AT_REST for m in c["end_at_rest"] if m in L),
        "short_all_near_rest": all(S[m]["final_qd_norm"] <= AT_REST for m in S),
        # completed: not stopped by the divergence rule (MTN's late peak beyond τ_max is only a warning)
        "all_complete": all(r["completed"] for r in list(L.values()) + list(S.values())),
    }


def _3r_from(base: TrackTask, q0, robot) -> TrackTask:
    """``base`` (a 3R line) started at q0: the same length along DIR_3R from f(q0)."""
    x0 = robot.fk(q0)
    u = np.asarray(DIR_3R, float) / np.linalg.norm(DIR_3R)
    spec = {"type": "line", "p0": x0.tolist(), "p1": (x0 + base.length * u).tolist()}
    return dataclasses.replace(base, spec=spec, q0=tuple(float(v) for v in q0))


def search_3r(q1s=None, q2s=None, q3s=None, impl="solutions", plant="model", progress=None) -> list[dict]:
    """The search that chose ``tasks.Q0_3R``: every grid start q0, the paths from f(q0) along DIR_3R, every
    Ch. 3 method; rows with every claim (:func:`claims_3r`) met first, then by the short path's worst final
    ‖q̇‖. The default 8 × 5 × 12 grid takes minutes per start: pass coarser lists to try it.

    Example:
        >>> rows = search_3r([math.pi], [math.pi / 2], [-2 * math.pi / 3])  # doctest: +SKIP
    """
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import names as method_names
    from labkit.ch3.metrics import summary
    from labkit.errors import LabkitError
    from labkit.model.robot import load

    q1s = np.arange(8) * math.pi / 4 if q1s is None else q1s
    q2s = np.arange(1, 6) * math.pi / 6 if q2s is None else q2s
    q3s = np.arange(-5, 7) * math.pi / 6 if q3s is None else q3s
    r = load("planar3r-hs")
    lowest = thesis.CH3_3R_CLAIMS["lowest_mean_tau"]
    rows = []
    grid = [(a, b, c) for a in q1s for b in q2s for c in q3s]
    for i, q0 in enumerate(grid):
        q0 = np.array(q0, float)
        res = {}
        try:
            for which in ("long", "short"):
                tk = _3r_from(get("planar3r-hs", which), q0, r)
                res[which] = {m: summary(simulate(r, tk, m, impl=impl, plant=plant)) for m in method_names()}
            c = claims_3r(res["long"], res["short"])
            rows.append({"q0": q0.tolist(), "all_claims": all(c.values()), **c,
                         "mtn_peak_ratio": res["long"][thesis.CH3_3R_CLAIMS["late_peak"]]["peak_ratio_2nd_1st_half"],
                         "short_worst_final_qd": max(s["final_qd_norm"] for s in res["short"].values()),
                         "mbp_lowest_mean_tau": min(res["long"], key=lambda m: res["long"][m]["mean_tau_norm"]) == lowest})
        except LabkitError as e:
            rows.append({"q0": q0.tolist(), "all_claims": False, "error": str(e)})
        if progress is not None:
            progress(i + 1, len(grid))
    rows.sort(key=lambda x: (not x["all_claims"], x.get("short_worst_final_qd", np.inf)))
    return rows


@dataclasses.dataclass(frozen=True, kw_only=True)
class _Hold(TrackTask):
    """Hold the path's first point at rest (what settle_start tracks)."""

    def desired(self, t):
        t = np.atleast_1d(np.asarray(t, float))
        x = np.tile(np.asarray(self.path().x(0.0), float), (t.size, 1))
        return x, np.zeros_like(x), np.zeros_like(x)


def settle_start(robot: str, q_guess, seconds: float = 10.0, damping: float = 10.0, ts: float = 0.01,
                 impl: str = "solutions"):
    """Where ``q_guess`` comes to rest holding f(q_guess) under MTND (3.26), D = damping·I (``tasks.Q0_UR10``,
    ``Q0_LWR``): (q, final ‖q̇‖, ‖f(q) − f(q_guess)‖); the MTND step runs compiled, so the cache cannot matter."""
    from labkit.ch3.loop import simulate
    from labkit.model.robot import load
    from labkit.tasks import check_q0

    r = load(robot)
    q_guess = check_q0(r, q_guess, "q_guess")
    base = get(r.name, names(r.name)[0])
    x0 = r.fk(q_guess)
    # the path only gives the point held (desired() ignores the rest of it)
    spec = {"type": "line", "p0": x0.tolist(), "p1": (x0 + 0.1 * np.eye(r.m)[0]).tolist()}
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    h = _Hold(**{**fields, "spec": spec, "q0": tuple(q_guess)})
    # compiled=True, not "if built": the two steps differ in the last bits, and the chaotic runs from
    # the start (labkit study-preview's borderline settings) would then depend on the cache
    run = simulate(r, h, "mtnd", impl=impl, plant="model", tf=seconds, damping=damping, ts=ts, compiled=True)
    return run.q[-1], float(np.linalg.norm(run.qd[-1])), float(np.linalg.norm(run.x[-1] - x0))
