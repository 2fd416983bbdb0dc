"""``labkit track``: the Ch. 3 closed loop (the methods of :mod:`labkit.ch3.methods`) on a
registered tracking task or a TOML task file. Thin: parses, calls
:func:`labkit.ch3.loop.simulate`, prints a table or JSON, writes figures with --out.

Example (shell):
    labkit track --robot planar3r-hs --task long --method all --plant model --out figs
    labkit track --robot lwr4 --task line --method mbp --preview 0.05 --json
    labkit track --task-file examples/ch3_planar3r_long_line.toml --method all --plant model
    labkit track --task-file examples/robots/planar4r_track.toml   # your own robot: its [robot] file
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

from rich.markup import escape

from labkit import budget, outputs, thesis
from labkit import impl as impl_mod
from labkit.ch3 import tasks as TT
from labkit.ch3.methods import chapter_methods, default, having
from labkit.ch3.methods import method as get_method
from labkit.cli import choices as _choices
from labkit.cli import media
from labkit.cli import vocabulary as V
from labkit.cli.common import (busy, console, method_list, parse_vector, print_files, print_json,
                               print_result_table, print_rows, warn)
from labkit.cli.errors import option_for
from labkit.errors import InputError
from labkit.figures import labels
from labkit.methods import spec_of
from labkit.report.compare import header
from labkit.tasks import check_q0, check_start, help_text

#: the figures ``--out`` writes
FIGURES = ("norms", "joints", "strobe", "sweep")
#: the method options of ``track`` and the record parameters they set (``--weights`` sets two)
METHOD_OPTIONS = {"preview": ("preview",), "damping": ("damping",), "damping_next": ("damping_next",),
                  "weights": ("wk", "wk1")}


def _param_help(option: str) -> str:
    """An option's help from the records: what the parameter is and which methods have it."""
    pname = METHOD_OPTIONS[option][0]
    recs = having(pname)
    if not recs:
        return ""
    meta = spec_of(next(f for f in recs[0].param_fields() if f.name == pname))
    eq = "" if meta["eq"] in meta["help"] else f" {meta['eq']}"
    return f"{', '.join(m.label for m in recs)}: {meta['help']}{eq}"


#: --method's choice that runs the thesis' four methods
ALL = "all"


def _selected(method: Optional[str], file_method: Optional[str], file_key: str = "[method] name"):
    """The method records of a run: one by name, all for 'all', else the file's (``file_key``) or the default."""
    if method is not None and method.strip().lower() == ALL:
        return chapter_methods()
    if method is not None:
        return [get_method(method, also=(ALL,))]
    if file_method is not None:
        return [get_method(file_method, name=file_key)]
    return [default()]


def _previews(text: Optional[str], ts: float) -> list[float]:
    v = parse_vector(text, "--sweep")
    if v is None or v.size == 0:
        raise InputError(name="sweep", value=text, expected="comma-separated previews T in seconds, e.g. 0.001,0.1,0.5,1")
    bad = v[~(v >= ts * (1 - 1e-9))]
    if bad.size:
        raise InputError(name="sweep", value=bad.tolist(),
                         expected=f"previews T ≥ the sample time T_s = {ts:g} s (T = T_s is the shortest)")
    return v.tolist()


def _check_sweep_budget(previews: list, ts: float, tf: float) -> None:
    """The runs within :data:`labkit.budget.SWEEP_RUNS`, their steps within :data:`~labkit.budget.CONTROL_STEPS`."""

    runs = len(previews) + 1
    budget.check_count("sweep", f"{len(previews)} previews", runs, budget.SWEEP_RUNS, "runs",
                       largest=lambda n: n - 1, what="previews")
    budget.check_count("sweep", f"{len(previews)} previews", runs * tf / ts, budget.CONTROL_STEPS,
                       f"control steps of T_s = {ts:g} s over t_f = {tf:g} s",
                       largest=lambda n: max(n * ts / tf - 1, 0), what="previews")


def _warn_unused(methods, given_options: dict, ignored_tables, source) -> None:
    """One stderr line per option the methods lack (the run goes on), and per task-file table track does not read."""
    names = {m.name for m in methods}
    users = {o: having(METHOD_OPTIONS[o][0]) for o, value in given_options.items() if value is not None}
    notes = [f"{option_for(o)} applies to {' and '.join(m.label for m in ms)} only; ignored with --method "
             f"{', '.join(sorted(names))}" for o, ms in users.items() if not names & {m.name for m in ms}]
    warn(notes + [f"{source}: [{t}] is read by labkit plan (Ch. 2), not by track; ignored" for t in ignored_tables])


def _task_and_robot(robot, robot_file, task, task_file):
    """(robot, task, task file or None): a registered task or a file's, on --robot, --robot-file or the file's robot."""
    from labkit.model.robotfile import robot_for_task

    if task_file is None:
        if robot_file is not None:  # the registered paths were made for the built-in arms
            raise InputError(name="robot_file", value=str(robot_file),
                             expected="a path for your robot from --task-file (the registered Ch. 3 tasks belong "
                                      "to the built-in robots; docs/task-file.md)")
        rob = robot_for_task(robot, None, None, "planar3r-hs")
        return rob, TT.get(rob.name, task or TT.default_task(rob.name)), None
    if task is not None:
        raise InputError(name="task", value=task, expected="either --task or --task-file, not both")
    from labkit.paths import load_task_file

    tf = load_task_file(task_file)
    rob = robot_for_task(robot, robot_file, tf, "planar3r-hs")
    if rob.m != tf.path.m:
        named = (f"names {tf.robot['name']}" if "name" in tf.robot else
                 f"names the robot file {tf.robot['file']}" if "file" in tf.robot else "names no robot")
        raise InputError(name="robot", value=rob.name,
                         expected=f"a robot whose task has the path's {tf.path.m} coordinates ({rob.name} has "
                                  f"{rob.m}; the file {task_file} {named})")
    return rob, TT.from_task_file(tf, rob), tf


def _plants_help() -> str:
    """track's --plant help: each plant and what it integrates, and the plant of each Ch. 3 experiment (CH3_PLANTS)."""
    from labkit.sim import PLANTS

    plants = "; ".join(f"{k}: {v}" for k, v in PLANTS.items())
    used = "; ".join(f"{k}: {v['plant']}" for k, v in thesis.CH3_PLANTS.items() if k != "source")
    return f"\n\n        Plants (--plant): {plants}. The thesis ran: {used}."


def register(app):
    task_panel = f"{V.TASK}: {help_text(3)}; default planar3r-hs long"
    every = ALL + " (the thesis' four)"
    method_panel = (f"{V.METHOD}: {method_list(chapter_methods(beyond=True), default().name, every)}; a "
                    "parameter's default is the task's value")
    run_panel = f"{V.RUN}: the controller at every T_s on the plant, ẍ_d plus the task PD (3.12)"

    def track(
        robot: Optional[str] = V.opt("--robot", None, autocompletion=_choices.robots, panel=task_panel),
        robot_file: Optional[Path] = V.opt("--robot-file", None, panel=task_panel),
        task: Optional[str] = V.opt("--task", None, autocompletion=_choices.ch3_tasks, panel=task_panel),
        task_file: Optional[Path] = V.opt("--task-file", None, panel=task_panel),
        q0: Optional[str] = V.opt("--q0", None, panel=task_panel),
        shift_path: bool = V.opt("--shift-path", False, panel=task_panel),
        method: Optional[str] = V.opt("--method", None, autocompletion=_choices.ch3_methods, panel=method_panel),
        impl: Optional[str] = V.opt("--impl", None, panel=method_panel),
        preview: Optional[float] = V.opt("--preview", None, panel=method_panel, help=_param_help("preview")),
        damping: Optional[float] = V.opt("--damping", None, panel=method_panel, help=_param_help("damping")),
        damping_next: Optional[float] = V.opt("--damping-next", None, panel=method_panel,
                                              help=_param_help("damping_next")),
        weights: Optional[str] = V.opt("--weights", None, panel=method_panel,
                                       help=_param_help("weights").split(":")[0] + ": weights w_k,w_k+1 > 0 of "
                                                                                   "(3.14)"),
        ts: Optional[float] = V.opt("--ts", None, panel=run_panel,
                                    help="sample time T_s [s] (the task's: 3R 0.001, UR10 and LWR 0.01)"),
        tf: Optional[float] = V.opt("--tf", None, panel=run_panel,
                                    help="stop after this many seconds (default: the timing law's t_f)"),
        kp: Optional[float] = V.opt("--kp", None, panel=run_panel),
        kd: Optional[float] = V.opt("--kd", None, panel=run_panel),
        plant: str = V.opt("--plant", "pybullet", autocompletion=_choices.plants, panel=run_panel),
        check_qp: bool = V.opt("--check-qp", False, panel=run_panel,
                               help="also solve every step with OSQP; print the worst gap"),
        sweep: Optional[str] = V.opt("--sweep", None, panel=V.STUDY,
                                     help="only a preview sweep over these T [s] ≥ T_s (Fig. 3.4)"),
        as_json: bool = V.opt("--json", False),
        out: Optional[Path] = V.opt("--out", None),
        force: bool = V.opt("--force", False),
        **media_opts,  # --gif, --mp4, --html and their settings (labkit.cli.media)
    ):
        """Track a Cartesian path with a torque-optimizing controller (thesis Ch. 3): MTN goes
        unstable on long paths, MBP's short preview and MTND's momentum damping keep it stable.

        Exit code: 0 when every run completed (status ok or warning: ...); 1 when a run diverged
        (stopped by ‖q̇‖ > 10 ‖q̇_max‖ or the plant's velocity guard; with --method all or --sweep:
        any run) — the input was valid and the table or JSON is still printed; 2 for bad input
        (one error message, nothing run)."""
        from labkit.ch3.loop import method_values
        from labkit.ch3.metrics import summary
        from labkit.cli.common import err_console

        rob, tk, tfile = _task_and_robot(robot, robot_file, task, task_file)
        file_method = tfile.method.get("name") if tfile is not None else None
        wv = parse_vector(weights, "--weights", 2)
        options = {"preview": preview, "damping": damping, "damping_next": damping_next, "weights": weights}
        given = method_values(preview, damping, damping_next, None if wv is None else tuple(wv))
        file_key = tfile.key("method", "name") if tfile is not None else ""
        if sweep is None:
            methods = _selected(method, file_method, file_key)
        elif preview is not None:  # --sweep fixes the previews; refuse what it would ignore
            raise InputError("--sweep gives the previews itself; drop --preview", name="preview", value=preview,
                             expected="no preview with a sweep")
        elif check_qp:
            raise InputError("--check-qp is not available with --sweep; run one method with --check-qp instead",
                             name="check_qp", value=True, expected="no QP check with a sweep")
        else:
            methods = _sweep_methods(method, file_method, file_key)
        _warn_unused(methods, options,
                     tfile.ignored_by(3) if tfile is not None else [], task_file)
        # the start: a q0 given (or the file's) must put f(q0) on the path start, as in plan
        qv = parse_vector(q0, "--q0", rob.dof)
        q_name = tfile.key("robot", "q0") if qv is None and tfile is not None and "q0" in tfile.robot else "q0"
        qv = check_q0(rob, tk.q0 if qv is None else qv, q_name)
        tk = tk.starting_at(qv, rob, shift_path=shift_path)
        check_start(rob, tk.path(), qv, name=q_name)
        folder = outputs.folder(out)
        impl = impl_mod.chosen(impl)
        kw = dict(impl=impl, plant=plant, ts=ts, kp=kp, kd=kd, check_qp=check_qp, tf=tf)
        if sweep is not None:
            from labkit.ch3.loop import resolve

            rec, ref = methods
            st0 = resolve(rob, tk, ref, ts, tf, kp, kd)
            previews = _previews(sweep, st0.ts)
            _check_sweep_budget(previews, st0.ts, st0.tf)
            _check_params(rob, tk, [ref], kw, given, tfile)
            for T in previews:
                _check_params(rob, tk, [rec], kw, {**given, "preview": T}, tfile)
            # Figs. 3.4, 3.6, 3.10: an existing one is refused before minutes of simulation
            fig = None if folder is None else outputs.claim(
                folder / f"{labels.stem(rob.name, tk.name, rec.name, 'sweep')}.png")
            sweep_runs = _run_sweep(rob, tk, rec, ref, previews, kw, given)
            from labkit.figures import ch3 as P

            figs = [] if fig is None else [P.save_preview_sweep(
                sweep_runs, fig, title=f"{rec.label} preview sweep — {rob.name}, {tk.name}")]
            sweep_rows = [_sweep_row(r) for r in sweep_runs]
            if as_json:
                if folder is None:
                    err_console.print("note: the sweep's figure needs --out FOLDER")
                print_json({"sweep": sweep_rows, "figures": [str(f) for f in figs]})
            else:
                _print_sweep(console, rob, tk, rec, sweep_rows, figs, sweep_runs[0].params)
            _exit_if_diverged(err_console, sweep_runs)
            return
        notes = _check_params(rob, tk, methods, kw, given, tfile)
        settings = media.check(media_opts, folder)
        if folder is not None:  # an existing figure is refused before minutes of simulation
            for f in figure_paths(rob, tk, methods, folder).values():
                outputs.claim(f)
            for m in methods:
                for f in media.paths(settings, folder, labels.stem(rob.name, tk.name, m.name, "tracked")):
                    outputs.claim(f)
        runs = _run_all(rob, tk, methods, kw, given, as_json)
        for note in notes:  # after the runs: a refusal or a failed run stays one line
            err_console.print(f"note: {escape(note)}")
        figs = [] if folder is None else write_figures(rob, tk, runs, folder)
        for run in runs if settings else []:  # the arm under each controller, animated
            cap = f"{run.record.label} on {rob.name} '{tk.name}' (Ch. 3): {run.status}"
            figs += media.write(settings, rob, run.t, run.q, folder, labels.stem(rob.name, tk.name, run.method, "tracked"),
                                cap, path_xyz=run.x_d[::5], extra={"method": run.method, "status": run.status})
        rows = [{**summary(r), "figures": [str(f) for f in figs]} for r in runs]
        if as_json:
            print_json(rows if len(rows) > 1 else rows[0])
        else:
            _print_table(console, rob, tk, rows, figs)
        _exit_if_diverged(err_console, runs)

    track.__doc__ += _plants_help()
    app.command("track", lists=_print_tasks)(media.with_options(track))


def _print_tasks(as_json: bool) -> None:
    print_rows([{"robot": t.robot, "task": t.name, "title": t.title} for t in TT.all_tasks()], as_json,
               lambda r: f"[bold]{r['robot']} {r['task']}[/bold]: {r['title']}")


def _check_params(rob, tk, methods, kw, given, tfile=None) -> list:
    """Every method's settings before the first run (a bad --preview for MBP fails before MTN runs); a task
    file's value is named by its key. Returns notes for after the runs (a preview past t_f)."""
    from labkit.ch3.loop import resolve

    notes = []
    for m in methods:
        try:
            st = resolve(rob, tk, m, kw["ts"], kw["tf"], kw["kp"], kw["kd"], **given)
        except InputError as e:
            key = _file_key(tfile, m, e.name) if given.get(e.name) is None else None
            if key is None:
                raise
            raise InputError(name=key, value=e.value, expected=e.expected) from None
        T = getattr(st.params, "preview", None)
        if T is not None and T > st.tf:  # allowed (the timing law holds x_d at rest after t_f), but rarely meant
            notes.append(f"{m.label}'s preview T = {T:g} s reaches past the motion's end t_f = {st.tf:g} s; "
                         f"beyond t_f the window sees the task at rest")
    return notes


def _file_key(tfile, rec, name):
    """Where the file wrote parameter ``name`` for ``rec`` ([method.NAME] before [method]), or None."""
    if tfile is None or not isinstance(name, str):
        return None
    own = tfile.method.get(rec.name)
    if isinstance(own, dict) and name in own:
        return tfile.key(f"method.{rec.name}", name)
    return tfile.key("method", name) if name in tfile.method else None


def _sweep_methods(method, file_method, file_key=""):
    """(the swept preview method, default the first (MBP), and its record's ``zero_preview``, MTN for MBP)."""
    previewing = [m for m in chapter_methods() if m.traits.get("preview")]
    name = method or file_method
    key = "method" if method else file_key
    if name is None:
        rec = previewing[0]
    else:
        rec = get_method(name, name=key)
        if not rec.traits.get("preview"):
            raise InputError(name=key, value=name,
                             expected=f"a method with a preview for --sweep: {', '.join(m.name for m in previewing)}")
    return rec, get_method(rec.traits["zero_preview"])


def _exit_if_diverged(err_console, runs) -> None:
    """Exit code 1 when any run diverged (valid input, a failed run); the results are printed."""
    bad = [r for r in runs if not r.ok]
    if bad:
        def name(r):
            T = r.params["preview"]
            return r.record.label + ("" if T is None else f" (T = {T:g} s)")

        err_console.print("exit code 1: " + "; ".join(f"{name(r)} diverged at t = {r.diverged_at:.3f} s"
                                                      for r in bad))
        # SystemExit, not typer.Exit: cli.main drops the return code of a standalone_mode=False app
        raise SystemExit(1)


def _run_all(rob, tk, methods, kw, given, quiet):
    from rich.progress import Progress

    from labkit.ch3.loop import simulate
    from labkit.cli.common import err_console

    runs = []
    with Progress(console=err_console, transient=True, disable=quiet or not err_console.is_terminal) as prog:
        for m in methods:
            bar = prog.add_task(f"{m.label:5s} {rob.name} {tk.name}", total=1.0)
            runs.append(simulate(rob, tk, m, progress=lambda k, N, b=bar: prog.update(b, completed=k / N),
                                 **kw, **_for_simulate(given)))
    return runs


def _for_simulate(given: dict) -> dict:
    """The record parameters back as simulate's keywords (wk, wk1 -> weights)."""
    out = {k: v for k, v in given.items() if k not in ("wk", "wk1")}
    if "wk" in given:
        out["weights"] = (given["wk"], given["wk1"])
    return out


def _run_sweep(rob, tk, rec, ref, previews, kw, given):
    """The reference (the method at T = 0) and ``rec`` at every preview T (Figs. 3.4, 3.6, 3.10)."""
    from labkit.ch3.loop import simulate

    g = _for_simulate({k: v for k, v in given.items() if k != "preview"})
    with busy(f"{ref.label} and {rec.label} at {len(previews)} preview windows"):
        return [simulate(rob, tk, ref, **kw, **g)] + [simulate(rob, tk, rec, preview=T, **kw, **g) for T in previews]


def _sweep_row(run) -> dict:
    from labkit.ch3.metrics import summary

    s = summary(run)
    keys = (*INDICES, "tau_limit_ratio", "status", "warnings")
    return {"method": run.method, "T": run.params["preview"] or 0.0, **{k: s[k] for k in keys}}


def _settings(p: dict) -> str:
    """The run's settings as the line above its table says them."""
    import math

    # the loop runs whole samples (labkit.ch3.loop.simulate): said where the last one ends well past t_f
    steps = math.ceil(p["tf"] / p["ts"] - 1e-9)
    past = f" (run to {steps * p['ts']:g} s: {steps} whole samples)" if steps * p["ts"] > p["tf"] * 1.01 else ""
    return (f"T_s = {p['ts']:g} s, t_f = {p['tf']:g} s{past}, Kp = {p['Kp'][0]:g}, Kd = {p['Kd'][0]:g}, plant "
            f"{p['plant']}, impl {p['impl']}")


#: the indices of a run the tables show, and how
INDICES = {"mean_tau_norm": ".4g", "peak_tau_norm": ".4g", "peak_ratio_2nd_1st_half": ".3g", "final_qd_norm": ".3g",
           "max_task_error": ".1e", "oscillation": ".2g"}


def _numbers(r: dict) -> list:
    """A run's indices as the tables show them."""
    return [format(r[k], spec) for k, spec in INDICES.items()]


def _print_rows(console, keys: list, cells: list, rows: list, figs, legend: str, tag) -> None:
    """The table of ``cells`` under ``keys``' headers, the legend, each run's warnings (whose: ``tag(r)``), figures."""
    from labkit.ch3.loop import OSC_WARN_ABS, OSC_WARN_REL

    cols = [header(k) for k in keys]
    print_result_table({"rows": [dict(zip(cols, c)) for c in cells], "columns": cols})
    console.print(escape(legend.format(osc=f"oscillation: RMS of ‖q̇‖ minus its 0.1 s moving average, a warning "
                                            f"above {OSC_WARN_REL:g}·max‖q̇‖ (and {OSC_WARN_ABS:g} rad/s)")))
    for r in rows:
        for w in r["warnings"]:
            console.print(f"[yellow]warning[/yellow] ({tag(r)}): {escape(w)}")
    print_files(figs, "figure")


def _print_sweep(console, rob, tk, rec, rows, figs, p) -> None:
    ref = get_method(rec.traits["zero_preview"])
    console.print(f"[bold]{rec.label} preview sweep[/bold], {rob.name} {tk.name} (T = 0: {ref.label}): {tk.title}; "
                  + _settings(p))
    keys = ["method", *INDICES, "status"]
    cells = [[f"{r['T']:g}", get_method(r["method"]).label, *_numbers(r), r["status"]] for r in rows]
    _print_rows(console, ["preview", *keys], cells, rows, figs,
                "{osc}; late/early peak: peak ‖τ‖ of the 2nd half / of the 1st",
                lambda r: f"{get_method(r['method']).label}, T = {r['T']:g} s")
    if not figs:
        console.print("the sweep's figure needs --out FOLDER")


def figure_paths(rob, tk, methods, folder: Path) -> dict[str, Path]:
    """Where :func:`write_figures` puts each figure (norms, joints, strobe) for these methods."""
    tag = methods[0].name if len(methods) == 1 else "all"
    return {k: Path(folder) / f"{labels.stem(rob.name, tk.name, tag, k)}.png" for k in FIGURES if k != "sweep"}


def write_figures(rob, tk, runs, folder: Path) -> list[Path]:
    """The Ch. 3 figures (norms, joints, strobe) of ``runs`` in ``folder``; existing files need allow_overwrite."""
    from labkit.figures import ch3 as P

    where = figure_paths(rob, tk, [r.record for r in runs], folder)
    title = f"{rob.name}, {tk.name}: {tk.title}"
    return [P.save_norms(runs, where["norms"], title=title),
            P.save_joints(runs, where["joints"], title=f"Joint positions — {title}"),
            P.save_strobe(rob, runs, where["strobe"], title=f"Stroboscopic view — {title}")]


def _print_table(console, rob, tk, rows, figs) -> None:
    console.print(f"[bold]{rob.name}[/bold], task [bold]{tk.name}[/bold]: {tk.title}; " + _settings(rows[0]["params"]))
    keys = ["method", "preview", "damping", *INDICES, "joint_ranges", "status"]
    has_gap = any("qp_gap" in r for r in rows)
    if has_gap:
        keys.insert(-1, "qp_gap")
    cells = []
    for r in rows:
        pr, ranges = r["params"], r["q_limit_violations"]
        D = "—" if pr["D"] is None else f"{pr['D'][0]:g}" + ("" if pr["D_next"] is None else f"/{pr['D_next'][0]:g}")
        # 'within', or the joints that leave their range (where and how far, the warnings say)
        ranges = "within" if not ranges else "left: " + ", ".join(f"q{v['joint']}" for v in ranges)
        # 'warning' in the table: the warnings are printed under it
        status = "warning" if r["status"].startswith("warning") else r["status"]
        cells.append([get_method(r["method"]).label, "—" if pr["preview"] is None else f"{pr['preview']:g}", D,
                      *_numbers(r), ranges, *([f"{r['qp_gap']:.0e}"] if has_gap else []), status])
    _print_rows(console, keys, cells, rows, [], "T: the preview window; D: the damping (D_k/D_k+1); late/early "
                "peak: peak ‖τ‖ of the 2nd half / of the 1st; e = x_d − f(q); {osc}; controller + plant "
                f"{rows[0]['us_per_step']['total_us']:.0f} µs/step ({get_method(rows[0]['method']).label}), --json "
                "for all timings", lambda r: get_method(r["method"]).label)
    if has_gap:
        worst = max(r["qp_gap"] for r in rows)
        console.print(f"closed form (3.8) vs OSQP: worst relative gap over all steps {worst:.2e}")
    print_files(figs, "figure")
