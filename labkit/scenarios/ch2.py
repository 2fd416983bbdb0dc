"""Scenarios of Ch. 2 (see labkit.scenarios): Table 2.1 and Fig. 2.11 on the 3R arm, Tables 2.4-2.7 on the
UR10 and LWR; numbers from :mod:`labkit.thesis`, methods from their records (a registered method gets a
row in every table). Table 2.1 is re-run as stated plus where the text is ambiguous: δ per sample vs per
unit s, both readings of Q_γ (2.17) and the best γ under the matrix power, ACC's unprinted Kp, Kd
(the table's notes say each)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from labkit import methods, thesis
from labkit.ch2 import tasks as plan_tasks
from labkit.ch2.limits import range_text
from labkit.ch2.methods import GAMMA_MODES, readings, thesis_delta
from labkit.ch2.plan import NOTE_OFFSET, plan
from labkit.errors import LabkitError
from labkit.model.robot import load
from labkit.scenarios import scenario, steps, tuned_variant


def _settings(full: bool) -> dict:
    # quick: half the samples of s and 40 % of the grid; enough for the orderings the tables show
    return {"ds": 0.001, "grid": 1000} if full else {"ds": 0.002, "grid": 400}


def _run(method: str, **kw):
    return plan("planar3r", task="line", method=method, task_defaults=False, **kw)


def _tf_or_cause(method: str, **kw) -> tuple:
    """(t_f, None) of the plan, or (None, why it failed: causes.classify): Fig. 2.11's "outside the range"."""
    from labkit.study.causes import classify

    try:
        return _run(method, **kw).tf, None
    except LabkitError as e:
        return None, classify(e)


def _row(method, params, tf, thesis_tf, note):
    return {"method": method, "params": params, "tf": tf, "thesis_tf": thesis_tf,
            "diff_%": None if (tf is None or thesis_tf is None) else 100.0 * (tf - thesis_tf) / thesis_tf,
            "note": note}


_READING_NOTE = {"matrix": "(2.17) as written: matrix power exp(γ ln Q)",
                 "elementwise": "the other reading: MATLAB's Q.^γ entry by entry"}


@scenario("table-2.1", "Table 2.1: 3R arm, line (2.33), PGV / WPV / ACC + TOPP, torque bounds only")
def table_2_1(full: bool = True, out: Optional[Path] = None) -> dict:
    from labkit.figures.plan import write_comparison, write_figures

    st = _settings(full)
    rows, figures, extra_notes = [], [], []
    by_method: dict = {}
    for t in thesis.TABLE_2_1["rows"]:
        by_method.setdefault(t["method"], []).append(t)
    compared = []  # one plan per method for the comparison figure: the reading that reproduces
    for m in steps(methods.of_chapter(2), "methods"):
        mine = by_method.get(m.name, [{"params": {}, "tf": None}])
        for t in mine:
            last = t is mine[-1]  # the method's best row: the one its figures show
            given = dict(t["params"])
            shown = dict(given)
            per_step = [k for k in m.traits.get("per_step", ()) if k + "_per_step" in given]
            for k in per_step:  # printed per sample of Δs: δ/Δs in the units of (2.12)
                v = given.pop(k + "_per_step")
                given[k] = thesis_delta(v) if v else 0.0
                shown = {k: given[k]} if v == 0.0 else {f"{k}_thesis": v, k: given[k]}
            for reading in readings(m):
                mode = {"gamma_mode": reading} if reading else {}
                r = _run(m.name, **{**given, **mode}, **st)
                params = {**shown, **mode,
                          **({"Kp": r.params.kp, "Kd": r.params.kd} if m.traits.get("task_pd") else {})}
                if t["tf"] is None:
                    note = f"not in {thesis.TABLE_2_1['source']}: labkit's {m.label} with its defaults"
                elif per_step:
                    d = given[per_step[0]]
                    note = ("δ = 0 is the plain pseudoinverse (2.11)" if d == 0 else
                            f"thesis δ = {t['params'][per_step[0] + '_per_step']:g} per Δs = {thesis.DS:g} sample "
                            f"= δ {d:g} in (2.12) (labkit's --delta)")
                elif m.traits.get("task_pd"):
                    note = (f"{'(2.17) as written' if reading == 'matrix' else 'Q.^γ reading'}; joint path "
                            f"{r.jpath.length:.2f} rad long")
                else:
                    note = _READING_NOTE[reading] + (" (reproduces the thesis)" if reading == "elementwise" else "")
                rows.append({**_row(m.label, params, r.tf, t["tf"], note),
                             "joint_path_length": float(r.jpath.length)})  # quoted by docs/results.md
                if last and reading in (None, "elementwise"):
                    compared.append(r)
                    if out is not None and t["tf"] is not None:
                        figures += write_figures(r, out, ("phase", "strobe") if not m.traits.get("task_pd") else
                                                 ("phase", "strobe", "normalized-s", "normalized-t"))
            pd = m.traits.get("pd_gains", ())
            if pd and t["tf"] is not None:
                tf0, _ = _tf_or_cause(m.name, gamma_mode="elementwise", **{**given, **{k: 0.0 for k in pd}}, **st)
                if tf0 is not None:
                    extra_notes.append(f"{m.label} (elementwise) with {' = '.join(k.capitalize() for k in pd)} = 0 "
                                       f"(no PD, the 7.1 mm start error stays): t_f = {tf0:.4f} s; "
                                       f"{', '.join(k.capitalize() for k in pd)} hardly matter here")
        if "gamma" in m.param_names() and m.name in by_method:
            # the best γ under the matrix reading, the others at the thesis' values
            base = {k: v for k, v in by_method[m.name][-1]["params"].items() if k != "gamma"}
            lo, hi = m.param_spec("gamma")["sweep"]  # the record's search range
            gam = np.round(np.arange(lo, hi + 0.01, 0.1 if full else 0.5), 3)
            tfs = [_tf_or_cause(m.name, gamma=g, gamma_mode="matrix", **base, **st)[0] for g in gam]
            tf_best, g_best = min(((t, v) for t, v in zip(tfs, gam) if t is not None), default=(None, None))
            rows.append(_row(m.label, {**base, "gamma": g_best, "gamma_mode": "matrix",
                                       "searched": f"{gam[0]:g}..{gam[-1]:g} step {gam[1] - gam[0]:g}"},
                             tf_best, by_method[m.name][-1]["tf"], "best γ on the grid under the matrix reading"))
    if out is not None:
        figures.append(write_comparison(compared, Path(out) / "table-2.1_profiles.png",
                                        "Table 2.1: the optimal profiles ṡ*(s) of the methods on the 3R line "
                                        "(2.33), Q.^γ reading (cf. thesis Fig. 2.4 d-f)"))
    acc = methods.get(thesis.CH2_PROPOSED)
    notes = [
        "Path (2.33) x(s) = (0.75 s, 1.2 − s), q0 = (π/4, π/4, π/4), |τ| ≤ 20 Nm, no velocity limits, "
        f"Δs = {st['ds']:g}, TOPP grid {st['grid']} (seidel, interpolation discretization, rest to rest).",
        "f(q0) = (0, 1.2071) is 7.1 mm off x(0) = (0, 1.2): path and q0 are kept as printed; the first-order "
        f"methods carry the offset, {acc.label}'s PD term removes it.",
        "δ convention: labkit's --delta is the δ of (2.12) per unit s; the thesis' 0.005 multiplies the "
        "gradient once per Δs = 0.001 sample, i.e. --delta 5.",
        "Q_γ (2.17): the matrix power as written does not reproduce WPV's 0.4346 s nor ACC's 0.3840 s; the "
        "entry-wise MATLAB power Q.^γ does. labkit defaults to the text (--gamma-mode matrix) and offers "
        "--gamma-mode elementwise.",
        f"{acc.label} Kp = {acc.defaults().kp:g} I, Kd = {acc.defaults().kd:g} I (unstated in the thesis; critically "
        "damped, ω = 20 per unit s); q'0 from (2.30) with δ = 0.",
    ] + extra_notes
    if not full:
        searched = [f"{r['method']} matrix (best on a grid)" for r in rows if "searched" in r["params"]]
        notes.append(f"quick variant: Δs = {st['ds']:g}, {st['grid']} grid points, γ step 0.5 (without --quick: "
                     f"Δs = 0.001, 1000 points, γ step 0.1 as in the thesis); the rows {', '.join(searched)} search "
                     "the coarse γ grid, so they are not comparable with the full run's (tens of percent "
                     "slower); the others move by about a percent")
    for r in rows:  # (2.17) as written and the searched values are labkit's variants beside the thesis'
        if r["params"].get("gamma_mode") == "matrix" or "searched" in r["params"]:
            r["intent"] = "variant"
    return {"scenario": "table-2.1", "rows": rows,
            "columns": ["method", "params", "tf", "thesis_tf", "diff_%", "note"],
            "notes": notes, "figures": [str(f) for f in figures]}


#: how many values of each parameter Fig. 2.11's sweeps run (labkit's choice; the figure has no numbers)
_FIG_2_11_POINTS = {"full": {"delta": 21, "gamma": 31}, "quick": {"delta": 6, "gamma": 7}}


@scenario("fig-2.11", "Fig. 2.11: t_f against PGV δ and WPV γ on the 3R line (2.33), TOPP failures marked")
def fig_2_11(full: bool = True, out: Optional[Path] = None) -> dict:
    from labkit.figures import ch2 as plots

    st = _settings(full)
    rows, figures = [], []
    for method, name in steps(thesis.FIG_2_11["sweeps"], "sweeps"):
        m = methods.get(method)
        lo, hi = m.param_spec(name)["sweep"]
        vals = np.round(np.linspace(lo, hi, _FIG_2_11_POINTS["full" if full else "quick"][name]), 4)
        for reading in readings(m):
            extra = {} if reading is None else {"gamma_mode": reading}
            # Q.^0 is the all-ones matrix, no weight: the elementwise sweep starts above 0
            vs = vals[vals > 0] if reading == "elementwise" and name == "gamma" else vals
            found = [_tf_or_cause(m.name, **{name: v}, **extra, **st) for v in vs]
            tfs, why = [t for t, _ in found], [c for _, c in found]
            label = m.label + (f" ({reading})" if reading else "")
            rows += [{"method": label, "parameter": name, "value": float(v), "tf": t, "topp_failed": t is None,
                      "cause": c} for v, t, c in zip(vs, tfs, why)]
            if out is not None:
                xl = rf"$\{name}$ of {m.param_spec(name)['eq']}" + (" [per unit s]" if name == "delta" else "")
                figures.append(plots.save_sweep(vs, tfs, Path(out) / f"fig-2.11_{m.name}_{name}"
                                                f"{'_' + reading if reading else ''}.png", xl,
                                                f"Fig. 2.11: {label}, $t_f$ vs {name} (3R line (2.33))",
                                                causes=why))
    notes = ["t_f = None: the plan failed for that value, and 'cause' says why (TOPP infeasible, Q_γ not "
             "positive definite, ...); the thesis' Fig. 2.11 shows only the range where the path can be "
             "time-parameterized.",
             "δ per unit s (the thesis' per-sample δ times 1000)."]
    return {"scenario": "fig-2.11", "rows": rows,
            "columns": ["method", "parameter", "value", "tf", "cause"], "notes": notes,
            "figures": [str(f) for f in figures]}


# -- Tables 2.4-2.7: the UR10 and the LWR ------------------------------------------------------------
#: the quick variant's Δs where 0.005 does not work: ACC on the UR10 circle (q5 turns ~10 rad)
#: drifts more than 1 mm off the path at Δs = 0.005 (RK4 error, > labkit.ch2.plan.TRACKING_TOL)
#: and stays on it at 0.002
QUICK_DS = {("ur10", "circle"): 0.002}


def _spatial_settings(full: bool, robot: Optional[str] = None, task: Optional[str] = None) -> dict:
    # quick: Δs 5x and the grid 1/5 of the thesis'; enough for orderings, not for 3 digits
    return {"ds": 0.001, "grid": 1000} if full else {"ds": QUICK_DS.get((robot, task), 0.005), "grid": 200}


def quick_note(robot: str, tasks) -> str:
    """The quick variant's note: which Δs and grid each task used."""
    special = [f"{robot} {t}: Δs = {QUICK_DS[(robot, t)]:g}, since at 0.005 its ACC joint path drifts more "
               f"than 1 mm off the path" for t in tasks if (robot, t) in QUICK_DS]
    return ("quick variant: Δs = 0.005, TOPP grid 200" + (f" ({'; '.join(special)})" if special else "")
            + "; without --quick: Δs = 0.001, grid 1000 as in the thesis")


def _plan_row(robot: str, task: str, method: str, st: dict, gamma_mode: Optional[str] = None,
              thesis_tf: Optional[float] = None, label: Optional[str] = None, **kw) -> dict:
    """One row: t_f of ``method`` with the task's thesis parameters, path length, max |q'_i|; or tf None, the error."""
    extra = {} if gamma_mode is None else {"gamma_mode": gamma_mode}
    row = {"task": task, "method": label or methods.get(method).label, "reading": gamma_mode or "-",
           "thesis_tf": thesis_tf}
    try:
        r = plan(robot, task, method, **extra, **st, **kw)
    except LabkitError as e:
        row.update(tf=None, params=None, note=e.as_message(f"{type(e).__name__}: ", limit=200 + len(type(e).__name__) + 2),
                   joint_path_length=None, max_qp=None)
    else:
        notes = [f"f(q0) {1000 * r.initial_task_error:.1f} mm from x(0)"] if r.initial_task_error >= NOTE_OFFSET else []
        notes += [q_limit_flag(r.q_limit_violations)] if r.q_limit_violations else []
        row.update(tf=r.tf, params=r.summary()["params"], joint_path_length=float(r.jpath.length),
                   max_qp=float(np.abs(r.jpath.qp).max()), q_limit_violations=r.q_limit_violations,
                   note="; ".join(notes))
    row["diff_%"] = None if (row["tf"] is None or thesis_tf is None) else \
        100.0 * (row["tf"] - thesis_tf) / thesis_tf
    return row


def q_limit_flag(violations) -> str:
    """A row's note on the joints whose q(s) leaves its range (not imposed: the thesis does not).

    Example:
        >>> q_limit_flag([{"joint": 5, "worst": 4.964, "q_min": -2.967, "q_max": 2.967, "s": 0.224}])
        'q outside the joint range (not imposed): joint 5 reaches 4.96 rad (±2.97) from s = 0.22'
    """
    return "q outside the joint range (not imposed): " + ", ".join(
        f"joint {v['joint']} reaches {v['worst']:.3g} rad ({range_text(round(v['q_min'], 2), round(v['q_max'], 2))}) "
        f"from s = {v['s']:.2f}" for v in violations)


def ordering(rows, key: str = "tf") -> str:
    """'ACC < WPV < PGV' from rows with ``method`` and ``key`` (rows whose value is None left out).

    Example:
        >>> ordering([{"method": "PGV", "tf": 2.0}, {"method": "ACC", "tf": 1.0}, {"method": "WPV", "tf": None}])
        'ACC < PGV'
    """
    ok = sorted((r[key], r["method"]) for r in rows if r.get(key) is not None)
    return " < ".join(m for _, m in ok)


def _method_table(robot: str, tasks, full: bool, scale: float = 1.0) -> tuple[list, list]:
    """Per task every Ch. 2 method, thesis parameters, both Q_γ readings where it has Q_γ, and the orderings."""
    rows, orders = [], []
    for task in steps(tasks, "tasks"):
        st = _spatial_settings(full, robot, task)
        tk = plan_tasks.get(robot, task)
        by_mode: dict = {mode: [] for mode in GAMMA_MODES}
        plain: list = []
        for mode in GAMMA_MODES:
            for m in methods.of_chapter(2):
                no_q_gamma = readings(m) == (None,)  # one row, in the first reading's pass
                if no_q_gamma and mode != GAMMA_MODES[0]:
                    continue
                r = _plan_row(robot, task, m.name, st, gamma_mode=None if no_q_gamma else mode,
                              thesis_tf=tk.thesis_tf.get(m.name), tau_scale=scale, qd_scale=scale)
                rows.append(r)
                (plain if no_q_gamma else by_mode[mode]).append(r)
        for mode, rs in by_mode.items():
            group = plain + rs
            orders.append({"task": task, "reading": mode, "ours": ordering(group),
                           "thesis": ordering(group, "thesis_tf"),
                           "acc_fastest": _proposed_fastest(group)})
    return rows, orders


def long_path_notes(rows) -> list:
    """Notes for rows whose joint path is over 2x PGV's: the null-space term spins light joints, (2.8) sets t_f."""
    base = methods.of_chapter(2)[0].label
    out = []
    for r in rows:
        ref = [p for p in rows if p["task"] == r["task"] and p["method"] == base]
        if r["method"] == base or not ref or r.get("joint_path_length") is None \
                or ref[0].get("joint_path_length") is None:
            continue
        if r["joint_path_length"] > 2 * ref[0]["joint_path_length"]:
            out.append(f"{r['task']} {r['method']} ({r['reading']}): joint path {r['joint_path_length']:.1f} rad "
                       f"long ({base} {ref[0]['joint_path_length']:.1f}), largest |q'_i| {r['max_qp']:.0f} rad per "
                       f"unit s: the profile is held down by the velocity MVC, t_f = {r['tf']:.3f} s")
    return out


def _proposed_fastest(group) -> Optional[bool]:
    """Whether the thesis' proposed method (ACC) is the fastest of the group (None: no data)."""
    label = methods.get(thesis.CH2_PROPOSED).label
    acc = [r["tf"] for r in group if r["method"] == label]
    others = [r["tf"] for r in group if r["method"] != label and r["tf"] is not None]
    if not acc or acc[0] is None or not others:
        return None
    return bool(acc[0] < min(others))


_SPATIAL_NOTES = [
    "Our UR10/LWR dynamics are labkit's URDFs (generated by labkit/model/urdfgen.py from its tables; "
    "docs/robots.md), not the thesis' identified models "
    "(Gaz et al. 2018/2014, not fully public), and the thesis prints the paths' lengths/radii but not "
    "their directions or centres: labkit's choices are in each task's description (labkit plan "
    "--task list). Times cannot match; compare orderings.",
    "PGV δ as written in (2.12) (per unit s); WPV/ACC with Q_γ as written (matrix power) and as Q.^γ "
    "(elementwise, labkit's sign(Q)|Q|^γ); the elementwise weight is refused where it is not positive "
    "definite (then tf is None and the note says so). ACC Kp = 400 I, Kd = 40 I (unstated in the thesis).",
]


def _gains(table: dict, task: str) -> str:
    """'23.9 % / 35.8 % below WPV / PGV' from a table's printed gains of the proposed method."""
    g = table["acc_gain_%"][task]
    return " / ".join(f"{v:g} %" for v in g.values()) + " below " + " / ".join(methods.get(k).label for k in g)


def _q0_table(table: dict, robot: str, full: bool, x0=None, task: Optional[str] = None) -> list:
    """Table 2.4 / 2.6: the method from each printed q0, with ‖f(q0) − x0‖ (``task``: a reconstructed line instead)."""
    st = _spatial_settings(full, robot, table["task"])
    label = methods.get(table["method"]).label
    x0 = x0 if x0 is not None else plan_tasks.get(robot, "line").spec["p0"]
    return [{**_plan_row(robot, task or table["task"], table["method"], st, thesis_tf=tf, label=f"{label} q0({name})",
                         q0=np.array(q0, float)), "q0": list(q0), "f_q0_to_x0_mm": _dist_mm(robot, q0, x0)}
            for name, q0, tf in table["rows"]]


#: why our spatial-arm numbers differ from the thesis', by robot (docs/results.md, docs/robots.md)
SPATIAL_CAUSE = {"ur10": "our UR10 model and path placement", "lwr4": "our LWR model and path placement"}


#: why a held-out number of a reconstructed setup differs, by robot
FIT_CAUSE = {"ur10": "our UR10 model (ACC's weight Q (2.16) is built from it)",
             "lwr4": "our LWR model (no placement matches PGV and WPV together)",
             "lwr4-rotor": "our LWR model with a fitted rotor inertia"}
#: the robots whose reconstructed tasks a table shows: the model as it is, then its variants
FIT_ROBOTS = {"ur10": ("ur10",), "lwr4": ("lwr4", "lwr4-rotor")}


def _fitted_tasks(robot: str) -> list:
    """The reconstructed variants (labkit.ch2.fitted) of ``robot``'s tasks, in registration order."""
    try:
        have = plan_tasks.names(robot)
    except LabkitError:
        return []
    return [t for t in have if plan_tasks.get(robot, t).thesis.get("fitted")]


def _fit_label(robot: str, name: str) -> str:
    """How a row names a reconstructed task: 'line-fit', or 'line-fit on lwr4-rotor' on a robot variant."""
    return name if robot in FIT_ROBOTS else f"{name} on {robot}"


def _mark_fit(row: dict, task, robot: str, method: str) -> dict:
    """A reconstructed setup's row: its calibration targets named (``fitted``), the cause of a held-out difference."""
    if method in task.thesis["fitted"]:
        row["fitted"] = ["tf"]
    row["cause"] = FIT_CAUSE[robot]
    row["note"] = "; ".join(x for x in (row.get("note"), f"calibrated on {', '.join(task.thesis['fitted'])}"
                                        if method in task.thesis["fitted"] else "held out") if x)
    return row


def _fit_method_rows(robot: str, full: bool) -> list:
    """Every Ch. 2 method on ``robot``'s reconstructed tasks, Q_γ as written (the fit's reading), targets marked."""
    rows = []
    for name in _fitted_tasks(robot):
        tk = plan_tasks.get(robot, name)
        st = _spatial_settings(full, robot.split("-")[0], name.replace("-fit", ""))
        for m in methods.of_chapter(2):
            mode = "matrix" if "gamma" in m.param_names() else None
            row = _plan_row(robot, name, m.name, st, gamma_mode=mode, thesis_tf=tk.thesis_tf.get(m.name))
            rows.append(_mark_fit(row, tk, robot, m.name))
    return rows


def _mark_robot(rows, robot: str, name: str) -> list:
    """A reconstructed task's rows: the ``robot`` and ``task_name`` they ran, the task named by :func:`_fit_label`."""
    for r in rows:
        r.update(robot=robot, task_name=name, task=_fit_label(robot, name))
    return rows


def _gain_rows(rows, table: dict, robot: str) -> list:
    """ACC's reduction of t_f w.r.t. WPV and PGV on each reconstructed task: a target only where both t_f were."""
    acc = methods.get(thesis.CH2_PROPOSED).label
    out = []
    for name in _fitted_tasks(robot):
        tk = plan_tasks.get(robot, name)
        base = name.replace("-fit", "")
        tf = {r["method"]: r["tf"] for r in rows if r.get("task_name", r.get("task")) == name
              and r.get("robot", robot) == robot and "tf" in r}
        for other, pct in table["acc_gain_%"].get(base, {}).items():
            lab = methods.get(other).label
            ours = None if (tf.get(acc) is None or tf.get(lab) is None) else 100.0 * (1.0 - tf[acc] / tf[lab])
            row = {"task": _fit_label(robot, name), "task_name": name, "robot": robot,
                   "method": f"{acc} vs {lab}", "reading": "-", "reduction_%": ours,
                   "thesis_reduction_%": pct, "cause": FIT_CAUSE[robot],
                   "note": "the text's reduction of t_f, 1 − t_f,ACC / t_f," + lab}
            if thesis.CH2_PROPOSED in tk.thesis["fitted"] and other in tk.thesis["fitted"]:
                row["fitted"] = ["reduction_%"]
            out.append(row)
    return out


def _own_as_variants(rows) -> list:
    """labkit's own placements stay beside the reconstructed ones, not counted."""
    for r in rows:
        if not r.get("fitted") and "task_name" not in r and not str(r.get("task", "")).endswith("-fit"):
            r["intent"] = "variant"
    return rows


def _tables_result(name: str, robot: str, rows, orders, notes) -> dict:
    # as on the 3R arm, the thesis' times are taken to be Q.^γ's: where a task and method has both
    # readings, the matrix power as written is labkit's variant beside it
    both = {(r.get("task"), r["method"]) for r in rows if r.get("reading") == "elementwise"}
    for r in rows:
        if r.get("reading") == "matrix" and (r.get("task"), r["method"]) in both:
            r["intent"] = "variant"
        if r.get("reading") == "elementwise" and r.get("tf") is None:
            r["cause"] = "Q.^γ not positive definite on our model"
    cols = ["task", "method", "reading", "tf", "thesis_tf", "diff_%", "joint_path_length", "max_qp"]
    if any("reduction_%" in r for r in rows):
        cols += ["reduction_%", "thesis_reduction_%"]
    return {"scenario": name, "rows": _own_as_variants(rows), "orderings": orders, "cause": SPATIAL_CAUSE[robot],
            "columns": cols + ["note"], "notes": notes}


@scenario("table-2.5", "Table 2.5: UR10 line and circle, PGV / WPV / ACC + TOPP with the thesis' parameters")
def table_2_5(full: bool = True, out: Optional[Path] = None) -> dict:
    t = thesis.TABLE_2_5
    rows, orders = _method_table("ur10", ("line", "circle"), full)
    notes = list(_SPATIAL_NOTES) + [
        f"Thesis: {methods.get(thesis.CH2_PROPOSED).label} is fastest on both tasks ({_gains(t, 'line')} on the line; "
        f"{_gains(t, 'circle')} on the circle).",
        _orderings_note(orders),
    ]
    return _with_fits("table-2.5", "ur10", ("line", "circle"), t, full, rows, orders, notes + long_path_notes(rows))


@scenario("table-2.7", "Table 2.7: LWR line and ellipse, PGV / WPV / ACC + TOPP, and ACC at 95 % limits")
def table_2_7(full: bool = True, out: Optional[Path] = None) -> dict:
    t95 = thesis.LWR_95
    acc = methods.get(thesis.CH2_PROPOSED)
    label95 = f"{acc.label} {100 * t95['scale']:g} %"
    rows, orders = _method_table("lwr4", ("line", "ellipse"), full)
    for task in ("line", "ellipse"):
        st = _spatial_settings(full, "lwr4", task)
        for mode in readings(acc):
            rows.append(_plan_row("lwr4", task, acc.name, st, gamma_mode=mode, thesis_tf=t95["tf"][task],
                                  label=label95, tau_scale=t95["scale"], qd_scale=t95["scale"]))
        full_rows = [r for r in rows if r["task"] == task and r["method"] == acc.label]
        r95 = [r for r in rows if r["task"] == task and r["method"] == label95]
        for a, b in zip(full_rows, r95):
            b["vs_100"] = None if (a["tf"] is None or b["tf"] is None) else b["tf"] / a["tf"]
    t = thesis.TABLE_2_7
    tk = {name: plan_tasks.get("lwr4", name) for name in ("line", "ellipse")}
    ratio = {task: t95["tf"][task] / tk[task].thesis_tf[acc.name] for task in ("line", "ellipse")}
    notes = list(_SPATIAL_NOTES) + [
        f"Thesis: {acc.label} fastest (line: {_gains(t, 'line')}; ellipse: {t['acc_gain_%']['ellipse']['wpv']:g} % "
        f"below both); the experiments re-ran {acc.label} at {100 * t95['scale']:g} % of τ_max and q̇_max: "
        f"{t95['tf']['line']:g} s (line), {t95['tf']['ellipse']:g} s (ellipse), i.e. ×{ratio['line']:.3f} and "
        f"×{ratio['ellipse']:.3f} of Table 2.7 (√(1/0.95) = 1.026 if only torque bounds were active, "
        "1/0.95 = 1.053 if only velocity bounds were).",
        _orderings_note(orders),
        f"LWR ellipse: q0 = {list(tk['ellipse'].q0)} is "
        f"{_dist_mm('lwr4', tk['ellipse'].q0, thesis.LWR_PATHS['ellipse_x0']):.1f} mm from the "
        f"printed x0 = {tuple(thesis.LWR_PATHS['ellipse_x0'])} m (the path starts at x0; {acc.label}'s PD removes "
        "the offset).",
    ]
    notes += long_path_notes([r for r in rows if r["method"] != label95])

    def at_95(robot: str, name: str) -> list:  # the 95 % re-plan on each reconstructed task: held out
        tk, base = plan_tasks.get(robot, name), name.replace("-fit", "")
        st = _spatial_settings(full, "lwr4", base)
        r = _plan_row(robot, name, acc.name, st, gamma_mode="matrix", thesis_tf=t95["tf"][base], label=label95,
                      tau_scale=t95["scale"], qd_scale=t95["scale"])
        out = [_mark_fit(r, tk, robot, "acc 95")]
        if base == "line":  # Table 2.8's plans (95 % of q̇_max, a share of τ_max): held out too
            for pct, tf8, _ in thesis.TABLE_2_8:
                if pct == round(100 * t95["scale"]):
                    continue  # the 95 % row above
                r = _plan_row(robot, name, acc.name, st, gamma_mode="matrix", thesis_tf=tf8,
                              label=f"{acc.label} {pct} % τ_max", tau_scale=pct / 100.0, qd_scale=t95["scale"])
                out.append(_mark_fit(r, tk, robot, "acc table 2.8"))
        return out
    return _with_fits("table-2.7", "lwr4", ("line", "ellipse"), t, full, rows, orders, notes, at_95)


def _orderings_note(orders) -> str:
    return "orderings: " + "; ".join(f"{o['task']} ({o['reading']}): ours {o['ours']}, thesis {o['thesis']}"
                                     for o in orders)


def _with_fits(name: str, robot: str, tasks: tuple, t: dict, full: bool, rows, orders, notes,
               extra=lambda robot, task: []) -> dict:
    """Table 2.5 / 2.7 with ``robot``'s reconstructed tasks' rows (and ``extra(robot, task)``), gains and notes."""
    for fit_robot in FIT_ROBOTS[robot]:
        fit = _fit_method_rows(fit_robot, full)
        for task in _fitted_tasks(fit_robot):
            fit += extra(fit_robot, task)
            _mark_robot([r for r in fit if r["task"] == task], fit_robot, task)
        rows += fit + _gain_rows(fit, t, fit_robot)
        notes += fit_notes(fit_robot)
    if not full:
        notes.append(quick_note(robot, tasks))
    return _tables_result(name, robot, rows, orders, notes)


# -- --tuned: every method tuned alike (labkit.study.tables) ------------------------------------------
def _tuned(name: str, robot: str, tasks: tuple):
    def run(full: bool = True, out: Optional[Path] = None, budget: Optional[int] = None) -> dict:
        from labkit.study.tables import budget_of, tuned_table

        st = _settings(full) if robot == "planar3r" else (lambda r, t: _spatial_settings(full, r, t))
        return tuned_table(name, robot, tasks, st, budget_of(full, budget))
    return run


for _name, _robot, _tasks in (("table-2.1", "planar3r", ("line",)), ("table-2.5", "ur10", ("line", "circle")),
                              ("table-2.7", "lwr4", ("line", "ellipse"))):
    tuned_variant(_name, len(_tasks))(_tuned(_name, _robot, _tasks))


def _dist_mm(robot, q, x) -> float:
    return 1000.0 * float(np.linalg.norm(load(robot).fk(np.asarray(q, float)) - np.asarray(x, float)))


def _q0_scenario(name: str, t: dict, robot: str, full: bool, rows: list, first_note: str, x0=None) -> dict:
    """Table 2.4 / 2.6 from its rows: the notes, labkit's placements as variants, the reconstructed line's rows."""
    lo, hi = t["a_gain_%"]
    notes = [
        first_note + f"{methods.get(t['method']).label}'s PD term (2.28) "
        + ("pulls the task point onto the path." if robot == "ur10" else "removes the offset."),
        f"Thesis: q0(a), found with (2.29), is {lo:g}-{hi:g} % faster than (b) and (c).",
        f"ours: {ordering(rows)}; thesis: {ordering(rows, 'thesis_tf')}",
    ] + _SPATIAL_NOTES[:1]
    rows = _own_as_variants(rows)
    for fit_robot in FIT_ROBOTS[robot]:
        rows += _fit_q0_rows(t, fit_robot, full, x0=x0)
        notes += fit_notes(fit_robot, ("line-fit",))
    if not full:
        notes.append(quick_note(robot, ("line",)))
    return {"scenario": name, "rows": rows, "cause": SPATIAL_CAUSE[robot],
            "columns": ["task", "method", "q0", "f_q0_to_x0_mm", "tf", "thesis_tf", "diff_%", "reduction_%",
                        "thesis_reduction_%", "note"],
            "notes": notes}


@scenario("table-2.4", "Table 2.4: UR10 line, ACC from the three printed initial configurations")
def table_2_4(full: bool = True, out: Optional[Path] = None) -> dict:
    rows = _q0_table(thesis.TABLE_2_4, "ur10", full)
    return _q0_scenario("table-2.4", thesis.TABLE_2_4, "ur10", full, rows, (
        "The thesis gives no x(0) for the UR10 line; labkit's line starts at f(q0(a)). q0(b) and q0(c) "
        "(printed to 2 decimals, 'all associated to the desired initial position x(0)') are "
        + ", ".join(f"{r['f_q0_to_x0_mm']:.1f} mm" for r in rows[1:]) + " from it: kept as printed; "))


@scenario("table-2.6", "Table 2.6: LWR line, ACC from the three printed initial configurations")
def table_2_6(full: bool = True, out: Optional[Path] = None) -> dict:
    x0 = tuple(thesis.LWR_PATHS["line_x0"])
    rows = _q0_table(thesis.TABLE_2_6, "lwr4", full, x0=x0)
    return _q0_scenario("table-2.6", thesis.TABLE_2_6, "lwr4", full, rows, (
        f"x0 = {x0} m is printed; f(q0) of the rows (q0 printed to 2 decimals) is "
        + ", ".join(f"{r['f_q0_to_x0_mm']:.1f} mm" for r in rows)
        + " from it (consistent with rounding: 0.005 rad on a 0.8 m lever is 4 mm); kept as printed, "), x0=x0)


def _fit_q0_rows(table: dict, robot: str, full: bool, x0=None) -> list:
    """Table 2.4 / 2.6 on the reconstructed line: ACC from each printed q0, and q0(a)'s reduction
    of t_f w.r.t. (b) and (c) (the text's 8-9 % / 8.5-10.5 %, here as the table's own ratios)."""
    name = "line-fit"
    if name not in _fitted_tasks(robot):
        return []
    tk = plan_tasks.get(robot, name)
    # the fit's own targets first (Table 2.5 / 2.7's numbers it was calibrated on), so the verdict
    # names them
    targets = [r for r in _fit_method_rows(robot, full) if r["task"] == name and r.get("fitted")]
    rows = _q0_table(table, robot, full, x0=x0, task=name)
    for r in rows:
        _mark_fit(r, tk, robot, table["method"] if r["method"].endswith("q0(a)") else "-")
    a = rows[0]
    for r in rows[1:]:
        ours = None if (a["tf"] is None or r["tf"] is None) else 100.0 * (1.0 - a["tf"] / r["tf"])
        theirs = 100.0 * (1.0 - a["thesis_tf"] / r["thesis_tf"])
        rows.append({"method": f"{a['method']} vs {r['method'].split()[-1]}", "reduction_%": ours,
                     "thesis_reduction_%": round(theirs, 2), "cause": FIT_CAUSE[robot],
                     "note": "q0(a)'s reduction of t_f, 1 − t_f(a)/t_f (the text: "
                             f"{table['a_gain_%'][0]:g}-{table['a_gain_%'][1]:g} %)"})
    return _mark_robot(targets + rows, robot, name)


def fit_notes(robot: str, only=None) -> list:
    """One note per reconstructed task of ``robot``: what was fitted, on what, with what."""
    return [f"{robot} {name}: {plan_tasks.get(robot, name).description}" for name in _fitted_tasks(robot)
            if not only or name in only]
