"""The study's rows with rollout variants as extra rows (tools/notes-rollout.md): a JSON of the rows,
the table and the wall time of each setting per robot.

    python tools/rollout_study.py SEED OUT.json planar3r-hs,ur10,lwr4 200,50,50 '[["Rollout", {}]]'
"""
import json
import sys
import time

from labkit.study import preview as P

seed, out = int(sys.argv[1]), sys.argv[2]
robots = sys.argv[3].split(",")
lines = {r: int(n) for r, n in zip(P.ROBOTS, sys.argv[4].split(","))}
variants = json.loads(sys.argv[5]) if len(sys.argv) > 5 else [["Rollout", {}]]
orig, orig_one = P.settings, P.run_one
times: dict = {}


def settings(robot, damping=None, rollout=False):
    return orig(robot, damping) + ([P.Setting(lab, "rollout", prm) for lab, prm in variants] if rollout else [])


def run_one(robot, task, s, impl="solutions", keep=None):
    t0 = time.perf_counter()
    r = orig_one(robot, task, s, impl, keep)
    key = robot.name + "|" + s.label
    times[key] = times.get(key, 0.0) + time.perf_counter() - t0
    return r


P.settings, P.run_one = settings, run_one
t0 = time.perf_counter()


def progress(r, i, n):
    if i % 10 == 0:
        print(r, i, n, f"{time.perf_counter() - t0:.0f}s", {k: round(v) for k, v in times.items()}, flush=True)


rows = P.run_study(robots, lines, seed, progress, rollout=True)
with open(out, "w") as f:
    json.dump({"rows": rows, "table": P.table(rows), "times": times, "wall": time.perf_counter() - t0}, f, default=str)
print("wall", time.perf_counter() - t0, times)
