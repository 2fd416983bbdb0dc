# %% [markdown]
# # Lab book 3 — the global optimum and the comparison procedure of Fig. 2.3 (Chapter 2, steps ex01-ex04)
#
# *After K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sec. 2.3-2.4;
# equation numbers are the thesis'.*
#
# Lab books 1 and 2 timed each method on a path *given* to it. But how far is a two-step method
# from the fastest motion the arm could make at all? This notebook runs the thesis' fair
# comparison on your PGV, WPV and ACC (`exercises/ex01`-`ex04`, imported through `labkit.impl`).
# The first part needs none of your code; the notebook stops in one line where it needs a step
# that is not written yet. It is not submitted.

# %%
import numpy as np
import matplotlib.pyplot as plt

from labkit import labbook as lb
from labkit.model.robot import load

IMPL = lb.start()
robot = load("planar3r")

# %% [markdown]
# ## 1. The global minimum-time motion (2.31)
#
# With the state χ = (q, q̇) and the torques as the control u = τ, the fastest point-to-point
# motion solves
#
# $$\min_{\boldsymbol\tau} \int_0^{t_f} 1 \, dt = t_f \quad \text{s.t.} \quad \boldsymbol{\tau} = \mathbf{M}\ddot{\mathbf{q}} + \mathbf{n},\;\; \mathbf{q}_{min} \leq \mathbf{q} \leq \mathbf{q}_{max},\;\; \dot{\mathbf{q}}_{min} \leq \dot{\mathbf{q}} \leq \dot{\mathbf{q}}_{max},\;\; \boldsymbol{\tau}_{min} \leq \boldsymbol{\tau} \leq \boldsymbol{\tau}_{max} \qquad (2.31)$$
#
# from q₀ at rest to rest at a final configuration whose task point is x_f:
#
# $$\mathbf{C}(t_f, \boldsymbol{\chi}_f) = \mathbf{f}(\mathbf{q}(t_f)) - \mathbf{x}_f = \mathbf{0} \qquad (2.32)$$
#
# labkit solves it by direct collocation (CasADi and IPOPT; `labkit/ch2/collocation`). No path
# is given: the optimum chooses its own. Here is Task 1 of Table 2.2 on the 3R arm (±20 Nm,
# ±10 rad/s).

# %%
from labkit.ch2 import collocation as C
from labkit.study.compare import SETTINGS, thesis_task

settings = SETTINGS["quick" if lb.QUICK else "full"]
task = thesis_task("1")
opt = C.min_time_ptp(robot, task["q0"], xf=task["xf"], N=settings["N"], scheme=settings["scheme"])
print(f"collocation ({settings['N']} intervals, {opt.scheme}): t_f* = {opt.tf:.4f} s, "
      f"{opt.status}; Table 2.3 prints {task['tf']['collocation']} s")

fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
from labkit.figures import ch2 as F2

F2.strobe(a1, robot, opt.q, n_frames=8, title="The optimum q*(t): it picks its own Cartesian path")
a1.plot(*task["xf"], "o", color="#9400d3", ms=7)
for i in range(robot.dof):
    a2.plot(opt.t, opt.tau[:, i] / opt.tau_bound[i], label=f"joint {i + 1}")
a2.set_xlabel("t [s]")
a2.set_ylabel("τ_i / τ_i,max")
a2.set_title("Its torques: one bound active at every instant")
a2.legend(fontsize=8)
fig.tight_layout()
plt.show()

lb.replay(robot, opt.t, opt.q, caption=f"the global optimum of Task 1: t_f* = {opt.tf:.4f} s",
          info={"t_f* [s]": opt.tf}, height=380)

# %% [markdown]
# ## 2. The procedure of Fig. 2.3
#
# 1. solve (2.31) from q₀ to x_f: the optimum q*(t) and t_f*;
# 2. take the optimum's Cartesian path, a spline through f(q*(t_k)), as x(s);
# 3. give that path to each two-step method, from the same q₀, under the same bounds;
# 4. compare each t_f with t_f*. A two-step method can only be slower; the question is by how
#    much, and the answer is a fair ranking of the methods.
#
# `labkit.study.compare.compare` runs the whole procedure, with your code for the methods
# (`impl=IMPL`) and the thesis' parameters of Table 2.3. It needs ex01-ex04:

# %%
from labkit.study.compare import compare

tasks = ["1"] if lb.QUICK else ["1", "2", "3"]
results = {}
for s in ("ex02", "ex03", "ex04"):
    lb.step(s)
for name in tasks:
    tk = thesis_task(name)
    results[name] = compare("planar3r", q0=tk["q0"], xf=tk["xf"], params=tk["params"], impl=IMPL, **settings)
rows = []
for name, cmp in results.items():
    tk = thesis_task(name)
    rows.append({"task": name, "method": "optimum (2.31)", "ours t_f [s]": cmp.colloc.tf,
                 "thesis t_f [s]": tk["tf"]["collocation"], "ours over optimum [%]": 0.0, "thesis over optimum [%]": 0.0,
                 "held back by": ""})
    for r, run in zip(cmp.rows(), cmp.runs):
        th = tk["tf"][run.method]
        rows.append({"task": name, "method": r["method"], "ours t_f [s]": r["tf"], "thesis t_f [s]": th,
                     "ours over optimum [%]": None if r["tf"] is None else round(r["over_optimum_%"], 1),
                     "thesis over optimum [%]": round(100 * (th / tk["tf"]["collocation"] - 1), 1),
                     "held back by": r["held_by"]})
lb.table(rows, caption="Table 2.3, ours (your PGV, WPV, ACC) beside the thesis'")

# %% [markdown]
# Ours differ from the thesis' most where its parameters were found on its own model with the
# element-wise reading of (2.17) (docs/results.md names the cause of every difference);
# questions 1 and 2 below take both apart.
#
# The optimum and each method on the optimum's path (cf. Fig. 2.8), and their profiles ṡ*(s):

# %%
from labkit.figures import compare as FC

cmp = results["1"]
lb.png(FC.save_strobes, cmp)

# %%
lb.png(FC.save_profiles, cmp)

# %%
best = min((run for run in cmp.runs if run.result is not None), key=lambda run: run.tf)
lb.replay(robot, best.result.topp.t, best.result.topp.q, path_xyz=[cmp.path.x(s) for s in np.linspace(0, 1, 100)],
          caption=f"Task 1, the fastest method here on the optimum's path: {best.record.label}, t_f = {best.tf:.4f} s",
          info={"t_f [s]": best.tf, "t_f* [s]": cmp.colloc.tf}, height=380)

# %% [markdown]
# ### Self-check: Chapter 2 (ex01-ex04)
# The practice checks of every Chapter 2 step, as `labkit grade --step ex01,ex02,ex03,ex04`:

# %%
lb.check("ex01,ex02,ex03,ex04");

# %% [markdown]
# ## Questions to explore
#
# 1. The thesis' ACC times come from the element-wise reading Q.^γ of (2.17). Add
#    `"gamma_mode": "elementwise"` to the ACC parameters of Task 1
#    (`params={**task["params"], "acc": {**task["params"]["acc"], "gamma_mode": "elementwise"}}`)
#    and run `compare` again: does ACC come closer to the optimum?
# 2. `compare(..., tune=True, budget=30)` tunes every method alike on the optimum's path.
#    Does the ranking of Table 2.3 survive a fair tuning?
# 3. Task 3 goes from (π/4, π/4, π/4) to (0, −1): which bound holds each method back
#    (the "held back by" column), and why can't a better null-space objective help there?
# 4. The collocation's grid: solve (2.31) with N = 20, 50, 100. How much does t_f* change, and
#    why is TOPP on the optimum's own joint path slightly slower (`cmp.notes`)?
# 5. Joint 3's torque chatters from knot to knot while joints 1 and 2 sit on their bounds: solve
#    again with `scheme="hermite-simpson"`. Is the chatter in the motion or in the transcription?
