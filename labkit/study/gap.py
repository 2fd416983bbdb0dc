"""What moves Table 2.3's gap, the increase of t_f of ACC (WPV, PGV) over the optimum (2.31) on Table 2.2's
tasks (the thesis: 13.4 %, 24.7 %, 48.2 % on average), under the choices the thesis leaves open:

* the collocation's grid (N) and scheme: trapezoidal collocation holds the bounds at the knots only, so a
  coarse grid gives an optimum below the continuous one;
* the reference: the collocation's t_f, or TOPP on the optimum's joint path (the thesis: "exactly equal");
* the Cartesian path: the spline through f(q*(t_k)) at the knots (the thesis' wording) or resampled.

Each variant uses Table 2.3's parameters untuned (tuned: ``labkit reproduce table-2.3 --tuned``);
``python -m labkit.study.gap`` prints the table.

Example (one task, one coarse variant):
    >>> rows = gap_rows(tasks=("Task 2",), variants=[{"N": 10}], settings={"ds": 0.01, "grid": 100})
    >>> r = rows[0]
    >>> r["task"], r["N"], r["colloc"] > 0, set(r["gap_%"]) == {"acc", "wpv", "pgv"}
    ('Task 2', 10, True, True)
"""
from __future__ import annotations

from typing import Optional

import numpy as np

from labkit import thesis

#: the variants :func:`gap_rows` runs by default (labkit's Table 2.3 setting first)
VARIANTS = (
    {"N": 100},
    {"N": 50},
    {"N": 200},
    {"N": 100, "scheme": "hermite-simpson"},
    {"N": 100, "samples": 400},
)
#: the two-step plans' Δs and TOPP grid (the thesis' Δs)
SETTINGS = {"ds": 0.001, "grid": 1000}


def gap_rows(tasks=None, variants=None, settings: Optional[dict] = None) -> list[dict]:
    """A row per task and variant: collocation t_f, TOPP on its path, each t_f, ``gap_%``, ``gap_topp_%``."""
    from labkit.scenarios import steps
    from labkit.study.compare import compare

    st = dict(settings or SETTINGS)
    all_tasks = thesis.TABLE_2_3["tasks"]
    rows = []
    for name in steps(list(tasks or all_tasks), "tasks"):
        tk = all_tasks[name]
        for v in variants or VARIANTS:
            N, scheme, samples = v.get("N", 100), v.get("scheme", "trapezoidal"), v.get("samples")
            res = compare("planar3r", q0=tk["q0"], xf=tk["xf"], methods=list(tk["params"]), params=tk["params"],
                          N=N, scheme=scheme, samples=samples, ds=st["ds"], grid=st["grid"])
            colloc, topp = res.colloc.tf, res.topp_on_path["tf_topp"]
            row = {"task": name, "N": N, "scheme": scheme, "path": "knots" if samples is None else f"{samples} samples",
                   "colloc": colloc, "topp_on_path": topp, "tf": {}, "gap_%": {}, "gap_topp_%": {}}
            for run in res.runs:
                row["tf"][run.method] = tf = run.tf
                row["gap_%"][run.method] = None if tf is None else 100.0 * (tf / colloc - 1.0)
                row["gap_topp_%"][run.method] = None if (tf is None or topp is None) else 100.0 * (tf / topp - 1.0)
            rows.append(row)
    return rows


def averages(rows) -> list[dict]:
    """Per variant, each method's gap averaged over the tasks (the thesis' 13.4 / 24.7 / 48.2 %)."""
    out: dict = {}
    for r in rows:
        key = (r["N"], r["scheme"], r["path"])
        d = out.setdefault(key, {"N": r["N"], "scheme": r["scheme"], "path": r["path"], "gaps": {}, "gaps_topp": {}})
        for m, g in r["gap_%"].items():
            d["gaps"].setdefault(m, []).append(g)
            d["gaps_topp"].setdefault(m, []).append(r["gap_topp_%"][m])
    for d in out.values():
        for k in ("gaps", "gaps_topp"):
            d[k] = {m: (None if any(x is None for x in v) else float(np.mean(v))) for m, v in d[k].items()}
    return list(out.values())


def main() -> int:
    import json

    rows = gap_rows()
    print(json.dumps({"rows": rows, "averages": averages(rows),
                      "thesis_average_%": {"acc": 13.4, "wpv": 24.7, "pgv": 48.2}}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
