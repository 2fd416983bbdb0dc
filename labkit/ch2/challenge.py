"""The class challenge's method record: a student's own joint-path method (``challenge.py``: the
rules are in ``exercises/challenge.py``'s docstring) as a Ch. 2 method, integrated like PGV, WPV and
ACC (:func:`labkit.ch2.plan.joint_path_for`). :func:`record` makes its (unregistered) record,
:func:`joint_path` integrates it on one path from one q0. It runs in the grader's sandboxed child
(driver ``labkit:challenge``), so it imports nothing of ``labkit.grading``; the parent checks the
joint path again (:mod:`labkit.grading.challenge`).

Example:
    >>> import types, numpy as np
    >>> m = types.SimpleNamespace(ORDER=1, PARAMS={},
    ...     joint_step=lambda robot, s, q, qp, x, xp, xpp: np.linalg.pinv(robot.J(q)) @ xp)
    >>> from labkit.model.robot import load
    >>> r = load("planar3r")
    >>> q0 = np.array([0.3, 0.9, 0.6])
    >>> x0 = r.fk(q0)
    >>> out = joint_path(m, r, {"type": "line", "p0": x0.tolist(), "p1": (x0 + [0.1, 0.0]).tolist()}, q0, 0.01)
    >>> out["q"].shape, bool(np.linalg.norm(r.fk(out["q"][-1]) - x0 - [0.1, 0.0]) < 1e-6)
    ((101, 3), True)
"""
from __future__ import annotations

import math
import types
from dataclasses import dataclass

import numpy as np

from labkit.errors import DivergenceError, InputError, LabkitError, SingularityError, WorkspaceError
from labkit.methods import Method

#: the challenge file's name in a submission (without .py)
STEP = "challenge"
#: what a challenge file's PARAMS may hold at most (its own parameters, not data)
MAX_PARAMS = 64


@dataclass(frozen=True)
class ChallengeParams:
    """No parameters of labkit's own: the student's are ``PARAMS`` of the challenge file."""


def contract(module) -> tuple:
    """(order, step, initial_velocity or None, params) of a challenge module, or an InputError saying what it lacks."""
    order = getattr(module, "ORDER", 1)
    if isinstance(order, bool) or order not in (1, 2):
        raise InputError(f"challenge.py: ORDER = {order!r}; set ORDER = 1 (joint_step returns q') or 2 (it returns q'')")
    step = getattr(module, "joint_step", None)
    if not callable(step):
        raise InputError("challenge.py has no function joint_step(robot, s, q, qp, x, xp, xpp, **PARAMS); "
                         "start from the baseline in exercises/challenge.py")
    qp0 = getattr(module, "initial_velocity", None)
    if order == 2 and not callable(qp0):
        raise InputError("challenge.py: ORDER = 2 needs a function initial_velocity(robot, q0, xp0, **PARAMS) "
                         "returning q'(0)")
    params = getattr(module, "PARAMS", {})
    if params is None:
        params = {}
    if not isinstance(params, dict) or len(params) > MAX_PARAMS or not all(isinstance(k, str) for k in params):
        raise InputError(f"challenge.py: PARAMS must be a dict of at most {MAX_PARAMS} parameter names (str) to "
                         f"values, got {type(params).__name__}")
    return int(order), step, (qp0 if order == 2 else None), dict(params)


def _build(impl, robot, path, p: ChallengeParams):
    """The Scheme of ``impl.challenge``: its step with x, x', x'' at s (ACC's (2.24) terms) and its PARAMS."""
    from labkit.ch2.methods import Scheme

    order, step, qp0, params = contract(impl.challenge)
    x, xp, xpp = path.x, path.xp, path.xpp
    if order == 1:
        return Scheme(1, lambda s, q: step(robot, s, q, None, x(s), xp(s), xpp(s), **params))
    return Scheme(2, lambda s, q, qp: step(robot, s, q, qp, x(s), xp(s), xpp(s), **params),
                  lambda q0: np.asarray(qp0(robot, q0, np.asarray(xp(0.0), float), **params), float))


def record(scheme: int = 1, label: str = "YOU", colour: str = "#9467bd") -> Method:
    """The method record of a challenge file of ORDER ``scheme`` (``build`` reaches ``impl.challenge``)."""
    return Method(name="challenge", label=label, chapter=2, order=99, colour=colour, style="-",
                  title="a student's own joint-path method (the class challenge)", equations="(2.1), (2.10)",
                  step=STEP, functions=(f"{STEP}.joint_step",), params=ChallengeParams, build=_build,
                  traits={"scheme": scheme, "q_gamma": False, "task_pd": ""})


def joint_path(module, robot, spec: dict, q0, ds: float) -> dict:
    """{"s", "q"}: the challenge ``module``'s joint path along ``spec`` from ``q0``, under the integrator's checks."""
    from labkit.ch2.plan import joint_path_for
    from labkit.paths.geometry import from_spec

    if not (isinstance(ds, float) and math.isfinite(ds) and 0 < ds <= 0.1):
        raise InputError(f"ds = {ds!r}: expected a number in (0, 0.1]")
    path = from_spec(spec)
    impl = types.SimpleNamespace(challenge=module)
    order = contract(module)[0]  # a file that breaks the contract is refused here, in one line
    try:
        s, q = joint_path_for(impl, robot, path, np.asarray(q0, float), record(order), ChallengeParams(), ds,
                              samples=True)  # the samples only: no spline, so no toppra (and pyplot) here
    except (WorkspaceError, DivergenceError, SingularityError) as e:
        raise JointPathError(short(e)) from None
    return {"s": np.asarray(s, float), "q": np.asarray(q, float)}


def in_mm(x: float, bound: float) -> str:
    """``x`` m in mm, with as many digits as it takes for a distance over ``bound`` not to read as it.

    Example:
        >>> in_mm(0.0021, 1e-3), in_mm(0.00100004, 1e-3), in_mm(0.0004, 1e-3)
        ('2.1', '1.00004', '0.4')
    """
    for d in range(1, 10):
        text = f"{1000 * x:.{d}f}"
        if x <= bound or float(text) > 1000 * bound:
            break
    return text


class JointPathError(LabkitError):
    """The student's joint path stopped: where and why, in a few words (:func:`short`)."""


def short(e: LabkitError) -> str:
    """Where and why a joint path stopped, from the error's fields (in one line a path).

    Example:
        >>> short(WorkspaceError("x", s=0.25, error=0.0021, singular=False))
        'leaves the path at s = 0.250: the task point is 2.1 mm from x(s) (at most 1 mm)'
    """
    from labkit.ch2.plan import TRACKING_TOL

    s = getattr(e, "s", None)
    at = f" at s = {float(s):.3f}" if s is not None else ""
    if isinstance(e, WorkspaceError) and not e.singular and e.error is not None:
        return (f"leaves the path{at}: the task point is {in_mm(float(e.error), TRACKING_TOL)} mm from x(s) (at most "
                f"{1000 * TRACKING_TOL:g} mm)")
    if isinstance(e, (SingularityError, WorkspaceError)):
        return f"becomes singular{at} (J lost rank)"
    return f"diverges{at}: the step returned NaN or inf"


__all__ = ["STEP", "ChallengeParams", "JointPathError", "contract", "record", "joint_path", "short", "in_mm"]
