"""``labkit robots``: the robots, their limits and where their numbers come from."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

from rich.table import Table

from labkit.cli import vocabulary as V
from labkit.cli.common import console, print_json
from labkit.model import robot as R


def register(app):
    @app.command()
    def robots(as_json: bool = V.opt("--json", False),
               robot_file: Optional[Path] = V.opt("--robot-file", None)):
        """List the robots: active joints n, task dimension m, limits, frozen joints, sources."""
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
                          f"M(q) and g(q))", soft_wrap=True, markup=False)  # a path is never broken
            return
        console.print("Inertial data: the thesis used identified models that are not public "
                      "(Gaz et al. 2014 for the LWR, Gaz et al. 2018 for the UR10); labkit uses the best "
                      "public sets (see docs/robots.md, 'Where the robot numbers come from').")
