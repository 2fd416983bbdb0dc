"""labkit demo: every step one labkit command, a failing step reported while the others go on,
report.html and summary.json written, the last line printed is the report's path, an earlier demo
refused before any work without --force. The steps here are quick commands; the real steps are
the scenarios, execute and grade commands their own tests run."""
import json

import pytest

from labkit.cli import demo as D
from labkit.cli import main


@pytest.fixture
def cheap_steps(monkeypatch):
    steps = [("robots", None, "the robots", ["robots", "--json"], [], ""),
             ("broken", None, "a step that fails", ["plan", "--robot", "no-such-robot", "--json"], [], ""),
             ("grade-solutions", "Grading", "the grader on one step", ["grade", "--impl", "solutions", "--step",
                                                                       "ex01", "--no-results", "--json"], [], "")]
    monkeypatch.setattr(D, "STEPS", steps)
    return steps


def test_demo_reports_every_step_and_ends_with_the_report(cheap_steps, tmp_path, capsys):
    out = tmp_path / "demo"
    with pytest.raises(SystemExit) as ex:
        main(["demo", "--out", str(out)])
    assert ex.value.code == 1  # one step failed; the others ran
    printed = capsys.readouterr()
    assert printed.out.strip().splitlines()[-1] == str(out / "report.html")
    assert "no-such-robot" in (out / "report.html").read_text()
    summary = json.loads((out / "summary.json").read_text())
    status = {s["name"]: s["status"] for s in summary["steps"]}
    assert status == {"robots": "ran", "broken": "failed", "grade-solutions": "ran"}
    graded = [s for s in summary["steps"] if s["name"] == "grade-solutions"][0]
    assert graded["reason"].startswith("score ") and "checks passed" in graded["reason"]
    # run again: refused before any step runs; with --force it runs
    with pytest.raises(SystemExit) as ex:
        main(["demo", "--out", str(out)])
    assert ex.value.code == 2 and "--force" in capsys.readouterr().err
    with pytest.raises(SystemExit) as ex:
        main(["demo", "--out", str(out), "--force", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["report"] == str(out / "report.html") and len(data["steps"]) == 3


def test_an_execution_past_a_joint_range_is_summarised_by_that_first(tmp_path):
    """The report's line for a step is its first note: a run no real arm could play leads with
    the joint range, not with its Cartesian error."""
    data = {"tf": 1.2, "mean_error": 7.02e-3, "peak_error": 0.02,
            "q_limit_violations": [{"joint": 5, "worst": 4.94, "q_min": -2.967, "q_max": 2.967, "s": 0.2}]}
    notes = D._run_result(data, tmp_path)["notes"]
    assert notes[0].startswith("joint ranges: joint 5 leaves ±2.967 rad") and "7.02 mm" in notes[1]
    assert D._run_result({**data, "q_limit_violations": []}, tmp_path)["notes"][0].startswith("t_f = 1.2000 s")


def _step(name):
    return next(s for s in D.STEPS if s[0] == name)


def test_the_lwr_step_runs_table_2_8_as_the_reproduction_counts_it_beside_the_thesis(tmp_path):
    """Table 2.8's 95 % row on the setup `labkit reproduce table-2.8` counts (the reconstructed line on
    lwr4-rotor), within the joint ranges, our t_f beside the thesis' in the step's line and the report's row."""
    from labkit.scenarios.execute import FIT_ROBOT, FIT_TASK

    name, chapter, title, args, _, _ = _step("execute-lwr4")
    assert args[args.index("--robot") + 1] == FIT_ROBOT and args[args.index("--task") + 1] == FIT_TASK
    args = [a.format(out=tmp_path / "x") for a in args if a != "--gif"]
    e = D._step_entry(name, chapter, title, args, tmp_path / "x")
    assert e["error"] is None and not e["result"]["rows"][0].get("q_limit_violations")
    (p,) = e["pairs"]
    assert p["thesis"] == 0.496 and p["counted"] and abs(p["ratio"] - 1) < 0.05
    assert "the thesis prints t_f = 0.4960 s (Table 2.8)" in e["reason"] and e["reason"].startswith("t_f = ")


def test_the_pgv_step_is_table_2_1s_delta_0_005_row_beside_the_thesis(tmp_path):
    name, chapter, title, args, _, _ = _step("plan-pgv")
    assert "second row, δ = 0.005" in title
    e = D._step_entry(name, chapter, title, [a.format(out=tmp_path / "p") for a in args], tmp_path / "p")
    (p,) = e["pairs"]
    assert p["thesis"] == 0.5535 and e["status"] == "reproduced" and "Table 2.1" in e["reason"]


def test_a_skipped_step_names_every_step_file_it_waits_for():
    """PGV on the untouched exercises waits for ex01 and ex02, not only the file whose stub raised first."""
    code, _, err, todo = D._run_command(["plan", "--robot", "planar3r", "--task", "line", "--method", "pgv",
                                         "--impl", "exercises", "--ds", "0.01", "--json"])
    assert code == 2 and err is None
    assert todo.startswith("until exercises/ex01_pinv.py and exercises/ex02_pgv.py are written: "), todo


def test_the_handout_line_of_impl_default_is_written_once_a_process(monkeypatch, capsys):
    """A handout's demo runs each step as a command: the 'running --impl exercises' line came 3-5 times."""
    from labkit import impl

    monkeypatch.setattr(impl, "available", lambda name="solutions": False)
    monkeypatch.setattr(impl, "_NOTED", False)
    assert [impl.default() for _ in range(3)] == ["exercises"] * 3
    assert capsys.readouterr().err.count("labkit: running --impl exercises") == 1
