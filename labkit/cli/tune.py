"""``labkit tune``: a method's best parameters on a task within a budget of plans, one search for every method
(:mod:`labkit.study.tune`: a grid, then a coordinate search, log scale over decades); thin: parses, calls, prints.

Example (shell):
    labkit tune --robot planar3r --task line --method acc --budget 200
    labkit tune --robot ur10 --task circle --method acc --params gamma,null_damping --json
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from labkit import outputs
from labkit.cli import vocabulary as V
from labkit.cli.common import console, print_files, print_json, set_signature
from labkit.cli.errors import option_for, render_messages
from labkit.cli.plan import params_text, print_task_list
from labkit.cli.sweep import RUN_OPTIONS, given_params, interrupted, plan_parameters, problem_from_options, progress_bar
from labkit.errors import InputError

_SEARCH = f"{V.STUDY}: a grid, then a coordinate search in the records' ranges, within --budget plans"
TUNE_OPTIONS = {
    "budget": (V.opt("--budget", 200, panel=_SEARCH), int),
    "params": (V.opt("--params", None, panel=_SEARCH,
                     help="the parameters to search, a comma list (default: all with a range)"), Optional[str]),
    "out": (V.opt("--out", None), Optional[Path]),
    "force": (V.opt("--force", False), bool),
}


def tune_cmd(**kw):
    """Tune a method's parameters on a task: a grid, then a coordinate search (log scale where a
    range spans decades), within a budget of plans, the same for every method; prints the best
    parameters, t_f, the plans used and the spread (thesis Sec. 2.4: 'the best values are
    searched on a discretized grid')."""
    from labkit.study.store import to_json
    from labkit.study.tune import check_budget, tune

    budget = check_budget(kw["budget"])
    problem, names = problem_from_options(kw)
    chosen = None if kw["params"] is None else [p.strip().lower().replace("-", "_") for p in kw["params"].split(",")
                                                if p.strip()]
    if chosen is not None and not chosen:
        raise InputError("--params: no parameter named; give a comma list, e.g. --params gamma,null_damping")
    from labkit.study.axes import search_dims

    dims = search_dims(problem.record, chosen)
    fixed = [d for d in dims if d.name in given_params(kw)]
    if fixed:
        dim = fixed[0]
        raise InputError(f"{option_for(dim.name)} fixes {dim.name}, which tune searches; leave it out of --params "
                         f"(its search range: {dim.lo:g} to {dim.hi:g}) or drop the option")
    folder = outputs.folder(kw["out"])
    targets = [outputs.claim(folder / n) for n in ("tune.json", "tune_search.png")] if folder is not None else []
    title = f"tune {problem.record.label} {problem.robot} {problem.task or 'path'}"
    with progress_bar(title, budget, not kw["as_json"]) as bar, interrupted(
            lambda: f"interrupted: the search was stopped after {bar.done} of {budget} plans; nothing was written"):
        res = tune(problem, [d.name for d in dims], budget, workers=kw["workers"], scheduler=kw["scheduler"],
                   timeout=kw["scheduler_timeout"], progress=bar)
    d = render_messages(res.to_dict(), names)
    if folder is not None:
        from labkit.figures.sweep import save_tune_figure

        outputs.write_text(targets[0], to_json(d) + "\n")
        d["files"] = [str(targets[0]), str(save_tune_figure(res, targets[1]))]
    if kw["as_json"]:
        print_json(d)
    else:
        _print(console, res, d)
    if res.best is None:
        raise typer.Exit(1)


def _print(console, res, d: dict) -> None:
    from labkit.study import causes
    from labkit.study.axes import point_text

    rec = res.problem.record
    console.print(f"[bold]{rec.label}[/bold] on [bold]{res.problem.robot}[/bold], task "
                  f"[bold]{res.problem.task or 'task file'}[/bold]: searched "
                  + ", ".join(f"{s['name']} in [{s['lo']:g}, {s['hi']:g}] ({s['scale']})" for s in d["searched"]))
    st = d["start"]
    start = point_text(st["point"])
    console.print(f"start ({'the task’s thesis values' if res.problem.task_defaults and res.problem.path is None else 'defaults'}"
                  f"): {start} → " + (f"{st['tf']:.4f} s" if st["tf"] is not None else
                                      causes.LABELS.get(st["cause"], "failed")))
    if res.best is None:
        console.print(f"[red]no parameter set could be planned in {res.plans} plans[/red]")
    else:
        gain = d["vs_start_%"]
        console.print(f"[bold]best: {escape(point_text(res.best['point']))} → t_f = {res.best['tf']:.4f} s[/bold]"
                      + (f" ({gain:+.1f} % against the start)" if gain is not None else ""))
        console.print("parameters in full: " + params_text(d["params"]))
    from labkit.study.runner import where_text

    sp = d["spread"]
    srch = d["search"]
    console.print(f"plans: {res.plans} of a budget of {res.budget} ({srch['grid_points']} on a grid of "
                  f"{srch['grid_k']} per parameter, {srch['local_steps']} coordinate-search steps, "
                  f"{srch['restarts']} restarts) {where_text(srch['where'])}")
    if sp["planned"]:
        nb = sp["near_best"]
        rng = "; ".join(f"{k} {lo:g}..{hi:g}" for k, (lo, hi) in nb["ranges"].items())
        console.print(f"spread: t_f {sp['tf_min']:.4f} / {sp['tf_median']:.4f} / {sp['tf_max']:.4f} s (min / median / "
                      f"max of the {sp['planned']} plans that gave a t_f); within {100 * nb['within']:g} % of the best: {nb['points']} "
                      f"points, {rng}")
    if sp["failed"]:
        console.print("failed: " + ", ".join(f"{causes.LABELS[k]} {v}" for k, v in sp["failed"].items()))
    if d["at_edge"]:
        console.print(f"[yellow]note:[/yellow] the best {', '.join(d['at_edge'])} lies at an end of its search "
                      "range: the range may be what limits t_f (labkit sweep beyond it to see)")
    print_files(d.get("files", []))


def register(app):
    app.command("tune", lists=print_task_list)(set_signature(tune_cmd, plan_parameters({**RUN_OPTIONS, **TUNE_OPTIONS})))
