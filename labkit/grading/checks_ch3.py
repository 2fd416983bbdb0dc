"""Graded checks of Chapter 3 (ex05..ex09): the LQ problem and the torque-optimization problems.

Each "problem" function's (Q, r, A, b) is compared with the reference's; ``lq_solve`` on it
(the reference's here, or in a handout the student's own) with the reference solution (a problem
right up to a harmless scaling still earns that part); and properties from the robot model
alone: the minimizer meets the task and is the minimum-torque one; with the oracles, the
quadratic form reproduces the torque norms of (3.17), (3.25), (3.27) and the rows the task.
"""
from __future__ import annotations

import functools

import numpy as np

from labkit.grading import inputs as I
from labkit.grading.core import (Call, Fail, Use, _function, arrays, check, error_plan, judged, numeric, ortho,
                                 per_case, rel_err, resid, to_array, to_tuple)

TOL = 1e-6
PROBLEM = ("Q", "r", "A", "b")


def _spd(call, Q, what="Q"):
    lam = np.linalg.eigvalsh(0.5 * (Q + Q.T))
    if not lam[0] > 1e-12 * max(1e-300, abs(lam[-1])):
        raise Fail(f"{call.path}: expected {what} symmetric positive definite, but its smallest eigenvalue is "
                   f"{lam[0]:.2e} (input: {call.label})", f"{call.path}: expected {what} positive definite "
                   f"(input: {call.label})")
    if not resid(Q - Q.T, Q, 1e-300) <= 1e-10:
        raise Fail(f"{call.path}: expected {what} = {what}ᵀ (input: {call.label})")


# ============================================================ ex05_lq (3.1)-(3.9)
def _lq_cases(rng):
    cases = [(f"random n = {n}, m = {m}", I.spd(rng, n, cond), rng.normal(size=n), I.full_row_rank(rng, m, n),
              rng.normal(size=m)) for n, m, cond in ((3, 2, 10.0), (5, 3, 50.0), (6, 3, 200.0))]
    rob = I.robot("ur10")
    q, qd = I.state(rob, rng)
    d = rob.dynamics(q, qd)
    cases.append(("MTN problem of the ur10", d.M @ d.M, d.M @ d.n, d.J, rng.normal(size=3) - d.h))
    return cases


numeric("5.1", "ex05_lq", "lq_solve equals q̈* = A#_Q(b + AQ⁻¹r) − Q⁻¹r (3.8)", "lq_solve",
        lambda ctx: [(lab, (Q, r, A, b)) for lab, Q, r, A, b in _lq_cases(ctx.rng())], TOL, weight=2)


@check("5.2", "ex05_lq", "lq_solve satisfies the KKT conditions A q̈ = b, Q q̈ + r + Aᵀλ = 0 (3.3)-(3.4)",
       "lq_solve", weight=2, kind="property")
def _c52(ctx):
    def judge(tl, c, o, _, Q, r, A, b):
        x = to_array(c, o, (Q.shape[0],))
        tl.holds(c, resid(A @ x - b, b), 1e-8, "A q̈ = b (3.4)")
        grad = Q @ x + r
        tl.holds(c, ortho(A, grad) if np.linalg.norm(grad) > 1e-12 * max(1.0, np.linalg.norm(r)) else 0.0,
                 1e-7, "Q q̈ + r in range(Aᵀ), i.e. a multiplier λ exists (3.3)")

    return per_case(ctx, _lq_cases(ctx.rng()), lambda lab, Q, r, A, b: Call("ex05_lq.lq_solve", (Q, r, A, b), {}, lab),
                    judge)


@check("5.3", "ex05_lq", "lq_solve is the minimizer of the QP (3.1): unchanged by scaling the cost or the "
       "constraint, equal to OSQP's solution", "lq_solve", kind="property")
def _c53(ctx):
    rng = ctx.rng()
    cases = [(*c, float(rng.uniform(2.0, 5.0)), float(rng.uniform(0.2, 0.5))) for c in _lq_cases(rng)]
    # the same QP solved by OSQP (the reference's QP form), where the reference is installed
    cases = [(*c, None if ctx.stored else ctx.ref.ex05_lq.lq_solve_qp(*c[1:5])) for c in cases]

    def judge(tl, cs, outs, _, Q, r, A, b, c1, c2, qp):
        x, xc, xa = arrays(cs, outs, (Q.shape[0],))
        tl.holds(cs[0], resid(A @ x - b, b), 1e-8, "A q̈ = b (3.4)")
        tl.holds(cs[1], rel_err(xc, x), 1e-8, "the same minimizer when Q and r are scaled together")
        tl.holds(cs[2], rel_err(xa, x), 1e-8, "the same minimizer when A and b are scaled together")
        if qp is not None:
            tl.holds(cs[0], rel_err(x, qp), 1e-5, "the closed form to equal OSQP's minimizer of ½xᵀQx + rᵀx s.t. Ax = b")

    return per_case(ctx, cases, lambda lab, Q, r, A, b, c1, c2, qp: [
        Call("ex05_lq.lq_solve", (Q, r, A, b), {}, lab),
        Call("ex05_lq.lq_solve", (c1 * Q, c1 * r, A, b), {}, f"{lab}, cost × {c1:.3g}"),
        Call("ex05_lq.lq_solve", (Q, r, c2 * A, c2 * b), {}, f"{lab}, constraint × {c2:.3g}")], judge)


def _lq_control(rng):
    n, m = int(rng.integers(3, 7)), 2
    return [(f"random n = {n}, m = {m}", (I.spd(rng, n, 20.0), rng.normal(size=n), I.full_row_rank(rng, m, n),
                                          rng.normal(size=m)), {})]


@check("5.4", "ex05_lq", "lq_solve raises SingularityError when A lost full row rank (no huge numbers)",
       "lq_solve", kind="error")
def _c54(ctx):
    rng = ctx.rng()
    why = "A has lost full row rank: (3.8) needs (A Q⁻¹Aᵀ)⁻¹"
    cases = []
    for lab, m, n in (("row 3 = row 1", 3, 5), ("row 3 = row 1 + row 2", 3, 6)):
        A = I.full_row_rank(rng, m, n)
        A[2] = A[0] if lab == "row 3 = row 1" else A[0] + A[1]
        cases.append((f"random Q SPD, A {m}x{n} with {lab}",
                      (I.spd(rng, n, 20.0), rng.normal(size=n), A, rng.normal(size=m)), {}, why))
    rob = I.robot("planar3r-hs")
    q = I.stretched(rob, rng)
    d = rob.dynamics(q, rng.uniform(-0.5, 0.5, 3))  # stretched: J has rank 1
    cases.append((f"MTN problem of the stretched planar3r-hs, q = ({q[0]:.3g}, {q[1]:.3g}, 0)",
                  (d.M @ d.M, d.M @ d.n, d.J, rng.normal(size=2) - d.h), {}, why))
    return error_plan(ctx, "ex05_lq.lq_solve", cases, "SingularityError", controls=_lq_control(rng))


@check("5.5", "ex05_lq", "lq_solve raises InputError on a Q that is not positive definite (3.1)", "lq_solve",
       kind="error")
def _c55(ctx):
    rng = ctx.rng()
    n, m = int(rng.integers(3, 6)), 2
    r, A, b = rng.normal(size=n), I.full_row_rank(rng, m, n), rng.normal(size=m)
    w, V = np.linalg.eigh(I.spd(rng, n))
    k = int(rng.integers(n))
    Qi = (V * np.where(np.arange(n) == k, -w, w)) @ V.T  # symmetric, one negative eigenvalue
    cases = [("Q symmetric but indefinite (one negative eigenvalue)", (Qi, r, A, b), {},
              "Q must be symmetric positive definite (3.1)")]
    return error_plan(ctx, "ex05_lq.lq_solve", cases, "InputError", controls=_lq_control(rng))


# ============================================================ ex06_mtn (3.10)-(3.12)
def _ta_case(rng, m):
    v = [rng.normal(size=m) for _ in range(5)]
    return v + [I.diag(rng, m, 5.0, 20.0), I.diag(rng, m, 0.5, 5.0)]


numeric("6.1", "ex06_mtn", "task_accel equals ẍ_d + Kd(ẋ_d − ẋ) + Kp(x_d − x) (3.12)", "task_accel",
        lambda ctx: [(f"m = {m}", _ta_case(rng, m)) for rng in [ctx.rng()] for m in (2, 3, 3)], TOL)


@check("6.2", "ex06_mtn", "task_accel: ẍ_d on the reference, Kp e for a position error, Kd ė for a velocity error, "
       "their sum for both", "task_accel", kind="property")
def _c62(ctx):
    rng = ctx.rng()
    xdd, xd_d, x_d, _, _, Kp, Kd = _ta_case(rng, 3)
    de, dv = rng.normal(size=3), rng.normal(size=3)
    # both errors at once: a term in both (zero when either is) shows only there
    calls = [Call("ex06_mtn.task_accel", (xdd, xd_d, x_d, xd, x, Kp, Kd), {}, lab) for xd, x, lab in (
        (xd_d.copy(), x_d.copy(), "no error"), (xd_d.copy(), x_d - de, "position error only"),
        (xd_d - dv, x_d.copy(), "velocity error only"), (xd_d - dv, x_d - de, "both errors"))]
    expect = [(xdd, "ẍ = ẍ_d when x = x_d and ẋ = ẋ_d"), (xdd + Kp @ de, "ẍ − ẍ_d = Kp (x_d − x)"),
              (xdd + Kd @ dv, "ẍ − ẍ_d = Kd (ẋ_d − ẋ)"),
              (xdd + Kp @ de + Kd @ dv, "ẍ − ẍ_d = Kp (x_d − x) + Kd (ẋ_d − ẋ) (the two errors add up)")]

    def judge(tl, outs):
        for c, o, (e, what) in zip(calls, outs, expect):
            tl.holds(c, rel_err(to_array(c, o, (3,)), e), 1e-10, what)

    return judged(ctx, calls, judge)


def _ch3_states(rng):
    return [(name, rob, rob.dynamics(*I.state(rob, rng)), rng.normal(size=rob.m))
            for name in I.CH3_ROBOTS for rob in [I.robot(name)]]


def _problem_cases(ctx, args_of):
    return [(lab, rob, d, args_of(rob, d, xdd, ctx.rng(lab))) for lab, rob, d, xdd in _ch3_states(ctx.rng())]


def _problem_solution(ctx, path, args_of):
    """Plan: lq_solve on the student's (Q, r, A, b) gives the reference q̈ (the reference's lq_solve
    here where it is installed, else the student's own in the child)."""
    cases = [(*c, ctx.compute(lambda ref, a=c[3]: ref.ex05_lq.lq_solve(*_function(ref, path)(*a))))
             for c in _problem_cases(ctx, args_of)]

    def judge(tl, cs, outs, lab, rob, d, a, x_ref):
        c = cs[0]
        n, m = (2 * rob.dof, 2 * rob.m) if "mb" in path else (rob.dof, rob.m)
        Q, r, A, b = to_tuple(c, outs[0], [(n, n), (n,), (m, n), (m,)], PROBLEM)
        if ctx.stored:
            x = to_array(cs[1], outs[1], (n,))
        else:
            try:
                x = np.asarray(ctx.ref.ex05_lq.lq_solve(Q, r, A, b), float)
            except Exception as e:  # noqa: BLE001 — a singular student problem
                raise Fail(f"{c.path}: the reference lq_solve cannot solve your (Q, r, A, b): {e} "
                           f"(input: {c.label})") from None
            if not np.all(np.isfinite(x)):
                raise Fail(f"{c.path}: lq_solve on your (Q, r, A, b) gives NaN/inf: Q must be positive definite "
                           f"and A of full row rank (input: {c.label})")
        tl.close(c, x, x_ref, TOL, what="-> lq_solve(Q, r, A, b)")

    return per_case(ctx, cases, _problem_calls(path, ctx.stored), judge)


def _problem_calls(path, own_lq: bool):
    """A problem case's calls (:func:`per_case`): the problem, with ``own_lq`` then the student's
    lq_solve on it (where neither the reference nor the oracles solve it here)."""
    return lambda lab, rob, d, a, *_: [Call(path, a, {}, lab)] + (
        [Call("ex05_lq.lq_solve", (Use(0, star=True),), {}, lab + ", your lq_solve on your problem")] if own_lq else [])


def _minimizer(ctx, cs, outs, problem):
    """The oracle's minimizer of the student's problem (Fail when none), else the student's lq_solve's."""
    if not ctx.oracle:
        return to_array(cs[1], outs[1], (problem[0].shape[0],))
    x = ctx.oracle.kkt(*problem)
    if x is None:
        raise Fail(f"{cs[0].path}: your (Q, r, A, b) has no unique minimizer (singular KKT matrix): Q must be "
                   f"positive definite on null(A) and A of full row rank (input: {cs[0].label})")
    return x


def _task_and_torque(ctx, path, args_of, damped):
    def judge(tl, cs, outs, _, rob, d, a):
        c, n, m = cs[0], rob.dof, rob.m
        prob = to_tuple(c, outs[0], [(n, n), (n,), (m, n), (m,)], PROBLEM)
        _spd(c, prob[0])
        x = _minimizer(ctx, cs, outs, prob)
        xdd = a[1]
        tl.holds(c, resid(d.J @ x + d.h - xdd, xdd), 1e-7, "the minimizer of your problem to meet the task J q̈ + h = ẍ")
        tau = d.M @ x + d.n + (a[2] @ d.M @ d.qd if damped else 0.0)  # τ − τ_D with MTND's damping
        tl.holds(c, ortho(d.J, d.M @ tau), 1e-7, "M (τ − τ_D) ⊥ null(J) with τ_D = −D M q̇" if damped else
                 "M τ ⊥ null(J) with τ = M q̈ + n (q̈ minimizes ‖τ‖ among task-consistent accelerations)")

    return per_case(ctx, _problem_cases(ctx, args_of), _problem_calls(path, not ctx.oracle), judge)


# ============================================================ ex07_mtnd (3.23)-(3.26)
numeric("7.1", "ex07_mtnd", "damping_torque equals τ_D = −D M q̇ (3.23)", "damping_torque",
        lambda ctx: [(lab, (I.diag(rng, rob.dof, 1.0, 10.0), d.M, d.qd))
                     for rng in [ctx.rng()] for lab, rob, d, _ in _ch3_states(rng)], TOL)


@check("7.2", "ex07_mtnd", "damping_torque opposes the motion (q̇ᵀτ_D < 0 for D = dI), is linear in D, M and q̇, "
       "0 at rest, and a joint's damping acts on that joint alone", "damping_torque", kind="property")
def _c72(ctx):
    rng = ctx.rng()
    cases = [(lab, float(rng.uniform(1, 10)) * np.eye(rob.dof), d.M, d.qd) for lab, rob, d, _ in _ch3_states(rng)]
    # D = d I commutes with M, so −M D q̇ passes all of the above; a damping on one joint j
    # (D = d e_j e_jᵀ) tells D M q̇ (a torque on joint j) from M D q̇ (a column of M)
    cases = [(*c, int(rng.integers(len(c[3])))) for c in cases]

    def calls_of(lab, D, M, qd, j):
        Dj = np.zeros_like(D)
        Dj[j, j] = D[j, j]
        return [Call("ex07_mtnd.damping_torque", a, {}, lab + what) for a, what in (
            ((D, M, qd), ""), ((D, M, 2.0 * qd), ", 2 q̇"), ((D, M, np.zeros_like(qd)), ", q̇ = 0"),
            ((3.0 * D, M, qd), ", 3 D"), ((D, 0.5 * M, qd), ", M / 2"), ((Dj, M, qd), f", damping on joint {j + 1} only"))]

    def judge(tl, cs, outs, lab, D, M, qd, j):
        t1, t2, t0, t3, th, tj = arrays(cs, outs, qd.shape)
        if not qd @ t1 < 0:
            raise Fail(f"{cs[0].path}: expected q̇ᵀτ_D < 0 (the damping torque dissipates energy), "
                       f"got {qd @ t1:.3g} (input: {lab})")
        tl.holds(cs[1], rel_err(t2, 2 * t1), 1e-10, "τ_D(2 q̇) = 2 τ_D(q̇)")
        tl.holds(cs[2], float(np.max(np.abs(t0))), 1e-12, "τ_D = 0 at rest")
        tl.holds(cs[3], rel_err(t3, 3 * t1), 1e-10, "τ_D(3 D) = 3 τ_D(D)")
        tl.holds(cs[4], rel_err(th, 0.5 * t1), 1e-10, "τ_D(M / 2) = τ_D(M) / 2")
        tl.holds(cs[5], resid(np.delete(tj, j), t1, 1e-300), 1e-12,
                 f"τ_D = 0 on every joint but {j + 1} when only joint {j + 1} is damped (τ_D = −D (M q̇))")
        tl.holds(cs[5], resid(tj[j] - t1[j], t1, 1e-300), 1e-10,
                 f"joint {j + 1}'s torque the same as with every joint damped alike (D diagonal acts joint by joint)")

    return per_case(ctx, cases, calls_of, judge)


# ============================================================ ex08_mbp (3.13)-(3.22), ex09_mbpd (3.27)
def _mbp_args(rob, dyn, xdd, rng, damped=False):
    T = float(rng.choice([0.01, 0.1]) * rng.uniform(0.8, 1.2))
    plus = _plus_inputs(rob, dyn, rng)
    xdd1 = rng.normal(size=rob.m)
    wk, wk1 = (1.0, 1.0) if rng.uniform() < 0.5 else (1.0, float(rng.uniform(0.3, 2.0)))
    if damped:
        return (dyn, plus, xdd, xdd1, T, I.diag(rng, rob.dof, 2.0, 10.0), I.diag(rng, rob.dof, 2.0, 10.0), wk, wk1)
    return (dyn, plus, xdd, xdd1, T, wk, wk1)


def _preview_property(ctx, path, args_of, damped):
    rng = ctx.rng("z")
    cases = [(*c, rng.normal(size=(4, 2 * c[1].dof))) for c in _problem_cases(ctx, args_of)]

    def judge(tl, cs, outs, _, rob, d, a, Z):
        c, n, m = cs[0], rob.dof, rob.m
        Q, r, A, b = to_tuple(c, outs[0], [(2 * n, 2 * n), (2 * n,), (2 * m, 2 * n), (2 * m,)], PROBLEM)
        if damped:
            _, plus, xk, xk1, T, Dk, Dk1, wk, wk1 = a
        else:
            _, plus, xk, xk1, T, wk, wk1 = a
            Dk = Dk1 = np.zeros((n, n))
        _spd(c, Q)
        sv = np.linalg.svd(A, compute_uv=False)
        if not sv[-1] > 1e-9 * sv[0]:
            raise Fail(f"{c.path}: expected A of full row rank 2m = {2 * m} (two task rows, one per sample), "
                       f"(input: {c.label})")
        x = _minimizer(ctx, cs, outs, (Q, r, A, b))
        tl.holds(c, resid(d.J @ x[:n] + d.h - xk, xk), 1e-7,
                 "the minimizer of your problem to meet the task of this sample, J_k q̈_k + h_k = ẍ_k")
        if not ctx.oracle:
            return
        H, task = ctx.oracle.preview_terms(d, xk, xk1, T, Dk, Dk1, wk, wk1, plus)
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
        tl.holds(c, resid(res - want, want), 1e-8,
                 "A z − b to equal the task residuals of (3.17): J_k q̈_k + h_k − ẍ_k and "
                 "J_k+ q̈_k+1 + (J_k+ − J_k) q̈_k + h_k+ − ẍ_k+1, with h_k+ = (J_k+ − J_k) q̇_k / T (3.15)")

    return per_case(ctx, cases, _problem_calls(path, not ctx.oracle), judge)


# -- ex08's preview helpers (3.15)-(3.16), (3.19), (3.21) -------------------------------------------
PREVIEW = ("M_k+", "S_k+", "g_k+", "J_k+", "h_k+")


def _preview_states(ctx):
    """(label, robot, dyn, T) on each Ch. 3 robot."""
    rng = ctx.rng()
    return [(lab, rob, d, float(rng.choice([0.002, 0.01, 0.1]) * rng.uniform(0.8, 1.2)))
            for lab, rob, d, _ in _ch3_states(rng)]


def _plus_inputs(rob, d, rng):
    """The k+ inputs of preview_cost / preview_constraint / mbp(d)_problem: the model at another
    state (their role in (3.19)/(3.21) matters, and the handout must not carry their computation)."""
    q2, _ = I.state(rob, rng)
    Mp, Sp, gp, Jp = rob.M(q2), rob.S(q2, d.qd), rob.g(q2), rob.J(q2)
    return Mp, Sp, gp, Jp, rng.normal(scale=0.5, size=rob.m)


numeric("8.4", "ex08_mbp", "preview_quantities equals (M_k+, S_k+, g_k+, J_k+, h_k+) of (3.15)-(3.16)",
        "preview_quantities",
        lambda ctx: [(f"{lab}, T = {T:.3g}", (rob, d, T)) for lab, rob, d, T in _preview_states(ctx)], TOL, names=PREVIEW)


@check("8.5", "ex08_mbp", "preview_quantities: the model at q_k + q̇_k T, tending to the model at q_k as T → 0 "
       "(dM_k+/dT = Ṁ_k, h_k+ → J̇q̇)", "preview_quantities", kind="property")
def _c85(ctx):
    def judge(tl, cs, outs, _, rob, d, T):
        n, m = rob.dof, rob.m
        shapes = [(n, n), (n, n), (n,), (m, n), (m,)]
        (c, c0, c1), (o, o0, o1) = cs, outs
        Mp, Sp, gp, Jp, hp = to_tuple(c, o, shapes, PREVIEW)
        M0, S0, g0, J0, h0 = to_tuple(c0, o0, shapes, PREVIEW)
        M1 = to_tuple(c1, o1, shapes, PREVIEW)[0]
        _spd(c, Mp, "M_k+")
        # as T → 0 the previewed quantities tend to those of the state itself (the model's values)
        for name, got, want in (("M_k+", M0, d.M), ("S_k+", S0, d.S), ("g_k+", g0, d.g), ("J_k+", J0, d.J),
                                ("h_k+", h0, d.h)):
            tl.holds(c0, rel_err(got, want), 1e-5, f"{name} → its value at q_k as T → 0 (T = 1e-7)")
        # and M_k+ moves with the joints: (M(q + q̇ 2T) − M(q + q̇ T)) / T → Ṁ = Σ ∂M/∂q_i q̇_i
        Mdot = np.einsum("ijk,i->jk", rob.dM_dq(d.q), d.qd)
        if float(np.max(np.abs(Mdot))) > 1e-6 * float(np.max(np.abs(d.M))):
            tl.holds(c1, rel_err((M1 - M0) / 1e-7, Mdot), 1e-3, "(M_k+(2T) − M_k+(T)) / T → Ṁ_k (M_k+ is M at "
                     "q_k + q̇_k T)")
        tl.holds(c, rel_err(hp, (Jp - J0) @ d.qd / T), 1e-4, "h_k+ = (J_k+ − J_k) q̇_k / T (3.15)")
        # n = S q̇ + g computed by RNEA, independently of pinocchio's Coriolis matrix S (the model alone)
        tl.holds(c, rel_err(Sp @ d.qd + gp, rob.n(d.q + d.qd * T, d.qd)), 1e-8,
                 "S_k+ q̇_k + g_k+ = n(q_k + q̇_k T, q̇_k) (S_k+ taken with the velocity q̇_k, (3.16))")
        if ctx.oracle:
            oM, oS, og, oJ, oh = ctx.oracle.plus_model(rob, d, T)
            tl.holds(c, rel_err(Mp, oM), 1e-8, "M_k+ = M(q_k + q̇_k T)")
            tl.holds(c, rel_err(gp, og), 1e-8, "g_k+ = g(q_k + q̇_k T)")
            tl.holds(c, rel_err(Jp, oJ), 1e-8, "J_k+ = J(q_k + q̇_k T)")
            tl.holds(c, rel_err(hp, oh), 1e-8, "h_k+ = (J_k+ − J_k) q̇_k / T (3.15)")

    return per_case(ctx, _preview_states(ctx), lambda lab, rob, d, T: [
        Call("ex08_mbp.preview_quantities", (rob, d, t), {}, f"{lab}, T = {text}")
        for t, text in ((T, f"{T:.3g}"), (1e-7, "1e-7"), (2e-7, "2e-7"))], judge)


def _cost_cases(ctx):
    """preview_cost inputs: MBP terms of the robots (one with MBPD's S + D M), a random set with a
    non-symmetric S_k+ (Sᵀ and S cannot be confused), weights default or random."""
    rng = ctx.rng("cost")
    cases = []
    for j, (lab, rob, d, T) in enumerate(_preview_states(ctx)):
        Mp, Sp, gp, _, _ = _plus_inputs(rob, d, rng)
        ckp = Sp @ d.qd + gp
        if j == 1:  # MBPD's call: S_k+ + D_k+1 M_k+ and c_k with D_k M_k q̇_k (3.27)
            Dk, Dk1 = I.diag(rng, rob.dof, 2.0, 10.0), I.diag(rng, rob.dof, 2.0, 10.0)
            Sp = Sp + Dk1 @ Mp
            args = (d.M, d.n + Dk @ d.M @ d.qd, Mp, Sp, Sp @ d.qd + gp, T)
            lab += ", MBPD's S + D M"
        else:
            args = (d.M, d.n, Mp, Sp, ckp, T)
        kw = {} if j == 0 else {"wk": float(rng.uniform(0.5, 2.0)), "wk1": float(rng.uniform(0.3, 2.0))}
        cases.append((f"{lab}, T = {T:.3g}" + ("" if kw else ", default weights"), args, kw))
    n = int(rng.integers(3, 6))
    args = (I.spd(rng, n, 30.0), rng.normal(size=n), I.spd(rng, n, 30.0), rng.normal(size=(n, n)),
            rng.normal(size=n), float(rng.uniform(0.02, 0.08)))
    cases.append((f"random n = {n}, non-symmetric S_k+", args, {"wk": float(rng.uniform(0.5, 1.0)),
                                                                  "wk1": float(rng.uniform(1.0, 2.0))}))
    return cases


numeric("8.6", "ex08_mbp", "preview_cost equals Q, r of (3.19)", "preview_cost", _cost_cases, TOL, names=("Q", "r"))


@check("8.7", "ex08_mbp", "preview_cost: Q symmetric positive definite and linear in each weight; "
       "½zᵀQz + rᵀz = ½(w_k‖τ_k‖² + w_k+1‖τ_k+1‖²) up to a constant (3.17), App. C", "preview_cost", kind="property")
def _c87(ctx):
    rng = ctx.rng("z")
    cases = [(*c, rng.normal(size=(8, 2 * c[1][0].shape[0]))) for c in _cost_cases(ctx)]

    def calls_of(lab, a, kw, Z):
        wk, wk1 = kw.get("wk", 1.0), kw.get("wk1", 1.0)
        return [Call("ex08_mbp.preview_cost", a, {"wk": x * wk, "wk1": y * wk1}, lab + what) for x, y, what in (
            (1, 1, ""), (2, 1, ", 2 w_k"), (1, 3, ", 3 w_k+1"), (2, 3, ", 2 w_k, 3 w_k+1"))]

    def judge(tl, cs, outs, _, a, kw, Z):
        Mk, ck, Mkp, Skp, ckp, T = a
        n = Mk.shape[0]
        (Q, r), (Qa, ra), (Qb, rb), (Qab, rab) = [to_tuple(c, o, [(2 * n, 2 * n), (2 * n,)], ("Q", "r"))
                                                  for c, o in zip(cs, outs)]
        c = cs[0]
        _spd(c, Q)
        # Q = w_k Q_k + w_k+1 Q_k+1: the changes made by each weight add up
        tl.holds(cs[3], rel_err(Qab - Q, (Qa - Q) + (Qb - Q)), 1e-9,
                 "Q(2w_k, 3w_k+1) − Q = (Q(2w_k, w_k+1) − Q) + (Q(w_k, 3w_k+1) − Q) (Q linear in each weight)")
        tl.holds(cs[3], rel_err(rab - r, (ra - r) + (rb - r)), 1e-9, "r linear in each weight likewise")
        if not float(np.max(np.abs(Qa - Q))) > 1e-9 * float(np.max(np.abs(Q))):
            raise Fail(f"{cs[1].path}: expected the weight w_k to change Q (input: {cs[1].label})")
        if ctx.oracle:
            H2 = ctx.oracle.preview_cost_terms(Mk, ck, Mkp, Skp, ckp, T, kw.get("wk", 1.0), kw.get("wk1", 1.0))
            f = np.array([0.5 * z @ Q @ z + r @ z for z in Z])
            h = np.array([H2(z) for z in Z])
            tl.holds(c, rel_err(f[1:] - f[0], h[1:] - h[0]), 1e-8,
                     "½zᵀQz + rᵀz − H2(z) constant, H2 = ½(w_k‖M_k q̈_k + c_k‖² + w_k+1‖M_k+ q̈_k+1 + T S_k+ q̈_k + "
                     "c_k+‖²) (3.17)")

    return per_case(ctx, cases, calls_of, judge)


def _constraint_cases(ctx):
    """preview_constraint inputs: the task rows of the robots, and a random m = 2."""
    rng = ctx.rng("constraint")
    cases = []
    for lab, rob, d, T in _preview_states(ctx):
        _, _, _, Jp, hp = _plus_inputs(rob, d, rng)
        cases.append((f"{lab}, T = {T:.3g}", (d.J, Jp, d.h, hp, rng.normal(size=rob.m), rng.normal(size=rob.m))))
    m, n = 2, int(rng.integers(4, 7))
    cases.append((f"random m = {m}, n = {n}", (rng.normal(size=(m, n)), rng.normal(size=(m, n)), rng.normal(size=m),
                                                rng.normal(size=m), rng.normal(size=m), rng.normal(size=m))))
    return cases


numeric("8.8", "ex08_mbp", "preview_constraint equals A, b of (3.21)", "preview_constraint", _constraint_cases, TOL,
        names=("A", "b"))


@check("8.9", "ex08_mbp", "preview_constraint: A of full row rank, b moves with ẍ_k, ẍ_k+1 and against h_k, h_k+; "
       "A z − b are the task rows of (3.15)", "preview_constraint", kind="property")
def _c89(ctx):
    rng = ctx.rng("z")
    cases = [(*c, rng.normal(size=c[1][0].shape[0])) for c in _constraint_cases(ctx)]
    cases = [(*c, rng.normal(size=(4, 2 * c[1][0].shape[1]))) for c in cases]

    def calls_of(lab, a, s, Z):
        Jk, Jkp, hk, hkp, xk, xk1 = a
        return [Call("ex08_mbp.preview_constraint", args, {}, lab + what) for args, what in (
            (a, ""), ((Jk, Jkp, hk, hkp, xk + s, xk1), ", ẍ_k + Δ"), ((Jk, Jkp, hk, hkp, xk, xk1 + s), ", ẍ_k+1 + Δ"),
            ((Jk, Jkp, hk + s, hkp + s, xk, xk1), ", h_k, h_k+ + Δ"))]

    def judge(tl, cs, outs, _, a, s, Z):
        Jk, Jkp, hk, hkp, xk, xk1 = a
        m, n = Jk.shape
        (A, b), (A1, b1), (A2, b2), (A3, b3) = [to_tuple(c, o, [(2 * m, 2 * n), (2 * m,)], ("A", "b"))
                                                for c, o in zip(cs, outs)]
        c = cs[0]
        sv = np.linalg.svd(A, compute_uv=False)
        if not sv[-1] > 1e-9 * sv[0]:
            raise Fail(f"{c.path}: expected A of full row rank 2m = {2 * m} (input: {c.label})")
        zero = np.zeros(m)
        for ci, Ai, bi, want, what in ((cs[1], A1, b1, np.concatenate([s, zero]), "ẍ_k + Δ moves b by (Δ, 0)"),
                                       (cs[2], A2, b2, np.concatenate([zero, s]), "ẍ_k+1 + Δ moves b by (0, Δ)"),
                                       (cs[3], A3, b3, -np.concatenate([s, s]), "h_k + Δ, h_k+ + Δ move b by −(Δ, Δ)")):
            tl.holds(ci, resid(Ai - A, A), 1e-12, "A not to depend on the desired accelerations or on h")
            tl.holds(ci, resid((bi - b) - want, s), 1e-10, what)
        if ctx.oracle:
            for z in Z:
                want = ctx.oracle.preview_rows(Jk, Jkp, hk, hkp, xk, xk1, z)
                tl.holds(c, resid(A @ z - b - want, want), 1e-10,
                         "A z − b = (ẍ_k(z) − ẍ_k, ẍ_k+1(z) − ẍ_k+1): the first rows J_k q̈_k + h_k − ẍ_k, the "
                         "second J_k+ q̈_k+1 + (J_k+ − J_k) q̈_k + h_k+ − ẍ_k+1 (3.15)")

    return per_case(ctx, cases, calls_of, judge)


# -- the three checks of each problem function of ex06-ex09 -------------------------------------------
def _problem_checks(step, fn, functions, args_of, judge_property, damped, numbers, titles) -> None:
    """(Q, r, A, b) equal to the reference's; lq_solve on them gives the reference q̈; and
    ``judge_property(ctx, path, args_of, damped)``."""
    path = f"{step}.{fn}"
    numeric(numbers[0], step, titles[0], functions,
            lambda ctx: [(lab, a) for lab, _, _, a in _problem_cases(ctx, args_of)], TOL, weight=2, names=PROBLEM)
    check(numbers[1], step, titles[1], functions)(lambda ctx: _problem_solution(ctx, path, args_of))
    check(numbers[2], step, titles[2], functions, weight=2, kind="property")(
        lambda ctx: judge_property(ctx, path, args_of, damped))


for _row in (
    ("ex06_mtn", "mtn_problem", "mtn_problem", lambda rob, dyn, xdd, rng: (dyn, xdd), _task_and_torque, False,
     ("6.3", "6.4", "6.5"),
     ("mtn_problem equals Q = M², r = M n, A = J, b = ẍ − h (3.11)",
      "lq_solve on your MTN problem gives the reference q̈",
      "MTN: the minimizer meets J q̈ + h = ẍ and has M τ ⊥ null(J) (min ‖τ‖, (3.10))")),
    ("ex07_mtnd", "mtnd_problem", ("mtnd_problem", "damping_torque"),
     lambda rob, dyn, xdd, rng: (dyn, xdd, I.diag(rng, rob.dof, 2.0, 10.0)), _task_and_torque, True,
     ("7.3", "7.4", "7.5"),
     ("mtnd_problem equals Q = M², r = M((S + D M)q̇ + g), A = J, b = ẍ − h (3.26)",
      "lq_solve on your MTND problem gives the reference q̈",
      "MTND: the minimizer meets the task and has M(τ − τ_D) ⊥ null(J) (min ‖τ − τ_D‖, (3.25))")),
    ("ex08_mbp", "mbp_problem", "mbp_problem", _mbp_args, _preview_property, False, ("8.1", "8.2", "8.3"),
     ("mbp_problem equals Q, r of (3.19) and A, b of (3.21)",
      "lq_solve on your MBP problem gives the reference (q̈_k, q̈_k+1) (3.22)",
      "MBP: ½zᵀQz + rᵀz is the previewed torque cost H2 and A z = b the two task rows (3.17)")),
    ("ex09_mbpd", "mbpd_problem", "mbpd_problem", functools.partial(_mbp_args, damped=True), _preview_property, True,
     ("9.1", "9.2", "9.3"),
     ("mbpd_problem equals (3.19)/(3.21) with S → S + D M (3.27)",
      "lq_solve on your MBPD problem gives the reference (q̈_k, q̈_k+1)",
      "MBPD: ½zᵀQz + rᵀz is the damped previewed cost H4 and A z = b the task rows (3.27)")),
):
    _problem_checks(*_row)
