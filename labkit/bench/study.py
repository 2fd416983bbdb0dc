"""Bench items of the studies (labkit sweep / tune): the 31-point γ sweep of WPV on Table 2.1's
line (2.33) on 2 local workers against 1, after one warm-up plan, with identical rows, as the median
ratio of pairs of runs (the goal: docs/development.md)."""
from __future__ import annotations

import json
import os

from labkit import methods
from labkit.bench import bench_item, best_of, median_by, ratio_row

#: the goal: 2 workers / 1 worker
GOAL = 0.6
POINTS = 31
#: runs of 1 and 2 workers, in pairs, whose median ratio is the goal's
PAIRS = 3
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
    pairs, rows = [], set()
    for _ in range(1 if quick else PAIRS):  # 1 worker, then 2: a slow spell of the machine slows both of a pair
        times = {}
        for n in (1, 2):
            times[n], res = best_of(lambda: sweep(problem, [axis], workers=n))
            rows.add(json.dumps(res.rows, sort_keys=True))
        pairs.append(times)
    ratios = sorted(t[2] / t[1] for t in pairs)
    times = median_by(pairs, lambda t: t[2] / t[1])
    same = "identical rows" if len(rows) == 1 else "ROWS DIFFER"
    ok = sum(r["status"] == "ok" for r in res.rows)
    load1 = os.getloadavg()[0]
    busy = (f"; load average {load0:.1f} before, {load1:.1f} after (other work shares the cores when it exceeds "
            f"{default_workers()})")
    spread = f"the pair of median ratio of {len(pairs)} (ratios {ratios[0]:.2f}-{ratios[-1]:.2f}); " if len(pairs) > 1 \
        else ""
    note = (f"{spread}WPV γ = {lo:g}..{hi:g} ({POINTS} points, {ok} timed, the rest failed by cause) on planar3r's "
            f"line, Δs = {ds:g}, TOPP grid {grid}; {same}; this process may use {default_workers()} cores; the first "
            f"point runs in this process before the workers fork{busy}")
    return [ratio_row(f"sweep of {POINTS} points: 2 workers vs 1", times[2], times[1], GOAL, note)]
