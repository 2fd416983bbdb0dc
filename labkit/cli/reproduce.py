"""``labkit reproduce NAME``: one of the thesis' tables or figures, our numbers beside its own; and
``labkit reproduce all``: every scenario, progress over them and inside the long ones, one
summary table, each result's JSON and figures, and ``report.html``."""
from __future__ import annotations

import contextlib
import functools
import shlex
import sys
import time
from pathlib import Path
from typing import Optional

import typer
from rich.markup import escape

from labkit import impl, outputs
from labkit.cli import vocabulary as V
from labkit.cli.common import console, err_console, print_json, print_result_table, print_rows
from labkit.cli.errors import render_messages
from labkit.errors import InputError
from labkit.report import compare
from labkit.report.compare import summary_line
from labkit.report.run import Progress, outputs_of, run_all, summary_rows, write_json

DEFAULT_OUT = Path("reproduce-output")


class LineProgress(Progress):
    """Piped output (CI logs, make): one plain line per finished scenario, on stderr."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr

    def scenario_start(self, i, n, name, title):
        print(f"[{i + 1}/{n}] {name} ...", file=self.stream, flush=True)

    def scenario_end(self, i, n, entry):
        print(f"[{i + 1}/{n}] {entry['name']}: {entry['status']} ({entry['seconds']:.1f} s)",
              file=self.stream, flush=True)


class BarProgress(Progress):
    """A terminal: a rich bar over the scenarios and one inside the current scenario's loop."""

    def __init__(self, console):
        from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
        from rich.progress import Progress as RP

        self.bars = RP(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                       TimeElapsedColumn(), console=console, transient=True)
        self.outer = None
        self.inner = None

    def __enter__(self):
        self.bars.__enter__()
        return self

    def __exit__(self, *exc):
        return self.bars.__exit__(*exc)

    def scenario_start(self, i, n, name, title):
        if self.outer is None:
            self.outer = self.bars.add_task("scenarios", total=n)
        self.bars.update(self.outer, description=f"scenarios: {name}", completed=i)

    def scenario_end(self, i, n, entry):
        self.bars.update(self.outer, completed=i + 1)
        self.bars.console.print(f"{entry['name']}: {entry['status']} ({entry['seconds']:.1f} s)")

    depth = 0  # loops inside loops: only the outermost one gets a bar

    def steps_start(self, label, total):
        self.depth += 1
        if self.depth == 1:
            self.inner = self.bars.add_task(f"  {label}", total=total)

    def step(self):
        if self.depth == 1:
            self.bars.advance(self.inner)

    def steps_end(self):
        if self.depth == 1:
            self.bars.remove_task(self.inner)
            self.inner = None
        self.depth -= 1


def _progress(console):
    if console.is_terminal and sys.stderr.isatty():
        return BarProgress(console)
    return contextlib.nullcontext(LineProgress())


def reproduce_all(out: Optional[Path], quick: bool, force: bool, as_json: bool,
                  only: Optional[str] = None) -> int:
    """The work of ``labkit reproduce all``; returns the exit code (1 when a scenario failed)."""
    from labkit import scenarios
    from labkit.report import html, machine

    chosen = scenarios.all_scenarios()
    if only:
        from labkit.bench import select  # one rule for --only in every command

        chosen = {k: chosen[k] for k in select(chosen, only, what="scenario")}
    out = outputs.folder(out or DEFAULT_OUT)
    report = out / "report.html"
    # every name this run writes, claimed before any work (figures are the scenarios' own)
    for p in [report, out / "summary.json", *outputs_of(chosen, out)]:
        outputs.claim(p)
    for name in chosen:
        d = out / name
        if d.is_dir() and any(d.iterdir()) and not force:
            raise outputs.OverwriteError(f"{d} holds figures of an earlier run: rerun with --force to "
                                         "overwrite them, or give another --out folder")
    t0, c0 = time.perf_counter(), time.process_time()
    with _progress(err_console) as prog:
        entries = run_all(chosen, full=not quick, out=out, progress=prog, render=render_messages)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    cmd = "labkit reproduce all" + (" --quick" if quick else "") + (f" --only {shlex.quote(only)}" if only else "")
    info = machine.describe(cpu)
    html.write_report(report, entries, title="labkit: the thesis reproduced", wall_time=wall,
                      machine=info, command=cmd,
                      intro="Every scenario labkit knows, ours beside the numbers Al Khudir's thesis prints. "
                            + ("Quick variant: coarse grids, numbers move slightly. " if quick else ""))
    summary = {"command": cmd, "quick": quick, "wall_time_s": wall, "cpu_time_s": cpu, "machine": info,
               "report": str(report), "scenarios": summary_rows(entries)}
    write_json(out / "summary.json", summary)
    failed = [e for e in entries if e["status"] == "failed"]
    if as_json:
        print_json(summary)
    else:
        rows = summary_rows(entries)
        print_result_table({"rows": rows, "columns": ["scenario", "ours", "thesis", "ratio", "status"]},
                           title=f"labkit reproduce all{' --quick' if quick else ''}")
        for r in rows:
            console.print(f"[bold]{escape(r['scenario'])}[/bold] ({escape(r['compared'])}): {escape(r['reason'])}",
                          highlight=False)
        console.print(summary_line(entries), highlight=False, markup=False)
        # CPU time beside wall time: on a shared machine the wall time says more about the others
        console.print(f"wall time {wall:.1f} s, CPU time {cpu:.1f} s on {info['cores']} cores ({info['cpu']})")
        console.print(f"JSON and figures in {escape(str(out))}/", soft_wrap=True)  # a path is never broken
        console.print(escape(str(report)), soft_wrap=True)
    return 1 if failed else 0


def reproduce(
    name: str = typer.Argument(..., help="scenario, e.g. table-2.1, fig-3.3; 'all' for every scenario and "
                                         "report.html; 'list' to list them"),
    quick: bool = V.opt("--quick", False),
    only: Optional[str] = V.opt("--only", None, panel=f"{V.RUN}: with all, --only picks the scenarios it runs"),
    tuned: bool = V.opt("--tuned", False, panel=V.STUDY,
                        help="the thesis' parameters beside each method tuned (tables 2.1, 2.3, 2.5, 2.7)"),
    budget: Optional[int] = V.opt("--budget", None, show_default="200; --quick 6"),
    as_json: bool = V.opt("--json", False),
    out: Optional[Path] = V.opt("--out", None, show_default="reproduce-output with all"),
    force: bool = V.opt("--force", False),
):
    """Re-run one of the thesis' tables or figures (or all of them) and print our numbers beside the thesis'."""
    from labkit import scenarios

    if name.strip().lower() != "list":  # the listing runs nothing
        # every scenario is the reference's numbers beside the thesis' (docs/results.md): there is no
        # --impl, as a student's run would be judged against causes documented for the reference
        impl.require_reference("labkit reproduce", "it is an instructor command (the thesis' tables and figures "
                               "on the reference); run your own steps with labkit plan or labkit track")
    if name.lower() == "all":
        if tuned or budget is not None:
            raise InputError("--tuned runs one table (hundreds of plans per method): give its name, e.g. "
                             "labkit reproduce table-2.5 --tuned")

        rc = reproduce_all(out, quick=quick, force=force, as_json=as_json, only=only)
        if rc:
            raise typer.Exit(rc)
        return
    if only is not None:
        raise InputError(name="only", value=only, expected="used with 'labkit reproduce all' only")
    if name.strip().lower() == "list":
        print_rows([{"name": s.name, "title": s.title, "tuned": s.tuned is not None}
                    for s in scenarios.all_scenarios().values()], as_json,
                   lambda s: f"[bold]{s['name']}[/bold]  {s['title']}" + ("  (also --tuned)" if s["tuned"] else ""))
        return
    sc = scenarios.get(name)
    if budget is not None and not tuned:
        raise InputError("--budget is the tuning budget of --tuned: add --tuned, or drop --budget")
    if tuned and sc.tuned is None:
        have = [s.name for s in scenarios.all_scenarios().values() if s.tuned is not None]
        raise InputError(f"{sc.name} has no --tuned variant; the scenarios with one: {', '.join(have)}")
    run = functools.partial(sc.tuned, budget=budget) if tuned else sc.fn
    if tuned:  # up to half an hour without a line otherwise
        err_console.print(tuning_line(sc.name, sc.tuned.tasks, budget, quick), highlight=False, markup=False,
                          soft_wrap=True)
    with _progress(console) as progress, scenarios.reporting(progress):
        res = run(full=not quick, out=outputs.folder(out))
    res = render_messages(res)
    if out is not None and not res.get("figures"):
        res.setdefault("notes", []).append(f"{sc.name} writes no figures: --out {out} was left empty")
    if as_json:
        print_json(res)
        return
    print_result_table(compare.readable(res), title=f"{res.get('scenario', sc.name)}: {sc.title}")
    v = compare.verdict(res)
    for line in compare.held_out_lines(res):  # a reconstructed setup: what it was fitted on, what it predicts
        console.print(line, highlight=False, markup=False)
    console.print(f"{v['status']}: {v['reason']}", highlight=False, markup=False)


#: seconds a tuning plan took on the 2-core VM, fewest to most (docs/results.md: 1200-1800 plans in 642-1828 s)
SECONDS_A_PLAN = (0.5, 1.5)


def tuning_line(name: str, tasks: int, budget: Optional[int], quick: bool) -> str:
    """What ``reproduce NAME --tuned`` is about to do, how many plans and roughly how long (before it goes quiet).

    Example:
        >>> tuning_line("table-2.5", 2, 60, False)
        'labkit: table-2.5 --tuned: PGV, WPV, ACC tuned alike on 2 tasks, up to 60 plans each (360 plans, roughly 3-9 min on a 2-core machine); the table comes at the end'
    """
    from labkit import methods
    from labkit.study.tables import budget_of

    b = budget_of(not quick, budget)
    labels = [m.label for m in methods.of_chapter(2)]
    n = len(labels) * tasks * b
    lo, hi = (n * s for s in SECONDS_A_PLAN)
    took = f"{lo / 60:.0f}-{hi / 60:.0f} min" if hi >= 120 else f"{lo:.0f}-{hi:.0f} s"
    return (f"labkit: {name} --tuned: {', '.join(labels)} tuned alike on {tasks} task{'s' * (tasks > 1)}, up to {b} "
            f"plans each ({n} plans, roughly {took} on a 2-core machine); the table comes at the end")


def register(app):
    app.command()(reproduce)
