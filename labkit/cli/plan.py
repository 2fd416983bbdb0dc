"""``labkit plan``: time-optimal motion along a Cartesian path (thesis Ch. 2). Thin: parses the
options, calls :func:`labkit.ch2.plan.plan`, prints (or writes figures)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from labkit.ch2 import tasks as plan_tasks

#: the ``labkit plan`` command function, once registered (labkit.cli.execute reuses its options)
PLAN_COMMAND = None

#: which methods each method option applies to (the others get a warning, not an error)
APPLIES = {"delta": ("pgv", "acc"), "gamma": ("wpv", "acc"), "gamma_mode": ("wpv", "acc"),
           "delta2": ("acc",), "delta1_max": ("acc",), "damping": ("acc",), "kp": ("acc",), "kd": ("acc",)}

# (``\\[`` keeps rich from reading a TOML table name as markup)
_TASK_FILE_HELP = ("TOML task file; the format is documented in the module docstring of labkit/paths.py "
                   "(tables \\[robot] name, q0; \\[path] (required); \\[method] name and its parameters; "
                   "\\[limits]). Two-line example: robot = {name = \"planar3r\"}  then  "
                   "path = {type = \"line\", p0 = [0.0, 1.2], p1 = [0.75, 0.2]}")

_DELTA_HELP = ("PGV gain δ of (2.12) in the units of (2.12) as written (per unit of s, s ∈ [0, 1]). "
               "The thesis' Table 2.1 δ = 0.005 multiplies the gradient once per Δs = 0.001 sample, "
               "i.e. it is --delta 5 here (labkit reproduce table-2.1 converts it). For ACC: the δ of "
               "the initial pseudo-velocity (2.30) (default 0). Default: the task's thesis value.")


def register(app):
    from labkit.cli import media

    def plan_cmd(
        robot: Optional[str] = typer.Option(
            None, "--robot", help=f"planar3r (default), ur10, lwr4 have named tasks ({plan_tasks.help_text()}); "
                                  "planar3r-hs has none: use it with --task-file"),
        task: Optional[str] = typer.Option(
            None, "--task", help=f"named task (default line; 'list' prints them): {plan_tasks.help_text()}"),
        task_file: Optional[Path] = typer.Option(None, "--task-file", help=_TASK_FILE_HELP),
        robot_file: Optional[Path] = typer.Option(None, "--robot-file", help="your own robot (TOML; README, "
                                                                              "'Your own robot') instead of --robot"),
        method: Optional[str] = typer.Option(None, "--method", help="pgv (2.12) | wpv (2.15) | acc (2.28); default acc"),
        impl: str = typer.Option("solutions", "--impl", help="solutions | exercises | PATH to your step files"),
        delta: Optional[float] = typer.Option(None, "--delta", help=_DELTA_HELP),
        gamma: Optional[float] = typer.Option(None, "--gamma", help="γ ≥ 0 of Q_γ (2.17) (WPV, ACC)"),
        gamma_mode: Optional[str] = typer.Option(None, "--gamma-mode",
                                       help="matrix: Q_γ = exp(γ ln Q) as written in (2.17); "
                                            "elementwise: MATLAB's Q.^γ (the other reading); default matrix"),
        delta2: Optional[float] = typer.Option(None, "--delta2", help="δ2 ∈ [0, 1] of the δ1 bound (2.25) (ACC)"),
        delta1_max: Optional[float] = typer.Option(None, "--delta1-max", help="δ1,max of (2.25) (ACC)"),
        damping: Optional[float] = typer.Option(None, "--damping", help="null-space damping D = d·I of (2.24) (ACC; the D of "
                                                                          "(2.29) is --q0-damping)"),
        kp: Optional[float] = typer.Option(None, "--kp", help="Kp = kp·I of the task PD (2.28) (ACC; thesis: "
                                                               "unstated; labkit default 400)"),
        kd: Optional[float] = typer.Option(None, "--kd", help="Kd = kd·I of (2.28) (ACC; default 40: critically "
                                                               "damped with Kp = 400)"),
        q0: Optional[str] = typer.Option(None, "--q0", help="initial configuration v1,..,vn [rad] (pi allowed); "
                                                            "default: the task's q0"),
        auto_q0: bool = typer.Option(False, "--auto-q0", help="move q0 onto x(0) and optimize it with (2.29) "
                                                              "before planning (see --q0-delta1, --q0-damping, "
                                                              "--q0-tmax)"),
        q0_delta1: Optional[float] = typer.Option(
            None, "--q0-delta1", help="δ1 ≥ 0 of (2.29) with --auto-q0 (default 1; planar3r line: 10; "
                                       "labkit plan --task list --json shows each task's)"),
        q0_damping: Optional[float] = typer.Option(
            None, "--q0-damping", help="the D = d·I of (2.29) with --auto-q0 (default 10); ACC's own D "
                                       "(2.24) is --damping"),
        q0_tmax: Optional[float] = typer.Option(
            None, "--q0-tmax", help="give up (2.29) after this many seconds of simulated motion "
                                                   "(default 20; planar3r line: 40)"),
        shift_path: bool = typer.Option(False, "--shift-path", help="translate the path so that x(0) = f(q0) "
                                                                    "(default: keep both, report the error)"),
        tau_scale: Optional[float] = typer.Option(None, "--tau-scale", help="fraction of τ_max used (experiments: 0.95)"),
        qd_scale: Optional[float] = typer.Option(None, "--qd-scale", help="fraction of q̇_max used"),
        velocity_limits: Optional[bool] = typer.Option(
            None, "--velocity-limits/--no-velocity-limits",
            help="impose |q̇| ≤ q̇_max (2.7); default: the task's setting (Table 2.1: torque only)"),
        ds: float = typer.Option(0.001, "--ds", help="sample of s for the joint path (thesis: 0.001)"),
        grid: int = typer.Option(1000, "--grid", help="TOPP grid points"),
        as_json: bool = typer.Option(False, "--json", help="print JSON"),
        out: Optional[Path] = typer.Option(None, "--out", help="write PNG figures to this folder"),
        figures: str = typer.Option("phase,strobe,normalized-s,normalized-t", "--figures",
                                    help="which figures --out writes (comma list)"),
        force: bool = typer.Option(False, "--force", help="overwrite existing figures in --out"),
        **media_opts,  # --gif, --mp4, --html and their settings (labkit.cli.media)
    ):
        """Time-optimal motion along a Cartesian path: a redundancy method (PGV, WPV or ACC) makes the
        joint path, TOPP times it under the torque (and velocity) bounds (thesis Ch. 2)."""
        from labkit import outputs
        from labkit.cli.app import console, out_dir, parse_vector, print_json
        from labkit.errors import InputError, LabkitError
        from labkit.ch2.plan import FIGURES, plan, write_figures
        from labkit.model.robot import load

        if task == "list":
            rows = plan_tasks.listing()
            if as_json:
                print_json(rows)
            else:
                for r in rows:
                    console.print(f"[bold]{r['robot']} {r['name']}[/bold]: {r['description']}")
            return
        which = [w.strip() for w in figures.split(",") if w.strip()]
        bad = [w for w in which if w not in FIGURES]
        if bad:
            raise InputError(f"--figures: unknown {', '.join(bad)}; allowed: {', '.join(FIGURES)}")
        opts = {k: v for k, v in locals().items() if k in PLAN_OPTIONS}
        from labkit.model.robotfile import robot_from_options

        rob = robot_from_options(robot, robot_file) if robot_file is not None else None
        folder = out_dir(out)
        settings = media.check(media_opts, folder)
        res = plan_from_options(**opts, robot_obj=rob)
        if folder is not None:
            with outputs.allow_overwrite(force):
                write_figures(res, folder, which)
                if settings:  # the planned motion, played kinematically (no plant)
                    stem = f"{res.robot.name}_{res.task}_{res.method}_planned".replace("/", "-")
                    tp = res.topp
                    cap = (f"{res.method.upper()} on {res.robot.name} '{res.task}' (planned): t_f = {res.tf:.4f} s, "
                           f"{res.tau_scale:g}·τ_max, {res.qd_scale:g}·q̇_max")
                    res.figures.extend(media.write(settings, res.robot, tp.t, tp.q, folder, stem, cap,
                                                   path_xyz=[res.robot.task_point(q) for q in tp.q[::20]],
                                                   extra={"tf": res.tf, "method": res.method}))
        summ = res.summary()
        if as_json:
            print_json(summ)
            return
        _print_summary(console, summ)



    app.command("plan")(media.with_options(plan_cmd))
    global PLAN_COMMAND
    PLAN_COMMAND = plan_cmd  # its options are labkit execute's too (labkit.cli.execute)

#: the options of ``labkit plan`` that choose the plan (``labkit execute`` takes the same ones)
PLAN_OPTIONS = ("robot", "task", "task_file", "method", "impl", "delta", "gamma", "gamma_mode", "delta2",
                "delta1_max", "damping", "kp", "kd", "q0", "auto_q0", "q0_delta1", "q0_damping", "q0_tmax",
                "shift_path", "tau_scale", "qd_scale", "velocity_limits", "ds", "grid")


def plan_from_options(robot=None, task=None, task_file=None, method=None, impl="solutions", delta=None,
                      gamma=None, gamma_mode=None, delta2=None, delta1_max=None, damping=None, kp=None,
                      kd=None, q0=None, auto_q0=False, q0_delta1=None, q0_damping=None, q0_tmax=None,
                      shift_path=False, tau_scale=None, qd_scale=None, velocity_limits=None, ds=0.001,
                      grid=1000, robot_obj=None):
    """The plan ``labkit plan`` makes from its options (a :class:`labkit.ch2.plan.PlanResult`);
    ``robot_obj`` is a Robot given instead of ``--robot`` (``--robot-file``)."""
    from labkit.cli.app import parse_vector
    from labkit.errors import InputError, LabkitError
    from labkit.ch2.plan import plan
    from labkit.model.robot import load

    spec = {"robot": {}, "method": {}, "limits": {}}
    path = None
    if task_file is not None:
        if task is not None:
            raise InputError("give either --task or --task-file, not both")
        from labkit.paths import load_task_file

        if task_file.is_dir():
            raise InputError(f"--task-file {task_file}: is a folder; give a TOML file in it (format: "
                             f"labkit/paths.py module docstring)")
        spec = load_task_file(task_file)
        path = spec["path"]
    rob = robot_obj if robot_obj is not None else load(robot or spec["robot"].get("name") or "planar3r")
    if path is not None:
        from labkit.ch2.plan import check_path_dimension

        check_path_dimension(rob, path, assumed=robot is None and robot_obj is None and not spec["robot"].get("name"))
    meth = dict(spec["method"])
    method = method or meth.pop("name", None) or "acc"
    meth.pop("name", None)
    _check_method_keys(meth, task_file)
    given = {"delta": delta, "gamma": gamma, "delta2": delta2, "delta1_max": delta1_max,
             "damping": damping, "kp": kp, "kd": kd}
    given["gamma_mode"] = gamma_mode
    params = {**meth, **{k: v for k, v in given.items() if v is not None}}
    params.setdefault("gamma_mode", "matrix")
    _warn_unused(method, given, meth, auto_q0=auto_q0, shift_path=shift_path,
                 q0_opts={"--q0-delta1": q0_delta1, "--q0-damping": q0_damping, "--q0-tmax": q0_tmax},
                 qd_scale=qd_scale, velocity_limits=velocity_limits)
    qv = parse_vector(q0, "--q0", rob.dof)
    names = {}  # what the messages call a value: the option, or the task file's key
    if qv is None and "q0" in spec["robot"]:
        names["q0"] = f"{task_file}: [robot] q0"
        qv = rob.check_q(spec["robot"]["q0"], names["q0"])
    names.update({k: f"{task_file}: [method] {k}" for k in meth if given.get(k) is None})
    lim = spec["limits"]
    names.update({k: f"{task_file}: [limits] {k}" for k, v in (("tau_scale", tau_scale), ("qd_scale", qd_scale))
                  if v is None and k in lim})
    _check_impl(impl)
    try:
        res = plan(rob, task=(task or "line") if path is None else task_file.stem, method=method, path=path,
                   q0=qv, impl=impl, q0_policy="shift" if shift_path else "keep", auto_q0=auto_q0,
                   tau_scale=tau_scale if tau_scale is not None else lim.get("tau_scale", 1.0),
                   qd_scale=qd_scale if qd_scale is not None else lim.get("qd_scale", 1.0),
                   velocity_limits=velocity_limits if velocity_limits is not None else lim.get("velocity_limits"),
                   ds=ds, grid=grid, q0_delta1=q0_delta1, q0_damping=q0_damping, q0_tmax=q0_tmax,
                   names=names, **params)
    except LabkitError as e:
        e.args = (cli_words(str(e)),)  # the step files speak Python (mode='matrix'); users type options
        raise
    return res

def _check_method_keys(meth: dict, task_file) -> None:
    """A task file's [method] keys must be method parameters (a typo would be silently dropped)."""
    from labkit.errors import InputError
    from labkit.ch2.plan import PARAM_NAMES

    bad = sorted(set(meth) - set(PARAM_NAMES))
    if bad:
        raise InputError(f"{task_file}: [method] {', '.join(bad)} {'is not a' if len(bad) == 1 else 'are not'} "
                         f"method parameter{'' if len(bad) == 1 else 's'}; allowed: name, "
                         f"{', '.join(PARAM_NAMES)} (labkit plan --help describes each)")


def _check_impl(impl: str) -> None:
    """``--impl`` naming a file: say so (the loader only knows it is not a folder)."""
    from labkit.errors import InputError

    from labkit.impl import STEPS

    p = Path(impl).expanduser()
    if impl not in ("solutions", "exercises") and p.is_file():
        hint = f" (this one is a step file: --impl {p.parent})" if p.stem in STEPS else ""
        raise InputError(f"--impl {impl}: is a file, not a folder; give 'solutions', 'exercises' or the "
                         f"folder holding your step files{hint}")


#: Python keyword spellings in messages from the step files -> the options of labkit plan
_CLI_WORDS = [(r"mode\s*=\s*['\"](matrix|elementwise)['\"]", r"--gamma-mode \1"),
              (r"\banother gamma\b", "another --gamma"), (r"\bor gamma ≥", "or --gamma ≥"),
              (r"\bgamma = 0 is\b", "--gamma 0 is"),
              # ex03: "cannot weigh (1.3)" reads like γ = 1.3; it is the weight W of eq. (1.3)
              (r"\bcannot weigh \((\d+\.\d+)\)", r"cannot be the weight W of (\1)")]


def cli_words(msg: str) -> str:
    """A library message in the words of ``labkit plan``'s options.

    Example:
        >>> cli_words("not positive definite; use mode='matrix' or another gamma")
        'not positive definite; use --gamma-mode matrix or another --gamma'
    """
    import re

    for pat, rep in _CLI_WORDS:
        msg = re.sub(pat, rep, msg)
    return msg


def _warn_unused(method, given, from_file, auto_q0, shift_path, q0_opts, qd_scale, velocity_limits):
    """One line on stderr per option that the chosen run ignores (not an error: the run goes on)."""
    from labkit.cli.app import err_console
    from rich.markup import escape

    notes = []
    for k, v in given.items():
        if v is not None and method not in APPLIES[k]:
            users = " and ".join(m.upper() for m in APPLIES[k])
            notes.append(f"--{k.replace('_', '-')} applies to {users} only; ignored with --method {method}")
    for k in from_file:
        if k in APPLIES and method not in APPLIES[k] and given.get(k) is None:
            notes.append(f"[method] {k} of the task file applies to {' and '.join(m.upper() for m in APPLIES[k])} "
                         f"only; ignored with --method {method}")
    if not auto_q0:
        notes += [f"{o} applies with --auto-q0 only; ignored" for o, v in q0_opts.items() if v is not None]
    elif shift_path:
        notes.append("--shift-path is ignored with --auto-q0 (q0 is moved onto the path instead)")
    if qd_scale is not None and velocity_limits is False:
        notes.append("--qd-scale is ignored with --no-velocity-limits")
    for n in notes:
        err_console.print(f"[yellow]warning:[/yellow] {escape(n)}")


def _ratio_text(r: float, scale: float, nominal: str) -> str:
    """The peak against the nominal limit, and against the bound TOPP imposed when that is a
    fraction of it (--tau-scale / --qd-scale)."""
    if scale == 1:
        return f"{r:.4f}  (bound 1)"
    return f"{r * scale:.4f}  (imposed bound {scale:g}·{nominal}; {r:.4f} of it)"


def _print_summary(console, s: dict) -> None:
    from rich.markup import escape
    from rich.table import Table

    p = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in s["params"].items()
                  if k != "damping")  # the D entry already says it (D = d·I)
    console.print(f"[bold]{s['method'].upper()}[/bold] on [bold]{s['robot']}[/bold], task "
                  f"[bold]{s['task']}[/bold] ({s['impl']}): {p}")
    t = Table(show_header=False, box=None)
    t.add_column(style="bold")
    t.add_column()
    lim = "torque and velocity" if s["velocity_limits"] else "torque only"
    rows = [
        ("t_f", f"{s['tf']:.4f} s"),
        ("joint path length", f"{s['joint_path_length']:.4f} rad"),
        ("max |τ|/τ_max", _ratio_text(s["max_tau_ratio"], s["tau_scale"], "τ_max") + f"; {lim}"),
        ("max |q̇|/q̇_max", _ratio_text(s["max_qd_ratio"], s["qd_scale"], "q̇_max") if s["velocity_limits"]
         else f"{s['max_qd_ratio'] * s['qd_scale']:.4f}  (not bounded)"),
        ("q0", ", ".join(f"{v:.4f}" for v in s["q0"]) + f"  ({s['q0_policy']})"),
        ("task error", f"initial {s['initial_task_error'] * 1000:.2f} mm, final {s['final_task_error'] * 1000:.3f} mm"),
        ("samples", f"Δs = {s['ds']:g}, TOPP grid {s['grid']}" + (
            f" ({s['topp_grid']} segments after refinement)" if s.get("topp_grid", s["grid"]) != s["grid"] else "")),
        ("wall time", f"joint path {s['timing_s']['joint_path']:.3f} s, TOPP {s['timing_s']['topp']:.3f} s"),
    ]
    for k, v in rows:
        t.add_row(k, v)
    console.print(t)
    for w in s.get("warnings", []):
        console.print(f"[yellow]warning:[/yellow] {escape(str(w))}")
    for n in s["notes"]:
        console.print(f"• {escape(str(n))}")
    for f in s["figures"]:
        console.print(f"figure: {f}")
