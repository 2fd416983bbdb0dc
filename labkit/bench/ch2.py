"""Bench items of Ch. 2 (see labkit.bench): ``labkit plan``'s two steps on planar3r, path (2.33), for every
Ch. 2 record with Table 2.1's parameters, Δs = 0.001, 1000 grid points, as ``labkit plan`` runs them (the
compiled joint path once built, which the bench does first) and with ``solutions/``'s readable joint path
(rows say so); and the collocation reference. ACC's goal (under 0.3 s): docs/development.md."""
from __future__ import annotations

from labkit import methods, thesis
from labkit.bench import bench_item, best_alternating, best_of, machine_unit, unit_row

#: labkit's goals per method: wall time of joint path + TOPP on the reference machine [s]
GOALS_S = {thesis.CH2_PROPOSED: 0.3}


def _plans(method: str, quick: bool) -> dict:
    """The two steps' wall times [s], as ``labkit plan`` runs them and readable, alternated; least in machine units."""
    from labkit.ch2.plan import plan

    def one(fast):
        return plan("planar3r", task="line", method=method, ds=thesis.DS, grid=1000, fast=fast)

    def timed(kind):
        pr = one({"plan": None, "readable": False}[kind])
        unit = machine_unit()  # right after the plan: the machine's speed of the same moment
        t = pr.timing
        return {"joint_path": t["joint_path"], "topp": t["topp"], "total": t["joint_path"] + t["topp"], "unit": unit,
                "tf": pr.tf, "compiled": bool(pr.jpath.info.get("compiled")), "evals": pr.jpath.info.get("evaluations"),
                "topp_detail": dict(getattr(pr.topp, "timing", {}))}

    one(True)  # builds (the first time) or loads the compiled path outside the timing
    return best_alternating(("plan", "readable"), timed, 1 if quick else 3, lambda b: b["total"] / b["unit"])


def _rows(method: str, quick: bool) -> list[dict]:
    b = _plans(method, quick)
    p, r = b["plan"], b["readable"]
    unit = p["unit"]
    us = 1e6 * r["joint_path"] / r["evals"] if r["evals"] else None
    detail = ", ".join(f"{k} {v * 1000:.0f} ms" for k, v in p["topp_detail"].items())
    name = f"{method} planar3r (Δs = 0.001, grid 1000)"
    kind = "compiled (labkit.ch2.fast)" if p["compiled"] else "readable: no compiled joint path here"
    rows = [
        {"name": f"{name}: joint path as labkit plan runs it", "seconds": p["joint_path"],
         "note": f"{kind}; t_f = {p['tf']:.4f} s"},
        {"name": f"{name}: joint path, readable solutions/", "seconds": r["joint_path"],
         "note": f"RK4, {r['evals']} method calls" + (f", {us:.0f} µs each ({us * 1e-6 / r['unit']:.0f} × computeAllTerms)" if us else "")
                 + f"; {r['joint_path'] / p['joint_path']:.1f}× the time of labkit plan's"},
        {"name": f"{name}: TOPP", "seconds": p["topp"], "note": detail},
    ]
    total = f"{name}: total as labkit plan runs it (joint path + TOPP)"
    readable = (f"readable joint path + TOPP {r['total']:.3f} s, "
                f"{r['total'] / r['unit']:,.0f} × computeAllTerms")
    if method in GOALS_S:
        rows.append(unit_row(total, p["total"], unit, GOALS_S[method], note=readable))
    else:  # no goal: a row of the same table
        rows.append({"name": total, "seconds": p["total"], "note": readable})
    return rows


for _m in methods.of_chapter(2):  # one bench item per Ch. 2 method record: ``<name>+topp planar3r``
    bench_item(f"{_m.name}+topp planar3r")(lambda quick=False, _name=_m.name: _rows(_name, quick))


@bench_item("collocation-ptp planar3r")
def collocation_ptp(quick: bool = False) -> list[dict]:
    """Minimum-time PTP (2.31)/(2.34) by collocation, Table 2.2 Task 1, N = 60, the CasADi model built before timing."""
    import numpy as np

    from labkit.ch2 import collocation as C
    from labkit.model.robot import load

    r = load("planar3r")
    task1 = thesis.TABLE_2_3["tasks"]["Task 1"]
    q0, xf = np.array(task1["q0"]), np.array(task1["xf"])
    C.symbolic_model(r)  # build and cache the CasADi functions outside the timed calls
    best, res = best_of(lambda: C.min_time_ptp(r, q0, xf=xf, N=60), 1 if quick else 3)
    return [{"name": "collocation-ptp planar3r (Task 1, N = 60, trapezoidal)", "seconds": best,
             "note": f"t_f = {res.tf:.4f} s (thesis, OptimTraj: {task1['tf']['collocation']:g} s; 'minutes to "
                     f"hours' for general optimization)"}]
