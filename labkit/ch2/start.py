"""Where a Ch. 2 motion starts. The thesis' 3R task starts from q0 = (π/4, π/4, π/4), 7.1 mm off
x(0); its UR10 and LWR tasks from a q0 found with (2.29). So ``q0_policy`` is ``keep`` (the initial
task error is reported; ACC's PD term pulls it in), ``shift`` (the path translated to x(0) = f(q0))
or ``project`` (q0 moved onto x(0) and optimized in the null space by (2.29),
``ex04_acc.initial_configuration``). Refused first: a q0 of the wrong length or with |q0_i| >
:data:`Q_ABS_MAX`, and (``keep``) f(q0) farther than :data:`FAR_START` from x(0).
"""
from __future__ import annotations

import numpy as np

from labkit import budget
from labkit.errors import DivergenceError, InfeasibleError, InputError, LabkitError, Message, Param
#: |q0_i| and ‖f(q0) − x(0)‖ beyond these are refused, by both chapters
from labkit.tasks import FAR_START, Q_ABS_MAX
from labkit.schema import Number

#: the start policies, as ``plan(q0_policy=...)`` takes them
Q0_POLICIES = ("keep", "shift", "project")
#: offsets of f(q0) from x(0) below this [m] get no note (round-off of a q0 printed to 4 digits)
NOTE_OFFSET = 1e-4
#: δ1, D = d·I, Kp, Kd, t_max [s] of (2.29) in the time domain (semi-implicit Euler at 1 ms until ‖q̇‖ <
#: 1e-3, or t_max) unless task or caller set them; D = 10·I settles the UR10 and LWR tasks
AUTO_Q0 = {"delta1": 1.0, "damping": 10.0, "kp": 100.0, "kd": 20.0, "t_max": 20.0}
#: the time step of (2.29) [s] (its cost: t_max / AUTO_Q0_DT steps, see labkit.budget)
AUTO_Q0_DT = 1e-3
#: plan()'s keywords for (2.29) -> the keys of AUTO_Q0
Q0_KEYWORDS = {"q0_delta1": "delta1", "q0_damping": "damping", "q0_tmax": "t_max"}
#: ex04_acc.initial_configuration's arguments -> plan()'s keywords (an error it raises speaks of these)
Q0_ARG_NAMES = {"delta1": "q0_delta1", "D": "q0_damping", "t_max": "q0_tmax", "mode": "gamma_mode"}


class Shifted:
    """A path translated by ``offset`` (``q0_policy="shift"``)."""

    def __init__(self, path, offset):
        self._p, self._o = path, np.asarray(offset, float)

    def __getattr__(self, k):
        return getattr(self._p, k)

    def x(self, s):
        return np.asarray(self._p.x(s), float) + self._o


def check_q0(robot, q0, what: str = "q0") -> np.ndarray:
    """q0 as a checked array: the robot's length, finite, and |q0_i| ≤ :data:`Q_ABS_MAX` rad.

    Example:
        >>> from labkit.model.robot import load
        >>> try:
        ...     check_q0(load("planar3r"), [2.0 ** 1000, 1, 1])
        ... except InputError as e:
        ...     print(str(e).split(";")[0])
        q0 = [1.07e+301, 1, 1]: joint 1 is beyond ±1000 rad
    """
    q = robot.check_q(q0, what)
    big = np.flatnonzero(np.abs(q) > Q_ABS_MAX)
    if big.size:
        several = big.size > 1
        shown = "[" + ", ".join(f"{v:.3g}" for v in q) + "]"
        raise InputError((Param(what), f" = {shown}: joint{'s' if several else ''} "
                          f"{', '.join(str(i + 1) for i in big)} {'are' if several else 'is'} beyond "
                          f"±{Q_ABS_MAX:g} rad"),
                         hint=f"joint angles must lie in [−{Q_ABS_MAX:g}, {Q_ABS_MAX:g}] rad (±π covers every "
                              f"configuration of a revolute joint)",
                         name=what, value=shown, expected=f"joint angles in [−{Q_ABS_MAX:g}, {Q_ABS_MAX:g}] rad")
    return q


def check_start(robot, path, q0, e0: float, what: str = "q0") -> None:
    """Refuse a start whose f(q0) is more than :data:`FAR_START` from x(0)."""
    if e0 <= FAR_START:
        return
    x0 = np.asarray(path.x(0.0), float)
    raise InputError(
        f"f({what}) = {np.round(robot.fk(q0), 4).tolist()} m is {e0 * 100:.1f} cm from the path start "
        f"x(0) = {np.round(x0, 4).tolist()} m (more than {FAR_START * 100:g} cm): the joint path would "
        f"not follow this path",
        hint=("use ", Param("q0_policy", "shift"), " (translate the path to start at f(q0)), ",
              Param("auto_q0", True), " (move q0 onto x(0) with (2.29)), or give a q0 whose f(q0) is on x(0)"),
        name=what, expected=f"a q0 whose f(q0) is within {FAR_START * 100:g} cm of x(0)")


def start_note(method, e0: float):
    """The note (a Message) on an initial task error of ``e0`` m, none below :data:`NOTE_OFFSET`, per the scheme."""
    if e0 < NOTE_OFFSET:
        return None
    pd = method.traits.get("task_pd")
    if pd:
        carry = f"the PD term of {pd} pulls the task point onto the path"
    elif method.traits.get("scheme") == 1:
        carry = "a first-order scheme integrates x' only, so this offset is carried along the whole path"
    else:
        carry = "the scheme has no task feedback, so this offset is carried along the whole path"
    return Message((f"f(q0) is {e0 * 1000:.2f} mm from x(0): {carry} (use ", Param("q0_policy", "shift"), " or ",
                    Param("auto_q0", True), " to start on the path)"))


def check_q0_tmax(t_max) -> float:
    """The seconds (2.29) may run: > 0, within :data:`labkit.budget.AUTO_Q0_STEPS` steps of :data:`AUTO_Q0_DT`."""
    if Number(0, why="seconds of (2.29) before giving up; > 0").check(t_max, "q0_tmax") == 0.0:
        raise InputError(name="q0_tmax", value=0.0, expected="a number > 0 (seconds of (2.29) before giving up)")
    budget.check_count("q0_tmax", t_max, t_max / AUTO_Q0_DT, budget.AUTO_Q0_STEPS, f"steps of (2.29) at "
                       f"{AUTO_Q0_DT * 1000:g} ms", largest=lambda n: n * AUTO_Q0_DT, what="seconds of (2.29)")
    return float(t_max)


def resolve_q0(robot, path, q0, policy: str, impl_mod, method, p, q0_params=None):
    """(q0, path, notes) used per ``policy`` (keep | shift | project by (2.29), weighed with the method's
    Q_γ, or γ = 1); ``q0_params`` override :data:`AUTO_Q0` (delta1, damping, kp, kd, t_max)."""
    x0 = np.asarray(path.x(0.0), float)
    if policy == "keep":
        return q0, path, []
    if policy == "shift":
        off = robot.fk(q0) - x0
        return q0, Shifted(path, off), [f"path shifted by {np.round(off * 1000, 2).tolist()} mm so that "
                                        f"x(0) = f(q0)"]
    # (2.29) from q0: the null-space term optimizes k1 while the PD term pulls f(q) onto x(0)
    gamma, mode = (p.gamma, p.gamma_mode) if method.traits.get("q_gamma") else (1.0, "matrix")
    a = {**AUTO_Q0, **(q0_params or {})}
    Number(0, why="δ1 of (2.29)").check(a["delta1"], "q0_delta1")
    Number(0, why="the D = d·I of (2.29)").check(a["damping"], "q0_damping")
    check_q0_tmax(a["t_max"])
    v = np.asarray(path.xp(0.0), float)
    try:
        q = impl_mod.ex04_acc.initial_configuration(
            robot, q0, x0, v / np.linalg.norm(v), gamma, a["delta1"], a["damping"] * np.eye(robot.dof),
            a["kp"] * np.eye(robot.m), a["kd"] * np.eye(robot.m), t_max=a["t_max"], mode=mode)
    except (InfeasibleError, DivergenceError) as e:
        e.rename(Q0_ARG_NAMES)
        if isinstance(e, InfeasibleError):
            hint = ("raise ", Param("q0_damping"), " or ", Param("q0_tmax"), ", or lower ", Param("q0_delta1"))
        else:
            hint = ("lower ", Param("q0_delta1"), " or raise ", Param("q0_damping"))
        raise type(e)((Param("auto_q0", True), ": ", e, " (now ", Param("q0_delta1", a["delta1"]), ", ",
                       Param("q0_damping", a["damping"]), " (the D of (2.29)), ", Param("q0_tmax", a["t_max"]),
                       " s)"), hint=hint, **e.fields()) from None
    except LabkitError as e:
        raise e.rename(Q0_ARG_NAMES)
    q = np.asarray(q, float)
    return q, path, [f"q0 found with (2.29) from {np.round(q0, 4).tolist()}: {np.round(q, 4).tolist()} "
                     f"(γ = {gamma:g}, δ1 = {a['delta1']:g}, D = {a['damping']:g}·I, Kp = {a['kp']:g}·I, "
                     f"Kd = {a['kd']:g}·I, t_max = {a['t_max']:g} s, time domain)"]
