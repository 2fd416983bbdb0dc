"""The three robots of the thesis (four registry entries) as Pinocchio models: a :class:`Robot` from
a URDF in ``urdf/``, frozen joints locked, with for the active joints ``fk``, ``J``, ``h = J̇ q̇``
(1.29), the s-domain ``J'`` (2.18), ``M``, ``S`` with Ṁ = S + Sᵀ (1.34)-(1.35), ``g``, ``n = S q̇ + g``
(1.36), and ∂M/∂q, ∂J/∂q for the gradients of (2.14) and (2.23).

Example:
    >>> from labkit.model.robot import load
    >>> r = load("planar3r")
    >>> r.dof, r.m
    (3, 2)
    >>> [round(float(v), 4) + 0.0 for v in r.fk([0.7853981634] * 3)]  # + 0.0: no '-0.0'
    [0.0, 1.2071]
"""
from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from labkit.errors import InputError

from labkit.model.data import URDF_DIR
from labkit.registry import Registry


@dataclass(frozen=True)
class RobotSpec:
    """What the registry knows of a robot before its model is built."""

    name: str
    urdf: str
    m: int  # task dimension: 2 (x, y) for the planar arms, 3 for the spatial ones
    frozen: dict  # joint name -> locked value [rad]
    home: tuple  # documented home pose of the active joints [rad]
    home_note: str
    thesis: str
    sources: str
    limits_note: str = ""
    aliases: tuple = field(default_factory=tuple)
    #: the link (or URDF frame) of the task point x = f(q), and its offset in that frame [m]
    task_frame: str = "flange"
    task_offset: tuple = (0.0, 0.0, 0.0)
    #: limits that replace the URDF's: any of tau_max, qd_max, q_min, q_max (one value per active joint)
    limits: dict = field(default_factory=dict)
    #: how pictures show the arm (labkit.sim.render): ``base_radius`` [m], ``floor_z`` [m] under the base
    #: frame, ``pedestal`` = {"radius", "top"} (a column for a base frame above its mount)
    render: dict = field(default_factory=dict)
    #: the robot file this spec was read from ("" for the built-in robots)
    source_file: str = ""
    #: reflected rotor inertia per active joint [kg·m²] added to M's diagonal as Pinocchio's
    #: ``model.armature`` (and the compiled chain); () = none. No URDF says it: PyBullet lacks it.
    armature: tuple = ()

    @property
    def urdf_path(self) -> Path:
        """The URDF file: ``urdf`` itself when absolute (robot files), else in labkit's URDF folder."""
        u = Path(self.urdf)
        return u if u.is_absolute() else URDF_DIR / u


_BUILT_IN = {
    "planar3r": RobotSpec(
        name="planar3r", urdf="planar3r.urdf", m=2, frozen={},
        home=(math.pi / 4,) * 3, home_note="q(0) of Table 2.1: (π/4, π/4, π/4)",
        thesis="Ch. 2, Sec. 2.4: 3R planar arm, links 0.5 m / 1 kg",
        sources="thesis Sec. 2.4 (lengths, masses, limits); uniform rods I = m l²/12",
        render={"base_radius": 0.03},
    ),
    "planar3r-hs": RobotSpec(
        name="planar3r-hs", urdf="planar3r_hs.urdf", m=2, frozen={},
        home=(-1.0, 2.0, 1.0), home_note="labkit's choice (the thesis prints no q(0) for Ch. 3)",
        thesis="Ch. 3, Sec. 3.5: Hollerbach & Suh 3R arm, links 1 m / 10 kg",
        sources="thesis Sec. 3.5 (lengths, masses); limits are labkit's generous choice",
        limits_note="thesis states no limits: 1000 Nm and 20 rad/s chosen by labkit (divergence detection only)",
        aliases=("planar3r_hs",),
        render={"base_radius": 0.05},
    ),
    "ur10": RobotSpec(
        name="ur10", urdf="ur10.urdf", m=3, frozen={"joint6": 0.0},
        home=(0.87, -0.28, -1.29, -2.05, -2.49), home_note="q0(a) of Table 2.4",
        thesis="App. A: UR10, DH Table A.2 (d6 = 0.0922), limits Table A.1, joint 6 frozen",
        sources="DH Table A.2, limits Table A.1; inertia: UR published masses/COMs + URSim tensors "
        "(thesis used Gaz et al. 2018, not public)",
        render={"base_radius": 0.06},
    ),
    "lwr4": RobotSpec(
        name="lwr4", urdf="lwr4.urdf", m=3, frozen={"joint7": 0.0},
        home=(-1.12, 1.80, -0.55, 1.71, 2.43, 0.29), home_note="q0(a) of Table 2.6",
        thesis="App. B: KUKA LWR IV, DH Table B.2, limits Table B.1, joint 7 frozen",
        sources="DH Table B.2, limits Table B.1; inertia: Gaz et al. 2016 per-link set, made "
        "physically valid (thesis used Gaz et al. 2014 coefficients, not public)",
        # the base frame is at the shoulder, 0.3105 m above the mounting flange (0.11 + 0.2005 m
        # in the CentroEPiaggio LWR description): the floor is there, a pedestal column below
        # the URDF's base cylinder fills the gap
        render={"base_radius": 0.06, "floor_z": -0.3105, "pedestal": {"radius": 0.07, "top": -0.17}},
    ),
}
#: the rotor inertia [kg·m²] on every LWR joint that, with the line's direction, fits Table 2.7's three
#: line t_f (``python -m labkit.study.reconstruct lwr4-line-rotor``): labkit's reading of why the
#: thesis' identified model (Gaz et al. 2014) and the link-only one differ
LWR4_ROTOR = 0.480834
_BUILT_IN["lwr4-rotor"] = replace(  # the LWR's URDF, joints, home and pictures
    _BUILT_IN["lwr4"], name="lwr4-rotor", frozen={"joint7": 0.0}, render=dict(_BUILT_IN["lwr4"].render),
    thesis="lwr4 plus a rotor inertia on every joint: a reconstruction of the thesis' model (Tables 2.6-2.7)",
    sources=_BUILT_IN["lwr4"].sources + f"; armature {LWR4_ROTOR:g} kg·m² per joint fitted by labkit "
    "(labkit.study.reconstruct lwr4-line-rotor), not measured", armature=(LWR4_ROTOR,) * 6)
SPECS: Registry[RobotSpec] = Registry("robot")
for _k, _s in _BUILT_IN.items():
    SPECS.add(_k, _s, _s.aliases)


def names() -> list[str]:
    return SPECS.names()


def spec(name: str) -> RobotSpec:
    """The spec registered under ``name`` or an alias (without regard to case)."""
    return SPECS.get(name)


_CACHE: dict[tuple[str, int], "Robot"] = {}


def load(name: str) -> "Robot":
    """The robot registered under ``name``, cached per thread (its Pinocchio ``Data`` is scratch space)."""
    sp = spec(name)
    key = (sp.name, threading.get_ident())
    if key not in _CACHE:
        _CACHE[key] = Robot(sp)
    return _CACHE[key]


@dataclass
class Dynamics:
    """All model quantities at one state (q, q̇), computed together (one kinematics pass)."""

    q: np.ndarray
    qd: np.ndarray
    x: np.ndarray  # task point position f(q)
    xd: np.ndarray  # task velocity J q̇
    J: np.ndarray  # m x n
    h: np.ndarray  # J̇ q̇
    M: np.ndarray
    S: np.ndarray  # Coriolis factorization, c = S q̇
    g: np.ndarray
    n: np.ndarray  # S q̇ + g


class Robot:
    """A fixed-base arm: active joints only, frozen joints locked at their registry value."""

    def __init__(self, sp: RobotSpec):
        self.spec = sp
        self.name = sp.name
        self.urdf_path = sp.urdf_path
        full = pin.buildModelFromUrdf(str(self.urdf_path))
        self.full_model = full
        self.joint_names_full = [full.names[i] for i in range(1, full.njoints)]
        q_ref = pin.neutral(full)
        lock_ids = [full.getJointId(jn) for jn in sp.frozen]
        for jid, val in zip(lock_ids, sp.frozen.values()):
            q_ref[full.joints[jid].idx_q] = val
        self.model = pin.buildReducedModel(full, lock_ids, q_ref) if lock_ids else full
        self.task_frame = sp.task_frame
        self.task_offset = np.array(sp.task_offset, float)
        self.frame_id = self._task_frame_id(sp)
        self.data = self.model.createData()
        self.dof = self.model.nv
        self.m = sp.m
        self.active_joint_names = [self.model.names[i] for i in range(1, self.model.njoints)]
        self.tau_max = np.array(self.model.effortLimit, float).copy()
        self.qd_max = np.array(self.model.velocityLimit, float).copy()
        lo, hi = np.array(self.model.lowerPositionLimit, float), np.array(self.model.upperPositionLimit, float)
        # the planar arms have no position limits; the URDF writes ±1000 rad as "none"
        self.q_min, self.q_max = np.where(lo <= -1e3, -np.inf, lo), np.where(hi >= 1e3, np.inf, hi)
        for k, v in sp.limits.items():  # a robot file's limits replace the URDF's
            setattr(self, k, np.array(v, float).copy())
        if sp.armature:
            arm = np.array(sp.armature, float).reshape(-1)
            if arm.size != self.dof or (arm < 0).any():
                raise InputError(name="armature", value=list(sp.armature),
                                 expected=f"{self.dof} values ≥ 0 [kg·m²], one per active joint")
            self.model.armature[:] = arm
        self.frozen = dict(sp.frozen)
        self.home = np.array(sp.home, float)
        self._eye = np.eye(self.dof)
        self._units = [e.copy() for e in self._eye]  # e_i as separate arrays: no row views per call
        # M does not depend on a 1-DOF joint on the fixed base: it turns the whole arm rigidly
        md = self.model
        j1 = md.joints[1]
        self._base_joint_free = md.parents[1] == 0 and j1.nv == 1 and j1.idx_v == 0
        self._zeros = np.zeros(self.dof)

    def _task_frame_id(self, sp: RobotSpec) -> int:
        """The task point's Pinocchio frame: the task link's, or a ``labkit_task`` frame at the offset in it."""
        md = self.model
        if not md.existFrame(sp.task_frame):
            raise InputError(f"{sp.name}: the task frame {sp.task_frame!r} is not a link or frame of "
                             f"{self.urdf_path.name}")
        fid = md.getFrameId(sp.task_frame)
        if not np.any(self.task_offset):
            return fid
        fr = md.frames[fid]
        placement = fr.placement * pin.SE3(np.eye(3), self.task_offset)
        return md.addFrame(pin.Frame("labkit_task", fr.parentJoint, fid, placement, pin.FrameType.OP_FRAME))

    # -- housekeeping -------------------------------------------------------------------------
    def __repr__(self):
        return f"Robot({self.name!r}, dof={self.dof}, m={self.m})"

    def __reduce__(self):  # picklable by name (for the grader's child processes), or by robot file
        if self.spec.source_file:
            from labkit.model.robotfile import load_robot_file

            return (load_robot_file, (self.spec.source_file,))
        return (load, (self.name,))

    def task_point(self, q) -> np.ndarray:
        """The task point in 3-D world coordinates (for the planar arms ``fk`` keeps x, y only)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, float))
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation.copy()

    def check_q(self, q, what: str = "q") -> np.ndarray:
        """``q`` as a float array of length dof, or an InputError saying what was expected."""
        try:
            a = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be {self.dof} numbers for {self.name}, got {q!r}") from None
        if a.size != self.dof:
            raise InputError(
                f"{what} must have {self.dof} entries for {self.name} (active joints "
                f"{', '.join(self.active_joint_names)}), got {a.size}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{what} has NaN or infinite entries: {a.tolist()}")
        return a

    def q_full(self, q) -> np.ndarray:
        """Active -> full configuration (frozen joints locked) in URDF joint order, PyBullet's."""
        active = iter(np.asarray(q, float))
        return np.array([self.frozen[jn] if jn in self.frozen else next(active) for jn in self.joint_names_full])

    def limits(self) -> dict:
        def fin(a):
            return [None if not np.isfinite(v) else float(v) for v in a]

        return {
            "name": self.name, "n": self.dof, "m": self.m,
            "tau_max": self.tau_max.tolist(), "qd_max": self.qd_max.tolist(),
            "q_min": fin(self.q_min), "q_max": fin(self.q_max),
            "frozen": self.frozen, "home": self.home.tolist(),
            "thesis": self.spec.thesis, "sources": self.spec.sources,
            "limits_note": self.spec.limits_note,
            "task_frame": self.task_frame, "task_offset": self.task_offset.tolist(),
            "urdf": str(self.urdf_path), "robot_file": self.spec.source_file or None,
        }

    # -- kinematics ----------------------------------------------------------------------------
    def fk(self, q) -> np.ndarray:
        """Task point position x = f(q) (1.1): flange centre (spatial arms) or tip (planar, x-y)."""
        # joint placements, then the one frame: half the cost of framesForwardKinematics + oMf[]
        pin.forwardKinematics(self.model, self.data, np.asarray(q, float))
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).translation[: self.m]

    def J(self, q) -> np.ndarray:
        """Analytic task Jacobian ∂f/∂q (1.2), m x n."""
        Jf = pin.computeFrameJacobian(self.model, self.data, np.asarray(q, float), self.frame_id,
                                      pin.LOCAL_WORLD_ALIGNED)
        return Jf[: self.m]  # rows of a new C-ordered array (pin returns copies): no copy needed

    def Jdot(self, q, qd) -> np.ndarray:
        """J̇(q, q̇), m x n."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        # getFrameJacobianTimeVariation places the frame itself (no updateFramePlacements)
        pin.computeJointJacobiansTimeVariation(self.model, self.data, q, qd)
        return pin.getFrameJacobianTimeVariation(self.model, self.data, self.frame_id,
                                                 pin.LOCAL_WORLD_ALIGNED)[: self.m]

    def Jp(self, q, qp) -> np.ndarray:
        """J' = dJ/ds = Σ (∂J/∂q_i) q'_i (2.18), i.e. J̇ evaluated with q̇ = q'."""
        return self.Jdot(q, qp)

    def h(self, q, qd) -> np.ndarray:
        """h = J̇ q̇ (1.29): the task acceleration at q̈ = 0."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        pin.forwardKinematics(self.model, self.data, q, qd, self._zeros)
        a = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame_id,
                                              pin.LOCAL_WORLD_ALIGNED)
        return a.linear[: self.m]

    def dJ_dq(self, q) -> np.ndarray:
        """∂J/∂q_i for every i, shape (n, m, n)."""
        q = np.asarray(q, float)
        md, dd, fid, m = self.model, self.data, self.frame_id, self.m
        out = []
        for e in self._units:  # J̇ is linear in q̇: J̇(q, e_i) = ∂J/∂q_i
            pin.computeJointJacobiansTimeVariation(md, dd, q, e)
            out.append(pin.getFrameJacobianTimeVariation(md, dd, fid, pin.LOCAL_WORLD_ALIGNED)[:m])
        return np.array(out)

    # -- dynamics ------------------------------------------------------------------------------
    def M(self, q) -> np.ndarray:
        """Inertia matrix M(q) (1.32), symmetric (pin >= 4.1's crba fills both triangles; a test
        checks it, so no symmetrization here: it cost more than crba itself)."""
        return pin.crba(self.model, self.data, np.asarray(q, float))  # a new array, not data.M

    def S(self, q, qd) -> np.ndarray:
        """Coriolis factorization c = S q̇ with Ṁ = S + Sᵀ (1.34)-(1.35) (Christoffel symbols)."""
        return pin.computeCoriolisMatrix(self.model, self.data, np.asarray(q, float),
                                         np.asarray(qd, float))

    def g(self, q) -> np.ndarray:
        """Gravity torque g(q)."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float))

    def n(self, q, qd) -> np.ndarray:
        """n(q, q̇) = c(q, q̇) + g(q) (1.36)."""
        return pin.nonLinearEffects(self.model, self.data, np.asarray(q, float),
                                    np.asarray(qd, float))

    nle = n

    def rnea(self, q, qd, qdd) -> np.ndarray:
        """Inverse dynamics τ = M q̈ + n (1.32)."""
        return pin.rnea(self.model, self.data, np.asarray(q, float), np.asarray(qd, float),
                        np.asarray(qdd, float)).copy()

    def aba(self, q, qd, tau) -> np.ndarray:
        """Forward dynamics q̈ = M⁻¹(τ − n)."""
        return pin.aba(self.model, self.data, np.asarray(q, float), np.asarray(qd, float),
                       np.asarray(tau, float)).copy()

    def Minv(self, q) -> np.ndarray:
        Mi = pin.computeMinverse(self.model, self.data, np.asarray(q, float))
        return np.triu(Mi) + np.triu(Mi, 1).T  # computeMinverse fills the upper triangle only

    def dM_dq(self, q) -> np.ndarray:
        """∂M/∂q_i for every i, (n, n, n): S(q, e_i) + S(q, e_i)ᵀ (1.35), cheaper than RNEA derivatives (1e-14 off)."""
        md, dd = self.model, self.data
        q = np.asarray(q, float)
        k = 1 if self._base_joint_free else 0  # ∂M/∂q_1 = 0 exactly then (see __init__)
        C = np.array([pin.computeCoriolisMatrix(md, dd, q, e) for e in self._units[k:]])
        dM = np.zeros((self.dof, self.dof, self.dof))
        np.add(C, C.transpose(0, 2, 1), out=dM[k:])
        return dM

    def dynamics(self, q, qd) -> Dynamics:
        """Every term of the Ch. 3 controllers at one state from one set of Pinocchio passes (buffers copied)."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        md, dd, fid, m = self.model, self.data, self.frame_id, self.m
        pin.computeAllTerms(md, dd, q, qd)  # M (upper), nle, g, J, Coriolis, kinematics
        M, g, n = dd.M.copy(), dd.g.copy(), dd.nle.copy()
        J = pin.getFrameJacobian(md, dd, fid, pin.LOCAL_WORLD_ALIGNED)[:m]
        x = pin.updateFramePlacement(md, dd, fid).translation[:m]  # the same placement as oMf[fid]
        # h = J̇q̇ from this pass's J̇ (h() gets it from a second pass; they agree to rounding)
        h = pin.getFrameJacobianTimeVariation(md, dd, fid, pin.LOCAL_WORLD_ALIGNED)[:m].dot(qd)
        S = pin.computeCoriolisMatrix(md, dd, q, qd)
        return Dynamics(q, qd, x, J.dot(qd), J, h, M, S, g, n)  # field order of Dynamics
