"""``labkit bench``: wall-clock figures of the hot paths. Benchmarks print; tests never assert
timings. A bench item is ``fn(quick: bool) -> list[dict]`` registered with :func:`bench_item`;
each dict has at least ``name``, ``seconds`` (or ``us_per_step``) and may carry ``goal`` and notes.

A goal that is a ratio against a baseline timed in the same run (the compiled joint path against
TOPP, one call against Pinocchio's, a sweep on 2 workers against 1) is printed by
:func:`ratio_row`, with the goal and the verdict "met" / "not met".
"""
from __future__ import annotations

import importlib
import time
from typing import Callable

BENCHES: dict[str, Callable] = {}
_PROVIDERS = ["labkit.bench.ch2", "labkit.bench.fast", "labkit.bench.ch3", "labkit.bench.execute",
              "labkit.bench.grading", "labkit.bench.study"]


def bench_item(name: str):
    def deco(fn):
        BENCHES[name] = fn
        return fn
    return deco


def all_benches() -> dict[str, Callable]:
    for mod in _PROVIDERS:
        importlib.import_module(mod)
    return BENCHES


def best_of(fn, repeat: int = 3) -> float:
    """Best wall time of ``repeat`` calls of ``fn()`` [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def ratio_row(name: str, seconds, baseline, goal: float, note: str = "") -> dict:
    """One bench row whose goal is ``seconds / baseline ≤ goal`` (both timed in the same run,
    [s]): name, seconds, baseline, ratio, goal (as "≤ 2×"), verdict ("met", "not met", or
    "not measured" when either time is missing) and a note.

    Example:
        >>> r = ratio_row("compiled / TOPP", 0.03, 0.05, 1.0)
        >>> r["ratio"], r["goal"], r["verdict"]
        (0.6, '≤ 1×', 'met')
    """
    ratio = None
    if seconds is not None and baseline is not None and baseline > 0:
        ratio = float(seconds) / float(baseline)
    verdict = "not measured" if ratio is None else ("met" if ratio <= goal else "not met")
    return {"name": name, "seconds": seconds, "baseline_s": baseline,
            "ratio": None if ratio is None else round(ratio, 3), "goal": f"≤ {goal:g}×",
            "verdict": verdict, "note": note}
