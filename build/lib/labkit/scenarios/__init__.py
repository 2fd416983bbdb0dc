"""The thesis' experiments by name (``labkit reproduce NAME``), each with the thesis' own numbers.

A scenario is a function ``fn(full: bool, out: Path | None) -> dict`` registered with
:func:`scenario`. It returns ``{"scenario": name, "rows": [dict, ...], "columns": [...],
"notes": [str, ...]}``: rows hold our numbers beside the thesis' (key ``thesis_*``), notes say
where and why they cannot match. ``full=False`` is the quick variant tests use.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable

from labkit.errors import UnknownNameError


@dataclass
class Scenario:
    name: str
    title: str
    fn: Callable


SCENARIOS: dict[str, Scenario] = {}
# modules that register scenarios; imported on first use so the CLI starts fast
_PROVIDERS = ["labkit.scenarios.ch2", "labkit.scenarios.ch3", "labkit.scenarios.collocation",
              "labkit.scenarios.execute"]


def scenario(name: str, title: str):
    def deco(fn):
        SCENARIOS[name] = Scenario(name, title, fn)
        return fn
    return deco


def all_scenarios() -> dict[str, Scenario]:
    for mod in _PROVIDERS:
        importlib.import_module(mod)
    return SCENARIOS


def get(name: str) -> Scenario:
    sc = all_scenarios()
    if name not in sc:
        raise UnknownNameError("scenario", name, sc)
    return sc[name]
