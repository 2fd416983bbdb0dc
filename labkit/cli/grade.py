"""``labkit grade``: the graded checks on an implementation and Gradescope's results.json; ``--batch``: every
submission of a folder and a CSV gradebook. The exit code is 0 whatever the score; 2 only for bad input (a
results file without ``--force``; a submission without step files still gets a results.json with 0)."""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer
from rich.table import Table
from rich.text import Text

from labkit import impl as impl_mod
from labkit import outputs
from labkit.cli.common import console, given, print_json
from labkit.cli.vocabulary import opt
from labkit.cli.runner import Interrupted
from labkit.errors import InputError
from labkit.impl import NoReferenceError

_INPUTS_HELP = ("practice: the fixed practice inputs (what a student handout grades, against its stored practice "
                "data); hidden: inputs drawn fresh from the same distributions (what the autograder grades; needs the "
                "reference solutions). Default: hidden where the solutions are installed, else practice")


def register(app):
    @app.command()
    def grade(
        ctx: typer.Context,
        impl: str = opt("--impl", "exercises"),
        step: Optional[str] = opt("--step", None),
        inputs: Optional[str] = typer.Option(None, "--inputs", help=_INPUTS_HELP),
        seed: Optional[str] = opt("--seed", None),
        as_json: bool = opt("--json", False),
        verbose: bool = typer.Option(False, "--verbose", help="every check of every step (by default one line a step; "
                                                              "--step shows the checks of its steps)"),
        results: Optional[Path] = typer.Option(None, "--results", help="where to write Gradescope's results.json "
                                               "(default: results.json here, or in --out, replaced on every run "
                                               "where it is the grader's own; any other file is not overwritten "
                                               "without --force)"),
        no_results: bool = typer.Option(False, "--no-results", help="do not write a results file"),
        force: bool = opt("--force", False),
        timeout: float = typer.Option(20.0, "--timeout", help="seconds each check may run before it is killed"),
        import_timeout: float = typer.Option(10.0, "--import-timeout", help="seconds importing one step file may take"),
        deadline: float = opt("--deadline", 300.0),
        isolation: Optional[str] = typer.Option(None, "--isolation",
                                                help="root | userns | plain: how the graded code is isolated "
                                                     "(default: the strongest this machine allows; see labkit/sandbox)"),
        batch: Optional[Path] = typer.Option(None, "--batch", help="grade every submission (sub-folder or zip) of "
                                                                    "this folder; needs --gradebook"),
        gradebook: Optional[Path] = typer.Option(None, "--gradebook", help="with --batch: the CSV to write (one row "
                                                                            "a submission, a column a step)"),
        results_dir: Optional[Path] = typer.Option(None, "--results-dir", help="with --batch: where each submission's "
                                                   "results.json goes (default: GRADEBOOK_results/ beside the CSV)"),
        workers: Optional[int] = opt("--workers", None),
        scheduler: Optional[str] = opt("--scheduler", None),
        challenge: bool = opt("--challenge", False),
        challenge_file: Optional[Path] = opt("--challenge-file", None),
        out: Optional[Path] = opt("--out", None),
    ):
        """Grade an implementation: every function of ex01..ex10 against the reference and the thesis.

        To grade your own folder (a clone or copy where you filled in exercises/), pass its path: labkit grade
        --impl ./exercises (or --impl PATH: a folder with your step files, one or two folders above it, or a zip
        of it). The bare names 'exercises' and 'solutions' always mean the installed packages, as for plan/track
        --impl. A hidden grading prints its --seed: give it again to regrade on the same inputs. --workers and
        --scheduler go with --batch; --force replaces a results file, gradebook or figures of an earlier run.

        The class challenge: --challenge runs challenge.py, your own joint-path method, on the challenge's paths
        (t_f per path, the total, the score against the baseline); --challenge-file takes the instructor's TOML,
        --out draws your phase plane and strobe beside the baseline's.
        """
        from labkit import grading
        from labkit.grading import results as results_mod
        from labkit.grading.submission import NoSubmission

        for flag, value, top in (("--timeout", timeout, 3600), ("--import-timeout", import_timeout, 600),
                                 ("--deadline", deadline, 86400)):
            if not 0 < value <= top:
                raise InputError(f"{flag} must be in (0, {top}] seconds, got {value:g}")
        for flag, choice, known in (("--inputs", inputs, ("practice", "hidden")),
                                    ("--isolation", isolation, ("root", "userns", "plain"))):
            if choice is not None and choice not in known:
                raise InputError(f"{flag} {choice}: {', '.join(known[:-1])} or {known[-1]}")
        if inputs == "hidden" or (inputs is None and grading.default_inputs() == "hidden"):
            grading.make_context("hidden", reference="solutions")  # no reference -> one line, exit 2
        elif seed is not None:  # the practice inputs are fixed: a seed would be ignored
            raise InputError(f"--seed {seed} draws hidden inputs, and these are the practice ones"
                             + (": drop --seed" if inputs is None else ": add --inputs hidden or drop --seed"))
        # an unknown step -> exit 2 before any work
        n_checks = sum(1 for c in grading.all_checks() if c.step in grading.select_steps(step))
        opts = dict(steps=step, timeout=timeout, import_timeout=import_timeout, deadline=deadline, inputs=inputs,
                    isolation=isolation)
        if (challenge_file is not None or out is not None) and not challenge:
            raise InputError(f"{'--challenge-file' if challenge_file is not None else '--out'} goes with --challenge")
        if challenge:
            if step:
                raise InputError("--step and --challenge exclude each other: the challenge grades challenge.py alone")
            if given(ctx, "timeout"):
                raise InputError("--timeout is a graded step's; the challenge's time per path is its TOML's timeout "
                                 "(--challenge-file), and --deadline bounds the whole run")
            from labkit.grading import challenge as challenge_mod

            cfg = challenge_mod.load_config(challenge_file)  # a bad challenge file -> one line, exit 2, before any work
            n_checks = cfg.paths_per_run
            if out is not None:  # the figures' names claimed before the grading, not refused after it
                from labkit.figures.challenge import figure_name

                for k in range(1, cfg.paths_per_run + 1):
                    outputs.claim(out / figure_name(k))
            opts["challenge"] = str(challenge_file.resolve()) if challenge_file is not None else True
        if out is not None and batch is not None:
            raise InputError("--out goes with one submission, not with --batch")
        if batch is not None:
            _batch(batch, gradebook, results_dir, workers, scheduler, seed, force, as_json, opts)
            return
        if gradebook is not None or scheduler is not None or workers is not None:
            raise InputError("--gradebook, --workers and --scheduler go with --batch FOLDER")

        def failed(message):
            return grading.failed_report(impl, message, step, challenge=opts.get("challenge"))

        package = impl_mod.package_name(impl)
        if package is not None:  # a reference a handout lacks: refused before results.json is claimed
            grading.package_folder(package)
        # with --out every file of the run goes there, results.json too
        out_path = None if no_results else Path(results or (out / "results.json" if out is not None else "results.json"))
        # grading twice must not be refused: the default ./results.json is the grader's to replace,
        # when it is the grader's
        claim = None if out_path is None else results_mod.ResultsFile(
            out_path, force=force or (results is None and results_mod.written_by_labkit(out_path)),
            placeholder=failed("labkit grade did not finish"))
        _preload()
        try:
            report = _run(grading, impl, dict(opts, keep_runs=True) if out is not None else opts, seed, n_checks,
                          show_progress=not as_json)
        except BaseException as e:  # still a results.json: 0 points and the reason, or the grader's own error
            # refused input (a handout's missing reference too) writes nothing: a results.json there
            # may be the student's last real grade
            if claim is not None and isinstance(e, (InputError, NoReferenceError)) and not isinstance(e, NoSubmission):
                claim.abort()
            elif claim is not None:
                claim.commit(failed(str(e) if isinstance(e, NoSubmission) else "the grading was interrupted"
                                    if isinstance(e, Interrupted) else f"{type(e).__name__}: {e}"))
            raise
        data = report.to_gradescope()
        if claim is not None:
            claim.commit(data)
        if as_json:
            print_json(data)
            return
        if challenge:
            _print_challenge(report, out_path, out)
        elif verbose or step:
            _print_table(report, out_path)
        else:
            _print_summary(report, out_path)


def _preload():
    """What printing the report needs, imported before graded code runs (the child could change a later import)."""
    import rich.progress  # noqa: F401
    import rich.table  # noqa: F401
    import rich.text  # noqa: F401
    from rich._emoji_codes import EMOJI  # noqa: F401

    from labkit.cli.common import err_console

    console.render_str(":smile:")
    err_console.render_str(":smile:")


def _run(grading, impl, opts, seed, n, show_progress):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    from labkit.cli.common import err_console

    if not (show_progress and err_console.is_terminal):
        return grading.grade(impl, seed=seed, log=sys.stderr, **opts)
    with Progress(TextColumn("grading"), BarColumn(), MofNCompleteColumn(), TextColumn("{task.description}"),
                  console=err_console, transient=True) as bar:
        task = bar.add_task("", total=n)
        return grading.grade(impl, seed=seed, log=sys.stderr, **opts,
                             progress=lambda r: bar.update(task, advance=1, description=r.check.number))


def _batch(folder, gradebook, results_dir, workers, scheduler, seed, force, as_json, opts):
    from labkit.grading import batch as batch_mod

    if gradebook is None:
        raise InputError("--batch needs --gradebook FILE.csv (where the grades go)")
    if scheduler is not None and workers is not None:
        raise InputError("--workers and --scheduler exclude each other (the cluster decides how many run at once)")
    if scheduler is None and workers is None:
        from labkit.study.runner import default_workers

        workers = default_workers()
    from labkit.cli.common import err_console

    def progress(out):
        r = out["results"]
        err_console.print(f"{out['name']}: {r['score']}/{r['max_score']} ({out.get('seconds', '?')} s)")

    rows = batch_mod.run(folder, gradebook, results_dir, workers=workers, scheduler=scheduler, seed=seed or "",
                         force=force,
                         progress=None if as_json else progress, **opts)
    if as_json:
        print_json(rows)
        return
    console.print(f"{len(rows)} submissions graded; gradebook: {gradebook}")


def _line(text, style=None):
    """One screen line on a terminal (a long one ends in an ellipsis); elsewhere (a log) in full."""
    if console.is_terminal and console.file.isatty():  # rich calls a pipe a terminal under FORCE_COLOR
        console.print(Text(text, style=style), no_wrap=True, overflow="ellipsis")
    else:
        console.print(Text(text, style=style), soft_wrap=True)


def _total(report):
    return Text(f"Total: {report.score}/{report.max_score} points "
                f"({sum(r.passed for r in report.results)}/{len(report.results)} checks passed, "
                f"{report.execution_time:.1f} s; {report.inputs_text()})")


def _footer(report, out_path, notes) -> None:
    for n in notes:
        _line(f"note: {n}")
    _line(report.isolation, "dim")
    if out_path is not None:
        console.print(f"results written to {out_path}")


def _print_summary(report, out_path):
    """One line a step, the total and what to do next: a screen, whatever the score."""
    from labkit.grading import summary

    console.print(Text(f"labkit grade — {report.impl}: one line a step (--verbose: every check)", style="bold"))
    for text, (_, score, top, _, _, first) in zip(summary.lines(report.results), summary.rows(report.results)):
        _line(text, None if first is None else "red")
    console.print(_total(report))
    console.print(Text(summary.next_step(report.results) or "Every check passed."))
    more = [f"{len(report.notes) - 2} more (--verbose)"] if len(report.notes) > 2 else []
    _footer(report, out_path, report.notes[:2] + more)


def _print_table(report, out_path):
    t = Table(title=f"labkit grade — {report.impl}", show_lines=False)
    t.add_column("#", justify="right", no_wrap=True)
    t.add_column("step", no_wrap=True)
    t.add_column("check", overflow="fold", ratio=3)
    t.add_column("score", justify="right", no_wrap=True)
    t.add_column("result", overflow="fold", ratio=4)
    for r in report.results:
        style = "green" if r.passed else "red"
        t.add_row(r.check.number, r.check.step, Text(r.check.title), Text(f"{r.score}/{r.max}", style=style),
                  Text(r.output, style=None if r.passed else "red"))
    t.add_section()
    t.add_row("", "", Text("Total", style="bold"), Text(f"{report.score}/{report.max_score}", style="bold"), "")
    console.print(t)
    console.print(_total(report))
    for n in report.notes:
        console.print(Text(f"note: {n}"))
    console.print(Text(report.isolation), style="dim")
    if out_path is not None:
        console.print(f"results written to {out_path}")


def _print_challenge(report, out_path, out=None):
    """The challenge run: one line a path (t_f and the baseline's, or why it is infeasible), the total."""
    console.print(Text(f"labkit grade --challenge — {report.impl}: {report.inputs_text()}", style="bold"))
    w = max([len(r.check.title) for r in report.results] + [10])
    for r in report.results:  # wrapped, not cut: the reason of an infeasible path is the student's to read
        console.print(Text(f"{r.check.title:<{w}}  {r.output}", style=None if r.passed else "red"))
    board = {e["name"]: e["value"] for e in report.leaderboard}
    total = board.get("Total t_f [s]")
    total_text = (f"t_f {total:.4f} s over {len(report.results)} paths" if total is not None else
                  f"infeasible on {sum(not r.passed for r in report.results)} of {len(report.results)} paths")
    console.print(Text(f"Total: {total_text}; score {board.get('Score', 0):.3f} (the baseline, PGV at δ = 0, scores 1 a "
                       f"path; more is faster); {report.score}/{report.max_score} points, {report.execution_time:.1f} s",
                       style="bold"))
    _footer(report, None, [n for n in report.notes if not n.startswith("challenge score")][:2])
    if out is not None:
        from labkit.figures.challenge import write_report

        files = write_report(report, out)
        console.print(f"figures: {len(files)} in {out}")
    if out_path is not None:
        console.print(f"results written to {out_path}")
