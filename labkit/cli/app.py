"""The ``labkit`` command line: thin; parses, calls, prints.

Every command runs through :mod:`labkit.cli.runner` (the app is its :class:`LabkitTyper`): an
error labkit raises on purpose is one line and exit code 2, an interrupt exit code 130 with the
files of the run removed, never a traceback. Commands write files only through
:mod:`labkit.outputs`. Commands live in small modules that each ``register(app)``: this file
holds the app, the shared helpers and the robot/reproduce/bench/demo commands.
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path
from typing import Optional

os.environ["MPLBACKEND"] = "Agg"  # labkit never opens a window (and MPLBACKEND=weird fails at import)

import numpy as np  # noqa: E402
import typer  # noqa: E402
import typer.core  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from rich.markup import escape  # noqa: E402

from labkit import outputs  # noqa: E402
from labkit.cli.runner import LabkitTyper  # noqa: E402
from labkit.errors import InputError  # noqa: E402

#: the order ``labkit --help`` lists the commands in: look, plan, run, reproduce, learn, measure
COMMAND_ORDER = ("robots", "show", "plan", "execute", "track", "sweep", "tune", "compare", "reproduce", "demo",
                 "grade", "bench")


class _Ordered(typer.core.TyperGroup):
    def list_commands(self, ctx):
        names = list(self.commands)
        rank = {n: i for i, n in enumerate(COMMAND_ORDER)}
        return sorted(names, key=lambda n: (rank.get(n, len(rank)), names.index(n)))


# plain click help (rich_markup_mode=None): wraps to the terminal, readable at 80 columns, where
# rich's boxed layout gives the help text a third of the width
app = LabkitTyper(cls=_Ordered, add_completion=True, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None,
                  help="labkit: optimal redundancy control of robot manipulators (Al Khudir's thesis), "
                       "headless in PyBullet with Pinocchio dynamics.")


def _version(value: bool) -> None:
    if value:
        from labkit import __version__

        typer.echo(f"labkit {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print labkit's version and exit")) -> None:
    """labkit: optimal redundancy control of robot manipulators (Al Khudir's thesis), headless in
    PyBullet with Pinocchio dynamics."""


# Piped output (make demo, CI logs) would otherwise be cut at 80 columns, breaking numbers.
# COLUMNS set by the user wins in both cases.
def _width(stream):
    return None if stream.isatty() or os.environ.get("COLUMNS", "").isdigit() else 160


console = Console(width=_width(sys.stdout))
# messages are never hard-wrapped: a long path or error stays one line in a log
err_console = Console(stderr=True, width=_width(sys.stderr), soft_wrap=True)


def _broken_pipe():  # rich exits 1 without a word; the runner makes it 141, as if killed by SIGPIPE
    raise BrokenPipeError(32, "Broken pipe")


console.on_broken_pipe = err_console.on_broken_pipe = _broken_pipe


# -- shared helpers for command modules ---------------------------------------------------------
def busy(what: str):
    """A spinner on stderr saying what runs (``with busy("planning"):``), on a terminal only:
    piped output (logs, JSON) gets nothing."""
    import contextlib

    if not err_console.is_terminal:
        return contextlib.nullcontext()
    return err_console.status(f"{what} …", spinner="dots")



def _number(text: str) -> float:
    """A number or a small arithmetic expression of numbers and ``pi`` (``pi/4``, ``-2*pi/3``);
    nothing else is evaluated, and every number in it is written as labkit.literals reads one
    (``0x10``, ``1_0``, ``５`` are refused here as in every other option)."""
    import ast

    from labkit import literals

    if not text.isascii():
        raise ValueError(text)
    import operator

    ops = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}

    def ev(n):
        if isinstance(n, ast.Constant) and isinstance(n.value, (int, float)) and not isinstance(n.value, bool):
            return literals.number(ast.get_source_segment(text, n) or "")
        if isinstance(n, ast.Name) and n.id == "pi":
            return math.pi
        if isinstance(n, ast.Name) and n.id in ("nan", "inf"):
            return float(n.id)
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
            v = ev(n.operand)
            return -v if isinstance(n.op, ast.USub) else v
        if isinstance(n, ast.BinOp) and type(n.op) in ops:
            v = ops[type(n.op)](ev(n.left), ev(n.right))
            if not isinstance(v, float):  # (-8)**0.5 is complex
                raise ValueError(text)
            return v
        raise ValueError(text)

    return ev(ast.parse(text, mode="eval").body)


def parse_vector(text: Optional[str], what: str, length: Optional[int] = None) -> Optional[np.ndarray]:
    """'0.1,0.2,pi/4' -> array; a clear InputError on anything else.

    Example:
        >>> parse_vector("0, pi/2, -1e-3", "--q").round(4).tolist()
        [0.0, 1.5708, -0.001]
    """
    if text is None:
        return None
    parts = [p.strip() for p in text.replace(";", ",").split(",") if p.strip()]
    vals = []
    for p in parts:
        try:
            vals.append(_number(p))
        except (ValueError, SyntaxError, TypeError, ZeroDivisionError, OverflowError):
            raise InputError(f"{what}: {p!r} is not a number (give comma-separated values, e.g. 0.1,0.2,pi/4)") from None
    a = np.array(vals, float)
    if length is not None and a.size != length:
        raise InputError(f"{what} must have {length} comma-separated values, got {a.size}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} has NaN or infinite entries: {text}")
    return a


def jsonable(obj):
    """numpy arrays/scalars -> plain JSON types; non-finite floats -> None."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def print_json(obj) -> None:
    sys.stdout.write(json.dumps(jsonable(obj), indent=2) + "\n")


def out_dir(path: Optional[Path]) -> Optional[Path]:
    """``--out DIR`` made and proved writable before the work (:func:`labkit.outputs.folder`;
    nothing in it is touched, and a folder this run made is removed again if the run fails)."""
    return outputs.folder(path, "--out")


# -- robots --------------------------------------------------------------------------------------
@app.command()
def robots(as_json: bool = typer.Option(False, "--json", help="print a JSON list instead of a table"),
           robot_file: Optional[Path] = typer.Option(None, "--robot-file", help="show your own robot (TOML; "
                                                     "docs/robots.md, 'Your own robot'), checked as it loads")):
    """List the robots: active joints n, task dimension m, limits, frozen joints, sources."""
    from labkit.model import robot as R

    if robot_file is not None:
        from labkit.model.robotfile import load_robot_file

        rows = [load_robot_file(robot_file).limits()]
    else:
        rows = [R.load(n).limits() for n in R.names()]
    if as_json:
        print_json(rows)
        return
    t = Table(title="labkit robots", show_lines=True)
    for c in ("name", "n", "m", "τ_max [Nm]", "q̇_max [rad/s]", "q range [rad]", "frozen"):
        t.add_column(c, overflow="fold")

    def fmt(v):
        return ", ".join("—" if x is None else f"{x:g}" for x in v)

    for r in rows:
        rng = "none" if all(v is None for v in r["q_max"]) else ", ".join(
            f"±{hi:g}" if lo is not None and abs(lo + hi) < 1e-12 else f"[{lo:g}, {hi:g}]"
            for lo, hi in zip(r["q_min"], r["q_max"]))
        frozen = ", ".join(f"{k} = {v:g}" for k, v in r["frozen"].items()) or "—"
        t.add_row(r["name"], str(r["n"]), str(r["m"]), fmt(r["tau_max"]), fmt(r["qd_max"]), rng, frozen)
    console.print(t)
    for r in rows:
        console.print(f"[bold]{r['name']}[/bold]: {r['thesis']}. Numbers: {r['sources']}."
                      + (f" Limits: {r['limits_note']}." if r["limits_note"] else ""))
    if robot_file is not None:
        console.print(f"{robot_file}: loaded and checked (inertias valid; Pinocchio and PyBullet agree on "
                      f"M(q) and g(q))")
        return
    console.print("Inertial data: the thesis used identified models that are not public "
                  "(Gaz et al. 2014 for the LWR, Gaz et al. 2018 for the UR10); labkit uses the best "
                  "public sets (see docs/robots.md, 'Where the robot numbers come from').")


# -- reproduce -----------------------------------------------------------------------------------
@app.command()
def reproduce(
    name: str = typer.Argument(..., help="scenario, e.g. table-2.1, fig-3.3; 'all' for every scenario and "
                                         "report.html; 'list' to list them"),
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    out: Optional[Path] = typer.Option(None, "--out", help="write figures to this folder (all: JSON, figures "
                                       "and report.html, default reproduce-output)"),
    quick: bool = typer.Option(False, "--quick", help="coarse variant (what the tests run)"),
    force: bool = typer.Option(False, "--force", help="overwrite existing figures in --out"),
    only: Optional[str] = typer.Option(None, "--only", help="with all: the scenarios whose name contains this"),
    tuned: bool = typer.Option(False, "--tuned", help="the thesis' parameters beside every method tuned alike "
                                                      "(labkit tune; tables 2.1, 2.3, 2.5, 2.7)"),
    budget: Optional[int] = typer.Option(None, "--budget", help="plans per method and task with --tuned "
                                                                "(default 200; --quick 6)"),
):
    """Re-run one of the thesis' tables or figures (or all of them) and print our numbers beside the thesis'."""
    from labkit import scenarios

    if name.lower() == "all":
        from labkit.cli.reproduce import reproduce_all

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
        sc = scenarios.all_scenarios()
        if as_json:
            print_json([{"name": s.name, "title": s.title, "tuned": s.tuned is not None} for s in sc.values()])
        else:
            for s in sc.values():
                console.print(f"[bold]{s.name}[/bold]  {s.title}" + ("  (also --tuned)" if s.tuned else ""))
        return
    sc = scenarios.get(name)
    if budget is not None and not tuned:
        raise InputError("--budget is the tuning budget of --tuned: add --tuned, or drop --budget")
    if tuned and sc.tuned is None:
        have = [s.name for s in scenarios.all_scenarios().values() if s.tuned is not None]
        raise InputError(f"{sc.name} has no --tuned variant; the scenarios with one: {', '.join(have)}")
    with outputs.allow_overwrite(force):
        if tuned:
            res = sc.tuned(full=not quick, out=out_dir(out), budget=budget)
        else:
            res = sc.fn(full=not quick, out=out_dir(out))
    from labkit.cli.errors import render_messages  # notes that name parameters: say them as options

    res = render_messages(res)
    if out is not None and not res.get("figures"):
        res.setdefault("notes", []).append(f"{sc.name} writes no figures: --out {out} was left empty")
    if as_json:
        print_json(res)
        return
    print_result_table(res, title=f"{res.get('scenario', sc.name)}: {sc.title}")


def print_result_table(res: dict, title: str = "") -> None:
    """Rows of dicts as a table that fits the terminal without cutting a number: when all columns
    do not fit, the numbers stay in the table (with the row's first column) and the text columns
    (parameters, notes) are printed under it, one line per row; when even the numbers do not fit,
    each row is printed as its own block of ``name: value`` lines."""
    rows = res.get("rows", [])
    cols = res.get("columns") or (list(rows[0].keys()) if rows else [])
    width = console.width
    if rows and cols:
        text = {c: [_cell(r.get(c)) for r in rows] for c in cols}
        text["#"] = [str(i + 1) for i in range(len(rows))]
        numeric = [c for c in cols if any(_is_number(r.get(c)) for r in rows)
                   and all(_is_number(r.get(c)) or r.get(c) in (None, "—", "-") for r in rows)]

        def fits(cs):
            return sum(max([len(c)] + [len(v) for v in text[c]]) + 3 for c in cs) + 1 <= width

        if fits(cols):
            _table(rows, cols, text, title)
        else:
            key = cols[0]
            keys = [key]  # the short text columns before the numbers name the row (task, method)
            for c in cols[1:]:
                if c in numeric:
                    break
                if max(len(v) for v in text[c]) <= 14:
                    keys.append(c)
            table_cols = list(keys)
            for c in numeric:  # the numbers, as many as fit; the others go to the lines below
                if c not in table_cols and fits(["#"] + table_cols + [c]):
                    table_cols.append(c)
            if len(table_cols) == len(keys):
                table_cols.append("")  # not even one number fits beside the names
            rest = [c for c in cols if c not in table_cols]
            num_w = [max(len(text[key][i]), *(len(text[c][i]) for c in numeric)) for i in range(len(rows))]
            side = max(len(c) for c in cols)
            if "" not in table_cols and len(rest) < len(numeric):
                _table(rows, ["#"] + table_cols, text, title)
                for i, r in enumerate(rows):
                    extra = "; ".join(f"{c}: {text[c][i]}" for c in rest if r.get(c) not in (None, ""))
                    if extra:
                        console.print(f"{i + 1}. {escape(extra)}", highlight=False)
            elif len(rows) <= 8 and side + sum(w + 3 for w in num_w) + 4 <= width:
                # few rows, many numbers: one column per row (text cells fold, numbers never)
                t = Table(title=title or None, show_lines=False)
                t.add_column("", style="bold", overflow="fold")
                for i in range(len(rows)):
                    t.add_column(escape(text[key][i]), overflow="fold", justify="right", min_width=num_w[i])
                for c in cols[1:]:
                    t.add_row(escape(c), *[escape(text[c][i]) for i in range(len(rows))])
                console.print(t)
            else:
                if title:
                    console.print(f"[bold]{escape(title)}[/bold]")
                for i, r in enumerate(rows):
                    console.print(f"[bold]{i + 1}. {escape(text[key][i])}[/bold]", highlight=False)
                    for c in cols[1:]:
                        if r.get(c) not in (None, ""):
                            console.print(f"   {escape(c)}: {escape(text[c][i])}", highlight=False)
    elif title:
        console.print(f"[bold]{escape(title)}[/bold] (no rows)")
    for n in res.get("notes", []):
        console.print(f"• {escape(str(n))}")
    for f in res.get("figures", []):
        console.print(f"figure: {escape(str(f))}", soft_wrap=True)


def _is_number(v) -> bool:
    """A number, or a cell already formatted as one ('1.445e+04'): either must not be cut."""
    if isinstance(v, str):
        try:
            float(v)
        except ValueError:
            return False
        return True
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _table(rows, cols, text, title):
    t = Table(title=title or None, show_lines=False)
    for c in cols:
        num = c == "#" or all(_is_number(r.get(c)) or r.get(c) in (None, "—", "-") for r in rows)
        # numbers are never broken across lines (a '4.3e-' / '04' cell reads as another number)
        t.add_column(escape(c), no_wrap=num, overflow="fold", justify="right" if num else "left")
    for i in range(len(rows)):
        t.add_row(*[escape(text[c][i]) for c in cols])
    console.print(t)


def _cell(v) -> str:
    if v is None:
        return "—"
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}={_cell(x)}" for k, x in v.items())
    return str(v)


# -- bench ---------------------------------------------------------------------------------------
@app.command()
def bench(
    as_json: bool = typer.Option(False, "--json", help="print JSON"),
    quick: bool = typer.Option(False, "--quick", help="fewer repeats"),
    only: Optional[str] = typer.Option(None, "--only", help="run the items in whose name each word of this begins a word (acc, topp planar3r); one that matches none or all is refused with the list"),
):
    """Wall time of the hot paths (TOPP, joint-path integration, controllers per step)."""
    from labkit import bench as B

    rows = []
    benches = B.all_benches()
    picked = list(benches) if only is None else B.select(benches, only)
    if only is not None:
        err_console.print(f"bench: {len(picked)} of {len(benches)} items: {'; '.join(picked)}", highlight=False,
                          soft_wrap=True)
    for name in picked:
        rows.extend(benches[name](quick))
    if as_json:
        print_json(rows)
        return
    # one table per run of rows sharing their keys: items report different quantities
    import itertools

    for _, grp in itertools.groupby(rows, key=lambda r: tuple(r)):
        grp = list(grp)
        if "verdict" in grp[0]:
            _print_ratio_rows(grp)
        else:
            print_result_table({"rows": grp, "columns": list(grp[0])})
    console.print("wall time on this machine (best or median of repeats, as each item says); goals are labkit's, see docs/development.md")


def _print_ratio_rows(rows: list[dict]) -> None:
    """Rows of labkit.bench.ratio_row: one line each with its ratio, goal and verdict (the notes,
    which make a table too wide to read, below it)."""
    t = Table(show_lines=False)
    t.add_column("item", overflow="fold", ratio=1)
    for c in ("time [s]", "baseline [s]", "ratio", "goal", "verdict"):
        t.add_column(escape(c), no_wrap=True, justify="left" if c in ("goal", "verdict") else "right")
    for r in rows:
        verdict = r.get("verdict", "")
        style = {"met": "green", "not met": "red"}.get(verdict, "yellow")
        ratio = r.get("ratio")
        # a count of baseline calls (tens of thousands of computeAllTerms) reads best in full
        shown = f"{ratio:,.0f}" if isinstance(ratio, float) and ratio >= 1000 else _cell(ratio)
        t.add_row(escape(str(r.get("name", ""))), _cell(r.get("seconds")), _cell(r.get("baseline_s")),
                  shown, escape(str(r.get("goal", ""))), f"[{style}]{escape(verdict)}[/{style}]")
    console.print(t)
    for r in rows:
        if r.get("note"):
            console.print(f"• {escape(str(r.get('name', '')))}: {escape(str(r['note']))}")


# -- registration of the command modules ---------------------------------------------------------
from labkit.cli import demo as cli_demo  # noqa: E402
from labkit.cli import execute as cli_execute
from labkit.cli import grade as cli_grade
from labkit.cli import plan as cli_plan
from labkit.cli import release as cli_release
from labkit.cli import show as cli_show
from labkit.cli import track as cli_track
from labkit.cli import compare as cli_compare
from labkit.cli import sweep as cli_sweep
from labkit.cli import tune as cli_tune

# execute, sweep and tune reuse plan's options: registered after it
for _m in (cli_show, cli_plan, cli_execute, cli_track, cli_grade, cli_sweep, cli_tune, cli_compare, cli_demo, cli_release):
    _m.register(app)


def main(argv=None) -> int:
    """Console entry point (:func:`labkit.cli.runner.main`): exits with the command's code."""
    from labkit.cli import runner

    return runner.main(argv)


if __name__ == "__main__":
    main()
