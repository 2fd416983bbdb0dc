"""``python -m labkit.ch2.fast``: build (or load) the compiled joint path (what plans and tests call)
and check one ACC, WPV, PGV right-hand side and a short path against the readable solution on every
robot (``make test`` runs it first); prints the time and the largest relative difference."""
from __future__ import annotations

import sys
import time

import numpy as np


def main() -> int:
    from labkit import impl, methods
    from labkit.ch2 import fast
    from labkit.ch2 import tasks as plan_tasks
    from labkit.ch2.joint_path import grid
    from labkit.model.robot import load

    if not fast.available():
        print(f"labkit.ch2.fast: no compiled joint path: {fast.why_not(None, 'acc')}")
        return 0
    t0 = time.perf_counter()
    sol = impl.load("solutions")
    worst = 0.0
    for rname, tname in (("planar3r", "line"), ("ur10", "line"), ("lwr4", "line")):
        r = load(rname)
        task = plan_tasks.get(rname, tname)
        path = task.path()
        q0 = np.asarray(task.q0, float)
        for rec in methods.of_chapter(2):
            if fast.why_not(r, rec.name, rec.defaults()) is not None:
                continue  # a method without a compiled scheme
            p = rec.make_params(task.params.get(rec.name, {}))
            sch = fast.scheme(r, path, rec.name, p)
            f = rec.build(sol, r, path, p).rhs
            qp = np.zeros(r.dof)
            args = (0.3, q0) if sch.order == 1 else (0.3, q0, qp)
            ref = np.asarray(f(*args), float)
            worst = max(worst, float(np.abs(sch.rhs(*args) - ref).max()) / max(1.0, float(np.abs(ref).max())))
            s = grid(0.1)
            sch.run(s, q0, qp if sch.order == 2 else None, xs=path.x(s), limit=np.inf)
        # not built here: rk4.rhs_repeat (labkit bench's alone, untimed warm-up) and chain.terms (one test's,
        # test_fast.py): each is a whole compilation of its own (3-5 s) that the suite's serial start would pay
    print(f"labkit.ch2.fast: the compiled joint path is ready in {time.perf_counter() - t0:.1f} s; largest relative "
          f"difference from the readable solution {worst:.1e} (tolerance {fast.TOLERANCE:g})")
    return 0 if worst <= fast.TOLERANCE else 1


if __name__ == "__main__":
    sys.exit(main())
