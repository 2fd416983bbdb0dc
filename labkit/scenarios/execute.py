"""Scenarios of the executed plans (Sec. 2.4 after Table 2.7): Table 2.8 and Figs. 2.16-2.21 on the LWR. The
thesis used the real arm in position control (FRI); labkit the PyBullet plant (:mod:`labkit.ch2.execute`)
under the ``pd`` loop with gravity compensation and ``--mismatch default``; the computed-torque column shows
what a model-based controller removes."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from labkit import methods, thesis
from labkit.ch2 import tasks as plan_tasks
from labkit.ch2.execute import DEFAULT_BANDWIDTH, DEFAULT_DT, SUBSTEPS, execute
from labkit.ch2.limits import ranges_text
from labkit.ch2.plan import plan
from labkit.scenarios import scenario, steps
from labkit.scenarios.ch2 import FIT_CAUSE, _settings  # quick: t_f moves by well under a percent on the LWR line
from labkit.sim.plant import DEFAULT_MISMATCH

#: what the scenarios execute with (see the module docstring)
CONTROLLER = "pd"
MISMATCH = "default"


def _plan(task: str, method: str, tau: float, st: dict):
    return plan("lwr4", task=task, method=method, tau_scale=tau, qd_scale=0.95, **st)


def _execute(pr, controller: str = CONTROLLER, mismatch: str = MISMATCH):
    # played through past a joint's range, as the thesis' experiments are compared; the rows say
    # where a real arm would have stopped (labkit execute stops there by default)
    return execute(pr, controller=controller, mismatch=mismatch, joint_limits="report")


#: where our executed errors come from, and the thesis'
SETTING_NOTE = (f"our errors come from the simulated PyBullet plant with a stated mismatch "
                f"({DEFAULT_MISMATCH.describe()}) under labkit's stand-in for FRI's position mode ({CONTROLLER}: "
                f"joint PD with gravity compensation, "
                f"ω = {DEFAULT_BANDWIDTH[CONTROLLER]:g} rad/s, no inertial feed-forward), not from a real robot; the "
                f"thesis' come from the real LWR (unmodelled friction, joint elasticity, sensor noise, KUKA's own "
                f"position controller)")
#: which plant the executed rows ran on, and the thesis'
PLANT_NOTE = (f"plant: the thesis executed Table 2.8 on the real LWR (FRI, position control); ours is the pybullet "
              f"plant, sampled at {DEFAULT_DT * 1000:g} ms with {SUBSTEPS} semi-implicit Euler sub-steps of "
              f"{DEFAULT_DT / SUBSTEPS * 1000:g} ms under the held torque (a zero-order hold close to --plant zoh); "
              f"the kinematic plant has no dynamics to carry the stated mismatch (payload, friction) and is not used")


def _quick_note(full: bool) -> list:
    return [] if full else ["quick variant: Δs = 0.002, TOPP grid 400; without --quick: Δs = 0.001, grid 1000 as "
                            "in the thesis"]


#: the reconstructed LWR line of Tables 2.6/2.7 (labkit.ch2.fitted), on which Table 2.8's t_f are held out
FIT_ROBOT, FIT_TASK = "lwr4-rotor", "line-fit"


def _fit_rows(st: dict) -> list:
    """Table 2.8's t_f held out on the reconstructed line (calibrated on Table 2.7's line t_f, shown as targets):
    ACC at 95 % q̇_max and each τ %. Planned only: a URDF cannot carry the rotor inertia, so no error column."""
    tk = plan_tasks.get(FIT_ROBOT, FIT_TASK)
    base = {"task": f"{FIT_TASK} on {FIT_ROBOT}", "cause": FIT_CAUSE[FIT_ROBOT]}

    def tf(method, **kw):
        mode = {"gamma_mode": "matrix"} if "gamma" in methods.get(method).param_names() else {}
        return plan(FIT_ROBOT, FIT_TASK, method, **mode, **kw, **st).tf  # Q_γ as written: the fit's reading

    return [{**base, "method": m.upper(), "tf": tf(m), "thesis_tf": tk.thesis_tf[m], "fitted": ["tf"],
             "note": f"calibrated on it in {tk.thesis['table']}"} for m in tk.thesis["fitted"]] + [
        {**base, "method": "ACC", "tau_percent": p, "tf": tf("acc", tau_scale=p / 100.0, qd_scale=0.95),
         "thesis_tf": th, "note": "held out"} for p, th, _ in thesis.TABLE_2_8]


def _row(ex, thesis_tf: Optional[float]) -> dict:
    s = ex.summary()
    return {"method": s["method"].upper(), "task": s["task"], "tau_percent": round(100 * s["tau_scale"]),
            **{k: s[k] for k in ("tf", "mean_error", "peak_error", "final_error", "clipped_fraction")},
            "thesis_tf": thesis_tf}


def _saved(out, *figures) -> list:
    """Each ``(labkit.figures.execute's save function, what, file name, title)`` drawn into ``out`` (None: none)."""
    if out is None:
        return []
    from labkit.figures import execute as F

    return [getattr(F, save)(what, Path(out) / name, title=title) for save, what, name, title in figures]


def _trend(xs, ys) -> float:
    """Spearman's rank correlation of ys against xs (1: ys rises with xs, −1: falls)."""
    from scipy.stats import spearmanr

    return float(spearmanr(xs, ys).statistic)


@scenario("table-2.8", "Table 2.8: LWR line, ACC at 95 % q̇_max and 35-95 % τ_max, planned then executed: "
                       "t_f and mean Cartesian error")
def table_2_8(full: bool = True, out: Optional[Path] = None) -> dict:
    st = _settings(full)
    rows = []
    for tau_pct, thesis_tf, thesis_err in steps(thesis.TABLE_2_8, "τ_max rows"):
        pr = _plan("line", "acc", tau_pct / 100.0, st)
        ex = _execute(pr)
        s, ct = ex.summary(), _execute(pr, controller="computed-torque").summary()
        rows.append({"tau_percent": tau_pct, "tf": pr.tf, "mean_error": s["mean_error"], "thesis_tf": thesis_tf,
                     "thesis_mean_error": thesis_err, "peak_error": s["peak_error"], "mean_error_ct": ct["mean_error"],
                     "clipped_fraction": s["clipped_fraction"],
                     "beside": ["tf"]})  # labkit's own LWR line: the reconstructed line's t_f (held out) counts
    tfs = [r["tf"] for r in rows]
    errs = [r["mean_error"] for r in rows]
    taus = [r["tau_percent"] for r in rows]
    fit = _fit_rows(st)
    held = [r for r in fit if "fitted" not in r]
    mono = all(b <= a + 1e-9 for a, b in zip(tfs, tfs[1:]))
    rho = _trend(taus, errs)
    rho_t = _trend(taus, [r["thesis_mean_error"] for r in rows])
    spread = (max(errs) - min(errs)) / max(np.mean(errs), 1e-300)
    tf_change = (tfs[0] - tfs[-1]) / tfs[0]
    notes = [
        SETTING_NOTE, PLANT_NOTE,
        f"t_f {'does not increase' if mono else 'is NOT monotone'} as τ % rises: {tfs[0]:.3f} s at "
        f"{taus[0]} % to {tfs[-1]:.3f} s at {taus[-1]} % (thesis 0.556 → 0.496 s); our t_f are longer than the "
        f"thesis' because our ACC joint path differs (docs/results.md, Table 2.7: LWR line ACC)",
        f"the trade-off (faster plan, larger error): ours goes from {errs[0] * 1000:.3f} to "
        f"{errs[-1] * 1000:.3f} mm (spread {100 * spread:.2g} % of the mean; rank correlation with τ % "
        f"{rho:+.2f}), the thesis' from 6.8 to 9.5 mm (rank correlation {rho_t:+.2f}): "
        f"{_trade_off_words(rho, spread, tf_change)}",
        "mean_error_ct: the same plan and mismatch under computed torque (model feed-forward, ω = 20 rad/s)",
        f"reconstructed setup '{FIT_TASK}' on {FIT_ROBOT} (Tables 2.6/2.7, labkit.ch2.fitted): its line direction and "
        f"rotor inertia were calibrated on Table 2.7's line t_f, so Table 2.8's t_f column is held out there: "
        f"{held[0]['tf']:.3f} s at {held[0]['tau_percent']} % to {held[-1]['tf']:.3f} s at {held[-1]['tau_percent']} % "
        f"(thesis 0.556 → 0.496 s); planned only (a URDF cannot carry the rotor inertia, so the plant runs "
        f"labkit's lwr4 rows above)",
    ] + _quick_note(full)
    figures = _saved(out, ("save_table_2_8", rows, "table-2.8_lwr4_line_acc_executed.png",
                           "Table 2.8: LWR line, ACC, 95 % q̇_max: t_f and mean Cartesian error against τ_max % "
                           f"(ours: {CONTROLLER}, mismatch {MISMATCH}; thesis: the real LWR)"))
    return {"scenario": "table-2.8", "rows": rows + fit, "cause": CAUSE, "plant": "pybullet",
            "columns": ["tau_percent", "tf", "thesis_tf", "mean_error", "thesis_mean_error", "peak_error",
                        "mean_error_ct", "clipped_fraction"],
            "notes": notes, "figures": [str(f) for f in figures]}


#: why our executed numbers differ: the plan's t_f is our LWR model's (Table 2.7), the plant simulated
CAUSE = "our LWR model and a simulated plant, not the real LWR"


def _trade_off_words(rho: float, spread: float, tf_change: float) -> str:
    if spread < 0.01:
        return (f"no trade-off appears: the errors differ by less than 1 %, because our plan hardly changes "
                f"(t_f by {100 * tf_change:.1f} % from 35 to 95 %: on our LWR model the ACC line is held by the "
                f"velocity bounds, not the torque bounds the rows downrate)")
    if rho > 0.5:
        return "the trade-off appears"
    if rho < -0.5:
        return "the opposite of the thesis' trade-off appears"
    return "no clear trade-off appears"


def _executed_runs(task: str, methods, full: bool):
    st = _settings(full)
    return [_execute(_plan(task, m, 0.95, st)) for m in steps(methods, "methods")]


def range_notes(runs) -> list:
    """One note per run whose executed joints leave their ranges: where a real arm would stop."""
    return [f"{ex.plan.method.upper()} {ex.plan.task}: {ranges_text(v)}: a real LWR stops there (labkit "
            f"execute does; this run plays on to compare with the thesis, its joint figure hatches it)"
            for ex in runs for v in [ex.q_limit_violations()] if v]


def _figure_result(name: str, runs, notes, figures, thesis_tf=None) -> dict:
    notes = list(notes) + range_notes(runs)
    rows = [_row(ex, (thesis_tf or {}).get(ex.plan.method)) for ex in runs]
    return {"scenario": name, "rows": rows, "cause": CAUSE,
            "columns": ["method", "task", "tau_percent", "tf", "thesis_tf", "mean_error", "peak_error",
                        "final_error", "clipped_fraction"],
            "notes": notes, "figures": [str(f) for f in figures]}


def _acc_figures(name: str, task: str, figs: tuple, full: bool, out) -> dict:
    """The executed ACC run of ``task``: the joints figure of Fig. ``figs[0]``, the path figure of Fig. ``figs[1]``."""
    (ex,) = _executed_runs(task, ("acc",), full)
    files = _saved(out,  # each figure named after the thesis' figure it draws
                   ("save_joints", ex, f"fig-{figs[0]}_lwr4_{task}_acc_executed_joints.png",
                    f"Fig. {figs[0]}: LWR {task}, ACC at 95 % limits, executed ({CONTROLLER}, mismatch {MISMATCH}): "
                    "phase plane, joints, normalized velocities and torques"),
                   ("save_path", ex, f"fig-{figs[1]}_lwr4_{task}_acc_executed_path.png",
                    f"Fig. {figs[1]}: LWR {task}, ACC at 95 % limits: planned and executed path, Cartesian error "
                    "components"))
    s = ex.summary()
    notes = [SETTING_NOTE,
             f"peak error at t = {s['peak_error_t']:.3f} s of t_f = {s['tf']:.3f} s; the thesis sees its highest "
             f"errors near the switching points of the bang-bang profile"] + _quick_note(full)
    return _figure_result(name, [ex], notes, files, {"acc": thesis.EXPERIMENT_TF_95[task]})


# Figs. 2.18, 2.19 and 2.21 draw the runs of Figs. 2.16, 2.17 and 2.20: one run each, their names aliases
for _task, _figs in (("line", ("2.16", "2.18")), ("ellipse", ("2.17", "2.19"))):
    scenario(f"fig-{_figs[0]}", f"Figs. {_figs[0]} and {_figs[1]}: LWR {_task}, ACC at 95 % limits, planned and "
             "executed", aliases=(f"fig-{_figs[1]}",))(
        lambda full=True, out=None, _t=_task, _f=_figs: _acc_figures(f"fig-{_f[0]}", _t, _f, full, out))


@scenario("fig-2.20", "Figs. 2.20 and 2.21: LWR line at 95 % limits, PGV and WPV (and ACC) executed: "
                      "Cartesian error components and norms", aliases=("fig-2.21",))
def fig_2_20(full: bool = True, out: Optional[Path] = None) -> dict:
    runs = _executed_runs("line", ("acc", "pgv", "wpv"), full)
    files = _saved(out, ("save_error_components", runs[1:], "fig-2.20_lwr4_line_pgv_wpv_executed_error.png",
                         f"Fig. 2.20: LWR line at 95 % limits, PGV [top] and WPV [bottom] executed ({CONTROLLER}, "
                         f"mismatch {MISMATCH})"),
                   ("save_error_norms", runs, "fig-2.21_lwr4_line_executed_error_norms.png",
                    f"Fig. 2.21: Cartesian error norm, LWR line at 95 % limits, the three two-step solutions "
                    f"({CONTROLLER}, mismatch {MISMATCH})"))
    by = {ex.plan.method: ex.summary() for ex in runs}
    peak = max(by, key=lambda m: by[m]["peak_error"])
    fastest = min(by, key=lambda m: by[m]["tf"])
    notes = [SETTING_NOTE,
             f"largest peak error: {peak.upper()}; fastest plan: {fastest.upper()} (thesis: ACC has both)",
             "final errors: " + ", ".join(f"{m.upper()} {by[m]['final_error'] * 1000:.2f} mm" for m in by)
             + " (thesis: ACC's vanishes at the end, PGV and WPV keep some)"] + _quick_note(full)
    thesis_tf = {"acc": thesis.EXPERIMENT_TF_95["line"]}
    return _figure_result("fig-2.20", runs, notes, files, thesis_tf)

