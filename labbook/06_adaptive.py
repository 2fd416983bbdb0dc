# %% [markdown]
# # Lab book 6 — beyond the thesis: an adaptive preview window (step ex10)
#
# *After K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sec. 3.5 and the
# conclusion; equation numbers (3.x) are the thesis', (A.x) are labkit's (`solutions/ex10_adaptive.py`).*
#
# The thesis ends Chapter 3 with "Future work will address an adaptive choice of the preview
# window". Lab book 5 showed why: a window that is right for one robot and path is wrong for
# another. A-MBPD keeps every sample an LQ problem solved in closed form (3.8), but solves the
# MBPD problem (3.27) for J candidate windows and applies, among those that do not let the
# self-motion's kinetic energy grow, the one with the least torque now; and it damps only the
# self-motion (the null-space part of q̇), not the joint velocity the task itself demands. Your functions live in `exercises/ex10_adaptive.py` (and run
# on your ex01 and ex05-ex09).

# %%
import matplotlib.pyplot as plt
import numpy as np

from labkit import labbook as lb
from labkit.ch3.loop import simulate
from labkit.ch3.metrics import summary
from labkit.figures import adaptive as FA
from labkit.model.robot import load
from labkit.study import preview as P

IMPL = lb.start()

# %% [markdown]
# ## 1. The rule (ex10)
#
# For every candidate window $T_j = T_{\min} (T_{\max}/T_{\min})^{(j-1)/(J-1)}$ (A.1), solve (3.27)
# and measure its applied acceleration $\ddot{\mathbf q}_{k,j}$ at instants common to every candidate,
#
# $$E_j = \mathbf v_j^T \mathbf M_k \mathbf v_j, \quad \mathbf v_j = \mathbf P_k (\dot{\mathbf q}_k + T_1 \ddot{\mathbf q}_{k,j}), \qquad E_k = (\mathbf P_k \dot{\mathbf q}_k)^T \mathbf M_k \mathbf P_k \dot{\mathbf q}_k \qquad (A.2)$$
#
# $$t_j = \|\boldsymbol\tau_{k,j}\| = \|\mathbf M_k \ddot{\mathbf q}_{k,j} + \mathbf n_k\| \qquad (A.3)$$
#
# $E_j$ is (twice) the kinetic energy of the self-motion one step $T_1$ ahead; with $T_1 = T_s$ it is
# the next sample, where the preview's own prediction is exact for the applied acceleration,
#
# $$\dot{\mathbf q}_{k+1} = \dot{\mathbf q}_k + T_s \ddot{\mathbf q}_{k,j} \qquad (3.13)$$
#
# and $t_j$ is the torque the candidate applies now.
# A window is admitted while $E_j \le \eta E_k$ (the self-motion does not gain energy, $\eta = 1$) or
# $\|\mathbf v_j\| \le v_0$, and
#
# $$j^* = \arg\min_{j \in \mathcal A_k} t_j \;\; (\arg\min_j E_j \text{ if } \mathcal A_k = \emptyset), \quad \text{then apply } \ddot{\mathbf q}_k \text{ of the MBPD problem (3.27) with } T = T_{j^*} \qquad (A.4)$$
#
# A first rule chose the window of least predicted growth $\|\boldsymbol\tau_{k+1,j}\| / \|\boldsymbol\tau_{k,j}\|$,
# each window judged at its own future instant: a window that foresees a rise reports it, so the
# rule kept the shortest window almost always. (A.2)-(A.3) judge every window at the same instants.
#
# The damping targets of (3.27) act on the self-motion only, with $\mathbf P = \mathbf I - \mathbf J^+\mathbf J$ (1.13):
#
# $$\boldsymbol\tau_{D,k} = -\mathbf D_k \mathbf M_k \mathbf P_k \dot{\mathbf q}_k, \qquad \boldsymbol\tau_{D,k+1} = -\mathbf D_{k+1} \mathbf M_{k+} \mathbf P_{k+} (\dot{\mathbf q}_k + T_j \ddot{\mathbf q}_{k,j}) \qquad (A.5)$$
#
# which is (3.27) itself with $\tilde{\mathbf D} = \mathbf D \mathbf M \mathbf P \mathbf M^{-1}$ in place of $\mathbf D$ (A.5'):
# your `self_motion_damping`. MBPD's $-\mathbf D \mathbf M \dot{\mathbf q}$ also "damps" the velocity
# $\mathbf J^+ \dot{\mathbf x}$ the task asks for, a torque target the task constraint never lets it reach.
#
# The weights and the damping are chosen with the window, by the same rule: every window is solved
# for each family $(\lambda_l, \mu_l) \in \{(1, 1), (1, \tfrac14), (\tfrac1{10}, 0)\}$, with
# $\omega_{k+1} \to \lambda_l \omega_{k+1}$ and $\mathbf D \to \mu_l \mathbf D$ (A.6): the full damping, a quarter of it,
# and an MTN-like candidate with no damping and a tenth of the weight at the preview instant. (A.4)
# picks among all $J \cdot L$ candidates; `[method.ambpd] families = 1` keeps the full damping alone.
#
# The cost of one sample: J closed-form solves instead of one.

# %%
robot = load("planar3r-hs")
tf = 0.3 if lb.QUICK else None  # (the quick lane of the tests: the first sixth of the motion)
ex10 = lb.step("ex10")
fixed = [simulate(robot, "long", "mbp", impl=IMPL, preview=T, compiled=False, tf=tf) for T in (0.001, 0.05, 0.5)]
fixed.append(simulate(robot, "long", "mbpd", impl=IMPL, compiled=False, tf=tf))
amb = simulate(robot, "long", "ambpd", impl=IMPL, compiled=False, tf=tf)
windows = FA.chosen_windows(amb)
FA.adaptive_window_figure(fixed, amb, windows, title="3R long line: MBP at fixed windows, MBPD and A-MBPD (cf. Fig. 3.4)")
plt.show()
lb.table([{"method": r.record.label, "T [s]": r.params["preview"] or "adaptive",
           "peak ‖τ‖ [Nm]": summary(r)["peak_tau_norm"], "late-peak ratio": summary(r)["peak_ratio_2nd_1st_half"],
           "final ‖q̇‖ [rad/s]": summary(r)["final_qd_norm"]} for r in fixed + [amb]],
         caption="the 3R long line")

# %%
lb.replay(robot, amb.t, amb.q, path_xyz=amb.x_d[::20], caption="A-MBPD on the 3R long path",
          info={"windows used [s]": ", ".join(f"{w:.3g}" for w in np.unique(windows[1]))})

# %% [markdown]
# ### Self-check: ex10

# %%
lb.check("ex10");

# %% [markdown]
# ## 2. Where fixed windows fail (the study of `labkit study-preview`)
#
# Random lines and starts, every fixed setting and A-MBPD on each. A run has *late growth* when
# its peak ‖τ‖ in the second half is more than twice the first half's (or it is unstable). The
# command prints the same table on 200 3R lines and 50 on each of the UR10 and the LWR.

# %%
n = 1 if lb.QUICK else 10
res = P.study(("planar3r-hs",), {"planar3r-hs": n}, seed=0, impl=IMPL)
lb.table([{"setting": r["setting"] + (" (best fixed)" if r["best_fixed"] else ""),
           "late growth or unstable": f"{100 * r['late_share']:.0f} %",
           "median peak ‖τ‖ [Nm]": r["median_peak_tau"], "median final ‖q̇‖ [rad/s]": r["median_final_qd"]}
          for r in res["table"]], caption=f"{n} random 3R lines")

# %% [markdown]
# ## Questions to explore
#
# 1. Set η = 0 and v₀ = 0 (a task file's `[method.ambpd] eta = 0`, `v0 = 0`): no window is admitted,
#    and A-MBPD takes at every sample the one that brakes the self-motion most. What happens to
#    the peak torque on the long line, and to the window over time?
# 2. Replace your `self_motion_damping` by `return D` (MBPD's damping of the whole velocity) and
#    run the study below again: on which lines does the late growth come back?
# 3. The figure's bottom panel switches between windows from one sample to the next. Where does
#    it chatter, and does the torque show it? What would a hysteresis cost (the method would need
#    a state, which no Ch. 3 method has)?
# 4. The thesis' other open question: different weights $\omega_k \ne \omega_{k+1}$. (A.6) already
#    scales $\omega_{k+1}$ per family; run A-MBPD with `weights=(1.0, 0.3)` and `(1.0, 3.0)`: does the
#    chosen window move?

# %%
r1 = simulate(robot, "long", "ambpd", impl=IMPL, weights=(1.0, 0.3), compiled=False, tf=tf)
r2 = simulate(robot, "long", "ambpd", impl=IMPL, weights=(1.0, 3.0), compiled=False, tf=tf)
lb.table([{"weights": w, "peak ‖τ‖ [Nm]": summary(r)["peak_tau_norm"],
           "median window [s]": float(np.median(FA.chosen_windows(r)[1]))} for w, r in (("1, 0.3", r1), ("1, 3", r2))],
         caption="A-MBPD with unequal weights")
