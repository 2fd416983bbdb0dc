"""Bench items of the studies (labkit sweep / tune): the 31-point γ sweep of WPV on Table 2.1's
line (2.33) on 2 local workers against 1, after one warm-up plan, with identical rows (the goal:
docs/development.md)."""
from __future__ import annotations

import json
import os

from labkit import methods
from labkit.bench import bench_item, best_of, ratio_row

#: the goal: 2 workers / 1 worker
GOAL = 0.6
POINTS = 31
#: Δs and TOPP grid of the full and the quick run
SETTINGS = {"full": (0.001, 1000), "quick": (0.002, 400)}


@bench_item("sweep 2 workers vs 1")
def sweep_scaling(quick: bool = False) -> list[dict]:
    from labkit.study.axes import parse_axis
    from labkit.study.problem import Problem
    from labkit.study.runner import default_workers
    from labkit.study.sweep import sweep

    ds, grid = SETTINGS["quick" if quick else "full"]
    wpv = methods.get("wpv")
    lo, hi = wpv.param_spec("gamma")["sweep"]
    axis = parse_axis(f"gamma={lo:g}:{hi:g}:{POINTS}", wpv)
    problem = Problem(robot="planar3r", method="wpv", task="line", ds=ds, grid=grid)
    problem.plan({"gamma": 1.0})  # loads the model and the kernels both runs then share
    # the goal needs two free cores: the load average beside the ratio says whether it had them
    load0 = os.getloadavg()[0]
    times, rows = {}, {}
    for n in (1, 2):
        times[n], res = best_of(lambda: sweep(problem, [axis], workers=n))
        rows[n] = json.dumps(res.rows, sort_keys=True)
    same = "identical rows" if rows[1] == rows[2] else "ROWS DIFFER"
    ok = sum(r["status"] == "ok" for r in res.rows)
    load1 = os.getloadavg()[0]
    busy = (f"; load average {load0:.1f} before, {load1:.1f} after (other work shares the cores when it exceeds "
            f"{default_workers()})")
    note = (f"WPV γ = {lo:g}..{hi:g} ({POINTS} points, {ok} timed, the rest failed by cause) on planar3r's line, "
            f"Δs = {ds:g}, TOPP grid {grid}; {same}; this process may use {default_workers()} cores; the first "
            f"point runs in this process before the workers fork{busy}")
    return [ratio_row(f"sweep of {POINTS} points: 2 workers vs 1", times[2], times[1], GOAL, note)]
