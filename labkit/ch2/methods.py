"""The three redundancy-resolution methods of thesis Ch. 2, one :class:`labkit.methods.Method` record
each: PGV (2.12)-(2.14), WPV (2.15)-(2.17) and ACC (2.23)-(2.30); ``build(impl, robot, path, params)``
returns the :class:`Scheme` the integrator runs. Traits: ``scheme`` (1: q' = f(s, q); 2: q'' =
f(s, q, q')), ``q_gamma`` (Q_γ of (2.17): ``gamma``, ``gamma_mode``), ``task_pd`` (ACC's (2.28) pulls
a start offset in), ``pd_gains``, ``per_step`` (printed per sample of Δs); ``arg_names`` maps step
arguments to parameter names, so errors speak of what the caller set.

Where the thesis is ambiguous: PGV's δ is the gain of (2.12) per unit s (Table 2.1's 0.005 per
Δs = 0.001 is 5, :func:`thesis_delta`); Q_γ is the matrix power (``"elementwise"``, MATLAB's Q.^γ, the
other reading); ACC's K_p, K_d are unstated (:data:`DEFAULT_KP`, :data:`DEFAULT_KD`).

Example:
    >>> from labkit import methods
    >>> [m.label for m in methods.of_chapter(2)]
    ['PGV', 'WPV', 'ACC']
    >>> acc = methods.get("ACC")
    >>> acc.traits["scheme"], acc.make_params({"gamma": 0.8}).gamma
    (2, 0.8)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from labkit import methods
from labkit.errors import InputError
from labkit.methods import Method, param, register

#: the method ``labkit plan`` runs when none is named
DEFAULT_METHOD = "acc"
#: the thesis' sample of s (Sec. 2.4): the δ of Table 2.1 is per sample of this Δs
THESIS_DS = 0.001
#: ACC's task PD gains (2.27)-(2.28), unstated in the thesis: critically damped error dynamics
#: e'' + Kd e' + Kp e = 0 with ω = 20 per unit s, so an initial task error is down to 1e-3 of
#: itself by s ≈ 0.45 while the PD term stays small beside x'' along the rest of the path.
DEFAULT_KP = 400.0
DEFAULT_KD = 40.0
#: the two readings of Q_γ (2.17)
GAMMA_MODES = ("matrix", "elementwise")


def thesis_delta(delta_per_step: float, ds: float = THESIS_DS) -> float:
    """PGV δ of (2.12) from Table 2.1's per-sample δ (applied once a step of Δs): δ = δ_step / Δs.

    Example:
        >>> thesis_delta(0.005)
        5.0
    """
    return float(delta_per_step) / float(ds)


@dataclass(frozen=True)
class Scheme:
    """A Ch. 2 method for the integrator: ``rhs(s, q) -> q'`` or ``rhs(s, q, q') -> q''``, ``initial_velocity(q0)``."""

    order: int
    rhs: Callable
    initial_velocity: Optional[Callable] = None


def unit_tangent(v, s) -> np.ndarray:
    """t = x'/‖x'‖ of (2.14)/(2.23); InputError where x'(s) = 0 (t undefined).

    Example:
        >>> unit_tangent(np.array([0.75, -1.0]), 0.0).tolist()
        [0.6, -0.8]
    """
    n = math.sqrt(float(v.dot(v)))
    if n < 1e-12:
        raise InputError(f"x'(s) = 0 at s = {float(s):g}: the tangent t(s) of (2.14) is undefined there",
                         hint="reparameterize the path so that it moves at every s",
                         name="path", expected="a path with x'(s) ≠ 0")
    return v / n


def _joint_range():
    # every method has it; no sweep range: labkit tune leaves it alone unless asked (--axis)
    # hi: a weight past it drowns the task term, and the path is lost (the generic "cannot follow")
    return param(0.0, lo=0.0, hi=1e5, eq="(1.15)", thesis=False, quiet=True,
                 help="weight of the joint-range objective k(q) in J's null space (0: off)")


def with_joint_range(scheme: Scheme, impl, robot, weight: float) -> Scheme:
    """``scheme`` plus the joint-range term of (1.13), (1.15) (``ex01_pinv.joint_range_term``), the remedy
    the thesis names for the joint ranges; InputError on a robot without one finite range."""
    from labkit.ch2.limits import has_ranges

    lo, hi = np.asarray(robot.q_min, float), np.asarray(robot.q_max, float)
    if not has_ranges(robot):
        raise InputError(f"joint_range: {robot.name} has no finite joint range to keep the joints within",
                         name="joint_range", value=weight, expected="0 on a robot without joint limits")
    term, f = impl.ex01_pinv.joint_range_term, scheme.rhs
    if scheme.order == 1:
        def rhs(s, q):
            return f(s, q) + term(robot.J(q), q, lo, hi, weight)
    else:
        def rhs(s, q, qp):
            return f(s, q, qp) + term(robot.J(q), q, lo, hi, weight)
    return Scheme(scheme.order, rhs, scheme.initial_velocity)


# -- PGV ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PGVParams:
    delta: float = param(0.0, lo=0.0, eq="(2.12)", sweep=(0.0, 20.0),
                         help="gain δ per unit s (Table 2.1's 0.005 is 5)")
    joint_range: float = _joint_range()


def _build_pgv(impl, robot, path, p: PGVParams) -> Scheme:
    fn = impl.ex02_pgv.pgv_qp
    xp, delta = path.xp, p.delta  # bound once: RK4 calls this 4000 times per path

    def rhs(s, q):
        v = xp(s)  # x'(s) once: t(s) is its direction
        return fn(robot, q, v, unit_tangent(v, s), delta)
    return Scheme(1, rhs)


register(Method(
    name="pgv", label="PGV", chapter=2, order=1, colour="#2ca02c", style="-",
    title="projected gradient at the velocity level: q' = J#x' − δ(I − J#J)∇k, k of (2.14)",
    equations="(2.12)-(2.14)", step="ex02_pgv", functions=("ex01_pinv.weighted_pinv", "ex02_pgv.pgv_qp"), params=PGVParams,
    build=_build_pgv, traits={"scheme": 1, "q_gamma": False, "task_pd": "", "per_step": ("delta",)}))


# -- WPV ------------------------------------------------------------------------------------------
def _gamma(sweep):
    return param(1.0, lo=0.0, eq="(2.17)", help="exponent γ of Q_γ", sweep=sweep)


def _gamma_mode():
    return param("matrix", choices=GAMMA_MODES, eq="(2.17)",
                 help="matrix exp(γ ln Q) or elementwise Q.^γ")


@dataclass(frozen=True)
class WPVParams:
    gamma: float = _gamma((0.0, 3.0))
    gamma_mode: str = _gamma_mode()
    joint_range: float = _joint_range()


def _build_wpv(impl, robot, path, p: WPVParams) -> Scheme:
    fn = impl.ex03_wpv.wpv_qp
    xp, gamma, mode = path.xp, p.gamma, p.gamma_mode
    return Scheme(1, lambda s, q: fn(robot, q, xp(s), gamma, mode=mode))


register(Method(
    name="wpv", label="WPV", chapter=2, order=2, colour="#1f77b4", style="--",
    title="weighted pseudoinverse at the velocity level: q' = J#_{Qγ} x', Q of (2.16), Q_γ of (2.17)",
    equations="(2.15)-(2.17)", step="ex03_wpv", functions=("ex01_pinv.weighted_pinv", "ex03_wpv.wpv_qp"), params=WPVParams,
    build=_build_wpv, traits={"scheme": 1, "q_gamma": True, "task_pd": ""},
    arg_names={"mode": "gamma_mode"}))


# -- ACC ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ACCParams:
    gamma: float = _gamma((0.0, 2.0))
    gamma_mode: str = _gamma_mode()
    # search ranges (labkit tune) around the values Tables 2.1 and 2.3 print (δ2 0.1-1,
    # δ1,max 100-3500, D 0.5-160 I), a decade or more beyond them where the thesis shows no bound
    delta2: float = param(0.1, lo=0.0, hi=1.0, eq="(2.25)", help="δ2 of the δ1 bound", sweep=(0.01, 1.0))
    delta1_max: float = param(100.0, lo=0.0, eq="(2.25)", help="δ1,max of the δ1 bound", sweep=(1.0, 5000.0))
    # not "damping": that is the damping torque D of (3.23) in Ch. 3 (one name, one meaning)
    null_damping: float = param(0.5, lo=0.0, eq="(2.24)", help="null-space damping D = d·I", sweep=(0.01, 300.0))
    kp: float = param(DEFAULT_KP, lo=0.0, eq="(2.28)", help="task PD gain Kp = kp·I (unstated in the thesis)",
                      thesis=False)
    kd: float = param(DEFAULT_KD, lo=0.0, eq="(2.28)", help="task PD gain Kd = kd·I (unstated in the thesis)",
                      thesis=False)
    # not "delta": that is PGV's gradient gain of (2.12)
    delta_qp0: float = param(0.0, lo=0.0, eq="(2.30)", help="δ of the initial q'(0)")
    joint_range: float = _joint_range()

    def report(self) -> dict:
        """What results and JSON say (the matrices D, Kp, Kd by their scalars)."""
        return {"gamma": self.gamma, "gamma_mode": self.gamma_mode, "delta2": self.delta2,
                "delta1_max": self.delta1_max, "D": f"{self.null_damping:g}·I",
                "null_damping": self.null_damping, "Kp": self.kp, "Kd": self.kd, "delta_qp0": self.delta_qp0,
                "joint_range": self.joint_range}


def _build_acc(impl, robot, path, p: ACCParams) -> Scheme:
    step = impl.ex04_acc
    fn = step.acc_qpp
    D = p.null_damping * np.eye(robot.dof)
    Kp, Kd = p.kp * np.eye(robot.m), p.kd * np.eye(robot.m)
    g, d2, d1, mode = p.gamma, p.delta2, p.delta1_max, p.gamma_mode
    x, xp, xpp = path.x, path.xp, path.xpp

    def rhs(s, q, qp):
        v = xp(s)
        return fn(robot, q, qp, x(s), v, xpp(s), unit_tangent(v, s), g, d2, d1, D, Kp, Kd, mode=mode)

    def qp0(q0):  # (2.30)
        v = np.asarray(xp(0.0), float)
        return np.asarray(step.initial_pseudo_velocity(robot, q0, v, unit_tangent(v, 0.0), g, p.delta_qp0,
                                                       mode=mode), float)
    return Scheme(2, rhs, qp0)


register(Method(
    name="acc", label="ACC", chapter=2, order=3, colour="#d62728", style="-.",
    title="pseudo-acceleration level with task PD and null-space k1 descent (2.28), q0 (2.29), q'0 (2.30)",
    equations="(2.23)-(2.30)", step="ex04_acc",
    functions=("ex01_pinv.weighted_pinv", "ex04_acc.acc_qpp", "ex04_acc.initial_pseudo_velocity",
               "ex04_acc.initial_configuration"),
    params=ACCParams, build=_build_acc,
    traits={"scheme": 2, "q_gamma": True, "task_pd": "(2.28)", "pd_gains": ("kp", "kd"),
            "renamed": {"damping": "null_damping", "delta": "delta_qp0"}},
    arg_names={"mode": "gamma_mode", "D": "null_damping", "Kp": "kp", "Kd": "kd", "delta": "delta_qp0"}))


def readings(method: Method) -> tuple:
    """The Q_γ readings a table runs the method under: both with Q_γ, else ``(None,)``."""
    return GAMMA_MODES if method.traits.get("q_gamma") else (None,)


def parameter_names(chapter_methods=None) -> list:
    """Every Ch. 2 method parameter once, in course order, the quiet ones (``joint_range``) last."""
    from labkit.methods import spec_of

    quiet: dict = {}  # name -> quiet, in order of first appearance
    for m in chapter_methods or methods.of_chapter(2):
        for f in m.param_fields():
            quiet.setdefault(f.name, spec_of(f)["quiet"])
    return sorted(quiet, key=quiet.get)  # stable: course order, the quiet ones last


def applies_to(name: str) -> list:
    """The Ch. 2 methods that have the parameter ``name``."""
    return [m for m in methods.of_chapter(2) if name in m.param_names()]


__all__ = ["DEFAULT_METHOD", "DEFAULT_KP", "DEFAULT_KD", "GAMMA_MODES", "THESIS_DS", "Scheme", "thesis_delta",
           "unit_tangent", "PGVParams", "WPVParams", "ACCParams", "readings",
           "parameter_names", "applies_to"]
