"""The minimum-time PTP problem (2.31) by direct collocation (CasADi + IPOPT), :func:`min_time_ptp`."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional

import casadi as ca
import numpy as np

from labkit import budget
from labkit.errors import InfeasibleError, InputError, WorkspaceError

from labkit.ch2.collocation.symbolic import SCHEMES, symbolic_model


# -- initial guess -------------------------------------------------------------------------------
def ik_closest(robot, q0, xf, iters: int = 200, tol: float = 1e-12) -> np.ndarray:
    """An IK solution of x_f near q0 by minimum-norm Newton steps J#(x_f − f(q)); WorkspaceError if not reached."""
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
    """The duration T at which the straight joint line q0 → q_f, timed by a quintic blend, just meets the
    velocity and torque bounds (an upper bound on t_f, its first guess): with σ = t/T, τ − g = (M Δq s''
    + c(Δq s'))/T², so |τ_i| ≤ τ_max,i gives T² ≥ |M Δq s'' + c|_i / (τ_max,i − |g_i|)."""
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


# -- the result ----------------------------------------------------------------------------------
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
        q0 = self.q[k]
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


# -- the NLP (2.31) ------------------------------------------------------------------------------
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
                       and (2.32) f(q(t_f)) = x_f ((2.34) for the planar arm)  or  (2.35) q(t_f) = q_f.

    ``init``: None (:func:`straight_line_guess` to the IK solution nearest q0, or to q_f), a
    :class:`CollocationResult` (warm start) or a configuration to aim that guess at; ``solver_options``:
    IPOPT's; ``smoothing`` (0: (2.31) as written): weight of Σ‖Δq̈‖²/N against trapezoidal q̈ ringing on
    the fast arms. InputError on bad input, InfeasibleError with IPOPT's status on failure.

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
    budget.check_count("intervals", int(N), int(N), budget.COLLOCATION_INTERVALS, "collocation intervals",
                       largest=lambda n: int(n), what="a whole number of intervals")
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
    """The NLP in w = [T/T_ref, q, q̇/v_ref, q̈/a_ref, τ/τ_ref (, midpoints)], variables and constraints O(1)."""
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
    g = []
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
    vb = np.where(np.isfinite(qd_b), 1.0, inf)
    ub_ = np.where(np.isfinite(tau_b), 1.0, inf)

    def tile(a, cols):
        return np.tile(np.asarray(a, float)[:, None], (1, cols))

    # q, q̇, q̈, τ: their scales (value = scaled variable × scale) and bounds, at the knots and midpoints
    keys, scale = ("q", "qd", "qdd", "tau"), (1.0, v_ref, a_ref, u_ref)
    lo, hi = (robot.q_min, -vb, [-inf] * n, -ub_), (robot.q_max, vb, [inf] * n, ub_)
    lK, uK = [tile(v, K) for v in lo], [tile(v, K) for v in hi]
    lK[0][:, 0] = uK[0][:, 0] = q0
    lK[1][:, 0] = uK[1][:, 0] = qd0 / v_ref
    lK[1][:, -1] = uK[1][:, -1] = qdf / v_ref
    F = lambda a: a.ravel(order="F")  # noqa: E731  (casadi vec is column-major)

    def scaled(d):
        return [F((d[k] / c).T) for k, c in zip(keys, scale)]

    lbx = [np.array([1e-4 / T_ref])] + [F(v) for v in lK]
    ubx = [np.array([20.0])] + [F(v) for v in uK]
    x0 = [np.array([guess["T"] / T_ref])] + scaled(guess)
    if hs:
        lbx += [F(tile(v, N)) for v in lo]
        ubx += [F(tile(v, N)) for v in hi]
        x0 += scaled(guess["mid"])
    ng = gg.shape[0]
    bounds = {"lbx": np.concatenate(lbx), "ubx": np.concatenate(ubx),
              "lbg": np.zeros(ng), "ubg": np.zeros(ng)}

    def unpack(x):
        i = 1

        def take(cols):
            nonlocal i
            out = {}
            for k, c in zip(keys, scale):
                out[k] = x[i:i + n * cols].reshape((n, cols), order="F").T.copy() * c
                i += n * cols
            return out

        out = {"T": x[0] * T_ref, **take(K)}
        if hs:
            out["mid"] = take(N)
        return out

    return nlp, bounds, np.concatenate(x0), unpack


# -- checking a solution and handing it on (Fig. 2.3) --------------------------------------------
