"""The thesis' experiments by name (``labkit reproduce NAME``), each with the thesis' own numbers.

A scenario is a function ``fn(full: bool, out: Path | None) -> dict`` registered with
:func:`scenario`. It returns ``{"scenario": name, "rows": [dict, ...], "columns": [...],
"notes": [str, ...]}``: rows hold our numbers beside the thesis' (key ``thesis_*``), notes say
where and why they cannot match. ``full=False`` is the quick variant tests use.
"""
from __future__ import annotations

import contextlib
import contextvars
import importlib
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from labkit.errors import UnknownNameError


@dataclass
class Scenario:
    name: str
    title: str
    fn: Callable
    #: ``labkit reproduce NAME --tuned``: ``tuned(full, out, budget)``, every method tuned alike
    #: (labkit.study.tables); None where the scenario has no such variant
    tuned: Optional[Callable] = None


SCENARIOS: dict[str, Scenario] = {}
# modules that register scenarios; imported on first use so the CLI starts fast
_PROVIDERS = ["labkit.scenarios.ch2", "labkit.scenarios.ch3", "labkit.scenarios.collocation",
              "labkit.scenarios.execute"]


def scenario(name: str, title: str):
    def deco(fn):
        SCENARIOS[name] = Scenario(name, title, fn)
        return fn
    return deco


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


def tuned_variant(name: str):
    """Register ``fn(full, out, budget)`` as the ``--tuned`` variant of scenario ``name``."""
    def deco(fn):
        SCENARIOS[name].tuned = fn
        return fn
    return deco


def all_scenarios() -> dict[str, Scenario]:
    for mod in _PROVIDERS:
        importlib.import_module(mod)
    return SCENARIOS


def get(name: str) -> Scenario:
    sc = all_scenarios()
    key = str(name).strip().lower()  # names are matched without regard to case, as everywhere
    if key not in sc:
        raise UnknownNameError("scenario", name, sc)
    return sc[key]
