"""Bench items of thesis Ch. 2 (see labkit.bench): the two steps of ``labkit plan`` on planar3r,
path (2.33), for every Ch. 2 method record with the thesis' Table 2.1 parameters (labkit.ch2.tasks),
Δs = 0.001 and 1000 TOPP grid points; and the collocation reference. Goal for ACC: joint path +
TOPP < 0.3 s (the thesis' MATLAB took seconds)."""
from __future__ import annotations

import time

from labkit import thesis
from labkit.bench import bench_item

#: labkit's goals per method (wall time of joint path + TOPP)
GOALS = {thesis.CH2_PROPOSED: "< 0.3 s"}


def _steps(method: str, quick: bool) -> dict:
    """Best-of wall times of the two steps (joint path integration, TOPP) [s]."""
    import numpy as np

    from labkit import impl, methods
    from labkit.ch2 import tasks as plan_tasks
    from labkit.ch2 import topp
    from labkit.ch2.plan import joint_path_for
    from labkit.model.robot import load

    r = load("planar3r")
    task = plan_tasks.get("planar3r", "line")
    path = task.path()
    m = methods.get(method)
    p = m.make_params(task.params.get(m.name, {}))
    imod = impl.load("solutions")
    q0 = np.asarray(task.q0, float)
    best_jp, best_tp, res = float("inf"), float("inf"), None
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        jp = joint_path_for(imod, r, path, q0, m, p, thesis.DS)
        t1 = time.perf_counter()
        res = topp.solve(r, jp, velocity_limits=task.velocity_limits, grid=1000)
        t2 = time.perf_counter()
        best_jp, best_tp = min(best_jp, t1 - t0), min(best_tp, t2 - t1)
    evals = jp.info.get("evaluations") if hasattr(jp, "info") else None
    return {"joint_path": best_jp, "topp": best_tp, "tf": res.tf, "evals": evals,
            "topp_detail": dict(getattr(res, "timing", {}))}


def _rows(method: str, quick: bool) -> list[dict]:
    t = _steps(method, quick)
    us = 1e6 * t["joint_path"] / t["evals"] if t["evals"] else None
    detail = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in t["topp_detail"].items())
    name = f"{method} planar3r (Δs = 0.001, grid 1000)"
    return [
        {"name": f"{name}: joint path", "seconds": t["joint_path"],
         "note": f"RK4, {t['evals']} method calls" + (f", {us:.0f} µs each" if us else "")},
        {"name": f"{name}: TOPP", "seconds": t["topp"], "note": detail},
        {"name": f"{name}: total", "seconds": t["joint_path"] + t["topp"], "goal": GOALS.get(method, ""),
         "note": f"t_f = {t['tf']:.4f} s"},
    ]


def _register_methods() -> None:
    """One bench item per Ch. 2 method record: ``<name>+topp planar3r``."""
    from labkit import methods

    for m in methods.of_chapter(2):
        bench_item(f"{m.name}+topp planar3r")(lambda quick=False, _name=m.name: _rows(_name, quick))


_register_methods()


@bench_item("collocation-ptp planar3r")
def collocation_ptp(quick: bool = False) -> list[dict]:
    """Global minimum-time PTP (2.31)/(2.34) by direct collocation on Table 2.2 Task 1, N = 60
    (trapezoidal, CasADi + IPOPT): the symbolic model is built once (cached) before timing."""
    import numpy as np

    from labkit.ch2 import collocation as C
    from labkit.model.robot import load

    r = load("planar3r")
    task1 = thesis.TABLE_2_3["tasks"]["Task 1"]
    q0, xf = np.array(task1["q0"]), np.array(task1["xf"])
    C.symbolic_model(r)  # build and cache the CasADi functions outside the timed calls
    best, res = float("inf"), None
    for _ in range(1 if quick else 3):
        t0 = time.perf_counter()
        res = C.min_time_ptp(r, q0, xf=xf, N=60)
        best = min(best, time.perf_counter() - t0)
    return [{"name": "collocation-ptp planar3r (Task 1, N = 60, trapezoidal)", "seconds": best,
             "note": f"t_f = {res.tf:.4f} s (thesis, OptimTraj: {task1['tf']['collocation']:g} s; 'minutes to "
                     f"hours' for general optimization)"}]
