"""A planned time-optimal motion played on a plant (thesis Sec. 2.4, Figs. 2.16-2.21, Table 2.8).

The thesis ran its plans on a real LWR (FRI, position control), where unmodelled dynamics turned the
planned torque jumps into Cartesian errors. labkit plays a plan at T_s = 1 ms with the nominal model
in the controller (optionally a :class:`~labkit.sim.plant.Mismatch` in the plant only), under:

* ``computed-torque``: τ = M̂(q)(ā_k + K_p e + K_d ė) + n̂(q, q̇), e = q_r − q (Siciliano et al. 2008,
  eq. 8.57), exact on the exact model; ā_k = (q̇_r(t_{k+1}) − q̇_r(t_k))/T_s because TOPP switches s̈
  inside a sample, M̂, n̂ half a sample ahead, the middle of the interval the torque is held over;
* ``pd``: τ = ĝ(q) + K_P e + K_D ė, K_P = ω² diag M̂(q_0), K_D = 2ω diag M̂(q_0), standing in for the
  robot's own position controller the thesis fed.

Both: natural frequency ω (``bandwidth``), damping ratio 1; torques clipped at τ_max and counted.
e_x(t) = f(q_r(t)) − f(q(t)): mean and peak over [0, t_f], final at the first sample ≥ t_f; after t_f
the reference holds its end at rest for ``hold`` s.

Example:
    >>> from labkit.ch2.plan import plan
    >>> pr = plan("planar3r", task="line", method="pgv", ds=0.01, grid=100)
    >>> ex = execute(pr, plant="model")
    >>> ex.summary()["mean_error"] < 1e-4
    True
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from labkit.errors import DivergenceError, InputError, UnknownNameError
from labkit.sim import PLANTS as _PLANTS

CONTROLLERS = ("computed-torque", "pd")
_ALIASES = {"ct": "computed-torque", "computed_torque": "computed-torque", "computed-torque": "computed-torque",
            "pd": "pd", "position": "pd"}
PLANTS = tuple(_PLANTS)  # the plant names (labkit.sim.PLANTS says what each integrates)
#: what the run does where a joint leaves its range (:func:`execute`)
JOINT_LIMITS = ("stop", "report")
#: the error dynamics' natural frequency ω [rad/s] unless given: computed torque K_p = 400, K_d = 40
#: (as ACC's task PD); the position loop 1.5× stiffer (no inertial feed-forward to lean on)
DEFAULT_BANDWIDTH = {"computed-torque": 20.0, "pd": 30.0}
#: ω·T_s above this makes the 1 ms loop ring or diverge (stable for ω·T_s < 1; joint coupling lowers it)
MAX_BANDWIDTH_DT = 0.5
#: the sample time of the thesis' FRI experiments that labkit plays at [s]
DEFAULT_DT = 1e-3
#: the longest hold after t_f [s]
MAX_HOLD = 10.0
#: physics steps per control sample under the held torque: the plant stands for continuous time, not
#: for one Euler step of T_s, whose own error would be most of the "tracking error"
SUBSTEPS = 10


def controller_name(name: str) -> str:
    key = str(name).strip().lower()
    if key not in _ALIASES:
        raise UnknownNameError("controller", name, CONTROLLERS)
    return _ALIASES[key]


@dataclass
class Gains:
    """One controller's joint gains ``kp``, ``kd`` (computed torque: on the acceleration; pd: N·m/rad, N·m·s/rad)."""

    controller: str
    bandwidth: float
    kp: np.ndarray
    kd: np.ndarray

    def as_dict(self) -> dict:
        return {"controller": self.controller, "bandwidth": self.bandwidth, "damping_ratio": 1.0,
                "kp": self.kp.tolist(), "kd": self.kd.tolist()}


def gains(robot, controller: str, bandwidth: Optional[float] = None, q0=None, dt: float = DEFAULT_DT) -> Gains:
    """The gains of ``controller`` for ``robot`` at natural frequency ω = ``bandwidth`` (damping
    ratio 1): computed torque K_p = ω², K_d = 2ω; pd K_P = ω² diag M̂(q0), K_D = 2ω diag M̂(q0)."""
    controller = controller_name(controller)
    w = DEFAULT_BANDWIDTH[controller] if bandwidth is None else bandwidth
    if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w <= 0:
        raise InputError(name="bandwidth", value=w, expected="a natural frequency > 0 rad/s")
    if w * dt > MAX_BANDWIDTH_DT:
        raise InputError(name="bandwidth", value=w,
                         expected=f"at most {MAX_BANDWIDTH_DT / dt:g} rad/s at T_s = {dt:g} s (ω·T_s ≤ "
                                  f"{MAX_BANDWIDTH_DT:g}: the discrete loop rings or diverges beyond)")
    n = robot.dof
    if controller == "computed-torque":
        return Gains(controller, float(w), np.full(n, w * w), np.full(n, 2.0 * w))
    m = np.diag(robot.M(robot.home if q0 is None else q0)).copy()
    return Gains(controller, float(w), w * w * m, 2.0 * w * m)


@dataclass
class Reference:
    """The planned trajectory sampled at t_k = k T_s, k = 0..N, N = ⌈(t_f + hold)/T_s⌉; after t_f
    the final pose at rest. ``tau`` is the planned torque rnea(q_r, q̇_r, q̈_r) of the nominal model."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    tf: float

    @property
    def qdd_mean(self) -> np.ndarray:
        """ā_k = (q̇_r(t_{k+1}) − q̇_r(t_k))/T_s, taking the sampled plant to q̇_r(t_{k+1}) in one sample (last: 0)."""
        dt = self.t[1] - self.t[0] if self.t.size > 1 else 1.0
        a = np.zeros_like(self.qd)
        a[:-1] = np.diff(self.qd, axis=0) / dt
        return a


def reference(plan_result, dt: float = DEFAULT_DT, hold: float = 0.0) -> Reference:
    """Sample the plan's time-optimal trajectory (toppra's constant-s̈ segments) every ``dt``."""
    traj = plan_result.topp.traj
    robot = plan_result.robot
    tf = float(plan_result.tf)
    N = int(math.ceil((tf + hold) / dt - 1e-9))
    t = np.arange(N + 1) * dt
    inside = t <= tf
    ti = t[inside]
    q = np.empty((N + 1, robot.dof))
    qd = np.zeros_like(q)
    qdd = np.zeros_like(q)
    q[inside], qd[inside], qdd[inside] = traj(ti), traj(ti, 1), traj(ti, 2)
    q[~inside] = traj(tf)  # hold the end pose at rest (toppra's q̈(t_f) is the last segment's)
    tau = np.array([robot.rnea(a, b, c) for a, b, c in zip(q, qd, qdd)])
    return Reference(t, q, qd, qdd, tau, tf)


@dataclass
class Execution:
    """One plan played on a plant, rows at t_k: ``tau_cmd`` commanded, ``tau`` applied (clipped, maybe delayed)."""

    plan: object
    ref: Reference
    gains: Gains
    mismatch: object
    plant: str
    dt: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    x_ref: np.ndarray
    x: np.ndarray
    clipped_steps: int
    clipped_joint_steps: np.ndarray
    max_command_ratio: float
    wall: float
    status: str = "ok"
    diverged_at: Optional[float] = None
    notes: list = field(default_factory=list)
    #: t where a joint reached its range and the run stopped (``joint_limits="stop"``), else None
    stopped_at: Optional[float] = None

    @property
    def robot(self):
        return self.plan.robot

    @property
    def error(self) -> np.ndarray:
        """Cartesian error x_p − f(q) per sample (rows), m."""
        return self.x_ref - self.x

    @property
    def error_norm(self) -> np.ndarray:
        return np.linalg.norm(self.error, axis=1)

    @property
    def real_time_factor(self) -> float:
        """Simulated time over the playback's wall time (> 1: faster than real time)."""
        return float(self.t[-1] - self.t[0]) / self.wall if self.wall > 0 else math.inf

    def q_limit_violations(self) -> list:
        """The joints whose executed q(t) leaves [q_min, q_max] (labkit.ch3.metrics.joint_limit_violations)."""
        from labkit.ch3.metrics import joint_limit_violations

        return joint_limit_violations(self.t, self.q, self.robot.q_min, self.robot.q_max)

    def summary(self) -> dict:
        e = self.error_norm
        tf = self.ref.tf
        during = self.t <= tf + 1e-12
        k_final = min(int(np.searchsorted(self.t, tf - 1e-12)), len(self.t) - 1)
        r = self.robot
        qerr = np.abs(self.ref.q[: len(self.t)] - self.q)
        steps = max(len(self.t) - 1, 1)
        dtau = np.abs(self.tau - self.ref.tau[: len(self.t)])[:-1] / r.tau_max
        return {
            "robot": r.name, "task": self.plan.task, "method": self.plan.method, "impl": self.plan.impl,
            "tf": tf, "controller": self.gains.controller, "bandwidth": self.gains.bandwidth,
            "plant": self.plant, "dt": self.dt, "mismatch": self.mismatch.as_dict(),
            "mismatch_text": self.mismatch.describe(),
            "tau_scale": self.plan.tau_scale, "qd_scale": self.plan.qd_scale,
            "mean_error": float(np.mean(e[during])), "peak_error": float(np.max(e[during])),
            "peak_error_t": float(self.t[during][int(np.argmax(e[during]))]),
            "final_error": float(e[k_final]), "end_error": float(e[-1]), "t_end": float(self.t[-1]),
            "max_joint_error": float(np.max(qerr)),
            "max_joint_error_per_joint": np.max(qerr, axis=0).tolist(),
            "clipped_fraction": self.clipped_steps / steps,
            "clipped_fraction_per_joint": (self.clipped_joint_steps / steps).tolist(),
            "max_command_ratio": self.max_command_ratio,
            "planned_max_tau_ratio": float(np.max(np.abs(self.ref.tau) / r.tau_max)),
            "max_tau_diff_ratio": float(np.max(dtau)) if dtau.size else 0.0,
            "rms_tau_diff": float(np.sqrt(np.mean(np.sum((self.tau - self.ref.tau[: len(self.t)])[:-1] ** 2,
                                                        axis=1)))) if dtau.size else 0.0,
            "status": self.status, "diverged_at": self.diverged_at, "stopped_at": self.stopped_at,
            "q_limit_violations": self.q_limit_violations(),
            "playback_wall_s": self.wall, "real_time_factor": self.real_time_factor,
            "plan_timing_s": dict(self.plan.timing), "gains": self.gains.as_dict(),
            "notes": list(self.notes),
        }


def execute(plan_result, controller: str = "computed-torque", mismatch=None, plant: str = "pybullet",
            dt: float = DEFAULT_DT, hold: float = 0.0, bandwidth: Optional[float] = None,
            saturate: bool = True, substeps: int = SUBSTEPS, joint_limits: str = "stop") -> Execution:
    """Play ``plan_result`` on ``plant`` under ``controller`` with the plant's ``mismatch`` (a
    :class:`~labkit.sim.plant.Mismatch` or its ``--mismatch`` text), torques clipped at τ_max unless
    ``saturate`` is False. ``joint_limits``: "stop" ends the run where a joint leaves [q_min, q_max], as
    a real arm's safety stop does; "report" plays on, as the thesis' Ch. 2 assumes, and says where."""
    from labkit.sim.plant import Mismatch, make_plant

    if plant not in PLANTS:
        raise UnknownNameError("plant", plant, PLANTS)
    if joint_limits not in JOINT_LIMITS:
        raise UnknownNameError("joint_limits", joint_limits, JOINT_LIMITS)
    if isinstance(mismatch, str) or mismatch is None:
        mismatch = Mismatch.parse(mismatch or "none")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 1e-4 <= dt <= 1e-2):
        raise InputError(name="dt", value=dt, expected="a sample time in [1e-4, 1e-2] s (the thesis' FRI loop: 1e-3)")
    if not (isinstance(hold, (int, float)) and math.isfinite(hold) and 0 <= hold <= MAX_HOLD):
        raise InputError(name="hold", value=hold, expected=f"a number of seconds in [0, {MAX_HOLD:g}]")
    robot = plan_result.robot
    ref = reference(plan_result, dt, hold)
    g = gains(robot, controller, bandwidth, ref.q[0], dt)
    lim = robot.tau_max if saturate else None
    import pinocchio as pin

    model, data = robot.model, robot.data
    rnea, grav = pin.rnea, pin.computeGeneralizedGravity
    N = ref.t.size - 1
    Q = np.full((N + 1, robot.dof), np.nan)
    QD, TC, TA = Q.copy(), Q.copy(), Q.copy()
    status, diverged_at, stopped_at = "ok", None, None
    lo, hi = np.asarray(robot.q_min, float), np.asarray(robot.q_max, float)
    stops = joint_limits == "stop" and bool(np.isfinite(lo).any() or np.isfinite(hi).any())
    kp, kd = g.kp, g.kd
    ct = g.controller == "computed-torque"
    ff = ref.qdd_mean
    half = 0.5 * dt
    t0 = time.perf_counter()
    with make_plant(robot, plant, dt, mismatch=mismatch, tau_limit=lim, substeps=substeps) as pl:
        pl.reset(ref.q[0], ref.qd[0])
        last = N
        for k in range(N + 1):
            q, qd = pl.state()
            e, ed = ref.q[k] - q, ref.qd[k] - qd
            if ct:
                a = ff[k] + kp * e + kd * ed
                # evaluated half a sample ahead: the torque is held over [t_k, t_k+1], and M, n at its
                # midpoint make the held torque right to second order in T_s (at t_k: first order)
                tau = rnea(model, data, q + half * qd, qd + half * a, a)
            else:
                tau = grav(model, data, q) + kp * e + kd * ed
            Q[k], QD[k], TC[k] = q, qd, tau
            TA[k] = tau if lim is None else np.clip(tau, -lim, lim)
            if stops and (np.any(q < lo) or np.any(q > hi)):
                from labkit.ch2.limits import range_text

                j = int(np.argmax(np.maximum(lo - q, q - hi)))
                stopped_at, last = k * dt, k
                status = (f"stopped at t = {k * dt:.4f} s: joint {j + 1} reached its range "
                          f"{range_text(lo[j], hi[j])} rad (q = {q[j]:.4g} rad), where the real arm stops; "
                          f"metrics on [0, {k * dt:.4f}] s")
                break
            if k == N:
                break
            try:
                pl.step(tau)
            except DivergenceError as err:
                status = f"diverged at t = {(k + 1) * dt:.4f} s ({err}); metrics on [0, {k * dt:.4f}] s"
                diverged_at, last = (k + 1) * dt, k
                break
        clipped = (pl.clipped_steps, pl.clipped_joint_steps.copy(), pl.max_command_ratio)
    wall = time.perf_counter() - t0
    if mismatch.torque_delay:  # what the joints got at t_k is the command of t_{k−d}
        d = mismatch.torque_delay
        held = np.array([robot.g(ref.q[0])] * d)
        TA = np.vstack([held, TA[:-d]]) if N + 1 > d else held[: N + 1]
    sl = slice(0, last + 1)
    t, Q, QD, TC, TA = ref.t[sl], Q[sl], QD[sl], TC[sl], TA[sl]
    x_ref = np.array([robot.fk(qk) for qk in ref.q[sl]])
    x = np.array([robot.fk(qk) for qk in Q])
    notes = []
    if mismatch.is_none and plant == "pybullet":
        notes.append("no mismatch: the plant has the controller's model (PyBullet agrees with Pinocchio "
                     "to round-off), so the error measures plan, sampling and controller only")
    return Execution(plan=plan_result, ref=ref, gains=g, mismatch=mismatch, plant=plant, dt=float(dt),
                     t=t, q=Q, qd=QD, tau_cmd=TC, tau=TA, x_ref=x_ref, x=x,
                     clipped_steps=int(clipped[0]), clipped_joint_steps=clipped[1],
                     max_command_ratio=float(clipped[2]), wall=wall, status=status,
                     diverged_at=diverged_at, notes=notes, stopped_at=stopped_at)
