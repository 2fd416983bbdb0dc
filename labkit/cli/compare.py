"""``labkit compare``: Fig. 2.3's comparison for any start and goal (:mod:`labkit.study.compare`); thin.

Example (shell):
    labkit compare --task 1                                  # Table 2.2's Task 1 with Table 2.3's parameters
    labkit compare --q0 pi/4,pi/4,pi/4 --xf -0.4,0.4 --tune --budget 100 --out figs/
    labkit compare --q0 pi/4,pi/4,pi/4 --xf 0,-1 --methods acc,wpv --set acc.gamma=0.5 --json
    labkit compare --robot-file examples/robots/planar4r.toml --q0 0.6,0.5,0.4,0.3 --xf 0.9,0.5 --quick
"""
from __future__ import annotations

import contextlib
from pathlib import Path
from typing import List, Optional

from rich.markup import escape
from rich.table import Table

from labkit import impl as impl_mod
from labkit import literals, methods, outputs
from labkit import methods as M
from labkit.cli import vocabulary as V
from labkit.cli.common import busy, console, parse_vector, print_files, print_json, print_rows
from labkit.cli.sweep import progress_bar
from labkit.errors import InputError


def _sets(items: list) -> dict:
    """--set METHOD.NAME=VALUE items as {method: {name: value}}."""
    out: dict = {}
    for it in items or []:
        key, eq, val = str(it).partition("=")
        meth, dot, name = key.strip().partition(".")
        if not (eq and dot and meth and name and val.strip()):
            raise InputError(f"--set {it}: expected METHOD.PARAMETER=VALUE, e.g. --set acc.gamma=0.8")
        v: object = val.strip()
        with contextlib.suppress(ValueError):  # not a number: a choice (gamma_mode=matrix), checked below
            v = literals.number(v)
        m, pname = meth.strip().lower(), name.strip().lower().replace("-", "_")
        if m in M.names(2) and pname not in M.get(m).param_names():
            # named here: the record's own message would name an option --NAME that compare does not have
            raise InputError(f"--set {it}: '{pname}' is not a parameter of {M.get(m).label}; its parameters are "
                             f"{', '.join(M.get(m).param_names())}")
        if m in M.names(2):
            try:
                M.get(m).make_params({pname: v})
            except InputError as e:
                raise InputError(f"--set {it}: expected {e.expected}", name="set", value=it,
                                 expected=e.expected) from None
        out.setdefault(m, {})[pname] = v
    return out


def register(app):
    task_panel = f"{V.TASK}: Table 2.2's tasks 1, 2, 3 (their q0 and x_f, Table 2.3's parameters), or a " \
                 "start --q0 and a goal --xf or --qf"
    method_panel = f"{V.METHOD}: the Ch. 2 methods, each along its own Cartesian path from q0"
    run_panel = f"{V.RUN}: the global optimum by direct collocation, then TOPP on its joint path"

    # the short help is set here: click ends it at the first ". ", which is inside "Fig. 2.3"
    @app.command("compare", lists=_print_tasks, short_help="Thesis Fig. 2.3: the global optimum against the two-step methods.")
    def compare_cmd(
        robot: Optional[str] = V.opt("--robot", None, panel=task_panel),
        robot_file: Optional[Path] = V.opt("--robot-file", None, panel=task_panel),
        task: Optional[str] = V.opt("--task", None, panel=task_panel),
        q0: Optional[str] = V.opt("--q0", None, panel=task_panel),
        xf: Optional[str] = V.opt("--xf", None, panel=task_panel, help="goal: the task position x_f [m] (2.34)"),
        qf: Optional[str] = V.opt("--qf", None, panel=task_panel,
                                  help="goal: the configuration q_f [rad] (2.35), not --xf"),
        methods: Optional[str] = V.opt("--methods", None, panel=method_panel,
                                       help="the methods compared, a comma list (default: all)"),
        sets: List[str] = V.opt("--set", [], panel=method_panel,
                                help="METHOD.NAME=VALUE, a parameter (repeat), e.g. acc.gamma=0.8"),
        impl: Optional[str] = V.opt("--impl", None, panel=method_panel),
        tune: bool = V.opt("--tune", False, panel=V.STUDY, help="tune each method first (labkit tune's search)"),
        budget: int = V.opt("--budget", 200),
        intervals: Optional[int] = V.opt("--intervals", None, panel=run_panel,
                                         help="collocation intervals N (default 100)"),
        scheme: str = V.opt("--scheme", "trapezoidal", panel=run_panel, help="trapezoidal | hermite-simpson"),
        ds: Optional[float] = V.opt("--ds", None, show_default="0.001"),
        topp_grid: Optional[int] = V.opt("--topp-grid", None, show_default="1000"),
        tau_scale: float = V.opt("--tau-scale", 1.0),
        qd_scale: float = V.opt("--qd-scale", 1.0),
        quick: bool = V.opt("--quick", False, panel=run_panel),
        workers: Optional[int] = V.opt("--workers", None),
        scheduler: Optional[str] = V.opt("--scheduler", None),
        scheduler_timeout: float = V.opt("--scheduler-timeout", 10.0),
        as_json: bool = V.opt("--json", False),
        out: Optional[Path] = V.opt("--out", None),
        force: bool = V.opt("--force", False),
        old_grid: Optional[str] = V.renamed("--grid", "--topp-grid (TOPP grid points)"),
    ):
        """The comparison procedure of thesis Fig. 2.3: the global minimum-time motion from q0 to x_f
        (direct collocation), TOPP on its joint path, and each two-step method (tuned with --tune)
        along its Cartesian path from the same q0, with the % over the optimum."""
        from labkit.model.robotfile import robot_for_task
        from labkit.study import compare as C
        from labkit.study.store import to_json

        rob = robot_for_task(robot, robot_file)
        params = {}
        name = ""
        if task is not None:
            if q0 is not None or xf is not None or qf is not None:
                raise InputError("--task gives q0 and x_f (Table 2.2): leave out --q0, --xf and --qf, or drop --task")
            if rob.name != "planar3r":
                raise InputError(f"--task names Table 2.2's tasks of the 3R arm; --robot {rob.name} has none "
                                 "(give --q0 and --xf)")
            t = C.thesis_task(task)
            q, goal_x, goal_q, name = t["q0"], t["xf"], None, t["name"]
            params = {k: dict(v) for k, v in t["params"].items()}
        else:
            if q0 is None:
                raise InputError("give the start --q0 (and the goal --xf or --qf), or a Table 2.2 task with --task 1")
            q = parse_vector(q0, "--q0", rob.dof)
            goal_x = parse_vector(xf, "--xf", rob.m)
            goal_q = parse_vector(qf, "--qf", rob.dof)
        mlist = None if methods is None else [m.strip() for m in methods.split(",") if m.strip()]
        if mlist is not None:  # Table 2.3's parameters of the methods compared
            if not mlist:
                raise InputError("--methods: no method named; give a comma list, e.g. --methods acc,wpv,pgv")
            params = {k: v for k, v in params.items() if k in {m.lower() for m in mlist}}
        for m, vals in _sets(sets).items():
            params.setdefault(m, {}).update(vals)
        base = C.SETTINGS["quick" if quick else "full"]
        folder = outputs.folder(out)
        impl = impl_mod.chosen(impl)
        files = ("compare.json", "compare_strobe.png", "compare_profiles.png")
        targets = [outputs.claim(folder / n) for n in files] if folder is not None else []
        # the collocation alone runs for many seconds: a spinner, or the tuning's bar with --tune
        waiting = busy("compare: the optimum by direct collocation, then each method along its path") \
            if not (tune or as_json) else contextlib.nullcontext()
        with waiting, progress_bar("compare: collocation, then tuning", budget, tune and not as_json) as bar:
            res = C.compare(rob, q0=q, xf=goal_x, qf=goal_q, methods=mlist, params=params, tune=tune,
                            budget=budget, N=intervals if intervals is not None else base["N"], scheme=scheme,
                            ds=ds if ds is not None else base["ds"],
                            grid=topp_grid if topp_grid is not None else base["grid"], tau_scale=tau_scale,
                            qd_scale=qd_scale, impl=impl, workers=workers, scheduler=scheduler,
                            timeout=scheduler_timeout, name=name,
                            progress=lambda m, done, total, row: bar(done, total, row))
        d = res.to_dict()
        if folder is not None:
            from labkit.figures import compare as F

            d["figures"] = [str(F.save_strobes(res, targets[1])), str(F.save_profiles(res, targets[2]))]
            outputs.write_text(targets[0], to_json(d) + "\n")
            d["files"] = [str(targets[0])]
        if as_json:
            print_json(d)
            return
        _print(console, res, d)


def _print_tasks(as_json: bool) -> None:
    from labkit.study import compare as C

    print_rows([{"task": k, **{x: C.thesis_task(k)[x] for x in ("q0", "xf")}} for k in C.THESIS_TASKS], as_json,
               lambda r: f"[bold]{r['task']}[/bold] (Table 2.2): q0 = {', '.join(f'{v:.4g}' for v in r['q0'])} "
                         f"rad, x_f = {', '.join(f'{v:g}' for v in r['xf'])} m")


def _print(console, res, d: dict) -> None:
    from labkit.study import causes
    from labkit.study.axes import point_text

    c = d["collocation"]
    goal = "x_f = " + ", ".join(f"{v:g}" for v in d["goal"]["xf"]) if "xf" in d["goal"] else \
        "q_f = " + ", ".join(f"{v:.4g}" for v in d["goal"]["qf"])
    console.print(f"[bold]{res.robot.name}[/bold]{' ' + res.name if res.name else ''}: from q0 = "
                  f"{', '.join(f'{v:.4g}' for v in d['q0'])} to {goal}, torque and velocity bounds "
                  f"({d['settings']['tau_scale']:g}·τ_max, {d['settings']['qd_scale']:g}·q̇_max)")
    t = Table()
    for col in ("solution", "t_f [s]", "over the optimum", "parameters", "plans", "joint path [rad]",
                "null-space share", "held by"):
        t.add_column(escape(col), justify="right" if col in ("t_f [s]", "over the optimum", "plans", "joint path [rad]",
                                                   "null-space share") else "left")
    tp = d["topp_on_optimal_path"]
    t.add_row(f"direct collocation (N = {c['N']}, {c['scheme']})", f"{c['tf']:.4f}", "—", *[""] * 5)
    t.add_row("TOPP on the optimal joint path", f"{tp['tf_topp']:.4f}", f"{100 * tp['gap_rel']:+.2f} %", *[""] * 5)
    for r in d["rows"]:
        p = escape(point_text({k: v for k, v in r["params"].items() if k in _shown(r["method"])}))
        name = r["method"] + (" tuned" if r["tuned"] else "")
        if r["tf"] is None:
            t.add_row(name, "—", escape(causes.LABELS.get(r["cause"], "failed")), p, str(r["plans"]), "", "", "")
        else:
            t.add_row(name, f"{r['tf']:.4f}", f"{r['over_optimum_%']:+.1f} %", p, str(r["plans"]),
                      f"{r['joint_path_length']:.3f}", f"{100 * r['null_space_share']:.0f} %", escape(r["held_by"] or ""))
    console.print(t)
    console.print(f"ordering: {d['ordering']}")
    for r in d["rows"]:
        if r["note"]:
            console.print(f"• {r['method']}: {escape(r['note'])}")
        if r.get("at_edge"):
            console.print(f"• {r['method']}: the tuned {', '.join(r['at_edge'])} lies at an end of its search range")
    for n in d["notes"]:
        console.print(f"• {escape(n)}")
    print_files(d.get("files", []) + d.get("figures", []))


def _shown(label: str) -> tuple:
    """The parameters a table shows for a method (the thesis' ones: Table 2.3's columns)."""
    rec = methods.get(label)
    return tuple(n for n in rec.param_names() if rec.param_spec(n)["thesis"])
