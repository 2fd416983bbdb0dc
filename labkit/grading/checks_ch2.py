"""Graded checks of Chapter 2 (ex01..ex04): pseudoinverses, PGV, WPV, ACC.

Numeric checks compare the functions of arrays with the reference; property checks hold the
functions on the robot to identities of the thesis whatever the reference says (J J# = I, J P = 0,
J q' = x', the error dynamics (2.27), a gradient equal to finite differences of the student's own
objective; with the oracles also the grader's own computation); an error check holds a J that
lost row rank to SingularityError, a regular input beside it still answered.
"""
from __future__ import annotations

import numpy as np

from labkit.grading import inputs as I
from labkit.grading.core import (Call, Fail, Plan, Use, _as, _parts, arrays, check, error_plan, judged, null_projector,
                                 numeric, per_case, reference_check, rel_err, resid, to_array,
                                 to_float)

TOL = 1e-6  # closed forms: only round-off separates two correct implementations
TOL_GRAD = 1e-5  # exact gradients vs each other
#: an exact gradient (2.2, 2.3, 4.2, 4.3) vs the reference's: the exercise is the derivation. Two exact
#: gradients written differently agree to rounding; central differences of k with any one step, and
#: Richardson's extrapolation of them, err by more on these inputs (docs/grading.md has the measurements)
TOL_EXACT = 1e-12
TOL_FD = 2e-5  # exact gradient vs central finite differences (step 1e-6)
FD_STEP = 1e-6


def _fd_calls(path, rob, q, extra, label):
    """Calls of the student's scalar function at q ± h e_i."""
    return [Call(path, (rob, q + sgn * FD_STEP * e) + extra[0], dict(extra[1]),
                 f"{label}, q {'+' if sgn > 0 else '-'} h e{i + 1}")
            for i, e in enumerate(np.eye(rob.dof)) for sgn in (1.0, -1.0)]


def _fd_grad(values, n):
    v = np.asarray(values).reshape(n, 2)
    return (v[:, 0] - v[:, 1]) / (2 * FD_STEP)


def _fd_rel(grad, fd) -> float:
    """|grad − fd| relative to the larger of the two (a zero gradient is judged separately)."""
    scale = max(float(np.max(np.abs(fd))), float(np.max(np.abs(grad))), 1e-300)
    return float(np.max(np.abs(grad - fd))) / scale


# ============================================================ ex01_pinv (1.12), (1.13)
def _pinv_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        J = rob.J(I.config(rob, rng))
        cases += [(f"J of {name}, W = None", J, None), (f"J of {name}, W = M(q)", J, rob.M(I.config(rob, rng)))]
    return cases + [("random 2x5 J, W SPD", I.full_row_rank(rng, 2, 5), I.spd(rng, 5))]


def _pinv_inputs(ctx):
    return [(lab, (J,), {} if W is None else {"W": W}) for lab, J, W in _pinv_cases(ctx.rng())]


def _pinv_plan(fn, judge):
    """build(ctx): ``fn`` of ex01 on each pseudoinverse case, judged by ``judge(tally, call, out, label, J, W)``."""
    return lambda ctx: per_case(ctx, _pinv_cases(ctx.rng()), lambda lab, J, W: Call(
        f"ex01_pinv.{fn}", (J,), {} if W is None else {"W": W}, lab), judge)


numeric("1.1", "ex01_pinv", "weighted_pinv equals J#_W = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ (1.12)", "weighted_pinv", _pinv_inputs, TOL,
        weight=2)


def _c12(t, c, o, _, J, W):
    P = to_array(c, o, (J.shape[1], J.shape[0]))
    t.holds(c, float(np.max(np.abs(J @ P - np.eye(J.shape[0])))), 1e-8, "J @ J#_W = I (a right inverse)")
    S = (np.eye(J.shape[1]) if W is None else W) @ P @ J
    t.holds(c, resid(S - S.T, S), 1e-8, "W J#_W J symmetric (J#_W is the W-weighted minimum-norm inverse)")


check("1.2", "ex01_pinv", "weighted_pinv is a right inverse, J J#_W = I, and W J#_W J is symmetric",
      "weighted_pinv", kind="property")(_pinv_plan("weighted_pinv", _c12))
numeric("1.3", "ex01_pinv", "null_space_projector equals I − J#_W J (1.13)", "null_space_projector", _pinv_inputs,
        TOL)


def _c14(t, c, o, _, J, W):
    m, n = J.shape
    P = to_array(c, o, (n, n))
    t.holds(c, resid(J @ P, J), 1e-8, "J @ P = 0 (P maps into the null space of J)")
    t.holds(c, float(np.max(np.abs(P @ P - P))), 1e-8, "P @ P = P (a projector)")
    t.holds(c, abs(float(np.trace(P)) - (n - m)), 1e-6, f"trace(P) = n − m = {n - m} (projects onto the whole null space)")
    if W is not None:  # the W-weighted projector is W-self-adjoint: W P = (W P)ᵀ
        WP = W @ P
        t.holds(c, resid(WP - WP.T, WP), 1e-8, "W P symmetric (the projector of (1.13) with the weight W)")


check("1.4", "ex01_pinv", "null_space_projector: J P = 0, P P = P, rank n − m", "null_space_projector",
      kind="property")(_pinv_plan("null_space_projector", _c14))


@check("1.5", "ex01_pinv", "weighted_pinv raises SingularityError when J lost row rank (no huge numbers)",
       "weighted_pinv", kind="error")
def _c15(ctx):
    # Jacobians that lost row rank: stretched arms and a random J whose last row is the sum of the others
    rng, p3, lwr = ctx.rng(), I.robot("planar3r"), I.robot("lwr4")
    q1, q2, ql = I.stretched(p3, rng), I.stretched(p3, rng), I.stretched(lwr, rng)
    why = "J has lost row rank, J W⁻¹Jᵀ is singular"
    J3 = I.full_row_rank(rng, 2, 6)
    J3 = np.vstack([J3, J3[0] + J3[1]])
    cases = [(f"stretched planar3r, q = ({q1[0]:.3g}, {q1[1]:.3g}, 0), W = None", (p3.J(q1),), {}, why),
             (f"stretched planar3r, q = ({q2[0]:.3g}, {q2[1]:.3g}, 0), W = M(q)", (p3.J(q2),), {"W": p3.M(q2)}, why),
             ("lwr4 stretched upright", (lwr.J(ql),), {}, why),
             ("random 3x6 J, row 3 = row 1 + row 2, W SPD", (J3,), {"W": I.spd(rng, 6)}, why)]
    return error_plan(ctx, "ex01_pinv.weighted_pinv", cases, "SingularityError",
                      controls=[("planar3r away from singularities", (p3.J(I.config(p3, rng)),), {})])


def _range_cases(rng):
    """(label, J, q, q_min, q_max, weight): q drawn within the ranges of the UR10 and the LWR, J at
    a well-conditioned state, and a random 2x5 J with off-centre ranges, one joint without a range
    (planar3r has none: its ∇k is 0 up to the rounding of how q̄ is written, no value to compare)."""
    def within(lo, hi):
        f = np.isfinite(lo) & np.isfinite(hi)
        return rng.uniform(np.where(f, lo, -3.0), np.where(f, hi, 3.0))

    cases = [(name, rob.J(I.config(rob, rng)), within(rob.q_min, rob.q_max), rob.q_min, rob.q_max,
              float(rng.uniform(1.0, 100.0))) for name in ("ur10", "lwr4") for rob in [I.robot(name)]]
    lo, hi = -rng.uniform(0.5, 3.0, 5), rng.uniform(0.5, 3.0, 5)
    lo[2], hi[2] = -np.inf, np.inf
    return cases + [("random 2x5 J, joint 3 without a range", I.full_row_rank(rng, 2, 5), within(lo, hi), lo, hi,
                     float(rng.uniform(1.0, 100.0)))]


def _range_k(q, lo, hi) -> float:
    """k(q) of (1.15), −1/(2n) Σ ((q_i − q̄_i)/(q_M,i − q_m,i))² over the joints with a range."""
    f = np.isfinite(lo) & np.isfinite(hi)
    return float(-np.sum(((q[f] - (lo[f] + hi[f]) / 2) / (hi[f] - lo[f])) ** 2) / (2 * q.size))


@check("1.6", "ex01_pinv", "joint_range_gradient equals ∇k of (1.15) and central differences of k(q)",
       "joint_range_gradient")
def _c16(ctx):
    cases = [(lab, q, lo, hi, ctx.reference("ex01_pinv.joint_range_gradient", q, lo, hi))
             for lab, _, q, lo, hi, _ in _range_cases(ctx.rng())]

    def judge(tl, c, o, _, q, lo, hi, r):
        g = to_array(c, o, q.shape)
        tl.close(c, g, r, TOL)
        e = np.eye(q.size) * FD_STEP
        fd = np.array([(_range_k(q + d, lo, hi) - _range_k(q - d, lo, hi)) / (2 * FD_STEP) for d in e])
        tl.holds(c, _fd_rel(g, fd), TOL_FD, "∇k to equal central differences of k(q) = −1/(2n) Σ ((q_i − q̄_i)/"
                 "(q_M,i − q_m,i))² (1.15), a joint without a range adding nothing")

    return per_case(ctx, cases, lambda lab, q, lo, hi, r: Call("ex01_pinv.joint_range_gradient", (q, lo, hi), {}, lab),
                    judge)


@check("1.7", "ex01_pinv", "joint_range_term equals (I − J#J) weight ∇k (1.13 with 1.15): J term = 0, the null-space "
       "projection of your weight · joint_range_gradient", ("joint_range_term", "joint_range_gradient",
                                                           "null_space_projector"), kind="property")
def _c17(ctx):
    cases = [(lab, J, q, lo, hi, w, ctx.reference("ex01_pinv.joint_range_term", J, q, lo, hi, w))
             for lab, J, q, lo, hi, w in _range_cases(ctx.rng())]

    def judge(tl, cs, outs, _, J, q, lo, hi, w, r):
        v, g = arrays(cs, outs, q.shape)
        tl.close(cs[0], v, r, TOL)
        tl.holds(cs[0], resid(J @ v, np.abs(J).max() * w * g, 1e-300), 1e-8,
                 "J term = 0 (the task point does not move)")
        tl.holds(cs[0], rel_err(v, null_projector(J) @ (w * g)), 1e-7,
                 "term = (I − J⁺J) weight ∇k with ∇k your joint_range_gradient (1.13)")

    return per_case(ctx, cases, lambda lab, J, q, lo, hi, w, r: [
        Call("ex01_pinv.joint_range_term", (J, q, lo, hi, w), {}, f"{lab}, weight = {w:.3g}"),
        Call("ex01_pinv.joint_range_gradient", (q, lo, hi), {}, lab)], judge)


# ============================================================ ex02_pgv (2.12)-(2.14)
def _k_cases(rng, per_robot=2, max_cond=60.0):
    return [(f"{name}, state {j + 1}", rob, I.config(rob, rng, max_cond=max_cond), I.unit(rng, rob.m))
            for name in I.CH2_ROBOTS for rob in [I.robot(name)] for j in range(per_robot)]


def _exact_cases(ctx, path, args_of):
    """:func:`per_case` cases ("ref", call, reference, TOL_EXACT) of ``path`` on states whose J is well
    conditioned (so that the rounding of an exact gradient, however written, stays far below TOL_EXACT)."""
    return [("ref", Call(path, a, {}, f"{lab}, the exact gradient"), ctx.reference(path, *a), TOL_EXACT)
            for lab, rob, q, t in _k_cases(ctx.rng("exact"), max_cond=10.0) for a in [args_of(rob, q, t)]]


def _judge_ref(tl, c, o, names, r, tol) -> None:
    """A "ref" case: the answer equals the reference to ``tol``, an exact gradient to rounding (with
    ``names``, a (J#, ∇k1) tuple whose pseudoinverse is held to TOL_GRAD only)."""
    got = _as(c, o, r, names)
    if tol != TOL_EXACT:
        tl.close(c, got, r, tol, names=names)
    elif names:
        tl.close(c, got[0], _parts(r)[0], TOL_GRAD, what=f"-> {names[0]}")
        tl.close(c, got[1], _parts(r)[1], TOL_EXACT, what=f"-> {names[1]}", hint=EXACT_HINT)
    else:
        tl.close(c, got, r, TOL_EXACT, hint=EXACT_HINT)


def _terms(rob, q):
    """M, J, ∂M/∂q, ∂J/∂q at q: the model terms the functions of arrays take."""
    return rob.M(q), rob.J(q), rob.dM_dq(q), rob.dJ_dq(q)


numeric("2.1", "ex02_pgv", "k_of equals tᵀ(M J#)ᵀ(M J#)t (2.14)", "k_of",
        lambda ctx: [(lab, (rob.M(q), rob.J(q), t)) for lab, rob, q, t in _k_cases(ctx.rng())], TOL)


EXACT_HINT = "the exact gradient, derived as the docstring shows: finite differences of k are not exact enough"


@check("2.2", "ex02_pgv", "grad_k_of equals the reference gradient of (2.14) to rounding (the exact gradient)",
       "grad_k_of", weight=2)
def _c22(ctx):
    cases = _k_cases(ctx.rng())
    return _gradient_plan(ctx, "ex02_pgv.grad_k_of", [(lab, (*_terms(rob, q), t)) for lab, rob, q, t in cases],
                          lambda rob, q, t: (*_terms(rob, q), t))


def _gradient_plan(ctx, path, cases, exact_args, names=None) -> Plan:
    """Plan: ``path`` on each case ``(label, args)`` equals the reference to TOL_GRAD, and on the
    well-conditioned states of :func:`_exact_cases` (arguments ``exact_args(rob, q, t)``) its
    gradient equals the reference's to rounding."""
    cases = [("ref", Call(path, args, {}, lab), ctx.reference(path, *args), TOL_GRAD) for lab, args in cases]
    return per_case(ctx, cases + _exact_cases(ctx, path, exact_args), lambda kind, c, r, tol: c,
                    lambda tl, c, o, kind, _, r, tol: _judge_ref(tl, c, o, names, r, tol))


def _grad_fd_plan(ctx, grad_path, k_path, extra_of, oracle_k=None, exact_of=None):
    """Plan: the gradient equals central differences of the student's own k (and, with the oracles,
    of the grader's k); k > 0 and not constant; and at the arguments ``exact_of(t)`` the gradient
    equals the reference's to rounding (differencing, which the first part cannot tell from the
    derivation, fails there)."""
    kname = k_path.split(".")[1]
    cases = [("fd", lab, rob, q, extra_of(t)) for lab, rob, q, t in _k_cases(ctx.rng(), per_robot=1)]
    cases += _exact_cases(ctx, grad_path, lambda rob, q, t: (rob, q) + (exact_of or extra_of)(t)[0])

    def calls_of(kind, *case):
        if kind == "ref":
            return [case[0]]
        lab, rob, q, extra = case
        return [Call(path, (rob, q) + extra[0], dict(extra[1]), lab) for path in (grad_path, k_path)] \
            + _fd_calls(k_path, rob, q, extra, lab)

    def judge(tl, cs, outs, kind, *case):
        if kind == "ref":
            return _judge_ref(tl, cs[0], outs[0], None, *case[1:])
        lab, rob, q, extra = case
        g, n = cs[0], rob.dof
        grad = to_array(g, outs[0], (n,))
        k0 = to_float(cs[1], outs[1])
        if not k0 > 0:
            raise Fail(f"{cs[1].path}: expected k > 0 (a squared norm of the nonzero joint velocity "
                       f"that realizes a unit tangent), got {k0:.3g} (input: {g.label})")
        fd = _fd_grad([to_float(c, o) for c, o in zip(cs[2:], outs[2:])], n)
        if not float(np.max(np.abs(fd))) > 1e-9 * max(1.0, abs(k0)):  # a constant k passes trivially
            raise Fail(f"{g.path.split('.')[0]}: your {kname} does not change with q here (its finite differences "
                       f"are zero), so its gradient cannot be checked; k is a squared norm that depends on the "
                       f"configuration (input: {g.label})")
        tl.holds(g, _fd_rel(grad, fd), TOL_FD, f"the gradient to equal central finite differences of your {kname}",
                 hint="differentiate M(q) and J(q) (robot.dM_dq, robot.dJ_dq), not only one of them")
        if oracle_k is not None:
            fo = ctx.oracle.fd_gradient(lambda qq: oracle_k(rob, qq, *extra[0]), q)
            tl.holds(g, _fd_rel(grad, fo), TOL_FD, f"the gradient of {kname} as (2.14)/(2.23) define it "
                     f"(the grader's own finite differences)")

    return per_case(ctx, cases, calls_of, judge)


@check("2.3", "ex02_pgv", "grad_k_dyn matches finite differences of your k_dyn and is the exact gradient",
       ("grad_k_dyn", "k_dyn", "grad_k_of", "k_of"), kind="property")
def _c23(ctx):
    return _grad_fd_plan(ctx, "ex02_pgv.grad_k_dyn", "ex02_pgv.k_dyn", lambda t: ((t,), {}),
                         oracle_k=ctx.oracle.k_dyn if ctx.oracle else None)


def _pgv_cases(rng):
    return [(name, rob, I.config(rob, rng), rng.normal(size=rob.m), I.unit(rng, rob.m), float(rng.uniform(0.05, 0.5)))
            for name in I.CH2_ROBOTS for rob in [I.robot(name)]]


numeric("2.4", "ex02_pgv", "pgv equals q' = J#x' − δ(I − J#J)∇k (2.12)", ("pgv", "grad_k_of"),
        lambda ctx: [(f"{lab}, δ = {delta:.3g}", (*_terms(rob, q), xp, t, delta))
                     for lab, rob, q, xp, t, d in _pgv_cases(ctx.rng()) for delta in (0.0, d)], TOL_GRAD, weight=2)


@check("2.5", "ex02_pgv", "pgv_qp meets J q' = x', is J⁺x' at δ = 0, and q'(δ) − q'(0) = −δ(I − J⁺J)∇k",
       ("pgv_qp", "k_dyn", "pgv", "grad_k_of", "k_of"), kind="property")
def _c25(ctx):
    def null(rob, q, t, d):  # with the oracles: the null-space term from the grader's own k of (2.14)
        return -d * null_projector(rob.J(q)) @ ctx.oracle.fd_gradient(lambda qq: ctx.oracle.k_dyn(rob, qq, t), q)

    cases = [(*c, null(*c[1:3], *c[4:]) if ctx.oracle else None) for c in _pgv_cases(ctx.rng())]

    def calls_of(lab, rob, q, xp, t, d, _):
        return [Call("ex02_pgv.pgv_qp", (rob, q, xp, t, delta), {}, f"{lab}, δ = {delta:.3g}") for delta in (0.0, d)] \
            + _fd_calls("ex02_pgv.k_dyn", rob, q, ((t,), {}), lab)

    def judge(tl, cs, outs, lab, rob, q, xp, t, d, null):
        v0, v1 = arrays(cs[:2], outs[:2], (rob.dof,))
        J = rob.J(q)
        sc = max(1.0, float(np.max(np.abs(xp))))
        for c, vi in zip(cs, (v0, v1)):
            tl.holds(c, float(np.max(np.abs(J @ vi - xp))) / sc, 1e-8, "J q' = x' (the task is met, (2.10))")
        tl.holds(cs[0], rel_err(v0, np.linalg.pinv(J) @ xp), 1e-7, "q' = J⁺x' at δ = 0 (2.11)")
        own = -d * null_projector(J) @ _fd_grad([to_float(c, o) for c, o in zip(cs[2:], outs[2:])], rob.dof)
        if not float(np.max(np.abs(own))) > 0:
            raise Fail(f"ex02_pgv.k_dyn: your k_dyn does not change with q here, so the null-space term of "
                       f"(2.12) cannot be checked (input: {lab})")
        tl.holds(cs[1], rel_err(v1 - v0, own), 1e-5,
                 "q'(δ) − q'(0) = −δ(I − J⁺J)∇k, ∇k by finite differences of your k_dyn (2.12)")
        if null is not None:
            tl.holds(cs[1], rel_err(v1 - v0, null), 1e-5, "q'(δ) − q'(0) = −δ(I − J⁺J)∇k with k = ‖M J⁺ t‖² of (2.14)")

    return per_case(ctx, cases, calls_of, judge)


# ============================================================ ex03_wpv (2.15)-(2.17)
def _tw_cases(rng):
    return [(name, rob.M(I.config(rob, rng)), rob.tau_max * rng.uniform(0.5, 1.5, rob.dof))
            for name in I.CH2_ROBOTS for rob in [I.robot(name)]]


numeric("3.1", "ex03_wpv", "torque_weight equals Q = (L⁻¹M)ᵀL⁻¹M (2.16)", "torque_weight",
        lambda ctx: [(lab, (M, tm)) for lab, M, tm in _tw_cases(ctx.rng())], TOL)


@check("3.2", "ex03_wpv", "torque_weight is symmetric positive definite, scales as M²/τ_max², and vᵀQv = "
       "‖L⁻¹M v‖² (normalized torques (2.21))", "torque_weight", kind="property")
def _c32(ctx):
    rng = ctx.rng()
    cases = [(*c, rng.normal(size=(c[1].shape[0], 4))) for c in _tw_cases(rng)]

    def judge(tl, cs, outs, _, M, tm, V):
        Q, Q2M, Q2t = arrays(cs, outs, M.shape)
        c = cs[0]
        tl.holds(c, resid(Q - Q.T, Q, 1e-300), 1e-10, "Q = Qᵀ")
        lam = np.linalg.eigvalsh(0.5 * (Q + Q.T))
        if not lam[0] > 1e-12 * max(1e-300, abs(lam[-1])):
            raise Fail(f"{c.path}: expected Q positive definite (M is), but its smallest eigenvalue is "
                       f"{lam[0]:.2e} (input: {c.label})", f"{c.path}: expected Q positive definite (input: {c.label})")
        tl.holds(cs[1], rel_err(Q2M, 4.0 * Q), 1e-10, "Q(2M, τ_max) = 4 Q(M, τ_max) (Q is quadratic in M)")
        tl.holds(cs[2], rel_err(Q2t, Q / 4.0), 1e-10, "Q(M, 2τ_max) = Q(M, τ_max) / 4 (torques normalized by τ_max)")
        lhs = np.einsum("ij,ik,kj->j", V, Q, V)
        rhs = np.sum((M @ V / tm[:, None]) ** 2, axis=0)
        tl.holds(c, rel_err(lhs, rhs), 1e-8, "vᵀ Q v = ‖L⁻¹ M v‖² with L = diag(τ_max)")

    return per_case(ctx, cases, lambda lab, M, tm, V: [
        Call("ex03_wpv.torque_weight", a, {}, lab + what)
        for a, what in (((M, tm), ""), ((2.0 * M, tm), ", 2 M"), ((M, 2.0 * tm), ", 2 τ_max"))], judge)


def _qg_cases(rng):
    return [(lab, A.T @ A) for lab, M, tm in _tw_cases(rng) for A in [M / tm[:, None]]]


@check("3.3", "ex03_wpv", "q_gamma equals exp(γ ln Q) (mode 'matrix') and Q.^γ (mode 'elementwise') (2.17)",
       "q_gamma", weight=2)
def _c33(ctx):
    rng = ctx.rng()
    cases = []
    for lab, Q in _qg_cases(rng):
        cases += [(f"Q of {lab}, γ = {g:.3g}, mode 'matrix'", (Q, g))
                  for g in (0.0, 0.5, 1.0, float(rng.uniform(0.2, 1.6)))]
        cases += [(f"Q of {lab}, γ = {g:.3g}, mode 'elementwise'", (Q, g), {"mode": "elementwise"})
                  for g in (1.0, 2.0, float(rng.uniform(0.2, 1.6)))]
    # Q.^γ of a negative entry is no real number: the reference refuses those, and they are left out
    return reference_check(ctx, "ex03_wpv.q_gamma", cases, TOL, refuse_ok=lambda kw: kw.get("mode") == "elementwise")


@check("3.4", "ex03_wpv", "q_gamma: Q_0 = I, Q_1 = Q, Q_a Q_b = Q_(a+b); elementwise is entry by entry",
       "q_gamma", kind="property")
def _c34(ctx):
    rng = ctx.rng()
    cases = [(lab, Q, float(rng.uniform(0.2, 0.9)), float(rng.uniform(0.2, 0.9))) for lab, Q in _qg_cases(rng)]
    # a matrix with positive entries: every reading of Q.^γ agrees there
    cases.append(("positive 3x3", I.positive_spd(rng, 3), float(rng.uniform(0.3, 1.7)), None))

    def calls_of(lab, Q, a, b):
        if b is None:
            return Call("ex03_wpv.q_gamma", (Q, a), {"mode": "elementwise"}, f"{lab}, γ = {a:.3g}, mode 'elementwise'")
        return [Call("ex03_wpv.q_gamma", (Q, g), {}, f"Q of {lab}, γ = {g:.3g}, mode 'matrix'") for g in (0.0, 1.0, a, b, a + b)]

    def judge(tl, cs, outs, _, Q, a, b):
        n = Q.shape[0]
        if b is None:
            tl.holds(cs, rel_err(to_array(cs, outs, Q.shape), Q ** a), 1e-10, "(Q.^γ)_ij = Q_ij^γ, entry by entry")
            return
        M0, M1, Ma, Mb, Mab = arrays(cs, outs, (n, n))
        tl.holds(cs[0], float(np.max(np.abs(M0 - np.eye(n)))), 1e-8, "Q_γ = I at γ = 0 (plain pseudoinverse)")
        tl.holds(cs[1], rel_err(M1, Q), 1e-8, "Q_γ = Q at γ = 1")
        tl.holds(cs[4], rel_err(Ma @ Mb, Mab), 1e-7, "Q_a Q_b = Q_(a+b) (powers of one matrix)")
        tl.holds(cs[2], float(np.max(np.abs(Ma - Ma.T))) / float(np.max(np.abs(Ma))), 1e-8,
                 "Q_γ symmetric (the principal logarithm of an SPD matrix is symmetric)")
        if ctx.oracle:
            tl.holds(cs[2], rel_err(Ma, ctx.oracle.spd_power(Q, a)), 1e-7,
                     "Q_γ = V diag(λ^γ) Vᵀ from the eigen-decomposition Q = V diag(λ) Vᵀ")

    return per_case(ctx, cases, calls_of, judge)


def _wpv_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        q, xp = I.config(rob, rng), rng.normal(size=rob.m)
        cases += [(f"{name}, γ = {g:.3g}", rob, q, xp, g, "matrix") for g in (0.0, float(rng.uniform(0.3, 1.3)))]
    rob = I.robot("planar3r")
    cases.append(("planar3r, γ = 1, mode 'elementwise'", rob, I.config(rob, rng), rng.normal(size=2), 1.0, "elementwise"))
    return cases


numeric("3.5", "ex03_wpv", "wpv equals q' = J#_Qγ x' (2.15)", "wpv",
        lambda ctx: [(lab, (rob.M(q), rob.J(q), rob.tau_max, xp, g), {"mode": md})
                     for lab, rob, q, xp, g, md in _wpv_cases(ctx.rng())], TOL, weight=2)


@check("3.6", "ex03_wpv", "wpv_qp meets J q' = x' and minimizes q'ᵀQ_γq' (Q_γ q' ⊥ null(J))",
       ("wpv_qp", "wpv", "torque_weight", "q_gamma"), kind="property")
def _c36(ctx):
    def judge(tl, cs, outs, _, rob, q, xp, g, md):
        c, J = cs[0], rob.J(q)
        v = to_array(c, outs[0], (rob.dof,))
        tl.holds(c, resid(J @ v - xp, xp), 1e-8, "J q' = x' (the task is met)")
        w = to_array(cs[2], outs[2], (rob.dof, rob.dof)) @ v
        tl.holds(c, resid(null_projector(J) @ w, w, 1e-300), 1e-6,
                 "(I − J⁺J) Q_γ q' = 0 with your Q_γ = q_gamma(torque_weight(M, τ_max), γ) (q' is the "
                 "Q_γ-weighted least-norm solution)")
        if ctx.oracle:
            w = ctx.oracle.spd_power(ctx.oracle.torque_weight(rob.M(q), rob.tau_max), g) @ v
            tl.holds(c, resid(null_projector(J) @ w, w, 1e-300), 1e-6, "(I − J⁺J) Q_γ q' = 0 with Q_γ of (2.16)-(2.17)")

    return per_case(ctx, [c for c in _wpv_cases(ctx.rng()) if c[5] == "matrix"], lambda lab, rob, q, xp, g, md: [
        Call("ex03_wpv.wpv_qp", (rob, q, xp, g), {"mode": md}, lab),
        Call("ex03_wpv.torque_weight", (rob.M(q), rob.tau_max), {}, lab),
        Call("ex03_wpv.q_gamma", (Use(1), g), {}, lab)], judge)


# ============================================================ ex04_acc (2.23)-(2.30)
def _k1_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        q, t = I.config(rob, rng), I.unit(rng, rob.m)
        g = float(rng.uniform(0.3, 0.9))
        cases += [(f"{name}, γ = 1", rob, q, t, 1.0), (f"{name}, γ = {g:.3g}", rob, q, t, g)]
    return cases


numeric("4.1", "ex04_acc", "k1_of equals tᵀ J#_Qγᵀ Q J#_Qγ t (2.23)", "k1_of",
        lambda ctx: [(lab, (rob.M(q), rob.J(q), rob.tau_max, t, g)) for lab, rob, q, t, g in _k1_cases(ctx.rng())],
        TOL)


@check("4.2", "ex04_acc", "weighted_pinv_and_grad_k1 equals J#_Qγ and the reference gradient of (2.23) (at γ = 0 "
       "to rounding: the exact gradient)", ("weighted_pinv_and_grad_k1", "dq_gamma"), weight=2)
def _c42(ctx):
    path, names = "ex04_acc.weighted_pinv_and_grad_k1", ("J#_Qγ", "∇k1")
    cases = _k1_cases(ctx.rng())
    # at γ = 0 (Q_γ = I) an exact gradient has the rounding of the plain pseudoinverse only (Q_γ's
    # eigen-decomposition for other γ leaves more): it is held to the reference's there
    return _gradient_plan(ctx, path, [(lab, (*_terms(rob, q), rob.tau_max, t, g)) for lab, rob, q, t, g in cases],
                          lambda rob, q, t: (*_terms(rob, q), rob.tau_max, t, 0.0), names)


@check("4.3", "ex04_acc", "grad_k1 matches finite differences of your k1 and is the exact gradient (at γ = 0)",
       ("grad_k1", "k1", "weighted_pinv_and_grad_k1", "dq_gamma", "k1_of"), kind="property")
def _c43(ctx):
    g = float(ctx.rng("gamma").uniform(0.5, 1.0))
    return _grad_fd_plan(ctx, "ex04_acc.grad_k1", "ex04_acc.k1", lambda t: ((t, g), {}),
                         oracle_k=ctx.oracle.k1 if ctx.oracle else None, exact_of=lambda t: ((t, 0.0), {}))


def _d1_cases(rng):
    cases = []
    for n in (3, 5, 6):
        a, b = rng.normal(size=n), rng.normal(size=n)
        ratio = np.linalg.norm(a) / np.linalg.norm(b)
        d2 = float(rng.uniform(0.1, 0.9))
        cases += [(f"n = {n}, ratio branch", a, b, d2, 10.0 * ratio),  # δ2·ratio < δ1,max
                  (f"n = {n}, capped at δ1,max", a, b, d2, 0.05 * ratio)]  # δ1,max binds
    return cases


numeric("4.4", "ex04_acc", "delta1_bound equals min{δ2‖J#(x''−J'q')‖/‖(I−J#J)∇k1‖, δ1,max} (2.25)",
        "delta1_bound", lambda ctx: [(lab, (a, b, d2, dm)) for lab, a, b, d2, dm in _d1_cases(ctx.rng())], TOL)


@check("4.5", "ex04_acc", "delta1_bound stays in [0, δ1,max]; below it δ1 ‖null grad‖ = δ2 ‖task term‖",
       "delta1_bound", kind="property")
def _c45(ctx):
    rng = ctx.rng()
    n = int(rng.integers(3, 7))
    a, b = rng.normal(size=n), rng.normal(size=n)
    ratio = float(np.linalg.norm(a) / np.linalg.norm(b))
    d2, dmax = float(rng.uniform(0.2, 0.8)), 100.0 * ratio
    calls = [Call("ex04_acc.delta1_bound", args, {}, lab) for args, lab in (
        ((a, b, d2, dmax), "ratio branch"), ((3.0 * a, b, d2, dmax), "task term × 3"),
        ((a, 2.0 * b, d2, dmax), "null gradient × 2"), ((a, b, d2, 0.01 * ratio), "tight δ1,max"),
        ((a, b, 0.0, dmax), "δ2 = 0"), ((a, b, 0.5 * d2, dmax), "δ2 / 2"))]

    def judge(tl, outs):
        v = [to_float(c, o) for c, o in zip(calls, outs)]
        for c, x in zip(calls, v):
            if x < 0 or x > dmax * (1 + 1e-12):
                raise Fail(f"{c.path}: expected a gain in [0, δ1,max], got {x:.3g} (input: {c.label})")
        if not v[0] > 0:
            raise Fail(f"{calls[0].path}: expected a positive bound when δ2 > 0 and both vectors are nonzero, got "
                       f"{v[0]:.3g} (input: {calls[0].label})")
        # what (2.25) bounds: the null-space acceleration at most δ2 times the task one (a bound that is
        # only linear in each norm would let √δ2 or 2 δ2 through)
        for i in (0, 1, 2, 5):  # the calls below the cap: (task term, null gradient, δ2, δ1,max)
            ta, nb, dd, _ = calls[i].args
            want = dd * np.linalg.norm(ta)
            tl.holds(calls[i], abs(v[i] * np.linalg.norm(nb) - want) / want, 1e-9,
                     "δ1 ‖null_grad‖ = δ2 ‖task_term‖ below δ1,max (2.25)")
        tl.holds(calls[3], abs(v[3] - 0.01 * ratio) / (0.01 * ratio), 1e-9, "the bound equals δ1,max when that is smaller")
        tl.holds(calls[4], abs(v[4]), 1e-12, "δ1 = 0 when δ2 = 0")

    return judged(ctx, calls, judge)


def _acc_cases(rng):
    """States off the path (e ≠ 0, e' ≠ 0), so the PD term of (2.28) matters."""
    cases = []
    for name, gamma, d2, d1m, dgain in (("planar3r", 0.8, 0.1, 100.0, 0.5), ("ur10", 1.0, 0.1, 1000.0, 1.0),
                                         ("lwr4", 0.5, 0.4, 100.0, 5.0)):
        rob = I.robot(name)
        n, m = rob.dof, rob.m
        q, qp = I.config(rob, rng), rng.normal(scale=0.5, size=n)
        x = rob.fk(q) + rng.normal(scale=0.01, size=m)
        xp = rob.J(q) @ qp + rng.normal(scale=0.05, size=m)
        xpp = rng.normal(size=m)
        t = xp / np.linalg.norm(xp)
        D = dgain * rng.uniform(0.7, 1.3) * np.eye(n)
        Kp, Kd = I.diag(rng, m, 5.0, 20.0), I.diag(rng, m, 1.0, 5.0)
        cases.append((name, (rob, q, qp, x, xp, xpp, t, gamma, d2, d1m, D, Kp, Kd)))
    return cases


numeric("4.6", "ex04_acc", "acc equals q'' of (2.28) with q0'' of (2.24) and δ1 at its bound (2.25)",
        ("acc", "weighted_pinv_and_grad_k1", "dq_gamma", "delta1_bound"),
        lambda ctx: [(lab, (*_terms(rob, q), rob.tau_max, rob.fk(q), rob.h(q, qp), qp, x, xp, xpp, t, *rest))
                     for lab, (rob, q, qp, x, xp, xpp, t, *rest) in _acc_cases(ctx.rng())], TOL_GRAD, weight=3)


@check("4.7", "ex04_acc", "acc_qpp obeys the error dynamics e'' + Kd e' + Kp e = 0 (2.27) and equals the reference "
       "q'' (with its null-space term)", ("acc_qpp", "acc", "weighted_pinv_and_grad_k1", "dq_gamma", "delta1_bound"),
       weight=2, kind="property")
def _c47(ctx):
    # the task rows say nothing of (I − J#J) q0'': a q'' without it obeys (2.27) as well
    cases = [(lab, args, ctx.reference("ex04_acc.acc_qpp", *args)) for lab, args in _acc_cases(ctx.rng())]

    def judge(tl, c, o, _, args, r):
        rob, q, qp, x, xp, xpp, t, g, d2, d1m, D, Kp, Kd = args
        qpp = to_array(c, o, (rob.dof,))
        tl.close(c, qpp, r, TOL_GRAD, hint="the null-space term (I − J#J)(−δ1∇k1 − D q') of (2.28) included")
        J, Jp = rob.J(q), rob.Jp(q, qp)
        e, ep = x - rob.fk(q), xp - J @ qp
        res = xpp - Jp @ qp - J @ qpp + Kd @ ep + Kp @ e
        tl.holds(c, resid(res, xpp), 1e-8, "e'' + Kd e' + Kp e = 0 with e'' = x'' − J'q' − J q'' (2.26)-(2.27)")

    return per_case(ctx, cases, lambda lab, args, r: Call("ex04_acc.acc_qpp", args, {}, lab), judge)


def _init_cases(rng):
    """Two cheap runs of (2.29) on the planar arm that settle within a few hundred steps: small
    offsets from the thesis' start (π/4, π/4, π/4) with the tangent of (2.33) and from a second
    one (from farther starts the flow creeps on for seconds), x0 a few mm off f(q_start) so the
    flow must move the arm (else q0 = q_start would be a right answer)."""
    rob = I.robot("planar3r")
    cases = []
    for j, (q_base, t_base, gamma) in enumerate(((np.full(3, np.pi / 4), np.array([0.6, -0.8]), 1.0),
                                                 (np.array([0.5, 1.0, 0.8]), np.array([1.0, 0.0]), 0.8))):
        q_start = q_base + rng.uniform(-0.05, 0.05, 3)
        a = rng.uniform(-0.1, 0.1)
        t0 = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ t_base
        x0 = rob.fk(q_start) + 0.005 * I.unit(rng, 2)
        kw = dict(dt=5e-3, eps=1e-4, t_max=30.0)  # a few of the perturbed starts creep on for more than 5 s
        cases.append((f"planar3r, start {j + 1}", rob, (rob, q_start, x0, t0, gamma, 200.0,
                                                       30.0 * np.eye(3), 100.0 * np.eye(2), 20.0 * np.eye(2)), kw))
    return cases


numeric("4.8", "ex04_acc", "initial_configuration equals the reference q0 of (2.29)",
        ("initial_configuration", "weighted_pinv_and_grad_k1", "dq_gamma"),
        lambda ctx: [(lab, args, kw) for lab, _, args, kw in _init_cases(ctx.rng())], 1e-4, weight=2,
        hint="integrate (2.29) by semi-implicit Euler (q̇ += dt q̈, then q += dt q̇) and stop as the docstring says")


@check("4.9", "ex04_acc", "initial_configuration ends at rest on x0: f(q0) = x0 (x0 off f(q_start)), "
       "(I − J#J)∇k1(q0) ≈ 0", ("initial_configuration", "weighted_pinv_and_grad_k1", "dq_gamma"), kind="property")
def _c49(ctx):
    def judge(tl, c, o, _, rob, args, kw):
        q0 = to_array(c, o, (rob.dof,))
        q_start, x0, t0, g = args[1], args[2], args[3], args[4]
        tl.holds(c, float(np.linalg.norm(rob.fk(q0) - x0)), 1e-4, "f(q0) = x0 (the arm stays on the path's start)")
        if not float(np.linalg.norm(q0 - q_start)) > 1e-4:
            raise Fail(f"{c.path}: expected (2.29) to move the arm from its start (x0 is off f(q_start)), but q0 "
                       f"is the start configuration (input: {c.label})")
        if ctx.oracle:
            # at rest (q̇ = q̈ = 0) (2.29) leaves Kp e0 = 0 and (I − J#J)∇k1 = 0: a stationary point of k1
            # on the self-motion manifold; the stop at ‖q̇‖ < eps leaves a small remainder
            O = ctx.oracle

            def unsettled(q):
                J = rob.J(q)
                Qg = O.spd_power(O.torque_weight(rob.M(q), rob.tau_max), g)
                grad = O.fd_gradient(lambda qq: O.k1(rob, qq, t0, g), q)
                null = (np.eye(rob.dof) - O.pinv_w(J, Qg) @ J) @ grad
                return float(np.linalg.norm(null)) / max(1e-300, float(np.linalg.norm(grad)))

            # the stop at ‖q̇‖ < eps may come at a turning point of the self-motion (its docstring):
            # an answer as settled as the reference's own q0 on this input is settled enough
            tol = 0.02 if ctx.stored else max(0.02, 1.5 * unsettled(
                ctx.ref.ex04_acc.initial_configuration(*c.args, **c.kwargs)))
            tl.holds(c, unsettled(q0), tol,
                     "(I − J#_Qγ J)∇k1 ≈ 0 at q0 (the null-space flow of (2.29) has settled)",
                     hint="integrate until ‖q̇‖ < eps after the start from rest (not at t = 0)")

    return per_case(ctx, _init_cases(ctx.rng()),
                    lambda lab, rob, args, kw: Call("ex04_acc.initial_configuration", args, kw, lab), judge)


def _ipv_cases(rng):
    cases = []
    for name, g, d in (("planar3r", 0.8, 0.2), ("ur10", 1.0, 0.3), ("lwr4", 0.5, 0.5)):
        rob = I.robot(name)
        q0, xp0 = I.config(rob, rng), rng.normal(size=rob.m)
        cases.append((name, rob, (rob, q0, xp0, xp0 / np.linalg.norm(xp0), g, d * rng.uniform(0.7, 1.3))))
    return cases


numeric("4.10", "ex04_acc", "initial_pseudo_velocity equals q'(0) of (2.30)",
        ("initial_pseudo_velocity", "weighted_pinv_and_grad_k1", "dq_gamma"),
        lambda ctx: [(lab, args) for lab, _, args in _ipv_cases(ctx.rng())], TOL_GRAD)


@check("4.11", "ex04_acc", "initial_pseudo_velocity meets J q'0 = x'0, and its δ term is the null-space motion "
       "−δ(I − J#J)∇k1, linear in δ", ("initial_pseudo_velocity", "weighted_pinv_and_grad_k1", "dq_gamma"),
       kind="property")
def _c411(ctx):
    # J q'0 = x'0 and linearity hold for any null-space direction: its direction is ∇k1's, as the reference's
    cases = [(lab, rob, args, ctx.compute(lambda ref, a=args: ref.ex04_acc.initial_pseudo_velocity(*a)
                                          - ref.ex04_acc.initial_pseudo_velocity(*a[:5], 0.0)))
             for lab, rob, args in _ipv_cases(ctx.rng())]

    def judge(tl, cs, outs, _, rob, args, term):
        v0, v1, v2 = arrays(cs, outs, (rob.dof,))
        J, xp0 = rob.J(args[1]), args[2]
        for c, v in zip(cs, (v0, v1, v2)):
            tl.holds(c, resid(J @ v - xp0, xp0), 1e-8,
                     "J(q0) q'0 = x'(0) (the null-space term must not change the task velocity)")
        dv = v1 - v0
        if not float(np.max(np.abs(dv))) > 1e-12 * max(1.0, float(np.max(np.abs(v0)))):
            raise Fail(f"{cs[1].path}: expected δ ≠ 0 to add the null-space term −δ(I − J#J)∇k1 of (2.30), but "
                       f"q'0 does not change with δ (input: {cs[1].label})")
        tl.holds(cs[2], rel_err(v2 - v0, 2.0 * dv), 1e-8, "q'0(2δ) − q'0(0) = 2 (q'0(δ) − q'0(0)) (linear in δ)")
        tl.close(cs[1], dv, term, TOL_GRAD, what="q'0(δ) − q'0(0)",
                 hint="the null-space term is −δ(I − J#_Qγ J)∇k1(q0) of (2.30), along ∇k1")

    return per_case(ctx, cases, lambda lab, rob, args, term: [
        Call("ex04_acc.initial_pseudo_velocity", args[:5] + (s * args[5],), {}, f"{lab}, δ = {s * args[5]:.3g}")
        for s in (0.0, 1.0, 2.0)], judge)


@check("4.12", "ex04_acc", "dq_gamma equals the derivative of Q_γ (2.17): Daleckii–Krein (mode 'matrix'), "
       "γ|Q|^(γ−1) ∘ E (mode 'elementwise')", "dq_gamma")
def _c412(ctx):
    rng = ctx.rng()
    cases = []
    for lab, Q in _qg_cases(rng):
        E = rng.normal(size=Q.shape) * float(np.abs(Q).max())
        cases += [(f"Q of {lab}, γ = {g:.3g}, mode 'matrix'", (Q, E, g), {})
                  for g in (0.5, float(rng.uniform(0.2, 1.6)))]
        cases.append((f"Q of {lab}, γ = 1.3, mode 'elementwise'", (Q, E, 1.3), {"mode": "elementwise"}))
    return reference_check(ctx, "ex04_acc.dq_gamma", cases, TOL)
