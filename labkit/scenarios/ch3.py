"""Scenarios of Ch. 3 (see labkit.scenarios): the 3R short and long lines (Figs. 3.1-3.4), the UR10 half
circle (Fig. 3.6, Table 3.1), the LWR line and circle (Fig. 3.10, Tables 3.2-3.3). The 3R figures judge
the thesis' claims on every plant. The tables run on labkit's own setup (a variant) and on the one
:mod:`labkit.ch3.reconstruct` fits (one unknown fitted to MBPD's mean ‖τ‖, the rest held out), on the
kinematic plant (V-REP's static mode, counted), the semi-implicit step and the accurate hold, saying which
the thesis comes closest to. Our models are not the thesis' (Gaz et al. 2014/2018 are not public): the
cause left for what differs."""
from __future__ import annotations

import math
from pathlib import Path

from labkit import thesis
from labkit.ch3 import reconstruct as R
from labkit.ch3 import tasks as TT
from labkit.ch3.loop import OSC_WARN_ABS, OSC_WARN_REL, simulate
from labkit.ch3.methods import method as get_method
from labkit.ch3.methods import names
from labkit.ch3.metrics import summary
from labkit.ch3.research import NO_PEAK, claims_3r
from labkit.model.robot import load
from labkit.report import compare
from labkit.scenarios import scenario, steps
from labkit.scenarios.ch2 import SPATIAL_CAUSE

COLUMNS = ["method", "mean_tau_norm", "peak_tau_norm", "peak_ratio_2nd_1st_half", "final_qd_norm",
           "max_task_error", "oscillation", "tau_limit_ratio", "status"]
#: the columns of a preview sweep's rows (Figs. 3.4, 3.6, 3.10)
SWEEP_COLUMNS = ["T", "method"] + COLUMNS[1:] + ["good"]
MODEL_NOTE = ("our dynamic models differ from the thesis' (UR10: UR's published masses/COMs with "
              "URSim inertias instead of Gaz et al. 2018; LWR: the Gaz 2016 per-link set made physically "
              "valid instead of Gaz et al. 2014; the numbers and their sources are in labkit/model/urdfgen.py "
              "and docs/robots.md; start configurations and path placements are labkit's "
              "choices, labkit/ch3/tasks.py): compare orderings and oscillation, not the digits.")


def _label(name: str) -> str:
    return get_method(name).label


def _runs(robot, task, methods=None, plant="model", **kw):
    """One run per method (default: every Ch. 3 method), keyed by method name."""
    return {m: simulate(robot, task, m, plant=plant, **kw) for m in (methods or names())}


def _rows(runs: dict, thesis: dict | None = None) -> list[dict]:
    rows = []
    for m, run in runs.items():
        s = summary(run)
        row = {**{k: s[k] for k in COLUMNS}, "completed": s["completed"], "method": _label(m),
               "preview": run.params["preview"]}
        row.update({f"thesis_{key}": vals[m] for key, vals in (thesis or {}).items()
                    if isinstance(vals, dict) and m in vals})
        rows.append(row)
    return rows


def _warning_notes(runs: dict) -> list[str]:
    """One note per warning of a completed run (task error, torque limits; control.run_warnings)."""
    return [f"warning ({_label(m)}): {w}" for m, run in runs.items() for w in run.warnings]


def _limits_note(task: str, runs: dict) -> str:
    """A sentence on joints the runs take past their limits ('' if none): how far (0.01 rad), the limit, by whom."""
    joints: dict[int, dict] = {}
    for m, run in runs.items():
        for v in run.q_limit_violations:
            joints.setdefault(v["joint"], {})[m] = v
    if not joints:
        return ""
    parts = []
    for j, by in sorted(joints.items()):
        worst = [v["worst"] for v in by.values()]
        lim = max(abs(b) for b in next(iter(by.values()))["range"])
        spread = len({f"{w:.2f}" for w in worst}) > 1
        reach = f"{min(worst):.1f}-{max(worst):.1f}" if spread else f"{worst[0]:.2f}"
        missing = [_label(m) for m in runs if m not in by]
        who = ("" if not missing else f"except under {', '.join(missing)}, " if len(missing) < len(by)
               else f"under {', '.join(_label(m) for m in by)}, ")
        sep = (" and" if parts else "") + ("," if who else "")
        parts.append(f"{sep} {who}joint {j} to {reach} rad (limit {lim:.2f})")
    return (f" The {task} takes" + "".join(parts) + ": reported as a warning (q_limit_violations); "
            "the plants do not enforce position limits.")


def _figs(robot, task, runs: dict, out: Path | None, tag: str) -> list[str]:
    if out is None:
        return []
    from labkit.figures import ch3 as P

    rob = load(robot)
    title = f"{rob.name}, {task}"
    rs = list(runs.values())
    return [str(P.save_norms(rs, out / f"{tag}_norms.png", title=f"‖q̇‖ and ‖τ‖ — {title}")),
            str(P.save_strobe(rob, rs, out / f"{tag}_strobe.png", title=f"Stroboscopic view — {title}")),
            str(P.save_joints(rs, out / f"{tag}_joints.png", title=f"Joint positions — {title}"))]


# -- 3R arm: Figs. 3.1-3.3 -----------------------------------------------------------------------
def _thesis_3r_text() -> str:
    """What Sec. 3.5 says of the 3R runs, in one note built from :data:`labkit.thesis.CH3_3R_CLAIMS`."""
    c = thesis.CH3_3R_CLAIMS
    rest = " and ".join(_label(m) for m in c["end_at_rest"])
    mant, exp = f"{thesis.CH3_3R['task_error']:.0e}".split("e")  # '1e-4' as the thesis writes it, not '1e-04'
    return (f"thesis (Sec. 3.5): all four alike on the short path, ending at rest; on the long path "
            f"{_label(c['late_peak'])}'s ‖q̇‖ grows and ‖τ‖ peaks near the end, {_label(c['lowest_mean_tau'])} "
            f"has the lowest torques, {rest} end at rest; task error ~{mant}e{int(exp)} m.")


def _three_r(which: str, full: bool, out, tag: str, figure: str) -> dict:
    plant = "pybullet" if full else "model"
    tk = TT.get("planar3r-hs", which)
    runs = _runs("planar3r-hs", which, plant=plant)
    rows = _rows(runs)
    def summaries(task, pl):
        return {m: summary(r) for m, r in _runs("planar3r-hs", task, plant=pl).items()}

    by = dict(zip(runs, rows))
    oth = summaries("short" if which == "long" else "long", plant)
    long_s, short_s = (by, oth) if which == "long" else (oth, by)
    claims = claims_3r(long_s, short_s)
    late = thesis.CH3_3R_CLAIMS["late_peak"]  # MTN: whose late peak the plants change most
    by_plant, peaks = {plant: claims}, {plant: long_s[late]["peak_tau_norm"]}
    for pl in ("zoh", "kinematic"):  # the thesis' MATLAB integrator is not printed: every plant's verdict
        lo = summaries("long", pl)
        by_plant[pl], peaks[pl] = claims_3r(lo, summaries("short", pl)), lo[late]["peak_tau_norm"]
    held = {pl: sum(bool(v) for v in c.values() if isinstance(v, bool)) for pl, c in by_plant.items()}
    n_claims = sum(isinstance(v, bool) for v in claims.values())
    best = max(held.values())
    closest = [pl for pl in held if held[pl] == best]
    closest = closest[0] if len(closest) == 1 else "the claims do not tell " + " and ".join(closest) + " apart"
    err = max(r["max_task_error"] for r in rows)
    c, th = tk.controller, thesis.CH3_3R
    notes = [
        f"{figure}, planar3r-hs {which} path ({tk.length:.4f} m, bang-bang a_max = √2, "
        f"T_s = {c['ts'] * 1000:g} ms, Kp = {c['kp']:g}, Kd = {c['kd']:g}, D = {th['damping']:g} I, "
        f"T = {th['preview']:g} s), {plant} plant.",
        _thesis_3r_text(),
        "claims on our runs: " + ", ".join(f"{k} = {v}" for k, v in claims.items()),
        f"our worst task error: {err:.1e} m; lowest mean ‖τ‖: "
        f"{min(rows, key=lambda r: r['mean_tau_norm'])['method']}.",
        tk.note,
        "plants (the thesis: MATLAB, fixed step T_s = 1 ms, integrator not printed): the thesis' claims hold "
        + ", ".join(f"{held[pl]}/{n_claims} on {pl}" for pl in by_plant)
        + f"; closest: {closest}" + (" (pybullet equals model to round-off)" if plant == "pybullet" else "")
        + f"; {_label(late)}'s late peak ‖τ‖ on the long line: " + ", ".join(f"{pl} {v:.0f} Nm" for pl, v in peaks.items())
        + " (the one-step Euler plants vs the accurate hold: what the plant changes).",
    ] + _warning_notes(runs)
    return {"scenario": tag, "rows": rows, "columns": COLUMNS, "notes": notes, "claims": claims,
            "claims_by_plant": by_plant, "closest_plant": closest,
            "figures": _figs("planar3r-hs", which, runs, out, tag)}


for _tag, _which, _title in (
        ("fig-3.2", "short", "3R arm, short line: ‖q̇‖ and ‖τ‖ of MTN, MTND, MBP, MBPD (Figs. 3.1-3.2)"),
        ("fig-3.3", "long", "3R arm, long line: MTN's late torque peak vs MBP, MTND, MBPD (Figs. 3.1, 3.3)")):
    scenario(_tag, _title)(lambda full=True, out=None, _w=_which, _t=_tag: _three_r(_w, full, out, _t, "Fig. " + _t[4:]))


# -- preview sweeps: Figs. 3.4, 3.6, 3.10 --------------------------------------------------------
def _sweep(robot, task, method, previews, good, out, tag, title, plant="model", **kw):
    """``method`` at every T of ``previews`` beside its record's ``zero_preview`` (MTN for MBP), rows with ``good``."""
    rec = get_method(method)
    base = get_method(rec.traits["zero_preview"])
    ref = simulate(robot, task, base.name, plant=plant, **kw)
    runs = [simulate(robot, task, rec.name, preview=T, plant=plant, **kw) for T in steps(previews, "preview windows")]
    sm = summary(ref)
    rows = [{"T": float(T), "method": lab, **{k: s[k] for k in COLUMNS[1:]}, "good": good(s, sm)}
            for T, lab, s in [(0.0, base.label, sm)] + [(T, rec.label, summary(r)) for T, r in zip(previews, runs)]]
    figs = []
    if out is not None:
        from labkit.figures import ch3 as P

        figs.append(str(P.save_preview_sweep([ref] + runs, out / f"{tag}_sweep.png", title=title)))
    return rows, figs, ref, runs


def _interval(rows) -> str:
    """The first contiguous run of good previews (T > 0) and where it ends."""
    Ts = [r["T"] for r in rows if r["T"] > 0]
    ok = [r["good"] for r in rows if r["T"] > 0]
    if not any(ok):
        return "no preview in the sweep was good"
    i = ok.index(True)
    j = ok.index(False, i) - 1 if False in ok[i:] else len(ok) - 1
    tail = f"; bad again from T = {Ts[j + 1]:g} s" if j + 1 < len(ok) else "; good up to the largest T tried"
    head = f"bad below (T = {Ts[i - 1]:g} s is bad)" if i > 0 else "good from the smallest T tried"
    return f"good interval T ∈ [{Ts[i]:g}, {Ts[j]:g}] s ({head}{tail})"


def _samples(T: float, ts: float) -> str:
    """'60 T_s' for a preview of 0.6 s at T_s = 10 ms ('T_s' for one sample)."""
    k = f"{T / ts:.3g}"
    return "T_s" if k == "1" else f"{k} T_s"


@scenario("fig-3.4", "3R arm, long line: MBP with preview windows T from T_s to 1.2 s (Fig. 3.4)")
def fig_3_4(full: bool = True, out: Path | None = None) -> dict:
    F = thesis.FIG_3_4
    previews = ([0.001, 0.01, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.0, 1.2, 1.5, 2.0] if full
                else [0.001, 0.1, 0.5, 1.2])

    def good(s, mtn):
        # no late torque peak (Fig. 3.3's symptom) and the run completes
        return s["completed"] and s["peak_ratio_2nd_1st_half"] < NO_PEAK

    rows, figs, mtn, runs = _sweep("planar3r-hs", "long", F["method"], previews, good, out, "fig-3.4",
                                   "MBP preview sweep, 3R long line (cf. Fig. 3.4)")
    like = {"mtn_peak_ratio": rows[0]["peak_ratio_2nd_1st_half"],
            "mbp_ts_peak_ratio": rows[1]["peak_ratio_2nd_1st_half"]}
    lo, hi = F["good"]
    notes = [f"thesis: T = T_s behaves like MTN; T ∈ [{lo:g}, {hi:g}] s good; T = {F['bad_again']:g} s bad "
             "again (torque too large).",
             f"ours ('good' = completes with peak ‖τ‖ of the 2nd half < 2× the 1st half's): {_interval(rows)}.",
             f"T = {previews[0]:g} s: late-peak ratio {like['mbp_ts_peak_ratio']:.3g} (MTN: "
             f"{like['mtn_peak_ratio']:.3g}), i.e. the MTN behaviour.",
             "model plant" if not full else "model plant (Pinocchio; equals the PyBullet plant to round-off)"]
    return {"scenario": "fig-3.4", "rows": rows, "columns": SWEEP_COLUMNS,
            "notes": notes, "interval": _interval(rows), "like_mtn": like, "figures": figs}


def _oscillation_halved(s, ref):
    """'good' of Figs. 3.6, 3.10: completes with under half the T = 0 run's oscillation (MTN's "rapid oscillatory")."""
    return s["completed"] and s["oscillation"] < 0.5 * ref["oscillation"]


def _oscillation_sweep(tag: str, F: dict, robot: str, task: str, ts: float, mult, out, title: str,
                       thesis_note: str) -> dict:
    """Figs. 3.6 and 3.10: MBP at previews of ``mult`` samples, judged by :func:`_oscillation_halved`."""
    rows, figs, _, _ = _sweep(robot, task, F["method"], [k * ts for k in mult], _oscillation_halved, out, tag, title)
    notes = [thesis_note, f"ours ('good' = oscillation below half of MTN's): {_interval(rows)}.", MODEL_NOTE]
    return {"scenario": tag, "rows": rows, "columns": SWEEP_COLUMNS, "notes": notes, "interval": _interval(rows),
            "figures": figs}


@scenario("fig-3.6", "UR10 half circle: MBP with preview windows T (Fig. 3.6)")
def fig_3_6(full: bool = True, out: Path | None = None) -> dict:
    F, ts = thesis.FIG_3_6, thesis.CH3_UR10["ts"]
    return _oscillation_sweep("fig-3.6", F, "ur10", "half-circle", ts, [1, 5, 10, 20, 30, 40, 50, 60, 80] if full
                              else [1, 20, 50], out, "MBP preview sweep, UR10 half circle (cf. Fig. 3.6)",
                              "thesis: ‖q̇‖ smoother for increasing T until T = "
                              f"{_samples(F['unstable_from'], ts)}, where high-frequency oscillations appear along "
                              "the whole path.")


@scenario("fig-3.10", "LWR line: MBP with preview windows T (Fig. 3.10)")
def fig_3_10(full: bool = True, out: Path | None = None) -> dict:
    F, ts = thesis.FIG_3_10, thesis.CH3_LWR["ts"]
    lo, hi = F["good"]
    return _oscillation_sweep("fig-3.10", F, "lwr4", "line", ts, [1, 2, 5, 10, 15, 20, 30] if full else [1, 10, 30],
                              out, "MBP preview sweep, LWR line (cf. Fig. 3.10)",
                              f"thesis: large oscillations for T = 0 (MTN); fine for {_samples(lo, ts)} ≤ T ≤ "
                              f"{_samples(hi, ts)}; unacceptable for T ≥ {_samples(F['bad_from'], ts)}.")


# -- tables 3.1-3.3 ------------------------------------------------------------------------------
def _order(vals: dict, tie: float) -> str:
    """'A > B = C': keys by value, highest first, '=' where two differ by at most ``tie``."""
    ks = sorted(vals, key=lambda k: -vals[k])
    out = ks[0]
    for a, b in zip(ks, ks[1:]):
        out += (" = " if vals[a] - vals[b] <= tie else " > ") + b
    return out


def text_claims(tag: str) -> dict:
    """The text's statements (:data:`labkit.thesis.CH3_TABLE_STATEMENTS`), held out: name -> (words, test)."""
    out = {}
    for words, kind, arg, key in thesis.CH3_TABLE_STATEMENTS[tag]:
        what = "mean ‖τ‖" if key == "mean_tau_norm" else key
        if kind == "highest":
            out[f"{_label(arg)} has the largest {what}"] = (
                words, lambda s, m=arg, k=key: max(s, key=lambda x: s[x][k]) == m)
        else:
            out[f"the four {what} within {arg:g} Nm"] = (
                words, lambda s, lim=arg, k=key: max(v[k] for v in s.values()) - min(v[k] for v in s.values()) <= lim)
    return out


#: the plants every reconstructed setup is also run on (``pybullet`` equals ``model`` to round-off)
FIT_PLANTS = ("kinematic", "model", "zoh")


def _held_out(rows) -> dict:
    """The held-out pairs of ``rows``: how many within 5 %, of how many, and the mean |gap|."""
    ps = [p for p in compare.pairs({"rows": rows}) if p["role"] == compare.HELD_OUT]
    within = sum(p["within"] for p in ps)
    gaps = [abs(p["ratio"] - 1.0) for p in ps if p["ratio"] is not None]
    return {"within": within, "of": len(ps), "failed": sum(p["ratio"] is None for p in ps),
            "mean_gap_%": 100 * sum(gaps) / len(gaps) if gaps else None}


#: why a reconstructed row's numbers may still differ: the model (the placement is now fitted) ...
FIT_MODEL_CAUSE = {"ur10": "our UR10 model, not Gaz et al. 2018", "lwr4": "our LWR model, not Gaz et al. 2014"}


def _fit_cause(robot: str, plant: str, s: dict) -> str:
    """... or, for a run that oscillates or diverges, its null-space motion on this plant (one wording
    for every method, so that the report counts the cause once)."""
    if not s["completed"] or (s["oscillation"] > OSC_WARN_REL * s["max_qd_norm"] and s["oscillation"] > OSC_WARN_ABS):
        return (f"null-space oscillation on the {plant} plant with {FIT_MODEL_CAUSE[robot]} "
                f"(the semi-implicit step, --plant model, damps it)")
    return FIT_MODEL_CAUSE[robot]


def _reconstructed(tag: str, full: bool) -> dict:
    """The experiment on its reconstructed setup (:mod:`labkit.ch3.reconstruct`): the fit, the rows on the thesis'
    plant (the target ``fitted``), the held-out numbers and claims on each of :data:`FIT_PLANTS`, the closest."""
    fit = R.FITS[tag]
    res = R.search(fit, quick=not full)
    tk = fit.task_at(res["value"])
    claims = text_claims(tag)
    by_plant, rows_of, claims_of = {}, {}, {}
    for plant in FIT_PLANTS:
        runs = _runs(fit.robot, tk, plant=plant)
        rows = _rows(runs, tk.thesis)
        sums = {m: summary(run) for m, run in runs.items()}
        for r, m in zip(rows, runs):
            r["task"], r["cause"] = fit.variant, _fit_cause(fit.robot, plant, sums[m])
            if not sums[m]["completed"]:  # a stopped run's means are not the thesis' (1/t_f)∫‖τ‖dt: no number
                for k in ("mean_tau_norm", "peak_tau_norm"):
                    r[f"{k}_until_stop"], r[k] = r[k], None
            if m == fit.target[0]:
                r["fitted"] = [fit.target[1]]
        rows_of[plant], claims_of[plant] = rows, {k: bool(test(sums)) for k, (_, test) in claims.items()}
        by_plant[plant] = {**_held_out(rows), "claims": sum(claims_of[plant].values()), "claims_of": len(claims)}
    closest = min(by_plant, key=lambda p: (-(by_plant[p]["within"] + by_plant[p]["claims"]),
                                           by_plant[p]["mean_gap_%"] or math.inf))
    return {"fit": fit, "search": res, "task": tk, "rows": rows_of[R.THESIS_PLANT], "claims": claims_of,
            "plants": by_plant, "closest": closest, "rows_of": rows_of}


def _fit_notes(tag: str, rec: dict) -> list[str]:
    fit, res, pl = rec["fit"], rec["search"], rec["plants"]
    m, q = fit.target
    thesis_plant = R.THESIS_PLANT
    claims = rec["claims"][thesis_plant]
    words = text_claims(tag)
    return [f"reconstructed setup '{fit.variant}' (labkit track --robot {fit.robot} --task {fit.variant} "
            f"--plant {thesis_plant}; examples/ch3_{fit.robot}_{fit.variant.replace('-', '_')}.toml): the text fixes "
            f"{fit.constraints}; the unknown left, {fit.unknown}, fitted to {res['value']:.4f} {fit.unit}.",
            f"calibration target (declared before the search): {m.upper()} {q} = {res['thesis']:g} Nm; ours "
            f"{res['ours']:.2f} Nm, residual {100 * res['residual']:+.2f} %. " + R.flatness_text(fit, res) + "; "
            + R.implied_text(fit, res) + ".",
            f"plant: the thesis' UR10 and LWR runs are V-REP's static mode (Appendices A, B), labkit's "
            f"'{thesis_plant}' plant; the counted rows run there.",
            "held-out statements of the text on the reconstructed setup ('kinematic' plant): " + "; ".join(
                f"{k} {words[k][0]}: {'holds' if v else 'does not hold'}" for k, v in claims.items()) + ".",
            "which plant the thesis' numbers come closest to (held-out numbers within 5 %, text statements "
            "holding, mean |gap|): " + "; ".join(
                f"{p} {v['within']}/{v['of']} numbers" + (f" ({v['failed']} runs stopped by divergence)" if v["failed"]
                                                           else "")
                + f", {v['claims']}/{v['claims_of']} statements, "
                + ("—" if v["mean_gap_%"] is None else f"{v['mean_gap_%']:.1f} %") for p, v in pl.items())
            + f" → closest: {rec['closest']}" + (" (pybullet equals model to round-off)" if "model" in pl else "")
            + "."]


def _mean_text(row) -> str:
    """'63.1', or 'stopped (67.6 until then)' for a run the divergence rule stopped."""
    v = row["mean_tau_norm"]
    return f"{v:.1f}" if v is not None else f"stopped ({row['mean_tau_norm_until_stop']:.1f} until then)"


def _table(tag, robot, task, full, out, what):
    tk = TT.get(robot, task)
    runs = _runs(robot, task, plant="pybullet" if full else "model")
    rows = _rows(runs, tk.thesis)
    for r in rows:  # labkit's own setup: shown beside the reconstruction, not counted
        r["task"], r["intent"], r["setup"] = task, "variant", f"labkit's ({'pybullet' if full else 'model'} plant)"
    th = {_label(m): v for m, v in tk.thesis["mean_tau_norm"].items()}
    osc = {r["method"]: r["oscillation"] for r in rows}
    base = _label(thesis.CH3_3R_CLAIMS["late_peak"])  # MTN: the method the others stabilize
    base_osc = osc[base]
    rest = max(v for k, v in osc.items() if k != base)
    previews = sorted({r["preview"] for r in rows if r["preview"] is not None})
    rec = _reconstructed(tag, full)
    fit_rows = rec["rows"]
    notes = [
        f"{tk.thesis['table']}: {what}. Thesis mean ‖τ‖ " + ", ".join(f"{m} {v}" for m, v in th.items())
        + "; ours on the reconstructed setup " + ", ".join(f"{r['method']} {_mean_text(r)}" for r in fit_rows)
        + f" Nm ({rec['fit'].variant}, kinematic plant); on labkit's own setup ({task}) "
        + ", ".join(f"{r['method']} {r['mean_tau_norm']:.1f}" for r in rows) + " Nm.",
        f"ordering of the mean torque norm, highest first: thesis {_order(th, 0.05)}; ours (reconstructed) "
        f"{_order({r['method']: r['mean_tau_norm'] for r in fit_rows if r['mean_tau_norm'] is not None}, 0.05)}"
        f"{' (of the runs that completed)' if any(r['mean_tau_norm'] is None for r in fit_rows) else ''}; ours (labkit's own) "
        f"{_order({r['method']: r['mean_tau_norm'] for r in rows}, 0.05)} ('=' within 0.05 Nm).",
        *_fit_notes(tag, rec),
        f"labkit's own setup: oscillation of ‖q̇‖ (RMS above a 0.1 s moving average): {base} {base_osc:.3g} rad/s, "
        f"the others at most {rest:.3g} rad/s ({f'{base} highest' if base_osc > rest else f'{base} not the highest'}).",
        f"MBP/MBPD preview T = {', '.join(f'{T:g}' for T in previews)} s (the thesis' value for this task).",
        MODEL_NOTE, tk.note + _limits_note(task, runs)]
    notes += _warning_notes(runs)
    all_rows = fit_rows + rows
    cols = (["method", "setup"] + [c for c in rows[0] if c.startswith("thesis_")] + COLUMNS[1:] + ["preview"])
    for r in fit_rows:
        r["setup"] = "reconstructed (kinematic plant)"
    res = rec["search"]
    return {"scenario": tag, "rows": all_rows, "columns": cols, "notes": notes,
            "cause": SPATIAL_CAUSE[robot], "claims_held_out": rec["claims"],
            "fit": {"variant": rec["fit"].variant, "unknown": rec["fit"].unknown, "value": res["value"],
                    "target": list(rec["fit"].target), "ours": res["ours"], "thesis": res["thesis"],
                    "residual": res["residual"], "flatness": res["flatness"]},
            "plants": rec["plants"], "closest_plant": rec["closest"],
            # the methods the divergence rule stopped on each plant ("none"), and every plant's numbers
            "stopped": {pl: ", ".join(r["method"] for r in rs if r["mean_tau_norm"] is None) or "none"
                        for pl, rs in rec["rows_of"].items()},
            "by_plant": {pl: {r["method"]: {k: r.get(f"{k}_until_stop", r[k]) for k in
                                            ("mean_tau_norm", "peak_tau_norm", "oscillation", "completed")}
                              for r in rs}
                         for pl, rs in rec["rows_of"].items()},
            "figures": _figs(robot, task, runs, out, tag)}


for _tag, _robot, _task, _what, _title in (
        ("table-3.1", "ur10", "half-circle", "UR10 half circle, mean and peak ‖τ‖",
         "UR10 half circle: mean and peak torque norms of the four methods (Table 3.1)"),
        ("table-3.2", "lwr4", "line", "LWR line, mean ‖τ‖ (V-REP simulation row)",
         "LWR line: mean torque norms of the four methods (Table 3.2)"),
        ("table-3.3", "lwr4", "circle", "LWR circle, mean ‖τ‖ (V-REP simulation row)",
         "LWR circle: mean torque norms of the four methods (Table 3.3)")):
    scenario(_tag, _title)(lambda full=True, out=None, _a=(_tag, _robot, _task), _w=_what:
                           _table(*_a, full, out, _w))
