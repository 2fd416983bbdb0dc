"""``labkit track``: the Ch. 3 closed loop (MTN, MTND, MBP, MBPD) on a tracking task. Thin:
parses, calls :func:`labkit.ch3.loop.simulate`, prints a table or JSON, writes figures with --out.

Example (shell):
    labkit track --robot planar3r-hs --task long --method all --plant model --out figs
    labkit track --robot lwr4 --task line --method mbp --preview 0.05 --json
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

#: the figures ``--out`` writes
FIGURES = ("norms", "joints", "strobe", "sweep")


def _methods(method: str) -> list[str]:
    from labkit.ch3.loop import METHODS, check_method

    if method.lower() == "all":
        return list(METHODS)
    return [check_method(method)]


def _previews(text: Optional[str], ts: float) -> list[float]:
    from labkit.cli.app import parse_vector
    from labkit.errors import InputError

    v = parse_vector(text, "--sweep")
    if v is None or v.size == 0:
        raise InputError("--sweep needs comma-separated previews T in seconds, e.g. 0.001,0.1,0.5,1")
    if (v <= 0).any():
        raise InputError(f"--sweep: every preview T must be > 0 s (T_s = {ts:g} s is the shortest), "
                         f"got {v.tolist()}")
    short = v[v < ts * (1 - 1e-9)]
    if short.size:
        raise InputError(f"--sweep: previews {short.tolist()} are shorter than the sample time T_s = {ts:g} s; "
                         f"T = T_s is the shortest preview: give values ≥ {ts:g}")
    return v.tolist()


def _check_params(rob, tk, methods, kw) -> None:
    """Every method's parameters, before the first run: a bad --preview for MBP fails at once,
    not after MTN and MTND have run."""
    from labkit.ch3.loop import resolve_params

    for m in methods:
        resolve_params(rob, tk, m, kw["ts"], kw["preview"], kw["damping"], kw["damping_next"], kw["kp"],
                       kw["kd"], kw["weights"], kw["tf"])


def register(app):
    from labkit.cli import media

    def track(
        robot: str = typer.Option("planar3r-hs", "--robot", help="planar3r-hs (default), ur10, lwr4"),
        task: Optional[str] = typer.Option(
            None, "--task", help="planar3r-hs: short | long (default); ur10: half-circle; lwr4: line | circle; "
                                 "'list' prints them"),
        method: Optional[str] = typer.Option(None, "--method", help="mtn (3.11) | mtnd (3.26) | mbp (3.19)-(3.21) | "
                                                                    "mbpd (3.27, the default) | all"),
        preview: Optional[float] = typer.Option(None, "--preview", help="preview window T > 0 in seconds of MBP/MBPD "
                                                                        "(default: the task's thesis value)"),
        damping: Optional[float] = typer.Option(None, "--damping", help="D = d·I ≥ 0 of MTND, D_k of MBPD"),
        damping_next: Optional[float] = typer.Option(None, "--damping-next", help="D_{k+1} = d·I ≥ 0 of MBPD"),
        ts: Optional[float] = typer.Option(None, "--ts", help="sample time T_s in seconds (3R: 0.001, UR10/LWR: 0.01)"),
        tf: Optional[float] = typer.Option(None, "--tf", help="stop after this many seconds (default: t_f of "
                                                              "the timing law)"),
        kp: Optional[float] = typer.Option(None, "--kp", help="Kp = kp·I of the task PD (3.12)"),
        kd: Optional[float] = typer.Option(None, "--kd", help="Kd = kd·I of (3.12)"),
        weights: Optional[str] = typer.Option(None, "--weights", help="w_k,w_k+1 of (3.14) (default 1,1)"),
        q0: Optional[str] = typer.Option(None, "--q0", help="start configuration [rad] (pi allowed); the path "
                                                            "is not moved, so f(q0) should lie on x(0)"),
        plant: str = typer.Option("pybullet", "--plant", help="pybullet (default) | model (Pinocchio, same integrator)"),
        impl: str = typer.Option("solutions", "--impl", help="solutions | exercises | PATH to your step files"),
        check_qp: bool = typer.Option(False, "--check-qp", help="also solve every step with OSQP; print the "
                                                                "worst relative gap"),
        sweep: Optional[str] = typer.Option(None, "--sweep", help="run only an MBP preview sweep over these T in seconds "
                                                                  "(≥ T_s), e.g. 0.001,0.1,0.5,1, beside MTN (T = 0): "
                                                                  "a table, and with --out its figure (Fig. 3.4); "
                                                                  "no --method/--preview/--check-qp"),
        as_json: bool = typer.Option(False, "--json", help="print JSON (a list for --method all; with --sweep "
                                                           "{\"sweep\": [...], \"figures\": [...]})"),
        out: Optional[Path] = typer.Option(None, "--out", help="write PNG figures to this folder"),
        force: bool = typer.Option(False, "--force", help="overwrite existing figures in --out"),
        **media_opts,  # --gif, --mp4, --html and their settings (labkit.cli.media)
    ):
        """Track a Cartesian path with a torque-optimizing controller (thesis Ch. 3): MTN goes
        unstable on long paths, MBP's short preview and MTND's momentum damping keep it stable.

        Exit code: 0 when every run completed (status ok or warning: ...); 1 when a run diverged
        (stopped by ‖q̇‖ > 10 ‖q̇_max‖ or the plant's velocity guard; with --method all or --sweep:
        any run) — the input was valid and the table or JSON is still printed; 2 for bad input
        (one error message, nothing run)."""
        from labkit import outputs
        from labkit.ch3 import tasks as track_tasks
        from labkit.cli.app import console, err_console, out_dir, parse_vector, print_json
        from labkit.ch3.metrics import summary
        from labkit.model.robot import load, spec

        if task == "list":
            rows = [{"robot": r, "task": t, "title": track_tasks.get(r, t).title}
                    for r in track_tasks._BUILDERS for t in track_tasks.names(r)]
            if as_json:
                print_json(rows)
            else:
                for r in rows:
                    console.print(f"[bold]{r['robot']} {r['task']}[/bold]: {r['title']}")
            return
        rob = load(spec(robot).name)
        default = {"planar3r-hs": "long"}.get(rob.name) or (track_tasks.names(rob.name) or ["none"])[0]
        tk = track_tasks.get(rob.name, task or default)
        if sweep is not None:
            _check_sweep_options(method, preview, check_qp)
        methods = _methods(method or "mbpd")
        wv = parse_vector(weights, "--weights", 2)
        qv = parse_vector(q0, "--q0", rob.dof)
        folder = out_dir(out)
        kw = dict(impl=impl, plant=plant, ts=ts, preview=preview, damping=damping, damping_next=damping_next,
                  kp=kp, kd=kd, weights=None if wv is None else tuple(wv), check_qp=check_qp, q0=qv, tf=tf)
        if sweep is not None:
            # --sweep is a study of its own (README: "runs MBP over those previews"): MTN as the
            # T = 0 reference and MBP at each T, nothing else is run or drawn
            previews = _previews(sweep, ts or tk.ts)
            _check_params(rob, tk, ["mtn"], kw)
            for T in previews:
                _check_params(rob, tk, ["mbp"], {**kw, "preview": T})
            with outputs.allow_overwrite(force):
                if folder is not None:  # an existing figure is refused before minutes of simulation
                    outputs.claim(sweep_figure_path(rob, tk, folder))
                sweep_runs = _run_sweep(rob, tk, previews, kw, as_json)
                figs = [] if folder is None else [write_sweep_figure(rob, tk, sweep_runs, folder)]
            sweep_rows = [_sweep_row(r) for r in sweep_runs]
            if as_json:
                if folder is None:
                    err_console.print("note: the sweep's figure needs --out FOLDER")
                print_json({"sweep": sweep_rows, "figures": [str(f) for f in figs]})
            else:
                _print_sweep(console, rob, tk, sweep_rows, figs, sweep_runs[0].params)
            _exit_if_diverged(err_console, sweep_runs)
            return
        _check_params(rob, tk, methods, kw)
        settings = media.check(media_opts, folder)
        with outputs.allow_overwrite(force):
            if folder is not None:  # an existing figure is refused before minutes of simulation
                for f in figure_paths(rob, tk, methods, folder).values():
                    outputs.claim(f)
                for m in methods:
                    for f in media.paths(settings, folder, f"{rob.name}_{tk.name}_{m}_tracked"):
                        outputs.claim(f)
            runs = _run_all(rob, tk, methods, kw, as_json)
            figs = [] if folder is None else write_figures(rob, tk, runs, folder)
            for run in runs if settings else []:  # the arm under each controller, animated
                cap = f"{run.method.upper()} on {rob.name} '{tk.name}' (Ch. 3): {run.status}"
                figs += media.write(settings, rob, run.t, run.q, folder, f"{rob.name}_{tk.name}_{run.method}_tracked",
                                    cap, path_xyz=run.x_d[::5], extra={"method": run.method, "status": run.status})
        rows = [summary(r) for r in runs]
        for r in rows:
            r["figures"] = [str(f) for f in figs]
        if as_json:
            print_json(rows if len(rows) > 1 else rows[0])
        else:
            _print_table(console, rob, tk, rows, figs)
        _exit_if_diverged(err_console, runs)

    app.command("track")(media.with_options(track))


def _check_sweep_options(method, preview, check_qp) -> None:
    """--sweep fixes the methods (MTN and MBP) and the previews; refuse what it would ignore."""
    from labkit.errors import InputError

    if method is not None and method.lower() != "mbp":
        raise InputError(f"--sweep runs MTN (T = 0) and MBP at each preview; --method {method} does not apply: "
                         "drop --method (or run it without --sweep)")
    if preview is not None:
        raise InputError("--sweep gives the previews itself; drop --preview")
    if check_qp:
        raise InputError("--check-qp is not available with --sweep; run one method with --check-qp instead")


def _exit_if_diverged(err_console, runs) -> None:
    """Exit code 1 when any run diverged (valid input, a failed run); the results are printed."""
    bad = [r for r in runs if not r.ok]
    if bad:
        def name(r):
            T = r.params["preview"]
            return r.method.upper() + ("" if T is None else f" (T = {T:g} s)")

        err_console.print("exit code 1: " + "; ".join(f"{name(r)} diverged at t = {r.diverged_at:.3f} s"
                                                      for r in bad))
        # SystemExit, not typer.Exit: cli.main drops the return code of a standalone_mode=False app
        raise SystemExit(1)


def _run_all(rob, tk, methods, kw, quiet):
    from rich.progress import Progress

    from labkit.cli.app import err_console
    from labkit.ch3.loop import simulate

    runs = []
    with Progress(console=err_console, transient=True, disable=quiet or not err_console.is_terminal) as prog:
        for m in methods:
            bar = prog.add_task(f"{m.upper():5s} {rob.name} {tk.name}", total=1.0)
            runs.append(simulate(rob, tk, m, progress=lambda k, N, b=bar: prog.update(b, completed=k / N), **kw))
    return runs


def _run_sweep(rob, tk, previews, kw, quiet):
    """MTN (the T = 0 reference) and MBP at every preview T of ``previews`` (Figs. 3.4, 3.6, 3.10)."""
    from labkit.ch3.loop import simulate

    kw = {k: v for k, v in kw.items() if k not in ("preview", "check_qp")}
    return [simulate(rob, tk, "mtn", **kw)] + [simulate(rob, tk, "mbp", preview=T, **kw) for T in previews]


def _sweep_row(run) -> dict:
    from labkit.ch3.metrics import summary

    s = summary(run)
    keys = ("mean_tau_norm", "peak_tau_norm", "peak_ratio_2nd_1st_half", "final_qd_norm", "max_task_error",
            "oscillation", "tau_limit_ratio", "status", "warnings")
    return {"method": run.method, "T": run.params["preview"] or 0.0, **{k: s[k] for k in keys}}


def _print_sweep(console, rob, tk, rows, figs, p) -> None:
    from rich.markup import escape
    from rich.table import Table

    from labkit.ch3.loop import OSC_WARN_ABS, OSC_WARN_REL

    console.print(f"[bold]MBP preview sweep[/bold], {rob.name} {tk.name} (T = 0: MTN): {tk.title}; "
                  f"T_s = {p['ts']:g} s, t_f = {p['tf']:g} s, Kp = {p['Kp'][0]:g}, Kd = {p['Kd'][0]:g}, "
                  f"plant {p['plant']}, impl {p['impl']}")
    t = Table()
    for c in ("T [s]", "method", "mean‖τ‖", "peak‖τ‖", "pk2/pk1", "‖q̇‖ end", "max‖e‖", "osc.", "status"):
        t.add_column(escape(c), overflow="fold")  # "[s]" would be rich's strike-through tag
    for r in rows:
        t.add_row(f"{r['T']:g}", r["method"].upper(), f"{r['mean_tau_norm']:.4g}", f"{r['peak_tau_norm']:.4g}",
                  f"{r['peak_ratio_2nd_1st_half']:.3g}", f"{r['final_qd_norm']:.3g}", f"{r['max_task_error']:.1e}",
                  f"{r['oscillation']:.2g}", escape(r["status"]))
    console.print(t)
    console.print(escape(f"osc. = RMS of ‖q̇‖ minus its 0.1 s moving average [rad/s], a warning above "
                         f"{OSC_WARN_REL:g}·max‖q̇‖ (and {OSC_WARN_ABS:g} rad/s); pk2/pk1 = peak ‖τ‖ of the 2nd "
                         "half / 1st half"))
    for r in rows:
        for w in r["warnings"]:
            console.print(f"[yellow]warning[/yellow] ({r['method'].upper()}, T = {r['T']:g} s): {escape(w)}")
    for f in figs:
        console.print(f"figure: {f}")
    if not figs:
        console.print("the sweep's figure needs --out FOLDER")


def figure_paths(rob, tk, methods, folder: Path) -> dict[str, Path]:
    """Where :func:`write_figures` puts each figure (norms, joints, strobe) for these methods."""
    base = f"{rob.name}_{tk.name}"
    tag = methods[0] if len(methods) == 1 else "all"
    return {k: Path(folder) / f"{base}_{tag}_{k}.png" for k in FIGURES if k != "sweep"}


def sweep_figure_path(rob, tk, folder: Path) -> Path:
    """Where :func:`write_sweep_figure` puts the sweep's figure."""
    return Path(folder) / f"{rob.name}_{tk.name}_mbp_sweep.png"


def write_figures(rob, tk, runs, folder: Path) -> list[Path]:
    """The Ch. 3 figures of these runs in ``folder``: norms, joints, strobe. An existing file is
    refused unless inside ``outputs.allow_overwrite(True)`` (``--force``)."""
    from labkit.figures import ch3 as P

    where = figure_paths(rob, tk, [r.method for r in runs], folder)
    title = f"{rob.name}, {tk.name}: {tk.title}"
    return [P.save_norms(runs, where["norms"], title=title),
            P.save_joints(runs, where["joints"], title=f"Joint positions — {title}"),
            P.save_strobe(rob, runs, where["strobe"], title=f"Stroboscopic view — {title}")]


def write_sweep_figure(rob, tk, sweep_runs, folder: Path) -> Path:
    """The MBP sweep figure (Figs. 3.4, 3.6, 3.10) of ``sweep_runs`` = [MTN, MBP at each T]."""
    from labkit.figures import ch3 as P

    return P.save_preview_sweep(sweep_runs, sweep_figure_path(rob, tk, folder),
                                title=f"MBP preview sweep — {rob.name}, {tk.name}")


def _print_table(console, rob, tk, rows, figs) -> None:
    from rich.markup import escape
    from rich.table import Table

    from labkit.ch3.loop import OSC_WARN_ABS, OSC_WARN_REL

    r0 = rows[0]
    p = r0["params"]
    console.print(f"[bold]{rob.name}[/bold], task [bold]{tk.name}[/bold]: {tk.title}; T_s = {p['ts']:g} s, "
                  f"t_f = {p['tf']:g} s, Kp = {p['Kp'][0]:g}, Kd = {p['Kd'][0]:g}, plant {p['plant']}, "
                  f"impl {p['impl']}")
    t = Table()
    cols = ["method", "T", "D", "mean‖τ‖", "peak‖τ‖", "pk2/pk1", "‖q̇‖ end", "max‖e‖", "osc.", "status"]
    has_gap = any("qp_gap" in r for r in rows)
    if has_gap:
        cols.insert(-1, "QP gap")
    for c in cols:
        t.add_column(c, overflow="fold")
    for r in rows:
        pr = r["params"]
        D = "—" if pr["D"] is None else f"{pr['D'][0]:g}" + ("" if pr["D_next"] is None else f"/{pr['D_next'][0]:g}")
        cells = [r["method"].upper(), "—" if pr["preview"] is None else f"{pr['preview']:g}", D,
                 f"{r['mean_tau_norm']:.4g}", f"{r['peak_tau_norm']:.4g}", f"{r['peak_ratio_2nd_1st_half']:.3g}",
                 f"{r['final_qd_norm']:.3g}", f"{r['max_task_error']:.1e}", f"{r['oscillation']:.2g}", escape(r["status"])]
        if has_gap:
            cells.insert(-1, f"{r['qp_gap']:.0e}")
        t.add_row(*cells)
    console.print(t)
    console.print(escape("T preview [s]; D damping (D_k/D_k+1); ‖τ‖ in Nm; pk2/pk1 = peak ‖τ‖ of the 2nd half / 1st half; "
                  "‖q̇‖ end in rad/s; e = x_d − f(q) in m; osc. = RMS of ‖q̇‖ minus its 0.1 s moving average "
                  f"[rad/s], a warning above {OSC_WARN_REL:g}·max‖q̇‖ (and {OSC_WARN_ABS:g} rad/s); controller + plant {rows[0]['us_per_step']['total_us']:.0f} µs/step "
                  f"({rows[0]['method'].upper()}), --json for all timings"))
    for r in rows:
        for w in r["warnings"]:
            console.print(f"[yellow]warning[/yellow] ({r['method'].upper()}): {escape(w)}")
    if has_gap:
        worst = max(r["qp_gap"] for r in rows)
        console.print(f"closed form (3.8) vs OSQP: worst relative gap over all steps {worst:.2e}")
    for f in figs:
        console.print(f"figure: {f}")
