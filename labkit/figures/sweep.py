"""Figures of a sweep (Fig. 2.11): t_f against one parameter, or a heat map over two (with more axes, the best
t_f over the others, as the title says), every point without t_f marked by its cause
(:mod:`labkit.study.causes`) in its own colour and marker, counted in the legend."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from labkit.figures.ch2 import _save, mark_failures, plt, set_title  # the Agg backend
from labkit.study import causes

BEST_COLOR = "#d4a000"


def _label(axis) -> str:
    return axis.name + (" (log scale)" if axis.scale == "log" else "")


def _title(res, extra: str = "") -> str:
    p = res.problem
    where = p.task if p.path is None else (p.task or "path from a task file")
    n = res.summary()
    swept = {a.name for a in res.axes}
    fixed = {k: v for k, v in p.record.used(p.base_params()).items() if k not in swept and k != "D"}
    fixed_text = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in fixed.items())
    return (f"{p.record.label} on {p.robot}, task '{where}': t_f over {n['points']} points, {n['ok']} timed, "
            f"{n['points'] - n['ok']} failed"
            + (f"; {extra}" if extra else "") + (f" ({fixed_text})" if fixed_text else ""))


def line(ax, res) -> None:
    """t_f against the one axis of ``res``, failures marked by cause in a strip below the curve."""
    a = res.axes[0]
    xs = [r["point"][a.name] for r in res.rows]
    numeric = a.numeric
    pos = np.asarray(xs, float) if numeric else np.arange(len(xs), dtype=float)
    tf = np.array([np.nan if r["tf"] is None else r["tf"] for r in res.rows], float)
    ok = np.isfinite(tf)
    if ok.any():
        ax.plot(pos[ok], tf[ok], "o-", color="black", ms=4, lw=1.2, label=r"$t_f^*$")
    step = float(np.min(np.diff(np.sort(pos)))) if pos.size > 1 else 1.0
    mark_failures(ax, pos, [r["cause"] for r in res.rows], 7, _counted,
                  shade=None if a.scale == "log" else step)
    _mark_best(ax, res, lambda r: (pos[r["index"]], tf[r["index"]], f"{a.name} = {_fmt(xs[r['index']])}"), 14)
    if a.scale == "log":
        ax.set_xscale("log")
    if not numeric:
        ax.set_xticks(pos, [str(x) for x in xs])
    ax.set_xlabel(_label(a))
    ax.set_ylabel(r"$t_f^*$ [s]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")


def _counted(code: str, n: int) -> str:
    return f"no $t_f$: {causes.LABELS[code]} ({n})".replace("Q_γ", r"$Q_\gamma$")


def _fmt(v) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _mark_best(ax, res, at, size: float) -> None:
    """The best point's star, and (hollow) the best within the joint ranges; ``at(row)``: a point's (x, y), label."""
    from labkit.study.sweep import beyond_text

    summary = res.summary()
    for key, name, style in (("best", "best", {"color": BEST_COLOR, "mec": "black", "mew": 0.6}),
                             ("best_within_ranges", "best within the joint ranges",
                              {"mfc": "none", "mec": BEST_COLOR, "mew": 1.5})):
        row = summary.get(key)
        if row is not None:
            x, y, said = at(row)
            ax.plot([x], [y], "*", ms=size, ls="none", label=f"{name}: {said} → {row['tf']:.4f} s{beyond_text(row)}",
                    **style)


def heatmap(ax, res) -> str:
    """t_f over ``res``'s first two axes (best over the others), failures by cause; a note for the title ('' for 2)."""
    a, b = res.axes[0], res.axes[1]
    ia = {v: i for i, v in enumerate(a.values)}
    ib = {v: i for i, v in enumerate(b.values)}
    tf = np.full((len(b.values), len(a.values)), np.nan)
    cause = np.full(tf.shape, None, dtype=object)
    for r in res.rows:
        i, j = ib[r["point"][b.name]], ia[r["point"][a.name]]
        if r["tf"] is not None:
            tf[i, j] = np.fmin(tf[i, j], r["tf"])  # the best over the other axes
        elif cause[i, j] is None:
            cause[i, j] = r["cause"]
    im = ax.imshow(np.ma.masked_invalid(tf), origin="lower", aspect="auto", cmap="viridis_r",
                   extent=(-0.5, len(a.values) - 0.5, -0.5, len(b.values) - 0.5), interpolation="nearest")
    cb = ax.figure.colorbar(im, ax=ax, fraction=0.046, pad=0.03)
    cb.set_label(r"$t_f^*$ [s]")
    shown = set()
    for (i, j), code in np.ndenumerate(cause):
        if code is None or np.isfinite(tf[i, j]):
            continue
        colour, marker = causes.STYLE[code]
        ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, color=colour, alpha=0.35, lw=0))
        n = int(sum(1 for c in cause.ravel() if c == code))
        ax.plot([j], [i], marker, color=colour, ms=6, ls="none",
                label=None if code in shown else f"{causes.LABELS[code]} ({n})")
        shown.add(code)
    _mark_best(ax, res, lambda r: (ia[r["point"][a.name]], ib[r["point"][b.name]],
                                   f"{a.name} = {_fmt(r['point'][a.name])}, {b.name} = {_fmt(r['point'][b.name])}"), 15)
    for setter, axis, n in ((ax.set_xticks, a, len(a.values)), (ax.set_yticks, b, len(b.values))):
        every = max(1, int(np.ceil(n / 12)))
        idx = list(range(0, n, every))
        setter(idx, [_fmt(axis.values[k]) for k in idx])
    ax.set_xlabel(_label(a))
    ax.set_ylabel(_label(b))
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=2, frameon=False)
    return "" if len(res.axes) == 2 else "best over " + ", ".join(x.name for x in res.axes[2:])


def save_sweep_figure(res, path) -> Path:
    """The sweep's figure: :func:`line` for one axis, :func:`heatmap` for two or more."""
    if len(res.axes) == 1:
        fig, ax = plt.subplots(figsize=(7, 4.2))
        line(ax, res)
        set_title(ax, _title(res) + " (cf. thesis Fig. 2.11)")
    else:
        fig, ax = plt.subplots(figsize=(7.5, 5.6))
        note = heatmap(ax, res)
        set_title(ax, _title(res, note))
    return _save(fig, path)


#: colours of the tuning phases (labkit.study.tune)
PHASE_COLORS = {"start": "#1f4fd1", "grid": "0.55", "local": "#2ca02c"}
PHASE_LABELS = {"start": "start", "grid": "grid", "local": "coordinate search"}


def save_tune_figure(res, path) -> Path:
    """A tuning run: t_f per plan by phase, the best so far as a step line, failed plans marked below by cause."""
    fig, ax = plt.subplots(figsize=(7, 4.2))
    h = res.history
    n = np.arange(1, len(h) + 1)
    tf = np.array([np.nan if r["tf"] is None else r["tf"] for r in h], float)
    for phase, colour in PHASE_COLORS.items():
        sel = np.array([r.get("phase") == phase for r in h]) & np.isfinite(tf)
        if sel.any():
            ax.plot(n[sel], tf[sel], "o", color=colour, ms=3.5, ls="none",
                    label=f"{PHASE_LABELS.get(phase, phase)} ({int(sel.sum())})")
    if np.isfinite(tf).any():
        run = np.fmin.accumulate(np.where(np.isfinite(tf), tf, np.inf))
        ok = np.isfinite(run)
        ax.step(n[ok], run[ok], where="post", color="black", lw=1.2, label="best so far")
        lo, hi = float(np.nanmin(tf)), float(np.nanmax(tf))
        ax.set_ylim(lo - 0.08 * (hi - lo or lo), min(hi, 3 * lo) + 0.05 * (hi - lo or lo))
    mark_failures(ax, n, [r.get("cause") for r in h], 5, _counted)
    ax.set_xlabel("plan")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # plans are counted, not measured
    ax.set_ylabel(r"$t_f^*$ [s]")
    ax.grid(alpha=0.3)
    # below the axes: inside, it hid the plans of the last steps (top right)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, frameon=False)
    p = res.problem
    best = "no plan succeeded" if res.best is None else f"best {res.best['tf']:.4f} s"
    set_title(ax, f"tune {p.record.label} on {p.robot}, task '{p.task or 'path'}': {res.plans} of {res.budget} "
                  f"plans, {best} (values above 3× the best are off the axes)")
    return _save(fig, path)
