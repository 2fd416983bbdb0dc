"""One plan's settings as data (:class:`Problem`, what plan() gets, pickled to a worker) and :func:`evaluate`,
one point's plan as one row; a row holds only what the plan determines (no wall times), the same anywhere.

Example:
    >>> p = Problem(robot="planar3r", method="wpv", task="line", ds=0.01, grid=100)
    >>> row = evaluate(p, {"gamma": 0.0}, index=0)
    >>> row["status"], round(row["tf"], 2), row["point"]
    ('ok', 0.61, {'gamma': 0.0})
    >>> bad = evaluate(p, {"gamma": 0.0, "gamma_mode": "elementwise"}, index=1)
    >>> bad["status"], bad["cause"]
    ('failed', 'q_gamma')
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Optional

import numpy as np

from labkit import methods
from labkit.ch2 import tasks as plan_tasks
from labkit.ch2.limits import beyond, has_ranges
from labkit.ch2.plan import check_run_options, plan
from labkit.errors import InputError, LabkitError, UnknownNameError
from labkit.model.robot import load
from labkit.model.robotfile import load_robot_file
from labkit.outputs import jsonable
from labkit.study import causes
from labkit.study.axes import LIMIT_AXES
from labkit.study.explain import bound_shares

#: a row's message is cut to this many characters (a table cell, not a log)
MESSAGE_LIMIT = 300


def robot_file_of(robot, given=None) -> Optional[str]:
    """The workers' robot file, absolute: ``given``, else the file a Robot came from, else None (loaded by name)."""
    if given is None and not isinstance(robot, str):
        given = robot.spec.source_file or None
    return str(Path(given).expanduser().resolve()) if given else None


@dataclass(frozen=True)
class Problem:
    """What one plan needs besides the point's values (see the module docstring)."""

    robot: str = "planar3r"  #: registry name (or the robot file's robot name, with ``robot_file``)
    method: str = "acc"
    task: Optional[str] = "line"
    path: Any = None  #: a labkit.paths object (a task file's path) instead of the task's
    q0: Optional[tuple] = None
    params: dict = field(default_factory=dict)  #: fixed method parameters
    robot_file: Optional[str] = None  #: a robot TOML file, read by each worker (must be readable there)
    impl: str = "solutions"
    q0_policy: str = "keep"
    auto_q0: bool = False
    tau_scale: float = 1.0
    qd_scale: float = 1.0
    velocity_limits: Optional[bool] = None
    ds: float = 0.001
    grid: int = 1000
    task_defaults: bool = True
    q0_delta1: Optional[float] = None
    q0_damping: Optional[float] = None
    q0_tmax: Optional[float] = None  # the fields from task on, but params and robot_file: PLAN_KEYS

    @classmethod
    def from_plan_kwargs(cls, kwargs: dict, robot_file=None) -> "Problem":
        """The problem of the keywords ``labkit plan`` would call plan() with (labkit.cli.plan.plan_request)."""
        kw = dict(kwargs)
        rob = kw.pop("robot")
        method = kw.pop("method")
        own = {k: kw.pop(k) for k in list(kw) if k in PLAN_KEYS}
        if own.get("q0") is not None:
            own["q0"] = tuple(float(v) for v in np.asarray(own["q0"], float))
        name = rob if isinstance(rob, str) else rob.name
        return cls(robot=name, method=str(method), params=dict(kw), robot_file=robot_file_of(rob, robot_file),
                   **own)

    @property
    def record(self):
        return methods.get(self.method)

    def load_robot(self):
        """The Robot (cached per process, so a worker loads it once)."""
        return load_robot_file(self.robot_file) if self.robot_file else load(self.robot)

    def base_params(self):
        """The parameters a point starts from (checked): the thesis values (``task_defaults``), then the fixed."""
        out: dict = {}
        if self.path is None and self.task is not None and self.task_defaults:
            out.update(plan_tasks.get(self.load_robot().name, self.task).params.get(self.record.name, {}))
        out.update({k: v for k, v in self.params.items() if v is not None})
        return self.record.make_params(out)

    def with_point(self, point: dict) -> "Problem":
        """This problem with the point's values in place: limit fractions as such, the rest as method parameters."""
        lim = {k: float(v) for k, v in point.items() if k in LIMIT_AXES}
        return replace(self, params={**self.params, **{k: v for k, v in point.items() if k not in LIMIT_AXES}}, **lim)

    def plan(self, point: Optional[dict] = None):
        """The plan (a labkit.ch2.plan.PlanResult) of this problem at ``point``."""
        p = self.with_point(point or {})
        kw = {k: getattr(p, k) for k in PLAN_KEYS}
        if kw["q0"] is not None:
            kw["q0"] = np.asarray(kw["q0"], float)
        return plan(p.load_robot(), method=p.method, **{**kw, **p.params})

    def check(self) -> None:
        """Refuse, before any run, what fails at every point: unknown names, a fixed parameter, Δs, grid or fraction."""
        if str(self.method).strip().lower() not in methods.names(2):
            raise UnknownNameError("method", self.method, methods.names(2))
        self.load_robot()
        self.base_params()
        check_run_options(self.ds, self.grid, self.tau_scale, self.qd_scale)

    def describe(self) -> dict:
        """The problem as plain data (JSON): what a resumed sweep must match, what a table says."""
        out = {"robot": self.robot, "robot_file": self.robot_file, "method": self.method, "task": self.task,
               "path": None if self.path is None else (jsonable(self.path.to_spec()) if callable(
                   getattr(self.path, "to_spec", None)) else repr(self.path)),
               "q0": None if self.q0 is None else list(self.q0), "params": jsonable(self.params)}
        out.update({k: jsonable(getattr(self, k)) for k in PLAN_KEYS if k not in ("task", "path", "q0")})
        return out


#: the plan() keywords a Problem carries besides robot, method and the method parameters
PLAN_KEYS = tuple(f.name for f in fields(Problem) if f.name not in ("robot", "method", "params", "robot_file"))


def evaluate(problem: Problem, point: dict, index: Optional[int] = None) -> dict:
    """Plan ``problem`` at ``point``; the row: ``index``, ``point``, ``status``, ``tf`` or None, ``cause``, ``message``,
    where it failed (``s``, ``joint``, ``bound``); for a plan path length, max |τ|/τ_max and |q̇|/q̇_max, final
    task error, excess over the joint ranges [rad] (None: none finite), :func:`~labkit.study.explain.bound_shares`."""
    row: dict = {"index": index, "point": dict(point), "status": "ok", "tf": None, "cause": None,
                 "message": "", "s": None, "joint": None, "bound": None, "joint_path_length": None,
                 "max_tau_ratio": None, "max_qd_ratio": None, "final_task_error": None, "beyond_range": None, "bound_shares": None}
    try:
        r = problem.plan(point)
    except LabkitError as e:
        if causes.of_the_run(e):
            raise
        # a Message: it reads with Python names, and the command line says it with its options
        row.update(status="failed", cause=causes.classify(e), message=e.as_message(limit=MESSAGE_LIMIT),
                   **causes.where(e))
        return row
    except (ArithmeticError, ValueError, np.linalg.LinAlgError, RuntimeError) as e:  # not raised on purpose
        row.update(status="failed", cause="error", message=f"{type(e).__name__}: {e}"[:MESSAGE_LIMIT])
        return row
    row.update(jsonable({"tf": float(r.tf), "joint_path_length": float(r.jpath.length),
                         "max_tau_ratio": float(r.topp.max_tau_ratio), "max_qd_ratio": float(r.topp.max_qd_ratio),
                         "final_task_error": float(r.final_task_error)}),
               beyond_range=beyond(r.q_limit_violations) if has_ranges(r.robot) else None,
               bound_shares=bound_shares(r.topp))
    if row["tf"] is None:
        row.update(status="failed", cause="error", message="t_f is not finite")
    return row


def velocity_limits_on(problem: Problem) -> bool:
    """Whether the plans impose |q̇| ≤ q̇_max: as given, else the named task's setting, else on."""
    if problem.velocity_limits is not None:
        return bool(problem.velocity_limits)
    if problem.path is None and problem.task is not None:
        return bool(plan_tasks.get(problem.load_robot().name, problem.task).velocity_limits)
    return True


def check_point(problem: Problem, point: dict) -> None:
    """Refuse a point whose limit axis has no effect (``qd_scale`` without velocity limits)."""
    if "qd_scale" in point and not velocity_limits_on(problem):
        raise InputError("a qd_scale axis has no effect without velocity limits (the run imposes |τ| only)",
                         name="qd_scale", value=point["qd_scale"], expected="velocity limits on")
