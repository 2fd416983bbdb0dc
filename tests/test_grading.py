"""The grader's own tests: full marks on solutions, zero on the stubs, a broken student function
costs exactly its checks (wrong values, exception, hang killed by the timeout, NaN, wrong shape,
a crashed interpreter), results.json follows Gradescope's schema and is never overwritten
without --force, and the CLI exits 0 with the total."""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from labkit import grading
from labkit.cli import main
from labkit.grading import all_checks, grade
from labkit.grading.core import Call, Fail, rel_err, to_array, to_float, to_tuple
from labkit.grading.runner import Outcome
from labkit.impl import STEPS

ROOT = Path(__file__).resolve().parent.parent
CONTRACT = ROOT / "docs" / "contract.md"


@pytest.fixture(scope="module")
def solutions_report():
    return grade("solutions", timeout=60)


def _student_copy(tmp_path, overrides: dict) -> Path:
    """A copy of solutions/ where each "step.func" in ``overrides`` is replaced, at the end of its
    module, by the given body (``_orig`` is the reference function)."""
    dst = tmp_path / "student"
    shutil.copytree(ROOT / "solutions", dst, ignore=shutil.ignore_patterns("__pycache__"))
    for path, body in overrides.items():
        step, func = path.split(".")
        src = dst / f"{step}.py"
        src.write_text(src.read_text() + f"\n\n_orig_{func} = {func}\n\n\ndef {func}(*a, **k):\n"
                       f"    _orig = _orig_{func}\n" + "".join(f"    {ln}\n" for ln in body.splitlines()))
    return dst


# -- the check table itself --------------------------------------------------------------------
def test_every_contract_function_is_graded_with_numeric_and_property_checks():
    text = CONTRACT.read_text()
    rows = re.findall(r"^\| (ex\d\d_\w+) \| `(\w+)\(", text, flags=re.M)
    contract = {f"{s}.{f}" for s, f in rows}
    assert len(contract) >= 20, "contract tables not parsed"
    graded = {f for c in all_checks() for f in c.functions}
    assert contract <= graded, f"not graded: {sorted(contract - graded)}"
    for step in STEPS:
        kinds = {c.kind for c in all_checks() if c.step == step}
        assert kinds == {"numeric", "property"}, step
    numbers = [c.number for c in all_checks()]
    assert len(numbers) == len(set(numbers))
    assert all(isinstance(c.weight, int) and c.weight > 0 for c in all_checks())
    assert all(c.number.split(".")[0] == str(int(c.step[2:4])) for c in all_checks())


def test_step_selection():
    assert grading.select_steps("ex04_acc") == ["ex04_acc"]
    assert grading.select_steps("4, ex05") == ["ex04_acc", "ex05_lq"]
    assert grading.select_steps(None) == STEPS
    with pytest.raises(grading.UnknownNameError, match="known steps"):
        grading.select_steps("ex10")


# -- the judging helpers: messages say what was expected ------------------------------------------
def test_helpers_say_what_was_expected():
    c = Call("ex04_acc.acc_qpp", label="ur10")
    with pytest.raises(Fail, match=r"ex04_acc.acc_qpp: expected an array of shape \(3,\), got None"):
        to_array(c, Outcome(True, None), (3,))
    with pytest.raises(Fail, match=r"got an array of shape \(2,\)"):
        to_array(c, Outcome(True, np.zeros(2)), (3,))
    with pytest.raises(Fail, match="NaN"):
        to_array(c, Outcome(True, np.array([1.0, np.nan, 0.0])), (3,))
    with pytest.raises(Fail, match="not implemented yet"):
        to_array(c, Outcome(False, error="NotImplementedError", message="ex04"), (3,))
    with pytest.raises(Fail, match="raised ZeroDivisionError: boom at ex04_acc.py:7"):
        to_array(c, Outcome(False, error="ZeroDivisionError", message="boom", where="ex04_acc.py:7"), (3,))
    with pytest.raises(Fail, match="expected a float, got an array of shape"):
        to_float(c, Outcome(True, np.zeros((1, 1))))
    assert to_float(c, Outcome(True, np.float64(2.5))) == 2.5
    with pytest.raises(Fail, match=r"expected a tuple \(Q \(2, 2\), r \(2,\)\), got a list of 1 items"):
        to_tuple(c, Outcome(True, [np.eye(2)]), [(2, 2), (2,)], ("Q", "r"))
    assert rel_err([1.0, 2.0 + 2e-9], [1.0, 2.0]) == pytest.approx(1e-9)


# -- full marks / zero ---------------------------------------------------------------------------
def test_full_marks_on_solutions(solutions_report):
    rep = solutions_report
    failed = [(r.check.number, r.output) for r in rep.results if not r.passed]
    assert not failed
    assert rep.score == rep.max_score == sum(c.weight for c in all_checks())
    assert len(rep.results) == len(all_checks())
    # hidden answers: a passing check says how close it was, never what the answer is
    for r in rep.results:
        assert re.fullmatch(r"passed \(max relative error [0-9.e+-]+\)", r.output), r.output


def test_zero_on_untouched_exercises():
    rep = grade("exercises", timeout=60)
    assert rep.score == 0 and rep.max_score > 0
    assert all("not implemented yet" in r.output for r in rep.results), \
        [r.output for r in rep.results if "not implemented yet" not in r.output]


# -- a broken student function costs exactly its checks ----------------------------------------------
BROKEN = {
    "ex02_pgv.pgv_qp": "return 1.01 * _orig(*a, **k) + 1e-3",  # wrong values
    "ex08_mbp.mbp_problem": "raise ValueError('index mix-up')",  # raises
    "ex06_mtn.task_accel": "import time\nwhile True:\n    time.sleep(0.05)",  # hangs forever
    "ex04_acc.initial_pseudo_velocity": "return _orig(*a, **k) * float('nan')",  # NaN
    "ex05_lq.lq_solve": "return _orig(*a, **k)[:-1]",  # wrong shape
    "ex01_pinv.null_space_projector": "import os\nos._exit(3)",  # kills the interpreter
}
EXPECT = {
    "ex02_pgv.pgv_qp": "differs from the reference|expected J q' = x'",  # numeric | property check
    "ex08_mbp.mbp_problem": "raised ValueError: index mix-up",
    "ex06_mtn.task_accel": r"no answer within 3 s \(killed\)",
    "ex04_acc.initial_pseudo_velocity": "NaN",
    "ex05_lq.lq_solve": "got an array of shape",
    "ex01_pinv.null_space_projector": r"crashed the Python process \(exit code 3\)",
}


def test_broken_functions_lose_exactly_their_checks(tmp_path, solutions_report):
    folder = _student_copy(tmp_path, BROKEN)
    rep = grade(str(folder), timeout=3.0)
    assert len(rep.results) == len(all_checks())
    for r in rep.results:
        hit = [f for f in r.check.functions if f in BROKEN]
        if hit:
            assert r.score == 0, (r.check.number, r.output)
            assert re.search(EXPECT[hit[0]], r.output), (r.check.number, r.output)
            assert r.output.startswith(hit[0]), r.output  # the message names the function
        else:
            assert r.passed, (r.check.number, r.output)  # the child was restarted after hang/crash
    lost = sum(c.weight for c in all_checks() if set(c.functions) & set(BROKEN))
    assert rep.score == solutions_report.max_score - lost
    # the wrong-value message shows the size of the error, not the reference numbers
    msg = next(r.output for r in rep.results if r.check.number == "2.4")
    assert re.search(r"differs from the reference by [0-9.e+-]+ \(relative", msg)
    assert "[" not in msg  # no array printed


def test_problem_right_up_to_scale_keeps_the_solution_checks(tmp_path):
    """(2Q, 2r, A, b) has the same minimizer: the tuple check fails, lq_solve and the property pass."""
    folder = _student_copy(tmp_path, {"ex07_mtnd.mtnd_problem": "Q, r, A, b = _orig(*a, **k)\nreturn 2 * Q, 2 * r, A, b"})
    rep = grade(str(folder), steps="ex07", timeout=30)
    res = {r.check.number: r for r in rep.results}
    assert not res["7.3"].passed and "-> Q: differs from the reference" in res["7.3"].output
    assert res["7.4"].passed and res["7.5"].passed and res["7.1"].passed


def test_property_checks_catch_an_answer_the_reference_would_not_see(tmp_path):
    """A projector onto the wrong space and a gradient inconsistent with k: the property checks fail
    with messages naming the identity."""
    folder = _student_copy(tmp_path, {
        "ex01_pinv.null_space_projector": "import numpy as np\nP = _orig(*a, **k)\nreturn P @ P.T + 1e-3 * np.eye(P.shape[0])",
        "ex04_acc.grad_k1": "return 1.1 * _orig(*a, **k)",
    })
    rep = grade(str(folder), steps="1,4", timeout=30)
    res = {r.check.number: r for r in rep.results}
    assert "J @ P = 0" in res["1.4"].output
    assert "finite differences of your k1" in res["4.3"].output
    assert res["1.1"].passed and res["4.1"].passed and res["4.6"].passed


# -- results.json and the CLI ------------------------------------------------------------------
def _check_schema(d: dict):
    assert set(d) >= {"score", "max_score", "execution_time", "output", "visibility", "tests"}
    assert isinstance(d["score"], int) and isinstance(d["max_score"], int)
    assert isinstance(d["execution_time"], (int, float)) and d["execution_time"] >= 0
    assert d["visibility"] in ("visible", "hidden", "after_due_date", "after_published")
    assert d["score"] == sum(t["score"] for t in d["tests"])
    assert d["max_score"] == sum(t["max_score"] for t in d["tests"])
    for t in d["tests"]:
        assert set(t) == {"name", "number", "score", "max_score", "status", "output", "visibility"}
        assert isinstance(t["name"], str) and t["name"].startswith(t["number"])
        assert re.fullmatch(r"\d+\.\d+", t["number"])
        assert t["status"] == ("passed" if t["score"] == t["max_score"] else "failed")
        assert isinstance(t["output"], str) and t["output"]


def test_cli_writes_results_json_and_prints_total(tmp_path, capsys):
    out = tmp_path / "results.json"
    rc = main(["grade", "--impl", "exercises", "--step", "ex01", "--results", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert re.search(r"Total: 0/\d+ points", text)
    d = json.loads(out.read_text())
    _check_schema(d)
    assert d["score"] == 0 and d["max_score"] > 0
    assert all(t["status"] == "failed" for t in d["tests"])


def test_cli_json_on_solutions(tmp_path, capsys):
    out = tmp_path / "r.json"
    rc = main(["grade", "--impl", "solutions", "--step", "5", "--json", "--results", str(out)])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)  # stdout is only the JSON, nothing the child printed
    _check_schema(d)
    assert d["score"] == d["max_score"] > 0
    assert json.loads(out.read_text()) == d


def test_existing_results_file_is_not_overwritten_without_force(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    default = tmp_path / "results.json"
    default.write_text("keep me")
    with pytest.raises(SystemExit) as e:
        main(["grade", "--impl", "exercises", "--step", "1"])  # default path ./results.json
    assert e.value.code == 2
    assert "already exists" in capsys.readouterr().err
    assert default.read_text() == "keep me"
    other = tmp_path / "mine.json"
    other.write_text("keep me too")
    with pytest.raises(SystemExit):
        main(["grade", "--impl", "exercises", "--step", "1", "--results", str(other)])
    assert other.read_text() == "keep me too"
    assert main(["grade", "--impl", "exercises", "--step", "1", "--results", str(other), "--force"]) == 0
    _check_schema(json.loads(other.read_text()))


def test_cli_bad_input_exits_2(tmp_path, capsys):
    for argv in (["grade", "--step", "ex10", "--no-results"],
                 ["grade", "--impl", str(tmp_path / "nowhere"), "--no-results"],
                 ["grade", "--impl", str(tmp_path), "--no-results"],  # a folder without step files
                 ["grade", "--timeout", "0", "--no-results"]):
        with pytest.raises(SystemExit) as e:
            main(argv)
        assert e.value.code == 2, argv
        err = capsys.readouterr().err
        assert "error:" in err and "Traceback" not in err


def test_results_written_even_when_student_code_cannot_be_imported(tmp_path, capsys):
    folder = _student_copy(tmp_path, {})
    (folder / "ex06_mtn.py").write_text("def task_accel(:\n")  # SyntaxError on import
    out = tmp_path / "results.json"
    assert main(["grade", "--impl", str(folder), "--step", "5,6", "--results", str(out)]) == 0
    d = json.loads(out.read_text())
    _check_schema(d)
    by = {t["number"]: t for t in d["tests"]}
    assert all(by[k]["status"] == "failed" and "SyntaxError" in by[k]["output"] for k in by if k.startswith("6."))
    assert all(by[k]["status"] == "passed" for k in by if k.startswith("5."))


def test_inputs_are_fresh_per_call_and_the_reference_cannot_be_imported(tmp_path):
    """A function that scribbles on its inputs only hurts itself; `import solutions` is refused."""
    folder = _student_copy(tmp_path, {
        "ex02_pgv.pgv_qp": "v = _orig(*a, **k)\na[1][:] = 0.0  # mutates q in place\nreturn v",
        "ex06_mtn.task_accel": "from solutions.ex06_mtn import task_accel as ref\nreturn ref(*a, **k)",
    })
    rep = grade(str(folder), steps="2,6", timeout=30)
    res = {r.check.number: r for r in rep.results}
    assert res["2.4"].passed and res["2.5"].passed  # the calls at δ = 0, δ, 2δ share q: each got its own copy
    assert not res["6.1"].passed and "solutions" in res["6.1"].output


def test_odd_return_types_fail_with_a_message():
    c = Call("ex03_wpv.q_gamma")
    with pytest.raises(Fail, match="complex"):
        to_array(c, Outcome(True, np.eye(2) * (1 + 1j)), (2, 2))
    with pytest.raises(Fail, match="got a str"):
        to_array(c, Outcome(True, "Q"), (2, 2))
    with pytest.raises(Fail, match="expected a float, got a dict"):
        to_float(c, Outcome(True, {"k": 1.0}))
    assert to_array(c, Outcome(True, [[1.0, 0.0], [0.0, 1.0]]), (2, 2)).shape == (2, 2)  # a list is fine


def test_docstring_examples():
    import doctest

    import labkit.grading as G
    from labkit.grading import core, inputs

    for mod in (G, core, inputs):
        res = doctest.testmod(mod)
        assert res.failed == 0, mod.__name__
    assert doctest.testmod(G).attempted > 0


def test_console_script_json_stays_clean_when_student_code_prints(tmp_path):
    import subprocess
    import sys

    folder = _student_copy(tmp_path, {"ex06_mtn.task_accel": "print('debug: here'); import sys\n"
                                                            "sys.stdout.write('more debug\\n')\nreturn _orig(*a, **k)"})
    exe = Path(sys.executable).parent / "labkit"
    p = subprocess.run([str(exe), "grade", "--impl", str(folder), "--step", "6", "--json", "--no-results"],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)  # nothing but the JSON on stdout
    _check_schema(d)
    assert d["score"] == d["max_score"]
    assert "debug: here" in p.stderr  # the student still sees the prints


def test_results_written_when_the_grader_itself_breaks(tmp_path, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(grading, "grade", boom)
    out = tmp_path / "results.json"
    with pytest.raises(RuntimeError):
        main(["grade", "--impl", "exercises", "--step", "3", "--results", str(out)])
    d = json.loads(out.read_text())
    _check_schema(d)
    assert d["score"] == 0 and "disk on fire" in d["output"]


def test_a_student_package_that_cannot_load_fails_every_check_once(tmp_path):
    folder = _student_copy(tmp_path, {})
    (folder / "__init__.py").write_text("raise ImportError('my __init__ is broken')\n")
    rep = grade(str(folder), steps="1,2", timeout=5)
    assert rep.score == 0 and len(rep.results) == 9
    assert all("my __init__ is broken" in r.output for r in rep.results)
