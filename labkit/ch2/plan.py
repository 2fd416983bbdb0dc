"""Time-optimal motion along a Cartesian path in two steps (thesis Ch. 2, Fig. 2.2): 1. a method
record of :mod:`labkit.ch2.methods` turns x(s) into a joint path q(s) (:mod:`labkit.ch2.joint_path`,
from a start of :mod:`labkit.ch2.start`); 2. TOPP (:mod:`labkit.ch2.topp`) finds the minimum time
along q(s) under the torque (2.4) and velocity (2.7)-(2.8) bounds, rest to rest.

This module only orchestrates: it reads the record, reaches the implementation through
``labkit.impl.load(impl)``, checks the options and collects a :class:`PlanResult`.

Example:
    >>> from labkit.ch2.plan import plan
    >>> r = plan("planar3r", task="line", method="wpv", gamma=0.0, ds=0.01, grid=100)
    >>> round(r.tf, 2), r.summary()["params"]
    (0.61, {'gamma': 0.0, 'gamma_mode': 'matrix'})
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from labkit import budget, methods
from labkit.ch2.limits import has_ranges, q_limit_violations, q_limit_warnings
from labkit.ch2.methods import DEFAULT_METHOD
from labkit.ch2.start import (FAR_START, NOTE_OFFSET, Q0_KEYWORDS, Q0_POLICIES, Q_ABS_MAX, check_q0,
                              check_start, resolve_q0, start_note)
from labkit.errors import InputError, LabkitError, Message, Param, SingularityError, UnknownNameError, WorkspaceError

#: the thesis' sample of s (Sec. 2.4) and TOPP grid
DEFAULT_DS = 0.001
DEFAULT_GRID = 1000
#: a task point this far from x(s) beyond the initial error: the path left the workspace or the method diverged
TRACKING_TOL = 1e-3


def times(n: int) -> str:
    """'once', 'twice', '3 times'.

    Example:
        >>> [times(n) for n in (1, 2, 3)]
        ['once', 'twice', '3 times']
    """
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


@dataclass
class PlanResult:
    robot: Any
    task: str
    method: str  #: the method's registry name (``method_record`` is the record)
    params: Any  #: the method's parameter dataclass
    path: Any
    q0: np.ndarray
    jpath: Any
    topp: Any
    tau_scale: float
    qd_scale: float
    velocity_limits: bool
    ds: float
    grid: int
    q0_policy: str
    initial_task_error: float
    final_task_error: float
    max_task_error: float
    timing: dict
    impl: str
    #: one line each (a str, or a labkit.errors.Message that names parameters)
    notes: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    #: joints whose q(s) leaves [q_min, q_max] (:func:`labkit.ch2.limits.q_limit_violations`), not imposed
    q_limit_violations: list = field(default_factory=list)
    #: one line each: q0 or q(s) outside the joint ranges
    warnings: list = field(default_factory=list)

    @property
    def tf(self) -> float:
        return float(self.topp.tf)

    @property
    def method_record(self):
        return methods.get(self.method)

    def summary(self, namer=None) -> dict:
        """The result as plain data; ``namer`` renders the parameters notes name (default: Python names)."""
        t = self.topp
        own = lambda *keys: {k: getattr(self, k) for k in keys}  # noqa: E731 - the fields as they are
        return {
            "tf": self.tf, "joint_path_length": float(self.jpath.length),
            # both against the bounds imposed: tau_scale·τ_max and qd_scale·q̇_max
            "max_tau_ratio": float(t.max_tau_ratio), "max_qd_ratio": float(t.max_qd_ratio),
            "method": self.method, "params": self.method_record.used(self.params), "robot": self.robot.name,
            **own("task", "impl"), "q0": self.q0.tolist(), "q_final": np.asarray(self.jpath.q[-1], float).tolist(),
            **own("q0_policy", "initial_task_error", "final_task_error", "max_task_error", "tau_scale", "qd_scale",
                  "velocity_limits", "ds", "grid"),
            "topp_grid": int(np.size(self.topp.grid) - 1),
            "refinements": list(getattr(self.topp, "refinements", [])), "timing_s": self.timing,
            "compiled_joint_path": bool(self.jpath.info.get("compiled")),
            "notes": [Message(n).render(namer) for n in self.notes],
            "q_limit_violations": [dict(v) for v in self.q_limit_violations],
            "has_joint_ranges": has_ranges(self.robot), "warnings": list(self.warnings),
            "figures": [str(f) for f in self.figures],
        }


def path_samples(path, n: int = 400) -> np.ndarray:
    """x(s) at ``n`` evenly spaced s in [0, 1] (for drawing the path)."""
    return np.array([np.asarray(path.x(s), float) for s in np.linspace(0.0, 1.0, n)])


# -- step 1: the joint path --------------------------------------------------------------------------
def joint_path_for(impl_mod, robot, path, q0, method, p, ds: float, compiled=None, samples: bool = False):
    """Step 1: the joint path of ``method`` (a Ch. 2 record) with parameters ``p``. A step's error is
    renamed to the method's parameters (``Method.arg_names``); a singular J becomes a WorkspaceError
    saying where. ``compiled``: a labkit.ch2.fast scheme that integrates it compiled (the readable
    right-hand side still checks the start and runs wherever the compiled one stops); ``samples``:
    (s, q) only (:func:`labkit.ch2.joint_path.integrate_first_order`)."""
    from labkit.ch2 import joint_path as JP

    q0 = np.asarray(q0, float)
    try:
        scheme = method.build(impl_mod, robot, path, p)
        if getattr(p, "joint_range", 0.0):
            from labkit.ch2.methods import with_joint_range

            scheme = with_joint_range(scheme, impl_mod, robot, p.joint_range)
        if scheme.order == 2:
            qp0 = scheme.initial_velocity(q0)
            return JP.integrate_second_order(scheme.rhs, q0, qp0, ds, path=path, robot=robot,
                                             task_tol=TRACKING_TOL, compiled=compiled, samples=samples)
        return JP.integrate_first_order(scheme.rhs, q0, ds, path=path, robot=robot, task_tol=TRACKING_TOL,
                                        compiled=compiled, samples=samples)
    except SingularityError as e:
        raise _singular(e, method, path, q0) from None
    except LabkitError as e:
        raise e.rename(method.arg_names)


def _singular(e: SingularityError, method, path, q0) -> WorkspaceError:
    """Where the joint path became singular, once, in the planner's words, from the error's fields."""
    if e.what is not None and not e.hand_written:
        why = f"{e.what} has lost row rank" + (f": smallest singular value {e.sigma_min:.3g}"
                                               if e.sigma_min is not None else "")
    else:
        why = e.render(hint=False, where=False)
    s = float(e.s) if e.s is not None else 0.0
    x = np.asarray(path.x(s), float)
    if s == 0.0:
        return WorkspaceError(
            f"q0 = {np.round(q0, 4).tolist()} is singular ({why}) at the path start x(0) = "
            f"{np.round(x, 4).tolist()} m: the {method.label} joint path cannot start there",
            hint=("give another q0 (", Param("q0"), "), or start the path away from the singularity"),
            s=0.0, q=q0, x=x, singular=True)
    q = np.asarray(e.q, float) if e.q is not None else None
    return WorkspaceError(
        f"the {method.label} joint path became singular at s = {s:.3f}"
        f"{f', q = {np.round(q, 4).tolist()}' if q is not None else ''} (path point {np.round(x, 4).tolist()} m, "
        f"{np.linalg.norm(x):.3f} m from the base; {why})",
        hint="the path leaves the workspace or crosses a singularity there; shorten or move the path, or "
             "change q0", s=s, q=q, x=x, singular=True)


def check_tracking(robot, path, jpath) -> tuple[float, float]:
    """Largest and final ‖x(s) − f(q(s))‖ (2.9)-(2.10); the largest the integrator's, checked at every sample."""
    final = float(np.linalg.norm(np.asarray(path.x(float(jpath.s[-1])), float) - robot.fk(jpath.q[-1])))
    return float(max(jpath.info["max_task_error"], final)), final


# -- the run's options -------------------------------------------------------------------------------
def robots_of_dimension(m: int) -> list[str]:
    """The registered robots whose task space is m-D."""
    from labkit.model.robot import names, spec

    return [n for n in names() if spec(n).m == m]


def check_path_dimension(robot, path) -> None:
    """An InputError (name ``robot``, naming the robots that fit) unless the path has the robot's m coordinates."""
    m = int(np.size(np.asarray(path.x(0.0), float)))
    if m == robot.m:
        return
    fits = robots_of_dimension(m)
    raise InputError((f"the path is {m}-D but {robot.name} is {robot.m}-D; pick a {m}-D robot "
                      f"({', '.join(fits) or 'none registered'}) with ", Param("robot", "NAME")),
                     name="robot", value=robot.name, expected=f"a {m}-D robot ({', '.join(fits) or 'none registered'})")


#: the smallest fraction of the limits TOPP may impose (below, the MVC's squared speeds underflow)
MIN_SCALE = 1e-3


def check_run_options(ds: float, grid: int, tau_scale: float, qd_scale: float) -> None:
    """InputError naming the parameter for a Δs, grid or limit fraction out of range or beyond :mod:`labkit.budget`."""
    if isinstance(ds, bool) or not (isinstance(ds, (int, float)) and np.isfinite(ds) and 0 < ds <= 0.1):
        raise InputError(name="ds", value=ds, expected=f"a number in (0, 0.1]: the sample of s "
                                                       f"(the thesis uses {DEFAULT_DS:g})")
    budget.check_count("ds", ds, 1.0 / ds if ds >= 1e-300 else math.inf, budget.JOINT_PATH_SAMPLES,
                       "joint-path samples", largest=lambda n: 1.0 / n, kind="min", what="a sample of s")
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or grid < 10:
        raise InputError(name="grid", value=grid, expected=f"an integer ≥ 10: the TOPP grid points (the "
                                                           f"thesis-like default is {DEFAULT_GRID})")
    budget.check_count("grid", int(grid), float(grid), budget.TOPP_GRID, "TOPP grid points",
                       largest=lambda n: math.floor(n), what="TOPP grid points")
    for key, v in (("tau_scale", tau_scale), ("qd_scale", qd_scale)):
        if isinstance(v, bool) or not (isinstance(v, (int, float)) and np.isfinite(v) and MIN_SCALE <= v <= 1):
            nominal = "τ_max" if key == "tau_scale" else "q̇_max"
            raise InputError(name=key, value=v, expected=f"a number in [{MIN_SCALE:g}, 1]: the fraction of the robot's "
                                                         f"nominal {nominal} TOPP imposes (the experiments use "
                                                         f"0.95; 1 = the nominal {nominal})")


@contextlib.contextmanager
def student_steps(impl: str, method=None):
    """An ``exercises/`` stub's NotImplementedError as the one line of :func:`labkit.impl.not_yet`."""
    try:
        yield
    except NotImplementedError as e:
        from labkit.impl import not_yet

        raise not_yet(impl, e, method) from None


# -- both steps --------------------------------------------------------------------------------------
def plan(robot="planar3r", task: Optional[str] = "line", method: str = DEFAULT_METHOD, *, path=None,
         q0=None, impl: str = "solutions", q0_policy: str = "keep", auto_q0: bool = False,
         tau_scale: float = 1.0, qd_scale: float = 1.0, velocity_limits: Optional[bool] = None,
         ds: float = DEFAULT_DS, grid: int = DEFAULT_GRID, task_defaults: bool = True,
         q0_delta1: Optional[float] = None, q0_damping: Optional[float] = None,
         q0_tmax: Optional[float] = None, fast: Optional[bool] = None, **params) -> PlanResult:
    """Run both steps (Fig. 2.2) and return a :class:`PlanResult`.

    ``method``: a Ch. 2 record's name; ``task``: a task of labkit.ch2.tasks (its path, q0, velocity-limit
    setting and, with ``task_defaults``, the thesis' best parameters fill what is not given), or give
    ``path`` and ``q0``. ``params``: the method's fields (None: the default; an unknown name: InputError).
    ``q0_delta1``, ``q0_damping`` (D = d·I), ``q0_tmax``: (2.29)'s δ1, D, t_max for ``auto_q0`` (default:
    the task's, else labkit.ch2.start.AUTO_Q0). ``fast`` (``impl="solutions"``): None runs the compiled
    joint path when built, True builds it, False runs the readable one. Refused first: |q0_i| > Q_ABS_MAX,
    and (path and q0 kept) f(q0) farther than FAR_START from x(0).
    """
    from labkit import impl as impl_loader
    from labkit.ch2 import tasks as plan_tasks
    from labkit.ch2 import topp as T
    from labkit.model.robot import load

    rob = robot if hasattr(robot, "dof") else load(robot)
    if str(method).strip().lower() not in methods.names(2):
        raise UnknownNameError("method", method, methods.names(2))
    m = methods.get(method)
    if q0_policy not in Q0_POLICIES:
        raise UnknownNameError("q0 policy", q0_policy, Q0_POLICIES)
    if auto_q0:
        q0_policy = "project"
    check_run_options(ds, grid, tau_scale, qd_scale)
    if auto_q0 and q0_tmax is not None:  # refused before the path is built
        from labkit.ch2.start import check_q0_tmax

        check_q0_tmax(q0_tmax)

    tk = None
    task_name = task if path is None else (task or "custom")
    if path is None:
        if task is None:
            raise InputError("give a task name or a path", hint=("name a task (", Param("task"),
                             ") or give a path (", Param("path"), ")"), name="task")
        tk = plan_tasks.get(rob.name, task)
        path = tk.path()
    check_path_dimension(rob, path)
    base = dict(tk.params.get(m.name, {})) if (tk is not None and task_defaults) else {}
    p = m.make_params(params, base=base)

    q0 = np.asarray(tk.q0 if (q0 is None and tk is not None) else (rob.home if q0 is None else q0), float)
    q0 = check_q0(rob, q0)
    if velocity_limits is None:
        velocity_limits = tk.velocity_limits if tk is not None else True

    imod = impl_loader.load(impl)
    notes: list = []
    q0_params = dict(tk.auto_q0_params) if tk is not None else {}
    given_q0 = {"q0_delta1": q0_delta1, "q0_damping": q0_damping, "q0_tmax": q0_tmax}
    q0_params.update({Q0_KEYWORDS[k]: v for k, v in given_q0.items() if v is not None})
    with student_steps(impl, m):
        q0_used, path_used, n0 = resolve_q0(rob, path, q0, q0_policy, imod, m, p, q0_params)
    notes += n0
    e0 = float(np.linalg.norm(np.asarray(path_used.x(0.0), float) - rob.fk(q0_used)))
    check_start(rob, path_used, q0_used, e0)
    note = start_note(m, e0)
    if note:
        notes.append(note)

    scheme = None
    if fast is not False and str(impl) == "solutions":  # numba is imported only for these
        from labkit.ch2 import fast as compiled_paths

        scheme, no_scheme = compiled_paths.for_plan(rob, path_used, m, p, impl=str(impl), fast=fast)
        if fast is True and scheme is None:
            notes.append(f"the joint path ran readable: {no_scheme}")
    # once per process (numba's cache load); timed apart so that joint_path is the integration
    t_load = scheme.load() if scheme is not None else 0.0
    t0 = time.perf_counter()
    try:
        with student_steps(impl, m):
            jp = joint_path_for(imod, rob, path_used, q0_used, m, p, ds, compiled=scheme)
    except WorkspaceError as e:
        # coarser than the thesis' Δs the RK4 error may be the cause (the UR10 circle with ACC drifts
        # over 1 mm off the path at Δs = 0.005, stays on it at 0.002: ``labkit reproduce table-2.5``)
        if ds <= DEFAULT_DS or e.singular:
            raise
        raise WorkspaceError(e, hint=(*(e.hint_parts or ()), ". At " if e.hint_parts else "At ", Param("ds", ds),
                                      " the RK4 error alone can do this: a smaller ", Param("ds"),
                                      f" (thesis: {DEFAULT_DS:g}) may help"), **e.fields()) from None
    t1 = time.perf_counter()
    if scheme is not None and not jp.info.get("compiled"):
        notes.append(f"the compiled joint path was not used ({jp.info.get('compiled_note')}); the "
                     f"readable one ran")
    max_err, final_err = check_tracking(rob, path_used, jp)
    t2 = time.perf_counter()
    res = T.solve(rob, jp, tau_scale=tau_scale, qd_scale=qd_scale, velocity_limits=velocity_limits,
                  grid=int(grid))
    t3 = time.perf_counter()
    if res.refinements:
        notes.append(f"TOPP imposes the bounds at its grid points only; the resampled trajectory "
                     f"exceeded one by more than 1 %, so it was re-solved {times(len(res.refinements))}: "
                     f"{T.refinement_text(res.refinements)}")
    timing = {"joint_path": t1 - t0, "topp": t3 - t2, "compiled_load": t_load}
    viol = q_limit_violations(rob, jp)
    return PlanResult(robot=rob, task=task_name, method=m.name, params=p, path=path_used, q0=q0_used,
                      jpath=jp, topp=res, tau_scale=float(tau_scale), qd_scale=float(qd_scale),
                      velocity_limits=bool(velocity_limits), ds=float(ds), grid=int(grid),
                      q0_policy=q0_policy, initial_task_error=e0, final_task_error=final_err,
                      max_task_error=max_err, timing=timing, impl=str(impl), notes=notes,
                      q_limit_violations=viol, warnings=q_limit_warnings(rob, q0_used, viol, getattr(p, "joint_range", 0.0)))


__all__ = ["plan", "PlanResult", "joint_path_for", "check_tracking",
           "check_path_dimension", "check_run_options", "robots_of_dimension", "student_steps", "times",
           "path_samples", "DEFAULT_DS", "DEFAULT_GRID", "TRACKING_TOL", "Q_ABS_MAX", "FAR_START", "NOTE_OFFSET"]
