"""The torque-optimization methods of thesis Ch. 3, one :class:`labkit.methods.Method` record each:
MTN (3.10)-(3.12), MTND (3.23)-(3.26), MBP (3.13)-(3.22), MBPD (3.27), and beyond the thesis A-MBPD
(ex10, (A.1)-(A.6)) and the rollout (A.7).

A record's ``build(impl, robot, params)`` returns ``problem(dyn, xdd_k, xdd_k1) -> (Q, r, A, b)`` of
(3.1): ``dyn = robot.dynamics(q_k, q̇_k)``, ``xdd_k`` with the PD term (3.12), ``xdd_k1`` the desired
acceleration at t_k + T. Traits: ``preview`` (looks ahead by T ≥ T_s), ``damped`` (a D of (3.23)),
``zero_preview`` (the method at T = 0, text after (3.14)), ``default`` (``labkit track``'s: "MBPD
seems the best optimization method").

Example:
    >>> from labkit.methods import of_chapter
    >>> [m.label for m in of_chapter(3)]
    ['MTN', 'MTND', 'MBP', 'MBPD', 'A-MBPD', 'Rollout']
    >>> names(), method("ambpd").label  # the thesis' four run together; A-MBPD by name
    (['mtn', 'mtnd', 'mbp', 'mbpd'], 'A-MBPD')
    >>> from labkit.methods import get
    >>> p = get("mbpd").make_params({"damping": 5})
    >>> p.damping, p.damping_next, p.preview
    (5.0, 5.0, None)
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Optional

import numpy as np

from labkit.errors import InputError, UnknownNameError
from labkit.methods import Method, param, register

#: the functions every Ch. 3 method runs besides its own problem builder
COMMON = ("ex05_lq.lq_solve", "ex06_mtn.task_accel")

_PREVIEW_HELP = "preview window T [s], ≥ T_s (T_s, the next sample, where no task sets it)"
_WEIGHT_HELP = "Q of (3.19) is singular if a weight is 0, App. C"


@dataclass
class MTNParams:
    """MTN has no parameters of its own (the task PD gains belong to the controller)."""


@dataclass
class MTNDParams:
    """MTND's parameter: the damping D of τ_D = −D M q̇ (3.23)."""

    damping: float = param(10.0, lo=0.0, help="D = d·I of the damping torque τ_D = −D M q̇", eq="(3.23)",
                           unit="1/s")


@dataclass
class MBPParams:
    """MBP's parameters: the preview window T of (3.13) and the weights ω_k, ω_k+1 of (3.14)."""

    preview: Optional[float] = param(None, lo=0.0, lo_open=True, help=_PREVIEW_HELP, eq="(3.13)", unit="s")
    wk: float = param(1.0, lo=0.0, lo_open=True, help="weight ω_k of ‖τ_k‖²; " + _WEIGHT_HELP, eq="(3.14)")
    wk1: float = param(1.0, lo=0.0, lo_open=True, help="weight ω_k+1 of ‖τ_k+1‖²; " + _WEIGHT_HELP,
                       eq="(3.14)")


@dataclass
class MBPDParams:
    """MBPD's parameters (3.27): MBP's, and the dampings D_k, D_k+1 of τ_D (3.23) at both instants."""

    preview: Optional[float] = param(None, lo=0.0, lo_open=True, help=_PREVIEW_HELP, eq="(3.13)", unit="s")
    damping: float = param(10.0, lo=0.0, help="D_k = d·I of τ_D,k at the current instant", eq="(3.27)",
                           unit="1/s")
    #: None: D_k+1 = D_k ("constant at all discrete times", Sec. 3.5)
    damping_next: Optional[float] = param(None, lo=0.0, help="D_k+1 = d·I of τ_D,k+1 at the preview instant "
                                                             "(default: D_k)", eq="(3.27)", unit="1/s")
    wk: float = param(1.0, lo=0.0, lo_open=True, help="weight ω_k; " + _WEIGHT_HELP, eq="(3.27)")
    wk1: float = param(1.0, lo=0.0, lo_open=True, help="weight ω_k+1; " + _WEIGHT_HELP, eq="(3.27)")

    def __post_init__(self):
        if self.damping_next is None:
            self.damping_next = self.damping


def _eye(robot, d: float) -> np.ndarray:
    return float(d) * np.eye(robot.dof)


def _build_mtn(impl, robot, p: MTNParams):
    f = impl.ex06_mtn.mtn_problem
    return lambda dyn, xdd_k, xdd_k1: f(dyn, xdd_k)


def _build_mtnd(impl, robot, p: MTNDParams):
    f, D = impl.ex07_mtnd.mtnd_problem, _eye(robot, p.damping)
    return lambda dyn, xdd_k, xdd_k1: f(dyn, xdd_k, D)


def _build_mbp(impl, robot, p: MBPParams):
    f, plus, T, wk, wk1 = impl.ex08_mbp.mbp_problem, impl.ex08_mbp.preview_quantities, p.preview, p.wk, p.wk1
    return lambda dyn, xdd_k, xdd_k1: f(dyn, plus(robot, dyn, T), xdd_k, xdd_k1, T, wk, wk1)


def _build_mbpd(impl, robot, p: MBPDParams):
    f, plus, T, wk, wk1 = impl.ex09_mbpd.mbpd_problem, impl.ex08_mbp.preview_quantities, p.preview, p.wk, p.wk1
    Dk, Dk1 = _eye(robot, p.damping), _eye(robot, p.damping_next)
    return lambda dyn, xdd_k, xdd_k1: f(dyn, plus(robot, dyn, T), xdd_k, xdd_k1, T, Dk, Dk1, wk, wk1)


def step_args(robot, p) -> tuple:
    """(T, D_k, D_k+1, w_k, w_k+1) of a compiled step (:mod:`labkit.ch3.compiled`) from a
    method's parameters, as the builders above pass them; what a method has not: 0, 0, 0, 1, 1."""
    v = dataclasses.asdict(p)
    d = float(v.get("damping", 0.0))
    return (float(v.get("preview") or 0.0), _eye(robot, d), _eye(robot, v.get("damping_next", d)),
            float(v.get("wk", 1.0)), float(v.get("wk1", 1.0)))


MTN = register(Method(
    name="mtn", label="MTN", chapter=3, order=1,
    title="minimum torque norm at each instant (Hollerbach & Suh)", equations="(3.10)-(3.12)",
    step="ex06_mtn", functions=COMMON + ("ex06_mtn.mtn_problem",), params=MTNParams,
    colour="#d62728", style="-", build=_build_mtn,
    traits={"preview": False, "damped": False}))

MTND = register(Method(
    name="mtnd", label="MTND", chapter=3, order=2,
    title="minimum distance to a momentum-damping torque", equations="(3.23)-(3.26)",
    step="ex07_mtnd", functions=COMMON + ("ex07_mtnd.damping_torque", "ex07_mtnd.mtnd_problem"),
    params=MTNDParams, colour="#1f77b4", style="--", build=_build_mtnd,
    traits={"preview": False, "damped": True}))

MBP = register(Method(
    name="mbp", label="MBP", chapter=3, order=3,
    title="model-based preview: torque now and at t_k + T", equations="(3.13)-(3.22)",
    step="ex08_mbp", functions=COMMON + ("ex08_mbp.preview_quantities", "ex08_mbp.preview_cost",
                                         "ex08_mbp.preview_constraint", "ex08_mbp.mbp_problem"),
    params=MBPParams, colour="#2ca02c", style="-", build=_build_mbp,
    traits={"preview": True, "damped": False, "zero_preview": "mtn"}))

MBPD = register(Method(
    name="mbpd", label="MBPD", chapter=3, order=4,
    title="model-based preview with damping at both instants", equations="(3.27)",
    step="ex09_mbpd", functions=COMMON + ("ex08_mbp.preview_quantities", "ex09_mbpd.mbpd_problem"),
    params=MBPDParams,
    colour="#9467bd", style="-.", build=_build_mbpd,
    traits={"preview": True, "damped": True, "zero_preview": "mtnd", "default": True}))


# -- what the other layers ask of the records ---------------------------------------------------
def chapter_methods(beyond: bool = False) -> list[Method]:
    """The Ch. 3 records in course order: the thesis' four, with ``beyond`` also those beyond it (run by name)."""
    from labkit.methods import of_chapter

    return [m for m in of_chapter(3) if beyond or not m.traits.get("beyond_thesis")]


def names(beyond: bool = False) -> list[str]:
    return [m.name for m in chapter_methods(beyond)]


def method(value: str, name: str = "method", also: tuple = ()) -> Method:
    """The Ch. 3 record ``value`` (any case), else UnknownNameError listing them and ``also`` (a command's own
    choices, say 'all'), saying if it is a Ch. 2 method; ``name``: a task file's key is named as such (InputError)."""
    from labkit.methods import METHODS

    key = str(value).strip().lower()
    known = names(beyond=True) + list(also)
    if key in METHODS and METHODS.get(key).chapter == 3:
        return METHODS.get(key)
    other = f"{value} is a Ch. {METHODS.get(key).chapter} method" if key in METHODS else None
    if name != "method":
        raise InputError(name=name, value=value, expected="one of " + ", ".join(known) + (f" ({other})" if other
                                                                                          else ""))
    raise UnknownNameError("method", value, known, hint=other)


def default() -> Method:
    """The method run when none is named (trait ``default``)."""
    return next(m for m in chapter_methods() if m.traits.get("default"))


def having(param_name: str) -> list[Method]:
    """The Ch. 3 methods with a parameter called ``param_name`` (which options apply to whom)."""
    return [m for m in chapter_methods(beyond=True) if param_name in m.param_names()]


# -- beyond the thesis: the adaptive window its conclusion leaves as future work (ex10) -----------
#: (λ_l, μ_l) of (A.6), the factors of ω_k+1 and D of each family in (A.4)'s tie order: full damping,
#: the study's D/4, MTN-like (ω_k+1 / 10, not 0: that makes Q of (3.19) singular, App. C)
FAMILIES = ((1.0, 1.0), (1.0, 0.25), (0.1, 0.0))

@dataclass
class AMBPDParams:
    """A-MBPD's parameters: windows (A.1), families (A.6), admission (A.4), damping (A.5), weights (3.27)."""

    t_min: Optional[float] = param(None, lo=0.0, lo_open=True, help="shortest candidate window T_1 [s], ≥ T_s "
                                   "(default T_s)", eq="(A.1)", unit="s", thesis=False)
    t_max: float = param(0.5, lo=0.0, lo_open=True, help="longest candidate window T_J [s]", eq="(A.1)", unit="s",
                         thesis=False)
    count: float = param(5, lo=1, hi=12, help="number J of candidate windows", eq="(A.1)", thesis=False)
    families: float = param(3, lo=1, hi=len(FAMILIES), help="number L of candidate families (λ_l, μ_l) of "
                            "(A.6), scaling ω_k+1 and D: 1 = the full damping alone, 2 = also D/4, 3 = also the "
                            "MTN-like (1/10, 0)", eq="(A.6)", thesis=False)
    eta: float = param(1.0, lo=0.0, help="decrease condition η: a window is admitted while its self-motion energy "
                       "one step ahead E_j ≤ η E_k", eq="(A.4)", thesis=False)
    v0: float = param(0.05, lo=0.0, help="self-motion floor v₀ [rad/s]: a window whose self-motion one step ahead "
                      "stays below it is admitted", eq="(A.4)", unit="rad/s", thesis=False)
    damping: float = param(10.0, lo=0.0, help="D_k = d·I of the self-motion damping τ_D,k = −D_k M_k P_k q̇_k",
                           eq="(A.5)", unit="1/s")
    damping_next: Optional[float] = param(None, lo=0.0, help="D_k+1 = d·I at the preview instant (default: D_k)",
                                          eq="(A.5)", unit="1/s")
    wk: float = param(1.0, lo=0.0, lo_open=True, help="weight ω_k; " + _WEIGHT_HELP, eq="(3.27)")
    wk1: float = param(1.0, lo=0.0, lo_open=True, help="weight ω_k+1; " + _WEIGHT_HELP, eq="(3.27)")

    def __post_init__(self):
        if self.damping_next is None:
            self.damping_next = self.damping
        for name, what in (("count", "windows J in [1, 12] (A.1)"),
                           ("families", f"families L in [1, {len(FAMILIES)}] (A.6)")):
            v = getattr(self, name)
            if float(v) != int(v):
                raise InputError(name=name, value=v, expected=f"a whole number of {what}")
            setattr(self, name, int(v))

    def resolved(self, ts: float) -> "AMBPDParams":
        """T_min = T_s where none is given; InputError unless T_s ≤ T_min ≤ T_max (as MBP's window, Sec. 3.3)."""
        p = dataclasses.replace(self, t_min=ts) if self.t_min is None else self
        if p.t_min < ts * (1 - 1e-9):
            raise InputError(name="t_min", value=p.t_min, expected=f"a shortest window T_1 ≥ the sample time T_s = "
                                                                     f"{ts:g} s (A.1)")
        if p.t_max < p.t_min * (1 - 1e-9):
            raise InputError(name="t_max", value=p.t_max, expected=f"a longest window T_J ≥ T_1 = {p.t_min:g} s (A.1)")
        return p

    def windows(self) -> np.ndarray:
        """The J candidate windows T_j = T_min (T_max/T_min)^((j−1)/(J−1)) (A.1), ascending
        (call :meth:`resolved` first: T_min must be set).

        Example:
            >>> AMBPDParams(t_min=0.01, t_max=0.16, count=5).windows().round(6).tolist()
            [0.01, 0.02, 0.04, 0.08, 0.16]
        """
        if self.count == 1:
            return np.array([float(self.t_min)])
        return self.t_min * (self.t_max / self.t_min) ** (np.arange(self.count) / (self.count - 1.0))

    def candidate_families(self) -> np.ndarray:
        """The first L rows (λ_l, μ_l) of :data:`FAMILIES` (A.6), shape (L, 2).

        Example:
            >>> AMBPDParams(families=2).candidate_families().tolist()
            [[1.0, 1.0], [1.0, 0.25]]
        """
        return np.array(FAMILIES[:self.families], float)


def _build_ambpd(impl, robot, p: AMBPDParams):
    f, pset = impl.ex10_adaptive.adaptive_problem, impl.ex10_adaptive.preview_set
    W, F, wk, wk1, eta, v0 = p.windows(), p.candidate_families(), p.wk, p.wk1, p.eta, p.v0
    Dk, Dk1 = _eye(robot, p.damping), _eye(robot, p.damping_next)
    # the chosen candidate's (Q, r, A, b): what the loop solves (and OSQP with check_qp); T is dropped here
    return lambda dyn, xdd_k, xdd_k1: f(dyn, pset(robot, dyn, W), xdd_k, xdd_k1, W, Dk, Dk1, wk, wk1, eta, v0,
                                        F)[:4]


AMBPD = register(Method(
    name="ambpd", label="A-MBPD", chapter=3, order=5,
    title="MBPD with the preview window chosen at every sample (beyond the thesis: its future work)",
    equations="(3.27), (A.1)-(A.6)",
    step="ex10_adaptive", functions=COMMON + ("ex01_pinv.null_space_projector", "ex08_mbp.preview_quantities",
                                              "ex09_mbpd.mbpd_problem", "ex10_adaptive.preview_set",
                                              "ex10_adaptive.window_measures", "ex10_adaptive.self_motion_damping",
                                              "ex10_adaptive.adaptive_problem"),
    params=AMBPDParams, colour="#e377c2", style="-", build=_build_ambpd,
    traits={"preview": False, "windows": True, "damped": True, "beyond_thesis": True}))


# -- beyond the thesis: rollout over the study's settings (A.7; issue 23) ---------------------------
@dataclass
class RolloutParams:
    """The rollout's parameters (A.7): the decision interval Δ and the cost (base policies: base_settings)."""

    interval: float = param(0.5, lo=0.0, lo_open=True, help="decision interval Δ [s]: every base policy is "
                            "simulated to the end of the motion at t = 0, Δ, 2Δ, …", eq="(A.7)", unit="s",
                            thesis=False)
    late: float = param(0, lo=0, hi=1, help="1: late growth (peak ratio > 2) ranks before the peak ‖τ‖ in the cost "
                        "C; 0: unstable, then the peak", eq="(A.7)", thesis=False)

    def __post_init__(self):
        if float(self.late) not in (0.0, 1.0):
            raise InputError(name="late", value=self.late, expected="0 or 1 (A.7)")
        self.late = int(self.late)


def _build_rollout(impl, robot, p: RolloutParams):
    def problem(dyn, xdd_k, xdd_k1):  # the loop asks the planner for the chosen setting's problem instead
        raise InputError(name="method", value="rollout", expected="a run through labkit.ch3.loop.simulate")

    return problem


ROLLOUT = register(Method(
    name="rollout", label="Rollout", chapter=3, order=6,
    title="rollout over the study's fixed settings and A-MBPD: the best complete motion on the model, "
          "re-decided every Δ (beyond the thesis)",
    equations="(A.7)", step="ex10_adaptive", functions=COMMON,
    params=RolloutParams, colour="#00695c", style="--", build=_build_rollout,
    traits={"preview": False, "rollout": True, "damped": True, "beyond_thesis": True}))
