"""Scenarios of thesis Ch. 2 (see labkit.scenarios): Table 2.1 and Fig. 2.11 on the 3R arm.

Table 2.1 (path (2.33), q0 = (π/4, π/4, π/4), torque bounds only) is re-run as the thesis states
it, plus the readings where the text is ambiguous:

* PGV δ = 0.005 is the thesis' per-sample gain (Δs = 0.001), i.e. δ = 5 in the units of (2.12);
* WPV and ACC with Q_γ = exp(γ ln Q) as written (matrix power) and with MATLAB's Q.^γ
  (elementwise), and the best γ under the matrix reading on a γ grid;
* ACC's Kp, Kd are not printed: labkit uses Kp = 400 I, Kd = 40 I (critically damped; a note
  gives t_f with Kp = Kd = 0 too). f(q0) is 7.1 mm off x(0): kept, as printed.
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from labkit.errors import LabkitError
from labkit.scenarios import scenario

_THESIS = {"pgv0": 0.6082, "pgv": 0.5535, "wpv": 0.4346, "acc": 0.3840}
_ACC = {"gamma": 0.8, "delta2": 0.1, "delta1_max": 100.0, "damping": 0.5}


def _settings(full: bool) -> dict:
    # quick: half the samples of s and 40 % of the grid; t_f moves by < 1 % (measured)
    return {"ds": 0.001, "grid": 1000} if full else {"ds": 0.002, "grid": 400}


def _run(method: str, **kw):
    from labkit.ch2.plan import plan

    return plan("planar3r", task="line", method=method, task_defaults=False, **kw)


def _try_tf(method: str, **kw) -> Optional[float]:
    try:
        return _run(method, **kw).tf
    except LabkitError:
        return None  # TOPP (or the method) failed for this parameter: Fig. 2.11's "outside the range"


def _best(method: str, name: str, values, **kw):
    tfs = [_try_tf(method, **{name: v}, **kw) for v in values]
    ok = [(t, v) for t, v in zip(tfs, values) if t is not None]
    best = min(ok) if ok else (None, None)
    return best[1], best[0], tfs


def _row(method, params, tf, thesis_tf, note):
    return {"method": method, "params": params, "tf": tf, "thesis_tf": thesis_tf,
            "diff_%": None if tf is None else 100.0 * (tf - thesis_tf) / thesis_tf, "note": note}


@scenario("table-2.1", "Table 2.1: 3R arm, line (2.33), PGV / WPV / ACC + TOPP, torque bounds only")
def table_2_1(full: bool = True, out: Optional[Path] = None) -> dict:
    from labkit.ch2.plan import DEFAULT_KD, DEFAULT_KP, thesis_delta, write_figures

    st = _settings(full)
    rows, figures = [], []
    r = _run("pgv", delta=0.0, **st)
    rows.append(_row("PGV", {"delta": 0.0}, r.tf, _THESIS["pgv0"], "δ = 0 is the plain pseudoinverse (2.11)"))
    d = thesis_delta(0.005)
    r = _run("pgv", delta=d, **st)
    rows.append(_row("PGV", {"delta_thesis": 0.005, "delta": d}, r.tf, _THESIS["pgv"],
                     f"thesis δ = 0.005 per Δs = 0.001 sample = δ {d:g} in (2.12) (labkit's --delta)"))
    if out is not None:
        figures += write_figures(r, out, ("phase", "strobe"))
    r = _run("wpv", gamma=1.3, gamma_mode="matrix", **st)
    rows.append(_row("WPV", {"gamma": 1.3, "gamma_mode": "matrix"}, r.tf, _THESIS["wpv"],
                     "(2.17) as written: matrix power exp(γ ln Q)"))
    r = _run("wpv", gamma=1.3, gamma_mode="elementwise", **st)
    rows.append(_row("WPV", {"gamma": 1.3, "gamma_mode": "elementwise"}, r.tf, _THESIS["wpv"],
                     "the other reading: MATLAB's Q.^γ entry by entry (reproduces the thesis)"))
    if out is not None:
        figures += write_figures(r, out, ("phase", "strobe"))
    gam = np.round(np.arange(0.0, 3.01, 0.1 if full else 0.5), 3)
    g_best, tf_best, _ = _best("wpv", "gamma", gam, gamma_mode="matrix", **st)
    rows.append(_row("WPV", {"gamma": g_best, "gamma_mode": "matrix", "searched": f"{gam[0]:g}..{gam[-1]:g}"
                             f" step {gam[1] - gam[0]:g}"}, tf_best, _THESIS["wpv"],
                     "best γ on the grid under the matrix reading"))
    acc_notes = []
    r = _run("acc", gamma_mode="matrix", **_ACC, **st)
    rows.append(_row("ACC", {**_ACC, "gamma_mode": "matrix", "Kp": DEFAULT_KP, "Kd": DEFAULT_KD}, r.tf,
                     _THESIS["acc"], f"(2.17) as written; joint path {r.jpath.length:.2f} rad long"))
    r = _run("acc", gamma_mode="elementwise", **_ACC, **st)
    rows.append(_row("ACC", {**_ACC, "gamma_mode": "elementwise", "Kp": DEFAULT_KP, "Kd": DEFAULT_KD}, r.tf,
                     _THESIS["acc"], f"Q.^γ reading; joint path {r.jpath.length:.2f} rad long"))
    if out is not None:
        figures += write_figures(r, out)
    tf0 = _try_tf("acc", gamma_mode="elementwise", **{**_ACC, "kp": 0.0, "kd": 0.0}, **st)
    if tf0 is not None:
        acc_notes.append(f"ACC (elementwise) with Kp = Kd = 0 (no PD, the 7.1 mm start error stays): "
                         f"t_f = {tf0:.4f} s; Kp, Kd hardly matter here")
    gam_acc = np.round(np.arange(0.0, 2.01, 0.1 if full else 0.5), 3)
    ga_best, tfa_best, _ = _best("acc", "gamma", gam_acc, gamma_mode="matrix",
                                 **{k: v for k, v in _ACC.items() if k != "gamma"}, **st)
    rows.append(_row("ACC", {**{k: v for k, v in _ACC.items() if k != "gamma"}, "gamma": ga_best,
                             "gamma_mode": "matrix", "searched": f"{gam_acc[0]:g}..{gam_acc[-1]:g} step "
                             f"{gam_acc[1] - gam_acc[0]:g}"},
                     tfa_best, _THESIS["acc"], "best γ on the grid under the matrix reading"))
    notes = [
        "Path (2.33) x(s) = (0.75 s, 1.2 − s), q0 = (π/4, π/4, π/4), |τ| ≤ 20 Nm, no velocity limits, "
        f"Δs = {st['ds']:g}, TOPP grid {st['grid']} (seidel, interpolation discretization, rest to rest).",
        "f(q0) = (0, 1.2071) is 7.1 mm off x(0) = (0, 1.2): path and q0 are kept as printed; the first-order "
        "methods carry the offset, ACC's PD term removes it.",
        "δ convention: labkit's --delta is the δ of (2.12) per unit s; the thesis' 0.005 multiplies the "
        "gradient once per Δs = 0.001 sample, i.e. --delta 5.",
        "Q_γ (2.17): the matrix power as written does not reproduce WPV's 0.4346 s nor ACC's 0.3840 s; the "
        "entry-wise MATLAB power Q.^γ does. labkit defaults to the text (--gamma-mode matrix) and offers "
        "--gamma-mode elementwise.",
        f"ACC Kp = {DEFAULT_KP:g} I, Kd = {DEFAULT_KD:g} I (unstated in the thesis; critically damped, ω = 20 "
        "per unit s); q'0 from (2.30) with δ = 0.",
    ] + acc_notes
    if not full:
        notes.append("quick variant: coarser Δs, grid and γ grids than the thesis' (use without --quick "
                     "for Δs = 0.001, 1000 grid points, γ step 0.1)")
    return {"scenario": "table-2.1", "rows": rows,
            "columns": ["method", "params", "tf", "thesis_tf", "diff_%", "note"],
            "notes": notes, "figures": [str(f) for f in figures]}


@scenario("fig-2.11", "Fig. 2.11: t_f against PGV δ and WPV γ on the 3R line (2.33), TOPP failures marked")
def fig_2_11(full: bool = True, out: Optional[Path] = None) -> dict:
    from labkit.figures import ch2 as plots

    st = _settings(full)
    deltas = np.round(np.linspace(0.0, 20.0, 21 if full else 6), 4)
    gammas = np.round(np.linspace(0.0, 3.0, 31 if full else 7), 4)
    rows, figures = [], []
    sweeps = (("pgv", "delta", deltas, {}), ("wpv", "gamma", gammas, {"gamma_mode": "matrix"}),
              ("wpv", "gamma", gammas[gammas > 0], {"gamma_mode": "elementwise"}))
    for method, name, vals, extra in sweeps:
        _, _, tfs = _best(method, name, vals, **extra, **st)
        label = method.upper() + (f" ({extra['gamma_mode']})" if extra else "")
        for v, t in zip(vals, tfs):
            rows.append({"method": label, "parameter": name, "value": float(v), "tf": t,
                         "topp_failed": t is None})
        if out is not None:
            xl = r"$\delta$ of (2.12) [per unit s]" if name == "delta" else r"$\gamma$ of (2.17)"
            figures.append(plots.save_sweep(vals, tfs, Path(out) / f"fig-2.11_{method}_{name}"
                                            f"{'_' + extra['gamma_mode'] if extra else ''}.png", xl,
                                            f"Fig. 2.11: {label}, t_f vs {name} (3R line (2.33))"))
    notes = ["t_f = None: TOPP (or the method) failed for that value; the thesis' Fig. 2.11 shows only the "
             "range where the path can be time-parameterized.",
             "δ per unit s (the thesis' per-sample δ times 1000)."]
    return {"scenario": "fig-2.11", "rows": rows,
            "columns": ["method", "parameter", "value", "tf", "topp_failed"], "notes": notes,
            "figures": [str(f) for f in figures]}


# -- Tables 2.4-2.7: the UR10 and the LWR ------------------------------------------------------------
#: Table 2.4 / 2.6: ACC from three initial configurations (thesis t_f)
Q0_ROWS = {
    "ur10": [("a", (0.87, -0.28, -1.29, -2.05, -2.49), 0.5924),
             ("b", (0.67, -1.26, 0.41, -4.69, -5.18), 0.6437),
             ("c", (0.62, -0.28, -1.34, -2.17, -0.76), 0.6511)],
    "lwr4": [("a", (-1.12, 1.80, -0.55, 1.71, 2.43, 0.29), 0.4743),
             ("b", (-0.34, 1.94, 0.16, 1.71, 1.20, -0.43), 0.5144),
             ("c", (-0.72, 1.94, -0.08, 1.73, 1.60, 0.51), 0.5242)],
}
#: the LWR experiments' conservative re-run of ACC at 95 % of τ_max and q̇_max (Sec. 2.4)
THESIS_95 = {"line": 0.496, "ellipse": 1.081}
LWR_X0 = (-0.4, 0.25, 0.3)


#: the quick variant's Δs where 0.005 does not work: ACC on the UR10 circle (q5 turns ~10 rad)
#: drifts 1.1-2.0 mm off the path at Δs = 0.0025-0.005 (RK4 error, > labkit.ch2.plan.TRACKING_TOL)
#: and stays within 0.39 mm at 0.002 (0.17 mm at 0.001), t_f within 0.5 % of the Δs = 0.001 one
QUICK_DS = {("ur10", "circle"): 0.002}


def _spatial_settings(full: bool, robot: Optional[str] = None, task: Optional[str] = None) -> dict:
    # quick: Δs 5x and the grid 1/5 of the thesis'; enough for orderings, not for 3 digits
    if full:
        return {"ds": 0.001, "grid": 1000}
    return {"ds": QUICK_DS.get((robot, task), 0.005), "grid": 200}


def quick_note(robot: str, tasks) -> str:
    """The quick variant's note: which Δs and grid each task used."""
    special = [f"{robot} {t}: Δs = {QUICK_DS[(robot, t)]:g}, since at 0.005 its ACC joint path drifts more "
               f"than 1 mm off the path" for t in tasks if (robot, t) in QUICK_DS]
    return ("quick variant: Δs = 0.005, TOPP grid 200" + (f" ({'; '.join(special)})" if special else "")
            + "; without --quick: Δs = 0.001, grid 1000 as in the thesis")


def _plan_row(robot: str, task: str, method: str, st: dict, gamma_mode: Optional[str] = None,
              thesis_tf: Optional[float] = None, label: Optional[str] = None, **kw) -> dict:
    """One row: t_f of ``method`` on ``robot``/``task`` with the task's (thesis') parameters, the
    joint path's length and largest |q'_i|, or tf None and the error where it fails."""
    from labkit.ch2.plan import NOTE_OFFSET, plan

    extra = {} if gamma_mode is None else {"gamma_mode": gamma_mode}
    row = {"task": task, "method": label or method.upper(), "reading": gamma_mode or "-",
           "thesis_tf": thesis_tf}
    try:
        r = plan(robot, task, method, **extra, **st, **kw)
    except LabkitError as e:
        row.update(tf=None, params=None, note=f"{type(e).__name__}: {str(e)[:200]}",
                   joint_path_length=None, max_qp=None)
    else:
        notes = [f"f(q0) {1000 * r.initial_task_error:.1f} mm from x(0)"] if r.initial_task_error >= NOTE_OFFSET else []
        notes += [q_limit_flag(r.q_limit_violations)] if r.q_limit_violations else []
        row.update(tf=r.tf, params=r.params.used(), joint_path_length=float(r.jpath.length),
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
    from labkit.ch2.plan import _range

    return "q outside the joint range (not imposed): " + ", ".join(
        f"joint {v['joint']} reaches {v['worst']:.3g} rad ({_range(round(v['q_min'], 2), round(v['q_max'], 2))}) "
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
    """Rows PGV / WPV / ACC per task, both Q_γ readings, with the task's thesis parameters, and the
    orderings (ours and the thesis') per task and reading."""
    from labkit.ch2 import tasks as plan_tasks

    rows, orders = [], []
    for task in tasks:
        st = _spatial_settings(full, robot, task)
        tk = plan_tasks.get(robot, task)
        by_mode = {}
        for mode in GAMMA_READINGS:
            rs = [_plan_row(robot, task, "pgv", st, thesis_tf=tk.thesis_tf["pgv"],
                            tau_scale=scale, qd_scale=scale)] if mode == "matrix" else []
            rs += [_plan_row(robot, task, m, st, gamma_mode=mode, thesis_tf=tk.thesis_tf[m],
                             tau_scale=scale, qd_scale=scale) for m in ("wpv", "acc")]
            rows += rs
            by_mode[mode] = rs
        pgv = by_mode["matrix"][0]
        for mode, rs in by_mode.items():
            group = rs if mode == "matrix" else [pgv] + rs
            orders.append({"task": task, "reading": mode, "ours": ordering(group),
                           "thesis": ordering(group, "thesis_tf"),
                           "acc_fastest": _acc_fastest(group)})
    return rows, orders


def long_path_notes(rows) -> list:
    """Notes for method rows whose joint path is over 2x as long as PGV's on the same task: there
    the null-space term spins low-inertia joints, and the velocity bounds (2.8) set t_f."""
    out = []
    for r in rows:
        pgv = [p for p in rows if p["task"] == r["task"] and p["method"] == "PGV"]
        if r["method"] == "PGV" or not pgv or r.get("joint_path_length") is None \
                or pgv[0].get("joint_path_length") is None:
            continue
        if r["joint_path_length"] > 2 * pgv[0]["joint_path_length"]:
            out.append(f"{r['task']} {r['method']} ({r['reading']}): joint path {r['joint_path_length']:.1f} rad "
                       f"long (PGV {pgv[0]['joint_path_length']:.1f}), largest |q'_i| {r['max_qp']:.0f} rad per "
                       f"unit s: the profile is held down by the velocity MVC, t_f = {r['tf']:.3f} s")
    return out


def _acc_fastest(group) -> Optional[bool]:
    acc = [r["tf"] for r in group if r["method"] == "ACC"]
    others = [r["tf"] for r in group if r["method"] != "ACC" and r["tf"] is not None]
    if not acc or acc[0] is None or not others:
        return None
    return bool(acc[0] < min(others))


GAMMA_READINGS = ("matrix", "elementwise")

_SPATIAL_NOTES = [
    "Our UR10/LWR dynamics are labkit's URDFs (generated by labkit/model/urdfgen.py from its tables; "
    "README section \"Robots\"), not the thesis' identified models "
    "(Gaz et al. 2018/2014, not fully public), and the thesis prints the paths' lengths/radii but not "
    "their directions or centres: labkit's choices are in each task's description (labkit plan "
    "--task list). Times cannot match; compare orderings.",
    "PGV δ as written in (2.12) (per unit s); WPV/ACC with Q_γ as written (matrix power) and as Q.^γ "
    "(elementwise, labkit's sign(Q)|Q|^γ); the elementwise weight is refused where it is not positive "
    "definite (then tf is None and the note says so). ACC Kp = 400 I, Kd = 40 I (unstated in the thesis).",
]


def _q0_table(robot: str, full: bool, x0=None) -> tuple[list, list]:
    """Table 2.4 / 2.6: ACC with the line task's parameters from each printed q0, plus ‖f(q0) − x0‖."""
    from labkit.model.robot import load

    st = _spatial_settings(full, robot, "line")
    rob = load(robot)
    rows, notes = [], []
    for name, q0, thesis in Q0_ROWS[robot]:
        q = np.array(q0, float)
        row = _plan_row(robot, "line", "acc", st, thesis_tf=thesis, label=f"ACC q0({name})", q0=q)
        row["q0"] = list(q0)
        ref = np.asarray(x0 if x0 is not None else _line_start(robot), float)
        row["f_q0_to_x0_mm"] = 1000.0 * float(np.linalg.norm(rob.fk(q) - ref))
        rows.append(row)
    return rows, notes


def _line_start(robot: str):
    from labkit.ch2 import tasks as plan_tasks

    return plan_tasks.get(robot, "line").spec["p0"]


def _tables_result(name: str, rows, orders, notes) -> dict:
    return {"scenario": name, "rows": rows, "orderings": orders,
            "columns": ["task", "method", "reading", "tf", "thesis_tf", "diff_%", "joint_path_length",
                        "max_qp", "note"],
            "notes": notes}


@scenario("table-2.5", "Table 2.5: UR10 line and circle, PGV / WPV / ACC + TOPP with the thesis' parameters")
def table_2_5(full: bool = True, out: Optional[Path] = None) -> dict:
    rows, orders = _method_table("ur10", ("line", "circle"), full)
    notes = list(_SPATIAL_NOTES) + [
        "Thesis: ACC is fastest on both tasks (23.9 % / 35.8 % below WPV / PGV on the line; 40 % / "
        "33.7 % on the circle).",
        "orderings: " + "; ".join(f"{o['task']} ({o['reading']}): ours {o['ours']}, thesis {o['thesis']}"
                                  for o in orders),
    ]
    notes += long_path_notes(rows)
    if not full:
        notes.append(quick_note("ur10", ("line", "circle")))
    return _tables_result("table-2.5", rows, orders, notes)


@scenario("table-2.7", "Table 2.7: LWR line and ellipse, PGV / WPV / ACC + TOPP, and ACC at 95 % limits")
def table_2_7(full: bool = True, out: Optional[Path] = None) -> dict:
    from labkit.ch2 import tasks as plan_tasks

    rows, orders = _method_table("lwr4", ("line", "ellipse"), full)
    for task in ("line", "ellipse"):
        st = _spatial_settings(full, "lwr4", task)
        for mode in GAMMA_READINGS:
            rows.append(_plan_row("lwr4", task, "acc", st, gamma_mode=mode, thesis_tf=THESIS_95[task],
                                  label="ACC 95 %", tau_scale=0.95, qd_scale=0.95))
    for task in ("line", "ellipse"):
        full_rows = [r for r in rows if r["task"] == task and r["method"] == "ACC"]
        r95 = [r for r in rows if r["task"] == task and r["method"] == "ACC 95 %"]
        for a, b in zip(full_rows, r95):
            b["vs_100"] = None if (a["tf"] is None or b["tf"] is None) else b["tf"] / a["tf"]
    notes = list(_SPATIAL_NOTES) + [
        "Thesis: ACC fastest (line: 22.6 % / 31.7 % below WPV / PGV; ellipse: 14.6 % below both); "
        "the experiments re-ran ACC at 95 % of τ_max and q̇_max: 0.496 s (line), 1.081 s (ellipse), "
        "i.e. ×1.046 and ×1.055 of Table 2.7 (√(1/0.95) = 1.026 if only torque bounds were active, "
        "1/0.95 = 1.053 if only velocity bounds were).",
        "orderings: " + "; ".join(f"{o['task']} ({o['reading']}): ours {o['ours']}, thesis {o['thesis']}"
                                  for o in orders),
        f"LWR ellipse: q0 = {list(plan_tasks.get('lwr4', 'ellipse').q0)} is "
        f"{_dist_mm('lwr4', plan_tasks.get('lwr4', 'ellipse').q0, (0.2, 0.6, 0.2)):.1f} mm from the "
        "printed x0 = (0.2, 0.6, 0.2) m (the path starts at x0; ACC's PD removes the offset).",
    ]
    notes += long_path_notes([r for r in rows if r["method"] != "ACC 95 %"])
    if not full:
        notes.append(quick_note("lwr4", ("line", "ellipse")))
    return _tables_result("table-2.7", rows, orders, notes)


def _dist_mm(robot, q, x) -> float:
    from labkit.model.robot import load

    r = load(robot)
    return 1000.0 * float(np.linalg.norm(r.fk(np.asarray(q, float)) - np.asarray(x, float)))


@scenario("table-2.4", "Table 2.4: UR10 line, ACC from the three printed initial configurations")
def table_2_4(full: bool = True, out: Optional[Path] = None) -> dict:
    rows, notes = _q0_table("ur10", full)
    notes = [
        "The thesis gives no x(0) for the UR10 line; labkit's line starts at f(q0(a)). q0(b) and q0(c) "
        "(printed to 2 decimals, 'all associated to the desired initial position x(0)') are "
        + ", ".join(f"{r['f_q0_to_x0_mm']:.1f} mm" for r in rows[1:])
        + " from it: kept as printed; ACC's PD term (2.28) pulls the task point onto the path.",
        "Thesis: q0(a), found with (2.29), is 8-9 % faster than (b) and (c).",
        f"ours: {ordering(rows)}; thesis: {ordering(rows, 'thesis_tf')}",
    ] + _SPATIAL_NOTES[:1]
    if not full:
        notes.append(quick_note("ur10", ("line",)))
    return {"scenario": "table-2.4", "rows": rows,
            "columns": ["method", "q0", "f_q0_to_x0_mm", "tf", "thesis_tf", "diff_%", "note"],
            "notes": notes}


@scenario("table-2.6", "Table 2.6: LWR line, ACC from the three printed initial configurations")
def table_2_6(full: bool = True, out: Optional[Path] = None) -> dict:
    rows, _ = _q0_table("lwr4", full, x0=LWR_X0)
    notes = [
        f"x0 = {LWR_X0} m is printed; f(q0) of the rows (q0 printed to 2 decimals) is "
        + ", ".join(f"{r['f_q0_to_x0_mm']:.1f} mm" for r in rows)
        + " from it (consistent with rounding: 0.005 rad on a 0.8 m lever is 4 mm); kept as printed, "
          "ACC's PD term (2.28) removes the offset.",
        "Thesis: q0(a), found with (2.29), is 8.5-10.5 % faster than (b) and (c).",
        f"ours: {ordering(rows)}; thesis: {ordering(rows, 'thesis_tf')}",
    ] + _SPATIAL_NOTES[:1]
    if not full:
        notes.append(quick_note("lwr4", ("line",)))
    return {"scenario": "table-2.6", "rows": rows,
            "columns": ["method", "q0", "f_q0_to_x0_mm", "tf", "thesis_tf", "diff_%", "note"],
            "notes": notes}
