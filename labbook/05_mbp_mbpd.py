# %% [markdown]
# # Lab book 5 — the preview methods MBP and MBPD (steps ex08, ex09)
#
# *After K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sec. 3.3-3.5;
# equation numbers are the thesis'.*
#
# MTN looks at the current instant only and pays for it later. The model-based preview looks
# one window T ahead and chooses the current accelerations together with those of the preview
# instant. Your functions live in `exercises/ex08_mbp.py` and `ex09_mbpd.py` (and run on your
# ex05-ex07); this notebook runs them through `labkit.impl` on a PyBullet plant. A step not
# written yet stops the notebook in one line. It is not submitted.

# %%
import matplotlib.pyplot as plt

from labkit import labbook as lb
from labkit import thesis
from labkit.ch3.loop import simulate
from labkit.ch3.metrics import summary
from labkit.figures import ch3 as F3
from labkit.model.robot import load

IMPL = lb.start()

# %% [markdown]
# ## 1. MBP: a model-based preview (ex08)
#
# With a constant acceleration over the window, $\dot{\mathbf q}_{k+1} = \dot{\mathbf q}_k + \ddot{\mathbf q}_k T$
# and $\mathbf q_{k+1} \approx \mathbf q_k + \dot{\mathbf q}_k T$ (3.13). The dynamic terms at the preview
# instant are evaluated at $\mathbf q_k + \dot{\mathbf q}_k T$, the "k+" quantities $\mathbf M_{k+}$,
# $\mathbf S_{k+}$, $\mathbf g_{k+}$, $\mathbf J_{k+}$ and
# $\mathbf h_{k+} = (\mathbf J_{k+} - \mathbf J_k) \dot{\mathbf q}_k / T$ (3.15)-(3.16), which keeps the
# problem linear-quadratic in both unknowns:
#
# $$\min_{\ddot{\mathbf{q}}_k, \ddot{\mathbf{q}}_{k+1}} \tfrac{1}{2} (\omega_k \|\boldsymbol{\tau}_k\|^2 + \omega_{k+1} \|\boldsymbol{\tau}_{k+1}\|^2) \;\; \text{s.t.} \;\; \begin{aligned} \boldsymbol{\tau}_k &= \mathbf{M}_k \ddot{\mathbf{q}}_k + \mathbf{n}_k, & \ddot{\mathbf{x}}_k &= \mathbf{J}_k \ddot{\mathbf{q}}_k + \mathbf{h}_k, \\ \boldsymbol{\tau}_{k+1} &= \mathbf{M}_{k+} \ddot{\mathbf{q}}_{k+1} + \mathbf{S}_{k+} (\dot{\mathbf{q}}_k + T \ddot{\mathbf{q}}_k) + \mathbf{g}_{k+}, & \ddot{\mathbf{x}}_{k+1} &= \mathbf{J}_{k+} \ddot{\mathbf{q}}_{k+1} + (\mathbf{J}_{k+} - \mathbf{J}_k) \ddot{\mathbf{q}}_k + \mathbf{h}_{k+} \end{aligned} \qquad (3.17)$$
#
# In $\mathbf z = (\ddot{\mathbf q}_k, \ddot{\mathbf q}_{k+1})$ this is (3.1) with 2n unknowns, Q and r of (3.19) and
#
# $$\mathbf{A} = \begin{pmatrix} \mathbf{J}_k & \mathbf{0} \\ \mathbf{J}_{k+} - \mathbf{J}_k & \mathbf{J}_{k+} \end{pmatrix}, \quad \mathbf{b} = \begin{pmatrix} \ddot{\mathbf{x}}_k - \mathbf{h}_k \\ \ddot{\mathbf{x}}_{k+1} - \mathbf{h}_{k+} \end{pmatrix} \qquad (3.21)$$
#
# Only $\ddot{\mathbf q}_k$ is applied; the PD term (3.12) enters $\ddot{\mathbf x}_k$, the preview
# instant keeps the desired $\ddot{\mathbf x}_{d,k+1}$.

# %%
robot = load("planar3r-hs")
ex08 = lb.step("ex08")
runs = {m: simulate(robot, "long", m, impl=IMPL, compiled=False) for m in ("mtn", "mtnd", "mbp")}
fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
F3.norms_over_time(a1, a2, list(runs.values()), title="MTN, MTND and MBP (T = 0.1 s) on the 3R long path (cf. Fig. 3.3)")
fig.tight_layout()
plt.show()

# %% [markdown]
# **How long a preview?** (Fig. 3.4) With T = T_s the preview sees nothing new and MBP behaves
# like MTN; the thesis finds T ∈ [0.1, 0.9] s similarly good and the peaks back at T = 1 s.

# %%
fig34 = thesis.FIG_3_4
windows = [fig34["like_mtn"], 0.5] if lb.QUICK else [fig34["like_mtn"], 0.01, 0.05, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0]
sweep = [runs["mtn"]] + [simulate(robot, "long", "mbp", impl=IMPL, preview=T, compiled=False) for T in windows]
F3.preview_sweep_figure(sweep, title="MBP on the 3R long path against the preview window T (cf. Fig. 3.4)")
plt.show()

# %% [markdown]
# ### Self-check: ex08

# %%
lb.check("ex08");

# %% [markdown]
# ## 2. MBPD: the preview with damping (ex09)
#
# The damping target of MTND at both instants, $\boldsymbol\tau_{D_{k+1}} = -\mathbf D_{k+1} \mathbf M_{k+1} (\dot{\mathbf q}_k + T \ddot{\mathbf q}_k)$:
#
# $$H_4 = \tfrac{1}{2} (\omega_k \|\boldsymbol{\tau}_k - \boldsymbol{\tau}_{D_k}\|^2 + \omega_{k+1} \|\boldsymbol{\tau}_{k+1} - \boldsymbol{\tau}_{D_{k+1}}\|^2) \qquad (3.27)$$
#
# is (3.19) with $\mathbf S_k$ replaced by $\mathbf S_k + \mathbf D_k \mathbf M_k$ in r and every
# $\mathbf S_{k+}$ by $\mathbf S_{k+} + \mathbf D_{k+1} \mathbf M_{k+}$.

# %%
ex09 = lb.step("ex09")

runs["mbpd"] = simulate(robot, "long", "mbpd", impl=IMPL, compiled=False)
claims = thesis.CH3_3R_CLAIMS
rows = []
for m, run in runs.items():
    s = summary(run)
    said = [w for w, hit in (("late torque peak", m == claims["late_peak"]),
                             ("lowest torques", m == claims["lowest_mean_tau"]),
                             ("ends at rest", m in claims["end_at_rest"])) if hit]
    rows.append({"method": run.record.label, "mean ‖τ‖ [Nm]": s["mean_tau_norm"], "peak ‖τ‖ [Nm]": s["peak_tau_norm"],
                 "peak 2nd / 1st half": s["peak_ratio_2nd_1st_half"], "‖q̇‖ at the end [rad/s]": s["final_qd_norm"],
                 "the thesis says (Sec. 3.5)": ", ".join(said)})
lb.table(rows, caption="The four methods on the 3R long path: ours (your code) beside the thesis' findings")

# %%
F3.strobe_figure(robot, list(runs.values()), title="Stroboscopic views on the 3R long path (cf. Fig. 3.1)")
plt.show()

# %% [markdown]
# **The UR10 half circle** (R = 0.6 m, trapezoidal timing law, T_s = 10 ms) and Table 3.1.
# Our UR10 model is not the thesis' V-REP one (docs/results.md), so the torque levels differ;
# the thesis' point is that all four methods are close on this task.

# %%
ur10 = load("ur10")
ur = {m: simulate(ur10, "half-circle", m, impl=IMPL, compiled=False) for m in ("mtn", "mtnd", "mbp", "mbpd")}
T31 = thesis.TABLE_3_1
lb.table([{"method": run.record.label, "mean ‖τ‖ [Nm]": summary(run)["mean_tau_norm"],
           "thesis mean ‖τ‖ [Nm]": T31["mean_tau_norm"][m], "peak ‖τ‖ [Nm]": summary(run)["peak_tau_norm"],
           "thesis peak ‖τ‖ [Nm]": T31["peak_tau_norm"][m], "status": run.status} for m, run in ur.items()],
         caption="UR10 half circle: ours beside Table 3.1")

# %%
fig, (a1, a2) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
F3.norms_over_time(a1, a2, list(ur.values()), title="UR10 half circle: joint velocity and torque norms (cf. Figs. 3.7-3.8)")
fig.tight_layout()
plt.show()
run = ur["mbpd"]
lb.replay(ur10, run.t, run.q, path_xyz=run.x_d[::10], caption="MBPD on the UR10 half circle",
          info={"mean ‖τ‖ [Nm]": summary(run)["mean_tau_norm"]})

# %% [markdown]
# ### Self-check: ex09, and the whole course
# The practice checks of ex09, then those of all nine steps together (`labkit grade`):

# %%
lb.check("ex09");

# %%
lb.check("ex01,ex02,ex03,ex04,ex05,ex06,ex07,ex08,ex09");

# %% [markdown]
# ## Questions to explore
#
# 1. **Find the preview window where MBP turns unstable on the UR10** (the thesis: from
#    T = 60 T_s = 0.6 s, Fig. 3.6). The cell below runs MBP for a few T and reports the
#    oscillation of ‖q̇‖ (labkit.ch3.metrics.oscillation) and labkit's warning. Refine the
#    windows around the change. Does MBPD (`"mbpd"`) move the limit?
# 2. The weights $\omega_k$, $\omega_{k+1}$ of (3.17): run MBP with `weights=(1.0, 0.1)` and `(0.1, 1.0)`.
#    Which instant wins, and why does Appendix C forbid a zero weight?
# 3. Why must $\mathbf S_{k+}$ be taken with the velocity q̇_k and not q̇_k + T q̈_k (the part in the
#    unknowns)? Change it in a copy of your `preview_quantities` and watch (3.19) stop being
#    quadratic.

# %%
Ts = [0.3, 0.8] if lb.QUICK else [0.1, 0.3, 0.5, 0.6, 0.7, 0.9]
found = []
for T in Ts:
    r = simulate(ur10, "half-circle", "mbp", impl=IMPL, preview=T, compiled=False)
    found.append({"T [s]": T, "oscillation of ‖q̇‖ [rad/s]": summary(r)["oscillation"],
                  "max ‖q̇‖ [rad/s]": summary(r)["max_qd_norm"], "labkit says": r.status})
lb.table(found, caption="MBP on the UR10 half circle against the preview window")
