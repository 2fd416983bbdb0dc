"""``labkit demo`` (``make demo``): the headline experiments at full resolution in one folder with a
``report.html``: Table 2.1 with its phase planes; the 3R long path, MTN against MBPD and the others
(Fig. 3.3); Table 2.8's 95 % row on the reconstructed LWR line planned, executed and animated; the grader
on ``exercises`` and ``solutions``. In a handout (no reference) PGV and MTN on the student's code stand in
for Table 2.1 and Fig. 3.3. Each step is one command in-process with ``--json``; a failing step is reported, the others
go on; one calling an unwritten function is skipped (no failure), saying which step to write."""
from __future__ import annotations

import contextlib
import io
import json
import shlex
import time
from pathlib import Path

import typer

from labkit import impl, outputs
from labkit.cli import vocabulary as V
from labkit.cli.common import console, print_json
from labkit.cli.errors import user_message
from labkit.errors import LabkitError
from labkit.impl import NotImplementedYet
from labkit.report import compare
from labkit.report.compare import summary_line
from labkit.report.run import write_json

#: the quick variant's grids (tests, CI) of the steps that plan
_COARSE = ["--ds", "0.005", "--topp-grid", "200"]
#: (name, the report's section, title, arguments of the labkit command ({out}: the step's folder), what
#: --quick adds (tests, CI: coarse grids, the grader on one step), who runs it: "reference" the steps that
#: run the reference solutions whatever --impl says, "handout" those that stand in for them in a handout
#: (the first method of each chapter on the student's own code, so the demo shows each step as it is
#: written), "" every install)
STEPS = (
    ("plan-pgv", "Chapter 2", "Ch. 2: PGV + TOPP on the 3R line (Table 2.1's second row, δ = 0.005) on your ex01, ex02",
     ["plan", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--out", "{out}", "--json"], _COARSE,
     "handout"),
    ("track-mtn", "Chapter 3", "Ch. 3: MTN on the 3R long path (Fig. 3.3's first run) on your ex05, ex06",
     ["track", "--robot", "planar3r-hs", "--task", "long", "--method", "mtn", "--out", "{out}", "--json"],
     ["--tf", "0.5"], "handout"),
    ("table-2.1", "Chapter 2", "Ch. 2: Table 2.1, PGV / WPV / ACC + TOPP on the 3R line, with phase planes",
     ["reproduce", "table-2.1", "--out", "{out}", "--json"], ["--quick"], "reference"),
    ("fig-3.3", "Chapter 3", "Ch. 3: the 3R long path, MTN's late torque peak against MBPD, MTND and MBP (Fig. 3.3)",
     ["reproduce", "fig-3.3", "--out", "{out}", "--json"], ["--quick"], "reference"),
    # Table 2.8's t_f as `labkit reproduce table-2.8` counts them: on the reconstructed line and rotor inertia
    # (lwr4-rotor, line-fit: labkit's own lwr4 line leaves joint 5's range); on zoh, because no URDF, and so
    # no PyBullet plant, carries a rotor inertia, and zoh is the model plant closest to PyBullet (PLANT_NOTE)
    ("execute-lwr4", "Chapter 2", "Ch. 2: Table 2.8's 95 % row, ACC on the reconstructed LWR line (lwr4-rotor "
     "line-fit), planned, executed on the zoh plant (pd position loop, payload and friction the controller does "
     "not know) and animated",
     ["execute", "--robot", "lwr4-rotor", "--task", "line-fit", "--method", "acc", "--tau-scale", "0.95",
      "--qd-scale", "0.95", "--controller", "pd", "--mismatch", "default", "--plant", "zoh", "--out", "{out}",
      "--gif", "--json"], _COARSE, ""),
    ("grade-exercises", "Grading", "The grader on the untouched exercises (what a student starts from)",
     ["grade", "--impl", "exercises", "--no-results", "--json"], ["--step", "ex01"], ""),
    ("grade-solutions", "Grading", "The grader on the reference solutions (full marks)",
     ["grade", "--impl", "solutions", "--no-results", "--json"], ["--step", "ex01"], "reference"),
)


def _steps() -> list:
    """The steps of this install: in a handout (no reference) the handout's in place of the reference's, all
    on the exercises."""
    reference = impl.available("solutions")
    if not reference:
        impl.default()
    return [s for s in STEPS if s[5] != ("handout" if reference else "reference")]


#: the status of a step that meets a function not written yet
SKIPPED = "skipped"


def _title(name: str, title: str) -> str:
    """The step's title as it fits the code it runs: the grader of the exercises says whose."""
    if name != "grade-exercises":
        return title
    done = list(dict.fromkeys(f.split(".")[0] for f in impl.written("exercises")))
    if not done:
        return title
    return f"The grader on your exercises (your code in {', '.join(done)})"


def _run_command(args: list[str]):
    """Run ``labkit ARGS`` here: (exit code, JSON or None, error text, why skipped if it met an unwritten step)."""
    from labkit.cli.app import app

    buf = io.StringIO()
    code, err, todo = 0, None, None
    try:
        with contextlib.redirect_stdout(buf):
            rc = app(args=args, standalone_mode=False)
        code = rc if isinstance(rc, int) else 0
    except NotImplementedYet as e:
        code = 2
        files = " and ".join(", ".join(f"exercises/{f}" for f in e.steps).rsplit(", ", 1))
        todo = (f"until {files} {'are' if len(e.steps) > 1 else 'is'} written: " if e.steps
                else "until this is written: ") + e.todo
    except LabkitError as e:
        code, err = 2, f"{type(e).__name__}: {user_message(e)}"
    except typer.Exit as e:
        code = e.exit_code
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 1
    except (KeyboardInterrupt, MemoryError):
        raise
    except Exception as e:  # noqa: BLE001 - one step's bug must not stop the demo
        code, err = 1, f"{type(e).__name__}: {e}"
    text = buf.getvalue()
    try:
        data = json.loads(text) if text.strip() else None
    except json.JSONDecodeError:
        data = None
    return code, data, err, todo


def _grade_result(data: dict) -> dict:
    tests = data.get("tests", [])
    passed = sum(1 for t in tests if t.get("score", 0) >= t.get("max_score", 1))
    rows = [{"check": t.get("name"), "score": t.get("score"), "max": t.get("max_score"),
             "output": (t.get("output") or "")[:160]} for t in tests]
    return {"rows": rows, "columns": ["check", "score", "max", "output"],
            "notes": [f"score {data.get('score')}/{data.get('max_score')}, {passed} of {len(tests)} checks passed, "
                      f"{data.get('execution_time', 0):.1f} s"]}


def _run_result(data: dict, folder: Path) -> dict:
    flat = {k: v for k, v in data.items() if isinstance(v, (int, float, str, bool)) or v is None}
    if data.get("thesis"):  # a thesis task: the report's row sets our t_f beside the thesis'
        flat["thesis_tf"] = data["thesis"]["tf"]
    figs = sorted(str(p) for p in folder.glob("*") if p.suffix in (".png", ".gif"))
    notes = []
    if all(isinstance(data.get(k), (int, float)) for k in ("tf", "mean_error", "peak_error")):
        notes.append(f"t_f = {data['tf']:.4f} s planned; executed with a mean Cartesian error of "
                     f"{1000 * data['mean_error']:.2f} mm, peak {1000 * data['peak_error']:.2f} mm")
    elif isinstance(data.get("tf"), (int, float)):  # a plan
        notes.append(f"t_f = {data['tf']:.4f} s (TOPP on the joint path)")
    elif all(isinstance(data.get(k), (int, float)) for k in ("peak_tau_norm", "peak_ratio_2nd_1st_half")):  # a run
        notes.append(f"peak ‖τ‖ = {data['peak_tau_norm']:.1f} N·m, late/early peak {data['peak_ratio_2nd_1st_half']:.2f}"
                     f", final ‖q̇‖ = {data['final_qd_norm']:.3f} rad/s ({data.get('status', '')})")
    if data.get("q_limit_violations"):  # played on past a joint's range (--joint-limits report): say it
        from labkit.ch2.limits import ranges_text

        # first: the summary line of the report is the first note, and an error of a run no real arm
        # could play is not the headline
        notes.insert(0, f"joint ranges: {ranges_text(data['q_limit_violations'])}; a real LWR stops there, "
                        "as labkit execute does unless given --joint-limits report")
    from labkit.cli.plan import thesis_line

    against = thesis_line(data)  # as labkit plan prints it: the step's line says it beside our numbers
    return {"rows": [flat], "columns": list(flat)[:12], "notes": notes + ([against] if against else []),
            "figures": figs, "against": against}


def _step_entry(name, chapter, title, args, folder: Path) -> dict:
    t0 = time.perf_counter()
    code, data, err, todo = _run_command(args)
    entry = {"name": name, "title": title, "command": "labkit " + " ".join(shlex.quote(a) for a in args),
             "chapter": chapter, "seconds": 0.0, "result": None,
             "error": err if err is not None or code in (0, None) else f"exit code {code}", "pairs": [], "figures": []}
    if data is not None:
        if name.startswith("grade"):
            res = _grade_result(data)
        elif name.startswith(("execute", "plan", "track")):
            res = _run_result(data, folder)
        elif isinstance(data, list):  # a listing (robots --json): its rows
            res = {"rows": data, "columns": list(data[0]) if data else [], "notes": []}
        else:
            res = data
        entry.update(result=res, figures=list(res.get("figures", [])), pairs=compare.pairs(res))
    entry["seconds"] = time.perf_counter() - t0
    if todo is not None:
        entry.update({"status": SKIPPED, "reason": todo, "headline": None, "error": None})
    elif entry["error"]:
        entry.update(compare.verdict({}, entry["error"]))
    elif entry["pairs"] or (entry["result"] or {}).get("claims"):
        entry.update(compare.verdict(entry["result"]))
        if entry["result"].get("against"):  # a run's own numbers, then the thesis' beside them
            entry["reason"] = "; ".join(entry["result"]["notes"])
    else:
        note = (entry["result"] or {}).get("notes") or [""]
        entry.update({"status": "ran", "reason": note[0] or "ran", "headline": None})
    return entry


def register(app):
    @app.command()
    def demo(
        out: Path = V.opt("--out", Path("demo-output")),
        force: bool = V.opt("--force", False),
        quick: bool = V.opt("--quick", False),
        as_json: bool = V.opt("--json", False),
    ):
        """The headline experiments in one run (Table 2.1 with phase planes, MTN against MBPD, the LWR
        planned, executed and animated, the grader) and a report.html; the last line printed is its path."""
        from labkit.cli.common import err_console
        from labkit.report import html, machine

        folder = outputs.folder(out)
        report = folder / "report.html"
        outputs.claim(report)  # an earlier demo is refused before any work
        outputs.claim(folder / "summary.json")
        steps = _steps()
        for name, *_ in steps:
            d = folder / name
            if d.is_dir() and any(d.iterdir()) and not force:
                raise outputs.OverwriteError(f"{d} holds an earlier demo: rerun with --force to overwrite "
                                             "it, or give another --out folder")
        entries = []
        t0, c0 = time.perf_counter(), machine.cpu_seconds()
        for i, (name, chapter, title, args, coarse, _) in enumerate(steps):
            title = _title(name, title)
            step_dir = folder / name
            args = [a.format(out=step_dir) for a in args] + (coarse if quick else [])
            if force and "--out" in args:
                args.append("--force")
            if not as_json:
                console.rule(f"[bold]{i + 1}/{len(steps)} {title}[/bold]")
                console.print(f"$ labkit {' '.join(shlex.quote(a) for a in args)}", style="dim", highlight=False)
            e = _step_entry(name, chapter, title, args, step_dir)
            entries.append(e)
            if not as_json:
                style = "red" if e["status"] == "failed" else None
                took = "" if e["status"] == SKIPPED else f" ({e['seconds']:.1f} s)"
                console.print(f"{e['status']}: {e['reason']}{took}", style=style, highlight=False, markup=False,
                              soft_wrap=True)
        wall, cpu = time.perf_counter() - t0, machine.cpu_seconds() - c0
        info = machine.describe(cpu)
        html.write_report(report, entries, title="labkit demo", wall_time=wall, machine=info,
                          command="labkit demo" + (" --quick" if quick else ""),
                          intro="The headline experiments of Al Khudir's thesis in labkit, each step one labkit "
                                "command (shown in its section).")
        summary = {"wall_time_s": wall, "cpu_time_s": cpu, "report": str(report), "machine": info,
                   "steps": [{k: e.get(k) for k in ("name", "command", "status", "reason", "seconds", "figures")}
                             for e in entries]}
        write_json(folder / "summary.json", summary)
        failed = [e["name"] for e in entries if e["status"] == "failed"]
        if as_json:
            print_json(summary)
        else:
            console.rule()
            against = summary_line(entries)
            if against:  # a handout's demo runs no scenario: nothing stands beside the thesis
                console.print("against the thesis: " + against, highlight=False, markup=False)
            skipped = sum(e["status"] == SKIPPED for e in entries)
            ran = len(entries) - len(failed) - skipped
            waiting = (f", {skipped} skipped until the steps {'it calls' if skipped == 1 else 'they call'} are "
                       f"written" if skipped else "")
            console.print(f"{ran} of {len(entries)} steps ran in {wall:.0f} s (CPU time {cpu:.0f} s on "
                          f"{info['cores']} cores){waiting}; figures, JSON and the report in {folder}/")
        if failed:
            err_console.print(f"[red]{len(failed)} demo step(s) failed:[/red] {', '.join(failed)}")
        if not as_json:
            console.print(str(report), highlight=False, markup=False, soft_wrap=True)
        if failed:
            raise typer.Exit(1)
