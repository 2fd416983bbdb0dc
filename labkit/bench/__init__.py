"""``labkit bench``: wall-clock figures of the hot paths (tests never assert timings); an item is ``fn(quick)
-> list[dict]`` registered with :func:`bench_item`. A goal is a ratio of two times of the same run
(:func:`ratio_row`): against another computation of the run, or, for a wall-time goal, against one
``computeAllTerms`` call (:func:`machine_unit`) scaled by :data:`REFERENCE_UNIT_S`, so a machine twice as
fast is held to half the wall time (docs/development.md lists every goal)."""
from __future__ import annotations

import re
import time
from typing import Callable

from labkit.errors import InputError
from labkit.registry import Registry

BENCHES: Registry[Callable] = Registry("bench item", providers=(
    "labkit.bench.ch2", "labkit.bench.fast", "labkit.bench.ch3", "labkit.bench.execute", "labkit.bench.grading",
    "labkit.bench.study"))

#: one computeAllTerms call on planar3r from Python on the reference machine [s]: what turns a
#: goal stated as a wall time into a number of such calls (docs/development.md says where it
#: was measured)
REFERENCE_UNIT_S = 3.3e-6

_clock = time.perf_counter  # a module attribute, so tests can drive the timing with a fake clock


def bench_item(name: str):
    return BENCHES.register(name)


def all_benches() -> dict[str, Callable]:
    return dict(BENCHES.items())


def _words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9]+", text.lower())


def select(names, only: str, what: str = "bench item") -> list[str]:
    """The items ``--only`` picks: each word of ``only`` begins a word of the name (``acc``: 'acc+topp planar3r', 'fast
    acc joint path vs topp'; ``0``: none, where a substring test picked 'grading: batch of 20'). None or all picked:
    an InputError listing the items.

    Example:
        >>> names = ["pgv+topp planar3r", "acc+topp planar3r", "ch3-controller"]
        >>> select(names, "acc"), select(names, "topp planar")
        (['acc+topp planar3r'], ['pgv+topp planar3r', 'acc+topp planar3r'])
    """
    names = list(names)
    want = _words(only)
    picked = [n for n in names if want and all(any(w.startswith(x) for w in _words(n)) for x in want)]
    listed = "; ".join(names)
    if not picked:
        raise InputError(f"--only {only!r} matches no {what} (a word of the filter must begin a word of the "
                         f"name); the items: {listed}", name="only", value=only, expected=listed)
    if len(picked) == len(names) > 1:
        raise InputError(f"--only {only!r} matches every {what}: leave --only out to run them all, or name "
                         f"some of: {listed}", name="only", value=only, expected=listed)
    return picked


def median_by(items, key):
    """The item of median ``key`` (the lower one for an even count): a repeat or a pair, whole."""
    items = sorted(items, key=key)
    return items[(len(items) - 1) // 2]


def best_of(fn, repeat: int = 1) -> tuple:
    """(least wall time [s] of ``repeat`` calls of ``fn``, the last call's result)."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def best_alternating(kinds, run, rounds: int, cost=lambda out: out) -> dict:
    """Per kind, the result of least ``cost`` of ``rounds`` calls ``run(kind)``, the kinds alternating in each
    round (so that a slow spell of the shared machine hits all)."""
    best: dict = {}
    for _ in range(rounds):
        for kind in kinds:
            out = run(kind)
            if kind not in best or cost(out) < cost(best[kind]):
                best[kind] = out
    return best


def machine_unit(groups: int = 300, calls: int = 10) -> float:
    """The speed unit [s]: the median of ``groups`` groups of ``calls`` computeAllTerms (a load hits few groups)."""
    import numpy as np
    import pinocchio as pin

    from labkit.model.robot import load

    r = load("planar3r")
    md, dd = r.model, r.data
    rng = np.random.default_rng(0)
    Q, QD = rng.normal(0.0, 1.0, (calls, r.dof)), rng.normal(0.0, 1.0, (calls, r.dof))
    clock = _clock
    took = []
    for _ in range(groups):
        t0 = clock()
        for k in range(calls):
            pin.computeAllTerms(md, dd, Q[k], QD[k])
        took.append(clock() - t0)
    return float(np.median(took)) / calls


def units(seconds: float) -> float:
    """A wall time on the reference machine as a number of :func:`machine_unit` calls."""
    return seconds / REFERENCE_UNIT_S


def ratio_row(name: str, seconds, baseline, goal: float, note: str = "", at_least: bool = False,
              goal_text: str = "", **fields) -> dict:
    """A bench row with the goal ``seconds / baseline ≤ goal`` (``at_least``: ≥), both timed in this run [s]: name,
    seconds, baseline, ratio, goal ("≤ 2×" or ``goal_text``), verdict ("met", "not met", "not measured" when a time
    is missing), note, ``fields``.

    Example:
        >>> r = ratio_row("compiled / TOPP", 0.03, 0.05, 1.0)
        >>> r["ratio"], r["goal"], r["verdict"]
        (0.6, '≤ 1×', 'met')
        >>> ratio_row("QP / closed form", 0.9, 0.1, 10.0, at_least=True)["verdict"]
        'not met'
    """
    ratio = float(seconds) / float(baseline) if seconds is not None and baseline is not None and baseline > 0 else None
    verdict = ("not measured" if ratio is None else
               "met" if (ratio >= goal if at_least else ratio <= goal) else "not met")
    return {"name": name, "seconds": seconds, "baseline_s": baseline,
            "ratio": None if ratio is None else float(f"{ratio:.4g}"),
            "goal": goal_text or f"{'≥' if at_least else '≤'} {goal:g}×", "goal_ratio": float(goal),
            "verdict": verdict, "note": note, **fields}


def unit_row(name: str, seconds, unit, goal_s: float, note: str = "", **fields) -> dict:
    """A ratio row for a wall-time goal ``goal_s`` on the reference machine: ``seconds`` over one :func:`machine_unit`
    call ``unit`` of this run, against ``goal_s / REFERENCE_UNIT_S``; the note gives the wall time and the goal.

    Example:
        >>> r = unit_row("plan", 0.1, 2e-6, 0.3)
        >>> r["ratio"], round(r["goal_ratio"]), r["verdict"]
        (50000.0, 90909, 'met')
        >>> r["goal"]
        '≤ 90,909 × computeAllTerms (0.3 s on the reference machine)'
    """
    goal = units(goal_s)
    text = f"≤ {_count(goal)} × computeAllTerms ({_wall(goal_s)} on the reference machine)"
    wall = "" if seconds is None else f"{_wall(seconds)} wall"
    if seconds is not None and unit:
        wall += f" (goal {_wall(goal_s)} on the reference machine; {_wall(goal * unit)} on this one)"
    return ratio_row(name, seconds, unit, goal, note="; ".join(s for s in (wall, note) if s),
                     goal_text=text, **fields)


def _wall(seconds: float) -> str:
    """A duration as people read it: 42 µs, 3.1 ms, 0.3 s, 12 s."""
    if seconds < 1e-3:
        return f"{seconds * 1e6:.3g} µs"
    if seconds < 0.1:
        return f"{seconds * 1e3:.3g} ms"
    return f"{seconds:.3g} s" if seconds < 10 else f"{seconds:.0f} s"


def _count(x: float) -> str:
    """A count of calls: 30, 4.5, 100,000."""
    return f"{x:,.0f}" if x >= 100 else f"{x:.3g}"
