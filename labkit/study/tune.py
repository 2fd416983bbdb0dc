"""``labkit tune``: a method's best parameters on a task within a budget of plans, by one search for every
method so methods compare tuned alike (the thesis tuned "on a discretized grid", Sec. 2.4): a start, a grid
of :data:`GRID_SHARE` of the budget, a compass search to :data:`MIN_STEP` in the normalized coordinates of
:func:`labkit.study.axes.search_dims` (docs/sweep.md); the result does not depend on the workers.

Example:
    >>> from labkit.study.problem import Problem
    >>> r = tune(Problem(robot="planar3r", method="wpv", task="line", ds=0.02, grid=50), budget=8, workers=1)
    >>> r.plans <= 8, r.best["tf"] == min(h["tf"] for h in r.history if h["tf"] is not None)
    (True, True)
"""
from __future__ import annotations

import itertools
import math
import statistics
from dataclasses import dataclass, field
from typing import Callable, Optional

from labkit import budget as work  # the module: ``budget`` here is a number of plans
from labkit.errors import InputError
from labkit.study import causes
from labkit.study.axes import search_dims
from labkit.study.problem import Problem
from labkit.study.runner import DEFAULT_TIMEOUT, Pool, borrowed

#: the share of the budget the grid may take
GRID_SHARE = 0.5
#: the smallest coordinate step (in u) the coordinate search takes
MIN_STEP = 1.0 / 256
#: points within this fraction of the best t_f count as near the best (the spread of the optimum)
NEAR = 0.01
#: the default budget of plans (the same for every method)
DEFAULT_BUDGET = 200
#: an improvement smaller than this (relative) is no move
EPS = 1e-9


def check_budget(budget) -> int:
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise InputError(name="budget", value=budget, expected="a whole number ≥ 1 of plans")
    work.check_count("budget", budget, budget, work.PLANS, "plans", largest=lambda n: int(n),
                     what="a whole number of plans")
    return int(budget)


@dataclass
class TuneResult:
    """The search's outcome: ``best`` (point, params, tf; None if no plan succeeded), ``start`` (its row),
    ``plans`` used of ``budget``, ``history`` (every row with its ``phase``: start, grid, local), the description."""

    problem: Problem
    dims: list
    budget: int
    history: list
    best: Optional[dict]
    start: dict
    grid_k: int
    steps: int
    restarts: int
    where: str
    params: dict = field(default_factory=dict)  #: the best parameters in full (base + searched)

    @property
    def plans(self) -> int:
        return len(self.history)

    def spread(self) -> dict:
        """t_f of the plans that worked (count, min, median, max), failures by cause, ranges near the best."""
        tfs = sorted(h["tf"] for h in self.history if h["tf"] is not None)
        out = {"planned": len(tfs), "failed": causes.counts(self.history)}
        if tfs:
            out.update(tf_min=tfs[0], tf_median=statistics.median(tfs), tf_max=tfs[-1])
            near = [h for h in self.history if h["tf"] is not None and h["tf"] <= tfs[0] * (1 + NEAR)]
            out["near_best"] = {"within": NEAR, "points": len(near),
                                "ranges": {d.name: [min(h["point"][d.name] for h in near),
                                                    max(h["point"][d.name] for h in near)] for d in self.dims}}
        return out

    def at_edge(self) -> list:
        """The searched parameters whose best value is at an end of its range (the range may be what limits t_f)."""
        if self.best is None:
            return []
        return [d.name for d in self.dims if self.best["point"][d.name] in (d.value(0.0), d.value(1.0))]

    def to_dict(self) -> dict:
        start_tf = self.start.get("tf")
        gain = None if (self.best is None or start_tf is None) else 100.0 * (self.best["tf"] / start_tf - 1.0)
        return {"method": self.problem.method, "robot": self.problem.robot, "task": self.problem.task,
                "problem": self.problem.describe(), "budget": self.budget, "plans": self.plans,
                "searched": [{"name": d.name, "lo": d.lo, "hi": d.hi, "scale": d.scale} for d in self.dims],
                "best": self.best, "params": self.params,
                "start": {"point": self.start["point"], "tf": start_tf, "cause": self.start.get("cause")},
                "vs_start_%": gain, "spread": self.spread(), "at_edge": self.at_edge(),
                "search": {"grid_k": self.grid_k, "grid_points": self.grid_k ** len(self.dims) if self.grid_k else 0,
                           "local_steps": self.steps, "restarts": self.restarts, "grid_share": GRID_SHARE,
                           "min_step": MIN_STEP, "where": self.where},
                "history": self.history}


def _tf(row) -> float:
    return math.inf if (row is None or row.get("tf") is None) else float(row["tf"])


def tune(problem: Problem, names: Optional[list] = None, budget: int = DEFAULT_BUDGET, *,
         workers: Optional[int] = None, scheduler: Optional[str] = None, timeout: float = DEFAULT_TIMEOUT,
         pool: Optional[Pool] = None, progress: Optional[Callable] = None) -> TuneResult:
    """Search ``names`` (default: all with a search range) within ``budget`` plans; ``progress(done, budget, row)``."""
    budget = check_budget(budget)
    dims = search_dims(problem.record, names)
    problem.check()
    base = problem.base_params()
    history: list = []
    seen: dict = {}  # point (its values in the order of dims) -> its row

    def key(point: dict) -> tuple:
        return tuple(point[d.name] for d in dims)

    def at(u) -> dict:
        return {d.name: d.value(x) for d, x in zip(dims, u)}

    def run(pts: list, phase: str) -> list:
        """The rows of ``pts`` (planned now, or from before), aligned with them: None for a point past the budget."""
        new: dict = {}
        for p in pts:
            if key(p) not in seen and key(p) not in new and len(new) < budget - len(history):
                new[key(p)] = p
        items = [(len(history) + i, p) for i, p in enumerate(new.values())]
        for r in sorted(pool.run(problem, items), key=lambda r: r["index"]):
            r["phase"] = phase
            seen[key(r["point"])] = r
            history.append(r)
            if progress is not None:
                progress(len(history), budget, r)
        return [seen.get(key(p)) for p in pts]

    with borrowed(pool, workers=workers, scheduler=scheduler, timeout=timeout) as pool:
        start = run([{d.name: float(getattr(base, d.name)) for d in dims}], "start")[0]
        d = len(dims)
        k = int(math.floor((budget * GRID_SHARE) ** (1.0 / d) + 1e-9))
        k = k if k >= 2 else 0
        grid_rows = []
        if k:
            us = [i / (k - 1) for i in range(k)]
            grid_rows = [r for r in run([at(u) for u in itertools.product(us, repeat=d)], "grid") if r is not None]
        h0 = 0.5 / (k - 1) if k else 0.25
        starts = sorted([start] + grid_rows, key=lambda r: (_tf(r), r["index"]))
        finished: list = []
        steps = restarts = 0
        for cand in starts:
            if len(history) >= budget or (finished and not math.isfinite(_tf(cand))):
                break  # no budget left, or only failed points left to start from
            u0 = [dm.coord(cand["point"][dm.name]) for dm in dims]
            if any(max(abs(a - b) for a, b in zip(u0, f)) <= 2 * h0 for f in finished):
                continue  # an earlier search already went through here
            restarts += bool(finished)
            center, c_row, h = u0, cand, h0
            while len(history) < budget and h >= MIN_STEP:
                poll = [u for i in range(d) for sgn in (1.0, -1.0)
                        for u in [center[:i] + [min(1.0, max(0.0, center[i] + sgn * h))] + center[i + 1:]]
                        if u != center]
                steps += 1
                best_u, best_r = min(zip(poll, run([at(u) for u in poll], "local")), key=lambda ur: _tf(ur[1]),
                                     default=(None, None))
                if best_r is not None and _tf(best_r) < _tf(c_row) * (1 - EPS):
                    center, c_row = best_u, best_r
                else:
                    h *= 0.5
            finished.append(center)
        where = pool.where
    best_row = causes.fastest(history)
    params, best = {}, None
    if best_row is not None:
        params = problem.record.used(problem.with_point(best_row["point"]).base_params())
        best = {"point": best_row["point"], "tf": best_row["tf"], "index": best_row["index"],
                "phase": best_row["phase"]}
    return TuneResult(problem=problem, dims=dims, budget=budget, history=history, best=best, start=start,
                      grid_k=k, steps=steps, restarts=restarts, where=where, params=params)
