"""Bench items of Ch. 3: the controller's cost per step per method and robot, closed form (3.8) against OSQP
(warmed up, alternating repeats over the same states, median of repeats and of the pairs' ratios), and the 3R
long run's real-time factor; goals: docs/development.md."""
from __future__ import annotations

import time

import numpy as np

from labkit.bench import bench_item, best_alternating, machine_unit, median_by, ratio_row, unit_row

_clock = time.perf_counter  # a module attribute, so tests can drive the timing with a fake clock

ROBOT_TASKS = (("planar3r-hs", "long"), ("ur10", "half-circle"), ("lwr4", "line"))
#: the robot and method of the speed goal of issue 4 (the largest problem: 2n = 12 unknowns, 2m = 6 rows)
GOAL = ("lwr4", "mbpd")
#: the goals: a closed-form step of GOAL on the reference machine [s] (issue 4), OSQP / closed
#: form (issue 17)
STEP_GOAL_S, QP_GOAL = 100e-6, 30.0
#: the 3R long run: at least this many times faster than real time on the reference machine
REAL_TIME_GOAL = 10.0


def _states(robot, task, n):
    """n states (q, q̇) along a short run of the default method: realistic inputs for the timing."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import default

    run = simulate(robot, task, default(), plant="model", tf=n * task.ts)
    return run.q[:n], run.qd[:n], run.t[:n]


def _timer(robot, task, method, states, impl="solutions", qp=False, solve=None):
    """``once(k) -> (model, build, solve)`` [s] of state k, as written (``qp``: OSQP; ``solve`` replaces the
    solver, for tests); the compiled step gives (0, its one call, 0)."""
    from labkit import impl as impl_mod
    from labkit.ch3.loop import compiled_step, problem_builder, resolve

    st = resolve(robot, task, method)
    build, lq_solve, accel = problem_builder(impl, robot, st)
    fast = None if qp or solve is not None else compiled_step(impl, robot, st)
    if solve is None:  # OSQP: the reference QP for every impl
        solve = impl_mod.load("solutions").ex05_lq.lq_solve_qp if qp else lq_solve
    Kp, Kd = st.Kp, st.Kd
    qs, qds, ts = states
    x, xd, xdd = task.desired(ts)
    xdd1 = task.desired(ts + (st.preview or 0.0))[2]
    clock = _clock
    if fast is not None:
        def once(k):  # the model terms are inside the one compiled call
            c0 = clock()
            fast(qs[k], qds[k], xdd[k], xd[k], x[k], xdd1[k])
            return 0.0, clock() - c0, 0.0
    else:
        def once(k):
            c0 = clock()
            dyn = robot.dynamics(qs[k], qds[k])
            c1 = clock()
            Q, r, A, b = build(dyn, accel(xdd[k], xd[k], x[k], dyn.xd, dyn.x, Kp, Kd), xdd1[k])
            c2 = clock()
            solve(Q, r, A, b)
            return c1 - c0, c2 - c1, clock() - c2

    return once


def controller_cost(robot, task, method, states, impl="solutions", qp=False, warmup=3, solve=None):
    """Mean µs per step, [model, build, solve], as written (``qp``: OSQP; ``solve`` replaces the solver, for
    tests); the compiled step gives [0, its one call, 0]. ``warmup`` states run untimed first (OSQP's set-up)."""
    return _mean_cost(_timer(robot, task, method, states, impl, qp, solve), len(states[0]), warmup)


def _mean_cost(once, n: int, warmup: int) -> np.ndarray:
    """Mean µs per step of ``once`` over n states, after ``warmup`` untimed ones."""
    for k in range(min(warmup, n)):
        once(k)
    return np.mean([once(k) for k in range(n)], axis=0) * 1e6


def paired(once_a, once_b, n: int, warmup: int = 3) -> tuple:
    """Mean µs per step, [model, build, solve], of two timers over the same n states, one right after the
    other, each after ``warmup`` untimed states (as :func:`controller_cost`): a pair of repeats. Not turns
    state by state, which would spread a slow spell more evenly but time another step: right after an OSQP
    solve the compiled step runs several times slower than in a run of its own, so turns
    would lower the ratio (measured in commit 2901834)."""
    return _mean_cost(once_a, n, warmup), _mean_cost(once_b, n, warmup)


def median_pair(pairs) -> tuple:
    """Of the repeats' (closed-form, OSQP) costs, the pair with the median ratio of their totals
    (the lower one for even counts) and that ratio."""
    cf, qp = median_by(pairs, lambda p: float(np.sum(p[1]) / np.sum(p[0])))
    return np.asarray(cf), np.asarray(qp), float(np.sum(qp) / np.sum(cf))


def median_repeat(costs) -> np.ndarray:
    """Of the repeats' [model, build, solve] costs, the repeat with the median total (lower/upper for even counts)."""
    return np.asarray(median_by(costs, lambda a: float(np.sum(a))))


@bench_item("ch3-controller")
def bench_controller(quick: bool) -> list[dict]:
    """Controller time per step, every method on every robot, closed form vs OSQP."""
    from labkit.ch3 import tasks as TT
    from labkit.ch3.methods import chapter_methods
    from labkit.model.robot import load

    n, repeats = (20, 3) if quick else (200, 7)
    rows, goal_rows = [], []
    unit = machine_unit()
    for rname, tname in ROBOT_TASKS:
        rob, task = load(rname), TT.get(rname, tname)
        st = _states(rob, task, n)
        for rec in chapter_methods():
            m = rec.name
            # closed form and QP alternate, each closed-form repeat paired with the QP repeat after it: the
            # goal's ratio is the median of the pairs' ratios, so a slow spell moves one pair, not the verdict
            pairs = [paired(_timer(rob, task, m, st), _timer(rob, task, m, st, qp=True), n)
                     for _ in range(repeats)]
            closed, qp = median_repeat([p[0] for p in pairs]), median_repeat([p[1] for p in pairs])
            pair_cf, pair_qp, speedup = median_pair(pairs)
            # closed form: [0, the compiled call, 0]; OSQP: [model, build, solve]
            row = {"name": f"ch3 controller {rname} {m}", "robot": rname, "method": m, "repeats": repeats,
                   "us_per_step": float(closed.sum()), "model_us": float(closed[0]),
                   "compiled_us": float(closed[1]), "qp_us_per_step": float(qp.sum()),
                   "qp_model_us": float(qp[0]), "qp_build_us": float(qp[1]), "qp_solve_us": float(qp[2]),
                   "qp_speedup": speedup,
                   "qp_speedups": [float(np.sum(b) / np.sum(a)) for a, b in pairs]}
            rows.append(row)
            if rname == GOAL[0] and m == GOAL[1]:
                unit = min(unit, machine_unit())
                label = f"ch3 controller {rname} {m}"
                goal_rows.append(unit_row(f"{label}: closed-form step / computeAllTerms", closed.sum() * 1e-6,
                                          unit, STEP_GOAL_S, note=f"median of {repeats} repeats of {n} steps"))
                goal_rows.append(ratio_row(
                    f"{label}: OSQP step / closed-form step", pair_qp.sum() * 1e-6, pair_cf.sum() * 1e-6,
                    QP_GOAL, at_least=True,
                    note=f"the pair of median ratio of {repeats} pairs of repeats of {n} steps (closed form, then "
                         f"OSQP, same states; the pairs {min(row['qp_speedups']):.1f}-{max(row['qp_speedups']):.1f}×):"
                         f" closed form {pair_cf.sum():.1f} µs (one compiled call: the chain's model and k+ terms, "
                         f"problem, solve); OSQP {pair_qp.sum():.0f} µs (model {pair_qp[0]:.1f}, problem as written "
                         f"{pair_qp[1]:.1f}, OSQP {pair_qp[2]:.0f})"))
    return rows + goal_rows


@bench_item("ch3-realtime")
def bench_realtime(quick: bool) -> list[dict]:
    """The 3R long run (1.8 s at 1 ms) on PyBullet: a step's median cost, best of repeats, and the real-time factor."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import chapter_methods, default

    # quick: the first method of the course (MTN, the smallest problem) and the default (MBPD, the largest)
    names = [rec.name for rec in ([chapter_methods()[0], default()] if quick else chapter_methods())]

    def timed(m):
        run = simulate("planar3r-hs", "long", m, plant="pybullet", tf=0.3 if quick else None,
                       compiled=True)  # the compiled step, built first if it is not
        # the unit right after the run: the machine's speed of the same moment
        return float(np.median(run.step_seconds)), machine_unit(), run

    best = best_alternating(names, timed, 1 if quick else 3, lambda b: b[0] / b[1])
    rows = []
    for m in names:
        step, unit, run = best[m]
        parts = {k: round(float(v), 1) for k, v in run.timings.items()}
        ts = run.params["ts"]
        mean = ", ".join(f"{k[:-3]} {v:g}" for k, v in parts.items() if k not in ("controller_us", "total_us"))
        note = (f"real-time factor {ts / step:.1f} from the median step, {run.real_time_factor:.1f} from the "
                f"run's wall time {run.wall:.3f} s (goal ≥ {REAL_TIME_GOAL:g} on the reference machine); mean "
                f"per step: {mean} µs")
        rows.append(unit_row(f"ch3 3R long run {m}: median control step / computeAllTerms", step, unit,
                             ts / REAL_TIME_GOAL, note=note, method=m, steps=len(run.step_seconds),
                             wall_s=run.wall, real_time_factor=run.real_time_factor,
                             median_real_time_factor=ts / step, **parts))
    return rows
