"""The class challenge's report figure (``labkit grade --challenge --out DIR``): per path, the
student's phase plane (ṡ over s with the MVC, Fig. 2.1/2.4) and strobe (Fig. 2.4/2.8) beside the
baseline's, so a faster or an infeasible method shows where its time goes.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from labkit.figures.ch2 import _save, phase_plane, plt, strobe  # the Agg backend
from labkit.model.robot import load
from labkit.paths.geometry import from_spec


def _baseline_for_figure(case, base, config):
    """The baseline's joint path and TOPP: computed here with the reference, else from the handout's samples."""
    if base.topp is not None:
        return base.jpath, base.topp
    q = base.details.get("q")
    if q is None:
        return None, None
    from labkit.ch2 import topp as T
    from labkit.ch2.joint_path import JointPath

    q = np.asarray(q, float)
    jp = JointPath(np.linspace(0.0, 1.0, q.shape[0]), q)
    try:
        return jp, T.solve(load(case.robot), jp, tau_scale=config.tau_scale, qd_scale=config.qd_scale,
                           velocity_limits=True, grid=config.grid)
    except Exception:  # noqa: BLE001 — a figure must not fail the grading it reports
        return jp, None


def _panel(fig, pos, robot, path, jp, topp, who: str, why: str):
    ax = fig.add_subplot(2, 2, pos)
    if topp is not None:
        phase_plane(ax, topp, title=f"{who}: phase plane, t_f = {topp.tf:.4f} s")
    else:
        ax.axis("off")
        ax.text(0.5, 0.5, f"{who}: no timed motion\n{why}", ha="center", va="center", wrap=True, fontsize=9)
    ax3 = fig.add_subplot(2, 2, pos + 2, projection="3d" if robot.m >= 3 else None)
    if jp is not None:
        strobe(ax3, robot, jp.q, path_xyz=path.x(np.linspace(0.0, 1.0, 200)), n_frames=8,
               title=f"{who}: strobe")
    else:
        ax3.axis("off")


def save_path_figure(case, base, run, config, file) -> Path:
    """One path's figure: the student's (left) and the baseline's (right) phase plane and strobe."""
    robot, path = load(case.robot), from_spec(case.spec)
    fig = plt.figure(figsize=(12, 10))
    fig.subplots_adjust(hspace=0.45)
    verdict = f"t_f = {run.tf:.4f} s" if run.feasible else f"infeasible: {run.why}"
    _panel(fig, 1, robot, path, run.jpath, run.topp if run.feasible else None, "yours", run.why)
    bjp, btopp = _baseline_for_figure(case, base, config)
    _panel(fig, 2, robot, path, bjp, btopp, "baseline (PGV δ = 0)", "")
    fig.suptitle(f"challenge {case.label}: yours {verdict}; baseline t_f = {base.tf:.4f} s", fontsize=11)
    return _save(fig, file)


def figure_name(k: int) -> str:
    """The file name of path ``k``'s figure (1-based)."""
    return f"challenge_path{k}.png"


def write_report(report, out) -> list:
    """A figure per path of a challenge report graded with ``keep_runs`` into the folder ``out``."""
    from labkit.grading.challenge import load_config

    config = report.challenge_config or load_config()
    out = Path(out)  # labkit.outputs makes the folder as it writes the first figure
    return [save_path_figure(case, base, run, config, out / figure_name(k))
            for k, (case, base, run) in enumerate(report.runs, 1)]
