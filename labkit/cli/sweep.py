"""``labkit sweep``: t_f over a grid of method parameters and limit fractions (Fig. 2.11), each failure marked
by its cause; thin: parses, calls :func:`labkit.study.sweep.sweep`, prints. It takes ``labkit plan``'s
options and adds the axes and where to run; the helpers for those options (also ``labkit tune``'s) live here.

Example (shell):
    labkit sweep --robot planar3r --task line --method wpv --axis gamma=0:3:31 --out sweeps/wpv
    labkit sweep --method acc --axis gamma=0.2:1.6:8 --axis null_damping=0.1:100:7:log --workers 2 --out sweeps/acc
    labkit sweep ... --out sweeps/acc --resume        # after an interrupt: plans only what is missing
"""
from __future__ import annotations

import contextlib
import inspect
import math
from pathlib import Path
from typing import List, Optional

import typer
from rich.markup import escape
from rich.table import Table

from labkit import outputs
from labkit.ch2.methods import parameter_names
from labkit.cli import vocabulary as V
from labkit.cli.common import console, options, print_files, print_json, set_signature
from labkit.cli.errors import option_for, render_messages
from labkit.cli.plan import plan_task_panel, print_task_list
from labkit.cli.runner import Interrupted, say
from labkit.errors import InputError, LabkitError

#: options every study command adds to labkit plan's (name -> (typer.Option, annotation))
RUN_OPTIONS = {
    "robot_file": (V.opt("--robot-file", None, panel=plan_task_panel()), Optional[Path]),
    "workers": (V.opt("--workers", None), Optional[int]),
    "scheduler": (V.opt("--scheduler", None), Optional[str]),
    "scheduler_timeout": (V.opt("--scheduler-timeout", 10.0), float),
    "as_json": (V.opt("--json", False), bool),
}
_AXES = f"{V.STUDY}: t_f at every point of the axes (a heat map for two)"
SWEEP_OPTIONS = {
    # not required by the parser, so that --task list runs without one
    "axis": (V.opt("--axis", None, panel=_AXES,
                   help="NAME=LO:HI:N[:log] or NAME=V1,V2,...; NAME a method parameter, tau_scale or qd_scale; "
                        "repeat for more axes (at least one)"), Optional[List[str]]),
    "out": (V.opt("--out", None), Optional[Path]),
    "resume": (V.opt("--resume", False, panel=V.OUTPUT, help="continue the interrupted sweep in --out"), bool),
    "force": (V.opt("--force", False), bool),
}


def plan_parameters(extra: dict, renamed: dict | None = None) -> list:
    """labkit plan's options and ``extra`` as signature parameters, with renamed names hidden (``renamed``)."""
    from labkit.cli import plan as cli_plan

    base = inspect.signature(cli_plan.PLAN_COMMAND, eval_str=True)
    kept = [p for p in base.parameters.values() if p.name in cli_plan.PLAN_OPTIONS]
    return options(kept, extra) + cli_plan.renamed_options(renamed)


def problem_from_options(kw: dict):
    """The Problem of labkit plan's options ``kw``, and the names messages use for a task file's values."""
    from labkit.cli import plan as cli_plan
    from labkit.model.robotfile import robot_from_options
    from labkit.study.problem import Problem

    names: dict = {}  # a robot file refused before the request names nothing of a task file
    try:
        rob = robot_from_options(kw.get("robot"), kw.get("robot_file")) if kw.get("robot_file") is not None else None
        opts = {k: kw[k] for k in cli_plan.PLAN_OPTIONS if k in kw}
        kwargs, names = cli_plan.plan_request(**opts, robot_obj=rob)
        problem = Problem.from_plan_kwargs(kwargs, robot_file=kw.get("robot_file"))
        problem.check()
    except LabkitError as e:
        raise e.rename(names)
    return problem, names


def given_params(kw: dict) -> dict:
    """The method and limit options the command line set (not None)."""
    return {k: kw[k] for k in list(parameter_names()) + ["tau_scale", "qd_scale"] if kw.get(k) is not None}


@contextlib.contextmanager
def progress_bar(title: str, total: int, enabled: bool = True):
    """A progress bar on a terminal's stderr (else nothing): yields ``update(done, total, row)``; ``update.done``."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from labkit.cli.common import err_console

    best = {"tf": None, "failed": 0}
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  TextColumn("eta"), TimeRemainingColumn(), console=err_console, transient=True,
                  disable=not (enabled and err_console.is_terminal)) as bar:
        task = bar.add_task(title, total=total)

        def update(done, total_, row=None):
            update.done = done
            if row is not None:
                if row.get("tf") is not None and (best["tf"] is None or row["tf"] < best["tf"]):
                    best["tf"] = row["tf"]
                best["failed"] += row.get("status") != "ok"
            extra = (f" · best {best['tf']:.4f} s" if best["tf"] is not None else "") + \
                    (f" · {best['failed']} failed" if best["failed"] else "")
            bar.update(task, completed=done, total=total_, description=title + extra)

        update.done = 0
        yield update


@contextlib.contextmanager
def interrupted(says):
    """An interrupt (SIGINT/SIGTERM/SIGHUP, via the runner) ends the command with the line ``says()``, exit 130."""
    try:
        yield
    except (KeyboardInterrupt, Interrupted):
        say(says(), "interrupted")
        raise typer.Exit(130)


def sweep_cmd(**kw):
    """t_f at every point of a grid of method parameters (and τ/q̇ fractions), each failure
    marked by its cause (TOPP infeasible, Q_γ not positive definite, path left the workspace,
    singular); rows are written as they finish, --resume continues an interrupted sweep
    (thesis Fig. 2.11, Sec. 2.4)."""
    from labkit.study.axes import check_axes, parse_axis
    from labkit.study.sweep import sweep

    if not kw["axis"]:
        raise InputError("labkit sweep needs --axis (NAME=LO:HI:N, NAME a method parameter, tau_scale or qd_scale); "
                         "labkit sweep --help lists the options")
    if kw["resume"] and kw["force"]:
        raise InputError("give either --resume (continue the sweep in --out) or --force (start it over), not both")
    problem, names = problem_from_options(kw)
    axes = [parse_axis(t, problem.record) for t in kw["axis"]]
    check_axes(axes)
    given = given_params(kw)
    both = [a.name for a in axes if a.name in given]
    if both:
        raise InputError(f"{option_for(both[0])} and --axis {both[0]}=...: give the parameter as an axis or as a "
                         f"fixed value, not both")
    folder = outputs.folder(kw["out"])
    total = math.prod(len(a.values) for a in axes)
    title = f"sweep {problem.record.label} {problem.robot} {problem.task or 'path'}"

    def says():  # the rows on disk are kept (their own appended files): how to continue
        if folder is not None and (bar.done or kw["resume"]):
            where = (f"their rows are in {folder}; rerun the same command with --resume to plan the other "
                     f"{total - bar.done}")
        else:  # a sweep's files start with its first finished point
            where = "nothing was written (no --out)" if folder is None else "nothing was written; rerun the same command"
        return f"interrupted: {bar.done} of {total} points finished; {where}"

    with progress_bar(title, total, not kw["as_json"]) as bar, interrupted(says):
        res = sweep(problem, axes, workers=kw["workers"], scheduler=kw["scheduler"], timeout=kw["scheduler_timeout"],
                    out=folder, resume=kw["resume"], progress=bar)
    if kw["as_json"]:
        print_json(render_messages(res.to_dict(), names))
        return
    _print(console, res)


def _print(console, res) -> None:
    from labkit.study import causes
    from labkit.study.axes import point_text
    from labkit.study.explain import shares_text

    s = res.summary()
    names = [a.name for a in res.axes]
    rows = shown = res.rows
    if len(rows) > 100:  # the CSV has them all
        shown = sorted((r for r in rows if r["tf"] is not None), key=lambda r: r["tf"])[:20]
    t = Table(title=f"sweep: {res.problem.record.label} on {res.problem.robot}, "
                    f"{res.problem.task or 'task file'} ({s['points']} points)")
    ranged = any(r.get("beyond_range") is not None for r in rows)
    right = ("#", "t_f [s]", "joint path [rad]", "beyond range [rad]")
    for c in ["#", *names, "t_f [s]", "failed: cause", "joint path [rad]", *(["beyond range [rad]"] if ranged else []),
              "bounds held (share of t_f)"]:
        t.add_column(escape(c), justify="right" if c in right else "left")
    best = s["best"]["index"] if s["best"] else None
    for r in shown:
        vals = [r["point"][n] for n in names]
        tf = "—" if r["tf"] is None else f"{r['tf']:.4f}" + (" ★" if r["index"] == best else "")
        why = "" if r["status"] == "ok" else causes.LABELS.get(r["cause"], r["cause"]) + (
            f" at s = {r['s']:.3f}" if r.get("s") is not None else "")
        jl = "" if r["joint_path_length"] is None else f"{r['joint_path_length']:.3f}"
        sh = shares_text(r["bound_shares"]) if r.get("bound_shares") else ""
        out = [] if not ranged else ["" if r.get("beyond_range") is None else f"{r['beyond_range']:.3f}"]
        t.add_row(str(r["index"]), *[f"{v:g}" if isinstance(v, float) else str(v) for v in vals], tf, escape(why),
                  jl, *out, escape(sh))
    console.print(t)
    if shown is not rows:
        console.print(f"(the 20 fastest of {len(rows)} points; every row is in the CSV)")
    if s["best"]:
        from labkit.study.sweep import beyond_text

        console.print(f"best: {point_text(s['best']['point'])} → t_f = {s['best']['tf']:.4f} s{beyond_text(s['best'])}")
        if "best_within_ranges" in s:
            w = s["best_within_ranges"]
            console.print("no point stays within the joint ranges" if w is None else
                          f"best within the joint ranges: {point_text(w['point'])} → t_f = {w['tf']:.4f} s")
    else:
        console.print("no point could be planned")
    if s["failed"]:
        first = {}  # each cause's first message: why, without --json
        for r in rows:
            if r["status"] != "ok" and r.get("message"):
                first.setdefault(r["cause"], r["message"])
        console.print("failed: " + ", ".join(f"{causes.LABELS[k]} {v}" for k, v in s["failed"].items()))
        for k, msg in first.items():
            console.print(f"  {causes.LABELS.get(k, k)}, the first: {escape(msg)}", soft_wrap=True)
    from labkit.study.runner import where_text

    console.print(f"planned {where_text(res.where)} in {res.seconds:.1f} s"
                  + (f"; {res.resumed} rows kept from the interrupted run" if res.resumed else ""))
    print_files(res.files + res.figures)


def register(app):
    app.command("sweep", lists=print_task_list)(set_signature(sweep_cmd, plan_parameters({**RUN_OPTIONS, **SWEEP_OPTIONS},
                                                                   renamed={"--grid": "--axis (a parameter axis, NAME=LO:HI:N); "
                                                                                  "the TOPP grid is --topp-grid"})))
