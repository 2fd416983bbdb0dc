"""Wrong math a student would write (issue 18, items 3 and 4): each formula below is wrong in one
place, and every check of that function must score 0 for it, on hidden inputs as the autograder
grades, while every check of the step that does not run the wrong function keeps full marks.

Item 3: formulas that once passed a property check (an identity the wrong formula obeys too).
Item 4: gradients by central differences of the student's own k, where the exercise asks for the
exact gradient its docstring derives."""
from __future__ import annotations

import pytest

from _grading_support import student_copy
from labkit import grading
from labkit.grading import all_checks, grade

#: central differences of k_of along each (∂M/∂q_i, ∂J/∂q_i), the step a student would pick
FD_GRAD_K = """M, J, dM, dJ, t = a
h = 1e-6
return np.array([(k_of(M + h * dM[i], J + h * dJ[i], t) - k_of(M - h * dM[i], J - h * dJ[i], t)) / (2 * h)
                 for i in range(len(dM))])"""

FD_GRAD_K1 = """M, J, dM, dJ, tau_max, t, gamma = a[:7]
Jw, _ = _orig(*a, **k)
h = 1e-6
kk = lambda s, i: k1_of(M + s * dM[i], J + s * dJ[i], tau_max, t, gamma, *a[7:], **k)
return Jw, np.array([(kk(h, i) - kk(-h, i)) / (2 * h) for i in range(len(dM))])"""

#: Richardson's extrapolation of central differences (error O(h⁴)), at about its best step
RICHARDSON_K = """M, J, dM, dJ, t = a
c = lambda h, i: (k_of(M + h * dM[i], J + h * dJ[i], t) - k_of(M - h * dM[i], J - h * dJ[i], t)) / (2 * h)
return np.array([(4 * c(5e-4, i) - c(1e-3, i)) / 3 for i in range(len(dM))])"""

#: the robot-facing gradient by central differences of the student's own k over q
FD_OVER_Q = """robot, q, t = a[:3]
q = np.asarray(q, float)
h = 1e-6
g = np.empty(q.size)
for i in range(q.size):
    e = np.zeros(q.size)
    e[i] = h
    g[i] = (K(robot, q + e, t, *a[3:], **k) - K(robot, q - e, t, *a[3:], **k)) / (2 * h)
return g"""

#: name -> (the wrong function's body, the step, the checks that must score 0)
WRONG = {
    # (2.25) with √δ2: 0 at δ2 = 0, linear in ‖task‖ and 1/‖null grad‖, capped at δ1,max, like the right one
    "sqrt of delta2 in the delta1 bound": (
        {"ex04_acc.delta1_bound": "task, null, d2, dmax = a\nreturn _orig(task, null, np.sqrt(d2), dmax)"},
        "ex04", {"4.4", "4.5"}),
    # (2.28) without (I − J#J) q0'': the task error dynamics (2.27) still hold
    "task-only acceleration": (
        {"ex04_acc.acc": "a = list(a)\na[14], a[15] = 0.0, 0.0 * a[15]  # δ1,max = 0, D = 0: no null-space term\n"
                         "return _orig(*a, **k)"},
        "ex04", {"4.6", "4.7"}),
    # (2.30) with another null-space direction than ∇k1: J q'0 = x'0 and linear in δ still
    "an arbitrary null-space direction in q'(0)": (
        {"ex04_acc.initial_pseudo_velocity":
         "robot, q0, xp0, t0, gamma, delta = a[:6]\nJ = robot.J(q0)\n"
         "Jw, _ = weighted_pinv_and_grad_k1(robot.M(q0), J, robot.dM_dq(q0), robot.dJ_dq(q0), robot.tau_max, t0, "
         "gamma)\nreturn Jw @ xp0 - delta * ((np.eye(robot.dof) - Jw @ J) @ np.ones(robot.dof))"},
        "ex04", {"4.10", "4.11"}),
    # (3.12) plus a cross term of the two errors: zero whenever one of them is
    "a cross term in the task acceleration": (
        {"ex06_mtn.task_accel": "xdd_d, xd_d, x_d, xd, x, Kp, Kd = a\n"
                                "return _orig(*a) + (Kp @ (x_d - x)) * (Kd @ (xd_d - xd))"},
        "ex06", {"6.1", "6.2"}),
    # (3.23) as −M D q̇: the same torque for D = d I
    "-M D qd for the damping torque": (
        {"ex07_mtnd.damping_torque": "D, M, qd = a\nreturn -(M @ (D @ qd))"},
        "ex06,ex07", {"7.1", "7.2"}),  # every check of ex07 runs damping_torque: ex06's keep full marks
    # (1.15) without its 1/n: the right direction, zero where the reference's is
    "the joint-range gradient without 1/n": (
        {"ex01_pinv.joint_range_gradient": "return len(a[0]) * _orig(*a, **k)"}, "ex01", {"1.6", "1.7"}),
    # (1.13) with q'_0 = weight ∇k not projected: the task point would move
    "the joint-range term not projected": (
        {"ex01_pinv.joint_range_term": "J, q, lo, hi, w = a\nreturn w * joint_range_gradient(q, lo, hi)"},
        "ex01", {"1.7"}),
    # item 4: differenced gradients, of the functions of arrays (the wrappers call them) ...
    "central differences for grad_k_of": ({"ex02_pgv.grad_k_of": FD_GRAD_K}, "ex02", {"2.2", "2.3"}),
    "central differences for grad_k1": ({"ex04_acc.weighted_pinv_and_grad_k1": FD_GRAD_K1}, "ex04", {"4.2", "4.3"}),
    "Richardson's extrapolation for grad_k_of": ({"ex02_pgv.grad_k_of": RICHARDSON_K}, "ex02", {"2.2", "2.3"}),
    # ... and of the robot-facing ones over q, beside an exact function of arrays
    "central differences over q for grad_k_dyn": (
        {"ex02_pgv.grad_k_dyn": "K = k_dyn\n" + FD_OVER_Q}, "ex02", {"2.3"}),
    "central differences over q for grad_k1": ({"ex04_acc.grad_k1": "K = k1\n" + FD_OVER_Q}, "ex04", {"4.3"}),
}


@pytest.mark.parametrize("name", list(WRONG))
def test_wrong_math_scores_nothing_on_its_checks(tmp_path, name):
    overrides, step, zero = WRONG[name]
    wrong = set(overrides)
    rep = grade(str(student_copy(tmp_path, overrides)), steps=step, inputs="hidden", timeout=60)
    by = {r.check.number: r for r in rep.results}
    assert zero <= set(by), sorted(by)
    passed = {n for n in zero if by[n].score}
    assert not passed, [(n, by[n].output) for n in sorted(passed)]
    # the checks that do not run the wrong function are the reference's: full marks
    untouched = [r for r in rep.results if not wrong & set(r.check.functions)]
    assert untouched and all(r.passed for r in untouched), [(r.check.number, r.output) for r in untouched
                                                            if not r.passed]


#: exact gradients written otherwise than the reference: the hints' loop with d(J#) and, in the
#: second, every pseudoinverse and (J W⁻¹Jᵀ)⁻¹ by explicit inverses (more rounding, still exact)
LOOP_GRAD_K = """M, J, dM, dJ, t = a
Jp = weighted_pinv(J)
P = np.eye(J.shape[1]) - Jp @ J
JJi = np.linalg.inv(J @ J.T)
v, u = Jp @ t, M @ (Jp @ t)
return np.array([2 * u @ (dM[i] @ v + M @ ((-Jp @ dJ[i] @ Jp + P @ dJ[i].T @ JJi) @ t)) for i in range(J.shape[1])])"""

LOOP_GRAD_K1 = """M, J, dM, dJ, tau_max, t, gamma = a[:7]
mode = a[7] if len(a) > 7 else k.get("mode", "matrix")
Li2 = np.diag(1.0 / np.asarray(tau_max, float) ** 2)
Q = torque_weight(M, tau_max)
W = q_gamma(Q, gamma, mode)
Wi = np.linalg.inv(W)
Jw = weighted_pinv(J, W)
P = np.eye(J.shape[1]) - Jw @ J
G = np.linalg.inv(J @ Wi @ J.T)
v = Jw @ t
g = np.empty(J.shape[1])
for i in range(J.shape[1]):
    dQ = dM[i].T @ Li2 @ M + M.T @ Li2 @ dM[i]
    dJw = P @ Wi @ (dJ[i].T @ G - dq_gamma(Q, dQ, gamma, mode) @ Jw) - Jw @ dJ[i] @ Jw
    g[i] = v @ dQ @ v + 2 * (Q @ v) @ (dJw @ t)
return Jw, g"""

INVERSE_PINV = """J = np.asarray(a[0], float)
W = a[1] if len(a) > 1 else k.get("W")
Wi = np.eye(J.shape[1]) if W is None else np.linalg.inv(W)
if np.linalg.svd(J, compute_uv=False)[-1] <= 1e-10 * np.linalg.norm(J, 2):
    return _orig(*a, **k)  # the singular cases: the reference's SingularityError
return Wi @ J.T @ np.linalg.inv(J @ Wi @ J.T)"""

EXACT = {"the hints' loop": {"ex02_pgv.grad_k_of": LOOP_GRAD_K, "ex04_acc.weighted_pinv_and_grad_k1": LOOP_GRAD_K1},
         "the hints' loop on explicit inverses": {"ex02_pgv.grad_k_of": LOOP_GRAD_K,
                                                  "ex04_acc.weighted_pinv_and_grad_k1": LOOP_GRAD_K1,
                                                  "ex01_pinv.weighted_pinv": INVERSE_PINV}}
GRADIENT_CHECKS = ("2.2", "2.3", "4.2", "4.3")


def _judged(folder, ctx, numbers=GRADIENT_CHECKS) -> dict:
    """number -> None (passed) or the failure, each check judged on the files of ``folder`` in this
    process (the child's code path without the sandbox: many seeds at little cost)."""
    from test_grading_loader import _in_process

    from labkit.grading.core import Fail

    out = {}
    for c in [c for c in all_checks() if c.number in numbers]:
        ctx.begin(c.number)
        plan = c.build(ctx)
        try:
            plan.judge(_in_process(plan, folder))
            out[c.number] = None
        except Fail as f:
            out[c.number] = str(f)
    return out


@pytest.mark.parametrize("name", list(EXACT))
def test_an_exact_gradient_written_otherwise_keeps_full_marks(tmp_path, name):
    """The bound that differencing misses leaves room for an exact gradient's rounding, however it
    is written: full marks on ten hidden seeds."""
    folder = student_copy(tmp_path, EXACT[name])
    for seed in range(10):
        res = _judged(folder, grading.make_context("hidden", seed=f"exact{seed}"))
        assert set(res) == set(GRADIENT_CHECKS) and not any(res.values()), (seed, res)


def test_the_practice_data_tell_a_differenced_gradient_too(tmp_path):
    """The handout's self-check judges the same bound from its stored data (committed down to cells
    of 2⁻⁴⁰ of a value's scale): central differences fail the four checks there, the reference and
    an exact gradient written otherwise pass."""
    from labkit import impl
    from labkit.grading import practice
    from labkit.grading.core import Context

    store = practice.Store(practice.build(impl.load("solutions"), "test"))
    fd = student_copy(tmp_path, {"ex02_pgv.grad_k_of": FD_GRAD_K, "ex04_acc.weighted_pinv_and_grad_k1": FD_GRAD_K1},
                      "fd")
    other = student_copy(tmp_path, EXACT["the hints' loop on explicit inverses"], "other")
    failed = _judged(fd, Context("practice", store=store))
    assert set(failed) == set(GRADIENT_CHECKS) and all(failed.values()), failed
    assert all("tolerance 1e-12" in m for m in failed.values()), failed
    assert not any(_judged(other, Context("practice", store=store)).values())


#: wrong math that passes every other clause of its property check: (the override, the check, the clause)
NO_ORACLE = {
    # Q with the columns of M scaled by τ_max instead of the rows: symmetric, SPD, scales like Q
    "columns scaled": ({"ex03_wpv.torque_weight": "M, tm = a\nA = np.asarray(M) / np.asarray(tm)[None, :]\n"
                                                  "return A.T @ A"}, "3.2", "vᵀ Q v = ‖L⁻¹ M v‖²"),
    # S_k+ at q_k instead of q_k + q̇_k T: the same limit as T → 0
    "S at q_k": ({"ex08_mbp.preview_quantities": "robot, dyn, T = a\nMp, Sp, gp, Jp, hp = _orig(*a)\n"
                                                 "return Mp, robot.S(dyn.q, dyn.qd), gp, Jp, hp"},
                 "8.5", "S_k+ q̇_k + g_k+ = n(q_k + q̇_k T, q̇_k)"),
}


@pytest.mark.parametrize("name", list(NO_ORACLE))
def test_the_practice_self_check_judges_every_identity_that_needs_no_oracle(tmp_path, name):
    """A handout has no oracles (labkit/grading/oracles.py): a clause that needs only the inputs
    and the robot model runs there too, and a wrong answer fails it in the handout as on the
    course's inputs."""
    from labkit.grading import practice
    from labkit.grading.core import Context

    overrides, number, clause = NO_ORACLE[name]
    folder = student_copy(tmp_path, overrides)
    # these property checks ask the reference for nothing: their practice data are an empty list
    handout = Context("practice", store=practice.Store({"format": practice.FORMAT, "key": "k",
                                                        "checks": {number: {"entries": []}}}))
    course = grading.make_context("hidden", seed="no-oracle")
    assert course.oracle is not None and handout.oracle is None
    for ctx in (handout, course):
        res = _judged(folder, ctx, (number,))
        assert res[number] and clause in res[number], res
