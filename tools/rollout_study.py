"""prototype study: the study's rows plus rollout variants; json dump of rows + table + timing per setting"""
import json, sys, time, math
from labkit.study import preview as P
seed = int(sys.argv[1]); out = sys.argv[2]
robots = sys.argv[3].split(",")
lines = {r: int(n) for r, n in zip(P.ROBOTS, sys.argv[4].split(","))}
variants = json.loads(sys.argv[5]) if len(sys.argv) > 5 else [["Rollout", {}]]
orig = P.settings
def settings(robot, damping=None, rollout=False):
    out_ = orig(robot, damping)
    if rollout:
        out_ += [P.Setting(lab, "rollout", prm) for lab, prm in variants]
    return out_
P.settings = settings
times = {}
orig_one = P.run_one
def run_one(robot, task, s, impl="solutions", keep=None):
    t0 = time.perf_counter(); r = orig_one(robot, task, s, impl, keep)
    key = robot.name + "|" + s.label; times[key] = times.get(key, 0.0) + time.perf_counter() - t0
    return r
P.run_one = run_one
t0 = time.perf_counter()
def prog(r, i, n):
    if i % 10 == 0: print(r, i, n, f"{time.perf_counter()-t0:.0f}s", {k: round(v) for k, v in times.items()}, flush=True)
rows = P.run_study([r for r in robots], lines, seed, prog, rollout=True)
json.dump({"rows": rows, "table": P.table(rows), "times": times, "wall": time.perf_counter() - t0}, open(out, "w"), default=str)
print("wall", time.perf_counter() - t0, times)
