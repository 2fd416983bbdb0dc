"""Graded checks of ex10 (beyond the thesis): A-MBPD, MBPD with the window chosen at every sample
and the damping on the self-motion ((A.1)-(A.6) of ``solutions/ex10_adaptive.py``).

Numeric checks compare with the reference on each Ch. 3 robot; property checks (10.3, 10.5, 10.7:
their titles say what each holds) need none.
"""
from __future__ import annotations

import numpy as np

from labkit.grading import inputs as I
from labkit.grading.checks_ch3 import PREVIEW, PROBLEM, TOL, _ch3_states, _plus_inputs
from labkit.grading.core import Call, Fail, Use, _as, check, judged, numeric, per_case, rel_err, to_array, to_tuple


def _windows(rng, J):
    return np.sort(rng.uniform(0.005, 0.5, J))


def _stacked(rob, d, rng, J):
    """J sets of k+ inputs stacked as ``preview_set`` returns them (as in checks_ch3)."""
    each = [_plus_inputs(rob, d, rng) for _ in range(J)]
    return tuple(np.stack([p[i] for p in each]) for i in range(5))


def _families(rng):
    """L = 2 or 3 rows (λ_l, μ_l) of (A.6): the full family first, then random ones (one undamped)."""
    rows = [(1.0, 1.0), (float(rng.uniform(0.05, 1.0)), 0.0)]
    if rng.uniform() < 0.5:
        rows.insert(1, (float(rng.uniform(0.3, 1.0)), float(rng.uniform(0.1, 0.9))))
    return np.array(rows)


def _problem_cases(ctx, key="", families=False):
    """(label, robot, dyn, args of adaptive_problem) per Ch. 3 robot, J = 3 or 4 windows; with
    ``families`` a last argument of 2 or 3 families (A.6)."""
    rng = ctx.rng("cases" + key)
    out = []
    for lab, rob, d, xdd in _ch3_states(rng):
        J = int(rng.integers(3, 5))
        W = _windows(rng, J)
        Dk, Dk1 = I.diag(rng, rob.dof, 0.5, 10.0), I.diag(rng, rob.dof, 0.5, 10.0)
        wk, wk1 = (1.0, 1.0) if rng.uniform() < 0.5 else (1.0, float(rng.uniform(0.3, 2.0)))
        eta, v0 = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.01, 0.1))
        args = (d, _stacked(rob, d, rng, J), xdd, rng.normal(size=(J, rob.m)), W, Dk, Dk1, wk, wk1, eta, v0)
        if families:
            F = _families(rng)
            args += (F,)
            lab += f", L = {len(F)}"
        out.append((f"{lab}, J = {J}", rob, d, args))
    return out


numeric("10.1", "ex10_adaptive", "preview_set stacks the k+ quantities (3.15)-(3.16) of every window",
        ("preview_set", "ex08_mbp.preview_quantities"),
        lambda ctx: [(f"{lab}, J = 3", (rob, d, _windows(rng, 3))) for rng in [ctx.rng()]
                     for lab, rob, d, _ in _ch3_states(rng)], TOL, names=PREVIEW)


def _measure_cases(ctx):
    rng = ctx.rng()
    out = []
    for lab, rob, d, _ in _ch3_states(rng):
        T = float(rng.uniform(0.005, 0.5))
        P = np.eye(rob.dof) - np.linalg.pinv(d.J) @ d.J  # P_k (1.13), independent of ex01
        out.append((f"{lab}, T = {T:.3g}", rob, (d, P, rng.normal(size=2 * rob.dof), T)))
    return out


numeric("10.2", "ex10_adaptive", "window_measures equals t = ‖M_k q̈_k + n_k‖ (A.3) and E = vᵀM_k v, "
        "v = P(q̇_k + T q̈_k) (A.2)", "window_measures", lambda ctx: [(lab, a) for lab, _, a in _measure_cases(ctx)],
        TOL, weight=2, names=("t", "E"))


@check("10.3", "ex10_adaptive", "window_measures: t = ‖M_k q̈_k + n_k‖; t and E scale with the model",
       "window_measures", kind="property")
def _c103(ctx):
    rng = ctx.rng("scale")
    cases = [(lab, rob, args, float(rng.uniform(2.0, 5.0))) for lab, rob, args in _measure_cases(ctx)]

    def calls_of(lab, rob, args, a):
        d = args[0]
        ds = type(d)(**{**d.__dict__, "M": a * d.M, "S": a * d.S, "g": a * d.g, "n": a * d.n})
        return [Call("ex10_adaptive.window_measures", args, {}, lab),
                Call("ex10_adaptive.window_measures", (ds, *args[1:]), {}, f"{lab}, model × {a:.3g}")]

    def judge(tl, cs, outs, lab, rob, args, a):
        (c0, c1), (d, _, z, _) = cs, args
        t, E = (float(v) for v in to_tuple(c0, outs[0], [(), ()], ("t", "E")))
        t1, E1 = (float(v) for v in to_tuple(c1, outs[1], [(), ()], ("t", "E")))
        if not E >= -1e-12 * max(1.0, abs(E)):
            raise Fail(f"{c0.path}: expected E ≥ 0 (vᵀMv with M positive definite) (input: {c0.label})")
        tau = d.M @ z[:rob.dof] + d.n
        tl.holds(c0, abs(t - float(np.linalg.norm(tau))) / max(1e-12, abs(t)), 1e-10,
                 "t = ‖M_k q̈_k + n_k‖ with q̈_k = z[:n] (A.3)")
        tl.holds(c1, abs(t1 - a * t) / max(1e-12, a * t), 1e-9, "t × α when every torque term is scaled by α")
        tl.holds(c1, abs(E1 - a * E) / max(1e-12, a * abs(E)), 1e-9, "E × α when M is scaled by α (A.2)")

    return per_case(ctx, cases, calls_of, judge)


def _your_steps(calls, label, a):
    """Calls of the steps adaptive_problem runs on (your self_motion_damping at both instants of
    window 1, your mbpd_problem with them, your lq_solve on it), so a broken one is named as
    itself; returns the index of the lq_solve call."""
    dyn, Dk = a[0], a[5]
    calls.append(Call("ex10_adaptive.self_motion_damping", (Dk, dyn.M, dyn.J), {}, label + ", your D̃_k"))
    return _window(calls, label, a, 0, len(calls) - 1)


def _window(calls, label, a, j, k):
    """The calls of window ``j + 1`` (your D̃_k is call ``k``): your D̃_k+1, your mbpd_problem with
    both, your lq_solve on it; returns the index of the lq_solve call."""
    dyn, plus, xk, xk1, W, Dk, Dk1, wk, wk1 = a[:9]
    pj, i, first = tuple(p[j] for p in plus), len(calls), j == 0
    calls += [Call("ex10_adaptive.self_motion_damping", (Dk1, pj[0], pj[3]), {},
                   f"{label}, your D̃_k+1 of window {j + 1}"),
              Call("ex09_mbpd.mbpd_problem", (dyn, pj, xk, xk1[j], float(W[j]), Use(k), Use(i), wk, wk1), {},
                   f"{label}, your mbpd_problem of window {j + 1}" + (" with them" if first else "")),
              Call("ex05_lq.lq_solve", (Use(i + 1, star=True),), {},
                   label + (", your lq_solve on it" if first else f", your lq_solve of window {j + 1}"))]
    return i + 2


def _judge_steps(calls, outs, i_lq, rob):
    """Your self_motion_damping, mbpd_problem and lq_solve answer with the right shapes."""
    n, m = rob.dof, rob.m
    for i in (i_lq - 3, i_lq - 2):
        to_array(calls[i], outs[i], (n, n))
    to_tuple(calls[i_lq - 1], outs[i_lq - 1], [(2 * n, 2 * n), (2 * n,), (2 * m, 2 * n), (2 * m,)], PROBLEM)
    to_array(calls[i_lq], outs[i_lq], (2 * n,))


@check("10.4", "ex10_adaptive", "adaptive_problem equals the MBPD problem (3.27) with the dampings (A.5) of the "
       "candidate (A.4) chooses, among the windows alone and among the families (A.6) too", ("adaptive_problem", "self_motion_damping", "ex01_pinv.null_space_projector",
                                 "ex05_lq.lq_solve", "ex09_mbpd.mbpd_problem"), weight=2)
def _c104(ctx):
    cases = _problem_cases(ctx) + _problem_cases(ctx, "families", families=True)
    calls, refs, steps = [], [], []
    for lab, rob, _, a in cases:
        steps.append(_your_steps(calls, lab, a))
        calls.append(Call("ex10_adaptive.adaptive_problem", a, {}, lab))
        refs.append(ctx.reference("ex10_adaptive.adaptive_problem", *a))
    names = PROBLEM + ("T",)

    def judge(tl, outs):
        for (_, rob, _, _), i_lq in zip(cases, steps):
            _judge_steps(calls, outs, i_lq, rob)
        for i_lq, ref in zip(steps, refs):
            c, o = calls[i_lq + 1], outs[i_lq + 1]
            tl.close(c, _as(c, o, ref, names), ref, TOL, names=names)

    return judged(ctx, calls, judge)


@check("10.5", "ex10_adaptive", "adaptive_problem: T is a candidate; η = v₀ = 0 takes the least E_j, a huge η the "
       "least t_j (A.4); one window gives your MBPD problem (3.27) with your D̃_k, D̃_k+1 (A.5'); one family "
       "(λ, μ) is the windows alone with λ ω_k+1 and μ D_k, μ D_k+1 (A.6)",
       ("adaptive_problem", "self_motion_damping", "ex01_pinv.null_space_projector", "ex05_lq.lq_solve",
        "ex09_mbpd.mbpd_problem"), weight=2, kind="property")
def _c105(ctx):
    cases = _problem_cases(ctx, "property")
    rng = ctx.rng("family")
    scales = [(float(rng.uniform(0.05, 1.0)), float(rng.choice([0.0, rng.uniform(0.1, 1.0)]))) for _ in cases]
    calls, starts, each = [], [], []
    for (lab, rob, d, a), (lam, mu) in zip(cases, scales):
        (dyn, plus, xk, xk1, W, Dk, Dk1, wk, wk1, eta, v0) = a
        one = tuple(p[:1] for p in plus)
        starts.append(_your_steps(calls, lab, a))
        # your lq_solve on the problem of every window, as adaptive_problem builds them
        each.append([starts[-1]] + [_window(calls, lab, a, j, starts[-1] - 3) for j in range(1, len(W))])
        calls += [Call("ex10_adaptive.adaptive_problem", a, {}, lab),
                  Call("ex10_adaptive.adaptive_problem", a[:9] + (0.0, 0.0), {}, lab + ", η = v₀ = 0"),
                  Call("ex10_adaptive.adaptive_problem", a[:9] + (1e300, v0), {}, lab + ", η = 1e300"),
                  Call("ex10_adaptive.adaptive_problem", (dyn, one, xk, xk1[:1], W[:1]) + a[5:], {}, lab + ", J = 1"),
                  Call("ex10_adaptive.adaptive_problem", a + (np.array([[lam, mu]]),), {},
                       f"{lab}, one family (λ, μ) = ({lam:.3g}, {mu:.3g})"),
                  Call("ex10_adaptive.adaptive_problem", a[:5] + (mu * Dk, mu * Dk1, wk, lam * wk1, eta, v0), {},
                       f"{lab}, μ D_k, μ D_k+1 and λ ω_k+1 with (λ, μ) = ({lam:.3g}, {mu:.3g})")]

    def judge(tl, outs):
        for (_, rob, _, _), i_lq in zip(cases, starts):
            _judge_steps(calls, outs, i_lq, rob)
        for (_, rob, d, a), lqs in zip(cases, each):
            n, m = rob.dof, rob.m
            dyn, W = a[0], a[4]
            i0 = lqs[-1] + 1
            cs, os_ = calls[i0:i0 + 6], outs[i0:i0 + 6]
            shapes = [(2 * n, 2 * n), (2 * n,), (2 * m, 2 * n), (2 * m,), ()]
            full, zero, every, one, fam, scaled = [to_tuple(c, o, shapes, PROBLEM + ("T",)) for c, o in zip(cs, os_)]
            mine = to_tuple(calls[lqs[0] - 1], outs[lqs[0] - 1], shapes[:4], PROBLEM)
            T = float(full[4])
            if not np.min(np.abs(W - T)) <= 1e-12 * max(W):
                raise Fail(f"{cs[0].path}: expected T to be one of the candidate windows {np.round(W, 4).tolist()}, "
                           f"got {T:.6g} (input: {cs[0].label})", f"{cs[0].path}: expected T to be one of the "
                           f"candidate windows (input: {cs[0].label})")
            # t_j and E_j of every window from your own candidates, computed here independently of ex10 (A.2)-(A.3)
            P = np.eye(n) - np.linalg.pinv(dyn.J) @ dyn.J
            t, E = [], []
            for i in lqs:
                qdd = to_array(calls[i], outs[i], (2 * n,))[:n]
                v = P @ (dyn.qd + W[0] * qdd)
                t.append(float(np.linalg.norm(dyn.M @ qdd + dyn.n)))
                E.append(float(v @ dyn.M @ v))
            jz, je = int(np.argmin(np.abs(W - float(zero[4])))), int(np.argmin(np.abs(W - float(every[4]))))
            tl.holds(cs[1], (E[jz] - min(E)) / max(1e-300, abs(min(E)), 1e-12 * max(E)), 1e-8,
                     "η = v₀ = 0 admits no window whose self-motion energy grows: T is the one of least E_j (A.4)")
            tl.holds(cs[2], (t[je] - min(t)) / max(1e-12, min(t)), 1e-8,
                     "a huge η admits every window: T is the one of least torque t_j = ‖τ_k,j‖ (A.4)")
            tl.holds(cs[3], abs(float(one[4]) - W[0]) / W[0], 1e-12, "one candidate: T = T_1")
            for k, name in enumerate(PROBLEM):
                tl.holds(cs[3], rel_err(np.asarray(one[k]), np.asarray(mine[k])), 1e-10,
                         f"one window: {name} equal to your mbpd_problem's (3.27) with your D̃_k, D̃_k+1 (A.5')")
            for k, name in enumerate(PROBLEM + ("T",)):
                tl.holds(cs[4], rel_err(np.asarray(fam[k], float), np.asarray(scaled[k], float)), 1e-10,
                         f"one family (λ, μ): {name} equal to the windows alone with ω_k+1 → λ ω_k+1 and D → μ D (A.6)")

    return judged(ctx, calls, judge)


def _damping_cases(ctx, key=""):
    """(label, robot, (D, M, J)) per Ch. 3 robot."""
    rng = ctx.rng("damping" + key)
    return [(lab, rob, (I.diag(rng, rob.dof, 0.5, 10.0), d.M, d.J)) for lab, rob, d, _ in _ch3_states(rng)]


numeric("10.6", "ex10_adaptive", "self_motion_damping equals D̃ = D M P M⁻¹ with P = I − J⁺J (A.5')",
        ("self_motion_damping", "ex01_pinv.null_space_projector"),
        lambda ctx: [(lab, a) for lab, _, a in _damping_cases(ctx)], TOL)


@check("10.7", "ex10_adaptive", "self_motion_damping: −D̃ M v = −D M v for a self-motion v, 0 for a task-space "
       "velocity Jᵀy (A.5)", ("self_motion_damping", "ex01_pinv.null_space_projector"), kind="property")
def _c107(ctx):
    rng = ctx.rng("directions")
    cases = []
    for lab, rob, (D, M, J) in _damping_cases(ctx, "property"):
        _, _, Vt = np.linalg.svd(J)  # rows m.. of Vᵀ span the null space of J (independent of ex01)
        v = Vt[rob.m:].T @ rng.normal(size=rob.dof - rob.m)
        cases.append((lab, rob, (D, M, J), v, J.T @ rng.normal(size=rob.m)))

    def judge(tl, c, o, lab, rob, args, v, w):
        D, M, J = args
        Dt = to_array(c, o, (rob.dof, rob.dof))
        scale = float(np.linalg.norm(D @ M))
        tl.holds(c, float(np.linalg.norm(Dt @ M @ v - D @ M @ v)) / (scale * np.linalg.norm(v)), 1e-9,
                 "D̃ M v = D M v for a self-motion v (J v = 0): the target −D M P q̇ of (A.5) on it")
        tl.holds(c, float(np.linalg.norm(Dt @ M @ w)) / (scale * np.linalg.norm(w)), 1e-9,
                 "D̃ M Jᵀy = 0: a task-space velocity gets no damping target (A.5)")

    return per_case(ctx, cases, lambda lab, rob, args, v, w: Call("ex10_adaptive.self_motion_damping", args, {}, lab),
                    judge)
