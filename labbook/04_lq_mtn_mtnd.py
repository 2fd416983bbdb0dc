# %% [markdown]
# # Lab book 4 — the LQ problem, MTN and MTND (steps ex05, ex06, ex07)
#
# *After K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sec. 3.1-3.5;
# equation numbers are the thesis'.*
#
# Chapter 3 moves from planning to **control**: at every sample t_k of a closed loop the
# controller reads (q_k, q̇_k), chooses the joint accelerations that realize the Cartesian task
# with the least torque, and applies τ_k = M_k q̈_k + n_k. Your functions live in
# `exercises/ex05_lq.py`, `ex06_mtn.py` and `ex07_mtnd.py`; this notebook runs them through
# `labkit.impl` (reloaded on every save) on a PyBullet plant. A step not written yet stops the
# notebook in one line. It is not submitted.

# %%
import numpy as np
import matplotlib.pyplot as plt

from labkit import labbook as lb
from labkit import thesis
from labkit.ch3.loop import simulate
from labkit.ch3.metrics import summary
from labkit.figures import ch3 as F3
from labkit.model.robot import load

IMPL = lb.start()

# %% [markdown]
# ## 1. One LQ problem for every method (ex05)
#
# Every torque optimizer of the chapter is an instance of
#
# $$\min_{\ddot{\mathbf{q}}} H = \tfrac{1}{2} \ddot{\mathbf{q}}^{T} \mathbf{Q} \ddot{\mathbf{q}} + \mathbf{r}^T \ddot{\mathbf{q}} + s \quad \text{s.t.} \quad \mathbf{A} \ddot{\mathbf{q}} = \mathbf{b} \qquad (3.1)$$
#
# with Q positive definite and A of full row rank. The Lagrangian L = H + λᵀ(Aq̈ − b) (3.2)
# gives Qq̈ + r + Aᵀλ = 0 (3.3) and Aq̈ = b (3.4), hence the closed form
#
# $$\ddot{\mathbf{q}}^* = \mathbf{A}_Q^\# (\mathbf{b} + \mathbf{A} \mathbf{Q}^{-1} \mathbf{r}) - \mathbf{Q}^{-1} \mathbf{r}, \qquad \mathbf{A}_Q^\# = \mathbf{Q}^{-1} \mathbf{A}^T \left(\mathbf{A} \mathbf{Q}^{-1} \mathbf{A}^T\right)^{-1} \qquad (3.8)$$
#
# or, split into a task part and a null-space part,
# q̈* = A#_Q b − (I − A#_Q A) Q⁻¹ r (3.9).

# %%
ex05 = lb.step("ex05")

rng = np.random.default_rng(7)
n, m = 4, 2
G = rng.standard_normal((n, n))
Q = G @ G.T + n * np.eye(n)
r, A, b = rng.standard_normal(n), rng.standard_normal((m, n)), rng.standard_normal(m)
x = ex05.lq_solve(Q, r, A, b)
# the KKT system (3.3)-(3.4) solved as one linear system: the same minimizer
kkt = np.linalg.solve(np.block([[Q, A.T], [A, np.zeros((m, m))]]), np.concatenate([-r, b]))[:n]
print("A q̈* − b          :", f"{np.linalg.norm(A @ x - b):.1e}")
print("q̈* − KKT solution  :", f"{np.linalg.norm(x - kkt):.1e}")
H = lambda z: 0.5 * z @ Q @ z + r @ z
N = np.linalg.svd(A)[2][m:].T  # a basis of the null space of A: every feasible point is q̈* + N y
worse = min(H(x + N @ rng.standard_normal(n - m)) - H(x) for _ in range(1000))
print("H(feasible) − H(q̈*) ≥", f"{worse:.3g}", "over 1000 random feasible points: q̈* is the minimum")

# %% [markdown]
# ### Self-check: ex05

# %%
lb.check("ex05");

# %% [markdown]
# ## 2. MTN: the minimum torque norm at each instant (ex06)
#
# $$\min_{\ddot{\mathbf{q}}_k} \tfrac{1}{2} \|\boldsymbol{\tau}_k\|^2 \quad \text{s.t.} \quad \boldsymbol{\tau}_k = \mathbf{M}_k \ddot{\mathbf{q}}_k + \mathbf{n}_k, \;\; \ddot{\mathbf{x}}_k = \mathbf{J}_k \ddot{\mathbf{q}}_k + \mathbf{h}_k \qquad (3.10)$$
#
# is (3.1) with Q = M_k², r = M_k n_k, A = J_k, b = ẍ_k − h_k (3.11), and a PD term on the task
# error keeps the arm on the path:
#
# $$\mathbf{b} = \ddot{\mathbf{x}}_{d,k} + \mathbf{K}_d (\dot{\mathbf{x}}_{d,k} - \dot{\mathbf{x}}_k) + \mathbf{K}_p (\mathbf{x}_{d,k} - \mathbf{x}_k) - \mathbf{h}_k \qquad (3.12)$$
#
# The thesis runs it on Hollerbach and Suh's 3R arm (links of 1 m and 10 kg) along a short and a
# long line with a bang-bang timing law, T_s = 1 ms. MTN is known to be *locally* optimal and
# *globally* unstable: on the long path the joint velocities grow and the torque blows up near
# the end (Fig. 3.3).

# %%
robot = load("planar3r-hs")
runs = {}
ex06 = lb.step("ex06")
for path in ("short", "long"):
    runs["mtn", path] = simulate(robot, path, "mtn", impl=IMPL, compiled=False)
    s = summary(runs["mtn", path])
    print(f"MTN, {path} path: t_f = {s['t_end']:.3f} s, mean ‖τ‖ = {s['mean_tau_norm']:.1f} Nm, peak ‖τ‖ = "
          f"{s['peak_tau_norm']:.4g} Nm, ‖q̇‖ at the end = {s['final_qd_norm']:.3g} rad/s ({runs['mtn', path].status})")

from labkit.ch3.metrics import norms

fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
for path, style in (("short", "--"), ("long", "-")):
    run = runs["mtn", path]
    a1.semilogy(run.t, norms(run.qd), style, color="#d62728", label=f"MTN, {path} path")
    a2.semilogy(run.t, norms(run.tau), style, color="#d62728", label=f"MTN, {path} path")
a1.set_ylabel("‖q̇‖ [rad/s]")
a2.set_ylabel("‖τ‖ [Nm]")
a2.set_xlabel("t [s]")
a1.legend(fontsize=8)
a1.set_title("MTN on the short and the long path: the long one ends in a torque peak (cf. Figs. 3.2-3.3)", fontsize=10)
fig.tight_layout()
plt.show()

# %% [markdown]
# The long path in 3-D: watch the arm whip at the end.

# %%
mtn = runs["mtn", "long"]
lb.replay(robot, mtn.t, mtn.q, path_xyz=mtn.x_d[::20], caption="MTN on the 3R long path",
          info={"peak ‖τ‖ [Nm]": summary(mtn)["peak_tau_norm"]}, height=380)

# %% [markdown]
# ### Self-check: ex06

# %%
lb.check("ex06");

# %% [markdown]
# ## 3. MTND: MTN with damping (ex07)
#
# Instead of pulling the torque towards zero, pull it towards a torque that works against the
# joint velocity, minus D times the generalized momentum:
#
# $$\boldsymbol{\tau}_{D_k} = -\mathbf{D}_k \mathbf{M}_k \dot{\mathbf{q}}_k \quad (3.23) \qquad H_3 = \tfrac{1}{2} \|\boldsymbol{\tau}_k - \boldsymbol{\tau}_{D_k}\|^2 = \tfrac{1}{2} \|\mathbf{M}_k \ddot{\mathbf{q}}_k + (\mathbf{S}_k + \mathbf{D}_k \mathbf{M}_k) \dot{\mathbf{q}}_k + \mathbf{g}_k\|^2 \quad (3.25)$$
#
# Only r changes: r = M_k((S_k + D_k M_k) q̇_k + g_k) (3.26). The damping acts in the null
# space of J, where MTN let the self-motion grow.

# %%
ex07 = lb.step("ex07")

runs["mtnd", "long"] = simulate(robot, "long", "mtnd", impl=IMPL, compiled=False)
pair = [runs["mtn", "long"], runs["mtnd", "long"]]
fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
F3.norms_over_time(a1, a2, pair, title="MTN and MTND (D = 10 I) on the long path (cf. Fig. 3.3)")
fig.tight_layout()
plt.show()

claims = thesis.CH3_3R_CLAIMS
rows = []
for run in pair:
    s = summary(run)
    rows.append({"method": run.record.label, "mean ‖τ‖ [Nm]": s["mean_tau_norm"], "peak ‖τ‖ [Nm]": s["peak_tau_norm"],
                 "peak 2nd half / 1st half": s["peak_ratio_2nd_1st_half"], "‖q̇‖ at the end [rad/s]": s["final_qd_norm"],
                 "max task error [m]": s["max_task_error"],
                 "the thesis says": "late torque peak" if run.method == claims["late_peak"]
                 else "no late peak, ends at rest" if run.method in claims["end_at_rest"] else ""})
lb.table(rows, caption="The 3R long path: ours (your code) beside what Sec. 3.5 says")

# %%
F3.strobe_figure(robot, pair, title="Stroboscopic views on the long path (cf. Fig. 3.1)")
plt.show()

# %% [markdown]
# MTND, with MTN as a translucent ghost on the same clock:

# %%
mtnd = runs["mtnd", "long"]
ghost = mtn.q if mtn.q.shape == mtnd.q.shape else None  # a diverged MTN run is shorter
lb.replay(robot, mtnd.t, mtnd.q, ref_q=ghost, path_xyz=mtnd.x_d[::20],
          caption="MTND on the 3R long path (ghost: MTN)", info={"peak ‖τ‖ [Nm]": summary(mtnd)["peak_tau_norm"]},
          height=380)

# %% [markdown]
# ### Self-check: ex07

# %%
lb.check("ex07");

# %% [markdown]
# ## Questions to explore
#
# 1. **Vary the damping D** (`simulate(..., "mtnd", damping=d)`): the cell below tries a few d.
#    How do the mean torque and the final joint velocity trade off? What does D = 0 give, and why
#    exactly that (compare (3.11) and (3.26))?
# 2. The PD gains of (3.12): run MTN with `kp=0.0, kd=0.0` on the short path. How large is the
#    task error now, and where does it come from?
# 3. MTN's instability is in the null space: plot the self-motion velocity (I − J#J) q̇ along
#    the long run (`robot.J(q)` and your `weighted_pinv` from ex01). When does it start to grow?

# %%
ds = [0.0, 10.0] if lb.QUICK else [0.0, 1.0, 3.0, 10.0, 30.0, 100.0]
sweep = []
for d in ds:
    s = summary(simulate(robot, "long", "mtnd", impl=IMPL, damping=d, compiled=False))
    sweep.append({"D = d·I": d, "mean ‖τ‖ [Nm]": s["mean_tau_norm"], "peak ‖τ‖ [Nm]": s["peak_tau_norm"],
                  "‖q̇‖ at the end [rad/s]": s["final_qd_norm"], "completed": s["completed"]})
lb.table(sweep, caption="MTND on the 3R long path against the damping")
