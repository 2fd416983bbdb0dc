"""Figures of thesis Ch. 3: ‖q̇‖ and ‖τ‖ of several methods over time (Figs. 3.2-3.3, 3.7-3.8,
3.11-3.12), joint positions (Figs. 3.9, 3.13), stroboscopic views with the path (Fig. 3.1) and
the preview sweep of MBP (Figs. 3.4, 3.6, 3.10). Each ``save_*`` writes one PNG and returns
its path; nothing opens a window.

Example:
    >>> import matplotlib.pyplot as plt
    >>> fig, ax = plt.subplots()
    >>> plt.close(fig)
"""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib  # noqa: E402

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np

from labkit.outputs import claim  # noqa: E402

from labkit.ch3.metrics import norms  # noqa: E402

def _record(run):
    """The run's method record (labkit.methods), or None for a name no record has."""
    from labkit.methods import METHODS

    return METHODS.get(run.method) if run.method in METHODS else None


def colour(run, fallback: str = "0.3") -> str:
    """The method's colour (its record's), the same in every figure."""
    rec = _record(run)
    return rec.colour if rec is not None else fallback


def style(run) -> str:
    rec = _record(run)
    return rec.style if rec is not None else "-"


def _label(run) -> str:
    rec = _record(run)
    lab = rec.label if rec is not None else run.method.upper()
    if run.params.get("preview") is not None:
        lab += f" (T = {run.params['preview']:g} s)"
    if not run.ok:
        lab += f", diverged at {run.diverged_at:.2f} s"
    return lab


def _wrap(title: str, width_in: float, fontsize: float = 11.0) -> str:
    """``title`` broken into lines that fit ``width_in`` inches at ``fontsize`` points (a long
    task title in one line is clipped on both sides of the figure)."""
    chars = max(20, int(width_in * 72.0 / (0.55 * fontsize)))  # ~0.55 em per character
    if len(title) > chars and ": " in title:  # break after "robot, task:" before anything else
        head, tail = title.split(": ", 1)
        return "\n".join(textwrap.wrap(head + ":", chars) + textwrap.wrap(tail, chars))
    return "\n".join(textwrap.wrap(title, chars)) or title


def _suptitle(fig, title: str, fontsize: float = 11.0):
    fig.suptitle(_wrap(title, 0.95 * fig.get_figwidth(), fontsize), fontsize=fontsize)


def _mark_end(ax, run):
    if not run.ok:
        ax.axvline(run.t[-1], color=colour(run, "k"), lw=0.8, ls=":")


#: on a log axis, values below this fraction of the highest peak are taken as zero (round-off of a
#: run at rest), which a log axis cannot show anyway
LOG_FLOOR = 1e-6


def _clip_axis(ax, curves, factor=20.0):
    """Keep a blow-up from flattening the other curves: when one run's peak is more than
    ``factor`` × another's, switch to a log axis (every curve stays readable). The lower limit
    is the smallest positive value drawn (a percentile would cut the dips of the curves), down to
    LOG_FLOOR × the highest peak."""
    peaks = [float(np.nanmax(c)) for c in curves if len(c) and np.nanmax(c) > 0]
    if len(peaks) >= 2 and max(peaks) > factor * min(peaks):
        pos = np.concatenate([np.asarray(c)[np.asarray(c) > 0] for c in curves if len(c)])
        ax.set_yscale("log")
        ax.set_ylim(0.8 * max(float(np.nanmin(pos)), LOG_FLOOR * max(peaks)), 2 * max(peaks))
        ax.text(0.99, 0.03, "log scale: the peaks differ by more than 20×", ha="right", va="bottom",
                transform=ax.transAxes, fontsize=7, color="0.35")


def norms_over_time(ax_qd, ax_tau, runs, title: str | None = None):
    """‖q̇(t)‖ on ``ax_qd`` and ‖τ(t)‖ on ``ax_tau`` for every run (Figs. 3.2-3.3)."""
    vq, vt = [], []
    for run in runs:
        c, ls = colour(run), style(run)
        v, tn = norms(run.qd), norms(run.tau)
        vq.append(v)
        vt.append(tn)
        ax_qd.plot(run.t, v, ls, color=c, lw=1.6, label=_label(run))
        ax_tau.plot(run.t, tn, ls, color=c, lw=1.6, label=_label(run))
        _mark_end(ax_qd, run)
        _mark_end(ax_tau, run)
    _clip_axis(ax_qd, vq)
    _clip_axis(ax_tau, vt)
    ax_qd.set_ylabel("‖q̇‖ [rad/s]")
    ax_tau.set_ylabel("‖τ‖ [Nm]")
    ax_tau.set_xlabel("t [s]")
    for ax in (ax_qd, ax_tau):
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0)
    ax_qd.legend(fontsize=8, loc="best")
    if title:
        bbox = ax_qd.get_position()
        ax_qd.set_title(_wrap(title, 0.95 * bbox.width * ax_qd.figure.get_figwidth(), 10), fontsize=10)


def save_norms(runs, path, title: str = "Joint velocity and torque norms") -> Path:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    norms_over_time(a1, a2, runs, title)
    return _save(fig, path)


def save_joints(runs, path, title: str = "Joint positions") -> Path:
    """Joint positions q_i(t) of each run in its own panel (Figs. 3.9, 3.13)."""
    return _save(joints_figure(runs, title), path)


def joints_figure(runs, title: str = "Joint positions"):
    """The figure of :func:`save_joints`, laid out (the caller closes or saves it)."""
    runs = list(runs)
    # one y scale for all panels: the methods are compared by eye
    fig, axes = plt.subplots(len(runs), 1, figsize=(8.8, 2.3 * len(runs) + 0.9), sharex=True, sharey=True,
                             squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, run in zip(axes[:, 0], runs):
        for i in range(run.q.shape[1]):
            ax.plot(run.t, run.q[:, i], color=colors[i % len(colors)], lw=1.4, label=f"q{i + 1}")
        ax.set_ylabel("q [rad]")
        ax.set_title(_label(run), fontsize=9, loc="left", color=colour(run, "k"))
        ax.grid(alpha=0.3)
        _mark_end(ax, run)
    # outside the axes: inside, it hides the very curves the figure is about
    axes[0, 0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    axes[-1, 0].set_xlabel("t [s]")
    _suptitle(fig, title)
    fig.tight_layout()
    return fig


def _equal_axes(ax, pts):
    """Equal scales on every axis around the points drawn (a 3-D arm otherwise looks squashed)."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, r = 0.5 * (lo + hi), 0.55 * float((hi - lo).max() or 1.0)
    if ax.name == "3d":
        ax.set_xlim3d(c[0] - r, c[0] + r)
        ax.set_ylim3d(c[1] - r, c[1] + r)
        ax.set_zlim3d(c[2] - r, c[2] + r)
        ax.set_box_aspect((1, 1, 1))
    else:
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_aspect("equal")


def _elbow(pts) -> int:
    """Index of the joint origin farthest, on average, from the segment base–task point, in
    ``pts`` (samples × (n + 2) × d): the elbow, which carries the self-motion where the methods
    differ (joints near the base stay put, a wrist just follows the tip)."""
    a, b = pts[:, :1, :], pts[:, -1:, :]
    ab = b - a
    s = np.clip(np.sum((pts - a) * ab, axis=2, keepdims=True) / np.maximum(np.sum(ab * ab, axis=2, keepdims=True),
                                                                          1e-12), 0.0, 1.0)
    dist = np.linalg.norm(pts - (a + s * ab), axis=2).mean(axis=0)
    return 1 + int(np.argmax(dist[1:-1]))


def strobe_panel(ax, robot, run, n_frames: int = 12, trace_samples: int = 400):
    """One run's stroboscopic view (Fig. 3.1) in its method's colour: the initial pose in grey,
    ``n_frames`` poses faint, the final pose thick, and the path of the elbow (:func:`_elbow`, where
    the methods' self-motions differ), over the desired path in black. A 3-D axes
    (``projection="3d"``) gets x-y-z, a 2-D one the x-y plane."""
    from matplotlib.ticker import MaxNLocator

    from labkit.figures.ch2 import joint_points

    c = colour(run)
    is3d = ax.name == "3d"
    d = 3 if is3d else 2
    k = len(run.q)
    idx = np.unique(np.linspace(0, k - 1, max(2, min(n_frames, k))).round().astype(int))
    poses = [joint_points(robot, run.q[i])[:, :d] for i in idx]
    sub = np.unique(np.linspace(0, k - 1, min(k, trace_samples)).round().astype(int))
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
        ax.set_xlabel("x [m]", fontsize=8, labelpad=-2)
        ax.set_ylabel("y [m]", fontsize=8, labelpad=-2)
        ax.set_zlabel("z [m]", fontsize=8, labelpad=-2)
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
    """The arm along each run, one panel per method in the method's colour, the final
    configuration highlighted, the desired path in black (Fig. 3.1)."""
    return _save(strobe_figure(robot, runs, title, n_frames), path, tight=False)


def strobe_figure(robot, runs, title: str = "Stroboscopic view", n_frames: int = 12):
    """The figure of :func:`save_strobe`, laid out (the caller closes or saves it)."""
    from matplotlib.lines import Line2D

    runs = list(runs)
    is3d = robot.m == 3
    fig = plt.figure(figsize=(3.6 * len(runs) + 0.4, 4.4))
    for j, run in enumerate(runs):
        ax = fig.add_subplot(1, len(runs), j + 1, **({"projection": "3d"} if is3d else {}))
        strobe_panel(ax, robot, run, n_frames=n_frames)
    keys = [Line2D([], [], color="0.35", lw=1.4, ls="--", marker="o", ms=3),
            Line2D([], [], color="0.3", lw=1.0, alpha=0.3, marker="o", ms=2),
            Line2D([], [], color="0.3", lw=3.2, marker="o", ms=4.5),
            Line2D([], [], color="0.3", lw=1.3, ls=":"), Line2D([], [], color="k", lw=1.8)]
    fig.legend(keys, ["initial configuration", "intermediate (method colour)", "final configuration",
                      "path of the elbow", "desired path"],
               loc="lower center", ncol=5, fontsize=8, frameon=False)
    _suptitle(fig, title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))  # room for the legend below the panels
    return fig


def save_preview_sweep(runs, path, title: str = "MBP with different preview windows T",
                       show_tau: bool = True) -> Path:
    """‖q̇‖ (and ‖τ‖) of MBP for several previews T (Figs. 3.4, 3.6, 3.10), colour = T."""
    runs = list(runs)
    nrow = 2 if show_tau else 1
    fig, axes = plt.subplots(nrow, 1, figsize=(8, 3.4 * nrow + 0.3), sharex=True, squeeze=False)
    cmap = plt.get_cmap("viridis")
    vq, vt = [], []
    for i, run in enumerate(runs):
        c = cmap(i / max(1, len(runs) - 1))
        T = run.params.get("preview")
        rec = _record(run)
        lab = f"T = 0 ({rec.label if rec else run.method.upper()})" if T is None else f"T = {T:g} s"
        if not run.ok:
            lab += f" (diverged at {run.diverged_at:.2f} s)"
        v = norms(run.qd)
        vq.append(v)
        axes[0, 0].plot(run.t, v, color=c, lw=1.3, label=lab)
        if show_tau:
            tn = norms(run.tau)
            vt.append(tn)
            axes[1, 0].plot(run.t, tn, color=c, lw=1.3, label=lab)
    _clip_axis(axes[0, 0], vq)
    axes[0, 0].set_ylabel("‖q̇‖ [rad/s]")
    if show_tau:
        _clip_axis(axes[1, 0], vt)
        axes[1, 0].set_ylabel("‖τ‖ [Nm]")
    for ax in axes[:, 0]:
        ax.grid(alpha=0.3)
        ax.set_xlim(left=0)
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=7, ncol=2, loc="best")
    axes[0, 0].set_title(title)
    return _save(fig, path)


def _save(fig, path, tight: bool = True) -> Path:
    try:
        path = claim(path)  # refuses to overwrite an existing file without --force
        if tight:
            fig.tight_layout()
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path
