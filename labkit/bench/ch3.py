"""Bench items of thesis Ch. 3 (see labkit.bench): the controller's cost per step for each method
on each robot, closed form (3.8) vs the OSQP QP (after an untimed warm-up, median of repeats),
and the closed loop's real-time factor on the 3R long run (1.8 s at 1 ms).

The goals of issue 4, each a ratio row with its verdict:

* MBPD on the LWR: a closed-form step (model + build + solve) in under 100 µs on the reference
  machine (at most ``units(100e-6)`` computeAllTerms calls of the same run), and the OSQP
  step at least 10× the closed-form one;
* the 3R long run at least 10× faster than real time: a control step (controller and plant)
  in at most a tenth of T_s = 1 ms on the reference machine, i.e. at most ``units(1e-4)``
  computeAllTerms calls; the note gives the real-time factor of this machine.
"""
from __future__ import annotations

import time

import numpy as np

from labkit.bench import bench_item, machine_unit, ratio_row, unit_row

_clock = time.perf_counter  # a module attribute, so tests can drive the timing with a fake clock

ROBOT_TASKS = (("planar3r-hs", "long"), ("ur10", "half-circle"), ("lwr4", "line"))
#: the robot and method of the speed goal of issue 4 (the largest problem: 2n = 12 unknowns, 2m = 6 rows)
GOAL = ("lwr4", "mbpd")
#: issue 4's goals: a closed-form step of GOAL on the reference machine [s], OSQP / closed form
STEP_GOAL_S, QP_GOAL = 100e-6, 10.0
#: the 3R long run: at least this many times faster than real time on the reference machine
REAL_TIME_GOAL = 10.0


def _states(robot, task, n):
    """n states (q, q̇) along a short run of the default method: realistic inputs for the timing."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import default

    run = simulate(robot, task, default(), plant="model", tf=n * task.ts)
    return run.q[:n], run.qd[:n], run.t[:n]


def controller_cost(robot, task, method, states, impl="solutions", qp=False, warmup=3, solve=None):
    """Mean µs per step of model evaluation + problem building + solve (closed form or OSQP),
    [model, build, solve], the steps' argument checks off as in the loop. The first ``warmup``
    states are run untimed first: OSQP's first solve in a process pays a one-off set-up that
    would otherwise be charged to the QP. ``solve`` replaces the solver (tests)."""
    from labkit import impl as impl_mod
    from labkit.ch3.loop import problem_builder, resolve
    from labkit.validate import checked_by_caller

    st = resolve(robot, task, method)
    build, lq_solve, accel = problem_builder(impl, robot, st)
    if solve is None and qp:
        solve = impl_mod.load("solutions").ex05_lq.lq_solve_qp  # the reference QP for every impl
    elif solve is None:
        solve = lq_solve
    Kp, Kd = st.Kp, st.Kd
    qs, qds, ts = states
    x, xd, xdd = task.desired(ts)
    xdd1 = task.desired(ts + (st.preview or 0.0))[2]
    with checked_by_caller():  # as in the loop: its inputs were checked once per run
        for k in range(min(warmup, len(qs))):
            dyn = robot.dynamics(qs[k], qds[k])
            solve(*build(dyn, accel(xdd[k], xd[k], x[k], dyn.xd, dyn.x, Kp, Kd), xdd1[k]))
        clock = _clock
        parts = np.zeros(3)
        for k in range(len(qs)):
            c0 = clock()
            dyn = robot.dynamics(qs[k], qds[k])
            c1 = clock()
            Q, r, A, b = build(dyn, accel(xdd[k], xd[k], x[k], dyn.xd, dyn.x, Kp, Kd), xdd1[k])
            c2 = clock()
            solve(Q, r, A, b)
            c3 = clock()
            parts += (c1 - c0, c2 - c1, c3 - c2)
    return parts / len(qs) * 1e6


def median_repeat(costs) -> np.ndarray:
    """Of several repeats' [model, build, solve] costs, the repeat with the median total (its
    parts still add up to it; a lower or upper median for an even count)."""
    costs = sorted(costs, key=lambda a: float(np.sum(a)))
    return np.asarray(costs[(len(costs) - 1) // 2])


@bench_item("ch3-controller")
def bench_controller(quick: bool) -> list[dict]:
    """Controller time per step, every method on every robot, closed form vs OSQP."""
    from labkit.ch3 import tasks as TT
    from labkit.ch3.methods import chapter_methods
    from labkit.model.robot import load

    n, repeats = (20, 3) if quick else (200, 5)
    rows, goal_rows = [], []
    unit = machine_unit()
    for rname, tname in ROBOT_TASKS:
        rob, task = load(rname), TT.get(rname, tname)
        st = _states(rob, task, n)
        for rec in chapter_methods():
            m = rec.name
            # closed form and QP alternate, so a slow spell of the shared machine hits both
            cf, qps = [], []
            for _ in range(repeats):
                cf.append(controller_cost(rob, task, m, st))
                qps.append(controller_cost(rob, task, m, st, qp=True))
            closed, qp = median_repeat(cf), median_repeat(qps)
            row = {"name": f"ch3 controller {rname} {m}", "robot": rname, "method": m, "repeats": repeats,
                   "us_per_step": float(closed.sum()), "model_us": float(closed[0]), "build_us": float(closed[1]),
                   "solve_us": float(closed[2]), "qp_us_per_step": float(qp.sum()),
                   "qp_speedup": float(qp.sum() / closed.sum()),
                   # the solve alone: OSQP vs (3.8), same Q, r, A, b
                   "qp_solve_us": float(qp[2]), "solve_speedup": float(qp[2] / closed[2])}
            rows.append(row)
            if rname == GOAL[0] and m == GOAL[1]:
                unit = min(unit, machine_unit())
                label = f"ch3 controller {rname} {m}"
                goal_rows.append(unit_row(f"{label}: closed-form step / computeAllTerms", closed.sum() * 1e-6,
                                          unit, STEP_GOAL_S, note=f"median of {repeats} repeats of {n} steps"))
                goal_rows.append(ratio_row(f"{label}: OSQP step / closed-form step", qp.sum() * 1e-6,
                                           closed.sum() * 1e-6, QP_GOAL, at_least=True,
                                           note=f"the solve alone: {qp[2] / closed[2]:.1f}×"))
    return rows + goal_rows


@bench_item("ch3-realtime")
def bench_realtime(quick: bool) -> list[dict]:
    """The 3R long run (1.8 s at T_s = 1 ms) in closed loop on the PyBullet plant. A control step
    (controller and plant) costs the median of the run's steps (``Run.step_seconds``: other jobs
    on a shared machine interrupt some steps, not most), the best of the repeats; the note gives
    the run's wall-clock real-time factor as well."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import chapter_methods, default

    # quick: the first method of the course (MTN, the smallest problem) and the default (MBPD, the largest)
    names = [rec.name for rec in ([chapter_methods()[0], default()] if quick else chapter_methods())]
    best: dict = {}
    for _ in range(1 if quick else 3):
        for m in names:  # methods alternate, so that a slow spell of the shared machine hits all
            run = simulate("planar3r-hs", "long", m, plant="pybullet", tf=0.3 if quick else None)
            # the unit right after the run: the machine's speed of the same moment
            step, unit = float(np.median(run.step_seconds)), machine_unit()
            if m not in best or step / unit < best[m][0] / best[m][1]:
                best[m] = (step, unit, run)
    rows = []
    for m in names:
        step, unit, run = best[m]
        parts = {k: round(float(v), 1) for k, v in run.timings.items()}
        ts = run.params["ts"]
        note = (f"real-time factor {ts / step:.1f} from the median step, {run.real_time_factor:.1f} from the "
                f"run's wall time {run.wall:.3f} s (goal ≥ {REAL_TIME_GOAL:g} on the reference machine); mean "
                f"per step: model {parts['model_us']:g}, build {parts['build_us']:g}, solve "
                f"{parts['solve_us']:g}, plant {parts['plant_us']:g} µs")
        rows.append(unit_row(f"ch3 3R long run {m}: median control step / computeAllTerms", step, unit,
                             ts / REAL_TIME_GOAL, note=note, method=m, steps=len(run.step_seconds),
                             wall_s=run.wall, real_time_factor=run.real_time_factor,
                             median_real_time_factor=ts / step, **parts))
    return rows
