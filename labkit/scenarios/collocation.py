"""Scenarios on the direct-collocation reference (see labkit.scenarios).

``table-2.3``, Sec. 2.4's second comparison (procedure of Fig. 2.3): for each task of Table 2.2 the
minimum-time PTP motion (2.31) with (2.34) by collocation, TOPP on its joint path ("exactly equal"),
and ACC, WPV, PGV with Table 2.3's parameters along its Cartesian curve (a spline through f(q*(t_k))),
from the same q0 under ±20 Nm, ±10 rad/s; a last row is a (2.35) example like the thesis' 0.4544 s one."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from labkit import methods, outputs, thesis
from labkit.ch2.methods import thesis_delta
from labkit.ch2.plan import plan
from labkit.errors import LabkitError, Message
from labkit.model.robot import load
from labkit.scenarios import scenario, steps, tuned_variant

def _methods() -> list:
    """The Ch. 2 methods in the column order of Table 2.3 (ACC, WPV, PGV), then any other."""
    order = list(thesis.TABLE_2_3["tasks"]["Task 1"]["params"])
    ms = methods.of_chapter(2)
    return sorted(ms, key=lambda m: (order.index(m.name) if m.name in order else len(order), m.order))


def _two_step(robot, path, q0, method, params, cfg):
    """The two-step plan of one method on the collocation path, or why it has none: (PlanResult | None, message)."""
    try:
        return plan(robot, task=None, path=path, q0=q0, method=method, velocity_limits=True,
                    ds=cfg["ds"], grid=cfg["grid"], **params), None
    except LabkitError as e:
        return None, e.as_message(f"{type(e).__name__}: ")


def sigma_min_along(robot, qs, every: int = 1) -> float:
    """Smallest singular value of J(q) over ``qs`` [m/rad]: how close a joint path comes to a singularity (0)."""
    qs = np.asarray(qs, float)[::max(1, int(every))]
    return float(min(np.linalg.svd(robot.J(q), compute_uv=False).min() for q in qs))


def time_share(res_topp, s0: float) -> float:
    """Share of t_f the TOPP profile spends on s ≥ s0."""
    from labkit.ch2.topp import segment_times

    dt = segment_times(res_topp.grid, res_topp.sd)
    return float(dt[res_topp.grid[:-1] >= s0].sum() / dt.sum())


def path_quality(path, n: int = 2001) -> dict:
    """The spline's parametrization: max/min ‖x'(s)‖ (1: uniform) and the largest curvature |x' × x''|/‖x'‖³, its s."""
    s = np.linspace(0.0, 1.0, n)
    xp, xpp = path.xp(s), path.xpp(s)
    sp = np.linalg.norm(xp, axis=1)
    if xp.shape[1] == 2:
        cross = np.abs(xp[:, 0] * xpp[:, 1] - xp[:, 1] * xpp[:, 0])
    else:
        cross = np.linalg.norm(np.cross(xp, xpp), axis=1)
    kappa = cross / sp ** 3
    k = int(np.argmax(kappa))
    return {"speed_ratio": float(sp.max() / sp.min()), "max_curvature": float(kappa[k]),
            "s_max_curvature": float(s[k])}


def _row(robot, name, q0, cfg, thesis_tf, params, xf=None, qf=None, notes=None):
    from labkit.ch2 import collocation as C

    notes = notes if notes is not None else []
    res = C.min_time_ptp(robot, q0, xf=xf, qf=qf, N=cfg["N"], scheme=cfg["scheme"])
    gap = C.topp_gap(robot, res, grid=cfg["grid"])
    row = {"task": name, "colloc": res.tf, "thesis_colloc": thesis_tf["collocation"],
           "topp_on_path": gap["tf_topp"],
           "q_final": np.round(res.q[-1], 4).tolist(),
           "sv_colloc": sigma_min_along(robot, res.q)}
    path = C.cartesian_path_of(robot, res)
    row["path"] = path_quality(path)
    late = {}
    for m in _methods():
        r, err = _two_step(robot, path, q0, m.name, params.get(m.name, {}), cfg)
        row[m.name] = None if r is None else r.tf
        row[f"thesis_{m.name}"] = thesis_tf.get(m.name)
        if r is not None:
            row[f"sv_{m.name}"] = sigma_min_along(robot, r.jpath.q, every=10)
            late[m.name] = time_share(r.topp, 0.7)
        if err:
            notes.append(Message((f"{name} {m.label}: ", err)))
    row["late_share"] = late

    def variant(key: str, m, p: dict, what: str) -> None:  # another reading of the method's parameters
        r, err = _two_step(robot, path, q0, m.name, p, cfg)
        row[key] = None if r is None else r.tf
        if err:
            notes.append(Message((f"{name} {m.label} {what}: ", Message(err.parts, limit=240))))

    # the other reading of Q_γ (2.17), Q.^γ (labkit: sign(Q)|Q|^γ); γ = 0 is refused (all-ones matrix)
    for m in (m for m in _methods() if m.traits.get("q_gamma")):
        pm = dict(params.get(m.name, {}))
        if pm.get("gamma", 1.0) == 0.0:
            row[f"{m.name}_el"] = None
            notes.append(f"{name} {m.label} elementwise: not defined for γ = 0 (Q.^0 is the all-ones "
                         f"matrix, singular; solutions.ex03_wpv.q_gamma refuses it)")
            continue
        variant(f"{m.name}_el", m, {**pm, "gamma_mode": "elementwise"}, f"elementwise (γ = {pm.get('gamma', 1.0):g})")
    # a parameter the thesis prints per sample of Δs elsewhere (PGV's δ in Table 2.1): that reading too
    for m in _methods():
        for k in m.traits.get("per_step", ()):
            d = params.get(m.name, {}).get(k, 0.0)
            if d == 0.0:
                continue
            # per sample of the thesis' Δs = 0.001, whatever Δs this run integrates with
            variant(f"{m.name}_per_step", m, {**params[m.name], k: thesis_delta(d)}, f"({k} = {d:g} per Δs step)")
    return row, res


@scenario("table-2.3", "Sec. 2.4 second collection: direct collocation (2.31) vs ACC/WPV/PGV on its "
                       "Cartesian path (Tables 2.2, 2.3) and a (2.35) example")
def table_2_3(full: bool = True, out: Optional[Path] = None) -> dict:
    from labkit.study.compare import SETTINGS

    robot = load("planar3r")
    cfg = dict(SETTINGS["full" if full else "quick"])
    notes: list[str] = []
    rows = []
    results = {}
    tasks = thesis.TABLE_2_3["tasks"]
    for name, tk in steps(tasks.items(), "tasks"):
        row, res = _row(robot, name, np.array(tk["q0"]), cfg, tk["tf"], tk["params"],
                        xf=np.array(tk["xf"]), notes=notes)
        rows.append(row)
        results[name] = res

    # (2.35): the thesis prints neither q0 ("chosen randomly") nor q_f of its 0.4544 s example
    from labkit.ch2 import collocation as C

    q0 = np.array(tasks["Task 3"]["q0"])
    qf = C.ik_closest(robot, q0, np.array(tasks["Task 3"]["xf"]))
    row, res = _row(robot, "(2.35) q_f given", q0, cfg, thesis.FIG_2_12["tf"], tasks["Task 3"]["params"],
                    qf=qf, notes=notes)
    rows.append(row)
    results["2.35"] = res

    gaps = [(r["topp_on_path"] - r["colloc"]) / r["colloc"] for r in rows]
    t3 = rows[2]
    labels = {m.name: m.label for m in _methods()}
    sv = ", ".join(f"{labels[m]} {t3[f'sv_{m}']:.3f}" for m in labels if f"sv_{m}" in t3)
    late = ", ".join(f"{labels[m]} {100 * v:.0f} %" for m, v in t3["late_share"].items())
    pq = [r["path"] for r in rows[:3]]
    notes += [
        "Task 3 investigation: the collocation motion flips the elbow (q2 from 0.785 to "
        f"{t3['q_final'][1]:.2f} rad, through π) and its task point passes "
        "close to the base; the Cartesian spline is well parametrized (‖x'‖ max/min "
        f"{pq[2]['speed_ratio']:.3f}, largest curvature {pq[2]['max_curvature']:.1f} 1/m), starts exactly at "
        "f(q0) (no offset). What differs is "
        f"the joint path: smallest σ(J) along it {sv} against {t3['sv_colloc']:.3f} along the optimum, "
        f"and the two-step profiles spend {late} of t_f on s ≥ 0.7, where they pass closest to a "
        "singular posture: they cross q2 = π where the path is |x| ≈ 0.5 m from the base, so links 1-2 "
        "fold with link 3 nearly in line, while the optimum crosses q2 = π with link 3 bent. "
        "The thesis' 0.53-0.56 s "
        "are not reached with its printed parameters; its q0 and tuning procedure (a grid search per "
        "task) are as printed, so the cause is presumably a different joint path (the thesis' dynamics "
        "give a different optimum (the collocation note below), whose Cartesian curve the methods follow differently near the "
        "fold); we did not tune to close it",
        "Cartesian spline of the optimum: Task 1's curve has a hook at its start (curvature "
        f"{pq[0]['max_curvature']:.0f} 1/m at s = {pq[0]['s_max_curvature']:.3f}: the rest-to-rest "
        "motion first moves the task point across the later direction); resampling the motion at 400 "
        "instants instead of the knots (cartesian_path_of(samples=400)) sharpens it and ACC then loses "
        "the path near its start; WPV/PGV barely change",
        "elementwise reading Q.^γ (acc_el, wpv_el; labkit's sign(Q)|Q|^γ where Q has negative entries, "
        "MATLAB would return complex numbers there): identical to the matrix reading at γ = 1 (Task 2), "
        "not defined at γ = 0 (Task 3 ACC), and for γ < 1 Q.^γ is not positive definite along these "
        "paths (Task 1 WPV γ = 0.5, Task 3 WPV γ = 0.1) or ACC loses the path (Task 1, γ = 0.655): "
        "with Table 2.3's parameters that reading gives numbers only where it equals the matrix one",
        "PGV δ conventions: as written in (2.12) (pgv) and per Δs sample (pgv_per_step, δ/Δs, the reading "
        "that reproduces Table 2.1); Task 1 has δ = 0, where both agree; on Tasks 2-3 the per-sample "
        "reading is much slower or loses the path, so Table 2.3's δ reads as written",
    ]
    ratios = [r["colloc"] / r["thesis_colloc"] for r in rows[:3]]
    notes += [
        f"direct collocation: {cfg['scheme']}, N = {cfg['N']} intervals, IPOPT (CasADi); bounds "
        f"±20 Nm, ±10 rad/s, q̇(0) = q̇(t_f) = 0; initial guess: straight joint line to the IK "
        f"solution of x_f nearest q0 (guesses aimed at other IK branches gave no shorter t_f)",
        "labkit's collocation times are "
        + ", ".join(f"{100 * (x - 1):+.1f} %" for x in ratios)
        + " from the thesis' on Tasks 1-3: a uniform offset, as a model difference would give (t_f "
          "scales with √(inertia/torque)); nothing was tuned to close it",
        "TOPP on the collocation joint path (not-a-knot spline through the knots, chord-length s, "
        f"grid {cfg['grid']}): " + ", ".join(f"{100 * g:+.2f} %" for g in gaps)
        + " longer than collocation (thesis: 'exactly equal'); collocation enforces the bounds "
          "at its knots only, TOPP along the whole spline; the gap shrinks with N",
        "the two-step methods follow the Cartesian spline through f(q*(t_k)) from the same q0 "
        f"(labkit.ch2.plan, Δs = {cfg['ds']:g}, TOPP grid {cfg['grid']}, velocity bounds on), with "
        "Table 2.3's parameters: D = d·I, PGV δ as written in (2.12); `pgv_per_step` is the other "
        "reading (δ per Δs sample, δ/Δs in (2.12), as labkit.ch2.plan reads Table 2.1)",
        "columns: colloc = direct-collocation t_f [s], topp_on_path = TOPP on its joint path, "
        "acc/wpv/pgv = two-step t_f on its Cartesian path, thesis_* = Table 2.3 (Sec. 2.4 text for "
        "the (2.35) row)",
        "between knots the trapezoidal q̇ interpolant overshoots the velocity bound "
        "(q̈ ringing); min_time_ptp(..., smoothing=1e-4) removes it at a small cost in t_f",
        "(2.35) row: the thesis' 0.4544 s example (Fig. 2.12) prints neither its q0 ('chosen "
        "randomly') nor q_f, so it cannot be reproduced; labkit's example uses Task 3's q0 and "
        "x_f with q_f = the IK solution nearest q0, Task 3's two-step parameters, and shows the "
        "thesis' point: (2.35) fixes the final configuration, (2.34) does not, so its optimum is "
        "longer and a two-step method may beat it",
    ]
    figures = _figures(robot, results, Path(out)) if out is not None else []
    columns = ["task", "colloc", "thesis_colloc", "topp_on_path"]
    for m in _methods():
        columns += [m.name] + ([f"{m.name}_el"] if m.traits.get("q_gamma") else []) + \
            [f"{m.name}_per_step" for _ in m.traits.get("per_step", ())] + [f"thesis_{m.name}"]
    for r in rows:
        if r["task"] == "Task 3":
            r["cause"] = "near a singularity on our optimum's path"
    return {"scenario": "table-2.3", "rows": rows, "columns": columns, "notes": notes,
            "cause": "a setting the thesis does not print: its optimum's path, on which it tuned",
            "figures": [str(f) for f in figures]}


@tuned_variant("table-2.3", 3)
def table_2_3_tuned(full: bool = True, out: Optional[Path] = None, budget: Optional[int] = None) -> dict:
    """Table 2.3 with every method tuned alike on each task's optimal Cartesian path."""
    from labkit.study.tables import budget_of, tuned_compare_table

    return tuned_compare_table(budget_of(full, budget), full)


def _figures(robot, results, out: Path) -> list:
    """Fig. 2.6-like plot (normalized joint velocities and torques of the optimum) per task."""
    from labkit.figures.ch3 import _save, plt

    outputs.folder(out)
    files = []
    for name, res in results.items():
        t = np.linspace(0, res.tf, 20 * res.N + 1)
        _, qd, tau = res.sample(t)
        fig, ax = plt.subplots(2, 1, figsize=(6, 5), sharex=True)
        for i in range(robot.dof):
            ax[0].plot(t, qd[:, i] / res.qd_bound[i], label=f"joint {i + 1}")
            ax[1].plot(t, tau[:, i] / res.tau_bound[i])
        ax[0].set_ylabel("q̇ / q̇_max")
        ax[1].set_ylabel("τ / τ_max")
        ax[1].set_xlabel("t [s]")
        ax[0].legend(loc="best", fontsize=8)
        ax[0].set_title(f"direct collocation, {name}: t_f = {res.tf:.4f} s")
        files.append(_save(fig, out / f"table-2.3_{name.replace(' ', '').lower()}_collocation.png", "tight"))
    return files
