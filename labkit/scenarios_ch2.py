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

from .errors import LabkitError
from .scenarios import scenario

_THESIS = {"pgv0": 0.6082, "pgv": 0.5535, "wpv": 0.4346, "acc": 0.3840}
_ACC = {"gamma": 0.8, "delta2": 0.1, "delta1_max": 100.0, "damping": 0.5}


def _settings(full: bool) -> dict:
    # quick: half the samples of s and 40 % of the grid; t_f moves by < 1 % (measured)
    return {"ds": 0.001, "grid": 1000} if full else {"ds": 0.002, "grid": 400}


def _run(method: str, **kw):
    from .plan import plan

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
    from .plan import DEFAULT_KD, DEFAULT_KP, thesis_delta, write_figures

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
    from . import plots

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
