"""Figures of an executed plan (:class:`labkit.ch2.execute.Execution`, Figs. 2.16-2.21), planned against executed."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from labkit.errors import UnknownNameError
from labkit.figures import labels
from labkit.figures.ch2 import JOINT_COLORS, _save, phase_plane, plt, say_unbounded, set_title, wrap_title
from labkit.figures.ch3 import draw_joint_limits

AXIS_COLORS = ["#d62728", "#2ca02c", "#1f77b4"]  # x, y, z


def label(ex) -> str:
    """A figure's title: the run over the execution, wrapped (a long mismatch on one line widens the figure)."""
    parts = [f"executed: {ex.gains.controller} ω = {ex.gains.bandwidth:g} rad/s", f"{ex.plant} plant",
             *f"mismatch: {ex.mismatch.describe()}".split(", ")]
    lines = [parts[0]]
    for part in parts[1:]:  # wrapped between items, never inside one ("friction 0.1 N·m·s/rad")
        if len(lines[-1]) + 2 + len(part) > 80:
            lines[-1] += ","
            lines.append(part)
        else:
            lines[-1] += ", " + part
    return f"{labels.title(ex.plan.method_record, ex.plan.params)} on {ex.robot.name} '{ex.plan.task}'\n" + "\n".join(lines)


def _suptitle(fig, title: str, fontsize: float = 11.0):  # wrapped: a wider one would squeeze the axes
    fig.suptitle(wrap_title(title, 0.95 * fig.get_figwidth(), fontsize), fontsize=fontsize)


def _legend_right(ax):
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0, frameon=False)


def _mark_tf(ax, ex):
    ax.axvline(ex.ref.tf, color="0.5", lw=0.8, ls=":")


def joints_figure(ex, title: str = ""):
    r = ex.robot
    fig, axs = plt.subplots(4, 1, figsize=(8.5, 11.0), constrained_layout=True)
    phase_plane(axs[0], ex.plan.topp, title="optimal phase-plane profile (planned)")
    t = ex.t
    n = len(t)
    for ax, planned, executed, ylab, bound in (
            (axs[1], ex.ref.q[:n], ex.q, "$q$ [rad]", None),
            (axs[2], ex.ref.qd[:n] / r.qd_max, ex.qd / r.qd_max, r"$\dot q_i/\dot q_{i,\max}$",
             ex.plan.qd_scale if ex.plan.velocity_limits else None),
            (axs[3], ex.ref.tau[:n] / r.tau_max, ex.tau / r.tau_max, r"$\tau_i/\tau_{i,\max}$", ex.plan.tau_scale)):
        for i in range(r.dof):
            c = JOINT_COLORS[i % len(JOINT_COLORS)]
            ax.plot(t, planned[:, i], color=c, lw=1.0, ls="--")
            ax.plot(t, executed[:, i], color=c, lw=1.3, label=f"joint {i + 1}")
        ax.plot([], [], color="0.3", ls="--", lw=1.0, label="planned")
        ax.plot([], [], color="0.3", lw=1.3, label="executed")
        if bound:
            for v in (bound, -bound):
                ax.axhline(v, color="0.4", lw=0.8, ls="-.", label="planned bound" if v > 0 else None)
            for v in (1.0, -1.0):
                ax.axhline(v, color="k", lw=0.8, label="nominal limit" if v > 0 else None)
        elif ax is axs[2]:  # the plan imposed no velocity limit: no line, and a word why
            say_unbounded(ax, "not bounded: no velocity limit imposed in the plan")
        if ax is axs[1]:  # the ranges dotted in the joint's colour (dashed is the plan's), outside them hatched
            draw_joint_limits(ax, t, [planned, executed], (r.q_min, r.q_max), ls=(0, (1, 2)))
            if ex.stopped_at is not None:  # where the arm stopped, at a joint's range
                ax.axvline(ex.stopped_at, color="k", lw=1.2)
        _mark_tf(ax, ex)
        ax.set_ylabel(ylab)
        ax.set_xlabel("$t$ [s]")
        ax.set_xlim(t[0], t[-1])
        ax.grid(alpha=0.3)
        _legend_right(ax)
    stop = ex.q_limit_violations()[:1] if ex.stopped_at is not None else []
    axs[1].set_title("planned (dashed) and executed (solid) joint positions"
                     + (", joint ranges dotted" if any(ln.get_label().startswith("joint range")
                                                       for ln in axs[1].get_lines()) else "")
                     + "".join(f"\nstopped at t = {ex.stopped_at:.3f} s: joint {v['joint']} reached its range, "
                               "as the arm stops (--joint-limits report plays on)" for v in stop), fontsize=10)
    axs[2].set_title("normalized joint velocities", fontsize=10)
    axs[3].set_title("normalized joint torques: planned, and applied by the plant "
                     rf"(clipped at $\tau_{{\max}}$ in {100 * ex.summary()['clipped_fraction']:.1f} % of the samples)",
                     fontsize=10)
    _suptitle(fig, title or label(ex))
    return fig


def save_joints(ex, path, title: str = ""):
    """Figs. 2.16/2.17 for one execution."""
    return _save(joints_figure(ex, title), path)


def _error_panel(ax, ex, title=""):
    e = ex.error
    comps = "xyz"[: e.shape[1]]
    for j, c in enumerate(comps):
        ax.plot(ex.t, e[:, j] * 1000, color=AXIS_COLORS[j], lw=1.2, label=f"$e_{c}$")
    ax.plot(ex.t, ex.error_norm * 1000, color="k", lw=1.5, label=r"$\|e\|$")
    _mark_tf(ax, ex)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("Cartesian error [mm]")
    ax.set_xlim(ex.t[0], ex.t[-1])
    ax.grid(alpha=0.3)
    _legend_right(ax)
    set_title(ax, title)


def path_figure(ex, title: str = ""):
    m = ex.robot.m
    fig = plt.figure(figsize=(8.5, 8.0), constrained_layout=True)
    gs = fig.add_gridspec(2, 1, height_ratios=[1.4, 1.0])
    xp, x = ex.x_ref * 1000, ex.x * 1000
    ax = fig.add_subplot(gs[0], **({"projection": "3d"} if m == 3 else {}))
    on_top = {} if m == 3 else {"zorder": 3}
    ax.plot(*xp.T, color="k", ls="--", lw=1.4, label="planned")
    ax.plot(*x.T, color="#d62728", lw=1.4, label="executed")
    ax.scatter(*xp[0], color="#1f4fd1", s=20, label="start", **on_top)
    ax.scatter(*xp[-1], color="#1f4fd1", s=20, marker="s", label="end", **on_top)
    ax.set_xlabel("x [mm]"), ax.set_ylabel("y [mm]")
    if m == 3:
        ax.set_zlabel("z [mm]")
        lo, hi = np.minimum(xp.min(0), x.min(0)), np.maximum(xp.max(0), x.max(0))
        c, h = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 1.0)
        ax.set_xlim(c[0] - h, c[0] + h), ax.set_ylim(c[1] - h, c[1] + h), ax.set_zlim(c[2] - h, c[2] + h)
    else:
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    s = ex.summary()
    extent = float(np.max(np.ptp(xp, axis=0)))
    # below a hundredth of the path's size the two curves are one line: say so rather than let a
    # reader look for a difference (the panel below shows it)
    same = s["peak_error"] * 1000 < 0.01 * extent
    ax.set_title("planned and executed path of the task point" + (
        f"\n(they coincide at this scale: peak error {s['peak_error'] * 1000:.3g} mm, below)" if same else ""),
        fontsize=10)
    _error_panel(fig.add_subplot(gs[1]), ex,
                 f"Cartesian error x_planned − f(q): mean {s['mean_error'] * 1000:.3g} mm, peak "
                 f"{s['peak_error'] * 1000:.3g} mm at t = {s['peak_error_t']:.3f} s, final "
                 f"{s['final_error'] * 1000:.3g} mm (at t_f, dotted)")
    _suptitle(fig, title or label(ex))
    return fig


def save_path(ex, path, title: str = ""):
    """Figs. 2.18/2.19 for one execution."""
    return _save(path_figure(ex, title), path)


def save_error_components(executions, path, title: str = ""):
    """Fig. 2.20: the error components of each execution, one panel per run."""
    k = len(executions)
    fig, axs = plt.subplots(k, 1, figsize=(8.5, 3.2 * k), constrained_layout=True, squeeze=False)
    for ax, ex in zip(axs[:, 0], executions):
        s = ex.summary()
        _error_panel(ax, ex, f"{ex.plan.method_record.label} (t_f = {ex.ref.tf:.3f} s): mean "
                             f"{s['mean_error'] * 1000:.3g} mm, peak {s['peak_error'] * 1000:.3g} mm, "
                             f"final {s['final_error'] * 1000:.3g} mm")
    _suptitle(fig, title or "Cartesian error components")
    return _save(fig, path)


def save_error_norms(executions, path, title: str = ""):
    """Fig. 2.21: the Cartesian error norms of several executions (one colour per method)."""
    fig, ax = plt.subplots(figsize=(8.5, 4.2), constrained_layout=True)
    for ex in executions:
        m = ex.plan.method_record  # one colour per method in every figure (the record's)
        ax.plot(ex.t, ex.error_norm * 1000, color=m.colour, lw=1.4, label=f"{m.label} (t_f = {ex.ref.tf:.3f} s)")
        ax.axvline(ex.ref.tf, color=m.colour, lw=0.8, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel(r"$\|e\|$ [mm]")
    ax.grid(alpha=0.3)
    _legend_right(ax)
    set_title(ax, title or "Cartesian error norm")
    return _save(fig, path)


FIGURES = ("joints", "path")


def write_figures(ex, folder, which=FIGURES) -> list:
    """The figures of one execution into ``folder`` (``<robot>_<task>_<method>_executed_<kind>.png``)."""
    for w in which:
        if w not in FIGURES:
            raise UnknownNameError("figure", w, FIGURES)
    return [(save_joints if w == "joints" else save_path)(ex, Path(folder) / f"{stem(ex)}_{w}.png") for w in which]


def stem(ex) -> str:
    return labels.stem(ex.robot.name, ex.plan.task, labels.tag(ex.plan.method_record, ex.plan.params), "executed")


def save_table_2_8(rows, path, title: str = ""):
    """Table 2.8 against τ_max %: t_f, and the mean Cartesian error (ours, under computed torque, the thesis')."""
    x = [r["tau_percent"] for r in rows]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.0), constrained_layout=True)
    a.plot(x, [r["tf"] for r in rows], "o-", color="#d62728", label="labkit")
    a.plot(x, [r["thesis_tf"] for r in rows], "s--", color="k", label="thesis")
    a.set_xlabel(r"% of $\tau_{\max}$"), a.set_ylabel(r"$t_f^*$ [s]"), a.grid(alpha=0.3), a.legend(fontsize=8)
    b.plot(x, [1000 * r["mean_error"] for r in rows], "o-", color="#d62728", label="labkit (pd, mismatch)")
    if all("mean_error_ct" in r for r in rows):
        b.plot(x, [1000 * r["mean_error_ct"] for r in rows], "^-", color="#1f77b4",
               label="labkit, computed torque, same mismatch")
    b.plot(x, [1000 * r["thesis_mean_error"] for r in rows], "s--", color="k", label="thesis (real LWR)")
    b.set_xlabel(r"% of $\tau_{\max}$"), b.set_ylabel("mean Cartesian error [mm]"), b.grid(alpha=0.3)
    b.legend(fontsize=8)
    _suptitle(fig, title or "Table 2.8", 10.0)
    return _save(fig, path)
