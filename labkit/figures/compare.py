"""Figures of ``labkit compare`` (thesis Figs. 2.8-2.10, 2.12): the optimum and each method side by
side as stroboscopic views, the same q0 in blue, the final configurations in green, the Cartesian
path of the optimum in black and x_f marked; and the optimal profiles ṡ*(s) of the methods on
that path in one phase plane (cf. Fig. 2.8 e-h)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from labkit.figures.ch2 import _save, plt, profiles, set_title, strobe  # the Agg backend

XF_COLOR = "#9400d3"  # the thesis' purple point x_f


def save_strobes(cmp, path) -> Path:
    """One panel for the optimum and one per method (a failed method's panel says why)."""
    rob = cmp.robot
    spatial = rob.m == 3
    n = 1 + len(cmp.runs)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(3.6 * cols, 3.6 * rows + 0.4))
    kw = {"projection": "3d"} if spatial else {}
    pts = np.array([cmp.path.x(s) for s in np.linspace(0, 1, 300)])
    t_opt = float(cmp.colloc.tf)
    panels = [("direct collocation (2.31)", cmp.colloc.q, t_opt, "")] + [
        (run.record.label + (" tuned" if run.tuned is not None else ""),
         None if run.result is None else run.result.jpath.q, run.tf, run.error) for run in cmp.runs]
    for k, (label, q, tf, err) in enumerate(panels):
        ax = fig.add_subplot(rows, cols, k + 1, **kw)
        if q is None:
            ax.text(0.5, 0.5, "no plan:\n" + (err[:120] or "failed"), ha="center", va="center", fontsize=7,
                    wrap=True, transform=ax.transAxes)
            ax.set_axis_off()
            set_title(ax, label)
            continue
        strobe(ax, rob, q, path_xyz=pts, n_frames=8)
        if "xf" in cmp.goal:
            xf = np.asarray(cmp.goal["xf"], float)
            if spatial:
                ax.scatter([xf[0]], [xf[1]], [xf[2]], color=XF_COLOR, s=30, zorder=5)
            else:
                ax.plot([xf[0]], [xf[1]], "o", color=XF_COLOR, ms=6, zorder=5)
        over = "" if k == 0 else f", +{100 * (tf / t_opt - 1):.1f} %"
        # the name on one line, the time on the next: wrapped by width, "t_f" and its value came apart
        ax.set_title(f"{label}\n$t_f$ = {tf:.4f} s{over}", fontsize=10)
        if k and ax.get_legend() is not None:
            ax.get_legend().remove()
    fig.suptitle(f"{rob.name}: the optimum and the two-step methods on its Cartesian path, from the same q0 "
                 "(cf. thesis Fig. 2.8)", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def save_profiles(cmp, path) -> Path:
    """ṡ*(s) of each method on the optimum's path, and of TOPP on its joint path (s: the joint chord length there)."""
    from labkit.ch2 import collocation as C
    from labkit.ch2 import topp

    fig, ax = plt.subplots(figsize=(7, 4.2))
    runs = [(r.record, r.result) for r in cmp.runs if r.result is not None]
    jp = C.joint_path_of(cmp.colloc)
    tr = topp.solve(cmp.robot, jp, tau_scale=cmp.settings["tau_scale"], qd_scale=cmp.settings["qd_scale"],
                    velocity_limits=True, grid=cmp.settings["grid"])
    ax.plot(tr.grid, tr.sd, "-", color="black", lw=1.4,
            label=f"TOPP on the optimal joint path: $t_f$ = {tr.tf:.4f} s (s: joint chord length)")
    profiles(ax, runs)
    ax.set_title(f"{cmp.robot.name}: optimal profiles on the optimum's Cartesian path (collocation $t_f$ = "
                 f"{cmp.colloc.tf:.4f} s)\ndotted: each method's velocity MVC (cf. thesis Fig. 2.8 e-h)", fontsize=10)
    # below the axes: inside, the legend covered the profiles wherever it was put
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8, frameon=False)
    return _save(fig, path)
