"""``labkit study-preview``: fixed-window MBP and MBPD against A-MBPD (ex10) on random lines (labkit.study.preview).

Example (shell):
    labkit study-preview                       # 200 3R lines, 50 on the UR10, 50 on the LWR
    labkit study-preview --quick --json        # a few lines per robot
    labkit study-preview --robot lwr4 --lines 20 --seed 4
    labkit study-preview --impl exercises --robot planar3r-hs --lines 4   # on your own ex05-ex10
    labkit study-preview --rollout             # also the rollout over the settings (A.7; about +35 % time)
"""
from __future__ import annotations

from pathlib import Path
from typing import List, Optional

from rich.table import Table

from labkit import impl as impl_mod
from labkit import outputs
from labkit.cli import vocabulary as V
from labkit.cli.common import console, print_json
from labkit.cli.sweep import progress_bar
from labkit.errors import InputError

#: the figure ``--out`` writes
FIGURE = "adaptive_window.png"


def _print_table(res: dict) -> None:
    def f(x, spec):
        return "—" if x != x else format(x, spec)  # NaN: no stable run

    for robot, n in res["lines"].items():
        rows = [r for r in res["table"] if r["robot"] == robot]
        if not rows:
            continue
        t = Table(title=f"{robot}: {n} random lines (seed {res['seed']})")
        for c in ("setting", "late growth or unstable", "unstable", "median peak ‖τ‖ [Nm]", "median final ‖q̇‖ [rad/s]",
                  "median max task error [m]", "peak / best fixed of the line: median, max, lines > "
                  f"{res['much_worse']:g}×", "peak / best fixed setting's: median, max, lines > "
                  f"{res['much_worse']:g}×", "unstable where a fixed one is stable"):
            t.add_column(c)
        for r in rows:
            mark = " (best fixed)" if r["best_fixed"] else ""
            t.add_row(r["setting"] + mark, f"{100 * r['late_share']:.1f} %", f"{100 * r['unstable_share']:.1f} %",
                      f(r["median_peak_tau"], ".1f"), f(r["median_final_qd"], ".3f"), f(r["median_max_error"], ".1e"),
                      f"{f(r['peak_over_best_median'], '.2f')}, {f(r['peak_over_best_max'], '.3g')}, "
                      f"{r['much_worse_lines']}",
                      f"{f(r['peak_over_setting_median'], '.2f')}, {f(r['peak_over_setting_max'], '.3g')}, "
                      f"{r['much_worse_lines_setting']}", str(r["unstable_where_fixed_stable"]))
        console.print(t)
    console.print(f"late growth: peak ‖τ‖ of the second half over the first > {res['late_threshold']:g}; "
                  f"{res['seconds']:.0f} s")


def register(app):
    task_panel = f"{V.TASK}: random lines on the Ch. 3 robots planar3r-hs, ur10, lwr4 (--robot repeats; " \
                 "default: all three)"
    study_panel = f"{V.STUDY}: MBP and MBPD at fixed windows and dampings against A-MBPD on every line"

    @app.command("study-preview")
    def study_preview(
            robot: Optional[List[str]] = V.opt("--robot", None, panel=task_panel),
            lines: Optional[int] = V.opt("--lines", None, min=1, max=2000, panel=task_panel,
                                         help="random lines per robot (default 200 on the 3R arm, 50 on the "
                                              "UR10 and the LWR; --quick: 4, 2, 2)"),
            seed: int = V.opt("--seed", 0, min=0, panel=task_panel),  # of the lines and starts
            quick: bool = V.opt("--quick", False, panel=study_panel),
            impl: Optional[str] = V.opt("--impl", None, panel=study_panel),
            rollout: bool = V.opt("--rollout", False, panel=study_panel,
                                  help="also the rollout over these settings and A-MBPD (A.7, labkit.ch3.rollout: "
                                       "every setting simulated on the model to the end every 0.5 s, the best "
                                       "followed); the reference only; about a third more time"),
            as_json: bool = V.opt("--json", False),
            out: Optional[Path] = V.opt("--out", None, panel=f"{V.OUTPUT}: --out holds {FIGURE} (MBP at three "
                                        "windows, MBPD and A-MBPD on the 3R long line, the chosen window over time, "
                                        "like Fig. 3.4)"),
            force: bool = V.opt("--force", False)):
        """MBP and MBPD at fixed T and D against A-MBPD (the adaptive window, ex10) on random lines."""
        from labkit.study import preview as P

        robots = [r.strip().lower() for r in (robot or P.ROBOTS)]
        bad = [r for r in robots if r not in P.ROBOTS]
        if bad:
            raise InputError(name="robot", value=bad[0], expected="one of " + ", ".join(P.ROBOTS))
        robots = list(dict.fromkeys(robots))
        impl = impl_mod.chosen(impl)
        if rollout and impl_mod.package_name(str(impl)) != "solutions":
            raise InputError(name="rollout", value=True, expected="--impl solutions with --rollout (the rollout "
                                                                  "simulates the reference's compiled steps)")
        base = P.QUICK_LINES if quick else P.LINES
        counts = {r: (lines if lines is not None else base[r]) for r in robots}
        folder = outputs.folder(out)
        if folder is not None:
            outputs.claim(folder / FIGURE)  # refused before minutes of simulation
        total = sum(counts.values())
        with progress_bar("study-preview: lines", total, not as_json) as bar:
            done = {r: 0 for r in robots}

            def progress(r, i, n):
                done[r] = i
                bar(sum(done.values()), total)

            res = P.study(robots, counts, seed, progress, impl=impl, rollout=rollout)
        if folder is not None:
            from labkit.figures.adaptive import save_adaptive_window, standard_runs

            fixed, adaptive, *ro = standard_runs(impl=impl, rollout=rollout)
            res["figure"] = str(save_adaptive_window(
                fixed, adaptive, folder / FIGURE, rollout=ro[0] if ro else None,
                title="3R long line: MBP at fixed windows, MBPD, A-MBPD" + (", rollout" if ro else "")))
        if as_json:
            print_json(res)
            return
        _print_table(res)
        if "figure" in res:
            console.print(f"wrote {res['figure']}")
