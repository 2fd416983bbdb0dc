"""Graded checks of Chapter 3 (ex05..ex09): the LQ problem and the torque-optimization problems.

For every "problem" function the grader compares (Q, r, A, b) with the reference, compares the
solution of the reference ``lq_solve`` on the student's tuple with the reference solution (so a
problem that is right up to a harmless scaling still earns that part), and checks properties
computed here from the robot model alone: the quadratic form reproduces the torque norms of
(3.10), (3.17), (3.25), (3.27) and the constraint rows reproduce the task equations.
"""
from __future__ import annotations

import numpy as np

from labkit.grading import inputs as I
from labkit.grading.core import Call, Fail, Plan, Tally, check, error_plan, reference_check, rel_err, to_array, to_tuple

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
    return reference_check("ex05_lq.lq_solve", [(lab, (Q, r, A, b), {}) for lab, Q, r, A, b in cases],
                           ref.ex05_lq.lq_solve, TOL)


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


@check("5.4", "ex05_lq", "lq_solve raises SingularityError when A lost full row rank (no huge numbers)",
       "lq_solve", kind="property")
def _c54(ref):
    rng = I.rng_for("5.4")
    why = "A has lost full row rank: (3.8) needs (A Q⁻¹Aᵀ)⁻¹"
    cases = []
    for lab, m, n in (("row 3 = row 1", 3, 5), ("row 3 = row 1 + row 2", 3, 6)):
        A = I.full_row_rank(rng, m, n)
        A[2] = A[0] if lab == "row 3 = row 1" else A[0] + A[1]
        cases.append((f"random Q SPD, A {m}x{n} with {lab}",
                      (I.spd(rng, n, 20.0), rng.normal(size=n), A, rng.normal(size=m)), {}, why))
    rob = I.robot("planar3r-hs")
    d = rob.dynamics(np.array([0.7, 0.0, 0.0]), rng.uniform(-0.5, 0.5, 3))  # stretched: J has rank 1
    cases.append(("MTN problem of the stretched planar3r-hs, q = (0.7, 0, 0)",
                  (d.M @ d.M, d.M @ d.n, d.J, rng.normal(size=2) - d.h), {}, why))
    return error_plan("ex05_lq.lq_solve", cases, "SingularityError", ref.ex05_lq.lq_solve)


@check("5.5", "ex05_lq", "lq_solve raises InputError on shapes that disagree and on a Q that is not positive definite",
       "lq_solve", kind="property")
def _c55(ref):
    rng = I.rng_for("5.5")
    n, m = 4, 2
    Q, r, A, b = I.spd(rng, n), rng.normal(size=n), I.full_row_rank(rng, m, n), rng.normal(size=m)
    Qi = I.spd(rng, n)
    w, V = np.linalg.eigh(Qi)
    Qi = (V * np.where(np.arange(n) == 0, -w, w)) @ V.T  # symmetric, one negative eigenvalue
    cases = [
        (f"r of length {n + 1}, Q {n}x{n}", (Q, rng.normal(size=n + 1), A, b), {}, "r must have n entries"),
        (f"A of shape ({m}, {n + 1}), Q {n}x{n}", (Q, r, rng.normal(size=(m, n + 1)), b), {},
         "A must have n columns"),
        ("Q symmetric but indefinite (one negative eigenvalue)", (Qi, r, A, b), {},
         "Q must be symmetric positive definite (3.1)"),
    ]
    return error_plan("ex05_lq.lq_solve", cases, "InputError", ref.ex05_lq.lq_solve)


# ============================================================ ex06_mtn (3.10)-(3.12)
def _ta_case(rng, m):
    v = [rng.normal(size=m) for _ in range(5)]
    return v + [I.diag(rng, m, 5.0, 20.0), I.diag(rng, m, 0.5, 5.0)]


@check("6.1", "ex06_mtn", "task_accel equals ẍ_d + Kd(ẋ_d − ẋ) + Kp(x_d − x) (3.12)", "task_accel")
def _c61(ref):
    rng = I.rng_for("6.1")
    cases = [(f"m = {m}", _ta_case(rng, m)) for m in (2, 3, 3)]
    return reference_check("ex06_mtn.task_accel", [(lab, a, {}) for lab, a in cases], ref.ex06_mtn.task_accel, TOL)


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
    return reference_check(path, [(lab, a, {}) for lab, _, a in cases], ref_fn, TOL, names=PROBLEM)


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
    return reference_check("ex07_mtnd.damping_torque", [(lab, a, {}) for lab, a in cases],
                           ref.ex07_mtnd.damping_torque, TOL)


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


# -- ex08's preview helpers (3.15)-(3.16), (3.19), (3.21) -------------------------------------------
PREVIEW = ("M_k+", "S_k+", "g_k+", "J_k+", "h_k+")


def _preview_states(number):
    """(label, robot, dyn, T) on each Ch. 3 robot, with a one-sample and a longer preview window."""
    rng = I.rng_for(number)
    return [(lab, rob, d, float(rng.choice([0.002, 0.01, 0.1]))) for lab, rob, d, _ in _ch3_states(rng)]


def _plus_model(rob, d, T):
    """The k+ quantities straight from the robot model at q_k + q̇_k T (S with q̇_k, (3.16))."""
    qp = d.q + d.qd * T
    Jp = rob.J(qp)
    return rob.M(qp), rob.S(qp, d.qd), rob.g(qp), Jp, (Jp - d.J) @ d.qd / T


@check("8.4", "ex08_mbp", "preview_quantities equals (M_k+, S_k+, g_k+, J_k+, h_k+) of (3.15)-(3.16)",
       "preview_quantities")
def _c84(ref):
    cases = _preview_states("8.4")
    return reference_check("ex08_mbp.preview_quantities",
                           [(f"{lab}, T = {T:g}", (rob, d, T), {}) for lab, rob, d, T in cases],
                           ref.ex08_mbp.preview_quantities, TOL, names=PREVIEW)


@check("8.5", "ex08_mbp", "preview_quantities: the model at q_k + q̇_k T (S_k+ q̇_k + g_k+ = n by RNEA), "
       "h_k+ = (J_k+ − J_k) q̇_k / T → J̇q̇ as T → 0", "preview_quantities", kind="property")
def _c85(ref):
    cases = _preview_states("8.5")
    calls = []
    for lab, rob, d, T in cases:
        calls += [Call("ex08_mbp.preview_quantities", (rob, d, T), {}, f"{lab}, T = {T:g}"),
                  Call("ex08_mbp.preview_quantities", (rob, d, 1e-7), {}, f"{lab}, T = 1e-7")]

    def judge(outs):
        tl = Tally()
        for i, (_, rob, d, T) in enumerate(cases):
            n, m = rob.dof, rob.m
            shapes = [(n, n), (n, n), (n,), (m, n), (m,)]
            (c, o), (c0, o0) = zip(calls[2 * i:2 * i + 2], outs[2 * i:2 * i + 2])
            Mp, Sp, gp, Jp, hp = to_tuple(c, o, shapes, PREVIEW)
            qp = d.q + d.qd * T
            tl.holds(c, rel_err(Mp, rob.M(qp)), 1e-8, "M_k+ = M(q_k + q̇_k T)")
            # n = S q̇ + g computed by RNEA, independently of pinocchio's Coriolis matrix S
            tl.holds(c, rel_err(Sp @ d.qd + gp, rob.n(qp, d.qd)), 1e-8,
                     "S_k+ q̇_k + g_k+ = n(q_k + q̇_k T, q̇_k) (S_k+ taken with the velocity q̇_k, (3.16))")
            tl.holds(c, rel_err(gp, rob.g(qp)), 1e-8, "g_k+ = g(q_k + q̇_k T)")
            tl.holds(c, rel_err(Jp, rob.J(qp)), 1e-8, "J_k+ = J(q_k + q̇_k T)")
            tl.holds(c, rel_err(hp, (Jp - d.J) @ d.qd / T), 1e-8, "h_k+ = (J_k+ − J_k) q̇_k / T (3.15)")
            # the difference quotient tends to J̇_k q̇_k = h_k, computed analytically by the model
            hp0 = to_tuple(c0, o0, shapes, PREVIEW)[4]
            tl.holds(c0, rel_err(hp0, d.h), 1e-5, "h_k+ → h_k = J̇_k q̇_k as T → 0 (T = 1e-7)")
        return tl.note()

    return Plan(calls, judge)


def _cost_cases(number):
    """preview_cost inputs: MBP terms of the real robots (one with MBPD's S + D M), one random set
    with a non-symmetric S_k+ (so Sᵀ and S cannot be confused), weights default or random."""
    rng = I.rng_for(number)
    cases = []
    for j, (lab, rob, d, T) in enumerate(_preview_states(number)):
        Mp, Sp, gp, _, _ = _plus_model(rob, d, T)
        ckp = Sp @ d.qd + gp
        if j == 1:  # MBPD's call: S_k+ + D_k+1 M_k+ and c_k with D_k M_k q̇_k (3.27)
            Dk, Dk1 = I.diag(rng, rob.dof, 2.0, 10.0), I.diag(rng, rob.dof, 2.0, 10.0)
            Sp = Sp + Dk1 @ Mp
            args = (d.M, d.n + Dk @ d.M @ d.qd, Mp, Sp, Sp @ d.qd + gp, T)
            lab += ", MBPD's S + D M"
        else:
            args = (d.M, d.n, Mp, Sp, ckp, T)
        kw = {} if j == 0 else {"wk": float(rng.uniform(0.5, 2.0)), "wk1": float(rng.uniform(0.3, 2.0))}
        cases.append((f"{lab}, T = {T:g}" + ("" if kw else ", default weights"), args, kw))
    n = 4
    args = (I.spd(rng, n, 30.0), rng.normal(size=n), I.spd(rng, n, 30.0), rng.normal(size=(n, n)),
            rng.normal(size=n), 0.05)
    cases.append(("random n = 4, non-symmetric S_k+, T = 0.05", args, {"wk": 0.7, "wk1": 1.6}))
    return cases


@check("8.6", "ex08_mbp", "preview_cost equals Q, r of (3.19)", "preview_cost")
def _c86(ref):
    cases = _cost_cases("8.6")
    return reference_check("ex08_mbp.preview_cost", cases, ref.ex08_mbp.preview_cost, TOL, names=("Q", "r"))


@check("8.7", "ex08_mbp", "preview_cost: ½zᵀQz + rᵀz = ½(w_k‖τ_k‖² + w_k+1‖τ_k+1‖²) up to a constant, "
       "Q symmetric positive definite (3.17), App. C", "preview_cost", kind="property")
def _c87(ref):
    cases = _cost_cases("8.7")
    calls = [Call("ex08_mbp.preview_cost", a, kw, lab) for lab, a, kw in cases]
    rng = I.rng_for("8.7 z")
    zs = [rng.normal(size=(8, 2 * a[0].shape[0])) for _, a, _ in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, (Mk, ck, Mkp, Skp, ckp, T), kw), Z in zip(calls, outs, cases, zs):
            n = Mk.shape[0]
            Q, r = to_tuple(c, o, [(2 * n, 2 * n), (2 * n,)], ("Q", "r"))
            wk, wk1 = kw.get("wk", 1.0), kw.get("wk1", 1.0)

            def H2(z):  # the torques of (3.17) written out: τ_k+1 = M_k+ q̈_k+1 + S_k+ T q̈_k + c_k+
                t0 = Mk @ z[:n] + ck
                t1 = Mkp @ z[n:] + T * (Skp @ z[:n]) + ckp
                return 0.5 * (wk * t0 @ t0 + wk1 * t1 @ t1)

            tl.holds(c, float(np.max(np.abs(Q - Q.T))) / max(1e-300, float(np.max(np.abs(Q)))), 1e-10, "Q = Qᵀ")
            f = np.array([0.5 * z @ Q @ z + r @ z for z in Z])
            h = np.array([H2(z) for z in Z])
            tl.holds(c, rel_err(f[1:] - f[0], h[1:] - h[0]), 1e-8,
                     "½zᵀQz + rᵀz − H2(z) constant, H2 = ½(w_k‖M_k q̈_k + c_k‖² + w_k+1‖M_k+ q̈_k+1 + T S_k+ q̈_k + "
                     "c_k+‖²) (3.17)")
            lam = float(np.linalg.eigvalsh(0.5 * (Q + Q.T))[0])
            if not lam > 0:
                raise Fail(f"{c.path}: expected Q positive definite for w_k, w_k+1 > 0 (App. C), but its smallest "
                           f"eigenvalue is {lam:.2e} (input: {c.label})")
        return tl.note()

    return Plan(calls, judge)


def _constraint_cases(number):
    """preview_constraint inputs: the two task rows of the real robots, and a random m = 2, n = 5."""
    rng = I.rng_for(number)
    cases = []
    for lab, rob, d, T in _preview_states(number):
        _, _, _, Jp, hp = _plus_model(rob, d, T)
        cases.append((f"{lab}, T = {T:g}", (d.J, Jp, d.h, hp, rng.normal(size=rob.m), rng.normal(size=rob.m))))
    m, n = 2, 5
    cases.append(("random m = 2, n = 5", (rng.normal(size=(m, n)), rng.normal(size=(m, n)), rng.normal(size=m),
                                           rng.normal(size=m), rng.normal(size=m), rng.normal(size=m))))
    return cases


@check("8.8", "ex08_mbp", "preview_constraint equals A, b of (3.21)", "preview_constraint")
def _c88(ref):
    cases = _constraint_cases("8.8")
    return reference_check("ex08_mbp.preview_constraint", [(lab, a, {}) for lab, a in cases],
                           ref.ex08_mbp.preview_constraint, TOL, names=("A", "b"))


@check("8.9", "ex08_mbp", "preview_constraint: A z − b are the task rows J_k q̈_k + h_k − ẍ_k and "
       "J_k+ q̈_k+1 + (J_k+ − J_k) q̈_k + h_k+ − ẍ_k+1 (3.15)", "preview_constraint", kind="property")
def _c89(ref):
    cases = _constraint_cases("8.9")
    calls = [Call("ex08_mbp.preview_constraint", a, {}, lab) for lab, a in cases]
    rng = I.rng_for("8.9 z")
    zs = [rng.normal(size=(4, 2 * a[0].shape[1])) for _, a in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, (Jk, Jkp, hk, hkp, xk, xk1)), Z in zip(calls, outs, cases, zs):
            m, n = Jk.shape
            A, b = to_tuple(c, o, [(2 * m, 2 * n), (2 * m,)], ("A", "b"))
            for z in Z:
                a, a1 = z[:n], z[n:]
                want = np.concatenate([Jk @ a + hk - xk, Jkp @ a1 + (Jkp - Jk) @ a + hkp - xk1])
                tl.holds(c, float(np.max(np.abs(A @ z - b - want))) / max(1.0, float(np.max(np.abs(want)))), 1e-10,
                         "A z − b = (ẍ_k(z) − ẍ_k, ẍ_k+1(z) − ẍ_k+1): the first rows J_k q̈_k + h_k − ẍ_k, the "
                         "second J_k+ q̈_k+1 + (J_k+ − J_k) q̈_k + h_k+ − ẍ_k+1 (3.15)")
        return tl.note()

    return Plan(calls, judge)
