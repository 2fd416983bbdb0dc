"""The comparison tables with every method tuned alike (``reproduce table-2.N --tuned``): the thesis'
parameters beside :func:`labkit.study.tune.tune`'s best at one budget, and where ACC is not the fastest, why
(:mod:`labkit.study.explain`). Q_γ is the matrix power (2.17) (``labkit tune --gamma-mode elementwise``
tunes the other reading).

Example:
    >>> res = tuned_table("table-2.1", "planar3r", ("line",), {"ds": 0.02, "grid": 50}, budget=3,
    ...                   methods=("pgv",), workers=1)
    >>> row = res["rows"][0]
    >>> row["method"], row["plans"] <= 3, row["tf_tuned"] <= row["tf_thesis_params"]
    ('PGV', True, True)
"""
from __future__ import annotations

from typing import Callable, Optional, Union

from labkit import methods as M
from labkit import thesis
from labkit.model.robot import load
from labkit.scenarios.ch2 import ordering
from labkit.study.axes import point_text
from labkit.study.compare import SETTINGS, compare
from labkit.study.explain import contrast, explain
from labkit.study.problem import Problem
from labkit.study.runner import Pool, borrowed, where_text
from labkit.study.tune import DEFAULT_BUDGET, check_budget, tune

#: the budget of the quick variants (what the tests run)
QUICK_BUDGET = 6
#: the proposed method (the one whose "fastest" the tables ask about)
PROPOSED = "acc"


def budget_of(full: bool, budget: Optional[int]) -> int:
    return check_budget(budget) if budget is not None else (DEFAULT_BUDGET if full else QUICK_BUDGET)


def _gain(tf, start) -> Optional[float]:
    return None if (tf is None or start is None) else 100.0 * (tf / start - 1.0)


def tuned_table(name: str, robot: str, tasks, settings: Union[dict, Callable], budget: int,
                methods=None, workers: Optional[int] = None, pool: Optional[Pool] = None) -> dict:
    """Every Ch. 2 method (or ``methods``) on ``tasks`` of ``robot``: t_f with the thesis' parameters and tuned
    within ``budget`` plans; ``settings``: {"ds", "grid"} or (robot, task) -> it. A scenario result."""
    names = list(methods) if methods else [m.name for m in M.of_chapter(2)]
    load(robot)  # an unknown robot is refused (one line) before any plan is started
    groups = []
    st_of = settings if callable(settings) else (lambda r, t: settings)
    with borrowed(pool, workers=workers) as pool:
        for task in tasks:
            st = st_of(robot, task)
            group = []
            for m in names:
                prob = Problem(robot=robot, method=m, task=task, ds=float(st["ds"]), grid=int(st["grid"]))
                res = tune(prob, budget=budget, pool=pool)
                row = {"task": task, "method": M.get(m).label, "tf_thesis_params": res.start.get("tf"),
                       "tf_tuned": None, "gain_%": None, "tuned": "", "plans": res.plans, "at_edge": "",
                       "joint_path_length": None, "null_space_share": None, "held_by": "",
                       "thesis_params": point_text(res.start["point"]), "start_cause": res.start.get("cause")}
                if res.best is not None:
                    e = explain(prob.plan(res.best["point"]))
                    row.update(tf_tuned=res.best["tf"], tuned=point_text(res.best["point"]),
                               at_edge=", ".join(res.at_edge()), joint_path_length=e["joint_path_length"],
                               null_space_share=e["null_space_share"], held_by=e["dominant"], _explain=e,
                               **{"gain_%": _gain(res.best["tf"], row["tf_thesis_params"])})
                group.append(row)
            groups.append((task, group))
        where = pool.where
    texts = "; ".join(f"{t}: Δs = {st_of(robot, t)['ds']:g}, grid {st_of(robot, t)['grid']}" for t in tasks) \
        if callable(settings) else f"Δs = {settings['ds']:g}, grid {settings['grid']}"
    return _table(f"{name} --tuned", groups, budget, [
        f"tuned: labkit.study.tune with a budget of {budget} plans per method and task, the same grid and "
        "coordinate search for every method (log scale where a range spans decades), from the thesis' "
        "parameters of the task; ranges: the records' search ranges (labkit.ch2.methods); planned "
        f"{where_text(where)}",
        f"Q_γ as the matrix power (2.17) as written; Δs and TOPP grid: {texts}",
        "at_edge: a tuned value at an end of its search range (the range may be what limits t_f there)",
    ], ["task", "method", "tf_thesis_params", "tf_tuned", "gain_%", "tuned", "plans", "at_edge",
        "joint_path_length", "null_space_share", "held_by"])


def _table(scenario: str, groups: list, budget: int, notes: list, columns: list) -> dict:
    """The scenario result of ``groups`` ((task, rows)): the rows, an ordering per task and, before ``notes``, a
    note per task (both orderings, and why where the proposed method is not the fastest tuned)."""
    orders = [_ordering(task, group) for task, group in groups]
    rows = [{k: v for k, v in r.items() if k != "_explain"} for _, group in groups for r in group]
    verdict = {True: "yes", False: "no", None: "n/a"}
    told = [f"{o['task']}: thesis' parameters {o['thesis_params'] or '-'}; tuned {o['tuned'] or '-'} (ACC fastest "
            f"tuned: {verdict[o['acc_fastest_tuned']]})" + (f"; {o['why']}" if o["why"] else "") for o in orders]
    return {"scenario": scenario, "rows": rows, "orderings": orders, "columns": columns, "notes": told + notes,
            "budget": budget}


def _ordering(task: str, group: list) -> dict:
    """Both orderings, whether ACC is fastest tuned, and if not why (explain.contrast against the fastest tuned)."""
    label = M.get(PROPOSED).label
    tuned = sorted((r for r in group if r["tf_tuned"] is not None), key=lambda r: r["tf_tuned"])
    acc = next((r for r in group if r["method"] == label), None)
    fastest = None if acc is None or not tuned else tuned[0]["method"] == label
    why = ""
    if acc is not None and fastest is False and acc.get("_explain"):
        why = contrast(f"{label} tuned", acc["_explain"], f"{tuned[0]['method']} tuned", tuned[0]["_explain"])
    elif acc is not None and acc["tf_tuned"] is None:
        why = f"{label} could not be planned with any parameters tried"
    return {"task": task, "thesis_params": ordering(group, "tf_thesis_params"), "tuned": ordering(group, "tf_tuned"),
            "acc_fastest_tuned": fastest, "why": why}


def tuned_compare_table(budget: int, full: bool, workers: Optional[int] = None, tasks=None, methods=None) -> dict:
    """Table 2.3 with every method (``methods``) tuned on each task's (``tasks``) optimal path (compare, tune=True)."""
    cfg = SETTINGS["full" if full else "quick"]
    groups = []
    with Pool(workers=workers) as pool:
        for name, tk in thesis.TABLE_2_3["tasks"].items():
            if tasks is not None and name not in tasks:
                continue
            params = {k: v for k, v in tk["params"].items() if methods is None or k in methods}
            res = compare("planar3r", q0=tk["q0"], xf=tk["xf"], params=params, methods=methods, tune=True,
                          budget=budget, pool=pool, name=name, **cfg)
            group = []
            for run, r in zip(res.runs, res.rows()):
                start = run.tuned.start.get("tf") if run.tuned is not None else None
                group.append({"task": name, "method": r["method"], "colloc": float(res.colloc.tf),
                              "thesis_colloc": tk["tf"]["collocation"], "tf_thesis_params": start,
                              "tf_tuned": r["tf"], "thesis_tf": tk["tf"].get(run.method),
                              "over_optimum_%": r["over_optimum_%"], "gain_%": _gain(r["tf"], start),
                              "tuned": point_text(run.tuned.best["point"]) if run.tuned and run.tuned.best else "",
                              "plans": r["plans"], "at_edge": ", ".join(r.get("at_edge") or []),
                              "joint_path_length": r["joint_path_length"], "null_space_share": r["null_space_share"],
                              "held_by": r["held_by"] or "", "_explain": run.explain})
            groups.append((name, group))
        where = pool.where
    return _table("table-2.3 --tuned", groups, budget, [
        f"tuned on each task's optimal Cartesian path (labkit compare --tune): a budget of {budget} plans "
        f"per method, the same search for every method, from Table 2.3's parameters; collocation N = "
        f"{cfg['N']} ({cfg['scheme']}), Δs = {cfg['ds']:g}, TOPP grid {cfg['grid']}; planned {where_text(where)}",
        "Q_γ as the matrix power (2.17) as written",
    ], ["task", "method", "colloc", "tf_thesis_params", "tf_tuned", "thesis_tf", "over_optimum_%", "gain_%", "tuned",
        "plans", "at_edge", "joint_path_length", "null_space_share", "held_by"])
