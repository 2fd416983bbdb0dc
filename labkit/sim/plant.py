"""The plants of :data:`labkit.sim.PLANTS` (``--plant``), a class each saying what it integrates;
:class:`PyBulletPlant` has the settings of ``notes/simulation-pitfalls.md`` (A). ``step(tau, qdd=None)``
holds the torque over a sample (``qdd``, the meant acceleration, is for the kinematic plant);
:class:`Mismatch` is what the plant has and the model not; ``tau_limit`` saturates (:attr:`clipped_steps`).

Example:
    >>> from labkit.sim.plant import make_plant
    >>> with make_plant("planar3r", dt=1e-3) as plant:
    ...     plant.reset([0.0, 0.0, 0.0])
    ...     plant.step([1.0, 0.0, 0.0])
    ...     q, qd = plant.state()
    >>> round(float(plant.t), 6), qd.shape
    (0.001, (3,))
"""
from __future__ import annotations

import contextlib
import math
from collections import deque
from dataclasses import dataclass
from typing import Optional, Sequence, Union

import numpy as np
import pinocchio as pin

from labkit import literals
from labkit.errors import DivergenceError, InputError
from labkit.model.robot import Robot, load
from labkit.sim import PLANTS
from labkit.sim import render as _render
from labkit.sim._bullet import p

GRAVITY = (0.0, 0.0, -9.81)
WIDE_LIMIT = 1e6  # rad: position limits widened so PyBullet never creates limit constraint rows
MAX_JOINT_VELOCITY = 1e4  # rad/s: PyBullet clamps at 100 rad/s by default; a plant must not
DIVERGED_VELOCITY = 1e3  # rad/s: beyond this a state is a blow-up, not a motion


#: radius of the payload sphere [m]: a point mass has no inertia, a 6 cm sphere is a tool-sized one
PAYLOAD_RADIUS = 0.03
#: the most samples a torque may be delayed
MAX_TORQUE_DELAY = 100


@dataclass(frozen=True)
class Mismatch:
    """What the plant has and the controller's model does not: ``payload`` [kg], a solid sphere of radius
    :data:`PAYLOAD_RADIUS` centred on the task point; ``friction`` [N·m·s/rad], viscous −c·q̇ on every active joint at
    each sample's start velocity (as PyBullet's joint damping); ``torque_delay`` [samples]: the torque of t_k acts
    during [t_{k+d}, t_{k+d+1}) (before the first, the nominal gravity torque of the start pose).

    Example:
        >>> Mismatch.parse("payload=0.5,friction=0.1,torque-delay=1")
        Mismatch(payload=0.5, friction=0.1, torque_delay=1)
        >>> Mismatch.parse("none").is_none, Mismatch.parse("default") == DEFAULT_MISMATCH
        (True, True)
    """

    payload: float = 0.0
    friction: float = 0.0
    torque_delay: int = 0

    def __post_init__(self):
        for k, hi in (("payload", 1e3), ("friction", 1e4)):
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0 or v > hi:
                raise InputError(name=f"mismatch {k}", value=v, expected=f"a number in [0, {hi:g}]")
        d = self.torque_delay
        if isinstance(d, bool) or not isinstance(d, (int, np.integer)) or not 0 <= d <= MAX_TORQUE_DELAY:
            raise InputError(name="mismatch torque-delay", value=d,
                             expected=f"a whole number of samples in [0, {MAX_TORQUE_DELAY}]")

    @property
    def is_none(self) -> bool:
        return self.payload == 0 and self.friction == 0 and self.torque_delay == 0

    @classmethod
    def parse(cls, text: str) -> "Mismatch":
        """``none``, ``default`` (:data:`DEFAULT_MISMATCH`) or ``key=value,...`` of payload, friction, torque-delay."""
        text = str(text).strip()
        if text.lower() in ("", "none", "0"):
            return cls()
        if text.lower() == "default":
            return DEFAULT_MISMATCH
        keys = {"payload": "payload", "friction": "friction", "torque-delay": "torque_delay",
                "torque_delay": "torque_delay", "delay": "torque_delay"}
        vals = {}
        for part in text.split(","):
            k, sep, v = part.partition("=")
            k = k.strip().lower()
            if not sep or k not in keys:
                raise InputError(f"--mismatch {text!r}: {part.strip()!r} is not key=value with a key of "
                                 f"payload (kg), friction (N·m·s/rad), torque-delay (samples); e.g. "
                                 f"--mismatch payload=0.5,friction=0.1,torque-delay=1, or 'default', 'none'")
            try:
                x = literals.number(v)
            except ValueError as e:
                raise InputError(f"--mismatch {text!r}: {k} = {e}") from None
            if keys[k] == "torque_delay":
                if not (math.isfinite(x) and x == int(x)):
                    raise InputError(f"--mismatch {text!r}: torque-delay counts whole samples, got {v.strip()}")
                x = int(x)
            if keys[k] in vals:  # which one was meant?
                raise InputError(f"--mismatch {text!r}: {k} is given twice; give each key once")
            vals[keys[k]] = x
        return cls(**vals)

    def describe(self) -> str:
        """One phrase for tables and captions.

        Example:
            >>> DEFAULT_MISMATCH.describe()
            'payload 0.5 kg, friction 0.1 N·m·s/rad, torque delay 1 sample'
        """
        d = self.torque_delay
        parts = (self.payload and f"payload {self.payload:g} kg",
                 self.friction and f"friction {self.friction:g} N·m·s/rad",
                 d and f"torque delay {d} sample{'s' if d > 1 else ''}")
        return ", ".join(p for p in parts if p) or "none"

    def as_dict(self) -> dict:
        return {"payload": self.payload, "friction": self.friction, "torque_delay": self.torque_delay}


#: ``--mismatch default``: what a real arm has and a rigid-body model misses, in round numbers: a
#: half-kilogram tool, viscous friction of 0.1 N·m·s/rad per joint, one sample of torque delay
DEFAULT_MISMATCH = Mismatch(payload=0.5, friction=0.1, torque_delay=1)


def payload_inertia(mass: float) -> np.ndarray:
    """Principal moments [kg·m²] of the payload sphere (2/5 m r²)."""
    return np.full(3, 0.4 * mass * PAYLOAD_RADIUS ** 2)


class _PlantBase:
    """What both plants share: time, the robot, input checks, playback."""

    kind = "base"

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3, mismatch: Optional[Mismatch] = None,
                 tau_limit=None, substeps: int = 1):
        self.robot = load(robot) if isinstance(robot, str) else robot
        try:
            self.dt = float(dt)
        except (TypeError, ValueError):
            raise InputError(f"dt must be a positive number of seconds, got {dt!r}") from None
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"dt must be a positive number of seconds (e.g. 1e-3), got {self.dt}")
        self.t = 0.0
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or not 1 <= substeps <= 100:
            raise InputError(name="substeps", value=substeps, expected="a whole number in [1, 100]")
        self.substeps = int(substeps)
        self.mismatch = mismatch or Mismatch()
        self.tau_limit = None
        if tau_limit is not None:
            a = np.asarray(tau_limit, float).reshape(-1)
            self.tau_limit = np.full(self.robot.dof, a[0]) if a.size == 1 else a
            if self.tau_limit.size != self.robot.dof or not np.all(self.tau_limit > 0):
                raise InputError(f"tau_limit must be {self.robot.dof} positive numbers (N·m), got {tau_limit!r}")
        self._reset_actuators(self.robot.home)

    # -- actuators: saturation and delay ---------------------------------------------------------
    def _reset_actuators(self, q) -> None:
        """Counters to zero; the delay line holds the nominal gravity torque at q."""
        self.steps = 0
        self.clipped_steps = 0
        self.clipped_joint_steps = np.zeros(self.robot.dof, int)
        self.max_command_ratio = 0.0
        d = self.mismatch.torque_delay
        self._delay = deque([self.robot.g(q)] * d) if d else deque()

    def _actuate(self, tau: np.ndarray) -> np.ndarray:
        """The torque the joints get for ``tau``: clipped at ``tau_limit``, then delayed ``mismatch.torque_delay``."""
        self.steps += 1
        if self.tau_limit is not None:
            ratio = np.abs(tau) / self.tau_limit
            over = ratio > 1.0
            self.max_command_ratio = max(self.max_command_ratio, float(ratio.max()))
            if over.any():
                self.clipped_steps += 1
                self.clipped_joint_steps += over
                tau = np.clip(tau, -self.tau_limit, self.tau_limit)
        if self._delay:
            self._delay.append(tau)
            tau = self._delay.popleft()
        return tau

    @property
    def actuated(self) -> bool:
        """Whether commands pass through saturation or a delay (else they act as given)."""
        return self.tau_limit is not None or self.mismatch.torque_delay > 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self) -> None:  # pragma: no cover - overridden where there is something to free
        pass

    def _check_tau(self, tau) -> np.ndarray:
        r = self.robot
        try:
            a = np.asarray(tau, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError(f"tau must be {r.dof} numbers for {r.name}, got {tau!r}") from None
        if a.size != r.dof:
            raise InputError(f"tau must have {r.dof} entries for {r.name} (active joints "
                             f"{', '.join(r.active_joint_names)}), got {a.size}")
        if not np.isfinite(a).all():  # the methods, not np.all(...): this runs at every sample
            raise InputError(f"tau has NaN or infinite entries: {a.tolist()}; check the controller")
        return a

    def _check_state(self, q, qd) -> None:
        # not (v <= limit) holds for a NaN too, so one reduction checks q̇ (a run's every sample)
        if not (float(np.abs(qd).max()) <= DIVERGED_VELOCITY and np.isfinite(q).all()):
            raise DivergenceError(
                f"{self.kind} simulation of {self.robot.name} diverged at t = {self.t:.4f} s "
                f"(|q̇| = {np.max(np.abs(qd)):.3g} rad/s > {DIVERGED_VELOCITY:g}); lower the gains, "
                f"the time step or the commanded torque")

    def render(self, *a, **k):
        raise InputError(f"the {self.kind} plant has no camera; use make_plant(robot, 'pybullet')")


# -- the Pinocchio plants -------------------------------------------------------------------------
class _PinocchioPlant(_PlantBase):
    """The Pinocchio-model plants' state, payload and reset; :meth:`_advance` carries (q_k, q̇_k) to t_k+1."""

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3, mismatch: Optional[Mismatch] = None,
                 tau_limit=None, substeps: Optional[int] = None):
        super().__init__(robot, dt, mismatch, tau_limit, self._substeps(dt) if substeps is None else substeps)
        r, m = self.robot, self.mismatch.payload
        self._q, self._qd = r.home.copy(), np.zeros(r.dof)
        self._model = r.model
        if m:  # the payload appended to the task frame's joint
            self._model = pin.Model(r.model)
            fr = self._model.frames[r.frame_id]
            self._model.appendBodyToJoint(fr.parentJoint, pin.Inertia(m, np.zeros(3), np.diag(payload_inertia(m))),
                                          fr.placement)
        self._data = self._model.createData()
        self._c = float(self.mismatch.friction)

    def _substeps(self, dt: float) -> int:  # sub-steps per sample when none are asked for
        return 1

    def reset(self, q, qd=None) -> None:
        r = self.robot
        self._q = r.check_q(q).copy()
        self._qd = np.zeros(r.dof) if qd is None else r.check_q(qd, "qd").copy()
        self.t = 0.0
        self._reset_actuators(self._q)

    def step(self, tau, qdd=None) -> None:
        """One sample of dt under ``tau`` held (saturated and delayed as the actuators say); ``qdd``, what the
        controller meant (τ = M q̈ + n, (3.1b)), only the kinematic plant uses."""
        tau = self._check_tau(tau)
        if self.actuated:
            tau = self._actuate(tau)
        self._advance(tau, qdd)
        self.t += self.dt
        self._check_state(self._q, self._qd)

    def _advance(self, tau: np.ndarray, qdd) -> None:  # pragma: no cover - every plant has its own
        raise NotImplementedError

    def state(self):
        return self._q.copy(), self._qd.copy()


class ModelPlant(_PinocchioPlant):
    """``model``: Pinocchio forward dynamics integrated as PyBullet does (semi-implicit Euler), (1.32) solved for q̈
    at the sample's start: q̇_{k+1} = q̇_k + dt·ABA(q_k, q̇_k, τ_k);  q_{k+1} = q_k + dt·q̇_{k+1} (``substeps`` of
    dt/substeps, as numSubSteps). Under the Ch. 3 controller (τ = M q̈ + n (3.1b), no mismatch) ABA returns the
    commanded q̈: then it is also the kinematic plant under semi-implicit Euler.

    Example:
        >>> from labkit.sim.plant import ModelPlant
        >>> pl = ModelPlant("planar3r", dt=1e-3); pl.reset([0, 0, 0]); pl.step([0, 0, 0])
        >>> pl.state()[0].tolist()
        [0.0, 0.0, 0.0]
    """

    kind = "model"

    def _advance(self, tau, qdd) -> None:
        h = self.dt / self.substeps
        if self._c:  # PyBullet's joint damping: −c·q̇ of the sample's start, over all its substeps
            tau = tau - self._c * self._qd
        for _ in range(self.substeps):  # τ held over the sample, as PyBullet's numSubSteps does
            a = pin.aba(self._model, self._data, self._q, self._qd, tau)
            self._qd = self._qd + h * a
            self._q = self._q + h * self._qd


#: ``zoh``: the longest RK4 sub-step [s] when none is asked for (1 ms samples take 4 sub-steps,
#: 10 ms samples 40); halving it changes a run by far less than the plants differ (tests/math/test_plants.py)
ZOH_SUBSTEP = 2.5e-4


class ZOHPlant(_PinocchioPlant):
    """``zoh``: the continuous-time arm under a zero-order hold, the accurate plant: τ_k held, M(q) q̈ + n(q, q̇) = τ_k
    − c q̇ (1.32) (the mismatch's friction, continuous) integrated by RK4 in ``substeps`` sub-steps (default: of at
    most :data:`ZOH_SUBSTEP`), q̈ from ABA; in spirit the thesis' MATLAB 3R runs (a fixed step T_s; unprinted).

    Example:
        >>> from labkit.sim.plant import ZOHPlant
        >>> pl = ZOHPlant("planar3r", dt=1e-3); pl.reset([0, 0, 0]); pl.step(pl.robot.g([0, 0, 0]))
        >>> pl.substeps, bool(abs(pl.state()[1]).max() < 1e-12)
        (4, True)
    """

    kind = "zoh"

    def _substeps(self, dt: float) -> int:
        return max(1, min(100, math.ceil(dt / ZOH_SUBSTEP - 1e-9)))

    def _advance(self, tau, qdd) -> None:
        model, data, c = self._model, self._data, self._c

        def f(q, v):
            return pin.aba(model, data, q, v, tau - c * v if c else tau)

        h = self.dt / self.substeps
        q, v = self._q, self._qd
        for _ in range(self.substeps):  # RK4 on (q, q̇): q' = q̇, q̇' = ABA(q, q̇, τ_k)
            a1 = f(q, v)
            v2 = v + 0.5 * h * a1
            a2 = f(q + 0.5 * h * v, v2)
            v3 = v + 0.5 * h * a2
            a3 = f(q + 0.5 * h * v2, v3)
            v4 = v + h * a3
            a4 = f(q + h * v3, v4)
            q = q + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        self._q, self._qd = q, v


class KinematicPlant(_PinocchioPlant):
    """``kinematic``: no dynamics, the arm follows the command, as V-REP's static mode in the thesis' UR10 and LWR runs
    (App. A, B: "the robot [reacts] only according to the desired commands"). q̈_k held over the sample, exactly:
    q_{k+1} = q_k + dt·q̇_k + dt²/2·q̈_k;  q̇_{k+1} = q̇_k + dt·q̈_k. q̈_k is the controller's (``step(tau, qdd)``,
    (3.1)), or for a bare or actuator-changed torque ABA(q_k, q̇_k, τ) (1.32); the torque is then computed only, as
    the thesis' tables report it; a payload or friction has nothing to act on and is refused.

    Example:
        >>> from labkit.sim.plant import KinematicPlant
        >>> pl = KinematicPlant("planar3r", dt=0.5); pl.reset([0, 0, 0]); pl.step([0, 0, 0], qdd=[1, 0, 0])
        >>> [round(float(x), 6) for x in pl.state()[0]], [round(float(x), 6) for x in pl.state()[1]]
        ([0.125, 0.0, 0.0], [0.5, 0.0, 0.0])
    """

    kind = "kinematic"

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3, mismatch: Optional[Mismatch] = None,
                 tau_limit=None, substeps: Optional[int] = None):
        if mismatch is not None and (mismatch.payload or mismatch.friction):
            raise InputError(f"the kinematic plant has no dynamics for a payload or friction to act on "
                             f"(mismatch: {mismatch.describe()}); use --plant zoh, model or pybullet, or "
                             f"--mismatch none / torque-delay only")
        super().__init__(robot, dt, mismatch, tau_limit, substeps)

    def _advance(self, tau, qdd) -> None:
        if qdd is None or self.actuated:  # the acceleration the (possibly changed) torque commands
            a = pin.aba(self._model, self._data, self._q, self._qd, tau)
        else:
            a = np.asarray(qdd, float).reshape(-1)
            if a.shape != self._q.shape or not np.all(np.isfinite(a)):
                raise InputError(f"qdd must be {self.robot.dof} finite numbers for {self.robot.name}, got {qdd!r}")
        h = self.dt
        self._q = self._q + h * self._qd + 0.5 * h * h * a
        self._qd = self._qd + h * a


# -- the PyBullet plant ---------------------------------------------------------------------------
class PyBulletPlant(_PlantBase):
    """The robot in its own headless PyBullet world (``p.DIRECT``), torque controlled; a step without contact is
    semi-implicit Euler ``q̇ += dt·ABA(q, q̇, τ); q += dt·q̇``; frozen joints (UR10 6, LWR 7) are held by an unbounded
    velocity motor and re-set every step, as in the reduced model. ``floor``: pictures get a visual floor with a grid
    and x/y axes. After construction the arm rests at ``robot.home``, ``t = 0``.

    Example:
        >>> from labkit.sim.plant import PyBulletPlant
        >>> with PyBulletPlant("lwr4") as pl:
        ...     pl.reset(pl.robot.home)
        ...     pl.step(pl.robot.g(pl.robot.home))  # gravity compensation: stays at rest
        ...     bool(abs(pl.state()[1]).max() < 1e-9)
        True
    """

    kind = "pybullet"

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3, floor: bool = True,
                 mismatch: Optional[Mismatch] = None, tau_limit=None, substeps: int = 1):
        super().__init__(robot, dt, mismatch, tau_limit, substeps)
        r = self.robot
        self.cid = p.connect(p.DIRECT)
        cid = self.cid
        try:
            p.setGravity(*GRAVITY, physicsClientId=cid)
            p.setTimeStep(self.dt, physicsClientId=cid)
            # k internal steps of dt/k with the torque held (1: none, exactly one Euler step)
            p.setPhysicsEngineParameter(numSubSteps=self.substeps if self.substeps > 1 else 0,
                                        physicsClientId=cid)
            self.body = p.loadURDF(str(r.urdf_path), useFixedBase=True,
                                   flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
            names = {p.getJointInfo(self.body, j, physicsClientId=cid)[1].decode(): j
                     for j in range(p.getNumJoints(self.body, physicsClientId=cid))}
            self.joints = [names[jn] for jn in r.active_joint_names]  # PyBullet indices, active
            self.frozen_joints = {names[jn]: float(v) for jn, v in r.frozen.items()}
            self.movable = sorted(self.joints + list(self.frozen_joints))  # URDF order, as q_full
            self.task_link = self._link_index(r.task_frame)
            self._faithful_settings()
            self._apply_mismatch()
        except Exception:
            p.disconnect(cid)
            raise
        self._decor = []
        self._want_floor = floor  # built at the first picture: simulation-only plants skip its cost
        self.reset(r.home)

    def _link_index(self, link: str) -> int:
        """PyBullet's index of the link named ``link`` (the child link of joint index j is j)."""
        cid = self.cid
        for j in range(p.getNumJoints(self.body, physicsClientId=cid)):
            if p.getJointInfo(self.body, j, physicsClientId=cid)[12].decode() == link:
                return j
        raise InputError(f"{self.robot.name}: the task frame {link!r} is not a link PyBullet loaded "
                         f"from {self.robot.urdf_path.name} (give a link that a joint moves)")

    def _apply_mismatch(self) -> None:
        """The payload as the task link's mass (inertial frame at the task point), friction as joint damping."""
        mm, b, cid = self.mismatch, self.body, self.cid
        if mm.payload:
            info = p.getDynamicsInfo(b, self.task_link, physicsClientId=cid)
            if info[0] != 0 or np.any(np.abs(info[3]) > 1e-12) or np.any(self.robot.task_offset):
                raise InputError(f"{self.robot.name}: a payload needs a massless task link whose "
                                 f"inertial origin is the task point (link {self.robot.task_frame!r} "
                                 f"has mass {info[0]:g} kg, inertial origin {list(info[3])}, task "
                                 f"offset {self.robot.task_offset.tolist()}); add a massless tool link "
                                 f"at the task point to the URDF")
            p.changeDynamics(b, self.task_link, mass=float(mm.payload),
                             localInertiaDiagonal=payload_inertia(mm.payload).tolist(), physicsClientId=cid)
        if mm.friction:
            for j in self.joints:  # PyBullet applies it as −c·q̇ from the step's start velocity
                p.changeDynamics(b, j, jointDamping=float(mm.friction), physicsClientId=cid)

    def _faithful_settings(self) -> None:
        """Pitfalls A1, A2, A5: motors off, damping zeroed, limits widened, frozen joints held."""
        b, cid = self.body, self.cid
        p.changeDynamics(b, -1, linearDamping=0.0, angularDamping=0.0,
                         maxJointVelocity=MAX_JOINT_VELOCITY, physicsClientId=cid)
        for j in self.movable:
            p.changeDynamics(b, j, jointDamping=0.0, jointLowerLimit=-WIDE_LIMIT,
                             jointUpperLimit=WIDE_LIMIT, physicsClientId=cid)
        # the default velocity motors resist up to 1/dt N·m each: switch them off
        p.setJointMotorControlArray(b, self.joints, p.VELOCITY_CONTROL,
                                    forces=[0.0] * len(self.joints), physicsClientId=cid)
        # a locked joint = one velocity-constraint row with unbounded force
        for j in self.frozen_joints:
            p.setJointMotorControl2(b, j, p.VELOCITY_CONTROL, targetVelocity=0.0, force=1e12,
                                    physicsClientId=cid)

    def reset(self, q, qd=None) -> None:
        """Put the arm at q (active joints) with velocity qd (default 0); time restarts at 0."""
        r = self.robot
        q = r.check_q(q)
        qd = np.zeros(r.dof) if qd is None else r.check_q(qd, "qd")
        self._last = None
        for j, qj, vj in zip(self.joints, q, qd):
            p.resetJointState(self.body, j, float(qj), float(vj), physicsClientId=self.cid)
        self._hold_frozen()
        self.t = 0.0
        self._reset_actuators(q)

    def _hold_frozen(self) -> None:
        for j, v in self.frozen_joints.items():
            p.resetJointState(self.body, j, v, 0.0, physicsClientId=self.cid)

    def step(self, tau, qdd=None) -> None:
        """One step of dt with τ held (re-sent every step); ``qdd`` is not used: PyBullet finds its own q̈."""
        # the per-step cost is mostly Python around a short stepSimulation: checks on plain
        # lists, and the state read after the step is kept for the next state() call
        if isinstance(tau, np.ndarray) and tau.shape == (self.robot.dof,):
            forces = tau.tolist()
            if not math.isfinite(sum(forces)):
                forces = self._check_tau(tau).tolist()  # raises the InputError that explains it
        else:
            forces = self._check_tau(tau).tolist()
        if self.actuated:
            forces = self._actuate(np.asarray(forces)).tolist()
        self._hold_frozen()
        self._last = None
        p.setJointMotorControlArray(self.body, self.joints, p.TORQUE_CONTROL, forces=forces,
                                    physicsClientId=self.cid)
        p.stepSimulation(physicsClientId=self.cid)
        self.t += self.dt
        st = p.getJointStates(self.body, self.joints, physicsClientId=self.cid)
        q = [s[0] for s in st]
        qd = [s[1] for s in st]
        # a NaN/inf makes a sum non-finite; only then (or when fast) the full test and message
        if not (math.isfinite(sum(q) + sum(qd)) and max(map(abs, qd)) <= DIVERGED_VELOCITY):
            self._check_state(np.array(q), np.array(qd))
        self._last = (np.array(q), np.array(qd))

    def state(self):
        """(q, q̇) of the active joints (new arrays on every call)."""
        if self._last is not None:  # read right after the last step; nothing has moved the arm since
            return self._last[0].copy(), self._last[1].copy()
        return self._read(self.joints)

    def frozen_state(self):
        """(q, q̇) of the frozen joints (to check they are held)."""
        return self._read(list(self.frozen_joints))

    def _read(self, joints):
        st = p.getJointStates(self.body, joints, physicsClientId=self.cid) if joints else []
        return np.array([s[0] for s in st], float), np.array([s[1] for s in st], float)

    def close(self) -> None:
        if getattr(self, "cid", None) is not None:
            with contextlib.suppress(Exception):  # already gone (e.g. at interpreter exit)
                p.disconnect(physicsClientId=self.cid)
            self.cid = None

    def __del__(self):
        self.close()

    # PyBullet's own model, for cross-checks
    def mass_matrix(self, q) -> np.ndarray:
        """PyBullet's ``calculateMassMatrix`` on the full joint vector, reduced to the active joints."""
        r = self.robot
        qf = r.q_full(r.check_q(q))
        Mf = np.array(p.calculateMassMatrix(self.body, qf.tolist(), physicsClientId=self.cid))
        idx = [self.movable.index(j) for j in self.joints]
        return Mf[np.ix_(idx, idx)]

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """PyBullet's ``calculateInverseDynamics``, frozen joints at rest (zero q̇ and q̈), active entries only."""
        r = self.robot
        idx = [self.movable.index(j) for j in self.joints]
        full = np.zeros((2, len(self.movable)))
        full[:, idx] = r.check_q(qd, "qd"), r.check_q(qdd, "qdd")
        tau = p.calculateInverseDynamics(self.body, r.q_full(r.check_q(q)).tolist(), full[0].tolist(),
                                         full[1].tolist(), physicsClientId=self.cid)
        return np.array(tau)[idx]

    # pictures: labkit.sim.render's, of this plant's arm
    def default_camera(self, qs=None) -> dict:
        return _render.fit_camera(self, qs)

    def render(self, q=None, width: int = 640, height: int = 480, camera: Optional[dict] = None,
               shadow: Optional[bool] = None) -> np.ndarray:
        return _render.render(self, q, width, height, camera, shadow)

    def strobe(self, qs: Sequence, width: int = 640, height: int = 480, camera: Optional[dict] = None) -> np.ndarray:
        return _render.strobe(self, qs, width, height, camera)


#: the class of each plant of :data:`labkit.sim.PLANTS` (the names and what each integrates)
PLANT_CLASSES = {"pybullet": PyBulletPlant, "model": ModelPlant, "zoh": ZOHPlant, "kinematic": KinematicPlant}
assert tuple(PLANT_CLASSES) == tuple(PLANTS)


def check_plant(robot: Union[str, Robot], kind: str) -> None:
    """Refuse a plant that cannot simulate ``robot``: PyBullet would silently drop a rotor inertia (armature)."""
    from labkit.model.robot import spec

    sp = spec(robot) if isinstance(robot, str) else robot.spec
    if kind == "pybullet" and sp.armature:
        raise InputError(name="plant", value=kind, expected=f"zoh or model for {sp.name}: its reflected rotor "
                         "inertia is in the model, and a URDF (so PyBullet) cannot carry it")


def make_plant(robot: Union[str, Robot], kind: str = "pybullet", dt: float = 1e-3,
               mismatch: Optional[Mismatch] = None, tau_limit=None, substeps: Optional[int] = None):
    """The plant of :data:`PLANTS` named ``kind``; ``substeps`` physics steps per :meth:`step` under the held
    torque (None: the plant's default: 1, ``zoh`` at most :data:`ZOH_SUBSTEP`, ignored by the kinematic plant)."""
    if kind not in PLANT_CLASSES:
        raise InputError(f"unknown plant kind {kind!r}; known: {', '.join(PLANTS)}")
    cls = PLANT_CLASSES[kind]
    check_plant(robot, kind)
    return cls(robot, dt, mismatch=mismatch, tau_limit=tau_limit,
               substeps=(substeps or 1) if cls is PyBulletPlant else substeps)
