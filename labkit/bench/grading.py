"""Bench items of the grader (labkit.grading): one grading of the reference on hidden inputs,
and a batch of 20 submissions on 2 local workers against 1 (the goals: docs/development.md).
"""
from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from labkit.bench import bench_item, best_of, machine_unit, ratio_row, unit_row

#: one grading of the reference on the reference machine [s]; a batch on 2 workers / on 1
ONE_GOAL_S, BATCH_GOAL = 30.0, 0.6


@bench_item("grading: one submission")
def one_submission(quick: bool = False) -> list[dict]:
    from labkit import grading

    unit = machine_unit()
    full, rep = best_of(lambda: grading.grade("solutions", inputs="hidden"))
    t_stubs, stubs = best_of(lambda: grading.grade("exercises", inputs="hidden"))
    checks = ", ".join(f"{s} {sum(r.seconds for r in rep.results if r.check.step == s):.1f} s"
                       for s in sorted({r.check.step for r in rep.results}))
    unit = min(unit, machine_unit())
    return [
        unit_row("grading: the reference, all steps, hidden inputs", full, unit, ONE_GOAL_S,
                 note=f"{rep.score}/{rep.max_score}; {rep.isolation.split(':')[0]}; by step: {checks}; "
                      f"the untouched stubs: {t_stubs:.1f} s, {stubs.score}/{stubs.max_score}"),
    ]


@bench_item("grading: batch of 20")
def batch_of_20(quick: bool = False) -> list[dict]:
    """20 reference copies graded on 1 and 2 workers, in the order 1, 2, 2, 1; --quick: 10 on 2 steps."""
    from labkit.grading import batch, package_folder

    n = 10 if quick else 20
    tmp = Path(tempfile.mkdtemp(prefix="labkit-bench-batch-"))
    try:
        subs = tmp / "submissions"
        subs.mkdir()
        for i in range(n):  # copies of the reference
            shutil.copytree(package_folder("solutions"), subs / f"s{i:02d}",
                            ignore=shutil.ignore_patterns("__pycache__"))
        steps = "1,5" if quick else None
        times = {1: [], 2: []}
        full = n
        for k, workers in enumerate((1, 2, 2, 1)):
            t, rows = best_of(lambda: batch.run(subs, tmp / f"grades{k}.csv", workers=workers, steps=steps))
            times[workers].append(t)
            assert len(rows) == n
            full = min(full, sum(r["total"] == r["max_score"] for r in rows))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    what = f"{n}, ex01 + ex05" if quick else f"{n}, all steps"
    each = lambda w: " and ".join(f"{t:.1f}" for t in times[w])  # noqa: E731
    return [
        ratio_row(f"grading: batch of {what}, 2 workers vs 1", sum(times[2]) / 2, sum(times[1]) / 2, BATCH_GOAL,
                  note=f"2 workers {each(2)} s (second and third run), 1 worker {each(1)} s (first and last); "
                       f"every run {full}/{n} at full marks"),
    ]
