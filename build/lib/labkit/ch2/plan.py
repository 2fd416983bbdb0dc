"""Time-optimal motion along a Cartesian path in two steps (thesis Ch. 2, Fig. 2.2):

1. a redundancy-resolution method turns the path x(s) into a joint path q(s): PGV (2.12) or WPV
   (2.15) integrated as first-order schemes, ACC (2.28) as a second-order one from q0 and q'0 (2.30);
2. TOPP finds the minimum time along q(s) under the torque (2.4) and velocity (2.7)-(2.8) bounds,
   rest to rest.

The methods come from the chosen implementation (``labkit.impl.load(impl)``: the reference
``solutions``, the student's ``exercises`` or a folder); this module only wires them to the path,
the integrator (labkit.ch2.joint_path) and TOPP (labkit.ch2.topp).

Conventions labkit chose where the thesis is ambiguous (see docs and ``labkit plan --help``):

* δ of PGV is the gain of (2.12) as written, per unit of s. Table 2.1's δ = 0.005 multiplies the
  gradient once per sample of Δs = 0.001, i.e. it is δ = 0.005/0.001 = 5 here
  (:func:`thesis_delta`).
* Q_γ (2.17) is a matrix function (``gamma_mode="matrix"``) as written; ``"elementwise"`` (Q.^γ)
  is the other reading.
* f(q0) ≠ x(0) (planar3r: 7.1 mm): by default the path and q0 are kept as given and the initial
  task error is reported; ``q0_policy="shift"`` translates the path to start at f(q0),
  ``"project"`` (= ``auto_q0``) moves q0 onto x(0) with (2.29).
* ACC's q'0 (2.30) uses δ = ``delta`` (default 0: the weighted minimum-norm q'0).

Example:
    >>> from labkit.ch2.plan import plan
    >>> r = plan("planar3r", task="line", method="wpv", gamma=0.0, ds=0.01, grid=100)  # doctest: +SKIP
    >>> round(r.tf, 2)  # doctest: +SKIP
    0.61
"""
from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from labkit.errors import (DivergenceError, InfeasibleError, InputError, LabkitError, SingularityError,
                     UnknownNameError, WorkspaceError)

METHODS = ("pgv", "wpv", "acc")
GAMMA_MODES = ("matrix", "elementwise")
Q0_POLICIES = ("keep", "shift", "project")

#: the thesis' sample of s (Sec. 2.4) and TOPP grid
DEFAULT_DS = 0.001
DEFAULT_GRID = 1000
#: ACC's task PD gains (2.27)-(2.28), unstated in the thesis: critically damped error dynamics
#: e'' + Kd e' + Kp e = 0 with ω = 20 per unit s, so an initial task error is down to 1e-3 of
#: itself by s ≈ 0.45 while the PD term stays small beside x'' along the rest of the path.
DEFAULT_KP = 400.0
DEFAULT_KD = 40.0
#: (2.29) in the time domain (semi-implicit Euler at 1 ms until ‖q̇‖ < 1e-3, or t_max): δ1, D = d·I,
#: Kp, Kd and t_max [s] when neither the task (``Task.auto_q0_params``) nor the caller sets them.
#: D = 10·I settles the UR10 and LWR tasks; the planar3r line also needs δ1 = 10 (its task entry)
AUTO_Q0 = {"delta1": 1.0, "damping": 10.0, "kp": 100.0, "kd": 20.0, "t_max": 20.0}
#: plan() keywords of (2.29) -> AUTO_Q0 keys, and the CLI options that set them
Q0_OPTIONS = {"q0_delta1": ("delta1", "--q0-delta1"), "q0_damping": ("damping", "--q0-damping"),
              "q0_tmax": ("t_max", "--q0-tmax")}
#: a joint path whose task point is this far from x(s) (beyond the initial error) has left the
#: workspace or the method diverged
TRACKING_TOL = 1e-3


def times(n: int) -> str:
    """'once', 'twice', '3 times'.

    Example:
        >>> [times(n) for n in (1, 2, 3)]
        ['once', 'twice', '3 times']
    """
    return {1: "once", 2: "twice"}.get(n, f"{n} times")


def thesis_delta(delta_per_step: float, ds: float = DEFAULT_DS) -> float:
    """PGV δ in labkit's units (those of (2.12)) from the thesis' per-sample δ of Table 2.1,
    which multiplies the gradient once per step of Δs: δ = δ_step / Δs.

    Example:
        >>> thesis_delta(0.005)
        5.0
    """
    return float(delta_per_step) / float(ds)


#: the method parameters plan() takes (MethodParams' fields but the method)
PARAM_NAMES = ("delta", "gamma", "gamma_mode", "delta2", "delta1_max", "damping", "kp", "kd")


@dataclass
class MethodParams:
    """The parameters of one method (only those it uses are reported)."""

    method: str
    delta: float = 0.0  # PGV (2.12); ACC: the δ of q'0 (2.30)
    gamma: float = 1.0  # WPV (2.17), ACC (2.23)
    gamma_mode: str = "matrix"
    delta2: float = 0.1  # ACC (2.25)
    delta1_max: float = 100.0  # ACC (2.25)
    damping: float = 0.5  # ACC: D = d·I (2.24)
    kp: float = DEFAULT_KP  # ACC: Kp = kp·I (2.28)
    kd: float = DEFAULT_KD  # ACC: Kd = kd·I (2.28)

    def validate(self, names=None) -> "MethodParams":
        """Refuse values out of range; ``names`` maps a field to what the user wrote (default the
        CLI option, e.g. ``--delta``; a task file's value is named by its key)."""
        names = names or {}

        def name(k):
            return names.get(k, "--" + k.replace("_", "-"))

        if self.method not in METHODS:
            raise UnknownNameError("method", self.method, METHODS)
        if self.gamma_mode not in GAMMA_MODES:
            raise UnknownNameError("gamma mode", self.gamma_mode, GAMMA_MODES)
        for k in ("delta", "gamma", "delta2", "delta1_max", "damping", "kp", "kd"):
            v = getattr(self, k)
            if not np.isfinite(v):
                raise InputError(f"{name(k)} must be a finite number, got {v}")
            if v < 0:
                raise InputError(f"{name(k)} = {v:g} is negative; the thesis requires "
                                 f"{k} ≥ 0 (gains and weights of (2.12)-(2.28) are non-negative)")
        if self.delta2 > 1:
            raise InputError(f"{name('delta2')} = {self.delta2:g}: (2.25) requires δ2 ∈ [0, 1]")
        return self


    def used(self) -> dict:
        if self.method == "pgv":
            return {"delta": self.delta}
        if self.method == "wpv":
            return {"gamma": self.gamma, "gamma_mode": self.gamma_mode}
        return {"gamma": self.gamma, "gamma_mode": self.gamma_mode, "delta2": self.delta2,
                "delta1_max": self.delta1_max, "D": f"{self.damping:g}·I", "damping": self.damping,
                "Kp": self.kp, "Kd": self.kd, "delta_qp0": self.delta}


@dataclass
class PlanResult:
    robot: Any
    task: str
    method: str
    params: MethodParams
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
    notes: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    #: joints whose q(s) leaves [q_min, q_max] (:func:`q_limit_violations`); reported, not imposed
    q_limit_violations: list = field(default_factory=list)
    #: one line each: q0 or q(s) outside the joint ranges
    warnings: list = field(default_factory=list)

    @property
    def tf(self) -> float:
        return float(self.topp.tf)

    def summary(self) -> dict:
        t = self.topp
        return {
            "tf": self.tf,
            "joint_path_length": float(self.jpath.length),
            # both against the bounds imposed: tau_scale·τ_max and qd_scale·q̇_max
            "max_tau_ratio": float(t.max_tau_ratio),
            "max_qd_ratio": float(t.max_qd_ratio),
            "method": self.method,
            "params": self.params.used(),
            "robot": self.robot.name,
            "task": self.task,
            "impl": self.impl,
            "q0": self.q0.tolist(),
            "q_final": np.asarray(self.jpath.q[-1], float).tolist(),
            "q0_policy": self.q0_policy,
            "initial_task_error": self.initial_task_error,
            "final_task_error": self.final_task_error,
            "max_task_error": self.max_task_error,
            "tau_scale": self.tau_scale,
            "qd_scale": self.qd_scale,
            "velocity_limits": self.velocity_limits,
            "ds": self.ds,
            "grid": self.grid,
            "topp_grid": int(np.size(self.topp.grid) - 1),
            "refinements": list(getattr(self.topp, "refinements", [])),
            "timing_s": self.timing,
            "notes": list(self.notes),
            "q_limit_violations": [dict(v) for v in self.q_limit_violations],
            "warnings": list(self.warnings),
            "figures": [str(f) for f in self.figures],
        }


# -- the path, seen through a few small helpers ----------------------------------------------------
def path_x(path, s):
    return np.asarray(path.x(s), float)


def path_xp(path, s):
    return np.asarray(path.xp(s), float)


def path_xpp(path, s):
    return np.asarray(path.xpp(s), float)


def path_t(path, s):
    """Unit tangent t(s) of (2.14)/(2.23)."""
    return np.asarray(_tangent_fn(path)(s), float)


def path_samples(path, n: int = 400) -> np.ndarray:
    return np.array([path_x(path, s) for s in np.linspace(0.0, 1.0, n)])


class _Shifted:
    """A path translated by ``offset`` (q0_policy="shift")."""

    def __init__(self, path, offset):
        self._p, self._o = path, np.asarray(offset, float)

    def __getattr__(self, k):
        return getattr(self._p, k)

    def x(self, s):
        return path_x(self._p, s) + self._o


# -- the two steps ---------------------------------------------------------------------------------
def _tangent_fn(path):
    """The path's unit-tangent function t(s) of (2.14)/(2.23), looked up once."""
    for name in ("t", "tangent"):
        f = getattr(path, name, None)
        if callable(f):
            return f
    return lambda s: path.xp(s) / np.linalg.norm(path.xp(s))


def method_functions(impl_mod, robot, path, p: MethodParams):
    """The right-hand side of the chosen scheme in s: f(s, q) -> q' (PGV, WPV) or
    f(s, q, q') -> q'' (ACC)."""
    mode = p.gamma_mode
    # bound once: RK4 calls these 4000 times per path (labkit.paths returns float arrays)
    x, xp, xpp = path.x, path.xp, path.xpp
    if p.method == "pgv":
        fn = impl_mod.ex02_pgv.pgv_qp

        def pgv(s, q):
            v = xp(s)  # x'(s) once: t(s) is its direction
            return fn(robot, q, v, _unit(v, s), p.delta)
        return pgv
    if p.method == "wpv":
        fn = impl_mod.ex03_wpv.wpv_qp
        return lambda s, q: fn(robot, q, xp(s), p.gamma, mode=mode)
    fn = impl_mod.ex04_acc.acc_qpp
    D = p.damping * np.eye(robot.dof)
    Kp, Kd = p.kp * np.eye(robot.m), p.kd * np.eye(robot.m)
    g, d2, d1 = p.gamma, p.delta2, p.delta1_max

    def acc(s, q, qp):
        v = xp(s)
        return fn(robot, q, qp, x(s), v, xpp(s), _unit(v, s), g, d2, d1, D, Kp, Kd, mode=mode)
    return acc


def _unit(v, s):
    """t = x'/‖x'‖ (2.14)/(2.23) from an x'(s) already evaluated (as labkit.paths' tangent)."""
    n = math.sqrt(float(v.dot(v)))
    if n < 1e-12:
        raise InputError(f"x'(s) = 0 at s = {float(s):g}: the tangent t(s) of (2.14) is undefined "
                         f"there; reparameterize the path so that it moves at every s")
    return v / n


def joint_path_for(impl_mod, robot, path, q0, p: MethodParams, ds: float):
    """Step 1: the joint path q(s) of the chosen method (a labkit.ch2.joint_path.JointPath)."""
    from labkit.ch2 import joint_path as JP

    f = method_functions(impl_mod, robot, path, p)
    where = {"s": 0.0}

    def tracked(fun):
        # remember where we are so a singular Jacobian can be reported at its s
        def g(s, *a):
            where["s"] = float(s)
            return fun(s, *a)
        return g

    try:
        if p.method == "acc":
            qp0 = impl_mod.ex04_acc.initial_pseudo_velocity(
                robot, q0, path_xp(path, 0.0), path_t(path, 0.0), p.gamma, p.delta, mode=p.gamma_mode)
            return JP.integrate_second_order(tracked(f), q0, np.asarray(qp0, float), ds, path=path,
                                             robot=robot, task_tol=TRACKING_TOL)
        return JP.integrate_first_order(tracked(f), q0, ds, path=path, robot=robot, task_tol=TRACKING_TOL)
    except SingularityError as e:
        s = where["s"]
        x = path_x(path, s)
        q, why = _singular_parts(str(e))
        if s == 0.0:
            err = WorkspaceError(
                f"q0 = {np.round(q0, 4).tolist()} is singular ({why}) at the path start x(0) = "
                f"{np.round(x, 4).tolist()} m: the {p.method.upper()} joint path cannot start there; "
                f"give another q0 (--q0), or start the path away from the singularity")
        else:
            err = WorkspaceError(
                f"the {p.method.upper()} joint path became singular at s = {s:.3f}"
                f"{f', q = {q}' if q else ''} (path point {np.round(x, 4).tolist()} m, "
                f"{np.linalg.norm(x):.3f} m from the base; {why}): the path leaves the workspace or "
                f"crosses a singularity there; shorten or move the path, or change q0")
        err.singular = True  # not an integration-error drift: no advice about --ds
        raise err from None


def _singular_parts(msg: str) -> tuple:
    """(q, what lost rank) of a SingularityError message from the integrator and the step files,
    without their own advice (the caller gives it once, in plan's words).

    Example:
        >>> _singular_parts("at s = 0.5000, q = [1.0, 0.0]: J has lost row rank: smallest "
        ...                 "singular value is 0; move the robot away or change the path")
        ('[1.0, 0.0]', 'J has lost row rank: smallest singular value is 0')
    """
    import re

    m = re.match(r"at s = [-\d.e]+, q = (\[[^\]]*\]): ", msg)
    q = m.group(1) if m else ""
    core = msg[m.end():] if m else msg
    core = re.split(r";\s*(?:move|change|pick|give|the configuration is singular)\b", core)[0]
    return q, core.strip()


def joint_path_for_ds(impl_mod, robot, path, q0, p: MethodParams, ds: float):
    """:func:`joint_path_for`; a WorkspaceError at a Δs coarser than the thesis' says that the
    integration error may be the cause (measured: the UR10 circle with ACC stays within 1 mm of
    the path at Δs ≤ 0.002 and drifts 1.1-2.0 mm away at 0.0025-0.005)."""
    try:
        return joint_path_for(impl_mod, robot, path, q0, p, ds)
    except WorkspaceError as e:
        if ds <= DEFAULT_DS or getattr(e, "singular", False):
            raise
        raise WorkspaceError(f"{e}. At --ds {ds:g} the RK4 error alone can do this: a smaller --ds "
                             f"(thesis: {DEFAULT_DS:g}) may help") from None


def check_tracking(robot, path, jpath) -> tuple[float, float]:
    """Largest and final ‖x(s) − f(q(s))‖ along the joint path. The largest is the integrator's
    own, measured at every sample while it checked the task error against ‖e(0)‖ +
    :data:`TRACKING_TOL` (a WorkspaceError there already says where the task point left the path)."""
    q1 = np.asarray(jpath.q[-1], float)
    final = float(np.linalg.norm(path_x(path, float(jpath.s[-1])) - robot.fk(q1)))
    worst = jpath.info.get("max_task_error")
    if worst is None:  # a joint path integrated without the check: measure every sample now
        q = np.asarray(jpath.q, float)
        worst = max(float(np.linalg.norm(path_x(path, float(sk)) - robot.fk(qk))) for sk, qk in zip(jpath.s, q))
    return float(max(worst, final)), final


#: why joint ranges are reported and not imposed (said in every warning about them)
Q_LIMITS_WHY = ("the thesis' Ch. 2 experiments do not impose joint position limits, so labkit "
                "reports them and does not enforce them")


def q_limit_violations(robot, jpath) -> list:
    """The joints whose samples q_i(s) leave [q_min,i, q_max,i], one dict each: joint (1-based),
    name, worst (the value farthest outside), q_min, q_max, s (where it first leaves; 0 when q0
    is already outside). Empty for joints without limits (planar arms).

    Example:
        >>> from labkit.model.robot import load
        >>> from labkit.ch2.joint_path import JointPath
        >>> r = load("lwr4"); s = np.linspace(0, 1, 11)
        >>> v = q_limit_violations(r, JointPath(s, np.outer(s, [0, 0, 0, 0, 4.0, 0])))
        >>> [(d["joint"], d["worst"], round(d["s"], 1)) for d in v]
        [(5, 4.0, 0.8)]
    """
    q = np.asarray(jpath.q, float)
    s = np.asarray(jpath.s, float)
    lo, hi = np.asarray(robot.q_min, float), np.asarray(robot.q_max, float)
    out = []
    for i in range(q.shape[1]):
        below, above = q[:, i] < lo[i], q[:, i] > hi[i]
        outside = below | above
        if not outside.any():
            continue
        excess = np.where(below, lo[i] - q[:, i], np.where(above, q[:, i] - hi[i], 0.0))
        k = int(np.argmax(excess))
        out.append({"joint": i + 1, "name": robot.active_joint_names[i], "worst": float(q[k, i]),
                    "q_min": float(lo[i]), "q_max": float(hi[i]), "s": float(s[int(np.argmax(outside))])})
    return out


def _range(lo: float, hi: float) -> str:
    return f"±{hi:.4g}" if abs(lo + hi) < 1e-9 else f"[{lo:.4g}, {hi:.4g}]"


def q_limit_warnings(robot, q0, violations) -> list:
    """The warning lines for q0 outside the joint ranges and for each joint of ``violations``."""
    q0 = np.asarray(q0, float)
    bad0 = [i for i in range(q0.size) if not robot.q_min[i] <= q0[i] <= robot.q_max[i]]
    out = []
    if bad0:
        out.append("q0 is outside the joint range: " + ", ".join(
            f"joint {i + 1} = {q0[i]:.4g} rad (range {_range(robot.q_min[i], robot.q_max[i])} rad)"
            for i in bad0))
    for v in violations:
        where = "is outside it from s = 0 (q0)" if v["s"] == 0 else f"leaves it at s = {v['s']:.3f}"
        out.append(f"joint {v['joint']} ({v['name']}) range {_range(v['q_min'], v['q_max'])} rad: q(s) {where} "
                   f"and reaches {v['worst']:.4g} rad")
    if out:  # the reason once, not on every line
        out[0] += f" ({Q_LIMITS_WHY})"
    return out


def resolve_q0(robot, path, q0, policy: str, impl_mod, p: MethodParams, q0_params=None):
    """q0 and the path actually used, per ``policy`` (keep | shift | project with (2.29));
    ``q0_params`` override :data:`AUTO_Q0` (delta1, damping, kp, kd, t_max)."""
    x0 = path_x(path, 0.0)
    if policy == "keep":
        return q0, path, []
    if policy == "shift":
        off = robot.fk(q0) - x0
        return q0, _Shifted(path, off), [f"path shifted by {np.round(off * 1000, 2).tolist()} mm so that "
                                         f"x(0) = f(q0)"]
    # (2.29) from q0: the null-space term optimizes k1 while the PD term pulls f(q) onto x(0)
    gamma = p.gamma if p.method != "pgv" else 1.0
    a = {**AUTO_Q0, **(q0_params or {})}
    for k in ("delta1", "damping", "t_max"):
        if not (np.isfinite(a[k]) and a[k] >= 0) or (k == "t_max" and a[k] <= 0):
            opt = next(o for kk, o in Q0_OPTIONS.values() if kk == k)
            raise InputError(f"{opt} = {a[k]:g}: must be a finite number {'> 0' if k == 't_max' else '≥ 0'}")
    try:
        q = impl_mod.ex04_acc.initial_configuration(
            robot, q0, x0, path_t(path, 0.0), gamma, a["delta1"], a["damping"] * np.eye(robot.dof),
            a["kp"] * np.eye(robot.m), a["kd"] * np.eye(robot.m), t_max=a["t_max"], mode=p.gamma_mode)
    except (InfeasibleError, DivergenceError) as e:
        raise type(e)(f"--auto-q0: {_q0_advice(str(e))} (now --q0-delta1 {a['delta1']:g}, "
                      f"--q0-damping {a['damping']:g} (the D of (2.29)), --q0-tmax {a['t_max']:g} s)") from None
    q = np.asarray(q, float)
    return q, path, [f"q0 found with (2.29) from {np.round(q0, 4).tolist()}: {np.round(q, 4).tolist()} "
                     f"(γ = {gamma:g}, δ1 = {a['delta1']:g}, D = {a['damping']:g}·I, Kp = {a['kp']:g}·I, "
                     f"Kd = {a['kd']:g}·I, t_max = {a['t_max']:g} s, time domain)"]


#: the advice of ex04's (2.29) in the names of ``labkit plan``'s options
_Q0_WORDS = (("raise D or t_max, or lower delta1", "raise --q0-damping or --q0-tmax, or lower --q0-delta1"),
             ("lower dt or delta1, or raise the damping D", "lower --q0-delta1 or raise --q0-damping"),
             ("t_max = ", "--q0-tmax "))


def _q0_advice(msg: str) -> str:
    for a, b in _Q0_WORDS:
        msg = msg.replace(a, b)
    return msg


def check_path_dimension(robot, path, assumed: bool = False) -> None:
    """The path must live in the robot's task space (m = 2 for the planar arms, 3 for the spatial
    ones). ``assumed``: the robot was not chosen but defaulted (the message says so)."""
    from labkit.model.robot import names, spec

    m = int(np.size(path_x(path, 0.0)))
    if m == robot.m:
        return
    fits = [n for n in names() if spec(n).m == m]
    who = robot.name + (" (the default robot: no --robot, no [robot] name)" if assumed else "")
    raise InputError(f"the path is {m}-D but {who} is {robot.m}-D; pick a {m}-D robot "
                     f"({', '.join(fits) or 'none registered'}) with --robot NAME or [robot] name = \"NAME\"")


@contextlib.contextmanager
def student_steps(impl: str):
    """Turn a step the chosen implementation has not written yet (``NotImplementedError`` from an
    ``exercises/`` stub) into an InputError naming the step, as ``labkit track`` does."""
    try:
        yield
    except NotImplementedError as e:
        what = str(e) or "a step raised NotImplementedError"
        raise InputError(f"--impl {impl}: {what} (implement it, or run with --impl solutions)") from None


#: joint angles beyond this [rad] are refused: no arm needs more than a few turns, and fk of a
#: huge angle overflows (NaN) instead of failing clearly
Q_ABS_MAX = 1e3
#: f(q0) farther than this [m] from x(0) (path and q0 kept as given) is refused: the methods would
#: plan a different motion (ACC's PD term would first fly the arm to the path)
FAR_START = 0.05
#: offsets of f(q0) from x(0) below this [m] get no note (round-off of a q0 printed to 4 digits)
NOTE_OFFSET = 1e-4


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
        raise InputError(f"{what} = [{', '.join(f'{v:.3g}' for v in q)}]: joint"
                         f"{'s' if big.size > 1 else ''} {', '.join(str(i + 1) for i in big)} "
                         f"{'are' if big.size > 1 else 'is'} beyond ±{Q_ABS_MAX:g} rad; joint angles "
                         f"must lie in [−{Q_ABS_MAX:g}, {Q_ABS_MAX:g}] rad (±π covers every "
                         f"configuration of a revolute joint)")
    return q


def check_start(robot, path, q0, e0: float, what: str = "q0") -> None:
    """Refuse a start whose f(q0) is more than :data:`FAR_START` from x(0)."""
    if e0 <= FAR_START:
        return
    x0 = path_x(path, 0.0)
    raise InputError(
        f"f({what}) = {np.round(robot.fk(q0), 4).tolist()} m is {e0 * 100:.1f} cm from the path start "
        f"x(0) = {np.round(x0, 4).tolist()} m (more than {FAR_START * 100:g} cm): the joint path would "
        f"not follow this path. Use --shift-path (translate the path to start at f(q0)), --auto-q0 "
        f"(move q0 onto x(0) with (2.29)), or give a q0 whose f(q0) is on x(0)")


def check_run_options(ds: float, grid: int, tau_scale: float, qd_scale: float, names=None):
    """Refuse a Δs, grid or limit fraction out of range; ``names`` maps tau_scale/qd_scale to what
    the user wrote (default the CLI option), e.g. a task file's [limits] key."""
    if not (np.isfinite(ds) and 0 < ds <= 0.1):
        raise InputError(f"--ds = {ds:g}: the path sample must be in (0, 0.1] (the thesis uses 0.001)")
    if int(grid) < 10:
        raise InputError(f"--grid = {grid}: TOPP needs at least 10 grid points (the thesis-like "
                         f"default is {DEFAULT_GRID})")
    names = names or {}
    for key, v in (("tau_scale", tau_scale), ("qd_scale", qd_scale)):
        name = names.get(key, "--" + key.replace("_", "-"))
        if not (np.isfinite(v) and 0 < v <= 1):
            raise InputError(f"{name} = {v:g}: it is the fraction of the robot's nominal limits TOPP "
                             f"imposes and must be in (0, 1] (the experiments use 0.95; 1 = the "
                             f"nominal {'τ_max' if key == 'tau_scale' else 'q̇_max'})")


def plan(robot="planar3r", task: Optional[str] = "line", method: str = "acc", *, path=None,
         q0=None, impl: str = "solutions", q0_policy: str = "keep", auto_q0: bool = False,
         tau_scale: float = 1.0, qd_scale: float = 1.0, velocity_limits: Optional[bool] = None,
         ds: float = DEFAULT_DS, grid: int = DEFAULT_GRID, task_defaults: bool = True,
         q0_delta1: Optional[float] = None, q0_damping: Optional[float] = None,
         q0_tmax: Optional[float] = None, names: Optional[dict] = None, **params) -> PlanResult:
    """Run both steps (Fig. 2.2) and return a :class:`PlanResult`.

    ``task`` names a task of labkit.ch2.tasks (its path, q0, velocity-limit setting and the
    thesis' best parameters for the method fill whatever is not given), or give ``path`` (a
    labkit.paths object) and ``q0``. ``params`` are MethodParams fields (delta, gamma, gamma_mode,
    delta2, delta1_max, damping, kp, kd); ``None`` values take the task's/the defaults.
    ``q0_delta1``, ``q0_damping`` (D = d·I), ``q0_tmax`` are the δ1, D and t_max of (2.29) used with
    ``auto_q0`` (default: the task's ``auto_q0_params``, else :data:`AUTO_Q0`). ``names`` maps
    a parameter (a method parameter, tau_scale, qd_scale, q0) to the words the messages use for
    it (default: the ``labkit plan`` option; the CLI names a task file's keys).

    Refused (InputError) before integrating: |q0_i| > :data:`Q_ABS_MAX`, and f(q0) farther than
    :data:`FAR_START` from x(0) with the path and q0 kept as given.
    """
    from labkit import impl as impl_loader
    from labkit.ch2 import tasks as plan_tasks
    from labkit.ch2 import topp as T
    from labkit.model.robot import load

    rob = robot if hasattr(robot, "dof") else load(robot)
    if method not in METHODS:
        raise UnknownNameError("method", method, METHODS)
    if q0_policy not in Q0_POLICIES:
        raise UnknownNameError("q0 policy", q0_policy, Q0_POLICIES)
    if auto_q0:
        q0_policy = "project"
    names = dict(names or {})
    check_run_options(ds, grid, tau_scale, qd_scale, names)

    tk = None
    task_name = task if path is None else (task or "custom")
    if path is None:
        if task is None:
            raise InputError("give a task name (--task, see --task list) or a task file (--task-file)")
        tk = plan_tasks.get(rob.name, task)
        path = tk.path()
    check_path_dimension(rob, path)
    given = {k: v for k, v in params.items() if v is not None}
    unknown = set(given) - set(PARAM_NAMES)
    if unknown:
        raise InputError(f"unknown method parameter(s) {', '.join(sorted(unknown))}; the method "
                         f"parameters are {', '.join(PARAM_NAMES)}")
    base = dict(tk.params.get(method, {})) if (tk is not None and task_defaults) else {}
    base.update(given)
    p = MethodParams(method=method, **base).validate(names)

    q0 = np.asarray(tk.q0 if (q0 is None and tk is not None) else (rob.home if q0 is None else q0), float)
    q0 = check_q0(rob, q0, names.get("q0", "q0"))
    if velocity_limits is None:
        velocity_limits = tk.velocity_limits if tk is not None else True

    imod = impl_loader.load(impl)
    notes = []
    q0_params = dict(tk.auto_q0_params) if tk is not None else {}
    given_q0 = {"q0_delta1": q0_delta1, "q0_damping": q0_damping, "q0_tmax": q0_tmax}
    q0_params.update({Q0_OPTIONS[k][0]: float(v) for k, v in given_q0.items() if v is not None})
    with student_steps(impl):
        q0_used, path_used, n0 = resolve_q0(rob, path, q0, q0_policy, imod, p, q0_params)
    notes += n0
    e0 = float(np.linalg.norm(path_x(path_used, 0.0) - rob.fk(q0_used)))
    check_start(rob, path_used, q0_used, e0, names.get("q0", "q0"))
    if e0 >= NOTE_OFFSET:
        carry = ("the PD term of (2.28) pulls the task point onto the path" if method == "acc" else
                 "a first-order scheme integrates x' only, so this offset is carried along the whole path")
        notes.append(f"f(q0) is {e0 * 1000:.2f} mm from x(0): {carry} (use --shift-path or --auto-q0 "
                     f"to start on the path)")

    t0 = time.perf_counter()
    with student_steps(impl):
        jp = joint_path_for_ds(imod, rob, path_used, q0_used, p, ds)
    t1 = time.perf_counter()
    max_err, final_err = check_tracking(rob, path_used, jp)
    t2 = time.perf_counter()
    res = T.solve(rob, jp, tau_scale=tau_scale, qd_scale=qd_scale, velocity_limits=velocity_limits,
                  grid=int(grid))
    t3 = time.perf_counter()
    if res.refinements:
        notes.append(f"TOPP imposes the bounds at its grid points only; the resampled trajectory "
                     f"exceeded one by more than 1 %, so it was re-solved {times(len(res.refinements))}: "
                     f"{T.refinement_text(res.refinements)}")
    timing = {"joint_path": t1 - t0, "topp": t3 - t2}
    viol = q_limit_violations(rob, jp)
    return PlanResult(robot=rob, task=task_name, method=method, params=p, path=path_used, q0=q0_used,
                      jpath=jp, topp=res, tau_scale=float(tau_scale), qd_scale=float(qd_scale),
                      velocity_limits=bool(velocity_limits), ds=float(ds), grid=int(grid),
                      q0_policy=q0_policy, initial_task_error=e0, final_task_error=final_err,
                      max_task_error=max_err, timing=timing, impl=str(impl), notes=notes,
                      q_limit_violations=viol, warnings=q_limit_warnings(rob, q0_used, viol))


# -- the bang-bang property of the optimal profile (Sec. 2.2, Fig. 2.5): labkit.ch2.topp owns it ------
from labkit.ch2.topp import ARC_KINDS, ProfileArcs, bang_bang_report, profile_arcs  # noqa: E402


FIGURES = ("phase", "strobe", "normalized-s", "normalized-t")


def q_gamma_reading(p: MethodParams) -> str:
    """Which reading of Q_γ (2.17) a WPV/ACC run used, for figure titles ('' for PGV).

    Example:
        >>> q_gamma_reading(MethodParams(method="wpv", gamma=1.3, gamma_mode="elementwise"))
        'Q_γ = Q.^γ (elementwise), γ = 1.3'
    """
    if p.method == "pgv":
        return ""
    if p.gamma_mode == "elementwise":
        return f"Q_γ = Q.^γ (elementwise), γ = {p.gamma:g}"
    return f"Q_γ = exp(γ ln Q) (matrix, as in (2.17)), γ = {p.gamma:g}"


def write_figures(r: PlanResult, out, which=FIGURES) -> list:
    """PNG figures of a plan into folder ``out``: phase plane, stroboscopic view, normalized
    velocities and torques against s and against t."""
    from pathlib import Path

    from labkit.figures import ch2 as plots

    out = Path(out)
    stem = f"{r.robot.name}_{r.task}_{r.method}".replace("/", "-")
    tag = f"{r.method.upper()} on {r.robot.name} '{r.task}'"
    reading = q_gamma_reading(r.params)
    if reading:
        tag += f", {reading}"
        if r.params.gamma_mode == "elementwise":
            stem += "_elementwise"  # both readings can live in one folder
    files = []
    for w in which:
        if w not in FIGURES:
            raise UnknownNameError("figure", w, FIGURES)
        if w == "phase":
            files.append(plots.save_phase_plane(
                r.topp, out / f"{stem}_phase.png",
                title=f"Phase plane, {tag} (cf. thesis Fig. 2.1/2.4)"))
        elif w == "strobe":
            files.append(plots.save_strobe(
                r.robot, r.jpath.q, out / f"{stem}_strobe.png", path_xyz=path_samples(r.path),
                title=f"Stroboscopic view, {tag} (cf. thesis Fig. 2.4)"))
        else:
            against = w.split("-")[1]
            files.append(plots.save_normalized(
                r.topp, r.robot, out / f"{stem}_normalized_{against}.png", against=against,
                tau_scale=r.tau_scale, qd_scale=r.qd_scale if r.velocity_limits else 0.0,
                title=f"Normalized joint velocities and torques vs {against}, {tag} "
                      f"(cf. thesis Fig. 2.5/2.14)"))
    r.figures.extend(files)
    return files


__all__ = ["plan", "PlanResult", "MethodParams", "thesis_delta", "write_figures", "METHODS",
           "q_limit_violations", "q_limit_warnings",
           "profile_arcs", "ProfileArcs", "bang_bang_report", "ARC_KINDS", "q_gamma_reading",
           "GAMMA_MODES", "LabkitError"]
