# %% [markdown]
# # Lab book 1 — the pseudoinverse, the null space and PGV (steps ex01, ex02)
#
# *After K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sec. 1.2 and 2.2;
# equation numbers are the thesis'.*
#
# **How this lab book works.** You write your functions in `exercises/ex01_pinv.py` and
# `exercises/ex02_pgv.py`; this notebook imports them through `labkit.impl`, the same switch
# the command line (`labkit plan --impl exercises`) and the grader (`labkit grade`) use, and
# reloads them whenever you save the file. Run the cells from the top (*Run → Run All Cells*):
# where a step is not written yet the notebook stops in one line and says which functions are
# missing. Each part ends with a self-check: the practice checks of `labkit grade --step`, in the
# same words and points. The notebook is yours to play with; it is not submitted.

# %%
import numpy as np
import matplotlib.pyplot as plt

from labkit import labbook as lb
from labkit.model.robot import load

IMPL = lb.start()

# %% [markdown]
# ## 1. The weighted pseudoinverse and the null space (ex01)
#
# A robot is *redundant* for a task when it has more joints than the task has coordinates,
# n > m. The differential kinematics ẋ = J q̇ then has infinitely many solutions. The one of
# minimum weighted norm ½ q̇ᵀ W q̇ is q̇ = J#_W ẋ with the **weighted pseudoinverse**
#
# $$\mathbf{J}_{\mathbf{W}}^{\#} = \mathbf{W}^{-1} \mathbf{J}^T \left(\mathbf{J} \mathbf{W}^{-1} \mathbf{J}^T \right)^{-1} \qquad (1.12)$$
#
# and every other solution adds a motion in the **null space** of J, which moves the joints
# without moving the task point:
#
# $$\dot{\mathbf{q}} = \mathbf{J}_{\mathbf{W}}^{\#} \dot{\mathbf{x}} + (\mathbf{I} - \mathbf{J}_{\mathbf{W}}^{\#} \mathbf{J}) \dot{\mathbf{q}}_0 \qquad (1.13)$$
#
# We use the thesis' 3R planar arm (links of 0.5 m and 1 kg, n = 3, the task point's position
# in the plane, m = 2: one degree of redundancy).

# %%
robot = load("planar3r")
q = np.array([np.pi / 4, np.pi / 4, np.pi / 4])
J = robot.J(q)
M = robot.M(q)
ex01 = lb.step("ex01")
Jp = ex01.weighted_pinv(J)          # W = I: the Moore-Penrose pseudoinverse
JpM = ex01.weighted_pinv(J, M)      # W = M: the kinetic-energy metric
P = ex01.null_space_projector(J)
print("J J#      =", (np.round(J @ Jp, 12) + 0.0).tolist(), " (a right inverse: the identity)")
print("J J#_M    =", (np.round(J @ JpM, 12) + 0.0).tolist())
print("‖J P‖     =", f"{np.linalg.norm(J @ P):.1e}", " (P moves nothing the task sees)")
print("P² − P    =", f"{np.linalg.norm(P @ P - P):.1e}", " (a projector)")

# %% [markdown]
# **The null space at work: a self-motion.** Follow q̇ = (I − J#J) v for a constant v (and a
# small correction J#(x₀ − f(q)) against the drift of the Euler steps): the arm turns while its
# tip stays where it is.

# %%
x0 = robot.fk(q)
v = np.array([4.0, 0.0, 0.0])
qs, h = [q.copy()], 0.01
for _ in range(300):
    qk = qs[-1]
    Jk = robot.J(qk)
    qd = ex01.null_space_projector(Jk) @ v + ex01.weighted_pinv(Jk) @ (10.0 * (x0 - robot.fk(qk)))
    qs.append(qk + h * qd)
qs = np.array(qs)
drift = max(np.linalg.norm(robot.fk(qk) - x0) for qk in qs)
print(f"joint 1 turned by {qs[-1, 0] - qs[0, 0]:+.3f} rad; the tip moved at most {drift * 1000:.3f} mm")

from labkit.figures import ch2 as F2

fig, ax = plt.subplots(figsize=(5, 4))
F2.strobe(ax, robot, qs, n_frames=8, title="Self-motion: (I − J#J) v moves the arm, not its tip")
plt.show()

# %% [markdown]
# The same motion in 3-D (drag to orbit, scroll to zoom, the slider scrubs, ▶ plays):

# %%
t_self = np.arange(len(qs)) * h
lb.replay(robot, t_self, qs, caption="3R self-motion in the null space of J (1.13)",
          info={"tip drift [mm]": drift * 1000}, height=360)

# %% [markdown]
# ### Self-check: ex01
# The practice checks of `labkit grade --step ex01`, on the files as they are now:

# %%
lb.check("ex01");

# %% [markdown]
# ## 2. PGV: the projected gradient at the velocity level (ex02)
#
# Chapter 2 plans a motion along a given Cartesian path x(s), s ∈ [0, 1], in **two steps**
# (Fig. 2.2): a redundancy resolution turns x(s) into a joint path q(s), then TOPP finds the
# fastest timing s(t) along it under the torque bounds. The first step decides how fast the
# second can go. PGV writes (1.13) in the path parameter (' = d/ds) and descends an objective k
# in the null space:
#
# $$\mathbf{q}' = \mathbf{J}^\# \mathbf{x}' - \delta(\mathbf{I} - \mathbf{J}^\# \mathbf{J}) \nabla_{\mathbf{q}} k \qquad (2.12)$$
#
# With the dynamic manipulability ellipsoid ẍᵀ(MJ#)ᵀMJ#ẍ ≤ 1 (2.13), the objective measures
# the inertia the task point shows along the path's unit tangent t:
#
# $$k(\mathbf{q}) = \mathbf{t}^T (\mathbf{M}\mathbf{J}^\#)^T \mathbf{M}\mathbf{J}^\# \mathbf{t} \qquad (2.14)$$
#
# A smaller k means less torque for the same acceleration along the path, so TOPP can go faster.

# %%
ex02 = lb.step("ex02")

tvec = np.array([1.0, 0.0])
k = ex02.k_dyn(robot, q, tvec)
g = ex02.grad_k_dyn(robot, q, tvec)
print(f"k(q) = {k:.4f}, ∇k = {np.round(g, 4).tolist()}")
qp = ex02.pgv_qp(robot, q, np.array([0.3, 0.0]), tvec, 5.0)
print("q' =", np.round(qp, 4).tolist(), "  J q' =", (np.round(J @ qp, 12) + 0.0).tolist(), "(= x')")

# %% [markdown]
# Now the whole plan, on the thesis' 3R line (2.33) from q₀ = (π/4, π/4, π/4), under the
# torque bounds only (Table 2.1). `plan` calls your `pgv_qp` at every sample of s
# (Δs = 0.001), then TOPP. The thesis prints its δ per sample of s: δ = 0.005 per Δs is
# δ = 5 here.

# %%
from labkit import thesis
from labkit.ch2.plan import path_samples, plan
from labkit.errors import LabkitError

res = plan("planar3r", "line", "pgv", impl=IMPL, delta=5.0, fast=False)
rows = [{"method": "PGV", "δ": 5.0, "t_f [s] (ours)": res.tf,
         "t_f [s] (Table 2.1)": thesis.TABLE_2_1["rows"][1]["tf"],
         "joint path length [rad]": float(res.jpath.length), "max |τ|/τ_max": float(res.topp.max_tau_ratio)}]
lb.table(rows, caption="PGV on the 3R line of (2.33): ours beside the thesis'")

# %%
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
F2.phase_plane(a1, res.topp, title="Phase plane: the optimal ṡ*(s) under the MVC (Fig. 2.4)")
F2.strobe(a2, robot, res.jpath.q, path_xyz=path_samples(res.path), title="Stroboscopic view (Fig. 2.4)")
fig.tight_layout()
plt.show()

fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True)
F2.normalized(a1, a2, res.topp, robot, against="t", tau_scale=res.tau_scale, qd_scale=0.0)
a1.set_xlabel("")
fig.suptitle("Normalized joint velocities and torques against time (Fig. 2.5): one torque always at its bound")
fig.tight_layout()
plt.show()

# %% [markdown]
# The time-optimal motion, played at its real speed (use the speed menu to slow it down):

# %%
lb.replay(robot, res.topp.t, res.topp.q, path_xyz=path_samples(res.path, 100),
          caption=f"PGV δ = 5 on the 3R line: t_f = {res.tf:.4f} s", info={"t_f [s]": res.tf})

# %% [markdown]
# ### Self-check: ex02

# %%
lb.check("ex02");

# %% [markdown]
# ## Questions to explore
#
# 1. **Vary δ and watch t_f** (Fig. 2.11, left). The cell below plans PGV for a few δ. Where is
#    the best δ? What happens to the joint path length as δ grows, and why does the time go up
#    again past the best δ? labkit refuses δ < 0: what would that step do to k, and to the
#    time TOPP finds?
# 2. Replace t by the path's normal in `k_dyn` (a copy in the notebook is enough): which
#    direction of the ellipsoid matters for TOPP, and why?
# 3. Weighted pseudoinverse: with W = M, J#_M gives the q̇ of least kinetic energy. Plot
#    ‖q̇‖ of both along the self-motion above. Which one is smaller, and in which norm?

# %%
deltas = [0.0, 5.0] if lb.QUICK else [0.0, 1.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0]
sweep = []
for d in deltas:
    try:
        r = plan("planar3r", "line", "pgv", impl=IMPL, delta=d, fast=False)
        sweep.append({"δ": d, "t_f [s]": r.tf, "joint path length [rad]": float(r.jpath.length)})
    except LabkitError as e:  # a δ whose path leaves the workspace, or that TOPP cannot time, is a result too
        sweep.append({"δ": d, "t_f [s]": None, "joint path length [rad]": None, "why": str(e)[:80]})
fig, ax = plt.subplots(figsize=(6, 3.4))
ok = [s for s in sweep if s["t_f [s]"] is not None]
ax.plot([s["δ"] for s in ok], [s["t_f [s]"] for s in ok], "o-", color="#2ca02c")
ax.set_xlabel("δ")
ax.set_ylabel("t_f [s]")
ax.set_title("PGV: t_f against δ on the 3R line (cf. Fig. 2.11)")
plt.show()
lb.table(sweep)
