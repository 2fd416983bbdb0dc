"""``labkit bench``: wall time of the hot paths, every goal with its verdict."""
from __future__ import annotations

import itertools
from typing import Optional

from rich.markup import escape
from rich.table import Table

from labkit import impl
from labkit.cli import vocabulary as V
from labkit.cli.common import _cell, console, print_json, print_result_table
from labkit.cli.sweep import progress_bar


def bench(
    as_json: bool = V.opt("--json", False),
    quick: bool = V.opt("--quick", False),
    only: Optional[str] = V.opt("--only", None),
):
    """Wall time of the hot paths (TOPP, joint-path integration, controllers per step)."""
    from labkit import bench as B
    from labkit.cli.common import err_console

    impl.require_reference("labkit bench", "it is an instructor command (it times the reference's hot paths "
                           "against labkit's goals)")
    rows = []
    benches = B.all_benches()
    picked = list(benches) if only is None else B.select(benches, only)
    if only is not None:
        err_console.print(f"bench: {len(picked)} of {len(benches)} items: {'; '.join(picked)}", highlight=False,
                          soft_wrap=True)
    with progress_bar("bench", len(picked), not as_json) as bar:
        for i, name in enumerate(picked):
            bar(i, len(picked))
            rows.extend(benches[name](quick))
            bar(i + 1, len(picked))
    if as_json:
        print_json(rows)
        return
    # one table per run of rows sharing their keys: items report different quantities
    for _, grp in itertools.groupby(rows, key=lambda r: tuple(r)):
        grp = list(grp)
        if "verdict" in grp[0]:
            _print_ratio_rows(grp)
        else:
            print_result_table({"rows": grp, "columns": list(grp[0])})
    console.print("wall time on this machine (best or median of repeats, as each item says); goals are labkit's, "
                  "see docs/development.md")


def _print_ratio_rows(rows: list[dict]) -> None:
    """ratio_row's rows, a line each with ratio, goal and verdict (the notes below: they widen a table too much)."""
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


def register(app):
    app.command()(bench)
