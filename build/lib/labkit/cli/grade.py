"""``labkit grade``: run the graded checks on an implementation and write Gradescope's results.json.

Grading is not an error: the exit code is 0 whatever the score; 2 only for bad input (unknown
step, missing folder, a results file that exists without ``--force``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app):
    @app.command()
    def grade(
        impl: str = typer.Option("exercises", "--impl",
                                 help="what to grade: 'exercises' (the installed package, the same one "
                                      "'labkit plan/track --impl exercises' run, never a folder of that name in "
                                      "the current directory), 'solutions', or PATH, a folder with your step "
                                      "files: --impl ./exercises grades your own copy"),
        step: Optional[str] = typer.Option(None, "--step", help="only these steps, e.g. ex04_acc, ex04 or 4 (comma-separated)"),
        as_json: bool = typer.Option(False, "--json", help="print the results.json content instead of the table"),
        results: Path = typer.Option(Path("results.json"), "--results", help="where to write Gradescope's results.json"),
        no_results: bool = typer.Option(False, "--no-results", help="do not write a results file"),
        force: bool = typer.Option(False, "--force", help="overwrite an existing results file"),
        timeout: float = typer.Option(20.0, "--timeout", help="seconds each check may run before it is killed"),
    ):
        """Grade an implementation: every function of ex01..ex09 against the reference and the thesis.

        To grade your own folder (a clone or copy where you filled in exercises/), pass its path:
        labkit grade --impl ./exercises (or --impl PATH). The bare names 'exercises' and 'solutions'
        always mean the installed packages, exactly as for labkit plan/track --impl.
        """
        from labkit import grading
        from labkit.errors import InputError

        if not timeout > 0:
            raise InputError(f"--timeout must be a positive number of seconds, got {timeout:g}")
        grading.select_steps(step)  # unknown step -> exit 2 before any work
        grading.resolve_impl(impl)
        out_path = None if no_results else Path(results)
        if out_path is not None and out_path.is_dir():
            raise InputError(f"--results {out_path} is a folder; give a file name, e.g. "
                             f"--results {out_path / 'results.json'}")
        if out_path is not None and out_path.exists() and not force:
            raise InputError(f"{out_path} already exists: not overwritten. Pass --force to replace it, "
                             f"--results OTHER.json to write elsewhere, or --no-results")
        if out_path is not None and not out_path.parent.exists():
            raise InputError(f"--results {out_path}: folder {out_path.parent} does not exist")

        try:
            report = _run(grading, impl, step, timeout, show_progress=not as_json)
        except BaseException as e:  # the grader itself broke: still leave a results.json behind
            if out_path is not None and not isinstance(e, InputError):
                grading.write_results(grading.failed_report(impl, f"{type(e).__name__}: {e}", step), out_path,
                                      force=True)
            raise
        data = report.to_gradescope()
        if out_path is not None:
            grading.write_results(data, out_path, force=True)
        if as_json:
            from labkit.cli.app import print_json

            print_json(data)
            return
        _print_table(report, out_path)


def _run(grading, impl, step, timeout, show_progress):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from labkit.cli.app import err_console

    n = sum(1 for c in grading.all_checks() if c.step in grading.select_steps(step))
    if not (show_progress and err_console.is_terminal):
        return grading.grade(impl, steps=step, timeout=timeout)
    with Progress(TextColumn("grading"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
                  console=err_console, transient=True) as bar:
        task = bar.add_task("", total=n)
        return grading.grade(impl, steps=step, timeout=timeout,
                             progress=lambda r: bar.update(task, advance=1, description=r.check.number))


def _print_table(report, out_path):
    from rich.table import Table
    from rich.text import Text

    from labkit.cli.app import console

    t = Table(title=f"labkit grade — {report.impl}", show_lines=False)
    t.add_column("#", justify="right", no_wrap=True)
    t.add_column("step", no_wrap=True)
    t.add_column("check", overflow="fold", ratio=3)
    t.add_column("score", justify="right", no_wrap=True)
    t.add_column("result", overflow="fold", ratio=4)
    for r in report.results:
        style = "green" if r.passed else "red"
        t.add_row(r.check.number, r.check.step, r.check.title, Text(f"{r.score}/{r.check.weight}", style=style),
                  Text(r.output, style=None if r.passed else "red"))
    t.add_section()
    t.add_row("", "", Text("Total", style="bold"), Text(f"{report.score}/{report.max_score}", style="bold"), "")
    console.print(t)
    console.print(f"Total: {report.score}/{report.max_score} points "
                  f"({sum(r.passed for r in report.results)}/{len(report.results)} checks passed, "
                  f"{report.execution_time:.1f} s)")
    if out_path is not None:
        console.print(f"results written to {out_path}")
