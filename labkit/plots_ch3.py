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
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib  # noqa: E402

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np

from .outputs import claim  # noqa: E402

from .metrics import norms  # noqa: E402

#: one colour per method, the same in every figure
METHOD_COLORS = {"mtn": "#d62728", "mtnd": "#1f77b4", "mbp": "#2ca02c", "mbpd": "#9467bd"}
METHOD_STYLES = {"mtn": "-", "mtnd": "--", "mbp": "-", "mbpd": "-."}


def _label(run) -> str:
    lab = run.method.upper()
    if run.params.get("preview") is not None:
        lab += f" (T = {run.params['preview']:g} s)"
    if not run.ok:
        lab += f", diverged at {run.diverged_at:.2f} s"
    return lab


def _mark_end(ax, run):
    if not run.ok:
        ax.axvline(run.t[-1], color=METHOD_COLORS.get(run.method, "k"), lw=0.8, ls=":")


def _clip_axis(ax, curves, factor=20.0):
    """Keep a blow-up from flattening the other curves: when one run's peak is more than
    ``factor`` × another's, switch to a log axis (every curve stays readable)."""
    peaks = [float(np.nanmax(c)) for c in curves if len(c) and np.nanmax(c) > 0]
    if len(peaks) >= 2 and max(peaks) > factor * min(peaks):
        pos = np.concatenate([np.asarray(c)[np.asarray(c) > 0] for c in curves if len(c)])
        ax.set_yscale("log")
        ax.set_ylim(max(np.percentile(pos, 2), 1e-4 * max(peaks)), 2 * max(peaks))
        ax.text(0.99, 0.03, "log scale: the peaks differ by more than 20×", ha="right", va="bottom",
                transform=ax.transAxes, fontsize=7, color="0.35")


def norms_over_time(ax_qd, ax_tau, runs, title: str | None = None):
    """‖q̇(t)‖ on ``ax_qd`` and ‖τ(t)‖ on ``ax_tau`` for every run (Figs. 3.2-3.3)."""
    vq, vt = [], []
    for run in runs:
        c, ls = METHOD_COLORS.get(run.method, None), METHOD_STYLES.get(run.method, "-")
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
        ax_qd.set_title(title)


def save_norms(runs, path, title: str = "Joint velocity and torque norms") -> Path:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    norms_over_time(a1, a2, runs, title)
    return _save(fig, path)


def save_joints(runs, path, title: str = "Joint positions") -> Path:
    """Joint positions q_i(t) of each run in its own panel (Figs. 3.9, 3.13)."""
    runs = list(runs)
    fig, axes = plt.subplots(len(runs), 1, figsize=(8, 2.3 * len(runs) + 0.8), sharex=True,
                             squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, run in zip(axes[:, 0], runs):
        for i in range(run.q.shape[1]):
            ax.plot(run.t, run.q[:, i], color=colors[i % len(colors)], lw=1.4, label=f"q{i + 1}")
        ax.set_ylabel("q [rad]")
        ax.set_title(_label(run), fontsize=9, loc="left")
        ax.grid(alpha=0.3)
        _mark_end(ax, run)
    axes[0, 0].legend(fontsize=7, ncol=min(7, runs[0].q.shape[1]), loc="upper right")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    return _save(fig, path)


def save_strobe(robot, runs, path, title: str = "Stroboscopic view", n_frames: int = 12) -> Path:
    """The arm along each run, one panel per method, the desired path in black (Fig. 3.1)."""
    from .plots import strobe

    runs = list(runs)
    is3d = robot.m == 3
    fig = plt.figure(figsize=(3.6 * len(runs), 4.0))
    for j, run in enumerate(runs):
        ax = fig.add_subplot(1, len(runs), j + 1, **({"projection": "3d"} if is3d else {}))
        strobe(ax, robot, run.q, path_xyz=run.x_d, n_frames=n_frames, title=_label(run))
        if j:
            leg = ax.get_legend()
            if leg is not None:
                leg.remove()
    fig.suptitle(title)
    return _save(fig, path)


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
        lab = "T = 0 (MTN)" if T is None else f"T = {T:g} s"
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


def _save(fig, path) -> Path:
    try:
        path = claim(path)  # refuses to overwrite an existing file without --force
        fig.tight_layout()
        fig.savefig(path, dpi=110)
    finally:
        plt.close(fig)
    return path
