"""``labkit bench``: wall-clock figures of the hot paths. Benchmarks print; tests never assert
timings. A bench item is ``fn(quick: bool) -> list[dict]`` registered with :func:`bench_item`;
each dict has at least ``name``, ``seconds`` (or ``us_per_step``) and may carry ``goal`` and notes.
"""
from __future__ import annotations

import importlib
import time
from typing import Callable

BENCHES: dict[str, Callable] = {}
_PROVIDERS = ["labkit.bench.ch2", "labkit.bench.ch3", "labkit.bench.execute"]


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
