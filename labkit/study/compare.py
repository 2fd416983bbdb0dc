"""``labkit compare``: Fig. 2.3's procedure for any start and goal: the minimum-time motion (2.31) from q0 at
rest to x_f (2.32)/(2.34) or q_f (2.35) by collocation, TOPP on its joint path ("exactly equal"), its
Cartesian path (a spline through f(q*(t_k))), and each method along it from q0, as given or tuned, with its
t_f over the optimum and what explains it; Table 2.2's tasks by name (:data:`THESIS_TASKS`).

Example:
    >>> r = compare("planar3r", q0=[1.1781, 0.7854, -0.7854], xf=[-0.4, 0.8], methods=("pgv",), N=20, ds=0.01,
    ...             grid=100)
    >>> row = r.rows()[0]
    >>> row["method"], row["tf"] > r.colloc.tf, row["over_optimum_%"] > 0
    ('PGV', True, True)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from labkit import methods as M
from labkit import thesis
from labkit.ch2.plan import check_run_options
from labkit.errors import InputError, LabkitError, Param, UnknownNameError, WorkspaceError
from labkit.model.robot import load
from labkit.scenarios.ch2 import ordering
from labkit.study import causes
from labkit.study.explain import explain
from labkit.study.problem import Problem, robot_file_of
from labkit.study.runner import DEFAULT_TIMEOUT, Pool, borrowed
from labkit.study.tune import check_budget
from labkit.study.tune import tune as tune_method

#: Table 2.2's tasks by the names ``labkit compare --task`` takes (with Table 2.3's parameters)
THESIS_TASKS = {f"task{k[-1]}": k for k in thesis.TABLE_2_3["tasks"]}
#: the collocation and two-step settings of ``labkit reproduce table-2.3`` (full and --quick)
SETTINGS = {"full": {"N": 100, "scheme": "trapezoidal", "ds": 0.001, "grid": 1000},
            "quick": {"N": 20, "scheme": "trapezoidal", "ds": 0.002, "grid": 300}}


def thesis_task(name: str) -> dict:
    """Table 2.2's task ``name`` ('1', 'task1', 'Task 1'): q0, x_f, Table 2.3's t_f and parameters."""
    key = str(name).strip().lower().replace(" ", "").replace("_", "")
    key = key if key.startswith("task") else f"task{key}"
    if key not in THESIS_TASKS:
        raise UnknownNameError("Table 2.2 task", name, list(THESIS_TASKS), plural="Table 2.2 tasks")
    return dict(thesis.TABLE_2_3["tasks"][THESIS_TASKS[key]], name=THESIS_TASKS[key])


@dataclass
class MethodRun:
    """One method on the optimum's path: parameters, plan (None: then ``error``, ``cause``), the tuning run if tuned."""

    method: str
    params: dict
    result: object = None
    error: str = ""
    cause: Optional[str] = None
    tuned: object = None
    explain: dict = field(default_factory=dict)

    @property
    def record(self):
        return M.get(self.method)

    @property
    def tf(self) -> Optional[float]:
        return None if self.result is None else float(self.result.tf)


@dataclass
class CompareResult:
    """The outcome: robot, q0, goal, the collocation optimum, TOPP on its joint path, the path, a MethodRun each."""

    robot: object
    q0: np.ndarray
    goal: dict
    colloc: object
    topp_on_path: dict
    path: object
    runs: list
    settings: dict
    name: str = ""
    notes: list = field(default_factory=list)

    def rows(self) -> list:
        """A row per method: t_f, % over the optimum, parameters, plans used, path length, binding bound, null space."""
        out = []
        t_opt = float(self.colloc.tf)
        for run in self.runs:
            e = run.explain
            row = {"method": run.record.label, "tf": run.tf,
                   "over_optimum_%": None if run.tf is None else 100.0 * (run.tf - t_opt) / t_opt,
                   "params": run.record.used(run.record.make_params(run.params)) if run.params is not None else {},
                   "tuned": run.tuned is not None,
                   "plans": run.tuned.plans if run.tuned is not None else 1,
                   "joint_path_length": e.get("joint_path_length"), "null_space_share": e.get("null_space_share"),
                   "held_by": e.get("dominant"), "q_final": None if run.result is None else
                   np.asarray(run.result.jpath.q[-1], float).round(4).tolist(),
                   "cause": run.cause, "note": run.error}
            if run.tuned is not None:
                sp = run.tuned.spread()
                row.update(tuned_from_tf=run.tuned.start.get("tf"), at_edge=run.tuned.at_edge(),
                           spread={k: sp.get(k) for k in ("planned", "tf_min", "tf_median", "tf_max")})
            out.append(row)
        return out

    def ordering(self) -> str:
        return ordering(self.rows())

    def to_dict(self) -> dict:
        c = self.colloc
        return {"name": self.name, "robot": self.robot.name, "q0": self.q0.tolist(), "goal": self.goal,
                "collocation": {"tf": float(c.tf), "N": c.N, "scheme": c.scheme, "status": c.status,
                                "iterations": c.iterations, "q_final": np.asarray(c.q[-1]).round(4).tolist()},
                "topp_on_optimal_path": self.topp_on_path, "settings": self.settings,
                "rows": self.rows(), "ordering": self.ordering(), "notes": list(self.notes),
                "tuning": {r.method: r.tuned.to_dict() for r in self.runs if r.tuned is not None}}


def check_goal(robot, q0, xf=None, qf=None):
    """q0 and exactly one goal, checked: lengths, finite, joint limits, x_f reachable (an InputError naming xf)."""
    from labkit.ch2.collocation import ik_closest

    q0 = robot.check_q(q0, "q0")
    if (xf is None) == (qf is None):
        raise InputError(("give exactly one goal: the task position ", Param("xf"), " (2.34) or the final "
                          "configuration ", Param("qf"), " (2.35)"), name="xf", value=None,
                         expected="x_f or q_f")
    if qf is not None:
        return q0, None, robot.check_q(qf, "qf")
    xf = np.asarray(xf, float).reshape(-1)
    if xf.size != robot.m or not np.all(np.isfinite(xf)):
        raise InputError(name="xf", value=xf.tolist(), expected=f"{robot.m} finite coordinates [m] of "
                                                               f"{robot.name}'s task point")
    try:
        ik_closest(robot, q0, xf)
    except WorkspaceError:
        far = float(np.linalg.norm(xf - robot.fk(q0)))
        raise InputError((Param("xf", xf.tolist()), f" is not reachable by {robot.name} (no IK solution from q0, "
                          f"{far:.3g} m away): give a point in its workspace, or a final configuration ",
                          Param("qf")),
                         name="xf", value=xf.tolist(), expected="a position inside the workspace") from None
    return q0, xf, None


def compare(robot="planar3r", q0=None, xf=None, qf=None, methods=None, params: Optional[dict] = None,
            tune: bool = False, budget: int = 200, N: int = 100, scheme: str = "trapezoidal", ds: float = 0.001,
            grid: int = 1000, tau_scale: float = 1.0, qd_scale: float = 1.0, impl: str = "solutions",
            workers: Optional[int] = None, scheduler: Optional[str] = None, timeout: float = DEFAULT_TIMEOUT,
            pool: Optional[Pool] = None, name: str = "", progress=None,
            samples: Optional[int] = None) -> CompareResult:
    """Fig. 2.3's procedure from ``q0`` to ``xf`` or ``qf``: ``methods`` (default all), ``params`` {method: {name:
    value}}, ``tune`` within ``budget``; ``N``, ``scheme``: the collocation; ``ds``, ``grid``: the plans;
    ``samples``: the path through that many instants of the optimum, not its knots."""
    from labkit.ch2 import collocation as C

    rob = robot if hasattr(robot, "dof") else load(robot)
    names = [m.name for m in M.of_chapter(2)] if not methods else [str(m).strip().lower() for m in methods]
    for m in names:
        if m not in M.names(2):
            raise UnknownNameError("method", m, M.names(2))
    if len(set(names)) != len(names):
        raise InputError(name="methods", value=",".join(names), expected="each method once")
    params = {k.lower(): dict(v) for k, v in (params or {}).items()}
    for k, v in params.items():
        if k not in names:
            raise InputError(f"parameters given for {k}, which is not compared (methods: {', '.join(names)})",
                             name="methods", value=k, expected=", ".join(names))
        M.get(k).make_params(v)
    check_run_options(ds, grid, tau_scale, qd_scale)
    if tune:
        check_budget(budget)
    elif scheduler is not None:
        raise InputError(("the scheduler runs the tuning: add ", Param("tune"), " or drop ", Param("scheduler")),
                         name="scheduler", value=scheduler, expected="with --tune")
    q0, xf, qf = check_goal(rob, q0, xf, qf)
    # the pool first: a scheduler that does not answer is reported before the collocation runs
    with borrowed(pool, workers=workers if tune else 1, scheduler=scheduler, timeout=timeout) as pool:
        res = C.min_time_ptp(rob, q0, xf=xf, qf=qf, N=N, scheme=scheme, tau_scale=tau_scale, qd_scale=qd_scale)
        gap = C.topp_gap(rob, res, grid=grid)
        path = C.cartesian_path_of(rob, res, samples=samples)
        settings = {"N": int(N), "scheme": scheme, "ds": float(ds), "grid": int(grid), "tau_scale": float(tau_scale),
                    "qd_scale": float(qd_scale), "velocity_limits": True, "impl": impl,
                    "tune": bool(tune), "budget": int(budget) if tune else None}
        goal = {"xf": xf.tolist()} if xf is not None else {"qf": qf.tolist()}
        out = CompareResult(robot=rob, q0=q0, goal=goal, colloc=res, topp_on_path=gap, path=path, runs=[],
                            settings=settings, name=name)
        for m in names:
            out.runs.append(_run(m, Problem(robot=rob.name, robot_file=robot_file_of(rob), method=m, task=None,
                                            path=path, q0=tuple(q0), params=dict(params.get(m, {})), impl=impl,
                                            tau_scale=float(tau_scale), qd_scale=float(qd_scale),
                                            velocity_limits=True, ds=float(ds), grid=int(grid)),
                                 tune, budget, pool, progress))
    t_top = gap["tf_topp"]
    out.notes.append(f"TOPP on the optimal joint path: {t_top:.4f} s, {100 * (t_top / res.tf - 1):+.2f} % from the "
                     "collocation t_f (collocation holds the bounds at its knots only, TOPP along the whole spline)")
    return out


def _run(m: str, prob: Problem, tune: bool, budget: int, pool, progress) -> MethodRun:
    """Method ``m`` on the optimum's path (``prob``; a file robot is re-read by each worker), tuned with ``tune``."""
    run = MethodRun(method=m, params=dict(prob.params))
    point: dict = {}
    if tune:
        cb = None if progress is None else (lambda done, total, row: progress(m, done, total, row))
        run.tuned = tune_method(prob, budget=budget, pool=pool, progress=cb)
        if run.tuned.best is not None:
            point = dict(run.tuned.best["point"])
            run.params = dict(prob.params, **point)
    try:
        run.result = prob.plan(point)  # the best point planned again here, for its figures
        run.explain = explain(run.result)
    except LabkitError as e:
        if causes.of_the_run(e):
            raise
        run.error, run.cause = str(e), causes.classify(e)
    return run
