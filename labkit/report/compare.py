"""Our numbers beside the thesis': the pairs in a scenario's rows and the scenario's status.

A scenario's rows hold our value under a key ``X`` and the thesis' under ``thesis_X``
(:mod:`labkit.scenarios`). A pair counts as reproduced when the two agree within
:data:`TOLERANCE` (relative); a scenario is *reproduced* when every pair does, *differs* when some
do not, and *not comparable* when the thesis gives no number its rows can be set against (a curve,
a qualitative range); then the reason says what the thesis gives instead. Qualitative claims a
scenario checks on its own runs (``claims``: name -> bool) decide the status of a scenario without
numbers.

Example:
    >>> res = {"rows": [{"method": "PGV", "tf": 0.6089, "thesis_tf": 0.6082},
    ...                 {"method": "ACC", "tf": 0.40, "thesis_tf": 0.384}]}
    >>> [(p["label"], round(p["ratio"], 3)) for p in pairs(res)]
    [('PGV tf', 1.001), ('ACC tf', 1.042)]
    >>> verdict(res)["status"]
    'reproduced'
"""
from __future__ import annotations

import math

#: relative gap within which our number reproduces the thesis' (its tables print 3-4 digits;
#: our robot models are public stand-ins for the thesis' identified ones)
TOLERANCE = 0.05

REPRODUCED, DIFFERS, NOT_COMPARABLE, FAILED = "reproduced", "differs", "not comparable", "failed"

# row keys that name a row (what a pair is labelled with), in order of preference
_LABEL_KEYS = ("task", "method", "reading", "T", "tau_percent", "tau_scale", "row", "case", "q0")


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def row_label(row: dict) -> str:
    """A short name for a row: its task, method, reading ... as far as it has them."""
    parts = []
    for k in _LABEL_KEYS:
        v = row.get(k)
        if v is None or v == "-" or k == "q0" and parts:
            continue
        if k == "tau_percent" and _number(v):  # Table 2.8's rows: '35 % τ_max', not a bare '35'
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
    """Every (ours, thesis') pair of numbers in the rows: label, quantity, ours, thesis, ratio
    (ours / thesis; None when ours is missing, i.e. our run failed there)."""
    out = []
    for row in result.get("rows", []):
        for key, theirs in row.items():
            if not key.startswith("thesis_") or not _number(theirs):
                continue
            q = key[len("thesis_"):]
            if q not in row:
                continue  # the thesis gives a number we do not compute (say, a real-robot experiment)
            ours = row[q]
            if ours is not None and not _number(ours):
                continue
            ratio = None
            if ours is not None and theirs != 0 and math.isfinite(ours):
                ratio = ours / theirs
            label = " ".join(x for x in (row_label(row), q) if x)
            out.append({"label": label, "quantity": q, "ours": ours, "thesis": theirs, "ratio": ratio,
                        "within": ratio is not None and abs(ratio - 1.0) <= TOLERANCE, "_row": row})
    # rows of one method that only their parameters tell apart (Table 2.1's PGV δ = 0 and δ = 5)
    seen: dict = {}
    for p in out:
        seen[p["label"]] = seen.get(p["label"], 0) + 1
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
    return ", ".join(f"{k}={v:g}" for k, v in params.items() if _number(v) and not k.endswith("_thesis"))


def _gap(p) -> float:
    return math.inf if p["ratio"] is None else abs(math.log(p["ratio"])) if p["ratio"] > 0 else math.inf


def verdict(result: dict, error: str | None = None) -> dict:
    """The scenario's status, the reason, and the pair the summary shows (every pair reproduced:
    the first; otherwise the one farthest from the thesis)."""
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
    within = [p for p in ps if p["within"]]
    if len(within) == len(ps):
        head = ps[0]
        reason = f"all {len(ps)} numbers within {TOLERANCE:.0%} of the thesis'"
        status = REPRODUCED
    else:
        ran = [p for p in ps if p["ratio"] is not None]
        failed = len(ps) - len(ran)
        head = max(ran, key=_gap) if ran else ps[0]
        gap = "our run failed" if head["ratio"] is None else f"{head['ratio']:.3g}×"
        reason = (f"{len(within)} of {len(ps)} numbers within {TOLERANCE:.0%} of the thesis'"
                  + (f", {failed} of our runs failed (see the rows)" if failed else "")
                  + f"; farthest: {head['label']} ({gap})")
        status = DIFFERS
    return {"status": status, "reason": reason, "headline": head, "within": len(within), "compared": len(ps)}
