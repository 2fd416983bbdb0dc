"""The valid values of the name options (``--robot``, ``--method``, ``--task``, ``--plant``,
``--controller``), read from labkit's registries, for shell completion
(``labkit --install-completion``). Matching is case-insensitive, as the registries' look-up is."""
from __future__ import annotations

from labkit import methods
from labkit import tasks as T
from labkit.model import robot as R


def _match(values, incomplete: str) -> list[str]:
    low = (incomplete or "").lower()
    return [v for v in values if v.lower().startswith(low)]


def robots(incomplete: str = "") -> list[str]:
    return _match(R.names(), incomplete)


def ch2_methods(incomplete: str = "") -> list[str]:
    return _match(methods.names(2), incomplete)


def ch3_methods(incomplete: str = "") -> list[str]:
    return _match([*methods.names(3), "all"], incomplete)


def _tasks(chapter: int, ctx, incomplete: str) -> list[str]:
    robot = (getattr(ctx, "params", None) or {}).get("robot")
    names = T.names(robot if robot in T.robots(chapter) else None, chapter)
    return _match(sorted(set(names)) + ["list"], incomplete)


def ch2_tasks(ctx=None, incomplete: str = "") -> list[str]:
    """The named Ch. 2 tasks of the robot given so far on the command line (every robot's otherwise)."""
    return _tasks(2, ctx, incomplete)


def ch3_tasks(ctx=None, incomplete: str = "") -> list[str]:
    return _tasks(3, ctx, incomplete)


def plants(incomplete: str = "") -> list[str]:
    from labkit.ch3.loop import PLANTS

    return _match(PLANTS, incomplete)


def controllers(incomplete: str = "") -> list[str]:
    from labkit.ch2.execute import CONTROLLERS

    return _match(CONTROLLERS, incomplete)
