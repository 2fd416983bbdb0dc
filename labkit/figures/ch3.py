"""Figures of thesis Ch. 3 (Figs. 3.1-3.13): each ``save_*`` writes one PNG and returns its path.

Example:
    >>> from labkit import methods
    >>> method_colour("mbp") == methods.get("mbp").colour  # one colour a method, in every figure
    True
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from labkit.ch3.metrics import mean_tau_norm, norms, oscillation, peak_tau_norm
from labkit.figures.ch2 import JOINT_COLORS, _save, joint_points, plt, wrap_title  # one colour per joint; Agg
from labkit.methods import METHODS
from labkit.model.robot import load


def _record(name: str):
    """The method record (labkit.methods) named ``name``, or None for a name no record has."""
    return METHODS.get(name) if name in METHODS else None


def method_colour(name: str) -> str:
    """A method's colour by its name (its record's)."""
    return getattr(_record(name), "colour", "0.3")


def colour(run) -> str:
    """The method's colour (its record's), the same in every figure."""
    return method_colour(run.method)


def style(run) -> str:
    return getattr(_record(run.method), "style", "-")


def _label(run) -> str:
    rec = _record(run.method)
    lab = rec.label if rec is not None else run.method.upper()
    if run.params.get("preview") is not None:
        lab += f" (T = {run.params['preview']:g} s)"
    if not run.ok:
        lab += f", diverged at {run.diverged_at:.2f} s"
    return lab


def _wrap(title: str, width_in: float, fontsize: float = 11.0) -> str:
    """:func:`labkit.figures.ch2.wrap_title`, broken first after "robot, task:" (a long line is clipped)."""
    if "\n" in title:
        return "\n".join(_wrap(line, width_in, fontsize) for line in title.split("\n"))
    one = wrap_title(title, width_in, fontsize)
    if "\n" in one and ": " in title:  # break after "robot, task:" before anything else
        head, tail = title.split(": ", 1)
        return wrap_title(head + ":", width_in, fontsize) + "\n" + wrap_title(tail, width_in, fontsize)
    return one


def _suptitle(fig, title: str, fontsize: float = 11.0):
    fig.suptitle(_wrap(title, 0.95 * fig.get_figwidth(), fontsize), fontsize=fontsize)


def _mark_end(ax, run):
    if not run.ok:
        ax.axvline(run.t[-1], color=colour(run), lw=0.8, ls=":")


#: on a log axis, values below this fraction of the highest peak are taken as zero (round-off of a
#: run at rest), which a log axis cannot show anyway
LOG_FLOOR = 1e-6


def _clip_axis(ax, curves):
    """A log axis when one run's peak is over 20 × another's (a blow-up would flatten the rest), from the
    smallest positive value drawn (a percentile cuts the dips) down to LOG_FLOOR × the highest peak."""
    peaks = [float(np.nanmax(c)) for c in curves if len(c) and np.nanmax(c) > 0]
    if len(peaks) >= 2 and max(peaks) > 20.0 * min(peaks):
        pos = np.concatenate([np.asarray(c)[np.asarray(c) > 0] for c in curves if len(c)])
        ax.set_yscale("log")
        ax.set_ylim(0.8 * max(float(np.nanmin(pos)), LOG_FLOOR * max(peaks)), 2 * max(peaks))
        ax.text(0.99, 0.03, "log scale: the peaks differ by more than 20×", ha="right", va="bottom",
                transform=ax.transAxes, fontsize=7, color="0.35")


def norms_over_time(ax_qd, ax_tau, runs, title: str | None = None):
    """‖q̇(t)‖ on ``ax_qd`` and ‖τ(t)‖ on ``ax_tau`` for every run (Figs. 3.2-3.3)."""
    for ax, of, ylabel in ((ax_qd, "qd", r"$\|\dot q\|$ [rad/s]"), (ax_tau, "tau", r"$\|\tau\|$ [Nm]")):
        curves = [norms(getattr(run, of)) for run in runs]
        for run, v in zip(runs, curves):
            ax.plot(run.t, v, style(run), color=colour(run), lw=1.6, label=_label(run))
            _mark_end(ax, run)
        _clip_axis(ax, curves)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0)
    ax_tau.set_xlabel("$t$ [s]")
    # outside the axes: inside, it covers the late peaks the figure is about
    ax_qd.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    if title:
        bbox = ax_qd.get_position()
        ax_qd.set_title(_wrap(title, 0.95 * bbox.width * ax_qd.figure.get_figwidth(), 10), fontsize=10)


def save_norms(runs, path, title: str = "Joint velocity and torque norms") -> Path:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    norms_over_time(a1, a2, runs, title)
    return _save(fig, path, "tight")


def save_joints(runs, path, title: str = "Joint positions", limits=None) -> Path:
    """q_i(t) of each run in its own panel (Figs. 3.9, 3.13), limits dashed where runs near them."""
    return _save(joints_figure(runs, title, limits), path, "tight")


def _robot_limits(runs):
    try:
        r = load(runs[0].robot)
        return np.asarray(r.q_min, float), np.asarray(r.q_max, float)
    except Exception:  # noqa: BLE001 - a robot file run, or no robot: no limits to draw
        return None


def near_limits(runs, limits, margin: float = 0.1) -> list[int]:
    """Joints coming within ``margin`` × their range of a finite limit in any run (or past it): those drawn."""
    if limits is None:
        return []
    lo, hi = limits
    return [i for i in range(len(lo)) if np.isfinite(lo[i]) and np.isfinite(hi[i]) for m in [margin * (hi[i] - lo[i])]
            if any(np.nanmin(r.q[:, i]) < lo[i] + m or np.nanmax(r.q[:, i]) > hi[i] - m for r in runs)]


#: how the stretches outside a joint's range are marked: hatched, in black (no joint or method colour)
OUTSIDE = {"hatch": "////", "edgecolor": "k", "facecolor": "none", "lw": 0.0}


def draw_joint_limits(ax, t, qs, limits, ls=(0, (5, 3))) -> tuple:
    """On a joint-position panel: the ranges of joints that come near them (style ``ls``), each stretch outside
    hatched, a cross where it first leaves. Returns (joints drawn, joints that leave) for the legend."""
    from types import SimpleNamespace

    if limits is None:
        return [], []
    lo, hi = np.asarray(limits[0], float), np.asarray(limits[1], float)
    t = np.asarray(t, float)
    qs = [np.asarray(q, float)[: len(t)] for q in qs]
    shown = near_limits([SimpleNamespace(q=q) for q in qs], (lo, hi))
    left = []
    for i in shown:
        c = JOINT_COLORS[i % len(JOINT_COLORS)]
        for v in (lo[i], hi[i]):
            ax.axhline(v, color=c, ls=ls, lw=1.1, alpha=0.9)
        for q in qs:
            n = min(len(t), len(q))
            qi = q[:n, i]
            for bound, out in ((hi[i], qi > hi[i]), (lo[i], qi < lo[i])):
                if not out.any():
                    continue
                ax.fill_between(t[:n], qi, bound, where=out, interpolate=True, **OUTSIDE)
                k = int(np.argmax(out))
                ax.plot(t[k], qi[k], marker="x", color="k", ms=8, mew=2.0, zorder=5)
                if i not in left:
                    left.append(i)
    if shown:
        ax.plot([], [], color="0.3", ls=ls, lw=1.1,
                label="joint range (" + ", ".join(f"$q_{i + 1}$" for i in shown) + ")")
    if left:
        ax.fill_between([], [], [], label="outside its range (× where it leaves)", **OUTSIDE)
    return shown, left


def joints_figure(runs, title: str = "Joint positions", limits=None):
    """:func:`save_joints`' figure, laid out (the caller saves it); ``limits``: (q_min, q_max), default the robot's."""
    runs = list(runs)
    limits = _robot_limits(runs) if limits is None else limits
    # one y scale for all panels: the methods are compared by eye
    fig, axes = plt.subplots(len(runs), 1, figsize=(8.8, 2.3 * len(runs) + 0.9), sharex=True, sharey=True,
                             squeeze=False)
    for ax, run in zip(axes[:, 0], runs):
        for i in range(run.q.shape[1]):
            ax.plot(run.t, run.q[:, i], color=JOINT_COLORS[i % len(JOINT_COLORS)], lw=1.4,
                    label=f"$q_{i + 1}$" if ax is axes[0, 0] else None)
        draw_joint_limits(ax, run.t, [run.q], limits)
        ax.set_ylabel("$q$ [rad]")
        ax.set_title(_label(run), fontsize=9, loc="left", color=colour(run))
        ax.grid(alpha=0.3)
        _mark_end(ax, run)
    # outside the axes: inside, it hides the very curves the figure is about; one legend, every
    # panel's entries (a range left only under MTN is said beside the first panel too)
    first: dict = {}
    for ax in axes[:, 0]:
        for h, lb in zip(*ax.get_legend_handles_labels()):
            first.setdefault(lb, h)
    axes[0, 0].legend(list(first.values()), list(first), fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[-1, 0].set_xlabel("$t$ [s]")
    _suptitle(fig, title)
    fig.tight_layout()
    return fig


def _equal_axes(ax, pts):
    """Equal scales on every axis around the points drawn (a 3-D arm otherwise looks squashed)."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.55 * float((hi - lo).max() or 1.0)
    is3d = ax.name == "3d"
    for set_lim, ci in zip((ax.set_xlim3d, ax.set_ylim3d, ax.set_zlim3d) if is3d else (ax.set_xlim, ax.set_ylim), c):
        set_lim(ci - r, ci + r)
    if is3d:
        ax.set_box_aspect((1, 1, 1))
    else:
        ax.set_aspect("equal")


def _elbow(pts) -> int:
    """Index of the joint farthest on average from the segment base–task point (``pts``: samples × (n + 2) × d)."""
    a, b = pts[:, :1, :], pts[:, -1:, :]
    ab = b - a
    s = np.clip(np.sum((pts - a) * ab, axis=2, keepdims=True) / np.maximum(np.sum(ab * ab, axis=2, keepdims=True),
                                                                          1e-12), 0.0, 1.0)
    dist = np.linalg.norm(pts - (a + s * ab), axis=2).mean(axis=0)
    return 1 + int(np.argmax(dist[1:-1]))


def strobe_panel(ax, robot, run, n_frames: int = 12):
    """One run's strobe (Fig. 3.1) in its colour: start grey, ``n_frames`` faint, end thick, the elbow's path."""
    from matplotlib.ticker import MaxNLocator

    c = colour(run)
    is3d = ax.name == "3d"
    d = 3 if is3d else 2
    k = len(run.q)
    idx = np.unique(np.linspace(0, k - 1, max(2, min(n_frames, k))).round().astype(int))
    poses = [joint_points(robot, run.q[i])[:, :d] for i in idx]
    sub = np.unique(np.linspace(0, k - 1, min(k, 400)).round().astype(int))
    pts = np.array([joint_points(robot, run.q[i])[:, :d] for i in sub])  # (samples, n + 2, d)
    j = _elbow(pts)

    def draw(p, *a, **kw):
        ax.plot(*np.asarray(p).T, *a, **kw)

    for p in poses[1:-1]:
        draw(p, "-o", color=c, alpha=0.3, lw=1.0, ms=2)
    draw(run.x_d[:, :d], "k-", lw=1.8)
    draw(pts[:, j], ":", color=c, lw=1.3)
    draw(poses[-1], "-o", color=c, lw=3.2, ms=4.5, zorder=5)
    # dashed and on top: visible also where the arm ends where it started (closed paths)
    draw(poses[0], "--o", color="0.35", lw=1.4, ms=3, zorder=6)
    ax.set_title(_label(run), fontsize=10, color=c)
    v = float(norms(run.qd[-1:])[0])
    note = f"final ‖q̇‖ = {v:.2g} rad/s; dotted: joint {j} (elbow)"
    if is3d:
        ax.text2D(0.02, 0.98, note, transform=ax.transAxes, fontsize=7, va="top")
        for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
            axis.set_major_locator(MaxNLocator(4))
        ax.tick_params(labelsize=7, pad=0)
        for set_label, name in zip((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel), "xyz"):
            set_label(f"{name} [m]", fontsize=8, labelpad=-2)
    else:
        ax.text(0.02, 0.98, note, transform=ax.transAxes, fontsize=7, va="top")
        ax.plot([0], [0], "ks", ms=6)
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(5))
        ax.tick_params(labelsize=8)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
    _equal_axes(ax, np.vstack([np.vstack(poses), run.x_d[:, :d], pts[:, j]]))
    return ax


def save_strobe(robot, runs, path, title: str = "Stroboscopic view", n_frames: int = 12) -> Path:
    """The arm along each run, a panel per method in its colour, the final pose highlighted, the path black (3.1)."""
    return _save(strobe_figure(robot, runs, title, n_frames), path, "")


def strobe_figure(robot, runs, title: str = "Stroboscopic view", n_frames: int = 12):
    """The figure of :func:`save_strobe`, laid out (the caller closes or saves it)."""
    from matplotlib.lines import Line2D

    runs = list(runs)
    is3d = robot.m == 3
    # the five legend keys in one row need three panels' width; fewer panels stack them in rows
    ncol = 5 if len(runs) >= 3 else 2 * len(runs)
    rows = -(-5 // ncol)
    fig = plt.figure(figsize=(3.6 * len(runs) + 0.4, 4.4 + 0.25 * (rows - 1)))
    for j, run in enumerate(runs):
        ax = fig.add_subplot(1, len(runs), j + 1, **({"projection": "3d"} if is3d else {}))
        strobe_panel(ax, robot, run, n_frames=n_frames)
    keys = [Line2D([], [], color="0.35", lw=1.4, ls="--", marker="o", ms=3),
            Line2D([], [], color="0.3", lw=1.0, alpha=0.3, marker="o", ms=2),
            Line2D([], [], color="0.3", lw=3.2, marker="o", ms=4.5),
            Line2D([], [], color="0.3", lw=1.3, ls=":"), Line2D([], [], color="k", lw=1.8)]
    fig.legend(keys, ["initial configuration", "intermediate (method colour)", "final configuration",
                      "path of the elbow", "desired path"],
               loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    _suptitle(fig, title)
    fig.tight_layout(rect=(0, 0.06 * rows, 1, 1))  # room for the legend below the panels
    return fig


def _preview(run):
    return float(run.params.get("preview") or 0.0)


def preview_highlights(runs, k: int = 4) -> list[int]:
    """The runs a preview sweep draws over time: T = 0, the extreme windows, the lowest peak; ``k`` at most."""
    order = sorted(range(len(runs)), key=lambda i: _preview(runs[i]))
    mbp = [i for i in order if _preview(runs[i]) > 0]
    pick = [order[0]]
    if mbp:
        best = min(mbp, key=lambda i: peak_tau_norm(runs[i].tau) if runs[i].ok else np.inf)
        pick += [mbp[0], best, mbp[-1]]
    return list(dict.fromkeys(pick))[:k]


def save_preview_sweep(runs, path, title: str = "MBP with different preview windows T") -> Path:
    return _save(preview_sweep_figure(runs, title), path, "")


def preview_sweep_figure(runs, title: str = "MBP with different preview windows T"):
    """MBP at several previews T (Figs. 3.4, 3.6, 3.10): mean and peak ‖τ‖ and oscillation against T (MTN at
    T = 0 a line), then ‖q̇‖(t) and ‖τ‖(t) of :func:`preview_highlights`, each window in its own panel."""
    runs = list(runs)
    mtn = [r for r in runs if _preview(r) == 0.0]
    mbp = sorted([r for r in runs if _preview(r) > 0], key=_preview)
    picks = [runs[i] for i in preview_highlights(runs)]
    ncol = max(1, len(picks))
    # constrained layout with the summary row in a grid of its own: its legends below the axes need
    # room that one grid's uniform spacing also put between the ‖q̇‖ and ‖τ‖ rows
    fig = plt.figure(figsize=(3.1 * ncol + 0.8, 8.7), layout="constrained")
    outer = fig.add_gridspec(2, 1, height_ratios=[1.25, 2])
    top, gs = outer[0].subgridspec(1, ncol), outer[1].subgridspec(2, ncol)
    # the colours of the runs' own records: the sweep's windows and its T = 0 run
    c_mbp = colour(mbp[0]) if mbp else "0.3"
    c_mtn = colour(mtn[0]) if mtn else "0.3"
    # summary: the metrics against T
    ax_s = fig.add_subplot(top[0, : max(1, ncol // 2 + ncol % 2)])
    ax_o = fig.add_subplot(top[0, max(1, ncol // 2 + ncol % 2):]) if ncol > 1 else None
    Ts = np.array([_preview(r) for r in mbp])
    done = np.array([r.ok for r in mbp], bool)
    if len(mbp):
        mean = np.array([mean_tau_norm(r.t, r.tau) for r in mbp])
        peak = np.array([peak_tau_norm(r.tau) for r in mbp])
        ax_s.plot(Ts, peak, "o-", color=c_mbp, lw=1.5, ms=4, label=r"MBP peak $\|\tau\|$")
        ax_s.plot(Ts, mean, "s--", color=c_mbp, lw=1.2, ms=3.5, label=r"MBP mean $\|\tau\|$")
        if (~done).any():
            ax_s.plot(Ts[~done], peak[~done], "x", color="k", ms=8, label="diverged")
        if ax_o is not None:
            osc = np.array([oscillation(r.t, r.qd) for r in mbp])
            ax_o.plot(Ts, osc, "o-", color=c_mbp, lw=1.5, ms=4, label="MBP")
    for r in mtn:
        ax_s.axhline(peak_tau_norm(r.tau), color=c_mtn, lw=1.2, label=r"MTN peak $\|\tau\|$ (T = 0)")
        ax_s.axhline(mean_tau_norm(r.t, r.tau), color=c_mtn, lw=1.0, ls="--", label=r"MTN mean $\|\tau\|$")
        if ax_o is not None:
            ax_o.axhline(oscillation(r.t, r.qd), color=c_mtn, lw=1.2, label="MTN (T = 0)")
    for ax, ylabel in ((ax_s, r"$\|\tau\|$ [Nm]"), (ax_o, r"oscillation of $\|\dot q\|$ [rad/s]")):
        if ax is None:
            continue
        ax.set_ylabel(ylabel)
        ax.set_xscale("log")
        ax.set_xlabel("preview window $T$ [s]")
        ax.grid(alpha=0.3, which="both")
        vals = np.abs(np.concatenate([np.asarray(ln.get_ydata(), float) for ln in ax.get_lines()] or [[1.0]]))
        vals = vals[np.isfinite(vals) & (vals > 0)]
        if vals.size and vals.max() > 20 * vals.min():
            ax.set_yscale("log")  # MTN's or a short window's peak is orders above the good windows'
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.22), ncol=2, frameon=False)
    # small multiples of the highlighted windows, over time
    for j, r in enumerate(picks):
        c = c_mtn if _preview(r) == 0.0 else c_mbp
        lab = "MTN (T = 0)" if _preview(r) == 0.0 else f"MBP, T = {_preview(r):g} s"
        if not r.ok:
            lab += f", diverged at {r.diverged_at:.2f} s"
        upper = fig.add_subplot(gs[0, j])
        upper.set_title(lab, fontsize=9, color=c)
        lower = fig.add_subplot(gs[1, j], sharex=upper)
        lower.set_xlabel("$t$ [s]")
        for ax, of, ylabel in ((upper, "qd", r"$\|\dot q\|$ [rad/s]"), (lower, "tau", r"$\|\tau\|$ [Nm]")):
            ax.plot(r.t, norms(getattr(r, of)), color=c, lw=1.3)
            ax.grid(alpha=0.3)
            if j == 0:
                ax.set_ylabel(ylabel)
    _suptitle(fig, title + f" ({len(mbp)} windows; over time: {len(picks)} of them, each on its own scale)")
    return fig
