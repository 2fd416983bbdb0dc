"""Our numbers beside the thesis': the pairs in a scenario's rows and the scenario's status.

Rows hold ours under ``X`` and the thesis' under ``thesis_X``; a pair is reproduced within :data:`TOLERANCE`
(relative). A row is the thesis' own setting (counted) or a labkit variant beside it (``"intent": "variant"``,
never counted). A scenario is *reproduced* when every counted pair is within, *differs* when some are not (each
with its cause, the row's or the scenario's, counted in the verdict), *not comparable* when the thesis gives no
number to set against (the reason says what it gives); ``claims`` (name -> bool) decide one without numbers.

A row whose setup was fitted to some of the thesis' numbers names them, ``"fitted": ["tf"]``: its *calibration
targets*, shown with their residual, never counted (a fit reproduces its own target); every other pair of that
setup (the rows of the same ``task``) is *held out* and counts. Quantities under ``"beside"`` are shown, not
counted (labkit's own placement beside a reconstructed one).

Example:
    >>> res = {"rows": [{"method": "PGV", "tf": 0.6089, "thesis_tf": 0.6082},
    ...                 {"method": "ACC", "tf": 0.40, "thesis_tf": 0.384},
    ...                 {"method": "ACC", "reading": "matrix", "tf": 0.96, "thesis_tf": 0.384,
    ...                  "intent": "variant"}]}
    >>> [(p["label"], round(p["ratio"], 3), p["counted"]) for p in pairs(res)]
    [('PGV tf', 1.001, True), ('ACC tf', 1.042, True), ('ACC matrix tf', 2.5, False)]
    >>> v = verdict(res)
    >>> v["status"], v["reason"]
    ('reproduced', "all 2 numbers within 5% of the thesis' (1 labkit variant beside them, not counted)")
    >>> verdict({"rows": [{"task": "line", "tf": 0.97, "thesis_tf": 0.59}], "cause": "our UR10 model"})["causes"]
    {'our UR10 model': 1}

A reconstructed setup, calibrated on PGV's t_f; the other two numbers are held out:

    >>> fit = {"rows": [{"method": "PGV", "tf": 0.925, "thesis_tf": 0.9231, "fitted": ["tf"]},
    ...                 {"method": "WPV", "tf": 0.80, "thesis_tf": 0.7786},
    ...                 {"method": "ACC", "tf": 1.60, "thesis_tf": 0.5924, "cause": "our UR10 model"}]}
    >>> [(p["label"], p["role"], p["counted"]) for p in pairs(fit)]
    [('PGV tf', 'calibration target', False), ('WPV tf', 'held out', True), ('ACC tf', 'held out', True)]
    >>> verdict(fit)["reason"].split(";")[0]
    "1 of 2 held-out numbers within 5% of the thesis' (calibrated on PGV tf, residual +0.2 %)"
"""
from __future__ import annotations

import math
from collections import Counter

#: relative gap within which our number reproduces the thesis' (its tables print 3-4 digits;
#: our robot models are public stand-ins for the thesis' identified ones)
TOLERANCE = 0.05

REPRODUCED, DIFFERS, NOT_COMPARABLE, FAILED = "reproduced", "differs", "not comparable", "failed"
#: the intent of a row shown beside the thesis' setting and not counted
VARIANT = "variant"
#: the role of a pair a row's setup was fitted on (``"fitted"``), and of the other pairs then
CALIBRATION, HELD_OUT = "calibration target", "held out"
#: the cause of a difference no row or scenario explains
UNEXPLAINED = "not explained"

# row keys that name a row (what a pair is labelled with), in order of preference
_LABEL_KEYS = ("task", "method", "reading", "T", "tau_percent", "tau_scale", "row", "case", "q0")


def is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def row_label(row: dict) -> str:
    """A short name for a row: its task, method, reading ... as far as it has them."""
    parts = []
    for k in _LABEL_KEYS:
        v = row.get(k)
        if v is None or v == "-" or k == "q0" and parts:
            continue
        if k == "tau_percent" and is_number(v):  # Table 2.8's rows: '35 % τ_max', not a bare '35'
            v = f"{v:g} % τ_max"
        elif isinstance(v, float):
            v = f"{k}={v:g}"
        elif isinstance(v, (list, tuple, dict)):
            continue
        parts.append(str(v))
    params = row.get("params")
    if isinstance(params, dict):  # the reading and a searched value tell rows of one method apart
        if params.get("gamma_mode") and "reading" not in row:
            parts.append(str(params["gamma_mode"]))
        if "searched" in params:
            parts.append("(best on a grid)")
    return " ".join(parts)


def pairs(result: dict) -> list[dict]:
    """Every (ours, thesis') pair in the rows: label, quantity, ours, thesis, ratio (None where our run failed)."""
    out = []
    rows = result.get("rows", [])
    setups = {r.get("task") for r in rows if r.get("fitted")}  # their counted pairs are held out
    for row in rows:
        fitted, beside = set(row.get("fitted") or ()), set(row.get("beside") or ())
        for key, theirs in row.items():
            if not key.startswith("thesis_") or not is_number(theirs):
                continue
            q = key[len("thesis_"):]
            if q not in row:
                continue  # the thesis gives a number we do not compute (say, a real-robot experiment)
            ours = row[q]
            if ours is not None and not is_number(ours):
                continue
            ratio = None
            if ours is not None and theirs != 0 and math.isfinite(ours):
                ratio = ours / theirs
            label = " ".join(x for x in (row_label(row), q) if x)
            counted = row.get("intent", "thesis") != VARIANT and q not in fitted and q not in beside
            role = (CALIBRATION if q in fitted else VARIANT if not counted else
                    HELD_OUT if row.get("task") in setups else "compared")
            out.append({"label": label, "quantity": q, "ours": ours, "thesis": theirs, "ratio": ratio,
                        "within": ratio is not None and abs(ratio - 1.0) <= TOLERANCE,
                        "counted": counted, "role": role,
                        "cause": row.get("cause") or result.get("cause"), "_row": row})
    # rows of one method that only their parameters tell apart (Table 2.1's PGV δ = 0 and δ = 5)
    seen = Counter(p["label"] for p in out)
    for p in out:
        row = p.pop("_row")
        if seen[p["label"]] > 1 and _params_text(row):
            p["label"] = " ".join(x for x in (row_label(row), _params_text(row), p["quantity"]) if x)
    return out


def _params_text(row: dict) -> str:
    """'delta=5' from a row's numeric parameters (not the thesis' own spelling of them)."""
    params = row.get("params")
    if not isinstance(params, dict):
        return ""
    return ", ".join(f"{k}={v:g}" for k, v in params.items() if is_number(v) and not k.endswith("_thesis"))


def verdict(result: dict, error: str | None = None) -> dict:
    """The status, the reason, and the pair the summary shows (all reproduced: the first; else the farthest)."""
    if error is not None:
        return {"status": FAILED, "reason": error, "headline": None, "within": 0, "compared": 0}
    ps = pairs(result)
    claims = {k: v for k, v in (result.get("claims") or {}).items() if isinstance(v, bool)}
    if not ps:
        if claims:
            held = [k for k, v in claims.items() if v]
            failed = [k for k, v in claims.items() if not v]
            reason = f"the thesis' qualitative claims: {len(held)} of {len(claims)} hold on our runs" + (
                f" (not: {', '.join(failed)})" if failed else "")
            return {"status": REPRODUCED if not failed else DIFFERS, "reason": reason, "headline": None,
                    "within": len(held), "compared": len(claims)}
        reason = result.get("not_comparable") or result.get("interval")
        reason = (f"the thesis gives no number to compare ({reason})" if reason else
                  "the thesis gives a figure, not numbers: compare the curves by eye")
        return {"status": NOT_COMPARABLE, "reason": reason, "headline": None, "within": 0, "compared": 0}
    calib = [p for p in ps if p["role"] == CALIBRATION]
    ps = [p for p in ps if p["role"] != CALIBRATION]  # a fit's own target tests nothing
    # 'calibrated on PGV tf, residual +0.2 %': what the setup was fitted on, and how close it came
    fit = "calibrated on " + "; ".join(f"{p['label']}, residual " + (
        "failed" if p["ratio"] is None else f"{100 * (p['ratio'] - 1):+.1f} %") for p in calib) if calib else ""
    if not ps:
        return {"status": NOT_COMPARABLE, "reason": f"nothing held out: every number was a calibration "
                f"target ({fit})", "headline": calib[0], "within": 0, "compared": 0, "calibration": calib}
    counted = [p for p in ps if p["counted"]]
    variants = len(ps) - len(counted)
    beside = ""
    if counted:  # a scenario of variants only is judged on them
        ps = counted
        if variants:
            beside = f" ({variants} labkit variant{'s' if variants > 1 else ''} beside them, not counted)"
    if fit:
        beside = f" ({fit})" + beside
    within = [p for p in ps if p["within"]]

    def share(group, what: str) -> str:
        k = sum(p["within"] for p in group)
        return f"all {len(group)} {what}" if k == len(group) else f"{k} of {len(group)} {what}"

    held = [p for p in ps if p["role"] == HELD_OUT]
    groups = [(held, "held-out numbers"), ([p for p in ps if p["role"] != HELD_OUT], "numbers of labkit's own setup")]
    groups = [g for g in groups if g[0]] if held else [(ps, "numbers")]

    numbers = " and ".join(share(g, what) for g, what in groups)
    causes = dict(Counter(p["cause"] or UNEXPLAINED for p in ps if not p["within"]))
    reason = f"{numbers} within {TOLERANCE:.0%} of the thesis'" + beside
    if len(within) == len(ps):
        head, status = ps[0], REPRODUCED
    else:
        off = [p for p in ps if not p["within"]]
        failed = sum(p["ratio"] is None for p in ps)
        ran = [p for p in off if p["ratio"] is not None]  # the farthest of those that differ, a failed run if all did
        head = max(ran, key=lambda p: abs(math.log(p["ratio"])) if p["ratio"] > 0 else math.inf) if ran else off[0]
        gap = "our run failed" if head["ratio"] is None else f"{head['ratio']:.3g}×"
        why = "; ".join(f"{c} ({n})" for c, n in causes.items())
        reason += ((f", {failed} of our runs failed (see the rows)" if failed else "")
                   + f"; why the others differ: {why}; farthest: {head['label']} ({gap})")
        status = DIFFERS
    return {"status": status, "reason": reason, "headline": head, "within": len(within), "compared": len(ps),
            "causes": causes, "calibration": calib}


def held_out_lines(result: dict) -> list[str]:
    """With calibration targets: a line for them, one for the held-out numbers within :data:`TOLERANCE`, one for those
    not (with causes), as ``labkit reproduce`` prints them under the table.

    Example:
        >>> res = {"rows": [{"method": "PGV", "tf": 0.925, "thesis_tf": 0.9231, "fitted": ["tf"]},
        ...                 {"method": "ACC", "tf": 1.6, "thesis_tf": 0.5924, "cause": "our UR10 model"}]}
        >>> for line in held_out_lines(res): print(line)
        calibration targets: PGV tf 0.925 (thesis 0.9231, +0.2 %)
        held out, within 5%: none
        held out, not within (our UR10 model): ACC tf 1.6 (thesis 0.5924, +170.1 %)
    """
    ps = pairs(result)
    if not any(p["role"] == CALIBRATION for p in ps):
        return []

    def one(p):
        gap = "failed" if p["ratio"] is None else f"{100 * (p['ratio'] - 1):+.1f} %"
        ours = "—" if p["ours"] is None else f"{p['ours']:.4g}"
        return f"{p['label']} {ours} (thesis {p['thesis']:g}, {gap})"

    held = [p for p in ps if p["role"] == HELD_OUT]
    off: dict = {}  # one line a cause: a table of one model says its cause once, not on every number
    for p in held:
        if not p["within"]:
            off.setdefault(p["cause"] or UNEXPLAINED, []).append(one(p))
    return [f"calibration targets: {', '.join(one(p) for p in ps if p['role'] == CALIBRATION)}",
            f"held out, within {TOLERANCE:.0%}: {', '.join(one(p) for p in held if p['within']) or 'none'}",
            *([f"held out, not within ({why}): {', '.join(v)}" for why, v in off.items()]
              or ["held out, not within: none"])]


def summary_line(entries) -> str:
    """'2 reproduced · 3 differ · 1 not comparable; why they differ: our UR10 model (4 numbers)': statuses, causes."""
    counts = Counter(e["status"] for e in entries)
    causes: Counter = Counter()
    for e in entries:
        causes.update(e.get("causes") or {})
    words = {DIFFERS: "differ"}
    head = " · ".join(f"{counts[s]} {words.get(s, s)}" for s in (REPRODUCED, DIFFERS, NOT_COMPARABLE, FAILED)
                      if counts.get(s))
    if causes:
        head += "; why they differ: " + ", ".join(
            f"{c} ({n} number{'s' if n > 1 else ''})" for c, n in sorted(causes.items(), key=lambda kv: -kv[1]))
    return head


#: how a result table calls its columns (the JSON keeps the short names)
HEADERS = {"tf": "t_f [s]", "diff_%": "ours vs thesis [%]", "joint_path_length": "joint path [rad]",
           "mean_tau_norm": "mean ‖τ‖ [Nm]", "peak_tau_norm": "peak ‖τ‖ [Nm]", "mean_error": "mean error [m]",
           "peak_error": "peak error [m]", "final_error": "final error [m]", "colloc": "collocation t_f [s]",
           # Ch. 3 runs (labkit track)
           "preview": "T [s]", "damping": "D [1/s]", "peak_ratio_2nd_1st_half": "late/early peak",
           "final_qd_norm": "final ‖q̇‖ [rad/s]", "max_task_error": "max ‖e‖ [m]",
           "oscillation": "oscillation [rad/s]", "qp_gap": "QP gap", "joint_ranges": "joint ranges", "method": "method",
           "status": "status", "tau_limit_ratio": "max |τ_i|/τ_max,i", "T": "T [s]",
           # Ch. 2 tables
           "f_q0_to_x0_mm": "‖f(q0) − x(0)‖ [mm]", "reduction_%": "t_f reduction [%]", "max_qp": "max |q'_i| [rad]",
           "tau_percent": "τ bound [% τ_max]", "tf_thesis_params": "t_f, thesis' parameters [s]",
           "tf_tuned": "t_f, tuned [s]", "gain_%": "tuning gain [%]", "over_optimum_%": "over the optimum [%]"}


def header(key: str) -> str:
    """'t_f [s]', 'thesis t_f [s]': a column's name as a person reads it."""
    if key.startswith("thesis_"):
        return "thesis " + header(key[len("thesis_"):])
    return HEADERS.get(key, key)


def readable(result: dict) -> dict:
    """A scenario's result as its table shows it: rows named, the thesis' setting or a variant, readable headers."""
    rows = result.get("rows", [])
    names = [row_label(r) for r in rows]
    twice = {n for n in names if names.count(n) > 1}
    names = [f"{n} {_params_text(r)}".strip() if n in twice else n for n, r in zip(names, rows)]
    variants = any(r.get("intent") == VARIANT for r in rows)
    fitting = any(r.get("fitted") for r in rows)
    named = set(_LABEL_KEYS) | {"fitted"}
    cols = [c for c in (result.get("columns") or (list(rows[0]) if rows else [])) if c not in named]
    shown = []
    for n, r in zip(names, rows):
        d = {"row": n or "—"}
        if variants:
            d["setting"] = "labkit variant" if r.get("intent") == VARIANT else "thesis'"
        if fitting:  # which of the row's numbers its setup was fitted on: those test nothing
            d["calibration target"] = ", ".join(header(q) for q in r.get("fitted") or ()) or "—"
        d.update({header(c): r.get(c) for c in cols})
        shown.append(d)
    return {**result, "rows": shown,
            "columns": ["row"] + (["setting"] if variants else []) + (["calibration target"] if fitting else [])
            + [header(c) for c in cols]}
