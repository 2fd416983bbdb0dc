"""The rollout (A.7) on the zoh plant (the continuous-time arm, RK4 under the held torque), where its
model (the semi-implicit Euler model plant) is not the plant: the registered long line, then N random
3R lines of seed 1, each base policy and the rollout run on that plant (tools/notes-rollout.md).

    python tools/rollout_zoh.py N
"""
import dataclasses
import sys

from labkit.ch3 import tasks as TT
from labkit.ch3.loop import simulate
from labkit.ch3.metrics import norms
from labkit.ch3.rollout import base_settings
from labkit.errors import DivergenceError, SingularityError
from labkit.study import preview as P


def run(task, method, params, plant):
    t = dataclasses.replace(task, method={**task.method, method: {**task.method.get(method, {}), **params}})
    try:
        r = simulate("planar3r-hs", t, method, plant=plant, compiled=True)
    except (DivergenceError, SingularityError):
        return None, None
    return (float(norms(r.tau).max()) if r.ok else None), r


long = TT.get("planar3r-hs", "long")
for iv in (0.5, 0.25):
    pk, r = run(long, "rollout", {"interval": iv}, "zoh")
    print("long zoh", iv, pk, "predicted", r.params["rollout"]["decisions"][-1]["cost"],
          [(d["t"], d["policy"]) for d in r.params["rollout"]["decisions"]], flush=True)
for s in base_settings("planar3r-hs", long):
    print("long zoh", s.label, run(long, s.method, s.params, "zoh")[0], flush=True)
for i, task in enumerate(P.random_tasks("planar3r-hs", int(sys.argv[1]), 1)):
    base = [run(task, s.method, s.params, "zoh")[0] for s in base_settings("planar3r-hs", task)]
    ro, r = run(task, "rollout", {}, "zoh")
    fixed = [b for b in base[:-1] if b is not None]
    best = min(fixed) if fixed else None
    pred = r.params["rollout"]["decisions"][-1]["cost"][-1] if r is not None else None
    print(i, "rollout", ro, "pred", pred, "best fixed", best, "ambpd", base[-1], "ratio",
          None if (ro is None or best is None) else ro / best, flush=True)
