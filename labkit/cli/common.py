"""What the commands share: the consoles (never hard-wrapped), a spinner, the vector syntax of options,
JSON output and the result table that fits the terminal without cutting a number."""
from __future__ import annotations

import ast
import contextlib
import inspect
import itertools
import json
import math
import operator
import os
import sys
from typing import Optional

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from labkit.errors import InputError
from labkit.outputs import jsonable
from labkit.schema import numeric


def _width(stream):  # piped output (CI logs) would be cut at 80 columns, breaking numbers; COLUMNS wins
    return None if stream.isatty() or os.environ.get("COLUMNS", "").isdigit() else 160


console = Console(width=_width(sys.stdout))
err_console = Console(stderr=True, width=_width(sys.stderr), soft_wrap=True)


def _broken_pipe():  # rich exits 1 without a word; the runner makes it 141, as if killed by SIGPIPE
    raise BrokenPipeError(32, "Broken pipe")


console.on_broken_pipe = err_console.on_broken_pipe = _broken_pipe


# -- shared helpers for command modules ---------------------------------------------------------
def busy(what: str):
    """A spinner on stderr saying what runs (``with busy("planning"):``), on a terminal only."""
    if not err_console.is_terminal:
        return contextlib.nullcontext()
    return err_console.status(f"{what} …", spinner="dots")


def _number(text: str) -> float:
    """A number or a small arithmetic expression of numbers and ``pi`` (``-2*pi/3``), each number as
    :mod:`labkit.literals` reads one; nothing else is evaluated."""
    from labkit import literals

    if not text.isascii():
        raise ValueError(text)
    ops = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}

    def ev(n):
        if isinstance(n, ast.Constant) and type(n.value) in (int, float):  # not True
            return literals.number(ast.get_source_segment(text, n) or "")
        if isinstance(n, ast.Name) and n.id in ("pi", "nan", "inf"):
            return math.pi if n.id == "pi" else float(n.id)
        if isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.USub, ast.UAdd)):
            return -ev(n.operand) if isinstance(n.op, ast.USub) else ev(n.operand)
        if isinstance(n, ast.BinOp) and type(n.op) in ops:
            v = ops[type(n.op)](ev(n.left), ev(n.right))
            if not isinstance(v, float):  # (-8)**0.5 is complex
                raise ValueError(text)
            return v
        raise ValueError(text)

    return ev(ast.parse(text, mode="eval").body)


def method_list(records, default: str, *more: str) -> str:
    """'pgv (2.12)-(2.14) | wpv (2.15)-(2.17) | ...; default acc': a command's Method panel."""
    return " | ".join([f"{m.name} {m.equations}" for m in records] + list(more)) + f"; default {default}"


def comma_list(text: str, option: str, allowed) -> list:
    """``--figures phase,strobe`` as its names, each one of ``allowed``, or an InputError listing them."""
    which = [w.strip() for w in text.split(",") if w.strip()]
    bad = [w for w in which if w not in allowed]
    if bad:
        raise InputError(f"{option}: unknown {', '.join(bad)}; allowed: {', '.join(allowed)}")
    return which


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


def print_json(obj) -> None:
    sys.stdout.write(json.dumps(jsonable(obj), indent=2) + "\n")


def print_rows(rows: list, as_json: bool, line) -> None:
    """A listing (``--task list``, ``reproduce list``): the rows as JSON, or ``line(row)`` a row."""
    if as_json:
        print_json(rows)
    else:
        for r in rows:
            console.print(line(r), highlight=False)


def warn(lines, to=None) -> None:
    """``warning: LINE`` a line, on stderr (or ``to``): what a run ignores or notes, not an error."""
    for n in lines:
        (to or err_console).print(f"[yellow]warning:[/yellow] {escape(str(n))}")


def print_files(paths, word: str = "file") -> None:
    """One line a file a command wrote (``file: figs/a.png``), a path never broken."""
    for f in paths:
        console.print(f"{word}: {escape(str(f))}", soft_wrap=True)


def print_pairs(rows, to=None) -> None:
    """(name, text) rows as two columns without a header or borders, the names bold: a run's summary."""
    t = Table(show_header=False, box=None)
    t.add_column(style="bold")
    t.add_column()
    for row in rows:
        t.add_row(*row)
    (to or console).print(t)


def options(params, extra: dict) -> list:
    """``params`` and the options of ``extra`` (name -> (typer.Option, annotation)) not among them, keyword-only."""
    have = {p.name for p in params}
    return list(params) + [inspect.Parameter(n, inspect.Parameter.KEYWORD_ONLY, default=d, annotation=a)
                           for n, (d, a) in extra.items() if n not in have]


def set_signature(fn, params: list):
    """``fn`` taking the options ``params`` as keyword arguments (typer reads the signature)."""
    fn.__signature__ = inspect.Signature(params)
    fn.__annotations__ = {p.name: p.annotation for p in params}
    return fn


def given(ctx, name: str) -> bool:
    """The user typed option ``name`` (typer bundles its own click: the source is compared by name)."""
    return getattr(ctx.get_parameter_source(name), "name", "") == "COMMANDLINE"


def print_result_table(res: dict, title: str = "") -> None:
    """Rows of dicts as a table that fits the terminal without cutting a number: else the numbers stay in
    the table (with the row's names) and the text columns go under it, a line a row; few rows turn into
    columns; when even that does not fit, each row is a block of ``name: value`` lines."""
    rows = res.get("rows", [])
    cols = res.get("columns") or (list(rows[0].keys()) if rows else [])
    if rows and cols:
        text = {c: [_cell(r.get(c)) for r in rows] for c in cols}
        text["#"] = [str(i + 1) for i in range(len(rows))]
        numeric = [c for c in cols if _numbers(rows, c) and any(_is_number(r.get(c)) for r in rows)]

        def fits(cs):
            return sum(max(map(len, [c, *text[c]])) + 3 for c in cs) + 1 <= console.width

        if fits(cols):
            _table(rows, cols, text, title)
        else:
            key = cols[0]  # with the short text columns before the numbers, it names the row (task, method)
            keys = [key] + [c for c in itertools.takewhile(lambda c: c not in numeric, cols[1:])
                            if max(map(len, text[c])) <= 14]
            table_cols = list(keys)
            for c in numeric:  # the numbers, as many as fit; the others go to the lines below
                if c not in table_cols and fits(["#"] + table_cols + [c]):
                    table_cols.append(c)
            rest = [c for c in cols if c not in table_cols]
            num_w = [max(len(text[c][i]) for c in [key, *numeric]) for i in range(len(rows))]
            turned = max(len(c) for c in cols) + sum(w + 3 for w in num_w) + 4 <= console.width  # a column a row fits
            # at least one number beside the names, fewer left over than shown, and not few rows that turn
            if len(table_cols) > len(keys) and len(rest) < len(numeric) and not (len(rows) <= 6 and turned):
                _table(rows, ["#"] + table_cols, text, title)
                for i, r in enumerate(rows):
                    extra = "; ".join(f"{c}: {text[c][i]}" for c in rest if r.get(c) not in (None, ""))
                    if extra:
                        console.print(f"{i + 1}. {escape(extra)}", highlight=False)
            elif len(rows) <= 8 and turned:
                # few rows, many numbers: one column per row, a row per quantity (text cells fold,
                # numbers never), rather than the numbers that do not fit as lines below the table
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
    print_files(res.get("figures", []), "figure")


def _is_number(v) -> bool:
    """A number, or a cell already formatted as one ('1.445e+04'): either must not be cut."""
    if isinstance(v, str):
        return numeric(v)
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numbers(rows, c) -> bool:
    """Whether column ``c`` holds numbers only (or no value)."""
    return all(_is_number(r.get(c)) or r.get(c) in (None, "—", "-") for r in rows)


def _table(rows, cols, text, title):
    t = Table(title=title or None, show_lines=False)
    for c in cols:
        num = c == "#" or _numbers(rows, c)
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
