"""Figures of Ch. 2 (reusable by Ch. 3): each draws on an ``Axes`` the caller owns; the ``save_*`` helpers
build a whole figure, write a PNG and close it (backend Agg: no window).

Example:
    >>> import matplotlib.pyplot as plt
    >>> from labkit.model.robot import load
    >>> fig, ax = plt.subplots()
    >>> strobe(ax, load("planar3r"), [[0.785, 0.785, 0.785], [0.5, 0.9, 1.0]])  # doctest: +ELLIPSIS
    <Axes: ...>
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

from labkit import outputs  # noqa: E402
import pinocchio as pin  # noqa: E402

from labkit.errors import InputError  # noqa: E402
from labkit.figures.labels import mark_variant  # noqa: E402
from labkit.study.causes import LABELS, STYLE  # noqa: E402

# thesis colours: MVC cyan, profile black, initial arm blue, final arm green; MVC_v its own
# colour, since on velocity-limited arcs the profile runs along it and would hide a cyan dotted line
MVC_COLOR = "#00a5c8"
MVC_V_COLOR = "#e6550d"
PROFILE_COLOR = "black"
START_COLOR = "#1f4fd1"
END_COLOR = "#1a9a3a"
#: one colour per joint, none of them a method's (red, blue, green, purple, pink): a joint's line beside a
#: method's must not read as that method (tests/cli/test_figures_read.py holds it to the records)
JOINT_COLORS = ["#ff7f0e", "#8c564b", "#17becf", "#bcbd22", "#7f7f7f", "#000000", "#e6ab02"]


def wrap_title(title: str, width_in: float, fontsize: float = 11.0) -> str:
    """``title`` in lines that fit ``width_in`` inches at ``fontsize`` (a glyph ≈ 0.55 em), so a long title does not
    widen the figure and squeeze the axes; never inside ``$...$``; the caller's line breaks kept.

    Example:
        >>> print(wrap_title("Normalized joint velocities and torques vs s, ACC on ur10 'line'", 3.0))
        Normalized joint velocities and
        torques vs s, ACC on ur10 'line'
    """
    import re
    import textwrap

    if "\n" in title:
        return "\n".join(wrap_title(line, width_in, fontsize) for line in title.split("\n"))
    chars = max(20, int(width_in * 72.0 / (0.55 * fontsize)))
    # a line break inside $...$ would leave two halves of a formula that mathtext cannot parse
    glue = "\x00"
    held = re.sub(r"\$[^$]*\$", lambda m: m.group(0).replace(" ", glue), title)
    return ("\n".join(textwrap.wrap(held, chars, break_on_hyphens=False)) or held).replace(glue, " ")


def set_title(ax, title: str | None, fontsize: float = 10.0):
    """A title wrapped to the width of ``ax`` (none for an empty ``title``); returns ``ax``."""
    if title:
        width = ax.get_position().width * ax.figure.get_figwidth()
        ax.set_title(wrap_title(title, width, fontsize), fontsize=fontsize)
    return ax


# -- phase plane ---------------------------------------------------------------------------------
def phase_plane(ax, topp, title: str | None = None, mvc_cap: float | None = None):
    """Phase plane (s, ṡ) of a TOPP solution (Fig. 2.1, 2.4 d-f): MVC_t solid, MVC_v dotted over ṡ*(s) (they coincide
    where velocity limits bind), only where imposed (after a refinement: the imposed bounds'). ``mvc_cap`` clips MVCs
    far above the profile (Fig. 2.13: "MVC_t is too high to be shown"); default 3 × max ṡ*."""
    s = np.asarray(topp.grid, float)
    sd = np.asarray(topp.sd, float)
    cap = mvc_cap if mvc_cap is not None else 3.0 * max(float(np.nanmax(sd)), 1e-9)
    raw_t, raw_v = topp.mvc_t, topp.mvc_v if topp.velocity_limits else None
    mvc_t, mvc_v = _clip(raw_t, cap), _clip(raw_v, cap)
    if mvc_t is not None:
        ax.plot(s, mvc_t, "-", color=MVC_COLOR, lw=1.6, zorder=2, label=r"MVC$_t$ (torque)")
    ax.plot(s, sd, "-", color=PROFILE_COLOR, lw=1.3, zorder=3,
            label=rf"optimal $\dot s^*(s)$, $t_f$ = {float(topp.tf):.4f} s")
    if mvc_v is not None and np.any(np.isfinite(mvc_v)):
        tight = any(d.get("action") == "bound" and d.get("bound") == "velocity"
                    for d in topp.refinements)
        ax.plot(s, mvc_v, ":", color=MVC_V_COLOR, lw=2.0, zorder=4,
                label=r"MVC$_v$ (velocity" + (", tightened bounds TOPP imposed)" if tight else ")"))
    capped = is_capped(raw_t, cap) or is_capped(raw_v, cap)
    ax.set_xlabel("path parameter $s$ [-]")
    ax.set_ylabel(r"$\dot s$ [1/s]")
    ax.set_xlim(s[0], s[-1])
    if capped:
        # the plateau is the display cap, not a bound: shade above it and say so
        top = 1.12 * cap
        ax.axhspan(cap, top, color="0.85", alpha=0.6, lw=0, zorder=1)
        ax.axhline(cap, color="0.45", ls=(0, (4, 3)), lw=0.9, zorder=1)
        ax.text(0.5 * (s[0] + s[-1]), 0.5 * (cap + top), r"MVC above this line (drawn capped at 3 max $\dot s^*$)",
                ha="center", va="center", fontsize=8, color="0.25", zorder=5)
        ax.set_ylim(0, top)
    else:
        ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    # below the axes: inside, 'best' still covers an MVC dip or the profile's switch points
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, fontsize=8, frameon=False)
    return set_title(ax, title)


def is_capped(v, cap) -> bool:
    """Whether an MVC rises above the display cap anywhere (then the figure marks the cap)."""
    return v is not None and bool(np.any(np.asarray(v, float) > cap))  # NaN (no MVC there) is not above


def _clip(v, cap):
    if v is None or np.size(v) == 0:
        return None
    return np.minimum(np.asarray(v, float), cap)  # +inf: no bound binds there, the curve is above the plot


# -- stroboscopic view ---------------------------------------------------------------------------
def joint_points(robot, q) -> np.ndarray:
    """The joint origins and the task point at q, shape (n + 2, 3): base, joints 1..n, flange (the arm's polyline)."""
    q = robot.check_q(q)
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    pts = [np.zeros(3)] + [data.oMi[i].translation.copy() for i in range(1, model.njoints)]
    pts.append(data.oMf[robot.frame_id].translation.copy())
    return np.array(pts)


def strobe(ax, robot, qs, path_xyz=None, n_frames: int = 10, title: str | None = None):
    """Stroboscopic view (Fig. 2.4 a-c, 2.8, 2.12): ``n_frames`` poses of ``qs``, first blue, last green."""
    qs = np.atleast_2d(np.asarray(qs, float))
    if qs.shape[1] != robot.dof:
        raise InputError(f"strobe: configurations must have {robot.dof} columns for {robot.name}, "
                         f"got {qs.shape[1]}")
    is3d = getattr(ax, "name", "") == "3d"
    k = qs.shape[0]
    idx = np.unique(np.linspace(0, k - 1, max(2, min(n_frames, k))).round().astype(int))
    for j, i in enumerate(idx):
        pts = joint_points(robot, qs[i])
        first, last = j == 0, j == len(idx) - 1
        c = START_COLOR if first else END_COLOR if last else "0.55"
        lw = 2.6 if (first or last) else 1.3
        lab = "initial configuration" if first else "final configuration" if last else None
        if is3d:
            ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color=c, lw=lw, ms=3, label=lab)
        else:
            ax.plot(pts[:, 0], pts[:, 1], "-o", color=c, lw=lw, ms=3.5, label=lab,
                    zorder=3 if (first or last) else 2)
    if path_xyz is not None:
        p = np.atleast_2d(np.asarray(path_xyz, float))
        if is3d:
            z = p[:, 2] if p.shape[1] > 2 else np.zeros(len(p))
            ax.plot(p[:, 0], p[:, 1], z, "k-", lw=2.2, label="Cartesian path")
        else:
            ax.plot(p[:, 0], p[:, 1], "k-", lw=2.2, label="Cartesian path", zorder=4)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if is3d:
        ax.set_zlabel("z [m]")
        _equal_3d(ax)
    else:
        ax.plot([0], [0], "ks", ms=7)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return set_title(ax, title)


def _equal_3d(ax):
    lims = np.array([ax.get_xlim3d(), ax.get_ylim3d(), ax.get_zlim3d()])
    c, r = lims.mean(axis=1), 0.5 * (lims[:, 1] - lims[:, 0]).max()
    for set_lim, ci in zip((ax.set_xlim3d, ax.set_ylim3d, ax.set_zlim3d), c):
        set_lim(ci - r, ci + r)


# -- normalized velocities and torques -----------------------------------------------------------
def normalized(ax_qd, ax_tau, topp, robot, against: str = "s", tau_scale: float = 1.0,
               qd_scale: float = 1.0, title: str | None = None):
    """q̇_i/q̇_max,i and τ_i/τ_max,i against s or t (Fig. 2.5, 2.14), the imposed ±scale dashed."""
    if against not in ("s", "t"):
        raise InputError(f"normalized: against must be 's' or 't', got {against!r}")
    x = np.asarray((topp.s if topp.s_t is None else topp.s_t) if against == "s" else topp.t, float)
    qd = np.asarray(topp.qd, float) / robot.qd_max
    tau = np.asarray(topp.tau, float) / robot.tau_max
    xl = "path parameter $s$ [-]" if against == "s" else "time $t$ [s]"
    for ax, y, sc, lab in ((ax_qd, qd, qd_scale, r"$\dot q_i / \dot q_{i,\max}$"),
                           (ax_tau, tau, tau_scale, r"$\tau_i / \tau_{i,\max}$")):
        if ax is None:
            continue
        for i in range(y.shape[1]):
            ax.plot(x, y[:, i], color=JOINT_COLORS[i % len(JOINT_COLORS)], lw=1.3, label=f"joint {i + 1}")
        if sc:
            for v in (sc, -sc):
                ax.axhline(v, color="0.3", ls="--", lw=0.9, label="imposed bound" if v > 0 else None)
        else:  # no line for a bound that was not imposed (Table 2.1: torque only), and a word why
            say_unbounded(ax, "not bounded: no limit imposed in this plan")
        ax.set_ylabel(lab)
        ax.set_xlabel(xl)
        ax.set_xlim(x[0], x[-1])
        top = max(1.0, sc or 0.0, float(np.nanmax(np.abs(y))) if y.size else 1.0)
        ax.set_ylim(-1.12 * top, 1.12 * top)
        ax.grid(alpha=0.3)
        # outside the axes: inside, 'best' still lands on the ±1 bound lines the curves ride on
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0,
                  frameon=False)
    set_title(ax_qd or ax_tau, title)
    return ax_qd, ax_tau


def say_unbounded(ax, text: str) -> None:
    """A boxed word in the top right corner of ``ax`` where a bound was not imposed."""
    ax.text(0.99, 0.97, text, transform=ax.transAxes, ha="right", va="top", fontsize=8, color="0.25",
            bbox={"facecolor": "white", "edgecolor": "0.7", "alpha": 0.9, "pad": 2})


# -- whole figures written to PNG ----------------------------------------------------------------
def _save(fig, path, layout: str = "bbox") -> Path:
    """``fig`` as a PNG at ``path`` through labkit.outputs (atomic; refused over a file without --force), closed;
    ``layout``: "bbox" crops to the drawing, "tight" lays it out first, "" keeps its own (Ch. 3's figures)."""
    mark_variant(fig)
    try:
        if layout == "bbox":
            return outputs.save_figure(fig, path, dpi=110, bbox_inches="tight")
        outputs.claim(path)  # before the layout work
        if layout == "tight":
            fig.tight_layout()
        return outputs.save_figure(fig, path, dpi=110)
    finally:
        plt.close(fig)


def save_phase_plane(topp, path, title: str = "Phase plane (cf. thesis Fig. 2.1/2.4)") -> Path:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    phase_plane(ax, topp, title=title)
    return _save(fig, path)


def save_strobe(robot, qs, path, path_xyz=None, title: str = "Stroboscopic view (cf. thesis Fig. 2.4/2.8)",
                n_frames: int = 10) -> Path:
    fig = plt.figure(figsize=(6.5, 6))
    ax = fig.add_subplot(111, projection="3d" if robot.m >= 3 else None)
    strobe(ax, robot, qs, path_xyz=path_xyz, n_frames=n_frames, title=title)
    return _save(fig, path)


def save_normalized(topp, robot, path, against: str = "s", tau_scale: float = 1.0, qd_scale: float = 1.0,
                    title: str = "Normalized joint velocities and torques (cf. thesis Fig. 2.5/2.14)") -> Path:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    normalized(a1, a2, topp, robot, against=against, tau_scale=tau_scale, qd_scale=qd_scale, title=title)
    a1.set_xlabel("")
    return _save(fig, path)


def save_sweep(xs, tfs, path, xlabel: str, title: str, failed=None, causes=None) -> Path:
    """t_f against a parameter (Fig. 2.11), failures on the axis shaded by ``causes`` (LABELS codes; None: worked)."""
    xs = np.asarray(xs, float)
    tfs = np.asarray([np.nan if v is None else v for v in tfs], float)
    fig, ax = plt.subplots(figsize=(6, 4))
    ok = np.isfinite(tfs)
    ax.plot(xs[ok], tfs[ok], "o-", color="black", ms=4, label=r"$t_f^*$")
    bad = ~ok if failed is None else np.asarray(failed, bool)
    if bad.any():
        kinds = (["topp"] * len(xs) if causes is None else [c or "error" for c in causes])
        mark_failures(ax, xs, [k if b else None for k, b in zip(kinds, bad)],
                      8, lambda code, n: "no $t_f$: " + LABELS[code].replace("Q_γ", r"$Q_\gamma$"),
                      shade=float(np.min(np.diff(xs))) if len(xs) > 1 else 1.0, alpha=0.08)
    if ok.any():
        i = int(np.nanargmin(tfs))
        ax.plot([xs[i]], [tfs[i]], "*", color="#d4a000", ms=14, label=f"best: {xs[i]:g} → {tfs[i]:.4f} s")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(r"$t_f^*$ [s]")
    set_title(ax, title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    return _save(fig, path)


#: the strip along the bottom of a t_f plot where the points without a t_f are marked (axes fraction)
FAIL_STRIP = 0.09


def mark_failures(ax, xs, kinds, ms, label, shade=None, alpha=0.07):
    """``xs`` whose kind (a LABELS code; None: ok) says why they have no t_f, by cause, labelled ``label(code, count)``,
    ``shade`` wide, in a grey strip below every t_f (no failure reads as short); call after the limits are set."""
    if all(k is None for k in kinds):
        return
    y0, y1 = ax.get_ylim()
    ax.set_ylim(y0 - FAIL_STRIP * (y1 - y0) / (1 - FAIL_STRIP), y1)
    ax.set_yticks([t for t in ax.get_yticks() if y0 <= t <= y1])  # no t_f value on the strip
    ax.add_patch(plt.Rectangle((0, 0), 1, FAIL_STRIP, transform=ax.transAxes, color="0.93", lw=0, zorder=0))
    for code in LABELS:
        sel = np.array([k == code for k in kinds])
        if not sel.any():
            continue
        colour, marker = STYLE[code]
        ax.plot(xs[sel], np.full(sel.sum(), FAIL_STRIP / 2), marker, color=colour, ms=ms, ls="none",
                transform=ax.get_xaxis_transform(), label=label(code, int(sel.sum())))
        for x in xs[sel] if shade is not None else ():
            ax.axvspan(x - 0.5 * shade, x + 0.5 * shade, color=colour, alpha=alpha, lw=0)


# -- several methods on one path -------------------------------------------------------------------
def profiles(ax, runs, title: str | None = None):
    """ṡ*(s) of ``runs`` ((record, result)) on one path (Fig. 2.4 d-f, 2.8 e-h), styled per method, MVC_v dotted."""
    for m, r in runs:
        t = r.topp
        s, sd = np.asarray(t.grid, float), np.asarray(t.sd, float)
        ax.plot(s, sd, m.style or "-", color=m.colour, lw=1.6, label=f"{m.label}: $t_f$ = {float(t.tf):.4f} s")
        if t.velocity_limits:
            ax.plot(s, _clip(t.mvc_v, 3.0 * max(float(np.nanmax(sd)), 1e-9)), ":", color=m.colour, lw=0.9)
    ax.set_xlabel("path parameter s [-]")
    ax.set_ylabel(r"$\dot s^*$ [1/s]")
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return set_title(ax, title)


def save_profiles(runs, path, title: str = "Optimal profiles of the methods (cf. thesis Fig. 2.4)") -> Path:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    profiles(ax, runs, title=title)
    return _save(fig, path)
