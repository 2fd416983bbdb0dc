"""The plant: a headless PyBullet simulation of a labkit robot under torque control.

:class:`PyBulletPlant` loads the robot's URDF in its own ``p.DIRECT`` client with the settings
that make PyBullet a faithful rigid-body simulator (``notes/simulation-pitfalls.md``, section A):
inertia from the file, fixed base, gravity (0, 0, −9.81), ``setTimeStep(dt)`` with no sub-steps,
the default velocity motors switched off, the hidden linear/angular damping and the joint damping
zeroed, and the position limits widened to ±1e6 rad. The position limits are *reported* by the
:class:`~labkit.model.robot.Robot` (``q_min``, ``q_max``) but *not enforced* by the plant: a controller
that leaves them is the controller's problem, and the metrics report it.

One PyBullet step with no contact and no active constraint is exactly the semi-implicit Euler step
``q̇ += dt·ABA(q, q̇, τ); q += dt·q̇``. :class:`ModelPlant` does that same step with Pinocchio, so
the two plants agree to round-off (tests/test_sim.py measures it); the model plant is the one to
use when a test needs the plant to be the model exactly, the PyBullet plant the one that plays
the role of "the robot".

Frozen joints (UR10 joint 6, LWR joint 7) are reset to their value at load and held by a
velocity motor with target 0 and an unbounded force. With the frozen joint at rest, the motor is
one constraint row that PyBullet solves exactly, so the active joints move as in the reduced
Pinocchio model (the constraint force is the reaction torque of a locked joint). The joint is
also re-set to its exact value before every step so round-off cannot accumulate.

Also here: trajectory playback under computed torque (:meth:`PyBulletPlant.play`), camera frames
with the tiny renderer (:meth:`PyBulletPlant.render`, :meth:`PyBulletPlant.strobe`) and
:func:`save_png`, :func:`save_gif`.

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

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np


def _import_pybullet_quietly():
    """pybullet's C extension prints its build date on stderr at import: every labkit command
    would start with that line, so fd 2 is pointed at /dev/null for the import only."""
    import os
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


p = _import_pybullet_quietly()

from labkit.errors import DivergenceError, InputError
from labkit.model.robot import Robot, load

GRAVITY = (0.0, 0.0, -9.81)
WIDE_LIMIT = 1e6  # rad: position limits widened so PyBullet never creates limit constraint rows
MAX_JOINT_VELOCITY = 1e4  # rad/s: PyBullet clamps at 100 rad/s by default; a plant must not
DIVERGED_VELOCITY = 1e3  # rad/s: beyond this a state is a blow-up, not a motion


def _as_robot(robot: Union[str, Robot]) -> Robot:
    return load(robot) if isinstance(robot, str) else robot


def _check_dt(dt) -> float:
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise InputError(f"dt must be a positive number of seconds, got {dt!r}") from None
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f"dt must be a positive number of seconds (e.g. 1e-3), got {dt}")
    return dt


class _PlantBase:
    """What both plants share: time, the robot, input checks, playback."""

    kind = "base"

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3):
        self.robot = _as_robot(robot)
        self.dt = _check_dt(dt)
        self.t = 0.0

    # -- context manager ------------------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def close(self) -> None:  # pragma: no cover - overridden where there is something to free
        pass

    # -- checks ---------------------------------------------------------------------------------
    def _check_tau(self, tau) -> np.ndarray:
        r = self.robot
        try:
            a = np.asarray(tau, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError(f"tau must be {r.dof} numbers for {r.name}, got {tau!r}") from None
        if a.size != r.dof:
            raise InputError(f"tau must have {r.dof} entries for {r.name} (active joints "
                             f"{', '.join(r.active_joint_names)}), got {a.size}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"tau has NaN or infinite entries: {a.tolist()}; check the controller")
        return a

    def _check_state(self, q, qd) -> None:
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))) or np.max(np.abs(qd)) > DIVERGED_VELOCITY:
            raise DivergenceError(
                f"{self.kind} simulation of {self.robot.name} diverged at t = {self.t:.4f} s "
                f"(|q̇| = {np.max(np.abs(qd)):.3g} rad/s > {DIVERGED_VELOCITY:g}); lower the gains, "
                f"the time step or the commanded torque")

    # -- playback -------------------------------------------------------------------------------
    def play(self, trajectory, controller: str = "computed_torque", Kp=400.0, Kd=40.0,
             duration: Optional[float] = None, hold: float = 0.0, reset: bool = True,
             saturate: bool = False, frame_every: Optional[float] = None,
             width: int = 320, height: int = 240, camera=None) -> "Playback":
        """Play a joint trajectory on this plant under a joint controller, one step of dt each.

        ``controller="computed_torque"``: τ = rnea(q, q̇, q̈_ref + Kp e + Kd ė), e = q_ref − q
        (Siciliano et al. 2008, eq. 8.57; the error obeys ë + Kd ė + Kp e = 0 on the model).
        ``controller="feedforward"``: τ = rnea(q_ref, q̇_ref, q̈_ref), open loop.
        The reference is held (q̇ = q̈ = 0 at the final q) for ``hold`` seconds after its end.
        ``trajectory`` is any of the forms :func:`as_reference` accepts. ``saturate`` clips τ to
        ±tau_max. ``frame_every`` (seconds) also grabs camera frames (PyBullet plant only).

        Example:
            >>> import numpy as np
            >>> from labkit.sim.plant import ModelPlant
            >>> ref = lambda t: (np.full(3, 0.1 * t), np.full(3, 0.1), np.zeros(3))
            >>> pb = ModelPlant("planar3r").play(ref, duration=0.05)
            >>> float(np.max(np.abs(pb.e))) < 1e-9
            True
        """
        ref, T = as_reference(trajectory, duration)
        if hold < 0 or not math.isfinite(hold):
            raise InputError(f"hold must be a non-negative number of seconds, got {hold}")
        r = self.robot
        Kp = _gain(Kp, r.dof, "Kp")
        Kd = _gain(Kd, r.dof, "Kd")
        if controller not in ("computed_torque", "feedforward"):
            raise InputError(f"unknown controller {controller!r}; known: computed_torque, feedforward")
        steps = int(round((T + hold) / self.dt))
        q0, qd0, qdd0 = ref(0.0)
        q0, qd0 = r.check_q(q0, "trajectory q(0)"), r.check_q(qd0, "trajectory qd(0)")
        r.check_q(qdd0, "trajectory qdd(0)")
        if reset:
            self.reset(q0, qd0)
        t0 = self.t
        if frame_every is not None:
            if self.kind != "pybullet":
                raise InputError("camera frames need the PyBullet plant: make_plant(robot, 'pybullet')")
            if not (frame_every > 0):
                raise InputError(f"frame_every must be a positive number of seconds, got {frame_every}")
            if camera is None or not {"eye", "target"} <= set(camera):
                # one camera for the whole clip, fitted to poses along the reference
                poses = [ref(s)[0] for s in np.linspace(0.0, T, 7)]
                camera = {**self.default_camera(poses), **(camera or {})}
        out = Playback(robot=r.name, dt=self.dt, controller=controller)
        ts, Q, QD, QR, QDR, TAU = [], [], [], [], [], []
        next_frame = 0.0
        for k in range(steps + 1):
            tk = k * self.dt
            q, qd = self.state()
            if tk <= T:
                qr, qdr, qddr = ref(tk)
            else:  # hold the end pose: zero velocity and acceleration (pitfalls B3)
                qr, qdr, qddr = ref(T)[0], np.zeros(r.dof), np.zeros(r.dof)
            if controller == "computed_torque":
                tau = r.rnea(q, qd, qddr + Kp * (qr - q) + Kd * (qdr - qd))
            else:
                tau = r.rnea(qr, qdr, qddr)
            if saturate:
                tau = np.clip(tau, -r.tau_max, r.tau_max)
            ts.append(t0 + tk); Q.append(q); QD.append(qd); QR.append(qr); QDR.append(qdr); TAU.append(tau)  # noqa: E702
            if frame_every is not None and tk + 1e-12 >= next_frame:
                out.frames.append(self.render(q, width=width, height=height, camera=camera))
                next_frame += frame_every
            if k < steps:
                self.step(tau)
        out.t, out.q, out.qd = np.array(ts), np.array(Q), np.array(QD)
        out.q_ref, out.qd_ref, out.tau = np.array(QR), np.array(QDR), np.array(TAU)
        return out

    def render(self, *a, **k):
        raise InputError(f"the {self.kind} plant has no camera; use make_plant(robot, 'pybullet')")


@dataclass
class Playback:
    """Time series of :meth:`play`. Row k is the instant t_k: the measured state, the reference and
    the torque τ_k the controller computed there (applied during [t_k, t_k + dt]; the last row's
    torque is computed but not applied)."""

    robot: str
    dt: float
    controller: str
    t: np.ndarray = None
    q: np.ndarray = None
    qd: np.ndarray = None
    q_ref: np.ndarray = None
    qd_ref: np.ndarray = None
    tau: np.ndarray = None
    frames: list = field(default_factory=list)

    @property
    def e(self) -> np.ndarray:
        """Joint tracking error q_ref − q (rows t_k)."""
        return self.q_ref - self.q

    def summary(self) -> dict:
        return {"robot": self.robot, "controller": self.controller, "dt": self.dt,
                "duration": float(self.t[-1] - self.t[0]),
                "max_abs_error_rad": float(np.max(np.abs(self.e))),
                "max_abs_tau": np.max(np.abs(self.tau), axis=0).tolist()}


def _gain(K, n, what) -> np.ndarray:
    a = np.asarray(K, float).reshape(-1)
    if a.size == 1:
        a = np.full(n, float(a[0]))
    if a.size != n or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise InputError(f"{what} must be a non-negative number or {n} of them, got {K!r}")
    return a


def as_reference(trajectory, duration: Optional[float] = None):
    """Normalize a joint trajectory to ``(ref, T)`` with ``ref(t) -> (q, q̇, q̈)`` on [0, T].

    Accepted forms:
      * a callable ``f(t) -> (q, qd, qdd)`` (give ``duration``);
      * a tuple of three callables ``(q(t), qd(t), qdd(t))`` (give ``duration``);
      * an object with ``.duration`` and ``__call__(t, order)`` (a toppra trajectory);
      * sampled arrays ``(t, Q, QD, QDD)`` or a dict with keys ``t, q, qd, qdd``
        (rows = samples; linearly interpolated, time measured from ``t[0]``).
    """
    if isinstance(trajectory, dict):
        try:
            trajectory = (trajectory["t"], trajectory["q"], trajectory["qd"], trajectory["qdd"])
        except KeyError as e:
            raise InputError(f"a trajectory dict needs keys t, q, qd, qdd; missing {e}") from None
    if isinstance(trajectory, (tuple, list)) and len(trajectory) == 4 and not callable(trajectory[0]):
        t = np.asarray(trajectory[0], float).reshape(-1)
        arrs = [np.atleast_2d(np.asarray(a, float)) for a in trajectory[1:]]
        if t.size < 2 or np.any(np.diff(t) <= 0) or any(a.shape[0] != t.size for a in arrs):
            raise InputError("sampled trajectory: t must be increasing with one row of q, qd, qdd per "
                             f"time (got {t.size} times, rows {[a.shape[0] for a in arrs]})")
        if not all(np.all(np.isfinite(a)) for a in arrs):
            raise InputError("sampled trajectory has NaN or infinite entries")
        tt = t - t[0]

        def ref(s):
            return tuple(np.array([np.interp(s, tt, a[:, j]) for j in range(a.shape[1])]) for a in arrs)

        return ref, float(tt[-1])
    if isinstance(trajectory, (tuple, list)) and len(trajectory) == 3 and all(callable(f) for f in trajectory):
        fq, fqd, fqdd = trajectory

        def ref(s):
            return (np.asarray(fq(s), float), np.asarray(fqd(s), float), np.asarray(fqdd(s), float))

        return ref, _duration(duration)
    if hasattr(trajectory, "duration") and callable(trajectory):
        T = float(trajectory.duration) if duration is None else _duration(duration)

        def ref(s):
            return tuple(np.asarray(trajectory(s, k), float).reshape(-1) for k in (0, 1, 2))

        return ref, T
    if callable(trajectory):
        def ref(s):
            q, qd, qdd = trajectory(s)
            return (np.asarray(q, float), np.asarray(qd, float), np.asarray(qdd, float))

        return ref, _duration(duration)
    raise InputError("trajectory must be a callable t -> (q, qd, qdd), three callables, a toppra "
                     "trajectory, or sampled arrays (t, Q, QD, QDD)")


def _duration(duration) -> float:
    if duration is None:
        raise InputError("this trajectory form has no length: give duration=T (seconds)")
    d = float(duration)
    if not (math.isfinite(d) and d >= 0):
        raise InputError(f"duration must be a non-negative number of seconds, got {duration}")
    return d


# -- the model plant ------------------------------------------------------------------------------
class ModelPlant(_PlantBase):
    """Pinocchio forward dynamics integrated exactly as PyBullet does (semi-implicit Euler):
    q̇_{k+1} = q̇_k + dt·ABA(q_k, q̇_k, τ_k);  q_{k+1} = q_k + dt·q̇_{k+1}.

    Example:
        >>> from labkit.sim.plant import ModelPlant
        >>> pl = ModelPlant("planar3r", dt=1e-3); pl.reset([0, 0, 0]); pl.step([0, 0, 0])
        >>> pl.state()[0].tolist()
        [0.0, 0.0, 0.0]
    """

    kind = "model"

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3):
        super().__init__(robot, dt)
        self._q = self.robot.home.copy()
        self._qd = np.zeros(self.robot.dof)

    def reset(self, q, qd=None) -> None:
        r = self.robot
        self._q = r.check_q(q).copy()
        self._qd = np.zeros(r.dof) if qd is None else r.check_q(qd, "qd").copy()
        self.t = 0.0

    def step(self, tau) -> None:
        tau = self._check_tau(tau)
        a = self.robot.aba(self._q, self._qd, tau)
        self._qd = self._qd + self.dt * a
        self._q = self._q + self.dt * self._qd
        self.t += self.dt
        self._check_state(self._q, self._qd)

    def state(self):
        return self._q.copy(), self._qd.copy()


# -- the PyBullet plant ---------------------------------------------------------------------------
class PyBulletPlant(_PlantBase):
    """The robot in its own headless PyBullet world (``p.DIRECT``), torque controlled.

    ``floor``: pictures show a floor with a grid and the world x/y axes (visual only, created at
    the first picture). After construction the arm rests at ``robot.home`` and ``t = 0``.

    Example:
        >>> from labkit.sim.plant import PyBulletPlant
        >>> with PyBulletPlant("lwr4") as pl:
        ...     pl.reset(pl.robot.home)
        ...     pl.step(pl.robot.g(pl.robot.home))  # gravity compensation: stays at rest
        ...     bool(abs(pl.state()[1]).max() < 1e-9)
        True
    """

    kind = "pybullet"

    def __init__(self, robot: Union[str, Robot], dt: float = 1e-3, floor: bool = True):
        super().__init__(robot, dt)
        r = self.robot
        self.cid = p.connect(p.DIRECT)
        cid = self.cid
        try:
            p.setGravity(*GRAVITY, physicsClientId=cid)
            p.setTimeStep(self.dt, physicsClientId=cid)
            p.setPhysicsEngineParameter(numSubSteps=0, physicsClientId=cid)
            self.body = p.loadURDF(str(r.urdf_path), useFixedBase=True,
                                   flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
            names = {p.getJointInfo(self.body, j, physicsClientId=cid)[1].decode(): j
                     for j in range(p.getNumJoints(self.body, physicsClientId=cid))}
            self.joints = [names[jn] for jn in r.active_joint_names]  # PyBullet indices, active
            self.frozen_joints = {names[jn]: float(v) for jn, v in r.frozen.items()}
            self.movable = sorted(self.joints + list(self.frozen_joints))  # URDF order, as q_full
            self.flange_link = names["flange_joint"]
            self._faithful_settings()
        except Exception:
            p.disconnect(cid)
            raise
        self._decor = []
        self._want_floor = floor  # built at the first picture: simulation-only plants skip its cost
        self.reset(r.home)

    # -- set-up ---------------------------------------------------------------------------------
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

    def _add_floor(self) -> None:
        """A floor with a 1-2-5 metre grid and the world x (red) and y (green) axes under the arm,
        visual only: no collision shape, no mass, so the dynamics cannot see it. For the LWR a
        pedestal column stands between the floor and the shoulder (its base frame is there)."""
        cid = self.cid
        R = self.reach()
        half = 1.2 * R
        z0 = self._floor_z()
        tex = _grid_texture(half, _nice_step(half / 3))
        quad = p.createVisualShape(
            p.GEOM_MESH, vertices=[[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]],
            indices=[0, 1, 2, 0, 2, 3], uvs=[[0, 0], [1, 0], [1, 1], [0, 1]],
            normals=[[0, 0, 1]] * 4, rgbaColor=[1, 1, 1, 1], physicsClientId=cid)
        body = p.createMultiBody(0, -1, quad, basePosition=[0, 0, z0], physicsClientId=cid)
        p.changeVisualShape(body, -1, textureUniqueId=tex(cid), physicsClientId=cid)
        self._decor.append(body)
        L, w = 0.2 * R, 0.006 * R
        for pos, he, rgba in (([L / 2, 0, 0], [L / 2, w, w], [0.85, 0.1, 0.1, 1]),
                              ([0, L / 2, 0], [w, L / 2, w], [0.1, 0.65, 0.1, 1])):
            vs = p.createVisualShape(p.GEOM_BOX, halfExtents=he, rgbaColor=rgba, physicsClientId=cid)
            self._decor.append(p.createMultiBody(0, -1, vs, basePosition=[pos[0], pos[1], z0 + w],
                                                 physicsClientId=cid))
        if self.robot.name == "lwr4":
            top = -0.17  # below the URDF's base cylinder, which sits just under the shoulder
            vs = p.createVisualShape(p.GEOM_CYLINDER, radius=0.07, length=top - z0,
                                     rgbaColor=[0.55, 0.55, 0.58, 1], physicsClientId=cid)
            self._decor.append(p.createMultiBody(0, -1, vs, basePosition=[0, 0, (top + z0) / 2],
                                                 physicsClientId=cid))

    def _floor_z(self) -> float:
        """Height of the floor: under the base cylinder (planar arms, UR10, whose base frame is at
        the foot), at the mounting flange of the LWR (its base frame is at the shoulder, 0.3105 m
        above the mount: 0.11 + 0.2005 m in the CentroEPiaggio LWR description)."""
        if self.robot.name == "lwr4":
            return -0.3105
        return -3.0 * _base_radius(self.robot)

    def reach(self) -> float:
        """Sum of the distances between consecutive joint origins: a bound on the arm's reach."""
        if getattr(self, "_reach", None) is None:
            pts = self._joint_points()
            self._reach = float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))
        return self._reach

    def _joint_points(self) -> np.ndarray:
        """World positions of the base, every joint origin and the flange, at the current q."""
        pts = [np.zeros(3)] + [np.array(p.getLinkState(self.body, j, physicsClientId=self.cid)[4])
                               for j in self.movable + [self.flange_link]]
        return np.array(pts)

    # -- simulation -----------------------------------------------------------------------------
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

    def _hold_frozen(self) -> None:
        for j, v in self.frozen_joints.items():
            p.resetJointState(self.body, j, v, 0.0, physicsClientId=self.cid)

    def step(self, tau) -> None:
        """One step of dt with τ held (the torque command lasts one step: re-sent every time)."""
        # the per-step cost is mostly Python around a 3 µs stepSimulation: checks on plain
        # lists, and the state read after the step is kept for the next state() call
        if isinstance(tau, np.ndarray) and tau.shape == (self.robot.dof,):
            forces = tau.tolist()
            if not math.isfinite(sum(forces)):
                forces = self._check_tau(tau).tolist()  # raises the InputError that explains it
        else:
            forces = self._check_tau(tau).tolist()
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
        last = getattr(self, "_last", None)
        if last is not None:  # read right after the last step; nothing has moved the arm since
            return last[0].copy(), last[1].copy()
        st = p.getJointStates(self.body, self.joints, physicsClientId=self.cid)
        return np.array([s[0] for s in st]), np.array([s[1] for s in st])

    def frozen_state(self):
        """(q, q̇) of the frozen joints (to check they are held)."""
        js = list(self.frozen_joints)
        if not js:
            return np.zeros(0), np.zeros(0)
        st = p.getJointStates(self.body, js, physicsClientId=self.cid)
        return np.array([s[0] for s in st]), np.array([s[1] for s in st])

    def close(self) -> None:
        if getattr(self, "cid", None) is not None:
            try:
                p.disconnect(physicsClientId=self.cid)
            except Exception:  # already gone (e.g. at interpreter exit)
                pass
            self.cid = None

    def __del__(self):
        self.close()

    # -- model queries from PyBullet's side (for cross-checks) ----------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        """PyBullet's ``calculateMassMatrix`` on the full joint vector, reduced to the active joints."""
        r = self.robot
        qf = r.q_full(r.check_q(q))
        Mf = np.array(p.calculateMassMatrix(self.body, qf.tolist(), physicsClientId=self.cid))
        idx = [self.movable.index(j) for j in self.joints]
        return Mf[np.ix_(idx, idx)]

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """PyBullet's ``calculateInverseDynamics`` with the frozen joints at rest (zero velocity and
        acceleration), active entries only."""
        r = self.robot
        q, qd, qdd = r.check_q(q), r.check_q(qd, "qd"), r.check_q(qdd, "qdd")
        zf = {jn: 0.0 for jn in r.frozen}
        full_v = _expand(r, qd, zf)
        full_a = _expand(r, qdd, zf)
        tau = p.calculateInverseDynamics(self.body, r.q_full(q).tolist(), full_v.tolist(),
                                         full_a.tolist(), physicsClientId=self.cid)
        idx = [self.movable.index(j) for j in self.joints]
        return np.array(tau)[idx]

    # -- pictures -------------------------------------------------------------------------------
    def default_camera(self, qs=None) -> dict:
        """A camera that fits the arm at the configurations ``qs`` (default: the current one).

        Planar arms are seen from straight above (x right, y up). Spatial arms get a 3/4 view:
        from 25° above the floor, 60° to the side of the direction the arm reaches, at the
        distance that fits every joint, the base and a margin into the picture.
        Returns ``{"eye", "target", "up", "fov"}`` (fov in degrees, vertical).
        """
        pts = self._points_at(qs)
        fov = 40.0
        if self.robot.m == 2:
            lo, hi = pts[:, :2].min(0), pts[:, :2].max(0)
            c = (lo + hi) / 2
            half = max((hi - lo).max() / 2, 0.2 * self.reach()) + 4 * _base_radius(self.robot)
            d = 1.25 * half / math.tan(math.radians(fov / 2))
            return {"eye": [c[0], c[1], d], "target": [c[0], c[1], 0.0], "up": [0.0, 1.0, 0.0], "fov": fov}
        z0 = self._floor_z()
        pts = np.vstack([pts, [[0.0, 0.0, z0]]])
        c = (pts.min(0) + pts.max(0)) / 2
        rad = max(float(np.max(np.linalg.norm(pts - c, axis=1))), 0.3 * self.reach())
        xy = pts[1:, :2].mean(0)
        az = math.atan2(xy[1], xy[0]) if np.linalg.norm(xy) > 1e-3 else 0.0
        az -= math.radians(60.0)
        el = math.radians(25.0)
        d = 1.3 * rad / math.sin(math.radians(fov / 2))
        eye = c + d * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
        return {"eye": eye.tolist(), "target": c.tolist(), "up": [0.0, 0.0, 1.0], "fov": fov}

    def _points_at(self, qs) -> np.ndarray:
        """Joint points (see :meth:`_joint_points`) stacked over the configurations ``qs``."""
        if qs is None:
            return self._joint_points()
        saved = p.getJointStates(self.body, self.joints, physicsClientId=self.cid)
        self._last = None  # the joints are moved below (and put back)
        try:
            out = []
            for q in qs:
                for j, qj in zip(self.joints, self.robot.check_q(q)):
                    p.resetJointState(self.body, j, float(qj), 0.0, physicsClientId=self.cid)
                out.append(self._joint_points())
        finally:
            for j, s in zip(self.joints, saved):
                p.resetJointState(self.body, j, s[0], s[1], physicsClientId=self.cid)
        return np.vstack(out)

    def _camera_matrices(self, camera, width, height, qs=None):
        if camera is None or not {"eye", "target"} <= set(camera):
            cam = self.default_camera(qs)
            cam.update(camera or {})
        else:
            cam = dict(camera)
        eye = np.asarray(cam["eye"], float)
        target = np.asarray(cam["target"], float)
        up = np.asarray(cam.get("up", [0.0, 0.0, 1.0]), float)
        fov = float(cam.get("fov", 40.0))
        dist = float(np.linalg.norm(eye - target))
        if not (np.all(np.isfinite(eye)) and np.all(np.isfinite(target)) and dist > 1e-6 and 1 <= fov <= 170):
            raise InputError(f"camera needs a finite eye != target and fov in [1, 170] degrees, got {cam}")
        view = p.computeViewMatrix(eye.tolist(), target.tolist(), up.tolist(), physicsClientId=self.cid)
        proj = p.computeProjectionMatrixFOV(fov, width / height, 0.02 * dist, 10.0 * dist,
                                            physicsClientId=self.cid)
        return view, proj

    def render(self, q=None, width: int = 640, height: int = 480, camera: Optional[dict] = None,
               shadow: Optional[bool] = None) -> np.ndarray:
        """An RGB uint8 image (height, width, 3) of the arm at q (default: the current state),
        rendered headless with ``ER_TINY_RENDERER``. The simulation state is left unchanged.

        ``camera``: ``{"eye", "target", "up", "fov"}`` (metres, degrees); a dict without eye and
        target only overrides entries of the default camera, which fits the arm at q
        (:meth:`default_camera`). ``shadow``: default on for the spatial arms (it shows the
        height), off for the planar arms seen from above.
        """
        width, height = _check_size(width, height)
        if self._want_floor and not self._decor:
            self._add_floor()
        if shadow is None:
            shadow = self.robot.m == 3
        saved = None
        if q is not None:
            q = self.robot.check_q(q)
            saved = p.getJointStates(self.body, self.joints, physicsClientId=self.cid)
            self._last = None  # the joints are moved below (and put back)
            for j, qj in zip(self.joints, q):
                p.resetJointState(self.body, j, float(qj), 0.0, physicsClientId=self.cid)
        try:
            view, proj = self._camera_matrices(camera, width, height)  # fits the pose now set
            img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                   shadow=int(bool(shadow)), lightDirection=[1.0, 1.5, 3.0],
                                   flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self.cid)
        finally:
            if saved is not None:
                for j, s in zip(self.joints, saved):
                    p.resetJointState(self.body, j, s[0], s[1], physicsClientId=self.cid)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return np.ascontiguousarray(rgba[:, :, :3])

    def strobe(self, qs: Sequence, width: int = 640, height: int = 480,
               camera: Optional[dict] = None) -> np.ndarray:
        """Stroboscopic picture: the pixel-wise minimum of the frames at the configurations ``qs``
        (works because the background is white: a darker pixel is where some pose was)."""
        qs = [self.robot.check_q(q, f"qs[{i}]") for i, q in enumerate(qs)]
        if not qs:
            raise InputError("strobe needs at least one configuration")
        if camera is None or not {"eye", "target"} <= set(camera):
            camera = {**self.default_camera(qs), **(camera or {})}  # one camera for every frame
        img = None
        for q in qs:
            f = self.render(q, width, height, camera, shadow=False)
            img = f if img is None else np.minimum(img, f)
        return img


def _base_radius(robot: Robot) -> float:
    """The visual radius labkit.model.urdfgen gave the arm (sizes the floor offset and the camera margin)."""
    from labkit.model.urdfgen import ARMS

    arm = ARMS.get(Path(robot.urdf_path).stem)
    return float(arm.radius) if arm is not None else 0.05


def _grid_texture(half: float, step: float, px: int = 1024):
    """A light floor texture with grid lines every ``step`` metres on a (2·half)² m square;
    returns a loader ``cid -> texture id`` (PyBullet reads textures from files only)."""
    import os
    import tempfile

    from PIL import Image

    img = np.full((px, px, 3), 238, np.uint8)
    k = int(half // step)
    for i in range(-k, k + 1):
        u = int(round((half + i * step) / (2 * half) * (px - 1)))
        w = 3 if i == 0 else 1
        img[max(u - w, 0):u + w + 1, :] = 175
        img[:, max(u - w, 0):u + w + 1] = 175

    def load_into(cid) -> int:
        fd, path = tempfile.mkstemp(suffix=".png", prefix="labkit-floor-")
        os.close(fd)
        try:
            Image.fromarray(img).save(path)
            return p.loadTexture(path, physicsClientId=cid)
        finally:
            os.unlink(path)

    return load_into


def _expand(r: Robot, active, frozen_values: dict) -> np.ndarray:
    out, k = [], 0
    for jn in r.joint_names_full:
        if jn in r.frozen:
            out.append(frozen_values[jn])
        else:
            out.append(active[k])
            k += 1
    return np.array(out, float)


def _nice_step(x: float) -> float:
    """The 1-2-5 number nearest below x (grid spacing that reads as metres)."""
    e = 10 ** math.floor(math.log10(x))
    for m in (5, 2, 1):
        if m * e <= x:
            return m * e
    return e


def _check_size(width, height):
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError):
        raise InputError(f"image size must be whole numbers of pixels, got {width}x{height}") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise InputError(f"image size {w}x{h} out of range: give 16..4096 pixels per side")
    return w, h


def make_plant(robot: Union[str, Robot], kind: str = "pybullet", dt: float = 1e-3):
    """``kind="pybullet"`` → :class:`PyBulletPlant`; ``kind="model"`` → :class:`ModelPlant`."""
    if kind == "pybullet":
        return PyBulletPlant(robot, dt)
    if kind == "model":
        return ModelPlant(robot, dt)
    raise InputError(f"unknown plant kind {kind!r}; known: pybullet, model")


# -- image files ----------------------------------------------------------------------------------
def _as_image(img):
    from PIL import Image

    a = np.asarray(img)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype != np.uint8:
        raise InputError(f"an image must be a (height, width, 3) uint8 array, got {a.shape} {a.dtype}")
    return Image.fromarray(np.ascontiguousarray(a[:, :, :3]))


def save_png(img, path) -> Path:
    """Write an RGB uint8 array as PNG; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _as_image(img).save(path, format="PNG")
    return path


def save_gif(frames, path, duration_ms: int = 40, loop: int = 0) -> Path:
    """Write frames (RGB uint8 arrays) as an animated GIF, ``duration_ms`` per frame."""
    frames = [_as_image(f) for f in frames]
    if not frames:
        raise InputError("save_gif needs at least one frame")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(path, format="GIF", save_all=True, append_images=frames[1:],
                   duration=int(duration_ms), loop=int(loop))
    return path


