"""One registry of named tasks for both chapters (``labkit plan --task``, ``labkit track --task``).

A task is a robot, a Cartesian path given as data (the same table a TOML task file's ``[path]``
holds, :func:`labkit.paths.from_spec`), a start configuration q0, where in the thesis it comes
from, and what labkit chose where the thesis is silent. Chapter 2 tasks add the velocity-limit
setting and the thesis' best method parameters (:mod:`labkit.ch2.tasks`); Chapter 3 tasks add
the timing law and the controller gains (:mod:`labkit.ch3.tasks`). Both register here, under
the same conventions, and a task file can say everything a registered task says.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from labkit.errors import UnknownNameError


@dataclass(frozen=True)
class Task:
    """What every task has, whichever chapter runs it."""

    name: str
    robot: str
    chapter: int
    title: str  #: one line, what the thesis calls it
    spec: dict  #: path data for labkit.paths.from_spec
    q0: tuple  #: start configuration [rad]
    source: str = ""  #: the table, figure or equation of the thesis
    note: str = ""  #: labkit's choices where the thesis is silent
    thesis: dict = field(default_factory=dict)  #: the thesis' numbers for this task

    def path(self):
        """The task's Cartesian path (a labkit.paths object)."""
        from labkit.paths import from_spec

        return from_spec(dict(self.spec))

    def summary(self) -> dict:
        return {"name": self.name, "robot": self.robot, "chapter": self.chapter, "title": self.title,
                "path": dict(self.spec), "q0": list(self.q0), "source": self.source, "note": self.note,
                "thesis": dict(self.thesis)}


_TASKS: dict[tuple[int, str, str], Task] = {}
#: modules that register tasks, imported on first use
_PROVIDERS = ["labkit.ch2.tasks", "labkit.ch3.tasks"]


def _load() -> None:
    import importlib

    while _PROVIDERS:
        importlib.import_module(_PROVIDERS.pop(0))


def register(task: Task) -> Task:
    _TASKS[(task.chapter, task.robot, task.name.lower())] = task
    return task


def names(robot: Optional[str] = None, chapter: Optional[int] = None) -> list[str]:
    _load()
    return [n for (c, r, n) in _TASKS if (robot is None or r == robot) and (chapter is None or c == chapter)]


def robots(chapter: int) -> list[str]:
    _load()
    return list(dict.fromkeys(r for (c, r, _) in _TASKS if c == chapter))


def get(robot: str, name: str, chapter: int) -> Task:
    """The task ``name`` of ``robot`` in ``chapter`` (names are matched without regard to case)."""
    _load()
    key = (chapter, robot, str(name).strip().lower())
    if key in _TASKS:
        return _TASKS[key]
    if robot not in robots(chapter):
        raise UnknownNameError(f"robot with Ch. {chapter} tasks", robot, robots(chapter),
                               plural=f"robots with Ch. {chapter} tasks")
    raise UnknownNameError(f"task for {robot}", name, names(robot, chapter), plural=f"tasks for {robot}")


def listing(chapter: Optional[int] = None) -> list[dict]:
    _load()
    return [t.summary() for (c, _, _), t in _TASKS.items() if chapter is None or c == chapter]
