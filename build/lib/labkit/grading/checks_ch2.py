"""Graded checks of Chapter 2 (ex01..ex04): pseudoinverses, PGV, WPV, ACC.

Each step has numeric checks (the answer equals the reference within a tolerance) and property
checks (an identity of the thesis the answer must obey whatever the reference says: J J# = I,
J P = 0, J q' = x', the ACC error dynamics (2.27), a gradient equal to finite differences of
the student's own objective).
"""
from __future__ import annotations

import numpy as np

from labkit.errors import LabkitError
from labkit.grading import inputs as I
from labkit.grading.core import (Call, Fail, Plan, Tally, check, error_plan, reference_check, reference_plan, rel_err, to_array,
                   to_float)

TOL = 1e-6  # closed forms: only round-off separates two correct implementations
TOL_GRAD = 1e-5  # exact gradients vs each other
TOL_FD = 2e-5  # exact gradient vs central finite differences (step 1e-6)
FD_STEP = 1e-6


def _fd_calls(path, rob, q, extra, label):
    """Calls of a scalar function at q ± h e_i (the student's own function)."""
    calls = []
    for i in range(rob.dof):
        for sgn in (1.0, -1.0):
            qq = q.copy()
            qq[i] += sgn * FD_STEP
            calls.append(Call(path, (rob, qq) + extra[0], dict(extra[1]), f"{label}, q {'+' if sgn > 0 else '-'} h e{i + 1}"))
    return calls


def _fd_grad(values, n):
    v = np.asarray(values).reshape(n, 2)
    return (v[:, 0] - v[:, 1]) / (2 * FD_STEP)


def _ref_or_none(fn, *args, **kwargs):
    """The reference value, or None where the reference refuses the input (LabkitError): such an
    input is left out of the check rather than graded against nothing."""
    try:
        r = np.asarray(fn(*args, **kwargs), float)
    except LabkitError:
        return None
    return r if np.all(np.isfinite(r)) else None


# ============================================================ ex01_pinv (1.12), (1.13)
def _pinv_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        J = rob.J(I.config(rob, rng))
        cases.append((f"J of {name}, W = None", J, None))
        cases.append((f"J of {name}, W = M(q)", J, rob.M(I.config(rob, rng))))
    cases.append(("random 2x5 J, W SPD", I.full_row_rank(rng, 2, 5), I.spd(rng, 5)))
    return cases


def _pinv_call(path, label, J, W):
    return Call(path, (J,), {} if W is None else {"W": W}, label)


@check("1.1", "ex01_pinv", "weighted_pinv equals J#_W = W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ (1.12)", "weighted_pinv", weight=2)
def _c11(ref):
    cases = _pinv_cases(I.rng_for("1.1"))
    calls = [_pinv_call("ex01_pinv.weighted_pinv", *c) for c in cases]
    refs = [ref.ex01_pinv.weighted_pinv(J, W) for _, J, W in cases]
    return reference_plan(calls, refs, TOL)


@check("1.2", "ex01_pinv", "weighted_pinv is a right inverse, J J#_W = I, and W J#_W J is symmetric",
       "weighted_pinv", kind="property")
def _c12(ref):
    cases = _pinv_cases(I.rng_for("1.2"))
    calls = [_pinv_call("ex01_pinv.weighted_pinv", *c) for c in cases]

    def judge(outs):
        t = Tally()
        for c, o, (_, J, W) in zip(calls, outs, cases):
            P = to_array(c, o, (J.shape[1], J.shape[0]))
            t.holds(c, float(np.max(np.abs(J @ P - np.eye(J.shape[0])))), 1e-8, "J @ J#_W = I (a right inverse)")
            Wm = np.eye(J.shape[1]) if W is None else W
            S = Wm @ P @ J
            t.holds(c, float(np.max(np.abs(S - S.T))) / max(1.0, float(np.max(np.abs(S)))), 1e-8,
                    "W J#_W J symmetric (J#_W is the W-weighted minimum-norm inverse)")
        return t.note()

    return Plan(calls, judge)


@check("1.3", "ex01_pinv", "null_space_projector equals I − J#_W J (1.13)", "null_space_projector")
def _c13(ref):
    cases = _pinv_cases(I.rng_for("1.3"))
    calls = [_pinv_call("ex01_pinv.null_space_projector", *c) for c in cases]
    refs = [ref.ex01_pinv.null_space_projector(J, W) for _, J, W in cases]
    return reference_plan(calls, refs, TOL)


@check("1.4", "ex01_pinv", "null_space_projector: J P = 0, P P = P, rank n − m", "null_space_projector",
       kind="property")
def _c14(ref):
    cases = _pinv_cases(I.rng_for("1.4"))
    calls = [_pinv_call("ex01_pinv.null_space_projector", *c) for c in cases]

    def judge(outs):
        t = Tally()
        for c, o, (_, J, W) in zip(calls, outs, cases):
            m, n = J.shape
            P = to_array(c, o, (n, n))
            t.holds(c, float(np.max(np.abs(J @ P))) / max(1.0, float(np.max(np.abs(J)))), 1e-8,
                    "J @ P = 0 (P maps into the null space of J)")
            t.holds(c, float(np.max(np.abs(P @ P - P))), 1e-8, "P @ P = P (a projector)")
            tr = float(np.trace(P))
            t.holds(c, abs(tr - (n - m)), 1e-6, f"trace(P) = n − m = {n - m} (projects onto the whole null space)")
        return t.note()

    return Plan(calls, judge)


def _singular_pinv_cases(rng):
    """Jacobians that lost row rank: stretched arms (rows parallel up to rounding, or a zero row)
    and a random J whose last row is the sum of the others."""
    p3, lwr = I.robot("planar3r"), I.robot("lwr4")
    q_str = np.array([0.7, 0.0, 0.0])  # planar arm stretched along 0.7 rad: rank m − 1 = 1
    why = "J has lost row rank, J W⁻¹Jᵀ is singular"
    J3 = I.full_row_rank(rng, 2, 6)
    J3 = np.vstack([J3, J3[0] + J3[1]])
    return [
        ("stretched planar3r, q = (0.7, 0, 0), W = None", (p3.J(q_str),), {}, why),
        ("stretched planar3r, q = (0.7, 0, 0), W = M(q)", (p3.J(q_str),), {"W": p3.M(q_str)}, why),
        ("stretched planar3r, q = 0 (a zero row)", (p3.J(np.zeros(3)),), {}, why),
        ("lwr4 stretched upright, q = 0 (rank 1)", (lwr.J(np.zeros(lwr.dof)),), {}, why),
        ("random 3x6 J, row 3 = row 1 + row 2, W SPD", (J3,), {"W": I.spd(rng, 6)}, why),
    ]


@check("1.5", "ex01_pinv", "weighted_pinv raises SingularityError when J lost row rank (no huge numbers)",
       "weighted_pinv", kind="property")
def _c15(ref):
    return error_plan("ex01_pinv.weighted_pinv", _singular_pinv_cases(I.rng_for("1.5")), "SingularityError",
                      ref.ex01_pinv.weighted_pinv)


@check("1.6", "ex01_pinv", "weighted_pinv raises InputError on a W of the wrong shape or a singular W",
       "weighted_pinv", kind="property")
def _c16(ref):
    rng = I.rng_for("1.6")
    rob = I.robot("ur10")
    J = rob.J(I.config(rob, rng))
    n = J.shape[1]
    W0 = I.spd(rng, n)
    W0[1, :] = W0[:, 1] = 0.0  # a zero row and column: singular
    cases = [
        (f"ur10 J (3x{n}), W of shape ({n - 1}, {n - 1})", (J,), {"W": I.spd(rng, n - 1)},
         f"W must be {n} x {n}, the number of joints"),
        (f"ur10 J (3x{n}), W of shape ({n}, {n + 1})", (J,), {"W": rng.normal(size=(n, n + 1))},
         "W must be square"),
        (f"ur10 J (3x{n}), singular W (a zero row and column)", (J,), {"W": W0},
         "W must be positive definite; a singular W is bad input, not a singular robot"),
    ]
    return error_plan("ex01_pinv.weighted_pinv", cases, "InputError", ref.ex01_pinv.weighted_pinv)


# ============================================================ ex02_pgv (2.12)-(2.14)
def _k_cases(rng, per_robot=2):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        for j in range(per_robot):
            cases.append((f"{name}, state {j + 1}", rob, I.config(rob, rng), I.unit(rng, rob.m)))
    return cases


@check("2.1", "ex02_pgv", "k_dyn equals tᵀ(M J#)ᵀ(M J#)t (2.14)", "k_dyn")
def _c21(ref):
    cases = _k_cases(I.rng_for("2.1"))
    return reference_check("ex02_pgv.k_dyn", [(lab, (rob, q, t), {}) for lab, rob, q, t in cases],
                           ref.ex02_pgv.k_dyn, TOL, scalar=True)


@check("2.2", "ex02_pgv", "grad_k_dyn equals the reference gradient of (2.14)", "grad_k_dyn", weight=2)
def _c22(ref):
    cases = _k_cases(I.rng_for("2.2"))
    return reference_check("ex02_pgv.grad_k_dyn", [(lab, (rob, q, t), {}) for lab, rob, q, t in cases],
                           ref.ex02_pgv.grad_k_dyn, TOL_GRAD)


def _grad_fd_plan(number, grad_path, k_path, extra_of):
    cases = _k_cases(I.rng_for(number), per_robot=1)
    calls, spans = [], []
    for lab, rob, q, t in cases:
        extra = extra_of(t)
        g = Call(grad_path, (rob, q) + extra[0], dict(extra[1]), lab)
        fd = _fd_calls(k_path, rob, q, extra, lab)
        spans.append((g, len(calls) + 1, len(fd), rob.dof))
        calls.append(g)
        calls.extend(fd)

    def judge(outs):
        tl = Tally()
        for g, start, cnt, n in spans:
            grad = to_array(g, outs[start - 1], (n,))
            vals = [to_float(calls[start + i], outs[start + i]) for i in range(cnt)]
            fd = _fd_grad(vals, n)
            tl.holds(g, rel_err(grad, fd), TOL_FD,
                     f"the gradient to equal central finite differences of your {k_path.split('.')[1]}",
                     hint="differentiate M(q) and J(q) (robot.dM_dq, robot.dJ_dq), not only one of them")
        return tl.note()

    return Plan(calls, judge)


@check("2.3", "ex02_pgv", "grad_k_dyn matches finite differences of your k_dyn",
       ("grad_k_dyn", "k_dyn"), kind="property")
def _c23(ref):
    return _grad_fd_plan("2.3", "ex02_pgv.grad_k_dyn", "ex02_pgv.k_dyn", lambda t: ((t,), {}))


def _pgv_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        q = I.config(rob, rng)
        cases.append((name, rob, q, rng.normal(size=rob.m), I.unit(rng, rob.m), float(rng.uniform(0.05, 0.5))))
    return cases


@check("2.4", "ex02_pgv", "pgv_qp equals q' = J#x' − δ(I − J#J)∇k (2.12)", "pgv_qp", weight=2)
def _c24(ref):
    cases = _pgv_cases(I.rng_for("2.4"))
    calls, refs = [], []
    for lab, rob, q, xp, t, d in cases:
        for delta in (0.0, d):
            calls.append(Call("ex02_pgv.pgv_qp", (rob, q, xp, t, delta), {}, f"{lab}, δ = {delta:.3g}"))
            refs.append(ref.ex02_pgv.pgv_qp(rob, q, xp, t, delta))
    return reference_plan(calls, refs, TOL_GRAD)


@check("2.5", "ex02_pgv", "pgv_qp meets J q' = x', is J⁺x' at δ = 0, and q'(δ) − q'(0) = −δ(I − J⁺J)∇k",
       "pgv_qp", kind="property")
def _c25(ref):
    cases = _pgv_cases(I.rng_for("2.5"))
    calls = []
    for lab, rob, q, xp, t, d in cases:
        for delta in (0.0, d):
            calls.append(Call("ex02_pgv.pgv_qp", (rob, q, xp, t, delta), {}, f"{lab}, δ = {delta:.3g}"))
    # the null-space term from this module's own k of (2.14) and central differences
    nulls = [-d * I.null_basis_projector(rob.J(q)) @ _fd(lambda qq: _k_dyn_indep(rob, qq, t), q)
             for _, rob, q, _, t, d in cases]

    def judge(outs):
        tl = Tally()
        for i, (lab, rob, q, xp, t, d) in enumerate(cases):
            cs, os_ = calls[2 * i:2 * i + 2], outs[2 * i:2 * i + 2]
            v0, v1 = [to_array(c, o, (rob.dof,)) for c, o in zip(cs, os_)]
            J = rob.J(q)
            s = max(1.0, float(np.max(np.abs(xp))))
            for c, vi in zip(cs, (v0, v1)):
                tl.holds(c, float(np.max(np.abs(J @ vi - xp))) / s, 1e-8, "J q' = x' (the task is met, (2.10))")
            tl.holds(cs[0], rel_err(v0, np.linalg.pinv(J) @ xp), 1e-7, "q' = J⁺x' at δ = 0 (2.11)")
            tl.holds(cs[1], rel_err(v1 - v0, nulls[i]), 1e-5,
                     "q'(δ) − q'(0) = −δ(I − J⁺J)∇k, ∇k by finite differences of k = ‖M J⁺ t‖² (2.12)-(2.14)")
        return tl.note()

    return Plan(calls, judge)


def _k_dyn_indep(rob, q, t):
    """k of (2.14) computed here: ‖M J⁺ t‖² with J⁺ from the SVD."""
    v = rob.M(q) @ (np.linalg.pinv(rob.J(q)) @ t)
    return float(v @ v)


def _fd(f, q, h=1e-6):
    """Central finite-difference gradient of a scalar function."""
    g = np.empty(q.size)
    for i in range(q.size):
        e = np.zeros(q.size)
        e[i] = h
        g[i] = (f(q + e) - f(q - e)) / (2 * h)
    return g


# ============================================================ ex03_wpv (2.15)-(2.17)
def _tw_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        cases.append((name, rob.M(I.config(rob, rng)), rob.tau_max.copy()))
    return cases


@check("3.1", "ex03_wpv", "torque_weight equals Q = (L⁻¹M)ᵀL⁻¹M (2.16)", "torque_weight")
def _c31(ref):
    cases = _tw_cases(I.rng_for("3.1"))
    return reference_check("ex03_wpv.torque_weight", [(lab, (M, tm), {}) for lab, M, tm in cases],
                           ref.ex03_wpv.torque_weight, TOL)


@check("3.2", "ex03_wpv", "torque_weight is symmetric and vᵀQv = ‖L⁻¹M v‖² (normalized torques (2.21))",
       "torque_weight", kind="property")
def _c32(ref):
    rng = I.rng_for("3.2")
    cases = _tw_cases(rng)
    calls = [Call("ex03_wpv.torque_weight", (M, tm), {}, lab) for lab, M, tm in cases]
    vs = [rng.normal(size=(M.shape[0], 4)) for _, M, _ in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, M, tm), V in zip(calls, outs, cases, vs):
            Q = to_array(c, o, M.shape)
            tl.holds(c, float(np.max(np.abs(Q - Q.T))) / max(1e-300, float(np.max(np.abs(Q)))), 1e-10, "Q = Qᵀ")
            lhs = np.einsum("ij,ik,kj->j", V, Q, V)
            rhs = np.sum((M @ V / tm[:, None]) ** 2, axis=0)
            tl.holds(c, rel_err(lhs, rhs), 1e-8, "vᵀ Q v = ‖L⁻¹ M v‖² with L = diag(τ_max)")
        return tl.note()

    return Plan(calls, judge)


def _qg_cases(rng):
    cases = []
    for lab, M, tm in _tw_cases(rng):
        A = M / tm[:, None]
        cases.append((lab, A.T @ A))
    return cases


@check("3.3", "ex03_wpv", "q_gamma equals exp(γ ln Q) (mode 'matrix') and Q.^γ (mode 'elementwise') (2.17)",
       "q_gamma", weight=2)
def _c33(ref):
    rng = I.rng_for("3.3")
    calls, refs = [], []
    for lab, Q in _qg_cases(rng):
        for g in (0.0, 0.5, 1.0, float(rng.uniform(0.2, 1.6))):
            calls.append(Call("ex03_wpv.q_gamma", (Q, g), {}, f"Q of {lab}, γ = {g:.3g}, mode 'matrix'"))
            refs.append(ref.ex03_wpv.q_gamma(Q, g))
        for g in (1.0, 2.0, float(rng.uniform(0.2, 1.6))):
            r = _ref_or_none(ref.ex03_wpv.q_gamma, Q, g, mode="elementwise")
            if r is not None:
                calls.append(Call("ex03_wpv.q_gamma", (Q, g), {"mode": "elementwise"},
                                  f"Q of {lab}, γ = {g:.3g}, mode 'elementwise'"))
                refs.append(r)
    return reference_plan(calls, refs, TOL)


@check("3.4", "ex03_wpv", "q_gamma: Q_0 = I, Q_1 = Q, Q_a Q_b = Q_(a+b); elementwise is entry by entry",
       "q_gamma", kind="property")
def _c34(ref):
    rng = I.rng_for("3.4")
    calls, plan = [], []
    for lab, Q in _qg_cases(rng):
        a, b = float(rng.uniform(0.2, 0.9)), float(rng.uniform(0.2, 0.9))
        idx = len(calls)
        for g in (0.0, 1.0, a, b, a + b):
            calls.append(Call("ex03_wpv.q_gamma", (Q, g), {}, f"Q of {lab}, γ = {g:.3g}, mode 'matrix'"))
        plan.append(("matrix", idx, Q, a, b))
    # a matrix with positive entries: every reading of Q.^γ agrees there
    P = np.array([[2.0, 0.5, 0.25], [0.5, 1.5, 0.4], [0.25, 0.4, 1.0]])
    g = float(rng.uniform(0.3, 1.7))
    plan.append(("elementwise", len(calls), P, g, None))
    calls.append(Call("ex03_wpv.q_gamma", (P, g), {"mode": "elementwise"}, f"positive 3x3, γ = {g:.3g}, mode 'elementwise'"))

    def judge(outs):
        tl = Tally()
        for kind, idx, Q, a, b in plan:
            n = Q.shape[0]
            if kind == "elementwise":
                c = calls[idx]
                E = to_array(c, outs[idx], Q.shape)
                tl.holds(c, rel_err(E, Q ** a), 1e-10, "(Q.^γ)_ij = Q_ij^γ, entry by entry")
                continue
            cs = calls[idx:idx + 5]
            M0, M1, Ma, Mb, Mab = [to_array(c, o, (n, n)) for c, o in zip(cs, outs[idx:idx + 5])]
            tl.holds(cs[0], float(np.max(np.abs(M0 - np.eye(n)))), 1e-8, "Q_γ = I at γ = 0 (plain pseudoinverse)")
            tl.holds(cs[1], rel_err(M1, Q), 1e-8, "Q_γ = Q at γ = 1")
            tl.holds(cs[4], rel_err(Ma @ Mb, Mab), 1e-7, "Q_a Q_b = Q_(a+b) (powers of one matrix)")
            tl.holds(cs[2], float(np.max(np.abs(Ma - Ma.T))) / float(np.max(np.abs(Ma))), 1e-8,
                     "Q_γ symmetric (the principal logarithm of an SPD matrix is symmetric)")
        return tl.note()

    return Plan(calls, judge)


def _wpv_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        q = I.config(rob, rng)
        xp = rng.normal(size=rob.m)
        for g in (0.0, float(rng.uniform(0.3, 1.3))):
            cases.append((f"{name}, γ = {g:.3g}", rob, q, xp, g, "matrix"))
    rob = I.robot("planar3r")
    cases.append(("planar3r, γ = 1, mode 'elementwise'", rob, I.config(rob, rng), rng.normal(size=2), 1.0, "elementwise"))
    return cases


@check("3.5", "ex03_wpv", "wpv_qp equals q' = J#_Qγ x' (2.15)", "wpv_qp", weight=2)
def _c35(ref):
    cases = _wpv_cases(I.rng_for("3.5"))
    return reference_check("ex03_wpv.wpv_qp",
                           [(lab, (rob, q, xp, g), {"mode": md}) for lab, rob, q, xp, g, md in cases],
                           ref.ex03_wpv.wpv_qp, TOL)


@check("3.6", "ex03_wpv", "wpv_qp meets J q' = x' and minimizes q'ᵀQ_γq' (Q_γ q' ⊥ null(J))", "wpv_qp",
       kind="property")
def _c36(ref):
    cases = [c for c in _wpv_cases(I.rng_for("3.6")) if c[5] == "matrix"]
    calls = [Call("ex03_wpv.wpv_qp", (rob, q, xp, g), {"mode": md}, lab) for lab, rob, q, xp, g, md in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, rob, q, xp, g, _) in zip(calls, outs, cases):
            v = to_array(c, o, (rob.dof,))
            J = rob.J(q)
            tl.holds(c, float(np.max(np.abs(J @ v - xp))) / max(1.0, float(np.max(np.abs(xp)))), 1e-8,
                     "J q' = x' (the task is met)")
            M = rob.M(q)
            A = M / rob.tau_max[:, None]
            Qg = I.spd_power(A.T @ A, g)
            w = Qg @ v
            tl.holds(c, float(np.max(np.abs(I.null_basis_projector(J) @ w))) / max(1e-300, float(np.max(np.abs(w)))),
                     1e-6, "(I − J⁺J) Q_γ q' = 0 (q' is the Q_γ-weighted least-norm solution)")
        return tl.note()

    return Plan(calls, judge)


# ============================================================ ex04_acc (2.23)-(2.30)
def _k1_cases(rng):
    cases = []
    for name in I.CH2_ROBOTS:
        rob = I.robot(name)
        q = I.config(rob, rng)
        t = I.unit(rng, rob.m)
        cases.append((f"{name}, γ = 1", rob, q, t, 1.0))
        cases.append((f"{name}, γ = 0.5", rob, q, t, 0.5))
    return cases


@check("4.1", "ex04_acc", "k1 equals tᵀ J#_Qγᵀ Q J#_Qγ t (2.23)", "k1")
def _c41(ref):
    cases = _k1_cases(I.rng_for("4.1"))
    return reference_check("ex04_acc.k1", [(lab, (rob, q, t, g), {}) for lab, rob, q, t, g in cases],
                           ref.ex04_acc.k1, TOL, scalar=True)


@check("4.2", "ex04_acc", "grad_k1 equals the reference gradient of (2.23)", "grad_k1", weight=2)
def _c42(ref):
    cases = _k1_cases(I.rng_for("4.2"))
    return reference_check("ex04_acc.grad_k1", [(lab, (rob, q, t, g), {}) for lab, rob, q, t, g in cases],
                           ref.ex04_acc.grad_k1, TOL_GRAD)


@check("4.3", "ex04_acc", "grad_k1 matches finite differences of your k1", ("grad_k1", "k1"), kind="property")
def _c43(ref):
    return _grad_fd_plan("4.3", "ex04_acc.grad_k1", "ex04_acc.k1", lambda t: ((t, 0.8), {}))


def _d1_cases(rng):
    cases = []
    for n in (3, 5, 6):
        a, b = rng.normal(size=n), rng.normal(size=n)
        ratio = np.linalg.norm(a) / np.linalg.norm(b)
        cases.append((f"n = {n}, ratio branch", a, b, 0.3, 10.0 * ratio))  # δ2·ratio < δ1,max
        cases.append((f"n = {n}, capped at δ1,max", a, b, 0.8, 0.1 * ratio))  # δ1,max binds
    return cases


@check("4.4", "ex04_acc", "delta1_bound equals min{δ2‖J#(x''−J'q')‖/‖(I−J#J)∇k1‖, δ1,max} (2.25)",
       "delta1_bound")
def _c44(ref):
    cases = _d1_cases(I.rng_for("4.4"))
    return reference_check("ex04_acc.delta1_bound", [(lab, (a, b, d2, dm), {}) for lab, a, b, d2, dm in cases],
                           ref.ex04_acc.delta1_bound, TOL, scalar=True)


@check("4.5", "ex04_acc", "delta1_bound stays in [0, δ1,max] and scales as ‖task‖/‖null grad‖",
       "delta1_bound", kind="property")
def _c45(ref):
    rng = I.rng_for("4.5")
    a, b = rng.normal(size=5), rng.normal(size=5)
    ratio = float(np.linalg.norm(a) / np.linalg.norm(b))
    d2, dmax = 0.4, 100.0 * ratio
    calls = [
        Call("ex04_acc.delta1_bound", (a, b, d2, dmax), {}, "ratio branch"),
        Call("ex04_acc.delta1_bound", (3.0 * a, b, d2, dmax), {}, "task term × 3"),
        Call("ex04_acc.delta1_bound", (a, 2.0 * b, d2, dmax), {}, "null gradient × 2"),
        Call("ex04_acc.delta1_bound", (a, b, d2, 0.01 * ratio), {}, "tight δ1,max"),
        Call("ex04_acc.delta1_bound", (a, b, 0.0, dmax), {}, "δ2 = 0"),
    ]

    def judge(outs):
        tl = Tally()
        v = [to_float(c, o) for c, o in zip(calls, outs)]
        for c, x in zip(calls, v):
            if x < 0 or x > dmax * (1 + 1e-12):
                raise Fail(f"{c.path}: expected a gain in [0, δ1,max], got {x:.3g} (input: {c.label})")
        tl.holds(calls[1], abs(v[1] / v[0] - 3.0), 1e-9, "three times the task term → three times the bound")
        tl.holds(calls[2], abs(v[2] / v[0] - 0.5), 1e-9, "twice the null-space gradient → half the bound")
        tl.holds(calls[3], abs(v[3] - 0.01 * ratio) / (0.01 * ratio), 1e-9, "the bound equals δ1,max when that is smaller")
        tl.holds(calls[4], abs(v[4]), 1e-12, "δ1 = 0 when δ2 = 0")
        return tl.note()

    return Plan(calls, judge)


def _acc_cases(rng):
    """States off the path (e ≠ 0, e' ≠ 0), so the PD term of (2.28) matters."""
    cases = []
    for name, gamma, d2, d1m, dgain in (("planar3r", 0.8, 0.1, 100.0, 0.5), ("ur10", 1.0, 0.1, 1000.0, 1.0),
                                         ("lwr4", 0.5, 0.4, 100.0, 5.0)):
        rob = I.robot(name)
        n, m = rob.dof, rob.m
        q = I.config(rob, rng)
        qp = rng.normal(scale=0.5, size=n)
        x = rob.fk(q) + rng.normal(scale=0.01, size=m)
        xp = rob.J(q) @ qp + rng.normal(scale=0.05, size=m)
        xpp = rng.normal(size=m)
        t = xp / np.linalg.norm(xp)
        D = dgain * np.eye(n)
        Kp, Kd = I.diag(rng, m, 5.0, 20.0), I.diag(rng, m, 1.0, 5.0)
        cases.append((name, (rob, q, qp, x, xp, xpp, t, gamma, d2, d1m, D, Kp, Kd)))
    return cases


@check("4.6", "ex04_acc", "acc_qpp equals q'' of (2.28) with q0'' of (2.24) and δ1 at its bound (2.25)",
       "acc_qpp", weight=3)
def _c46(ref):
    cases = _acc_cases(I.rng_for("4.6"))
    return reference_check("ex04_acc.acc_qpp", [(lab, args, {}) for lab, args in cases], ref.ex04_acc.acc_qpp,
                           TOL_GRAD)


@check("4.7", "ex04_acc", "acc_qpp obeys the error dynamics e'' + Kd e' + Kp e = 0 (2.27)", "acc_qpp",
       weight=2, kind="property")
def _c47(ref):
    cases = _acc_cases(I.rng_for("4.7"))
    calls = [Call("ex04_acc.acc_qpp", args, {}, lab) for lab, args in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, (rob, q, qp, x, xp, xpp, t, g, d2, d1m, D, Kp, Kd)) in zip(calls, outs, cases):
            qpp = to_array(c, o, (rob.dof,))
            J, Jp = rob.J(q), rob.Jp(q, qp)
            e, ep = x - rob.fk(q), xp - J @ qp
            epp = xpp - Jp @ qp - J @ qpp
            res = epp + Kd @ ep + Kp @ e
            tl.holds(c, float(np.max(np.abs(res))) / max(1.0, float(np.max(np.abs(xpp)))), 1e-8,
                     "e'' + Kd e' + Kp e = 0 with e'' = x'' − J'q' − J q'' (2.26)-(2.27)")
        return tl.note()

    return Plan(calls, judge)


def _init_cases(rng):
    """Two cheap runs of (2.29) on the planar arm that settle within a few hundred steps: the
    thesis' start (π/4, π/4, π/4) with the tangent of (2.33), and a second start (fixed, not drawn:
    from many random starts the flow creeps on for seconds, which would make the check slow)."""
    rob = I.robot("planar3r")
    cases = []
    for j, (q_start, t0, gamma) in enumerate(((np.full(3, np.pi / 4), np.array([0.6, -0.8]), 1.0),
                                              (np.array([0.5, 1.0, 0.8]), np.array([1.0, 0.0]), 0.8))):
        kw = dict(dt=5e-3, eps=1e-4, t_max=5.0)
        cases.append((f"planar3r, start {j + 1}", rob, (rob, q_start, rob.fk(q_start), t0, gamma, 200.0,
                                                       30.0 * np.eye(3), 100.0 * np.eye(2), 20.0 * np.eye(2)), kw))
    return cases


@check("4.8", "ex04_acc", "initial_configuration equals the reference q0 of (2.29)", "initial_configuration",
       weight=2)
def _c48(ref):
    cases = _init_cases(I.rng_for("4.8"))
    return reference_check("ex04_acc.initial_configuration", [(lab, args, kw) for lab, _, args, kw in cases],
                           ref.ex04_acc.initial_configuration, 1e-4,
                           hint="integrate (2.29) by semi-implicit Euler (q̇ += dt q̈, then q += dt q̇) and stop "
                                "as the docstring says")


@check("4.9", "ex04_acc", "initial_configuration ends at rest on x0: f(q0) = x0 and (I − J#J)∇k1(q0) ≈ 0",
       "initial_configuration", kind="property")
def _c49(ref):
    cases = _init_cases(I.rng_for("4.9"))
    calls = [Call("ex04_acc.initial_configuration", args, kw, lab) for lab, _, args, kw in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, rob, args, kw) in zip(calls, outs, cases):
            q0 = to_array(c, o, (rob.dof,))
            q_start, x0, t0, g = args[1], args[2], args[3], args[4]
            tl.holds(c, float(np.linalg.norm(rob.fk(q0) - x0)), 1e-4, "f(q0) = x0 (the arm stays on the path's start)")
            # at rest (q̇ = q̈ = 0) (2.29) leaves Kp e0 = 0 and (I − J#J)∇k1 = 0: a stationary point of k1
            # on the self-motion manifold; the stop at ‖q̇‖ < eps leaves a small remainder
            J = rob.J(q0)
            M = rob.M(q0)
            A = M / rob.tau_max[:, None]
            Qg = I.spd_power(A.T @ A, g)
            grad = _grad_k1_fd(rob, q0, t0, g)
            null = (np.eye(rob.dof) - I.pinv_w(J, Qg) @ J) @ grad
            tl.holds(c, float(np.linalg.norm(null)) / max(1e-300, float(np.linalg.norm(grad))), 0.02,
                     "(I − J#_Qγ J)∇k1 ≈ 0 at q0 (the null-space flow of (2.29) has settled)",
                     hint="integrate until ‖q̇‖ < eps after the start from rest (not at t = 0)")
        return tl.note()

    return Plan(calls, judge)


def _k1_indep(rob, q, t, gamma):
    """k1 of (2.23) computed here (weighted pseudoinverse by solves, Q^γ by eigen-decomposition)."""
    M = rob.M(q)
    A = M / rob.tau_max[:, None]
    Q = A.T @ A
    v = I.pinv_w(rob.J(q), I.spd_power(Q, gamma)) @ t
    return float(v @ Q @ v)


def _grad_k1_fd(rob, q, t, gamma):
    return _fd(lambda qq: _k1_indep(rob, qq, t, gamma), q)


def _ipv_cases(rng):
    cases = []
    for name, g, d in (("planar3r", 0.8, 0.2), ("ur10", 1.0, 0.3), ("lwr4", 0.5, 0.5)):
        rob = I.robot(name)
        q0 = I.config(rob, rng)
        xp0 = rng.normal(size=rob.m)
        cases.append((name, rob, (rob, q0, xp0, xp0 / np.linalg.norm(xp0), g, d)))
    return cases


@check("4.10", "ex04_acc", "initial_pseudo_velocity equals q'(0) of (2.30)", "initial_pseudo_velocity")
def _c410(ref):
    cases = _ipv_cases(I.rng_for("4.10"))
    return reference_check("ex04_acc.initial_pseudo_velocity", [(lab, args, {}) for lab, _, args in cases],
                           ref.ex04_acc.initial_pseudo_velocity, TOL_GRAD)


@check("4.11", "ex04_acc", "initial_pseudo_velocity meets J q'0 = x'0", "initial_pseudo_velocity",
       kind="property")
def _c411(ref):
    cases = _ipv_cases(I.rng_for("4.11"))
    calls = [Call("ex04_acc.initial_pseudo_velocity", args, {}, lab) for lab, _, args in cases]

    def judge(outs):
        tl = Tally()
        for c, o, (_, rob, args) in zip(calls, outs, cases):
            v = to_array(c, o, (rob.dof,))
            q0, xp0 = args[1], args[2]
            tl.holds(c, float(np.max(np.abs(rob.J(q0) @ v - xp0))) / max(1.0, float(np.max(np.abs(xp0)))), 1e-8,
                     "J(q0) q'0 = x'(0) (the null-space term must not change the task velocity)")
        return tl.note()

    return Plan(calls, judge)
