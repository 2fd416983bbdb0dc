"""The thesis' experiments by name (``labkit reproduce NAME``), each with the thesis' own numbers. A scenario
``fn(full, out) -> dict`` (:func:`scenario`) returns ``{"scenario", "rows", "columns", "notes"}``: rows hold
ours beside the thesis' (``thesis_*``), notes say where and why they cannot match; ``full=False`` is quick."""
from __future__ import annotations

import contextlib
import contextvars
import functools
import math
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from labkit.registry import Registry


@dataclass
class Scenario:
    name: str
    title: str
    fn: Callable
    #: ``labkit reproduce NAME --tuned``: ``tuned(full, out, budget)``, every method tuned alike
    #: (labkit.study.tables); None where the scenario has no such variant
    tuned: Optional[Callable] = None


#: filled by the chapters' modules on first use, so the CLI starts fast
SCENARIOS: Registry[Scenario] = Registry("scenario", providers=(
    "labkit.scenarios.ch2", "labkit.scenarios.ch3", "labkit.scenarios.collocation", "labkit.scenarios.execute"))


def scenario(name: str, title: str, aliases: tuple = ()):
    """Register ``fn(full, out)`` as ``name``; ``aliases``: figures the same run draws (fig-2.18 runs fig-2.16)."""
    def deco(fn):
        SCENARIOS.add(name, Scenario(name, title, _titled(fn)), aliases)
        return fn
    return deco


def _titled(fn):
    """``fn(full, out, ...)`` whose figures say "quick" when not ``full`` (a coarse figure must not pass as thesis')."""
    @functools.wraps(fn)
    def run(full, *args, **kw):
        from labkit.figures.labels import variant

        with variant(None if full else "quick"):
            return fn(full, *args, **kw)
    return run


# whoever watches the run (labkit.report.run.Progress); None: nobody, steps() only iterates
_watcher: contextvars.ContextVar = contextvars.ContextVar("labkit_scenario_progress", default=None)


@contextlib.contextmanager
def reporting(progress):
    """Within this block, :func:`steps` inside scenarios reports to ``progress``."""
    token = _watcher.set(progress)
    try:
        yield
    finally:
        _watcher.reset(token)


def steps(items: Iterable, label: str):
    """Iterate ``items`` (a scenario's long loop: its rows, grid points, preview windows) and tell
    the run's progress about each one; plain iteration when nobody watches.

    Example:
        >>> list(steps([1, 2, 3], "rows"))
        [1, 2, 3]
    """
    items = list(items)
    watcher = _watcher.get()
    if watcher is None:
        yield from items
        return
    watcher.steps_start(label, len(items))
    try:
        for x in items:
            yield x
            watcher.step()
    finally:
        watcher.steps_end()


def tuned_variant(name: str, tasks: int):
    """Register ``fn(full, out, budget)`` as the ``--tuned`` variant of scenario ``name``, tuning on ``tasks`` tasks."""
    def deco(fn):
        fn.tasks = tasks  # what labkit reproduce --tuned says of the work before it starts
        SCENARIOS.get(name).tuned = _titled(fn)
        return fn
    return deco


def all_scenarios() -> dict[str, Scenario]:
    """Every distinct experiment, by name (an alias is not listed again), in the thesis' order:
    chapter, its tables, then its figures, by number (table-2.3 before table-2.10).

    Example:
        >>> list(all_scenarios())[:3]
        ['table-2.1', 'table-2.3', 'table-2.4']
    """
    def order(item):  # "table-2.3" -> (2, False, [3]): chapter, figures after tables, number
        kind, _, number = item[0].partition("-")
        parts = number.split(".")
        if not all(x.isdigit() for x in parts):  # a name that is no thesis number: last, by name
            return math.inf, True, [], item[0]
        return int(parts[0]), kind != "table", [int(x) for x in parts[1:]], ""
    return dict(sorted(SCENARIOS.items(), key=order))


def get(name: str) -> Scenario:
    return SCENARIOS.get(name)
