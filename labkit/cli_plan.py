"""``labkit plan``: time-optimal motion along a Cartesian path (thesis Ch. 2). Thin: parses the
options, calls :func:`labkit.plan.plan`, prints (or writes figures)."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from . import plan_tasks

_DELTA_HELP = ("PGV gain δ of (2.12) in the units of (2.12) as written (per unit of s, s ∈ [0, 1]). "
               "The thesis' Table 2.1 δ = 0.005 multiplies the gradient once per Δs = 0.001 sample, "
               "i.e. it is --delta 5 here (labkit reproduce table-2.1 converts it). For ACC: the δ of "
               "the initial pseudo-velocity (2.30) (default 0). Default: the task's thesis value.")


def register(app):
    @app.command("plan")
    def plan_cmd(
        robot: Optional[str] = typer.Option(None, "--robot", help="planar3r (default), planar3r-hs, ur10, lwr4"),
        task: Optional[str] = typer.Option(
            None, "--task", help=f"named task (default line; 'list' prints them): {plan_tasks.help_text()}"),
        task_file: Optional[Path] = typer.Option(None, "--task-file", help="TOML task file (format: labkit.paths)"),
        method: Optional[str] = typer.Option(None, "--method", help="pgv (2.12) | wpv (2.15) | acc (2.28); default acc"),
        impl: str = typer.Option("solutions", "--impl", help="solutions | exercises | PATH to your step files"),
        delta: Optional[float] = typer.Option(None, "--delta", help=_DELTA_HELP),
        gamma: Optional[float] = typer.Option(None, "--gamma", help="γ ≥ 0 of Q_γ (2.17) (WPV, ACC)"),
        gamma_mode: str = typer.Option("matrix", "--gamma-mode",
                                       help="matrix: Q_γ = exp(γ ln Q) as written in (2.17); "
                                            "elementwise: MATLAB's Q.^γ (the other reading)"),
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
    ):
        """Time-optimal motion along a Cartesian path: a redundancy method (PGV, WPV or ACC) makes the
        joint path, TOPP times it under the torque (and velocity) bounds (thesis Ch. 2)."""
        from . import outputs
        from .cli import console, out_dir, parse_vector, print_json
        from .errors import InputError
        from .plan import FIGURES, plan, write_figures
        from .robots import load

        if task == "list":
            rows = plan_tasks.listing()
            if as_json:
                print_json(rows)
            else:
                for r in rows:
                    console.print(f"[bold]{r['robot']} {r['name']}[/bold]: {r['description']}")
            return
        spec = {"robot": {}, "method": {}, "limits": {}}
        path = None
        if task_file is not None:
            if task is not None:
                raise InputError("give either --task or --task-file, not both")
            from .paths import load_task_file

            spec = load_task_file(task_file)
            path = spec["path"]
        rob = load(robot or spec["robot"].get("name") or "planar3r")
        if path is not None:
            from .plan import check_path_dimension

            check_path_dimension(rob, path, assumed=robot is None and not spec["robot"].get("name"))
        meth = dict(spec["method"])
        method = method or meth.pop("name", None) or "acc"
        meth.pop("name", None)
        given = {"delta": delta, "gamma": gamma, "delta2": delta2, "delta1_max": delta1_max,
                 "damping": damping, "kp": kp, "kd": kd}
        params = {**meth, **{k: v for k, v in given.items() if v is not None}}
        params["gamma_mode"] = gamma_mode if gamma_mode != "matrix" else params.get("gamma_mode", "matrix")
        qv = parse_vector(q0, "--q0", rob.dof)
        if qv is None and "q0" in spec["robot"]:
            qv = rob.check_q(spec["robot"]["q0"], "q0 of the task file")
        lim = spec["limits"]
        which = [w.strip() for w in figures.split(",") if w.strip()]
        bad = [w for w in which if w not in FIGURES]
        if bad:
            raise InputError(f"--figures: unknown {', '.join(bad)}; allowed: {', '.join(FIGURES)}")
        folder = out_dir(out)
        res = plan(rob, task=(task or "line") if path is None else task_file.stem, method=method, path=path,
                   q0=qv, impl=impl, q0_policy="shift" if shift_path else "keep", auto_q0=auto_q0,
                   tau_scale=tau_scale if tau_scale is not None else lim.get("tau_scale", 1.0),
                   qd_scale=qd_scale if qd_scale is not None else lim.get("qd_scale", 1.0),
                   velocity_limits=velocity_limits if velocity_limits is not None else lim.get("velocity_limits"),
                   ds=ds, grid=grid, q0_delta1=q0_delta1, q0_damping=q0_damping, q0_tmax=q0_tmax,
                   **params)
        if folder is not None:
            with outputs.allow_overwrite(force):
                write_figures(res, folder, which)
        summ = res.summary()
        if as_json:
            print_json(summ)
            return
        _print_summary(console, summ)


def _print_summary(console, s: dict) -> None:
    from rich.table import Table

    p = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in s["params"].items())
    console.print(f"[bold]{s['method'].upper()}[/bold] on [bold]{s['robot']}[/bold], task "
                  f"[bold]{s['task']}[/bold] ({s['impl']}): {p}")
    t = Table(show_header=False, box=None)
    t.add_column(style="bold")
    t.add_column()
    lim = "torque and velocity" if s["velocity_limits"] else "torque only"
    rows = [
        ("t_f", f"{s['tf']:.4f} s"),
        ("joint path length", f"{s['joint_path_length']:.4f} rad"),
        ("max |τ|/τ_max", f"{s['max_tau_ratio']:.4f}  (bound {s['tau_scale']:g}; {lim})"),
        ("max |q̇|/q̇_max", f"{s['max_qd_ratio']:.4f}" + (f"  (bound {s['qd_scale']:g})" if s["velocity_limits"]
                                                          else "  (not bounded)")),
        ("q0", ", ".join(f"{v:.4f}" for v in s["q0"]) + f"  ({s['q0_policy']})"),
        ("task error", f"initial {s['initial_task_error'] * 1000:.2f} mm, final {s['final_task_error'] * 1000:.3f} mm"),
        ("samples", f"Δs = {s['ds']:g}, TOPP grid {s['grid']}" + (
            f" ({s['topp_grid']} segments after refinement)" if s.get("topp_grid", s["grid"]) != s["grid"] else "")),
        ("wall time", f"joint path {s['timing_s']['joint_path']:.3f} s, TOPP {s['timing_s']['topp']:.3f} s"),
    ]
    for k, v in rows:
        t.add_row(k, v)
    console.print(t)
    for n in s["notes"]:
        console.print(f"• {n}")
    for f in s["figures"]:
        console.print(f"figure: {f}")
