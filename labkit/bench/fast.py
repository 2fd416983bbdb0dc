"""Bench items of the compiled joint path (labkit.ch2.fast), warmed up first: the ACC joint path against TOPP
on it, one compiled ACC call against ``computeAllTerms`` (goals: docs/development.md), the readable path's
time beside each."""
from __future__ import annotations

import numpy as np

from labkit import methods
from labkit.bench import bench_item, best_alternating, best_of, ratio_row

#: (robot, task, goal ratio of the compiled ACC joint path to TOPP on it)
PATH_CASES = (("planar3r", "line", 1.0), ("lwr4", "ellipse", 2.0))
RHS_ROBOTS = (("planar3r", "line"), ("ur10", "line"), ("lwr4", "ellipse"))
RHS_GOAL = 10.0


def _acc_setup(robot_name: str, task_name: str):
    from labkit import impl
    from labkit.ch2 import fast
    from labkit.ch2 import tasks as plan_tasks
    from labkit.model.robot import load

    r = load(robot_name)
    task = plan_tasks.get(robot_name, task_name)
    path = task.path()
    acc = methods.get("acc")
    p = acc.make_params(task.params["acc"])
    sol = impl.load("solutions")
    f = acc.build(sol, r, path, p).rhs
    sch = fast.scheme(r, path, "acc", p)
    q0 = np.asarray(task.q0, float)
    xp0 = np.asarray(path.xp(0.0), float)
    qp0 = sol.ex04_acc.initial_pseudo_velocity(r, q0, xp0, xp0 / np.linalg.norm(xp0), p.gamma,
                                               p.delta_qp0, mode=p.gamma_mode)
    return r, task, path, p, sol, f, sch, q0, np.asarray(qp0, float)


@bench_item("fast acc joint path vs topp")
def acc_path_vs_topp(quick: bool = False) -> list[dict]:
    """ACC joint path by the compiled scheme and by the readable one, and TOPP on that path."""
    from labkit.ch2 import joint_path as JP
    from labkit.ch2 import topp
    from labkit.ch2.plan import TRACKING_TOL

    rows = []
    repeat = 1 if quick else 3
    for rname, tname, goal in PATH_CASES:
        r, task, path, p, sol, f, sch, q0, qp0 = _acc_setup(rname, tname)
        if sch is None:
            from labkit.ch2 import fast

            rows.append(ratio_row(f"acc joint path {rname} {tname}: compiled / TOPP", None, None,
                                  goal, note=f"no compiled scheme: {fast.why_not(r, 'acc', p)}"))
            continue

        def integrate(compiled=None):  # the readable joint path, or with compiled=sch the compiled one
            return JP.integrate_second_order(f, q0, qp0, 0.001, path=path, robot=r, task_tol=TRACKING_TOL,
                                             compiled=compiled)

        jp = integrate(sch)  # compile or load the compiled path outside the timing
        steps = {"jp": lambda: integrate(sch),
                 "topp": lambda: topp.solve(r, jp, velocity_limits=task.velocity_limits, grid=1000)}
        best = best_alternating(steps, lambda k: best_of(steps[k]), repeat, lambda out: out[0])
        (t_fast, jp), (t_topp, res) = best["jp"], best["topp"]
        t_read, jr = best_of(integrate)
        dq = float(np.abs(jr.q - jp.q).max())
        note = (f"readable joint path {t_read:.3f} s (compiled is {t_read / t_fast:.0f}× faster), "
                f"{jp.info['evaluations']} calls; max |Δq| compiled vs readable {dq:.1e} rad; "
                f"t_f = {res.tf:.4f} s" + ("" if jp.info.get("compiled") else
                                            f"; FELL BACK: {jp.info.get('compiled_note')}"))
        rows.append(ratio_row(f"acc joint path {rname} {tname} (Δs = 0.001): compiled / TOPP",
                              t_fast, t_topp, goal, note=note))
    return rows


@bench_item("fast acc rhs vs computeAllTerms")
def acc_rhs_vs_all_terms(quick: bool = False) -> list[dict]:
    """One compiled ACC right-hand side (2.28) against one computeAllTerms call, both from Python, best of repeats."""
    import pinocchio as pin

    from labkit.ch2 import fast

    rows = []
    n_states, repeat = (200, 7) if quick else (1000, 9)  # cheap; more repeats steady the min on a busy machine
    for rname, tname in RHS_ROBOTS:
        r, task, path, p, sol, f, sch, q0, qp0 = _acc_setup(rname, tname)
        rng = np.random.default_rng(0)
        Q = q0 + rng.normal(0.0, 0.05, (n_states, r.dof))
        QP = rng.normal(0.0, 0.5, (n_states, r.dof))
        s = rng.uniform(0.0, 1.0, n_states)
        X = np.stack([path.x(s), path.xp(s), path.xpp(s)], axis=1)
        md, dd = r.model, r.data

        def all_terms():
            for k in range(n_states):
                pin.computeAllTerms(md, dd, Q[k], QP[k])

        def compiled():
            for k in range(n_states):
                sch.method_rhs(Q[k], QP[k], X[k, 0], X[k, 1], X[k, 2])

        outs = np.empty((n_states, r.dof))

        def in_loop():
            fast.compiled().rk4.rhs_repeat(sch.chain, sch.par, Q, QP, X, outs)

        def readable():
            for k in range(n_states // 10):
                f(float(s[k]), Q[k], QP[k])

        compiled(), in_loop(), all_terms()  # warm up
        t_pin, t_fast, t_loop = best_alternating((all_terms, compiled, in_loop), lambda fn: best_of(fn)[0],
                                                 repeat).values()
        t_read = best_of(readable, 1 if quick else 2)[0] / (n_states // 10)
        us = 1e6 / n_states
        note = (f"{t_fast * us:.2f} µs a call from Python, {t_loop * us:.2f} µs inside the compiled "
                f"loop; computeAllTerms {t_pin * us:.2f} µs; readable acc_qpp (with the path) "
                f"{t_read * 1e6:.1f} µs")
        rows.append(ratio_row(f"acc rhs {rname} ({p.gamma_mode}): compiled call / computeAllTerms",
                              t_fast / n_states, t_pin / n_states, RHS_GOAL, note=note))
    return rows
