"""One registry of named tasks for both chapters (``--task``): a robot, a path as data (a task file's
``[path]``), q0, the thesis source and labkit's choices; :mod:`labkit.ch2.tasks` and :mod:`labkit.ch3.tasks`
add their settings. Both refuse f(q0) beyond :data:`FAR_START` from x(0) (:func:`check_start`) unless the
path is translated (:func:`translate_spec`).

Example:
    >>> spec = {"type": "line", "p0": [0.0, 1.0], "p1": [1.0, 1.0]}
    >>> translate_spec(spec, [0.5, -1.0])
    {'type': 'line', 'p0': [0.5, 0.0], 'p1': [1.5, 0.0]}
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from labkit.errors import InputError, Message, Param, StartOffPathError, UnknownNameError
from labkit.registry import Registry

#: f(q0) farther than this [m] from x(0) is refused (with the path and q0 kept as given): the
#: methods would start by flying the arm to the path instead of following it
FAR_START = 0.05

#: the point-valued keys of each path type (what a translation moves); the other keys are
#: directions, lengths and angles
POINT_KEYS = {"line": ("p0", "p1"), "arc": ("center", "start"), "circle": ("center", "start"),
              "ellipse": ("center",), "spline": ("points",)}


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
        from labkit.paths import from_spec

        return from_spec(dict(self.spec))

    def summary(self) -> dict:
        return {"name": self.name, "robot": self.robot, "chapter": self.chapter, "title": self.title,
                "path": dict(self.spec), "q0": list(self.q0), "source": self.source, "note": self.note,
                "thesis": dict(self.thesis)}


def translate_spec(spec: dict, offset) -> dict:
    """The path spec moved by ``offset`` (its :data:`POINT_KEYS`): what ``shift_path`` does to make x(0) = f(q0)."""
    off = np.asarray(offset, float)
    out = dict(spec)
    for k in POINT_KEYS.get(str(spec.get("type")), ()):
        if k in out:
            out[k] = (np.asarray(out[k], float) + off).tolist()
    return out


#: joint angles beyond this [rad] are refused: no arm needs more than a few turns, and fk of a
#: huge angle overflows (NaN) instead of failing clearly
Q_ABS_MAX = 1e3


def check_q0(robot, q0, name: str = "q0") -> np.ndarray:
    """``q0`` as an array of the robot's length, finite, |q0_i| ≤ :data:`Q_ABS_MAX` rad, or an InputError."""
    q = robot.check_q(q0, name)
    big = np.flatnonzero(np.abs(q) > Q_ABS_MAX)
    if big.size:
        raise InputError(name=name, value=q, expected=f"joint angles in [−{Q_ABS_MAX:g}, {Q_ABS_MAX:g}] rad "
                         f"(joint {', '.join(str(i + 1) for i in big)} beyond; ±π covers every "
                         "configuration of a revolute joint)")
    return q


#: the remedy both chapters offer for a far start: (parameter, what it does)
SHIFT_PATH = ("shift_path", "translate the path to start at f(q0)")


def check_start(robot, path, q0, name: str = "q0", remedies: tuple = (SHIFT_PATH,)) -> float:
    """‖f(q0) − x(0)‖ [m], or a :class:`~labkit.errors.StartOffPathError` beyond :data:`FAR_START`
    offering ``remedies``, (parameter, what it does) pairs.

    Example:
        >>> from labkit.model.robot import load
        >>> from labkit.paths import Line
        >>> r = load("planar3r-hs")
        >>> x = r.fk(r.home)
        >>> check_start(r, Line(x, x + [0.1, 0.0]), r.home)
        0.0
        >>> try:
        ...     check_start(r, Line(x + [0.3, 0.0], x + [0.4, 0.0]), r.home)
        ... except StartOffPathError as e:
        ...     print(round(e.distance, 3), e.remedies[0][0])
        0.3 shift_path
    """
    x0 = np.asarray(path.x(0.0), float)
    fx0 = np.asarray(robot.fk(np.asarray(q0, float)), float)
    e0 = float(np.linalg.norm(fx0 - x0))
    if e0 > FAR_START:
        raise StartOffPathError(name=name, value=np.asarray(q0, float), distance=e0, limit=FAR_START,
                                x0=x0, fx0=fx0, remedies=tuple(remedies))
    return e0


#: every task of both chapters, under "chapter:robot:name"
TASKS: Registry[Task] = Registry("task", providers=("labkit.ch2.tasks", "labkit.ch3.tasks"))


def register(task: Task) -> Task:
    return TASKS.add(f"{task.chapter}:{task.robot}:{task.name}", task)


def of_chapter(chapter: int) -> list[Task]:
    return [t for t in TASKS.values() if t.chapter == chapter]


def names(robot: Optional[str] = None, chapter: Optional[int] = None) -> list[str]:
    return [t.name.lower() for t in TASKS.values()
            if (robot is None or t.robot == robot) and (chapter is None or t.chapter == chapter)]


def robots(chapter: int) -> list[str]:
    return list(dict.fromkeys(t.robot for t in of_chapter(chapter)))


def help_text(chapter: int) -> str:
    """The chapter's tasks by robot, "planar3r: line, ...; ur10: ..." (a command's Task panel)."""
    return "; ".join(f"{r}: {', '.join(names(r, chapter))}" for r in robots(chapter))


#: the command that runs each chapter's tasks (what a message on an unknown task points to)
COMMANDS = {2: "labkit plan", 3: "labkit track"}


def elsewhere(robot: str, chapter: int) -> str:
    """Where the tasks are, for a message on one that is not: "`labkit plan` has: line, ellipse; ..."."""
    return "; ".join(f"`{cmd}` has: {', '.join(mine)}" if (mine := names(robot, ch)) else
                     f"`{cmd}` has tasks for {', '.join(robots(ch))}, none for {robot}"
                     for ch, cmd in sorted(COMMANDS.items(), key=lambda c: c[0] != chapter))


def get(robot: str, name: str, chapter: int) -> Task:
    """The task ``name`` of ``robot`` in ``chapter``, or an UnknownNameError saying where it, or the robot's tasks, are.

    Example:
        >>> try:
        ...     get("lwr4", "ellipse", 3)
        ... except UnknownNameError as e:
        ...     print(e)
        lwr4 has no Ch. 3 task 'ellipse'; `labkit track` has: line, circle, line-fit, circle-fit; `labkit plan` has: line, ellipse, line-fit, ellipse-fit
    """
    key = f"{chapter}:{robot}:{name}"
    if key in TASKS:
        return TASKS.get(key)
    if name.endswith(".toml") or "/" in name:  # a file given where a name goes
        raise UnknownNameError(f"task for {robot}", name, names(robot, chapter), plural=f"tasks for {robot}",
                               said=Message(("a task file goes in ", Param("task_file"), ", not in ", Param("task"))))
    if robot not in robots(chapter):
        raise UnknownNameError(f"robot with Ch. {chapter} tasks", robot, robots(chapter),
                               plural=f"robots with Ch. {chapter} tasks",
                               said=f"{robot} has no Ch. {chapter} task; {elsewhere(robot, chapter)}")
    raise UnknownNameError(f"task for {robot}", name, names(robot, chapter), plural=f"tasks for {robot}",
                           said=f"{robot} has no Ch. {chapter} task {name!r}; {elsewhere(robot, chapter)}")


def listing(chapter: Optional[int] = None) -> list[dict]:
    return [t.summary() for t in TASKS.values() if chapter is None or t.chapter == chapter]
