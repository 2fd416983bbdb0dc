"""Graded checks of Chapter 3 (ex05..ex09): the LQ problem and the torque-optimization problems.

For every "problem" function the grader compares (Q, r, A, b) with the reference, compares the
solution of the reference ``lq_solve`` on the student's tuple with the reference solution (so a
problem that is right up to a harmless scaling still earns that part), and checks properties
computed here from the robot model alone: the quadratic form reproduces the torque norms of
(3.10), (3.17), (3.25), (3.27) and the constraint rows reproduce the task equations.
"""
from __future__ import annotations

import numpy as np

from . import inputs as I
from .core import Call, Fail, Plan, Tally, check, rel_err, to_array, to_tuple

TOL = 1e-6
PROBLEM = ("Q", "r", "A", "b")


def _kkt(call, Q, r, A, b):
    """Minimizer of ½xᵀQx + rᵀx s.t. Ax = b by the KKT system (independent of any lq_solve)."""
    n, m = Q.shape[0], A.shape[0]
    K = np.block([[(Q + Q.T) / 2, A.T], [A, np.zeros((m, m))]])
    try:
        sol = np.linalg.solve(K, np.concatenate([-r, b]))
    except np.linalg.LinAlgError:
        raise Fail(f"{call.path}: your (Q, r, A, b) has no unique minimizer (singular KKT matrix): Q must be "
                   f"positive definite on null(A) and A of full row rank (input: {call.label})") from None
    return sol[:n]


def _ortho(J, w) -> float:
    """‖(I − J⁺J) w‖ relative to ‖w‖: zero when w lies in range(Jᵀ)."""
    return float(np.linalg.norm(I.null_basis_projector(J) @ w)) / max(1e-300, float(np.linalg.norm(w)))


# ============================================================ ex05_lq (3.1)-(3.9)
def _lq_cases(rng):
    cases = []
    for n, m, cond in ((3, 2, 10.0), (5, 3, 50.0), (6, 3, 200.0)):
        cases.append((f"random n = {n}, m = {m}", I.spd(rng, n, cond), rng.normal(size=n),
                      I.full_row_rank(rng, m, n), rng.normal(size=m)))
    rob = I.robot("ur10")
    q, qd = I.state(rob, rng)
    d = rob.dynamics(q, qd)
    cases.append(("MTN problem of the ur10", d.M @ d.M, d.M @ d.n, d.J, rng.normal(size=3) - d.h))
    return cases


@check("5.1", "ex05_lq", "lq_solve equals q̈* = A#_Q(b + AQ⁻¹r) − Q⁻¹r (3.8)", "lq_solve", weight=2)
def _c51(ref):
    cases = _lq_cases(I.rng_for("5.1"))
    calls = [Call("ex05_lq.lq_solve", (Q, r, A, b), {}, lab) for lab, Q, r, A, b in cases]
    refs = [ref.ex05_lq.lq_solve(Q, r, A, b) for _, Q, r, A, b in cases]

    def judge(outs):
        tl = Tally()
        for c, o, rv in zip(calls, outs, refs):
            tl.close(c, to_array(c, o, rv.shape), rv, TOL)
        return tl.note()

    return Plan(calls, judge)


@check("5.2", "ex05_lq", "lq_solve satisfies the KKT conditions A q̈ = b, Q q̈ + r + Aᵀλ = 0 (3.3)-(3.4)",
       "lq_solve", weight=2, kind="property")
def _c52(ref):
    cases = _lq_cases(I.rng_for("5.2"))
    calls = [Call("ex05_lq.lq_solve", (Q, r, A, b), {}, lab) for lab, Q, r, A, b in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, Q, r, A, b) in zip(calls, outs, cases):
            x = to_array(c, o, (Q.shape[0],))
            tl.holds(c, float(np.max(np.abs(A @ x - b))) / max(1.0, float(np.max(np.abs(b)))), 1e-8,
                     "A q̈ = b (3.4)")
            grad = Q @ x + r
            tl.holds(c, _ortho(A, grad) if np.linalg.norm(grad) > 1e-12 * max(1.0, np.linalg.norm(r)) else 0.0,
                     1e-7, "Q q̈ + r in range(Aᵀ), i.e. a multiplier λ exists (3.3)")
        return tl.note()

    return Plan(calls, judge)


@check("5.3", "ex05_lq", "lq_solve (closed form) equals the OSQP solution of the same QP (3.1)", "lq_solve",
       kind="property")
def _c53(ref):
    cases = _lq_cases(I.rng_for("5.3"))
    calls = [Call("ex05_lq.lq_solve", (Q, r, A, b), {}, lab) for lab, Q, r, A, b in cases]
    qps = [ref.ex05_lq.lq_solve_qp(Q, r, A, b) for _, Q, r, A, b in cases]

    def judge(outs):
        tl = Tally()
        for c, o, x_qp in zip(calls, outs, qps):
            x = to_array(c, o, x_qp.shape)
            tl.holds(c, rel_err(x, x_qp), 1e-5, "the closed form to equal OSQP's minimizer of ½xᵀQx + rᵀx s.t. Ax = b")
        return tl.note()

    return Plan(calls, judge)


# ============================================================ ex06_mtn (3.10)-(3.12)
def _ta_case(rng, m):
    v = [rng.normal(size=m) for _ in range(5)]
    return v + [I.diag(rng, m, 5.0, 20.0), I.diag(rng, m, 0.5, 5.0)]


@check("6.1", "ex06_mtn", "task_accel equals ẍ_d + Kd(ẋ_d − ẋ) + Kp(x_d − x) (3.12)", "task_accel")
def _c61(ref):
    rng = I.rng_for("6.1")
    cases = [(f"m = {m}", _ta_case(rng, m)) for m in (2, 3, 3)]
    calls = [Call("ex06_mtn.task_accel", tuple(a), {}, lab) for lab, a in cases]
    refs = [ref.ex06_mtn.task_accel(*a) for _, a in cases]

    def judge(outs):
        tl = Tally()
        for c, o, rv in zip(calls, outs, refs):
            tl.close(c, to_array(c, o, rv.shape), rv, TOL)
        return tl.note()

    return Plan(calls, judge)


@check("6.2", "ex06_mtn", "task_accel: ẍ_d on the reference, Kp e for a position error, Kd ė for a velocity error",
       "task_accel", kind="property")
def _c62(ref):
    rng = I.rng_for("6.2")
    xdd, xd_d, x_d, _, _, Kp, Kd = _ta_case(rng, 3)
    de, dv = rng.normal(size=3), rng.normal(size=3)
    calls = [
        Call("ex06_mtn.task_accel", (xdd, xd_d, x_d, xd_d.copy(), x_d.copy(), Kp, Kd), {}, "no error"),
        Call("ex06_mtn.task_accel", (xdd, xd_d, x_d, xd_d.copy(), x_d - de, Kp, Kd), {}, "position error only"),
        Call("ex06_mtn.task_accel", (xdd, xd_d, x_d, xd_d - dv, x_d.copy(), Kp, Kd), {}, "velocity error only"),
    ]
    expect = [(xdd, "ẍ = ẍ_d when x = x_d and ẋ = ẋ_d"), (xdd + Kp @ de, "ẍ − ẍ_d = Kp (x_d − x)"),
              (xdd + Kd @ dv, "ẍ − ẍ_d = Kd (ẋ_d − ẋ)")]

    def judge(outs):
        tl = Tally()
        for c, o, (e, what) in zip(calls, outs, expect):
            tl.holds(c, rel_err(to_array(c, o, (3,)), e), 1e-10, what)
        return tl.note()

    return Plan(calls, judge)


def _ch3_states(rng, per_robot=1):
    out = []
    for name in I.CH3_ROBOTS:
        rob = I.robot(name)
        for j in range(per_robot):
            q, qd = I.state(rob, rng)
            out.append((f"{name}" + (f", state {j + 1}" if per_robot > 1 else ""), rob, rob.dynamics(q, qd),
                        rng.normal(size=rob.m)))
    return out


def _problem_numeric(number, path, args_of, ref_fn):
    """Plan: (Q, r, A, b) equal the reference, entry by entry."""
    cases = [(lab, rob, args_of(rob, dyn, xdd, I.rng_for(number + lab))) for lab, rob, dyn, xdd in
             _ch3_states(I.rng_for(number))]
    calls = [Call(path, a, {}, lab) for lab, _, a in cases]
    refs = [tuple(np.asarray(v, float) for v in ref_fn(*a)) for _, _, a in cases]

    def judge(outs):
        tl = Tally()
        for c, o, rv in zip(calls, outs, refs):
            got = to_tuple(c, o, [v.shape for v in rv], PROBLEM)
            for name, g, r in zip(PROBLEM, got, rv):
                tl.close(c, g, r, TOL, what=f"-> {name}")
        return tl.note()

    return Plan(calls, judge)


def _problem_solution(number, path, args_of, ref_fn, ref):
    """Plan: the reference lq_solve on the student's (Q, r, A, b) gives the reference q̈."""
    cases = [(lab, rob, args_of(rob, dyn, xdd, I.rng_for(number + lab))) for lab, rob, dyn, xdd in
             _ch3_states(I.rng_for(number))]
    calls = [Call(path, a, {}, lab) for lab, _, a in cases]
    refs = []
    for _, _, a in cases:
        Q, r, A, b = ref_fn(*a)
        refs.append((np.shape(Q), np.shape(r), np.shape(A), np.shape(b), ref.ex05_lq.lq_solve(Q, r, A, b)))

    def judge(outs):
        tl = Tally()
        for c, o, (sQ, sr, sA, sb, x_ref) in zip(calls, outs, refs):
            Q, r, A, b = to_tuple(c, o, [sQ, sr, sA, sb], PROBLEM)
            try:
                x = np.asarray(ref.ex05_lq.lq_solve(Q, r, A, b), float)
            except Exception as e:  # noqa: BLE001 — a singular student problem
                raise Fail(f"{c.path}: the reference lq_solve cannot solve your (Q, r, A, b): {e} "
                           f"(input: {c.label})") from None
            if not np.all(np.isfinite(x)):
                raise Fail(f"{c.path}: lq_solve on your (Q, r, A, b) gives NaN/inf: Q must be positive definite and "
                           f"A of full row rank (input: {c.label})")
            tl.close(c, x, x_ref, TOL, what="-> lq_solve(Q, r, A, b)")
        return tl.note()

    return Plan(calls, judge)


def _mtn_args(rob, dyn, xdd, rng):
    return (dyn, xdd)


@check("6.3", "ex06_mtn", "mtn_problem equals Q = M², r = M n, A = J, b = ẍ − h (3.11)", "mtn_problem", weight=2)
def _c63(ref):
    return _problem_numeric("6.3", "ex06_mtn.mtn_problem", _mtn_args, ref.ex06_mtn.mtn_problem)


@check("6.4", "ex06_mtn", "lq_solve on your MTN problem gives the reference q̈", "mtn_problem")
def _c64(ref):
    return _problem_solution("6.4", "ex06_mtn.mtn_problem", _mtn_args, ref.ex06_mtn.mtn_problem, ref)


@check("6.5", "ex06_mtn", "MTN: the minimizer meets J q̈ + h = ẍ and has M τ ⊥ null(J) (min ‖τ‖, (3.10))",
       "mtn_problem", weight=2, kind="property")
def _c65(ref):
    states = _ch3_states(I.rng_for("6.5"))
    calls = [Call("ex06_mtn.mtn_problem", (dyn, xdd), {}, lab) for lab, _, dyn, xdd in states]

    def judge(outs):
        tl = Tally()
        for c, o, (_, rob, d, xdd) in zip(calls, outs, states):
            n, m = rob.dof, rob.m
            Q, r, A, b = to_tuple(c, o, [(n, n), (n,), (m, n), (m,)], PROBLEM)
            x = _kkt(c, Q, r, A, b)
            tl.holds(c, float(np.max(np.abs(d.J @ x + d.h - xdd))) / max(1.0, float(np.max(np.abs(xdd)))), 1e-7,
                     "the minimizer of your problem to meet the task J q̈ + h = ẍ")
            tau = d.M @ x + d.n
            tl.holds(c, _ortho(d.J, d.M @ tau), 1e-7,
                     "M τ ⊥ null(J) with τ = M q̈ + n (q̈ minimizes ‖τ‖ among task-consistent accelerations)")
        return tl.note()

    return Plan(calls, judge)


# ============================================================ ex07_mtnd (3.23)-(3.26)
@check("7.1", "ex07_mtnd", "damping_torque equals τ_D = −D M q̇ (3.23)", "damping_torque")
def _c71(ref):
    rng = I.rng_for("7.1")
    cases = []
    for lab, rob, d, _ in _ch3_states(rng):
        cases.append((lab, (I.diag(rng, rob.dof, 1.0, 10.0), d.M, d.qd)))
    calls = [Call("ex07_mtnd.damping_torque", a, {}, lab) for lab, a in cases]
    refs = [ref.ex07_mtnd.damping_torque(*a) for _, a in cases]

    def judge(outs):
        tl = Tally()
        for c, o, rv in zip(calls, outs, refs):
            tl.close(c, to_array(c, o, rv.shape), rv, TOL)
        return tl.note()

    return Plan(calls, judge)


@check("7.2", "ex07_mtnd", "damping_torque opposes the motion (q̇ᵀτ_D < 0 for D = dI), is linear in q̇, 0 at rest",
       "damping_torque", kind="property")
def _c72(ref):
    rng = I.rng_for("7.2")
    cases = []
    for lab, rob, d, _ in _ch3_states(rng):
        D = float(rng.uniform(1, 10)) * np.eye(rob.dof)
        cases.append((lab, D, d.M, d.qd))
    calls = []
    for lab, D, M, qd in cases:
        calls += [Call("ex07_mtnd.damping_torque", (D, M, qd), {}, lab),
                  Call("ex07_mtnd.damping_torque", (D, M, 2.0 * qd), {}, lab + ", 2 q̇"),
                  Call("ex07_mtnd.damping_torque", (D, M, np.zeros_like(qd)), {}, lab + ", q̇ = 0")]

    def judge(outs):
        tl = Tally()
        for i, (lab, D, M, qd) in enumerate(cases):
            cs, os_ = calls[3 * i:3 * i + 3], outs[3 * i:3 * i + 3]
            t1, t2, t0 = [to_array(c, o, qd.shape) for c, o in zip(cs, os_)]
            if not qd @ t1 < 0:
                raise Fail(f"{cs[0].path}: expected q̇ᵀτ_D < 0 (the damping torque dissipates energy), "
                           f"got {qd @ t1:.3g} (input: {lab})")
            tl.holds(cs[1], rel_err(t2, 2 * t1), 1e-10, "τ_D(2 q̇) = 2 τ_D(q̇)")
            tl.holds(cs[2], float(np.max(np.abs(t0))), 1e-12, "τ_D = 0 at rest")
        return tl.note()

    return Plan(calls, judge)


def _mtnd_args(rob, dyn, xdd, rng):
    return (dyn, xdd, I.diag(rng, rob.dof, 2.0, 10.0))


@check("7.3", "ex07_mtnd", "mtnd_problem equals Q = M², r = M((S + D M)q̇ + g), A = J, b = ẍ − h (3.26)",
       "mtnd_problem", weight=2)
def _c73(ref):
    return _problem_numeric("7.3", "ex07_mtnd.mtnd_problem", _mtnd_args, ref.ex07_mtnd.mtnd_problem)


@check("7.4", "ex07_mtnd", "lq_solve on your MTND problem gives the reference q̈", "mtnd_problem")
def _c74(ref):
    return _problem_solution("7.4", "ex07_mtnd.mtnd_problem", _mtnd_args, ref.ex07_mtnd.mtnd_problem, ref)


@check("7.5", "ex07_mtnd", "MTND: the minimizer meets the task and has M(τ − τ_D) ⊥ null(J) (min ‖τ − τ_D‖, (3.25))",
       "mtnd_problem", weight=2, kind="property")
def _c75(ref):
    rng = I.rng_for("7.5")
    states = _ch3_states(rng)
    Ds = [I.diag(rng, rob.dof, 2.0, 10.0) for _, rob, _, _ in states]
    calls = [Call("ex07_mtnd.mtnd_problem", (d, xdd, D), {}, lab) for (lab, _, d, xdd), D in zip(states, Ds)]

    def judge(outs):
        tl = Tally()
        for c, o, (_, rob, d, xdd), D in zip(calls, outs, states, Ds):
            n, m = rob.dof, rob.m
            Q, r, A, b = to_tuple(c, o, [(n, n), (n,), (m, n), (m,)], PROBLEM)
            x = _kkt(c, Q, r, A, b)
            tl.holds(c, float(np.max(np.abs(d.J @ x + d.h - xdd))) / max(1.0, float(np.max(np.abs(xdd)))), 1e-7,
                     "the minimizer of your problem to meet the task J q̈ + h = ẍ")
            diff = d.M @ x + d.n + D @ d.M @ d.qd  # τ − τ_D
            tl.holds(c, _ortho(d.J, d.M @ diff), 1e-7, "M (τ − τ_D) ⊥ null(J) with τ_D = −D M q̇")
        return tl.note()

    return Plan(calls, judge)


# ============================================================ ex08_mbp (3.13)-(3.22), ex09_mbpd (3.27)
def _mbp_args(rob, dyn, xdd, rng, damped=False):
    T = float(rng.choice([0.01, 0.1]))
    xdd1 = rng.normal(size=rob.m)
    wk, wk1 = (1.0, 1.0) if rng.uniform() < 0.5 else (1.0, float(rng.uniform(0.3, 2.0)))
    if damped:
        return (rob, dyn, xdd, xdd1, T, I.diag(rng, rob.dof, 2.0, 10.0), I.diag(rng, rob.dof, 2.0, 10.0), wk, wk1)
    return (rob, dyn, xdd, xdd1, T, wk, wk1)


def _mbpd_args(rob, dyn, xdd, rng):
    return _mbp_args(rob, dyn, xdd, rng, damped=True)


def _preview_terms(rob, d, xdd_k, xdd_k1, T, Dk, Dk1, wk, wk1):
    """The pieces of (3.17)/(3.27) from the robot model: a function H(z) up to a constant and the
    task residuals of z = (q̈_k, q̈_k+1)."""
    n = rob.dof
    qp = d.q + d.qd * T  # q_k + q̇_k T: where the "k+" terms are evaluated
    Mp, Sp, gp, Jp = rob.M(qp), rob.S(qp, d.qd), rob.g(qp), rob.J(qp)
    hp = (Jp - d.J) @ d.qd / T  # h_k+ of (3.15), as the thesis writes it

    def H(z):
        a, a1 = z[:n], z[n:]
        qd1 = d.qd + T * a
        e0 = d.M @ a + d.n + Dk @ d.M @ d.qd  # τ_k − τ_D,k
        e1 = Mp @ a1 + Sp @ qd1 + gp + Dk1 @ Mp @ qd1  # τ_k+1 − τ_D,k+1
        return 0.5 * (wk * e0 @ e0 + wk1 * e1 @ e1)

    def task(z):
        a, a1 = z[:n], z[n:]
        return np.concatenate([d.J @ a + d.h - xdd_k, Jp @ a1 + (Jp - d.J) @ a + hp - xdd_k1])

    return H, task


def _preview_property(number, path, args_of, damped):
    rng = I.rng_for(number)
    cases = [(lab, rob, d, args_of(rob, d, xdd, I.rng_for(number + lab))) for lab, rob, d, xdd in _ch3_states(rng)]
    calls = [Call(path, a, {}, lab) for lab, _, _, a in cases]
    zs = [rng.normal(size=(4, 2 * rob.dof)) for _, rob, _, _ in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, rob, d, a), Z in zip(calls, outs, cases, zs):
            n, m = rob.dof, rob.m
            Q, r, A, b = to_tuple(c, o, [(2 * n, 2 * n), (2 * n,), (2 * m, 2 * n), (2 * m,)], PROBLEM)
            if damped:
                _, _, xk, xk1, T, Dk, Dk1, wk, wk1 = a
            else:
                _, _, xk, xk1, T, wk, wk1 = a
                Dk = Dk1 = np.zeros((n, n))
            H, task = _preview_terms(rob, d, xk, xk1, T, Dk, Dk1, wk, wk1)
            tl.holds(c, float(np.max(np.abs(Q - Q.T))) / max(1e-300, float(np.max(np.abs(Q)))), 1e-10, "Q = Qᵀ")
            f = [0.5 * z @ Q @ z + r @ z for z in Z]
            h = [H(z) for z in Z]
            df, dh = np.array(f[1:]) - f[0], np.array(h[1:]) - h[0]
            tl.holds(c, rel_err(df, dh), 1e-8,
                     "½zᵀQz + rᵀz to equal H = ½(w_k‖τ_k − τ_D,k‖² + w_k+1‖τ_k+1 − τ_D,k+1‖²) up to a constant "
                     "(τ_k+1 = M_k+ q̈_k+1 + S_k+(q̇_k + T q̈_k) + g_k+)" if damped else
                     "½zᵀQz + rᵀz to equal H2 = ½(w_k‖τ_k‖² + w_k+1‖τ_k+1‖²) of (3.17) up to a constant "
                     "(τ_k+1 = M_k+ q̈_k+1 + S_k+(q̇_k + T q̈_k) + g_k+)")
            res = np.array([A @ z - b for z in Z])
            want = np.array([task(z) for z in Z])
            tl.holds(c, float(np.max(np.abs(res - want))) / max(1.0, float(np.max(np.abs(want)))), 1e-8,
                     "A z − b to equal the task residuals of (3.17): J_k q̈_k + h_k − ẍ_k and "
                     "J_k+ q̈_k+1 + (J_k+ − J_k) q̈_k + h_k+ − ẍ_k+1, with h_k+ = (J_k+ − J_k) q̇_k / T (3.15)")
        return tl.note()

    return Plan(calls, judge)


@check("8.1", "ex08_mbp", "mbp_problem equals Q, r of (3.19) and A, b of (3.21)", "mbp_problem", weight=2)
def _c81(ref):
    return _problem_numeric("8.1", "ex08_mbp.mbp_problem", _mbp_args, ref.ex08_mbp.mbp_problem)


@check("8.2", "ex08_mbp", "lq_solve on your MBP problem gives the reference (q̈_k, q̈_k+1) (3.22)", "mbp_problem")
def _c82(ref):
    return _problem_solution("8.2", "ex08_mbp.mbp_problem", _mbp_args, ref.ex08_mbp.mbp_problem, ref)


@check("8.3", "ex08_mbp", "MBP: ½zᵀQz + rᵀz is the previewed torque cost H2 and A z = b the two task rows (3.17)",
       "mbp_problem", weight=2, kind="property")
def _c83(ref):
    return _preview_property("8.3", "ex08_mbp.mbp_problem", _mbp_args, damped=False)


@check("9.1", "ex09_mbpd", "mbpd_problem equals (3.19)/(3.21) with S → S + D M (3.27)", "mbpd_problem", weight=2)
def _c91(ref):
    return _problem_numeric("9.1", "ex09_mbpd.mbpd_problem", _mbpd_args, ref.ex09_mbpd.mbpd_problem)


@check("9.2", "ex09_mbpd", "lq_solve on your MBPD problem gives the reference (q̈_k, q̈_k+1)", "mbpd_problem")
def _c92(ref):
    return _problem_solution("9.2", "ex09_mbpd.mbpd_problem", _mbpd_args, ref.ex09_mbpd.mbpd_problem, ref)


@check("9.3", "ex09_mbpd", "MBPD: ½zᵀQz + rᵀz is the damped previewed cost H4 and A z = b the task rows (3.27)",
       "mbpd_problem", weight=2, kind="property")
def _c93(ref):
    return _preview_property("9.3", "ex09_mbpd.mbpd_problem", _mbpd_args, damped=True)
