"""Global minimum-time point-to-point motion (2.31) by direct collocation (CasADi + IPOPT).

The thesis compares its two-step methods with a "global" time-optimal motion (Sec. 2.3, Fig. 2.3):
solve the PTP problem (2.31) from q0 at rest to a terminal constraint, either the task position
(2.32)/(2.34) f(q(t_f)) = x_f or a joint configuration (2.35) q(t_f) = q_f, read off the Cartesian
curve the optimal motion traces (:func:`cartesian_path_of`), and hand that curve to ACC/WPV/PGV.

The thesis used OptimTraj (MATLAB). Here the same transcription is written in CasADi:

* state χ = (q, q̇), control τ, N intervals of length h = t_f / N, t_f a decision variable;
* dynamics τ = M(q) q̈ + n(q, q̇) imposed at every collocation point in the implicit form, with q̈ as
  an extra decision variable (identical to q̈ = M⁻¹(τ − n), without a symbolic inverse);
* ``"trapezoidal"``: χ_{k+1} − χ_k = h/2 (f_k + f_{k+1}), τ piecewise linear;
  ``"hermite-simpson"``: the separated Hermite-Simpson form with a midpoint per interval,
  τ piecewise quadratic.

M and n are written symbolically: in closed form for planar arms (:func:`planar_arm_dynamics`),
and by a symbolic recursive Newton-Euler pass over the Pinocchio kinematic tree for the spatial
arms (:func:`rnea_dynamics`), because ``pinocchio.casadi`` is not in the pin wheel.

IPOPT finds a *local* optimum; "global" is the thesis' word for "not restricted to a path". The
default initial guess is a straight joint-space line to the IK solution of x_f closest to q0.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional

import casadi as ca
import numpy as np

from labkit.errors import InfeasibleError, InputError

SCHEMES = ("trapezoidal", "hermite-simpson")


# ------------------------------------------------------------------------------------------------
# symbolic kinematics and dynamics
# ------------------------------------------------------------------------------------------------
@dataclass
class SymbolicModel:
    """CasADi Functions of one robot: ``fk(q) -> x`` (m,), ``M(q)`` (n, n), ``n(q, qd)`` (n,) and
    ``residual(q, qd, qdd, tau) = M qdd + n − tau`` (n,)."""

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
    """Link lengths a_i (joint i to joint i+1, last one to the task point), COM levers (cx, cy),
    masses and z inertias about the COM, read from the Pinocchio model."""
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
    th = [None] * n
    acc = 0
    for i in range(n):
        acc = acc + q[i]
        th[i] = acc
    M = ca.SX.zeros(n, n)
    U = 0
    g0 = np.array(robot.model.gravity.linear[:2], float)
    for i in range(n):
        # Jacobian columns of COM i
        cols = []
        for j in range(n):
            if j > i:
                cols.append(ca.SX.zeros(2))
                continue
            col = _drot2(th[i], lever[i])
            for ll in range(j, i):
                col = col + _drot2(th[ll], a[ll])
            cols.append(col)
        Jc = ca.horzcat(*cols)
        w = ca.DM([[1.0 if j <= i else 0.0 for j in range(n)]])  # θ_i depends on q_1..q_i
        M = M + mass[i] * (Jc.T @ Jc) + izz[i] * (w.T @ w)
        pc = ca.DM(base)
        for ll in range(i):
            pc = pc + _rot2(th[ll], a[ll])
        pc = pc + _rot2(th[i], lever[i])
        U = U - mass[i] * ca.dot(ca.DM(g0), pc)
    c = ca.SX.zeros(n)
    dM = [ca.jacobian(M[:, k], q) for k in range(n)]  # dM[k][i, l] = ∂M_ik/∂q_l
    for i in range(n):
        ci = 0
        for j in range(n):
            for k in range(n):
                ci = ci + (dM[j][i, k] - 0.5 * dM[j][k, i]) * qd[j] * qd[k]
        c[i] = ci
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
    """Inverse dynamics τ = M(q) q̈ + n(q, q̇) (1.32) by the recursive Newton-Euler algorithm over the
    Pinocchio kinematic tree, in CasADi SX (each body in its own joint frame; gravity enters as a
    base acceleration −g₀)."""
    md = robot.model
    tree = _kinematic_tree(robot, q)
    nb = len(tree)
    w = {0: ca.DM.zeros(3)}
    wd = {0: ca.DM.zeros(3)}
    a = {0: -ca.DM(md.gravity.linear)}
    F, Nm = {}, {}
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
        F[i] = I.mass * ac
        Nm[i] = Ic @ wd[i] + ca.cross(w[i], Ic @ w[i]) + ca.cross(c, F[i])
    f = {i: F[i] for i in F}
    nn = {i: Nm[i] for i in Nm}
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
    """The CasADi model of ``robot``: ``kind="planar"`` (closed form, planar arms), ``"rnea"`` (any
    arm of revolute joints) or ``"auto"`` (planar when the arm is planar)."""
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


# ------------------------------------------------------------------------------------------------
# initial guess
# ------------------------------------------------------------------------------------------------
def ik_closest(robot, q0, xf, iters: int = 200, tol: float = 1e-12) -> np.ndarray:
    """A configuration q with f(q) = x_f reached from q0 by Newton steps Δq = J#(x_f − f(q)):
    each step is the minimum-norm joint change, so the result is an IK solution near q0.
    Raises WorkspaceError if x_f is not reached (outside the workspace or a singular path)."""
    from labkit.errors import WorkspaceError

    q = np.array(q0, float)
    xf = np.asarray(xf, float)
    for _ in range(iters):
        e = xf - robot.fk(q)
        if float(e @ e) < tol:
            return q
        J = robot.J(q)
        # damped so that a target at the workspace boundary does not blow the step up
        lam = 1e-6
        dq = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(robot.m), e)
        step = np.linalg.norm(dq)
        if step > 0.5:  # keep Newton in its basin on long moves
            dq *= 0.5 / step
        q = q + dq
    raise WorkspaceError(f"x_f = {xf.tolist()} is not reachable from q0 = {np.round(q0, 4).tolist()} "
                         f"(remaining error {np.linalg.norm(xf - robot.fk(q)):.3g} m); give a task "
                         f"position inside the workspace of {robot.name} or pass qf=")


def _quintic(sig):
    """Rest-to-rest blend s(σ) = 10σ³ − 15σ⁴ + 6σ⁵ and its first two σ-derivatives."""
    s = sig ** 3 * (10 - 15 * sig + 6 * sig ** 2)
    sp = 30 * sig ** 2 * (1 - sig) ** 2
    spp = 60 * sig * (1 - sig) * (1 - 2 * sig)
    return s, sp, spp


def straight_line_guess(robot, q0, qf, tau_max, qd_max, samples: int = 41) -> float:
    """The duration T at which the straight joint line q0 → q_f, timed by a quintic blend, just meets
    the velocity and torque bounds: an upper bound on the optimal t_f, used as its first guess.

    With σ = t/T, q̇ = Δq s'/T and q̈ = Δq s''/T², so τ − g = (M Δq s'' + c(Δq s'))/T²; the bound
    |τ_i| ≤ τ_max,i gives T² ≥ |M Δq s'' + c|_i / (τ_max,i − |g_i|)."""
    dq = np.asarray(qf, float) - np.asarray(q0, float)
    T = 1e-2
    for sig in np.linspace(0, 1, samples):
        s, sp, spp = _quintic(sig)
        q = q0 + s * dq
        g = robot.g(q)
        room = np.asarray(tau_max) - np.abs(g)
        if np.any(room <= 0):
            continue  # gravity alone saturates here; the NLP decides
        dyn = robot.rnea(q, dq * sp, dq * spp) - g
        T = max(T, math.sqrt(float(np.max(np.abs(dyn) / room))))
        with np.errstate(divide="ignore"):
            vel = np.abs(dq * sp) / np.asarray(qd_max)
        T = max(T, float(np.max(vel)))
    return T


# ------------------------------------------------------------------------------------------------
# the result
# ------------------------------------------------------------------------------------------------
@dataclass
class CollocationResult:
    """Solution of (2.31). Knot arrays have N+1 rows; ``mid`` holds the Hermite-Simpson midpoints."""

    robot: str
    scheme: str
    N: int
    tf: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    status: str
    success: bool
    iterations: int
    solve_time: float
    terminal: str  # "xf" (2.34) or "qf" (2.35)
    target: np.ndarray
    q0: np.ndarray
    tau_bound: np.ndarray
    qd_bound: np.ndarray
    tf_guess: float
    dynamics_kind: str
    mid: Optional[dict] = None
    notes: list = field(default_factory=list)
    tau_scale: float = 1.0
    qd_scale: float = 1.0

    @property
    def h(self) -> float:
        return self.tf / self.N

    def sample(self, t) -> tuple:
        """q(t), q̇(t), τ(t) from the interpolants of the transcription: trapezoidal → state
        quadratic, τ linear; Hermite-Simpson → state cubic, τ quadratic (Kelly 2017, Sec. 3-4)."""
        t = np.clip(np.atleast_1d(np.asarray(t, float)), 0.0, self.tf)
        h = self.h
        k = np.minimum((t / h).astype(int), self.N - 1)
        tau_ = (t - k * h)[:, None]
        q0, q1 = self.q[k], self.q[k + 1]
        v0, v1 = self.qd[k], self.qd[k + 1]
        a0, a1 = self.qdd[k], self.qdd[k + 1]
        u0, u1 = self.tau[k], self.tau[k + 1]
        if self.scheme == "trapezoidal":
            q = q0 + v0 * tau_ + tau_ ** 2 / (2 * h) * (v1 - v0)
            qd = v0 + a0 * tau_ + tau_ ** 2 / (2 * h) * (a1 - a0)
            u = u0 + (u1 - u0) * tau_ / h
            return q, qd, u
        vm, am, um = self.mid["qd"][k], self.mid["qdd"][k], self.mid["tau"][k]

        def cubic(x0, f0, fm, f1):
            return (x0 + f0 * tau_ + 0.5 * (-3 * f0 + 4 * fm - f1) * tau_ ** 2 / h
                    + (2 * f0 - 4 * fm + 2 * f1) * tau_ ** 3 / (3 * h ** 2))

        q = cubic(q0, v0, vm, v1)
        qd = cubic(v0, a0, am, a1)
        sg = tau_ / h  # Lagrange quadratic through u0, um, u1 at σ = 0, 1/2, 1
        u = u0 * (2 * sg - 1) * (sg - 1) + um * 4 * sg * (1 - sg) + u1 * sg * (2 * sg - 1)
        return q, qd, u

    def to_dict(self) -> dict:
        return {
            "robot": self.robot, "scheme": self.scheme, "N": self.N, "tf": self.tf,
            "status": self.status, "success": self.success, "iterations": self.iterations,
            "solve_time": self.solve_time, "terminal": self.terminal, "target": self.target,
            "q0": self.q0, "tf_guess": self.tf_guess, "dynamics": self.dynamics_kind,
            "t": self.t, "q": self.q, "qd": self.qd, "tau": self.tau, "notes": self.notes,
        }


# ------------------------------------------------------------------------------------------------
# the NLP (2.31)
# ------------------------------------------------------------------------------------------------
def _as_vec(v, n, what):
    a = np.asarray(v, float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    a = a.reshape(-1)
    if a.size != n or not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be a number or {n} finite numbers, got {v!r}")
    return a


def _resample_init(init: "CollocationResult", N: int, scheme: str):
    """Warm start from another solution (any N or scheme): its interpolants at the new knots."""
    t = np.linspace(0, init.tf, N + 1)
    q, qd, u = init.sample(t)
    qdd = np.gradient(qd, t, axis=0)
    out = {"T": init.tf, "q": q, "qd": qd, "qdd": qdd, "tau": u}
    if scheme == "hermite-simpson":
        tm = (t[:-1] + t[1:]) / 2
        qm, qdm, um = init.sample(tm)
        out["mid"] = {"q": qm, "qd": qdm, "qdd": np.gradient(qdm, tm, axis=0) if N > 1 else qdd[:1], "tau": um}
    return out


def _line_init(robot, q0, qf, T, N, scheme):
    def at(sig):
        s, sp, spp = _quintic(sig)
        dq = qf - q0
        q = q0 + np.outer(s, dq)
        qd = np.outer(sp, dq) / T
        qdd = np.outer(spp, dq) / T ** 2
        tau = np.array([robot.rnea(a, b, c) for a, b, c in zip(q, qd, qdd)])
        return {"q": q, "qd": qd, "qdd": qdd, "tau": tau}

    sig = np.linspace(0, 1, N + 1)
    out = at(sig)
    out["T"] = T
    if scheme == "hermite-simpson":
        out["mid"] = at((sig[:-1] + sig[1:]) / 2)
    return out


def min_time_ptp(robot, q0, xf=None, qf=None, N: int = 60, qd0=0.0, qdf=0.0, tau_scale=1.0,
                 qd_scale=1.0, scheme: str = "trapezoidal", init=None,
                 solver_options: Optional[dict] = None, smoothing: float = 0.0) -> CollocationResult:
    """Minimum-time point-to-point motion (2.31) by direct collocation.

        min t_f  s.t.  τ = M(q) q̈ + n(q, q̇),  q_min ≤ q ≤ q_max,  |q̇| ≤ qd_scale·q̇_max,
                       |τ| ≤ tau_scale·τ_max,  q(0) = q0,  q̇(0) = qd0,  q̇(t_f) = qdf,
                       and (2.34) f(q(t_f)) = x_f  or  (2.35) q(t_f) = q_f.

    ``init``: None (straight joint line to the IK solution of x_f nearest q0, or to q_f, timed by
    :func:`straight_line_guess`), a :class:`CollocationResult` (warm start, any N/scheme) or a
    joint configuration to aim the straight-line guess at instead of the IK solution.
    ``solver_options``: IPOPT options (e.g. ``{"tol": 1e-10}``).
    ``smoothing`` (default 0, i.e. (2.31) as written): weight of a penalty Σ‖Δq̈‖²/N on the scaled
    accelerations added to t_f/t_guess, an option against the trapezoidal q̈ ringing on the fast
    spatial arms (it trades a little t_f for a motion that holds the bounds between knots).

    Raises InputError on malformed input and InfeasibleError with IPOPT's status on failure.

    Example:
        >>> import math
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> res = min_time_ptp(r, [3 * math.pi / 8, math.pi / 4, -math.pi / 4], xf=[-0.4, 0.8], N=20)
        >>> res.success, 0.2 < res.tf < 0.3
        (True, True)
    """
    n = robot.dof
    q0 = robot.check_q(q0, "q0")
    if (xf is None) == (qf is None):
        raise InputError("give exactly one terminal constraint: xf= (task position, eq. 2.34) or "
                         "qf= (final configuration, eq. 2.35)")
    if scheme not in SCHEMES:
        raise InputError(f"scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    if not isinstance(N, (int, np.integer)) or N < 2:
        raise InputError(f"N must be an integer ≥ 2 (number of collocation intervals), got {N!r}")
    if not (np.isscalar(smoothing) and np.isfinite(smoothing) and smoothing >= 0):
        raise InputError(f"smoothing must be a number ≥ 0 (0 = pure minimum time), got {smoothing!r}")
    for val, what in ((tau_scale, "tau_scale"), (qd_scale, "qd_scale")):
        if not (np.isscalar(val) and np.isfinite(val) and val > 0):
            raise InputError(f"{what} must be a positive number (fraction of the robot's bounds), got {val!r}")
    qd0 = _as_vec(qd0, n, "qd0")
    qdf = _as_vec(qdf, n, "qdf")
    tau_b = robot.tau_max * float(tau_scale)
    qd_b = robot.qd_max * float(qd_scale)
    for v, what in ((qd0, "qd0"), (qdf, "qdf")):
        if np.any(np.abs(v) > qd_b):
            raise InputError(f"{what} = {v.tolist()} exceeds the velocity bound {qd_b.tolist()}")
    if xf is not None:
        xf = _as_vec(xf, robot.m, "xf")
        terminal, target = "xf", xf
    else:
        qf = robot.check_q(qf, "qf")
        terminal, target = "qf", qf
    for v, what in ([(q0, "q0")] + ([(qf, "qf")] if qf is not None else [])):
        if np.any(v < robot.q_min) or np.any(v > robot.q_max):
            raise InputError(f"{what} = {np.round(v, 4).tolist()} is outside the joint limits "
                             f"[{robot.q_min.tolist()}, {robot.q_max.tolist()}]")

    # -- initial guess ---------------------------------------------------------------------------
    if isinstance(init, CollocationResult):
        guess = _resample_init(init, int(N), scheme)
        T0 = guess["T"]
    else:
        if init is not None:
            q_aim = robot.check_q(init, "init (aim configuration)")
        elif terminal == "xf":
            q_aim = ik_closest(robot, q0, xf)
        else:
            q_aim = qf
        T0 = straight_line_guess(robot, q0, q_aim, tau_b, qd_b)
        guess = _line_init(robot, q0, q_aim, T0, int(N), scheme)
    T_ref = max(T0, 1e-2)

    sm = symbolic_model(robot)
    nlp, bounds, x0, unpack = _build_nlp(sm, robot, int(N), scheme, q0, qd0, qdf, terminal, target,
                                         tau_b, qd_b, guess, T_ref, float(smoothing))
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": 3000, "ipopt.tol": 1e-8}
    for k, v in (solver_options or {}).items():
        opts[k if "." in k or k in ("print_time",) else f"ipopt.{k}"] = v
    solver = ca.nlpsol("ptp", "ipopt", nlp, opts)
    t0 = time.perf_counter()
    sol = solver(x0=x0, **bounds)
    dt = time.perf_counter() - t0
    st = solver.stats()
    status = str(st.get("return_status", "unknown"))
    ok = bool(st.get("success", False)) or status == "Solved_To_Acceptable_Level"
    if not ok:
        raise InfeasibleError(
            f"IPOPT did not solve the minimum-time problem (2.31) for {robot.name}: status {status} "
            f"after {st.get('iter_count', '?')} iterations; try another init= (e.g. a different IK "
            f"branch), more intervals N, or check that the target is reachable under the bounds")
    parts = unpack(np.array(sol["x"]).ravel())
    T = float(parts["T"])
    res = CollocationResult(
        robot=robot.name, scheme=scheme, N=int(N), tf=T, t=np.linspace(0, T, int(N) + 1),
        q=parts["q"], qd=parts["qd"], qdd=parts["qdd"], tau=parts["tau"], status=status,
        success=True, iterations=int(st.get("iter_count", -1)), solve_time=dt, terminal=terminal,
        target=np.array(target), q0=q0, tau_bound=tau_b, qd_bound=qd_b, tf_guess=T0,
        dynamics_kind=sm.kind, mid=parts.get("mid"), tau_scale=float(tau_scale),
        qd_scale=float(qd_scale))
    if smoothing > 0:
        res.notes.append(f"objective t_f/t_guess + {smoothing:g}·Σ‖Δq̈‖²/N (smoothing), not pure (2.31)")
    if status == "Solved_To_Acceptable_Level":
        res.notes.append("IPOPT stopped at its 'acceptable' tolerance, not the requested one")
    return res


def _build_nlp(sm, robot, N, scheme, q0, qd0, qdf, terminal, target, tau_b, qd_b, guess, T_ref,
               smoothing=0.0):
    """Decision vector w = [T/T_ref, q, q̇/v_ref, q̈/a_ref, τ/τ_ref (, midpoints)], scaled to O(1)
    because the raw torques (tens of Nm), velocities and t_f (tenths of s) differ by orders of
    magnitude; constraints are scaled the same way."""
    n = robot.dof
    hs = scheme == "hermite-simpson"
    v_ref = np.where(np.isfinite(qd_b), qd_b, 1.0)
    u_ref = np.where(np.isfinite(tau_b), tau_b, 1.0)
    a_ref = v_ref / T_ref
    K = N + 1
    Ts = ca.SX.sym("T")
    Q, V, A, U = (ca.SX.sym(s, n, K) for s in ("Q", "V", "A", "U"))
    blocks = [Ts, ca.vec(Q), ca.vec(V), ca.vec(A), ca.vec(U)]
    if hs:
        Qm, Vm, Am, Um = (ca.SX.sym(s, n, N) for s in ("Qm", "Vm", "Am", "Um"))
        blocks += [ca.vec(Qm), ca.vec(Vm), ca.vec(Am), ca.vec(Um)]
    w = ca.vertcat(*blocks)
    vr, ar, ur = ca.DM(v_ref), ca.DM(a_ref), ca.DM(u_ref)

    def rep(d, cols):
        return ca.repmat(d, 1, cols)

    T = Ts * T_ref
    h = T / N
    qv, vv, av, uv = Q, V * rep(vr, K), A * rep(ar, K), U * rep(ur, K)
    g, lbg = [], []
    res = sm.residual.map(K)(qv, vv, av, uv) / rep(ur, K)
    g.append(ca.vec(res))
    dq = (qv[:, 1:] - qv[:, :-1])
    dv = (vv[:, 1:] - vv[:, :-1])
    if not hs:
        g.append(ca.vec(dq - h / 2 * (vv[:, :-1] + vv[:, 1:])))
        g.append(ca.vec((dv - h / 2 * (av[:, :-1] + av[:, 1:])) / rep(vr, N)))
    else:
        qm, vm, am, um = Qm, Vm * rep(vr, N), Am * rep(ar, N), Um * rep(ur, N)
        g.append(ca.vec(sm.residual.map(N)(qm, vm, am, um) / rep(ur, N)))
        g.append(ca.vec(qm - (qv[:, :-1] + qv[:, 1:]) / 2 - h / 8 * (vv[:, :-1] - vv[:, 1:])))
        g.append(ca.vec((vm - (vv[:, :-1] + vv[:, 1:]) / 2 - h / 8 * (av[:, :-1] - av[:, 1:])) / rep(vr, N)))
        g.append(ca.vec(dq - h / 6 * (vv[:, :-1] + 4 * vm + vv[:, 1:])))
        g.append(ca.vec((dv - h / 6 * (av[:, :-1] + 4 * am + av[:, 1:])) / rep(vr, N)))
    if terminal == "xf":
        g.append(sm.fk(qv[:, -1]) - ca.DM(target))
    else:
        g.append(qv[:, -1] - ca.DM(target))
    gg = ca.vertcat(*g)
    f = Ts
    if smoothing > 0:
        # Σ‖Δq̈‖² in the scaled variables: damps the knot-to-knot q̈ ringing the trapezoid rule
        # cannot see (it shows as velocity overshoot between knots on fast, velocity-bound arms)
        f = f + smoothing / N * ca.sumsqr(A[:, 1:] - A[:, :-1])
    nlp = {"x": w, "f": f, "g": gg}

    inf = np.inf
    # bounds, in the scaled variables
    qlo = np.where(np.isfinite(robot.q_min), robot.q_min, -inf)
    qhi = np.where(np.isfinite(robot.q_max), robot.q_max, inf)
    vb = np.where(np.isfinite(qd_b), 1.0, inf)
    ub_ = np.where(np.isfinite(tau_b), 1.0, inf)

    def tile(a, cols):
        return np.tile(np.asarray(a, float)[:, None], (1, cols))

    lQ, uQ = tile(qlo, K), tile(qhi, K)
    lQ[:, 0] = uQ[:, 0] = q0
    lV, uV = tile(-vb, K), tile(vb, K)
    lV[:, 0] = uV[:, 0] = qd0 / v_ref
    lV[:, -1] = uV[:, -1] = qdf / v_ref
    lA, uA = tile([-inf] * n, K), tile([inf] * n, K)
    lU, uU = tile(-ub_, K), tile(ub_, K)
    F = lambda a: a.ravel(order="F")  # noqa: E731  (casadi vec is column-major)
    lbx = [np.array([1e-4 / T_ref]), F(lQ), F(lV), F(lA), F(lU)]
    ubx = [np.array([20.0]), F(uQ), F(uV), F(uA), F(uU)]
    x0 = [np.array([guess["T"] / T_ref]), F(guess["q"].T), F((guess["qd"] / v_ref).T),
          F((guess["qdd"] / a_ref).T), F((guess["tau"] / u_ref).T)]
    if hs:
        lbx += [F(tile(qlo, N)), F(tile(-vb, N)), F(tile([-inf] * n, N)), F(tile(-ub_, N))]
        ubx += [F(tile(qhi, N)), F(tile(vb, N)), F(tile([inf] * n, N)), F(tile(ub_, N))]
        m = guess["mid"]
        x0 += [F(m["q"].T), F((m["qd"] / v_ref).T), F((m["qdd"] / a_ref).T), F((m["tau"] / u_ref).T)]
    ng = gg.shape[0]
    bounds = {"lbx": np.concatenate(lbx), "ubx": np.concatenate(ubx),
              "lbg": np.zeros(ng), "ubg": np.zeros(ng)}

    def unpack(x):
        i = 0

        def take(rows, cols):
            nonlocal i
            blk = x[i:i + rows * cols].reshape((rows, cols), order="F")
            i += rows * cols
            return blk.T.copy()

        out = {"T": x[0] * T_ref}
        i = 1
        out["q"] = take(n, K)
        out["qd"] = take(n, K) * v_ref
        out["qdd"] = take(n, K) * a_ref
        out["tau"] = take(n, K) * u_ref
        if hs:
            out["mid"] = {"q": take(n, N), "qd": take(n, N) * v_ref, "qdd": take(n, N) * a_ref,
                          "tau": take(n, N) * u_ref}
        return out

    return nlp, bounds, np.concatenate(x0), unpack


# ------------------------------------------------------------------------------------------------
# checking a solution and handing it on (Fig. 2.3)
# ------------------------------------------------------------------------------------------------
def check_solution(robot, res: CollocationResult, per_interval: int = 8, integrate: bool = True) -> dict:
    """How well a solution of (2.31) holds, measured independently of the NLP:

    * ``knot_tau_excess`` / ``knot_qd_excess``: the worst |τ_i|/τ_bound,i − 1 and |q̇_i|/q̇_bound,i − 1
      at the knots (≤ solver tolerance), and the same on the scheme's interpolants between the
      knots (``tau_excess``, ``qd_excess``), sampled ``per_interval`` times per interval;
    * ``q0_error``, ``qd0_error``, ``qdf_error``, ``terminal_error`` (‖f(q(t_f)) − x_f‖ or ‖q(t_f) − q_f‖);
    * ``residual``: max |M q̈ + n − τ| at the knots with Pinocchio's M and n;
    * with ``integrate``: the open-loop forward dynamics q̈ = aba(q, q̇, τ(t)) (Pinocchio) driven by the
      interpolated τ, integrated over each interval from the knot state (``defect_q``, ``defect_qd``:
      worst mismatch with the next knot) and over the whole horizon from (q0, q̇0) (``end_q_error``,
      ``end_qd_error``: drift at t_f, which grows with the collocation error).
    """
    from scipy.integrate import solve_ivp

    tb = np.where(np.isfinite(res.tau_bound), res.tau_bound, np.inf)
    vb = np.where(np.isfinite(res.qd_bound), res.qd_bound, np.inf)
    ts = np.linspace(0, res.tf, res.N * per_interval + 1)
    q_s, qd_s, u_s = res.sample(ts)
    out = {
        "knot_tau_excess": float(np.max(np.abs(res.tau) / tb) - 1),
        "knot_qd_excess": float(np.max(np.abs(res.qd) / vb) - 1),
        "tau_excess": float(np.max(np.abs(u_s) / tb) - 1),
        "qd_excess": float(np.max(np.abs(qd_s) / vb) - 1),
        "q0_error": float(np.max(np.abs(res.q[0] - res.q0))),
        "qd0_error": float(np.max(np.abs(res.qd[0]))),
        "qdf_error": float(np.max(np.abs(res.qd[-1]))),
        "residual": float(max(np.max(np.abs(robot.rnea(q, v, a) - u))
                              for q, v, a, u in zip(res.q, res.qd, res.qdd, res.tau))),
    }
    if res.terminal == "xf":
        out["terminal_error"] = float(np.linalg.norm(robot.fk(res.q[-1]) - res.target))
    else:
        out["terminal_error"] = float(np.linalg.norm(res.q[-1] - res.target))
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.inf)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.inf)
    out["q_limit_excess"] = float(max(np.max(lo - q_s), np.max(q_s - hi), -np.inf))
    if not integrate:
        return out
    n = robot.dof

    def rhs(t, y):
        _, _, u = res.sample([t])
        return np.concatenate([y[n:], robot.aba(y[:n], y[n:], u[0])])

    dq = dv = 0.0
    for k in range(res.N):
        y0 = np.concatenate([res.q[k], res.qd[k]])
        sol = solve_ivp(rhs, (res.t[k], res.t[k + 1]), y0, rtol=1e-10, atol=1e-12)
        y1 = sol.y[:, -1]
        dq = max(dq, float(np.max(np.abs(y1[:n] - res.q[k + 1]))))
        dv = max(dv, float(np.max(np.abs(y1[n:] - res.qd[k + 1]))))
    out["defect_q"], out["defect_qd"] = dq, dv
    # the knots of τ are kinks of the interpolant: integrate piece by piece so the step control sees them
    y = np.concatenate([res.q[0], res.qd[0]])
    for k in range(res.N):
        y = solve_ivp(rhs, (res.t[k], res.t[k + 1]), y, rtol=1e-10, atol=1e-12).y[:, -1]
    out["end_q_error"] = float(np.max(np.abs(y[:n] - res.q[-1])))
    out["end_qd_error"] = float(np.max(np.abs(y[n:] - res.qd[-1])))
    if res.terminal == "xf":
        out["end_task_error"] = float(np.linalg.norm(robot.fk(y[:n]) - res.target))
    return out


def cartesian_path_of(robot, res: CollocationResult, samples: Optional[int] = None):
    """The task-space curve of the optimal motion (Fig. 2.3): the points f(q*(t_k)) joined by a
    cubic spline parametrized by normalized chord length (:class:`labkit.paths.Spline`), the
    reference the two-step methods then follow from the same q0.

    ``samples=None`` uses the knots, as the thesis does ("a corresponding sequence of end-effector
    positions ... interpolated in the Cartesian space using cubic splines"); an integer resamples
    the motion at that many instants with the scheme's interpolant first.
    """
    from labkit.paths import Spline

    if samples is None:
        qs = res.q
    else:
        if int(samples) < 2:
            raise InputError(f"samples must be ≥ 2 (or None for the knots), got {samples!r}")
        qs, _, _ = res.sample(np.linspace(0, res.tf, int(samples)))
    pts = np.array([robot.fk(q) for q in qs])
    # a knot where the arm is at rest in task space (e.g. a pure self-motion step) would repeat a point
    keep = np.r_[True, np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9]
    keep[-1] = True
    pts = pts[keep]
    if len(pts) > 2 and np.linalg.norm(pts[-1] - pts[-2]) <= 1e-9:
        pts = np.delete(pts, -2, axis=0)
    return Spline(pts)


def joint_path_of(res: CollocationResult, param: str = "chord", samples: Optional[int] = None):
    """The joint path of the optimal motion as a :class:`labkit.ch2.joint_path.JointPath` (a not-a-knot
    cubic spline through the q samples), the input of TOPP in the thesis' check ("the joint path
    corresponding to the global time-optimal solution ... fed into the TOPP algorithm").

    ``param="chord"``: s = normalized joint-space chord length; ``"time"``: s = t / t_f (then
    q'(s) vanishes at the rest-to-rest ends). ``samples=None`` uses the knots; an integer resamples
    the motion with the scheme's interpolant first.
    """
    from labkit.ch2.joint_path import JointPath

    if param not in ("chord", "time"):
        raise InputError(f"param must be 'chord' or 'time', got {param!r}")
    if samples is None:
        t, q = res.t, res.q
    else:
        if int(samples) < 2:
            raise InputError(f"samples must be ≥ 2 (or None for the knots), got {samples!r}")
        t = np.linspace(0, res.tf, int(samples))
        q, _, _ = res.sample(t)
    if param == "time":
        s = t / res.tf
    else:
        step = np.linalg.norm(np.diff(q, axis=0), axis=1)
        keep = np.r_[True, step > 1e-12]
        q, step = q[keep], step[step > 1e-12]
        s = np.concatenate([[0.0], np.cumsum(step)]) / step.sum()
    return JointPath(s, q, info={"source": "collocation", "param": param, "tf": res.tf})


def topp_gap(robot, res: CollocationResult, grid: int = 1000, param: str = "chord",
             samples: Optional[int] = None) -> dict:
    """t_f of TOPP (labkit.ch2.topp, rest to rest, the same torque and velocity bounds) on the
    collocation joint path, beside the collocation t_f. The thesis found them "exactly equal";
    here TOPP enforces the bounds everywhere along the spline while collocation enforces them at
    its points only, so TOPP's time is a little longer and the gap shrinks as N grows.
    """
    from labkit.ch2 import topp

    jp = joint_path_of(res, param=param, samples=samples)
    tr = topp.solve(robot, jp, tau_scale=res.tau_scale, qd_scale=res.qd_scale,
                    velocity_limits=bool(np.all(np.isfinite(res.qd_bound))), grid=int(grid))
    return {"tf_collocation": res.tf, "tf_topp": float(tr.tf), "gap": float(tr.tf) - res.tf,
            "gap_rel": (float(tr.tf) - res.tf) / res.tf, "param": param, "grid": int(grid),
            "N": res.N, "scheme": res.scheme}
