"""Batch grading: a folder of six submissions (the reference, the stubs, one step done, one that
crashes the grader's child, an empty one, one that does not compile) gives six gradebook rows with the right totals and a
results.json each, on local worker processes and on a Dask LocalCluster."""
from __future__ import annotations

import csv
import json
import os
import re
import shutil
import zipfile
from pathlib import Path

import pytest

from _grading_support import ROOT, copy_of
from labkit.cli import main
from labkit.grading import all_checks

STEPS = "1,5"  # two steps keep it quick; the gradebook has a column for every step


def _points(step):
    return sum(c.weight for c in all_checks() if c.step == step)


@pytest.fixture(scope="module")
def submissions(tmp_path_factory):
    base = tmp_path_factory.mktemp("batch")
    folder = base / "submissions"
    folder.mkdir()
    copy_of(folder, "solutions", "alice")
    copy_of(folder, "exercises", "bob")
    carol = copy_of(folder, "exercises", "carol")  # ex01 done
    shutil.copy(ROOT / "solutions" / "ex01_pinv.py", carol / "ex01_pinv.py")
    dave = copy_of(base, "solutions", "dave")  # kills the grader's child in every ex05 call, zipped
    f = dave / "ex05_lq.py"
    f.write_text(f.read_text() + "\n\ndef lq_solve(*a, **k):\n    import os\n    os._exit(3)\n")
    with zipfile.ZipFile(folder / "dave.zip", "w") as z:
        for p in dave.glob("*.py"):
            z.write(p, f"dave_hw/{p.name}")
    (folder / "erin").mkdir()  # an empty upload
    frank = copy_of(folder, "exercises", "frank")  # scores 0 as bob does, but his ex01 does not compile
    (frank / "ex01_pinv.py").write_text((frank / "ex01_pinv.py").read_text() + "\ndef broken(:\n")
    expect = {"alice": _points("ex01_pinv") + _points("ex05_lq"), "bob": 0, "carol": _points("ex01_pinv"),
              "dave": _points("ex01_pinv"), "erin": 0, "frank": 0}
    return folder, expect


def _check_gradebook(path, expect, results_dir):
    rows = list(csv.DictReader(open(path)))
    assert [r["submission"] for r in rows] == sorted(expect)
    for r in rows:
        assert int(r["total"]) == expect[r["submission"]], r
        assert int(r["ex01_pinv"]) + int(r["ex05_lq"]) == int(r["total"])
        assert all(r[s] == "" for s in ("ex02_pgv", "ex09_mbpd"))  # not graded (--step 1,5): blank, not 0
        assert "ex02" not in r["problems"] and "ex09" not in r["problems"], r
        d = json.loads((results_dir / f"{r['submission']}.json").read_text())
        assert d["score"] == int(r["total"])
    erin = next(r for r in rows if r["submission"] == "erin")
    assert "no step files" in erin["status"]
    dave = json.loads((results_dir / "dave.json").read_text())
    assert any("crashed the Python process (exit code 3)" in t["output"] for t in dave["tests"])
    seeds = {r["seed"] for r in rows if r["submission"] != "erin"}
    assert len(seeds) == 5  # hidden inputs seeded per submission
    # a blank and a broken submission both score 0: the gradebook tells them apart
    problems = {r["submission"]: r["problems"] for r in rows}
    assert problems["alice"] == problems["bob"] == problems["carol"] == ""
    assert re.fullmatch(r"ex01_pinv: ex01_pinv\.py does not compile: invalid syntax at line \d+", problems["frank"]), problems
    assert re.fullmatch(r"\d+ checks? crashed the process", problems["dave"]), problems
    # nothing of the run's staging is left beside the gradebook or the results (issue 18, 7)
    assert sorted(os.listdir(results_dir)) == sorted(f"{n}.json" for n in expect)
    assert not [p for p in os.listdir(Path(path).parent) if p.startswith(".labkit")]


def test_batch_on_local_workers(submissions, tmp_path, capsys):
    folder, expect = submissions
    book = tmp_path / "grades.csv"
    assert main(["grade", "--batch", str(folder), "--gradebook", str(book), "--workers", "2", "--step", STEPS]) == 0
    _check_gradebook(book, expect, tmp_path / "grades_results")
    # the gradebook is not overwritten without --force
    with pytest.raises(SystemExit) as e:
        main(["grade", "--batch", str(folder), "--gradebook", str(book), "--step", STEPS])
    # ... and the refusal names the option that gave the name (it said "give another --out folder")
    assert e.value.code == 2 and f"{book} exists: rerun with --force to overwrite it, or give another --gradebook " \
                                 f"file" in " ".join(capsys.readouterr().err.split())


def test_batch_on_a_dask_cluster(submissions, tmp_path):
    distributed = pytest.importorskip("distributed")
    from labkit.grading import batch

    folder, expect = submissions
    book = tmp_path / "grades.csv"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        rows = batch.run(folder, book, workers=1, scheduler=cl.scheduler_address, steps=STEPS)
    assert len(rows) == len(expect)
    _check_gradebook(book, expect, tmp_path / "grades_results")


def test_batch_bad_input(tmp_path, capsys):
    for argv in (["grade", "--batch", str(tmp_path / "none"), "--gradebook", str(tmp_path / "g.csv")],
                 ["grade", "--batch", str(tmp_path), "--gradebook", str(tmp_path / "g.csv")],  # nothing in it
                 ["grade", "--batch", str(tmp_path)],  # no gradebook
                 ["grade", "--gradebook", str(tmp_path / "g.csv")]):  # no batch
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2, argv
        err = capsys.readouterr().err
        assert "error:" in err and "Traceback" not in err


def test_a_batch_of_challenge_submissions_ranks_in_a_csv(tmp_path, capsys):
    """Ten challenge submissions (the baseline with its null-space term at 4 gains, ACC tuned, one
    leaving the joint ranges, a stub, one that does not compile, a zip, an empty upload) on the
    same drawn path: one ranked row each, ACC first, the baseline at its score, the broken ones
    last with 0."""
    from _grading_support import acc_source, baseline_source, challenge_file, challenge_submission

    cfg = challenge_file(tmp_path, paths=1)
    folder = tmp_path / "class"
    base = baseline_source()
    deltas = [0.0, 0.3, 2.0, 8.0]
    for i, d in enumerate(deltas):
        challenge_submission(folder, f"pgv{i:02d}", base.replace('PARAMS = {"delta": 0.0}', f'PARAMS = {{"delta": {d}}}'))
    challenge_submission(folder, "acc", acc_source(), with_acc=True)
    drift = base.replace("    if delta == 0.0:\n        return qp_task\n", "    delta = -50.0\n")
    challenge_submission(folder, "drift", drift)
    challenge_submission(folder, "stub", "def joint_step(robot, s, q, qp, x, xp, xpp):\n    raise NotImplementedError\n")
    challenge_submission(folder, "syntax", "def joint_step(:\n")
    zipped = challenge_submission(tmp_path, "zipped", base)
    with zipfile.ZipFile(folder / "zipped.zip", "w") as z:
        z.write(zipped / "challenge.py", "hw/challenge.py")
    (folder / "empty").mkdir()
    assert len(list(folder.iterdir())) == 10
    book = tmp_path / "class.csv"
    assert main(["grade", "--batch", str(folder), "--gradebook", str(book), "--workers", "2", "--challenge",
                 "--challenge-file", str(cfg), "--seed", "class-of-20"]) == 0  # the same paths on every run
    rows = list(csv.DictReader(open(book)))
    assert len(rows) == 10 and [int(r["rank"]) for r in rows] == sorted(int(r["rank"]) for r in rows)
    by = {r["submission"]: r for r in rows}
    assert rows[0]["submission"] == "acc" and float(by["acc"]["challenge_score"]) > 1.0
    assert float(by["pgv00"]["challenge_score"]) == pytest.approx(1.0, abs=1e-3)  # the baseline scores 1 a path
    assert float(by["zipped"]["challenge_score"]) == pytest.approx(1.0, abs=1e-3)
    assert by["pgv00"]["rank"] == by["zipped"]["rank"]  # equal entries share a rank
    for name in ("drift", "stub", "syntax", "empty"):
        assert float(by[name]["challenge_score"]) == 0 and int(by[name]["rank"]) > 6, by[name]
    # the t_f columns hold numbers or nothing, the reason is in problems
    assert by["drift"]["tf_path1"] == by["drift"]["total_tf"] == by["empty"]["total_tf"] == ""
    assert float(by["acc"]["total_tf"]) > 0 and float(by["acc"]["tf_path1"]) > 0 and not by["acc"]["problems"]
    assert "leaves" in by["drift"]["problems"] and "not implemented yet" in by["stub"]["problems"], by["drift"]
    assert len({r["seed"] for r in rows if r["submission"] != "empty"}) == 1  # one class, the same paths
    d = json.loads((tmp_path / "class_results" / "acc.json").read_text())
    assert d["leaderboard"][0]["name"] == "Score"


def test_problems_come_from_the_graders_record_not_from_what_a_message_says():
    """A student's exception text "(killed)" or "crashed the Python process" is not a kill or a
    crash; the grader's own record of one is, and each unloaded step is named with its reason."""
    from labkit.grading import Report, Result, batch

    c = all_checks()[0]
    fake = [Result(c, 0, "ex01_pinv.pinv: raised RuntimeError: my solver gave up (killed)", 0.0),
            Result(c, 0, "ex01_pinv.pinv: your code crashed the Python process (exit code 3)", 0.0)]
    assert batch.problems(Report(impl="x", results=fake)) == ""
    real = [Result(c, 0, "no answer within 20 s (killed)", 20.0, problem="killed"),
            Result(c, 0, "no answer within 20 s (killed)", 20.0, problem="killed"),
            Result(c, 0, "crashed", 0.1, problem="crashed")]
    rep = Report(impl="x", results=real, unloaded={"ex02_pgv": "importing ex02_pgv.py did not finish within 10 s"})
    assert batch.problems(rep) == ("ex02_pgv: importing ex02_pgv.py did not finish within 10 s; 1 check crashed the "
                                   "process; 2 checks killed at the time limit")


def test_the_problems_cell_names_the_missing_step_files_once():
    """A week-1 upload (ex01, ex02 only) graded in full had eight 'exNN: there is no exNN.py in the
    submission' entries in its problems cell; the files that are absent are one entry, other reasons stay."""
    from types import SimpleNamespace

    from labkit.grading.batch import problems
    from labkit.grading.submission import missing

    unloaded = {s: missing(s) for s in ("ex03_wpv", "ex04_acc", "ex05_lq")}
    unloaded["ex06_mtn"] = "ex06_mtn.py does not compile: invalid syntax at line 3"
    rep = SimpleNamespace(unloaded=unloaded, results=[])
    assert problems(rep) == ("there is no ex03_wpv.py, ex04_acc.py, ex05_lq.py in the submission; "
                             "ex06_mtn: ex06_mtn.py does not compile: invalid syntax at line 3")


def test_a_weeks_autograder_grades_only_its_steps(tmp_path, capsys):
    """`labkit release --autograder wk1.zip --step ex01,ex02`: a week's Gradescope assignment is out of those
    steps' points (it was always out of every step's, 87, with the steps not yet due as zeros)."""
    from labkit.grading import autograder

    out = tmp_path / "wk1.zip"
    assert main(["release", "--autograder", str(out), "--step", "ex01,ex02"]) == 0
    assert "of ex01_pinv, ex02_pgv" in " ".join(capsys.readouterr().out.split())  # rich wraps a long path
    root = tmp_path / "ag"
    (root / "source").mkdir(parents=True)
    (root / "results").mkdir()
    with zipfile.ZipFile(out) as z:
        config = json.loads(z.read("labkit-autograder.json"))
    assert config["steps"] == ["ex01_pinv", "ex02_pgv"]
    (root / "source" / "labkit-autograder.json").write_text(json.dumps(config))
    shutil.copytree(ROOT / "solutions", root / "submission", ignore=shutil.ignore_patterns("__pycache__"))
    assert autograder.main(["--root", str(root)]) == 0
    data = json.loads((root / "results" / "results.json").read_text())
    assert data["max_score"] == data["score"] == _points("ex01_pinv") + _points("ex02_pgv"), data["output"]
    assert {t["number"].split(".")[0] for t in data["tests"]} == {"1", "2"}


@pytest.mark.parametrize("args, says", [
    (["--student", "{d}/s", "--step", "ex01"], "--step goes with --autograder OUT.zip"),
    (["--autograder", "{d}/a.zip", "--challenge", "--step", "ex01"], "--step goes with the steps' autograder"),
    (["--autograder", "{d}/a.zip", "--step", "ex99"], "unknown step 'ex99'")])
def test_release_step_refusals(tmp_path, capsys, args, says):
    from conftest import run_main

    code, _, err = run_main(capsys, "release", *[a.format(d=tmp_path) for a in args])
    assert code == 2
    assert says in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "a.zip").exists() and not (tmp_path / "s").exists()


def test_a_feasible_path_of_a_challenge_worth_no_points_is_no_problem():
    """points_per_path = 0 (a leaderboard only) scores every path 0: the problems cell names the
    failed paths by their status, not every path by its score."""
    from labkit.grading.batch import _board_columns

    res = {"leaderboard": [{"name": "Score", "value": 1.0}, {"name": "Total t_f [s]", "value": 9999.0},
                           {"name": "t_f path 1 [s]", "value": 0.5}, {"name": "t_f path 2 [s]", "value": 9999.0}],
           "tests": [{"name": "path 1", "score": 0, "status": "passed", "output": "t_f 0.5 s"},
                     {"name": "path 2", "score": 0, "status": "failed", "output": "leaves the path"}]}
    cols = _board_columns(res)
    assert cols == {"challenge_score": 1.0, "total_tf": "", "tf_path1": 0.5, "tf_path2": "",
                    "problems": "path 2: leaves the path"}, cols
    # not graded: every path has the grader's one reason, said once
    failed = {"leaderboard": res["leaderboard"], "tests": [{"name": f"path {k}", "score": 0, "status": "failed",
                                                            "output": "no submission"} for k in (1, 2)]}
    assert _board_columns(failed)["problems"] == "path 1, path 2: no submission"
