"""The model terms of the Ch. 2 methods and the Ch. 3 controllers for a serial chain of revolute
joints, for the compiled paths: f(q) (1.1), J (1.2), M (1.32), ∂M/∂q and ∂J/∂q (for ∇k of (2.14)
and ∇k1 of (2.23)) and J'q' (2.26) in one compiled pass, the geometry read from the robot's
Pinocchio model (placements, axes, link inertias, task frame), so nothing is typed twice.

Spatial algebra in the world frame, Plücker coordinates (ω, v_O) at the world origin:

* joint j turns about the unit axis z_j through p_j: its motion axis is S_j = (z_j, p_j × z_j);
* M_jl = S_jᵀ I^c_max(j,l) S_l (the composite-rigid-body form of (1.32)), I^c_l the spatial
  inertia of links l…n at the origin;
* ∂S_j/∂q_r = S_r × S_j for r < j, and ∂I_i/∂q_r = S_r ×* I_i − I_i S_r × for r ≤ i, so for
  j ≤ l (the rest by symmetry):
      ∂M_jl/∂q_r = 0                                        (r ≤ j: the subchain turns rigidly)
                 = (S_j × S_r)ᵀ I^c_l S_l                     (j < r ≤ l)
                 = (S_j × S_r)ᵀ I^c_r S_l + (I^c_r S_j)ᵀ (S_l × S_r)   (l < r);
* the task Jacobian column j is J_j = z_j × (x − p_j) (rows 0..m−1), and
  ∂J_j/∂q_r = z_r × J_j (r ≤ j), z_j × J_r (r > j): the Hessian of a serial chain; J'q' of
  (2.26) is Σ_r q'_r ∂J/∂q_r q'.

For the Ch. 3 controllers (:func:`dynamics_terms`) the same pass gives S by the Christoffel symbols
of ∂M/∂q and g from the composite masses. The tests hold every term against Pinocchio.

Example:
    >>> import numpy as np
    >>> from labkit.model.robot import load
    >>> r = load("planar3r")
    >>> ch = chain_of(r)
    >>> T = terms(ch, np.full(3, np.pi / 4))
    >>> bool(np.allclose(T.M, r.M(np.full(3, np.pi / 4)), atol=1e-12))
    True
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: joint models the chain understands: a revolute joint about a coordinate axis of its frame
AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
        "JointModelRZ": (0.0, 0.0, 1.0)}


class Chain(NamedTuple):
    """A serial revolute chain as the plain arrays the compiled functions read: ``rot`` (n, 3, 3), ``pos``
    (n, 3): joint i's frame in joint i−1's (Pinocchio's ``jointPlacements``); ``axis`` (n, 3) in its own
    frame; ``mass``, ``lever``, ``inertia``: link i's mass, centre of mass and rotational inertia about it
    in joint i's frame; ``tool``: the task point in joint ``tool_link``'s frame (0-based); ``armature``:
    added to M's diagonal as crba does; ``m``: task rows."""

    n: int
    m: int
    rot: np.ndarray
    pos: np.ndarray
    axis: np.ndarray
    mass: np.ndarray
    lever: np.ndarray
    inertia: np.ndarray
    tool: np.ndarray
    tool_link: int
    armature: np.ndarray
    tau_max: np.ndarray


def why_not(robot) -> str | None:
    """None when :func:`chain_of` can model ``robot``, else the reason in one phrase."""
    md = robot.model
    if md.nq != md.nv:
        return "a joint has nq ≠ nv (continuous or free joint)"
    for i in range(1, md.njoints):
        short = md.joints[i].shortname()
        if short not in AXES:
            return f"joint {md.names[i]} is {short}, not a revolute joint about a frame axis"
        if md.parents[i] != i - 1:
            return f"joint {md.names[i]} does not follow joint {i - 1}: not a serial chain"
        if md.joints[i].idx_v != i - 1:
            return f"joint {md.names[i]} is not at velocity index {i - 1}"
    fr = md.frames[robot.frame_id]
    if not 1 <= fr.parentJoint < md.njoints:
        return "the task frame is not on a moving link"
    tm = np.asarray(getattr(robot, "tau_max", np.ones(md.nv)), float)
    if tm.shape != (md.nv,) or not np.all(np.isfinite(tm)) or tm.min() <= 0.0:
        return "tau_max is not a positive finite vector"
    return None


def chain_of(robot) -> Chain:
    """The :class:`Chain` of a :class:`labkit.model.robot.Robot` (ValueError with :func:`why_not`'s reason)."""
    reason = why_not(robot)
    if reason is not None:
        raise ValueError(f"{robot.name}: {reason}")
    md = robot.model
    n = md.nv
    rot = np.array([md.jointPlacements[i].rotation for i in range(1, n + 1)], float)
    pos = np.array([md.jointPlacements[i].translation for i in range(1, n + 1)], float)
    axis = np.array([AXES[md.joints[i].shortname()] for i in range(1, n + 1)], float)
    mass = np.array([md.inertias[i].mass for i in range(1, n + 1)], float)
    lever = np.array([md.inertias[i].lever for i in range(1, n + 1)], float)
    inertia = np.array([md.inertias[i].inertia for i in range(1, n + 1)], float)
    fr = md.frames[robot.frame_id]
    # the task point in its joint's frame: the frame's translation (its rotation does not move it)
    tool = np.array(fr.placement.translation, float)
    arm = np.array(getattr(md, "armature", np.zeros(n)), float).reshape(-1)
    if arm.size != n:
        arm = np.zeros(n)
    return Chain(n=n, m=int(robot.m), rot=np.ascontiguousarray(rot),
                 pos=np.ascontiguousarray(pos), axis=np.ascontiguousarray(axis),
                 mass=np.ascontiguousarray(mass), lever=np.ascontiguousarray(lever),
                 inertia=np.ascontiguousarray(inertia), tool=tool, tool_link=int(fr.parentJoint) - 1,
                 armature=np.ascontiguousarray(arm), tau_max=np.array(robot.tau_max, float))


# -- small vector helpers (3-vectors as arrays; inlined by the compiler) ---------------------------
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


def _mcross(a, b, out):
    """Motion cross product of spatial vectors (ω, v): (ω_a × ω_b, ω_a × v_b + v_a × ω_b)."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    out[3] = a[1] * b[5] - a[2] * b[4] + a[4] * b[2] - a[5] * b[1]
    out[4] = a[2] * b[3] - a[0] * b[5] + a[5] * b[0] - a[3] * b[2]
    out[5] = a[0] * b[4] - a[1] * b[3] + a[3] * b[1] - a[4] * b[0]


def _dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


def _inertia_times(mc, hc, Ic, s, out):
    """Composite spatial inertia (mass mc, first moment hc = Σ m c, rotational inertia Ic about
    the origin) times the motion s = (ω, v): the force (Ic ω + hc × v, mc v − hc × ω)."""
    w0, w1, w2, v0, v1, v2 = s[0], s[1], s[2], s[3], s[4], s[5]
    out[0] = Ic[0, 0] * w0 + Ic[0, 1] * w1 + Ic[0, 2] * w2 + hc[1] * v2 - hc[2] * v1
    out[1] = Ic[1, 0] * w0 + Ic[1, 1] * w1 + Ic[1, 2] * w2 + hc[2] * v0 - hc[0] * v2
    out[2] = Ic[2, 0] * w0 + Ic[2, 1] * w1 + Ic[2, 2] * w2 + hc[0] * v1 - hc[1] * v0
    out[3] = mc * v0 - (hc[1] * w2 - hc[2] * w1)
    out[4] = mc * v1 - (hc[2] * w0 - hc[0] * w2)
    out[5] = mc * v2 - (hc[0] * w1 - hc[1] * w0)


# -- the kernels -----------------------------------------------------------------------------------
def kinematics(rot, pos, axis, tool, tool_link, q, R, P, Z, xw, J3):
    """Forward kinematics at q: world rotation R[i], origin P[i], axis Z[i] of every joint frame, the task
    point xw (3,) (f(q) of (1.1): its first m entries) and its 3 x n Jacobian J3 (J of (1.2): the first
    m rows), J_j = z_j × (x − p_j) up to the task point's link, 0 beyond."""
    n = q.shape[0]
    Rp = np.eye(3)
    pp = np.zeros(3)
    A = np.empty((3, 3))
    for i in range(n):
        # R_i = R_{i-1} · placement_i · Rot(axis_i, q_i); p_i = p_{i-1} + R_{i-1} t_i
        for a in range(3):
            P[i, a] = pp[a] + Rp[a, 0] * pos[i, 0] + Rp[a, 1] * pos[i, 1] + Rp[a, 2] * pos[i, 2]
        for a in range(3):
            for b in range(3):
                A[a, b] = Rp[a, 0] * rot[i, 0, b] + Rp[a, 1] * rot[i, 1, b] + Rp[a, 2] * rot[i, 2, b]
        k0, k1, k2 = axis[i, 0], axis[i, 1], axis[i, 2]
        c, s = np.cos(q[i]), np.sin(q[i])
        C = 1.0 - c
        # Rodrigues: Rot = c I + s [k]x + (1 − c) k kᵀ
        r00 = c + C * k0 * k0
        r01 = C * k0 * k1 - s * k2
        r02 = C * k0 * k2 + s * k1
        r10 = C * k1 * k0 + s * k2
        r11 = c + C * k1 * k1
        r12 = C * k1 * k2 - s * k0
        r20 = C * k2 * k0 - s * k1
        r21 = C * k2 * k1 + s * k0
        r22 = c + C * k2 * k2
        for a in range(3):
            a0, a1, a2 = A[a, 0], A[a, 1], A[a, 2]
            R[i, a, 0] = a0 * r00 + a1 * r10 + a2 * r20
            R[i, a, 1] = a0 * r01 + a1 * r11 + a2 * r21
            R[i, a, 2] = a0 * r02 + a1 * r12 + a2 * r22
            # the joint's own rotation leaves its axis fixed: z_i = A k
            Z[i, a] = a0 * k0 + a1 * k1 + a2 * k2
        for a in range(3):
            pp[a] = P[i, a]
            for b in range(3):
                Rp[a, b] = R[i, a, b]
    t = tool_link
    for a in range(3):
        xw[a] = P[t, a] + R[t, a, 0] * tool[0] + R[t, a, 1] * tool[1] + R[t, a, 2] * tool[2]
    d = np.empty(3)
    col = np.empty(3)
    for j in range(n):
        if j > t:
            J3[0, j] = J3[1, j] = J3[2, j] = 0.0
            continue
        for a in range(3):
            d[a] = xw[a] - P[j, a]
        _cross(Z[j], d, col)
        for a in range(3):
            J3[a, j] = col[a]


def spatial_axes(P, Z, S):
    """S[j] = (z_j, p_j × z_j): joint j's motion axis at the world origin."""
    n = P.shape[0]
    for j in range(n):
        S[j, 0], S[j, 1], S[j, 2] = Z[j, 0], Z[j, 1], Z[j, 2]
        S[j, 3] = P[j, 1] * Z[j, 2] - P[j, 2] * Z[j, 1]
        S[j, 4] = P[j, 2] * Z[j, 0] - P[j, 0] * Z[j, 2]
        S[j, 5] = P[j, 0] * Z[j, 1] - P[j, 1] * Z[j, 0]


def composite_inertias(mass, lever, inertia, R, P, mc, hc, Ic):
    """Composite inertias of links l…n at the world origin, l = n−1 … 0: mass mc[l], first
    moment hc[l] = Σ m_i c_i and rotational inertia Ic[l] = Σ (R_i I_i R_iᵀ − m_i [c_i]×²)."""
    n = mass.shape[0]
    c = np.empty(3)
    tm = 0.0
    th = np.zeros(3)
    tI = np.zeros((3, 3))
    RI = np.empty((3, 3))
    for i in range(n - 1, -1, -1):
        mi = mass[i]
        for a in range(3):
            c[a] = P[i, a] + R[i, a, 0] * lever[i, 0] + R[i, a, 1] * lever[i, 1] + R[i, a, 2] * lever[i, 2]
        for a in range(3):
            for b in range(3):
                RI[a, b] = (R[i, a, 0] * inertia[i, 0, b] + R[i, a, 1] * inertia[i, 1, b]
                            + R[i, a, 2] * inertia[i, 2, b])
        cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
        for a in range(3):
            for b in range(3):
                v = RI[a, 0] * R[i, b, 0] + RI[a, 1] * R[i, b, 1] + RI[a, 2] * R[i, b, 2]
                # −[c]×² = ‖c‖² I − c cᵀ
                v -= mi * c[a] * c[b]
                if a == b:
                    v += mi * cc
                tI[a, b] += v
        tm += mi
        for a in range(3):
            th[a] += mi * c[a]
        mc[i] = tm
        for a in range(3):
            hc[i, a] = th[a]
            for b in range(3):
                Ic[i, a, b] = tI[a, b]


def inertia_matrix(S, mc, hc, Ic, armature, M, F):
    """M_jl = S_jᵀ I^c_max(j,l) S_l (1.32) (composite rigid bodies), plus the armature on the
    diagonal; F[l] = I^c_l S_l is kept for ∂M/∂q."""
    n = S.shape[0]
    for l in range(n):
        _inertia_times(mc[l], hc[l], Ic[l], S[l], F[l])
    for l in range(n):
        for j in range(l + 1):
            v = _dot6(S[j], F[l])
            M[j, l] = v
            M[l, j] = v
        M[l, l] += armature[l]


def inertia_derivative(S, mc, hc, Ic, F, dM):
    """dM[r] = ∂M/∂q_r, shape (n, n, n), from the formula in the module docstring."""
    n = S.shape[0]
    X = np.empty((n, n, 6))  # X[j, r] = S_j × S_r for j < r (the only pairs the formula takes)
    Y = np.empty((n, n, 6))  # Y[r, l] = I^c_r S_l for l < r
    for r in range(n):
        for j in range(r):
            _mcross(S[j], S[r], X[j, r])
            _inertia_times(mc[r], hc[r], Ic[r], S[j], Y[r, j])
    for l in range(n):
        for j in range(l + 1):
            for r in range(j + 1):
                dM[r, j, l] = 0.0
                dM[r, l, j] = 0.0
            for r in range(j + 1, l + 1):
                v = _dot6(X[j, r], F[l])
                dM[r, j, l] = v
                dM[r, l, j] = v
            for r in range(l + 1, n):
                v = _dot6(X[j, r], Y[r, l]) + _dot6(Y[r, j], X[l, r])
                dM[r, j, l] = v
                dM[r, l, j] = v


def jacobian_derivative(Z, J3, tool_link, m, dJ):
    """dJ[r] = ∂J/∂q_r (n, m, n): column j is z_r × J_j (r ≤ j) or z_j × J_r (r > j), from J3's columns."""
    n = Z.shape[0]
    o = np.empty(3)
    b = np.empty(3)
    for r in range(n):
        for j in range(n):
            if j > tool_link or r > tool_link:
                for k in range(m):
                    dJ[r, k, j] = 0.0
                continue
            c = j if r <= j else r
            for k in range(3):
                b[k] = J3[k, c]
            _cross(Z[r] if r <= j else Z[j], b, o)
            for k in range(m):
                dJ[r, k, j] = o[k]


def _pass(ch, q, hessian=True):
    """One pass over the chain at q: f(q) (3,), J (3, n), M, ∂M/∂q, ∂J/∂q (not computed, left empty,
    when not ``hessian``), and the joint origins, axes and composite masses and first moments the
    gravity torque needs."""
    n = q.shape[0]
    R = np.empty((n, 3, 3))
    P = np.empty((n, 3))
    Z = np.empty((n, 3))
    xw = np.empty(3)
    J3 = np.empty((3, n))
    kinematics(ch.rot, ch.pos, ch.axis, ch.tool, ch.tool_link, q, R, P, Z, xw, J3)
    S = np.empty((n, 6))
    spatial_axes(P, Z, S)
    mc = np.empty(n)
    hc = np.empty((n, 3))
    Ic = np.empty((n, 3, 3))
    composite_inertias(ch.mass, ch.lever, ch.inertia, R, P, mc, hc, Ic)
    M = np.empty((n, n))
    F = np.empty((n, 6))
    inertia_matrix(S, mc, hc, Ic, ch.armature, M, F)
    dM = np.empty((n, n, n))
    inertia_derivative(S, mc, hc, Ic, F, dM)
    dJ = np.empty((n, ch.m, n) if hessian else (0, ch.m, n))
    if hessian:
        jacobian_derivative(Z, J3, ch.tool_link, ch.m, dJ)
    return xw, J3, M, dM, dJ, P, Z, mc, hc


def model_terms(ch, q):
    """f(q) (1.1), J (1.2), M (1.32), ∂M/∂q (n, n, n) and ∂J/∂q (n, m, n) of the chain at q, in one pass."""
    xw, J3, M, dM, dJ, P, Z, mc, hc = _pass(ch, q)
    return xw[:ch.m], J3[:ch.m], M, dM, dJ


def _coriolis_gravity(dM, P, Z, mc, hc, gravity, qd):
    """S_ij = ½ Σ_k (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k (1.34)-(1.35) and g_i = −γ · (z_i ×
    (h^c_i − m^c_i p_i)) (gravity's work on links i…n about joint i), from a pass's terms."""
    n = qd.shape[0]
    S = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            v = 0.0
            for k in range(n):
                v += (dM[k, i, j] + dM[j, i, k] - dM[i, j, k]) * qd[k]
            S[i, j] = 0.5 * v
    g = np.empty(n)
    arm = np.empty(3)
    tw = np.empty(3)
    for i in range(n):
        for a in range(3):
            arm[a] = hc[i, a] - mc[i] * P[i, a]
        _cross(Z[i], arm, tw)
        g[i] = -(gravity[0] * tw[0] + gravity[1] * tw[1] + gravity[2] * tw[2])
    return S, g


def dynamics_terms(ch, gravity, q, qd):
    """``Robot.dynamics(q, q̇)``'s terms from one pass: x, ẋ = J q̇, J, h = Σ_r q̇_r (∂J/∂q_r) q̇ (1.29), M,
    S_ij = ½ Σ_k (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k (1.34)-(1.35), g_i = −γ · (z_i × (h^c_i −
    m^c_i p_i)) (gravity's work on links i…n about joint i) and n = S q̇ + g."""
    xw, J3, M, dM, dJ, P, Z, mc, hc = _pass(ch, q)
    n, m = q.shape[0], ch.m
    S, g = _coriolis_gravity(dM, P, Z, mc, hc, gravity, qd)
    h = np.zeros(m)
    for r in range(n):
        for a in range(m):
            v = 0.0
            for j in range(n):
                v += dJ[r, a, j] * qd[j]
            h[a] += v * qd[r]
    J = J3[:m].copy()
    return xw[:m].copy(), J.dot(qd), J, h, M, S, g, S.dot(qd) + g


def preview_terms(ch, gravity, q, qd):
    """What a preview method takes at its k+ state from :func:`dynamics_terms`: M, S, g and J, the same
    numbers, without the terms it drops (∂J/∂q and h, x, ẋ, n)."""
    xw, J3, M, dM, dJ, P, Z, mc, hc = _pass(ch, q, False)
    S, g = _coriolis_gravity(dM, P, Z, mc, hc, gravity, qd)
    return M, S, g, J3[:ch.m].copy()


def task_point(ch, q):
    """f(q) (1.1) alone."""
    n = q.shape[0]
    xw = np.empty(3)
    kinematics(ch.rot, ch.pos, ch.axis, ch.tool, ch.tool_link, q, np.empty((n, 3, 3)), np.empty((n, 3)),
               np.empty((n, 3)), xw, np.empty((3, n)))
    return xw[:ch.m]


def pack(ch: Chain) -> np.ndarray:
    """The chain's arrays in one vector (:func:`unpack` gives them back in compiled code): a
    call from Python then unboxes one array instead of a tuple of twelve."""
    return np.concatenate([ch.rot.ravel(), ch.pos.ravel(), ch.axis.ravel(), ch.mass, ch.lever.ravel(),
                           ch.inertia.ravel(), ch.tool, ch.armature, ch.tau_max])


def unpack(geo, n, m, tool_link):
    """The :class:`Chain` of :func:`pack`'s vector (views of it)."""
    o1 = 9 * n  # the offsets of pack's pieces, as plain integers
    o2 = o1 + 3 * n
    o3 = o2 + 3 * n
    o4 = o3 + n
    o5 = o4 + 3 * n
    o6 = o5 + 9 * n
    o7 = o6 + 3
    o8 = o7 + n
    return Chain(n, m, geo[:o1].reshape((n, 3, 3)), geo[o1:o2].reshape((n, 3)), geo[o2:o3].reshape((n, 3)),
                 geo[o3:o4], geo[o4:o5].reshape((n, 3)), geo[o5:o6].reshape((n, 3, 3)), geo[o6:o7], tool_link,
                 geo[o7:o8], geo[o8:o8 + n])


class Terms(NamedTuple):
    """Model terms at one q, from :func:`terms` (for tests and inspection)."""

    x: np.ndarray
    J: np.ndarray
    M: np.ndarray
    dM: np.ndarray
    dJ: np.ndarray


def terms(ch: Chain, q) -> Terms:
    """f(q), J, M, ∂M/∂q (n, n, n) and ∂J/∂q (n, m, n) of the chain at q (compiled)."""
    from labkit.ch2 import fast

    return Terms(*fast.compiled().chain.model_terms(ch, np.ascontiguousarray(q, dtype=float)))
