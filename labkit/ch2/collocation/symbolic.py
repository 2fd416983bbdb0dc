"""Symbolic fk(q), M(q), n(q, q̇) and the residual M q̈ + n − τ for the collocation NLP of (2.31):
closed form for planar arms (:func:`planar_arm_dynamics`), a symbolic RNEA over Pinocchio's tree
otherwise (:func:`rnea_dynamics`; ``pinocchio.casadi`` is not in the pin wheel)."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from labkit.errors import InputError

SCHEMES = ("trapezoidal", "hermite-simpson")


# -- symbolic kinematics and dynamics ------------------------------------------------------------
@dataclass
class SymbolicModel:
    """CasADi Functions of one robot: ``fk(q)``, ``M(q)``, ``n(q, qd)``, ``residual = M qdd + n − tau``."""

    dof: int
    m: int
    fk: ca.Function
    M: ca.Function
    n: ca.Function
    residual: ca.Function
    kind: str  # "planar closed form" or "symbolic RNEA"


def _is_planar(model) -> bool:
    """All joints revolute about z, placements pure in-plane translations: the closed form applies."""
    for i in range(1, model.njoints):
        if model.joints[i].shortname() != "JointModelRZ" or model.parents[i] != i - 1:
            return False
        pl = model.jointPlacements[i]
        if not np.allclose(pl.rotation, np.eye(3), atol=1e-12) or abs(pl.translation[2]) > 1e-12:
            return False
    return True


def _planar_params(robot):
    """Base, link vectors a_i (the last to the task point), COM levers, masses, z inertias from the Pinocchio model."""
    md = robot.model
    n = robot.dof
    a = [np.array(md.jointPlacements[i].translation[:2]) for i in range(2, n + 1)]
    fr = md.frames[robot.frame_id]
    a.append(np.array(fr.placement.translation[:2]))
    mass = [md.inertias[i].mass for i in range(1, n + 1)]
    lever = [np.array(md.inertias[i].lever[:2]) for i in range(1, n + 1)]
    izz = [md.inertias[i].inertia[2, 2] for i in range(1, n + 1)]
    base = np.array(md.jointPlacements[1].translation[:2])
    return base, a, mass, lever, izz


def _rot2(th, v):
    c, s = ca.cos(th), ca.sin(th)
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1])


def _drot2(th, v):
    c, s = ca.cos(th), ca.sin(th)
    return ca.vertcat(-s * v[0] - c * v[1], c * v[0] - s * v[1])


def planar_fk_sx(robot, q):
    """Direct kinematics of a planar nR arm in closed form, the left side of (2.34):
    f(q) = Σ_i R(θ_i) a_i with θ_i = q_1 + … + q_i (for links along x: Σ l_i (cos θ_i, sin θ_i)).

    Example:
        >>> import casadi as ca, math
        >>> from labkit.model.robot import load
        >>> q = ca.SX.sym("q", 3)
        >>> f = ca.Function("f", [q], [planar_fk_sx(load("planar3r"), q)])
        >>> [round(float(v), 4) for v in f([math.pi / 4] * 3).full().ravel()]
        [0.0, 1.2071]
    """
    base, a, _, _, _ = _planar_params(robot)
    x = ca.DM(base)
    th = 0
    for i in range(robot.dof):
        th = th + q[i]
        x = x + _rot2(th, a[i])
    return x


def planar_arm_dynamics(robot, q, qd):
    """M(q) and n(q, q̇) of a planar nR arm in closed form (1.32), (1.36), as CasADi SX.

    The centre of mass of link i is p_ci = Σ_{l<i} R(θ_l) a_l + R(θ_i) c_i, so its Jacobian column j
    (j ≤ i) is ∂p_ci/∂q_j = Σ_{j≤l<i} R'(θ_l) a_l + R'(θ_i) c_i and

        M_jk = Σ_{i ≥ max(j,k)} m_i (∂p_ci/∂q_j)ᵀ(∂p_ci/∂q_k) + I_zz,i.

    n = S q̇ + g with the Christoffel symbols c_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k (exact
    symbolic derivatives of the closed-form M) and g = ∂U/∂q, U = −Σ m_i g₀ᵀ p_ci (zero for the
    horizontal arms of the thesis, whose gravity is along −z).
    """
    base, a, mass, lever, izz = _planar_params(robot)
    n = robot.dof
    th = list(itertools.accumulate(q[i] for i in range(n)))  # θ_i = q_1 + … + q_i
    M = ca.SX.zeros(n, n)
    U = 0
    g0 = np.array(robot.model.gravity.linear[:2], float)
    for i in range(n):
        cols = []  # the Jacobian of COM i, column j: its lever and the links j..i-1 it hangs on (none for j > i)
        for j in range(n):
            col = _drot2(th[i], lever[i]) if j <= i else ca.SX.zeros(2)
            for ll in range(j, i):
                col = col + _drot2(th[ll], a[ll])
            cols.append(col)
        Jc = ca.horzcat(*cols)
        w = ca.DM([[1.0 if j <= i else 0.0 for j in range(n)]])  # θ_i depends on q_1..q_i
        M = M + mass[i] * (Jc.T @ Jc) + izz[i] * (w.T @ w)
        pc = sum((_rot2(th[ll], a[ll]) for ll in range(i)), ca.DM(base)) + _rot2(th[i], lever[i])
        U = U - mass[i] * ca.dot(ca.DM(g0), pc)
    dM = [ca.jacobian(M[:, k], q) for k in range(n)]  # dM[k][i, l] = ∂M_ik/∂q_l
    c = ca.vertcat(*(sum((dM[j][i, k] - 0.5 * dM[j][k, i]) * qd[j] * qd[k] for j in range(n) for k in range(n))
                     for i in range(n)))
    g = ca.gradient(U, q) if np.any(g0 != 0) else ca.SX.zeros(n)
    return M, c + g


def _axis_of(joint_short: str):
    axes = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
    if joint_short not in axes:
        raise InputError(f"symbolic dynamics support revolute joints about x, y or z only, got {joint_short}; "
                         "use a URDF with axis-aligned revolute joints")
    return ca.DM(axes[joint_short])


def _rot_axis(axis, th):
    """Rodrigues' rotation about a unit coordinate axis."""
    k = axis
    K = ca.vertcat(ca.horzcat(0, -k[2], k[1]), ca.horzcat(k[2], 0, -k[0]), ca.horzcat(-k[1], k[0], 0))
    return ca.DM.eye(3) + ca.sin(th) * K + (1 - ca.cos(th)) * (K @ K)


def _kinematic_tree(robot, q):
    """Rotations R_i (joint i's frame in its parent's) and offsets p_i, per joint, symbolic in q."""
    md = robot.model
    out = []
    for i in range(1, md.njoints):
        pl = md.jointPlacements[i]
        ax = _axis_of(md.joints[i].shortname())
        R = ca.DM(pl.rotation) @ _rot_axis(ax, q[md.joints[i].idx_v])
        out.append((md.parents[i], R, ca.DM(pl.translation), ax))
    return out


def rnea_fk_sx(robot, q):
    """Task point x = f(q) (1.1) by composing the Pinocchio joint placements symbolically."""
    md = robot.model
    tree = _kinematic_tree(robot, q)
    Ro = {0: ca.DM.eye(3)}
    po = {0: ca.DM.zeros(3)}
    for i, (par, R, p, _) in enumerate(tree, start=1):
        Ro[i] = Ro[par] @ R
        po[i] = po[par] + Ro[par] @ p
    fr = md.frames[robot.frame_id]
    j = fr.parentJoint
    x = po[j] + Ro[j] @ ca.DM(fr.placement.translation)
    return x[: robot.m]


def rnea_sx(robot, q, qd, qdd):
    """τ = M(q) q̈ + n(q, q̇) (1.32) by recursive Newton-Euler over Pinocchio's tree in CasADi SX (gravity: −g₀)."""
    md = robot.model
    tree = _kinematic_tree(robot, q)
    nb = len(tree)
    w = {0: ca.DM.zeros(3)}
    wd = {0: ca.DM.zeros(3)}
    a = {0: -ca.DM(md.gravity.linear)}
    f, nn = {}, {}  # the force and moment on link i, summed over its children in the backward pass
    for i, (par, R, p, ax) in enumerate(tree, start=1):
        v = md.joints[i].idx_v
        Rt = R.T
        w[i] = Rt @ w[par] + ax * qd[v]
        wd[i] = Rt @ wd[par] + ax * qdd[v] + ca.cross(Rt @ w[par], ax * qd[v])
        a[i] = Rt @ (a[par] + ca.cross(wd[par], p) + ca.cross(w[par], ca.cross(w[par], p)))
        I = md.inertias[i]
        c = ca.DM(I.lever)
        Ic = ca.DM(I.inertia)
        ac = a[i] + ca.cross(wd[i], c) + ca.cross(w[i], ca.cross(w[i], c))
        f[i] = I.mass * ac
        nn[i] = Ic @ wd[i] + ca.cross(w[i], Ic @ w[i]) + ca.cross(c, f[i])
    tau = [None] * robot.dof
    for i in range(nb, 0, -1):
        par, R, p, ax = tree[i - 1]
        tau[md.joints[i].idx_v] = ca.dot(ax, nn[i])
        if par > 0:
            f[par] = f[par] + R @ f[i]
            nn[par] = nn[par] + R @ nn[i] + ca.cross(p, R @ f[i])
    return ca.vertcat(*tau)


def rnea_dynamics(robot, q, qd):
    """M(q) = ∂τ/∂q̈ and n(q, q̇) = τ(q, q̇, 0) from :func:`rnea_sx` (τ is linear in q̈)."""
    qdd = ca.SX.sym("qdd", robot.dof)
    tau = rnea_sx(robot, q, qd, qdd)
    M = ca.jacobian(tau, qdd)
    n = ca.substitute(tau, qdd, ca.SX.zeros(robot.dof))
    return M, n


_SYM_CACHE: dict = {}


def symbolic_model(robot, kind: str = "auto") -> SymbolicModel:
    """The CasADi model of ``robot``, ``kind`` "planar" (closed form), "rnea" (any revolute arm) or "auto"."""
    if kind not in ("auto", "planar", "rnea"):
        raise InputError(f"kind must be 'auto', 'planar' or 'rnea', got {kind!r}")
    planar = _is_planar(robot.model)
    if kind == "planar" and not planar:
        raise InputError(f"{robot.name} is not a planar arm of z-axis joints; use kind='rnea'")
    use_planar = planar if kind == "auto" else kind == "planar"
    key = (robot.name, use_planar)
    if key in _SYM_CACHE:
        return _SYM_CACHE[key]
    n = robot.dof
    q, qd, qdd, tau = (ca.SX.sym(s, n) for s in ("q", "qd", "qdd", "tau"))
    if use_planar:
        M, nv = planar_arm_dynamics(robot, q, qd)
        x = planar_fk_sx(robot, q)[: robot.m]
        label = "planar closed form"
    else:
        M, nv = rnea_dynamics(robot, q, qd)
        x = rnea_fk_sx(robot, q)
        label = "symbolic RNEA"
    res = M @ qdd + nv - tau
    sm = SymbolicModel(
        dof=n, m=robot.m,
        fk=ca.Function("fk", [q], [x]),
        M=ca.Function("M", [q], [M]),
        n=ca.Function("n", [q, qd], [nv]),
        residual=ca.Function("residual", [q, qd, qdd, tau], [res]),
        kind=label,
    )
    _SYM_CACHE[key] = sm
    return sm
