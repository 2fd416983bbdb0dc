# %% [markdown]
# # Lab book 2 — WPV, ACC and the phase plane (steps ex03, ex04)
#
# *After K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sec. 2.1-2.4;
# equation numbers are the thesis'.*
#
# Your functions live in `exercises/ex03_wpv.py` and `exercises/ex04_acc.py` (both use your
# `ex01_pinv.py`); this notebook imports them through `labkit.impl` and reloads them on every
# save. Run all cells from the top: a step that is not written yet stops the notebook in one
# line. The notebook is not submitted.

# %%
import numpy as np
import matplotlib.pyplot as plt

from labkit import labbook as lb
from labkit import methods, thesis
from labkit.ch2.plan import path_samples, plan
from labkit.errors import LabkitError
from labkit.figures import ch2 as F2
from labkit.model.robot import load

IMPL = lb.start()

# %% [markdown]
# ## 1. The phase plane: what TOPP does with a joint path
#
# Along a joint path q(s) the joint velocities and accelerations are q̇ = q'ṡ and
# q̈ = q's̈ + q''ṡ² (2.2), so the dynamics become τ = a(s)s̈ + b(s)ṡ² + g(s) (2.4), linear in
# s̈ and ṡ². Each torque bound then allows s̈ only in an interval α(s, ṡ) ≤ s̈ ≤ β(s, ṡ) (2.5),
# which is empty above the **maximum velocity curve** (MVC, (2.6)). TOPP integrates the fastest
# profile ṡ*(s) that stays under it: bang-bang in s̈, touching the MVC at its switch points.
# A redundancy method changes q(s), and so the MVC: that is the whole game of Chapter 2.
#
# ## 2. WPV: weighting by the torque-normalized inertia (ex03)
#
# Instead of a null-space term, WPV changes the metric of the pseudoinverse
#
# $$\mathbf{q}' = \mathbf{J}_{\mathbf{Q}}^{\#} \mathbf{x}' \qquad (2.15)$$
#
# with the inertia normalized by the torque bounds, L = diag(τ₁max … τₙmax),
#
# $$\mathbf{Q} = (\mathbf{L}^{-1} \mathbf{M})^T \mathbf{L}^{-1} \mathbf{M} > 0 \qquad (2.16)$$
#
# so the joints with a large inertia-to-torque ratio move less, and a parameter γ ≥ 0 blends
# from the plain pseudoinverse (γ = 0) to (2.15) (γ = 1) and beyond:
#
# $$\mathbf{Q}_{\gamma} = \exp(\gamma \ln \mathbf{Q}) \qquad (2.17)$$
#
# The thesis' numbers come from MATLAB's element-wise `Q.^γ`, not the matrix power; both
# readings are `mode="matrix"` (labkit's default, (2.17) as written) and `mode="elementwise"`.

# %%
robot = load("planar3r")
q = np.array([np.pi / 4, np.pi / 4, np.pi / 4])
ex03 = lb.step("ex03")
Q = ex03.torque_weight(robot.M(q), robot.tau_max)
print("eigenvalues of Q:", np.round(np.linalg.eigvalsh(Q), 6).tolist())
for g in (0.0, 0.5, 1.0):
    Qg = ex03.q_gamma(Q, g)
    print(f"γ = {g}: eigenvalues of Q_γ = {np.round(np.linalg.eigvalsh(Qg), 6).tolist()}")
half = ex03.q_gamma(Q, 0.5)
print("Q_0.5 Q_0.5 = Q:", np.allclose(half @ half, Q), " (a matrix power: the exponents add)")
print("Q.^0.5 squared = Q:", np.allclose(ex03.q_gamma(Q, 0.5, mode="elementwise") @ ex03.q_gamma(Q, 0.5, mode="elementwise"), Q),
      " (element-wise: they do not)")

# %% [markdown]
# WPV on the thesis' 3R line (2.33), γ = 1.3 as in Table 2.1, under both readings of (2.17):

# %%
wpv = {mode: plan("planar3r", "line", "wpv", impl=IMPL, gamma=1.3, gamma_mode=mode, fast=False)
       for mode in ("matrix", "elementwise")}
for mode, r in wpv.items():
    print(f"WPV γ = 1.3, {mode:11s}: t_f = {r.tf:.4f} s, joint path {float(r.jpath.length):.3f} rad")
print(f"Table 2.1 prints t_f = {thesis.TABLE_2_1['rows'][2]['tf']} s")

# %% [markdown]
# ### Self-check: ex03

# %%
lb.check("ex03");

# %% [markdown]
# ## 3. ACC: redundancy at the pseudo-acceleration level (ex04)
#
# ACC differentiates x' = Jq' once more, x'' = Jq'' + J'q' (2.18), and resolves the
# pseudo-acceleration with the weight Q_γ, a null-space term q₀'' and a PD term that keeps the
# integrated path on x(s) (e = x − f(q), e' = x' − Jq', (2.26)):
#
# $$\mathbf{q}'' = \mathbf{J}_{Q_\gamma}^\# (\mathbf{x}'' - \mathbf{J}'\mathbf{q}' + \mathbf{K}_d\mathbf{e}' + \mathbf{K}_p\mathbf{e}) + (\mathbf{I} - \mathbf{J}_{Q_\gamma}^\# \mathbf{J}) \mathbf{q}_0'' \qquad (2.28)$$
#
# The null-space term descends the norm of the normalized torque along the tangent t, with a
# damping D on the pseudo-velocity that keeps the joint path from wandering:
#
# $$k_1(\mathbf{q}) = \mathbf{t}^T \mathbf{J}_{\mathbf{Q}_\gamma}^{\#T} \mathbf{Q} \mathbf{J}_{\mathbf{Q}_\gamma}^\# \mathbf{t} \quad (2.23) \qquad \mathbf{q}_0'' = -\delta_1 \nabla_{\mathbf{q}} k_1 - \mathbf{D} \mathbf{q}' \quad (2.24)$$
#
# and its gain is bounded by the size of the task term,
#
# $$0 \leq \delta_1 \leq \min \left\{ \delta_2 \frac{\|\mathbf{J}_{\mathbf{Q}_\gamma}^\# (\mathbf{x}'' - \mathbf{J}' \mathbf{q}')\|}{\|(\mathbf{I} - \mathbf{J}_{\mathbf{Q}_\gamma}^\# \mathbf{J}) \nabla_{\mathbf{q}} k_1\|}, \delta_{1,\max} \right\} \qquad (2.25)$$
#
# A second-order scheme needs a start q'(0) too: q'(0) = J#(q₀)x'(0) − δ(I − J#J)∇k₁ (2.30);
# and q₀ itself can be chosen by a preliminary null-space flow in time (2.29).

# %%
ex04 = lb.step("ex04")

tvec = np.array([1.0, 0.0])
print(f"k1(q) = {ex04.k1(robot, q, tvec, 0.8):.4f},  ∇k1 = {np.round(ex04.grad_k1(robot, q, tvec, 0.8), 4).tolist()}")
print("δ1 bound with δ2 = 0:", ex04.delta1_bound(np.ones(3), np.ones(3), 0.0, 100.0),
      "; with ∇k1 = 0:", ex04.delta1_bound(np.ones(3), np.zeros(3), 0.1, 100.0))

acc = {mode: plan("planar3r", "line", "acc", impl=IMPL, gamma_mode=mode, fast=False)
       for mode in ("matrix", "elementwise")}
pgv0 = plan("planar3r", "line", "pgv", impl=IMPL, delta=0.0, fast=False)
pgv5 = plan("planar3r", "line", "pgv", impl=IMPL, delta=5.0, fast=False)

# %% [markdown]
# **Table 2.1, ours beside the thesis'.** Each method with the thesis' best parameters on the
# 3R line, torque bounds only. The element-wise reading of (2.17) is the one the thesis' times
# come from.

# %%
T21 = [r["tf"] for r in thesis.TABLE_2_1["rows"]]
rows = [
    {"method": "PGV", "parameters": "δ = 0", "ours [s]": pgv0.tf, "thesis [s]": T21[0]},
    {"method": "PGV", "parameters": "δ = 5", "ours [s]": pgv5.tf, "thesis [s]": T21[1]},
    {"method": "WPV", "parameters": "γ = 1.3, Q.^γ", "ours [s]": wpv["elementwise"].tf, "thesis [s]": T21[2]},
    {"method": "WPV", "parameters": "γ = 1.3, exp(γ ln Q)", "ours [s]": wpv["matrix"].tf, "thesis [s]": None},
    {"method": "ACC", "parameters": "γ = 0.8, δ2 = 0.1, δ1max = 100, D = 0.5 I, Q.^γ",
     "ours [s]": acc["elementwise"].tf, "thesis [s]": T21[3]},
    {"method": "ACC", "parameters": "the same, exp(γ ln Q)", "ours [s]": acc["matrix"].tf, "thesis [s]": None},
]
for r in rows:
    r["differs [%]"] = None if r["thesis [s]"] is None else round(100 * (r["ours [s]"] / r["thesis [s]"] - 1), 2)
lb.table(rows, caption="t_f* on the 3R line (2.33): ours (your code) beside Table 2.1")

# %% [markdown]
# **The phase planes and the arm (Fig. 2.4).** Each method's optimal profile ṡ*(s), and the
# joint paths they follow: the higher the profile, the faster the motion, and the area under
# 1/ṡ*(s) is t_f. Which part of the path does each method lose its time on?

# %%
runs = [(methods.get("pgv"), pgv5), (methods.get("wpv"), wpv["elementwise"]), (methods.get("acc"), acc["elementwise"])]
fig = plt.figure(figsize=(12, 7.2))
ax = fig.add_subplot(2, 1, 1)
F2.profiles(ax, runs, title="Optimal profiles ṡ*(s) of the three methods on the 3R line (cf. Fig. 2.4 d-f)")
for i, (m, r) in enumerate(runs):
    a = fig.add_subplot(2, 3, 4 + i)
    F2.strobe(a, robot, r.jpath.q, path_xyz=path_samples(r.path), n_frames=8, title=f"{m.label}: t_f = {r.tf:.4f} s")
    a.legend().remove()
fig.tight_layout()
plt.show()

# %%
best = acc["elementwise"]
fig, ax = plt.subplots(figsize=(8, 3.8))
F2.phase_plane(ax, best.topp, title="ACC: the optimal profile and the torque MVC (cf. Fig. 2.4 f)")
plt.show()
fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True)
F2.normalized(a1, a2, best.topp, robot, against="t", tau_scale=best.tau_scale, qd_scale=0.0)
a1.set_xlabel("")
fig.suptitle("ACC: normalized joint velocities and torques against time (cf. Fig. 2.5)")
fig.tight_layout()
plt.show()

# %% [markdown]
# The ACC motion at its real speed (compare it with PGV's in lab book 1):

# %%
lb.replay(robot, best.topp.t, best.topp.q, path_xyz=path_samples(best.path, 100),
          caption=f"ACC on the 3R line (Q.^γ): t_f = {best.tf:.4f} s", info={"t_f [s]": best.tf})

# %% [markdown]
# **A spatial arm: the UR10 line of Table 2.5** (0.75 m, torque and velocity bounds). Our UR10
# model and path placement are not the thesis' (docs/results.md says what differs), and with
# the thesis' parameters the times and even the order of the methods differ; question 4 below
# asks what a fair tuning changes.

# %%
ur10 = load("ur10")
T25 = thesis.TABLE_2_5["line"]
ur = {m: plan("ur10", "line", m, impl=IMPL, fast=False) for m in ("pgv", "wpv", "acc")}
lb.table([{"method": methods.get(m).label, "parameters": str(T25[m][0]), "ours [s]": r.tf, "thesis [s]": T25[m][1],
           "max |q̇|/q̇_max": float(r.topp.max_qd_ratio)} for m, r in ur.items()],
         caption="UR10 line: ours beside Table 2.5")

# %%
fastest = min(ur.values(), key=lambda r: r.tf)
lb.replay(ur10, fastest.topp.t, fastest.topp.q, path_xyz=path_samples(fastest.path, 100),
          caption=f"UR10 line, the fastest here: {fastest.method_record.label}, t_f = {fastest.tf:.4f} s",
          info={"t_f [s]": fastest.tf})

# %% [markdown]
# ### Self-check: ex04

# %%
lb.check("ex04");

# %% [markdown]
# ## Questions to explore
#
# 1. **Vary γ and watch t_f** (Fig. 2.11, right): the cell below sweeps WPV's γ under both
#    readings of (2.17). Where does each reading have its best γ? Why can the element-wise
#    reading fail for some γ (a weight must be positive definite)?
# 2. ACC's null-space damping D: set `null_damping=0.0` and then `null_damping=50.0` in `plan(..., "acc", ...)`.
#    What happens to the joint path length (`res.jpath.length`) and to t_f? Read the text after
#    (2.24) again.
# 3. The start: `plan(..., "acc", auto_q0=True)` runs your `initial_configuration` (2.29) to
#    choose q₀. Is the motion from that q₀ faster than from (π/4, π/4, π/4)?
# 4. On the UR10, tune every method alike (`labkit reproduce table-2.5 --tuned --quick`, or
#    `labkit tune` on one method): is ACC still the slowest once each method has its best
#    parameters on *this* model?

# %%
gammas = [0.0, 1.0] if lb.QUICK else [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0]
fig, ax = plt.subplots(figsize=(6.5, 3.4))
for mode, style in (("matrix", "o-"), ("elementwise", "s--")):
    tfs = []
    for g in gammas:
        try:
            tfs.append(plan("planar3r", "line", "wpv", impl=IMPL, gamma=g, gamma_mode=mode, fast=False).tf)
        except LabkitError:  # a γ without a positive definite weight, or a path that leaves the workspace
            tfs.append(np.nan)
    ax.plot(gammas, tfs, style, label=f"mode = {mode}")
ax.set_xlabel("γ")
ax.set_ylabel("t_f [s]")
ax.set_title("WPV: t_f against γ on the 3R line (cf. Fig. 2.11)")
ax.legend()
plt.show()
