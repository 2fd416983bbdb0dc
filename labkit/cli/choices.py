"""The valid values of the name options (``--robot``, ``--method``, ``--task``, ``--plant``,
``--controller``), read from labkit's registries, for shell completion
(``labkit --install-completion``). Matching is case-insensitive, as the registries' look-up is."""
from __future__ import annotations

import importlib

from labkit import methods
from labkit import tasks as T
from labkit.model import robot as R


def _names(values):
    """A completion callback: the names ``values(params)`` gives (``params``: the options given so far on the
    command line) that begin with what is typed."""
    def complete(ctx=None, incomplete: str = "") -> list[str]:
        low = (incomplete or "").lower()
        return [v for v in values(getattr(ctx, "params", None) or {}) if v.lower().startswith(low)]

    return complete


def _tasks(chapter: int):
    """The named tasks of the chapter, of the robot given so far (every robot's otherwise), and 'list'."""
    def names(params) -> list[str]:
        robot = params.get("robot")
        return sorted(set(T.names(robot if robot in T.robots(chapter) else None, chapter))) + ["list"]

    return names


robots = _names(lambda _: R.names())
ch2_methods = _names(lambda _: methods.names(2))
ch3_methods = _names(lambda _: [*methods.names(3), "all"])
ch2_tasks, ch3_tasks = _names(_tasks(2)), _names(_tasks(3))
plants = _names(lambda _: importlib.import_module("labkit.ch3.loop").PLANTS)
controllers = _names(lambda _: importlib.import_module("labkit.ch2.execute").CONTROLLERS)
