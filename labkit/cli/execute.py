"""``labkit execute``: plan as ``labkit plan`` does, then play the trajectory on a plant under a joint controller
(:mod:`labkit.ch2.execute`); the Cartesian error, planned against executed torques and joints, clipping at τ_max.

Example (shell):
    labkit execute --robot lwr4 --task line --method acc --tau-scale 0.95 --qd-scale 0.95
    labkit execute --robot lwr4 --task line --controller pd --mismatch default --out figs --gif
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from labkit import outputs
from labkit.cli import choices as _choices
from labkit.cli import media
from labkit.cli import vocabulary as V
from labkit.cli.common import busy, comma_list, console, print_files, print_json, print_pairs, set_signature, warn
from labkit.cli.errors import namer, render_messages
from labkit.cli.plan import (PLAN_OPTIONS, against_thesis, bounds_text, params_text, plan_from_options,
                             plan_task_panel, print_task_list, thesis_line)
from labkit.cli.sweep import plan_parameters
from labkit.errors import InputError
from labkit.figures import labels

#: the options ``labkit execute`` adds to ``labkit plan``'s
_RUN = f"{V.RUN}: the plan played on a plant at 1 ms under a joint controller, torques clipped at τ_max"
EXEC_OPTIONS = {
    "controller": (V.opt("--controller", "computed-torque", autocompletion=_choices.controllers, panel=_RUN,
                         help="computed-torque | pd (FRI-like position loop)"), str),
    "bandwidth": (V.opt("--bandwidth", None, panel=_RUN,
                        help="ω [rad/s] of the joint error, damping ratio 1 (default 20; pd 30)"), Optional[float]),
    "mismatch": (V.opt("--mismatch", "none", panel=_RUN,
                       help="none | default | payload=KG,friction=NMS,torque-delay=SAMPLES"), str),
    "plant": (V.opt("--plant", "pybullet", autocompletion=_choices.plants, panel=_RUN), str),
    "hold": (V.opt("--hold", 0.0, panel=_RUN, help="seconds to hold the final pose after t_f"), float),
    "joint_limits": (V.opt("--joint-limits", "stop", panel=_RUN,
                           help="stop where a joint leaves its range, as the arm does | report"), str),
    "robot_file": (V.opt("--robot-file", None, panel=plan_task_panel()), Optional[Path]),
    "as_json": (V.opt("--json", False), bool),
    "out": (V.opt("--out", None), Optional[Path]),
    "figures": (V.opt("--figures", "joints,path"), str),
    "force": (V.opt("--force", False), bool),
}


def execute_cmd(**kw):
    """Plan a time-optimal motion (as labkit plan), then play it on the PyBullet plant at 1 ms under a
    joint controller, torques clipped at τ_max, with an optional model mismatch; report the mean,
    peak and final Cartesian error (thesis Sec. 2.4, Figs. 2.16-2.21, Table 2.8).

    Exit code: 0 when the run completed, 1 when the plant diverged (the report is still printed),
    2 for bad input."""
    from labkit.ch2.execute import JOINT_LIMITS, controller_name, execute, gains
    from labkit.cli.common import err_console
    from labkit.figures import execute as F
    from labkit.model.robotfile import robot_from_options
    from labkit.sim.plant import Mismatch, check_plant

    controller = controller_name(kw["controller"])
    if kw["joint_limits"] not in JOINT_LIMITS:
        raise InputError(name="joint_limits", value=kw["joint_limits"], expected="one of " + ", ".join(JOINT_LIMITS))
    mismatch = Mismatch.parse(kw["mismatch"])
    which = comma_list(kw["figures"], "--figures", F.FIGURES)
    rob = robot_from_options(kw.get("robot"), kw.get("robot_file"))
    if rob is not None:
        gains(rob, controller, kw["bandwidth"])  # refuse a bad --bandwidth before planning
    if rob is not None or kw.get("robot"):
        check_plant(rob or kw["robot"], kw["plant"])  # and a plant that cannot carry the robot
    folder = outputs.folder(kw["out"])
    settings = media.check(kw, folder)
    opts = {k: kw[k] for k in PLAN_OPTIONS if k in kw}
    with busy("planning: the method's joint path, then TOPP"):
        pr, names = plan_from_options(**opts, robot_obj=rob, with_names=True)
    ex_stem = labels.stem(pr.robot.name, pr.task, labels.tag(pr.method_record, pr.params), "executed")
    if folder is not None:  # refused before the run, not after it
        for f in [folder / f"{ex_stem}_{w}.png" for w in which] + media.paths(settings, folder, ex_stem):
            outputs.claim(f)
    with busy(f"executing on the {kw['plant']} plant at 1 ms"):
        ex = execute(pr, controller=controller, mismatch=mismatch, plant=kw["plant"], hold=kw["hold"],
                     bandwidth=kw["bandwidth"], joint_limits=kw["joint_limits"])
    files = F.write_figures(ex, folder, which) if folder is not None else []
    if settings:
        s = ex.summary()
        cap = (f"{pr.method.upper()} on {pr.robot.name} '{pr.task}' ({bounds_text(pr)}) executed: {controller}, "
               f"mismatch {mismatch.describe()}; "
               f"mean error {s['mean_error'] * 1000:.2g} mm"
               # the frames end where the run did: the caption says why, not only the error so far
               + (f"; {ex.status.split(';')[0]}" if ex.diverged_at is not None or ex.stopped_at is not None else ""))
        files += media.write(settings, pr.robot, ex.t, ex.q, folder, ex_stem, cap,
                             path_xyz=[pr.robot.task_point(q) for q in ex.ref.q[:: 10]],
                             ref_q=ex.ref.q[: len(ex.t)],
                             extra=replay_info(s))
    summ = render_messages(ex.summary(), names)
    summ["plan"] = pr.summary(namer=namer(names))
    summ["figures"] = [str(f) for f in files]
    summ["thesis"] = against_thesis(pr, opts, rob)  # the planned t_f beside the thesis' (Table 2.8 on the LWR line)
    if kw.get("as_json"):
        print_json(summ)
    else:
        _print(console, summ)
    if ex.diverged_at is not None or ex.stopped_at is not None:
        # a valid plan the arm could not play through: the report above, then exit code 1
        err_console.print(f"[red]{escape(ex.status)}[/red]")
        raise typer.Exit(1)


def replay_info(s: dict) -> dict:
    """The run's numbers the HTML replay shows beside its caption, named with their units."""
    return {"t_f [s]": s["tf"], "mean error [mm]": 1000 * s["mean_error"], "peak error [mm]": 1000 * s["peak_error"],
            "final error [mm]": 1000 * s["final_error"], "clipped at τ_max [% of samples]": 100 * s["clipped_fraction"]}


def _print(console, s: dict) -> None:
    from labkit.ch2.limits import ranges_text

    p = s["plan"]
    console.print(f"[bold]{s['method'].upper()}[/bold] on [bold]{s['robot']}[/bold], task [bold]{s['task']}[/bold] "
                  f"({s['impl']}): {escape(params_text(p['params']))}; planned with {s['tau_scale']:g}·τ_max"
                  + (f", {s['qd_scale']:g}·q̇_max" if p["velocity_limits"] else "") + ", then executed")
    g = s["gains"]
    rows = [
        ("t_f", f"{s['tf']:.4f} s (planning took {sum(s['plan_timing_s'].values()):.2f} s)"),
        ("plant", f"{s['plant']} at T_s = {s['dt'] * 1000:g} ms, mismatch: {s['mismatch_text']}"),
        ("controller", f"{s['controller']}, ω = {g['bandwidth']:g} rad/s, damping ratio 1"),
        ("Cartesian error", f"mean {s['mean_error'] * 1000:.4g} mm, peak {s['peak_error'] * 1000:.4g} mm "
                            f"(t = {s['peak_error_t']:.3f} s), final {s['final_error'] * 1000:.4g} mm (at t_f)"),
        ("joint error", f"max |q_planned − q| {s['max_joint_error'] * 1000:.4g} mrad"),
        ("torques", f"planned peak {s['planned_max_tau_ratio']:.3f}·τ_max, commanded peak "
                    f"{s['max_command_ratio']:.3f}·τ_max; clipped at τ_max in {100 * s['clipped_fraction']:.2f} % "
                    f"of the samples; max |τ − τ_planned| {s['max_tau_diff_ratio']:.3f}·τ_max"),
        ("playback", f"{s['playback_wall_s']:.3f} s wall for {s['t_end']:.3f} s simulated: "
                     f"{s['real_time_factor']:.1f}× real time"),
        ("joint ranges", f"planned: {ranges_text(p['q_limit_violations'])}; executed: "
                         f"{ranges_text(s['q_limit_violations'])}"),
        ("status", s["status"]),
    ]
    print_pairs([(k, escape(v)) for k, v in rows], console)
    line = thesis_line(s)
    if line:
        console.print(f"• {escape(line)}", soft_wrap=True)
    warn(p.get("warnings", []), console)
    for n in p.get("notes", []) + s.get("notes", []):
        console.print(f"• {escape(str(n))}")
    print_files(s["figures"])


def register(app):
    app.command("execute", lists=print_task_list)(set_signature(execute_cmd, plan_parameters({**EXEC_OPTIONS, **media.OPTIONS})))
