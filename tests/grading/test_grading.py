"""The grader's own tests: full marks on solutions, zero on the stubs, a broken student function
costs exactly its checks (wrong values, exception, hang killed by the timeout, NaN, wrong shape,
a crashed interpreter), results.json follows Gradescope's schema and is never overwritten
without --force, and the CLI exits 0 with the total. (The sandbox, hidden inputs, the loader,
the autograder bundle, the handout and batch grading have test_grading_*.py files of their own.)"""
from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import run_main
from labkit import grading
from labkit.cli import main
from labkit.grading import all_checks, grade
from labkit.grading.core import Call, Fail, rel_err, to_array, to_float, to_tuple
from labkit.grading.runner import Outcome
from labkit.impl import STEPS

ROOT = Path(__file__).resolve().parents[2]
CONTRACT = ROOT / "docs" / "contract.md"


@pytest.fixture(scope="module")
def solutions_report():
    return grade("solutions", timeout=60, inputs="practice")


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
        assert {"numeric", "property"} <= kinds <= {"numeric", "property", "error"}, step
    numbers = [c.number for c in all_checks()]
    assert len(numbers) == len(set(numbers))
    assert all(isinstance(c.weight, int) and c.weight > 0 for c in all_checks())
    assert all(c.number.split(".")[0] == str(int(c.step[2:4])) for c in all_checks())


def test_step_selection():
    assert grading.select_steps("ex04_acc") == ["ex04_acc"]
    assert grading.select_steps("4, ex05") == ["ex04_acc", "ex05_lq"]
    assert grading.select_steps(None) == STEPS
    with pytest.raises(grading.UnknownNameError, match="known steps"):
        grading.select_steps("ex11")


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
        assert re.fullmatch(r"passed \((max relative error [0-9.e+-]+|raised \w+Error on all \d+ inputs)\)",
                            r.output), r.output


def test_the_reference_keeps_check_4_9_where_its_own_flow_stops_at_a_turning_point(monkeypatch):
    """Hidden inputs once drew a start (the generator below) where the reference's (2.29) stops at
    ‖q̇‖ < eps with (I − J#J)∇k1 at 2.3 % of ∇k1, above the check's 2 %: a Gradescope bundle whose
    salt drew it gave the reference 84/85. The check now asks an answer to be as settled as the
    reference's own q0 on the input (and at least to 2 %)."""
    from labkit.grading import core

    monkeypatch.setattr(core.Context, "rng", lambda self, key="": np.random.default_rng(114))
    res = {r.check.number: r for r in grade("solutions", steps=["ex04_acc"], inputs="hidden", seed="x").results}
    assert res["4.9"].passed, res["4.9"].output
    assert res["4.8"].passed, res["4.8"].output


def test_zero_on_untouched_exercises():
    rep = grade("exercises", timeout=60, inputs="hidden")
    assert rep.score == 0 and rep.max_score > 0
    assert all("not implemented yet" in r.output for r in rep.results), \
        [r.output for r in rep.results if "not implemented yet" not in r.output]


def test_the_joint_range_functions_of_ex01_are_graded(tmp_path):
    """ex01 with only weighted_pinv and null_space_projector written once read "6/6 all passed":
    joint_range_gradient and joint_range_term (1.13 with 1.15), which plan --joint-range and the
    lab book call, are graded by 1.6 and 1.7, and their stubs score 0 there."""
    stub = "raise NotImplementedError('ex01: implement it')"
    folder = _student_copy(tmp_path, {"ex01_pinv.joint_range_gradient": stub, "ex01_pinv.joint_range_term": stub})
    rep = grade(str(folder), steps="ex01", inputs="hidden")
    by = {r.check.number: r for r in rep.results}
    assert {n for n, r in by.items() if not r.passed} == {"1.6", "1.7"}, {n: r.output for n, r in by.items()}
    assert all(by[n].todo for n in ("1.6", "1.7")) and rep.score == rep.max_score - 2


def test_ex01s_examples_hold_for_the_docstrings_own_formula(tmp_path):
    """∇k_i = −(q_i − q̄_i)/(n (q_M,i − q_m,i)²) as the docstring writes it gives −0.0 at the middle
    of a range, which numpy prints as "-0.0": the examples of joint_range_gradient and
    joint_range_term must pass for it as for the reference (which computes q̄ − q)."""
    import doctest
    import importlib.util

    src = (ROOT / "solutions" / "ex01_pinv.py").read_text()
    body = "    return ((hi + lo) / 2.0 - q) / (q.size * (hi - lo) ** 2)\n"
    assert src.count(body) == 1
    f = tmp_path / "ex01_docstring_formula.py"
    f.write_text(src.replace(body, "    return -(q - (hi + lo) / 2.0) / (q.size * (hi - lo) ** 2)\n"))
    spec = importlib.util.spec_from_file_location("ex01_docstring_formula", f)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert str(mod.joint_range_gradient(np.zeros(1), -np.ones(1), np.ones(1))[0]) == "-0.0"
    res = doctest.testmod(mod)
    assert res.attempted and not res.failed


# -- a broken student function costs exactly its checks ----------------------------------------------
BROKEN = {
    "ex02_pgv.pgv": "return 1.01 * _orig(*a, **k) + 1e-3",  # wrong values (pgv_qp calls it)
    "ex08_mbp.mbp_problem": "raise ValueError('index mix-up')",  # raises
    "ex06_mtn.task_accel": "import time\nwhile True:\n    time.sleep(0.05)",  # hangs forever
    "ex04_acc.initial_pseudo_velocity": "return _orig(*a, **k) * float('nan')",  # NaN
    "ex05_lq.lq_solve": "return _orig(*a, **k)[:-1]",  # wrong shape
    "ex01_pinv.null_space_projector": "import os\nos._exit(3)",  # kills the interpreter
}
EXPECT = {
    "ex02_pgv.pgv": "differs from the reference|expected J q' = x'",  # numeric | property check
    "ex08_mbp.mbp_problem": "raised ValueError: index mix-up",
    "ex06_mtn.task_accel": r"no answer within 8 s \(killed\)",
    "ex04_acc.initial_pseudo_velocity": "NaN",
    "ex05_lq.lq_solve": "got an array of shape",
    "ex01_pinv.null_space_projector": r"crashed the Python process \(exit code 3\)",
}


# checks a broken body never reaches (the error checks also answer a regular input, so none now)
UNREACHED: dict = {}
# checks that reach a broken function only through another one they call: a crash there is named by
# the function the check called (ex10's self_motion_damping and ex01's joint_range_term call ex01's
# null_space_projector)
THROUGH = {"ex01_pinv.null_space_projector": {**dict.fromkeys(("10.4", "10.5", "10.6", "10.7"),
                                                              "ex10_adaptive.self_motion_damping"),
                                              "1.7": "ex01_pinv.joint_range_term"}}


@pytest.mark.slow  # waits out a hang: the full suite's, not the quick lane's
def test_broken_functions_lose_exactly_their_checks(tmp_path, solutions_report):
    folder = _student_copy(tmp_path, BROKEN)
    rep = grade(str(folder), timeout=8.0, inputs="practice")  # 8 s: slow checks must not time out under load
    assert len(rep.results) == len(all_checks())
    for r in rep.results:
        hit = [f for f in r.check.functions if f in BROKEN and r.check.number not in UNREACHED.get(f, ())]
        if hit:
            assert r.score == 0, (r.check.number, r.output)
            assert re.search(EXPECT[hit[0]], r.output), (r.check.number, r.output)
            if r.check.number in THROUGH.get(hit[0], ()):  # named by the function that called it
                assert THROUGH[hit[0]][r.check.number] in r.output.split(": ")[0], r.output
            else:
                assert r.output.startswith(hit[0]), r.output  # the message names the function
        else:
            assert r.passed, (r.check.number, r.output)  # the child was restarted after hang/crash
    lost = sum(c.weight for c in all_checks()
               if any(f in BROKEN and c.number not in UNREACHED.get(f, ()) for f in c.functions))
    assert rep.score == solutions_report.max_score - lost
    # the wrong-value message shows the size of the error, not the reference numbers
    msg = next(r.output for r in rep.results if r.check.number == "2.4")
    assert re.search(r"differs from the reference by [0-9.e+-]+ \(relative", msg)
    assert "[" not in msg  # no array printed


def test_problem_right_up_to_scale_keeps_the_solution_checks(tmp_path):
    """(2Q, 2r, A, b) has the same minimizer: the tuple check fails, lq_solve and the property pass."""
    folder = _student_copy(tmp_path, {"ex07_mtnd.mtnd_problem": "Q, r, A, b = _orig(*a, **k)\nreturn 2 * Q, 2 * r, A, b"})
    rep = grade(str(folder), steps="ex07", timeout=30, inputs="practice")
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
    rep = grade(str(folder), steps="1,4", timeout=30, inputs="practice")
    res = {r.check.number: r for r in rep.results}
    assert "J @ P = 0" in res["1.4"].output
    assert "finite differences of your k1" in res["4.3"].output
    assert res["1.1"].passed and res["4.1"].passed and res["4.6"].passed


# -- results.json and the CLI ------------------------------------------------------------------
def _check_schema(d: dict):
    assert set(d) >= {"score", "max_score", "execution_time", "output", "visibility", "tests", "extra_data"}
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
    # the default ./results.json is the grader's own: a student grading twice is not refused
    for _ in range(2):
        assert main(["grade", "--impl", "exercises", "--step", "1"]) == 0
        assert json.loads(default.read_text())["max_score"] > 0
    capsys.readouterr()
    # ... but a results.json there that labkit did not write is the user's: refused without --force
    default.write_text('{"my": "own data"}')
    with pytest.raises(SystemExit):
        main(["grade", "--impl", "exercises", "--step", "1"])
    assert default.read_text() == '{"my": "own data"}' and "--force" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # a folder of the user's where the results would go
        main(["grade", "--impl", "exercises", "--step", "1", "--results", str(tmp_path)])
    assert "or give another --results file" in " ".join(capsys.readouterr().err.split())
    # a file the user named is theirs: refused without --force
    other = tmp_path / "mine.json"
    other.write_text("keep me too")
    with pytest.raises(SystemExit):
        main(["grade", "--impl", "exercises", "--step", "1", "--results", str(other)])
    assert other.read_text() == "keep me too"
    assert main(["grade", "--impl", "exercises", "--step", "1", "--results", str(other), "--force"]) == 0
    _check_schema(json.loads(other.read_text()))


def test_only_a_results_json_labkit_wrote_counts_as_the_graders_own(tmp_path):
    """What may sit at ./results.json: each is the user's (kept without --force) but labkit's own
    report, and none crashes or blocks the check (the review: null or numeric extra_data and deep
    nesting were labkit bugs, a string naming labkit counted as labkit's)."""
    import os

    from labkit.grading.results import RESERVE, written_by_labkit

    own = tmp_path / "own.json"
    own.write_text(json.dumps({"score": 1, "extra_data": {"labkit": "0.1.0"}}))
    assert written_by_labkit(own)
    theirs = {"null": '{"extra_data": null}', "number": '{"extra_data": 5}', "text": '{"extra_data": "labkit"}',
              "list": "[1, 2]", "deep": "[" * 100_000, "binary": b"\xff\xfe\x00", "empty": "",
              "huge": json.dumps({"extra_data": {"labkit": "x"}, "pad": "x" * RESERVE})}
    for name, body in theirs.items():
        f = tmp_path / f"{name}.json"
        f.write_bytes(body if isinstance(body, bytes) else body.encode())
        assert not written_by_labkit(f), name
    os.mkfifo(tmp_path / "fifo.json")
    (tmp_path / "link.json").symlink_to(own)
    for name in ("fifo.json", "link.json", "missing.json"):
        assert not written_by_labkit(tmp_path / name), name
    assert not written_by_labkit(tmp_path)  # a folder


def test_cli_bad_input_exits_2(tmp_path, capsys):
    for argv in (["grade", "--step", "ex11", "--no-results"],
                 ["grade", "--impl", str(tmp_path / "nowhere"), "--no-results"],
                 ["grade", "--impl", str(tmp_path), "--no-results"],  # a folder without step files
                 ["grade", "--timeout", "0", "--no-results"],
                 # the practice inputs are fixed: a seed was ignored without a word
                 ["grade", "--inputs", "practice", "--seed", "5", "--no-results"]):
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
    # labkit.impl reports the SyntaxError as an InputError naming the file and line
    assert all(by[k]["status"] == "failed" and re.search("SyntaxError|does not compile", by[k]["output"])
               for k in by if k.startswith("6."))
    assert all(by[k]["status"] == "passed" for k in by if k.startswith("5."))


def test_inputs_are_fresh_per_call_and_the_reference_cannot_be_imported(tmp_path):
    """A function that scribbles on its inputs only hurts itself; `import solutions` is refused."""
    folder = _student_copy(tmp_path, {
        "ex02_pgv.pgv_qp": "v = _orig(*a, **k)\na[1][:] = 0.0  # mutates q in place\nreturn v",
        "ex06_mtn.task_accel": "from labkit.solutions.ex06_mtn import task_accel as ref\nreturn ref(*a, **k)",
        "ex07_mtnd.damping_torque": "from solutions.ex07_mtnd import damping_torque as ref\nreturn ref(*a, **k)",
    })
    rep = grade(str(folder), steps="2,6,7", timeout=30)
    res = {r.check.number: r for r in rep.results}
    # the calls at δ = 0, δ, 2δ share q: each got its own copy (the seed and outputs said on failure: it
    # failed once on a fresh clone, 2026-12-25, and passed on 30 seeds after)
    assert res["2.4"].passed and res["2.5"].passed, (rep.seed, res["2.4"].output, res["2.5"].output)
    assert not res["6.1"].passed and "solutions" in res["6.1"].output
    assert not res["7.1"].passed and "solutions" in res["7.1"].output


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
    from labkit.grading import core, inputs, oracles, practice, submission
    from labkit.sandbox import child, wire

    for mod in (G, core, inputs, oracles, practice, submission, wire, child):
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
    with pytest.raises(SystemExit) as e:  # a bug: one line, the trace saved, exit code 70 (labkit.cli.runner)
        main(["grade", "--impl", "exercises", "--step", "3", "--results", str(out)])
    assert e.value.code == 70
    d = json.loads(out.read_text())
    _check_schema(d)
    assert d["score"] == 0 and "disk on fire" in d["output"]


def test_a_student_package_init_is_never_run(tmp_path):
    """The step files are imported without their folder's __init__.py: a broken or slow one costs nothing."""
    folder = _student_copy(tmp_path, {})
    (folder / "__init__.py").write_text("raise ImportError('my __init__ is broken')\n")
    rep = grade(str(folder), steps="1,2", timeout=5, inputs="practice")
    assert rep.score == rep.max_score > 0, [r.output for r in rep.results if not r.passed]


# -- the error behaviour the docstrings promise ---------------------------------------------------
NAIVE_PINV = """import numpy as np
J = np.asarray(a[0], float)
W = a[1] if len(a) > 1 else k.get('W')  # null_space_projector passes W positionally
Wi = np.eye(J.shape[1]) if W is None else np.linalg.inv(W)
return Wi @ J.T @ np.linalg.inv(J @ Wi @ J.T)  # no rank test, no shape test"""
NAIVE_LQ = """import numpy as np
Q, r, A, b = (np.asarray(v, float) for v in a)
n, m = Q.shape[0], A.shape[0]
K = np.block([[Q, A.T], [A, np.zeros((m, m))]])
return np.linalg.solve(K, np.concatenate([-r, b]))[:n]  # no SPD test, no rank test"""


def test_error_checks_catch_a_missing_singularity_branch(tmp_path):
    """Right answers on regular input but no SingularityError / InputError: exactly the error checks fail
    (ex01's one error check is its thesis precondition, a J that lost row rank; ex01 no longer has
    a check of bad argument shapes: input is checked where it enters)."""
    folder = _student_copy(tmp_path, {"ex01_pinv.weighted_pinv": NAIVE_PINV, "ex05_lq.lq_solve": NAIVE_LQ})
    rep = grade(str(folder), steps="1,5", timeout=30, inputs="practice")
    res = {r.check.number: r for r in rep.results}
    assert all(res[k].passed for k in ("1.1", "1.2", "1.3", "1.4", "5.1", "5.2", "5.3")), \
        [(k, r.output) for k, r in res.items() if not r.passed]
    for k, err in (("1.5", "SingularityError"), ("5.4", "SingularityError"), ("5.5", "InputError")):
        assert res[k].score == 0, (k, res[k].output)
        assert f"labkit.errors.{err}" in res[k].output, res[k].output
        # either a value came back (huge numbers, NaN) or numpy's own exception escaped
        assert re.search(r"returned an array|raised (LinAlgError|ValueError)", res[k].output), res[k].output
        assert "[" not in res[k].output  # no array printed


def test_error_checks_want_labkit_classes(tmp_path):
    """A look-alike class of the student's own fails; a subclass of labkit's class passes."""
    folder = _student_copy(tmp_path, {
        "ex01_pinv.weighted_pinv": "class SingularityError(Exception):\n    pass\n"
                                   "try:\n    return _orig(*a, **k)\n"
                                   "except Exception as e:\n    raise SingularityError(str(e)) from None",
        "ex05_lq.lq_solve": "from labkit.errors import SingularityError, InputError\n"
                            "class MyRank(SingularityError):\n    pass\n"
                            "try:\n    return _orig(*a, **k)\nexcept SingularityError as e:\n    raise MyRank(str(e))",
    })
    rep = grade(str(folder), steps="1,5", timeout=30)
    res = {r.check.number: r for r in rep.results}
    assert "is not labkit.errors.SingularityError" in res["1.5"].output
    assert res["5.4"].passed and res["5.5"].passed and res["1.1"].passed


def test_child_reports_exception_types():
    """The child sends class names (module.qualname of the class and its bases), not exception objects,
    and whether the function under test raised it itself."""
    from labkit.grading.runner import Worker
    from labkit.grading.submission import locate
    from labkit.model.robot import load

    J = load("planar3r").J(np.array([0.7, 0.0, 0.0]))  # stretched: rank 1
    w = Worker(locate(ROOT / "solutions").files)
    try:
        assert w.load("ex01_pinv", 30) == (True, "")
        sing, bad, ok, nofn = w.run([("ex01_pinv.weighted_pinv", (J,), {}),
                                     ("ex01_pinv.weighted_pinv", (J,), {"W": np.eye(2)}),
                                     ("ex01_pinv.weighted_pinv", (np.eye(2, 3),), {}),
                                     ("ex01_pinv.no_such_function", (), {})], timeout=30)
    finally:
        w.stop()
    assert not sing.ok and sing.error == "SingularityError" and sing.own
    assert sing.types[:2] == ("labkit.errors.SingularityError", "labkit.errors.LabkitError")
    assert "lost row rank" in sing.message and sing.where.startswith("ex01_pinv.py:")
    # a W of the wrong shape: numpy's own ValueError escaped from a run of the function (the math
    # checks no shapes)
    assert "builtins.ValueError" in bad.types and "labkit.errors.InputError" not in bad.types and bad.own
    assert ok.ok and ok.types == () and ok.value.shape == (3, 2)
    assert not nofn.ok and not nofn.own and "no function 'no_such_function'" in nofn.message


# -- ex08's preview helpers -----------------------------------------------------------------------
def test_preview_checks_catch_each_helper(tmp_path):
    """S_k+ at q_k instead of q_k + q̇_k T, Sᵀ/S swapped in (3.19), the coupling (J_k+ − J_k) dropped
    from (3.21): each helper's numeric and property checks fail, naming the identity."""
    folder = _student_copy(tmp_path, {
        "ex08_mbp.preview_quantities": "Mp, Sp, gp, Jp, hp = _orig(*a, **k)\nrob, d = a[0], a[1]\n"
                                       "return Mp, rob.S(d.q, d.qd), gp, Jp, hp",
        "ex08_mbp.preview_cost": "return _orig(a[0], a[1], a[2], a[3].T, *a[4:], **k)",
        "ex08_mbp.preview_constraint": "A, b = _orig(*a, **k)\nm, n = a[0].shape\nA[m:, :n] = 0.0\nreturn A, b",
    })
    rep = grade(str(folder), steps="8", timeout=30, inputs="practice")
    res = {r.check.number: r for r in rep.results}
    for k in ("8.4", "8.6", "8.8"):
        assert res[k].score == 0 and "differs from the reference" in res[k].output, res[k].output
    assert "S_k+ q̇_k + g_k+ = n(q_k + q̇_k T, q̇_k)" in res["8.5"].output
    assert "H2" in res["8.7"].output
    assert "A z − b" in res["8.9"].output
    assert rep.score == 0  # mbp_problem (8.1-8.3) is built from the three broken helpers


def test_preview_checks_pass_another_correct_implementation(tmp_path):
    """preview_* written independently of the reference (block matrices, robot.dynamics at q_k+)
    get full marks: the checks do not demand the reference's arithmetic."""
    folder = _student_copy(tmp_path, {
        "ex08_mbp.preview_quantities": "rob, d, T = a\nd1 = rob.dynamics(d.q + T * d.qd, d.qd)\n"
                                       "return d1.M, d1.S, d1.g, d1.J, (d1.J @ d.qd - d.J @ d.qd) / T",
        "ex08_mbp.preview_cost": "import numpy as np\ndef cost(Mk, ck, Mkp, Skp, ckp, T, wk=1.0, wk1=1.0):\n"
                                 "    P0 = np.hstack([Mk, 0 * Mk])  # tau_k = P0 z + c_k\n"
                                 "    P1 = np.hstack([T * Skp, Mkp])  # tau_k+1 = P1 z + c_k+\n"
                                 "    return wk * P0.T @ P0 + wk1 * P1.T @ P1, wk * P0.T @ ck + wk1 * P1.T @ ckp\n"
                                 "return cost(*a, **k)",
        "ex08_mbp.preview_constraint": "import numpy as np\nJk, Jkp, hk, hkp, x0, x1 = a\n"
                                       "A = np.block([[Jk, 0 * Jk], [Jkp - Jk, Jkp]])\n"
                                       "return A, np.concatenate([x0 - hk, x1 - hkp])",
    })
    for inputs in ("practice", "hidden"):
        rep = grade(str(folder), steps="8,9", timeout=30, inputs=inputs)
        assert rep.score == rep.max_score, [(r.check.number, r.output) for r in rep.results if not r.passed]


# -- which code `--impl exercises` means ------------------------------------------------------------
def _exercises_modules():
    import sys

    return {k: v for k, v in sys.modules.items() if k == "labkit.exercises" or k.startswith("labkit.exercises.")}


def test_grade_and_impl_load_agree_in_a_folder_with_its_own_exercises(tmp_path, monkeypatch):
    """A student's clone with a filled-in ./exercises: `grade --impl exercises` grades the package
    labkit.impl.load('exercises') imports (the installed stubs), `--impl ./exercises` the folder."""
    import subprocess
    import sys

    from labkit import impl

    shutil.copytree(ROOT / "solutions", tmp_path / "exercises", ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.chdir(tmp_path)
    installed = Path(impl.load("exercises").ex01_pinv.__file__).resolve().parent
    assert installed != (tmp_path / "exercises").resolve()
    assert grading.package_folder("exercises") == str(installed)
    rep = grade("exercises", steps="1", timeout=30)
    assert rep.score == 0 and all("not implemented yet" in r.output for r in rep.results)
    rep = grade(str(tmp_path / "exercises"), steps="1", timeout=30)
    assert rep.score == rep.max_score > 0
    # the console script, started in that folder, agrees (its child no longer puts the cwd on sys.path)
    exe = Path(sys.executable).parent / "labkit"
    for arg, full in (("exercises", False), ("./exercises", True)):
        p = subprocess.run([str(exe), "grade", "--impl", arg, "--step", "1", "--json", "--no-results"],
                           capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert p.returncode == 0, p.stderr
        d = json.loads(p.stdout)
        assert (d["score"] == d["max_score"]) == full and (d["score"] == 0) != full, (arg, d["output"])

    # a folder named exercises on sys.path cannot shadow the name either: 'exercises' is the
    # package labkit.exercises, installed under labkit's namespace
    saved = _exercises_modules()
    for k in saved:
        del sys.modules[k]
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        here = Path(impl.load("exercises").ex01_pinv.__file__).resolve().parent
        assert here == installed
        assert grading.package_folder("exercises") == str(installed)
        rep = grade("exercises", steps="1", timeout=30)
        assert rep.score == 0
    finally:
        for k in _exercises_modules():
            del sys.modules[k]
        sys.modules.update(saved)


def test_grade_help_says_how_to_grade_your_own_folder(capsys):
    rc, out, _ = run_main(capsys, "grade", "--help")
    assert rc == 0
    text = re.sub(r"[\s│]+", " ", out)
    assert "--impl ./exercises" in text and "--impl PATH" in text
    assert "installed" in text


# -- nothing the child sends can run code in the parent or pass for another answer ----------------
EVIL = """class Evil:
    def __reduce__(self):  # what pickle.loads in the parent would call: exec(...) there
        return (exec, ("open({path!r}, 'w').write('the parent ran student code')",))
"""
ODD_ERROR = """class Odd:
    def __str__(self):
        raise RuntimeError('no str for you')
class EvilError(Exception):
    def __str__(self):
        raise RuntimeError('no str for you')
EvilError.__module__ = Odd()  # not a string: the child must still send plain text
raise EvilError()"""


def _weights(numbers) -> int:
    return sum(c.weight for c in all_checks() if c.number in numbers)


def test_an_object_that_runs_code_when_unpickled_is_refused(tmp_path):
    """task_accel returns an object whose __reduce__ is (exec, ...); mtn_problem raises an exception
    whose class has a non-string __module__ and a __str__ that raises. Nothing runs in the parent
    (no sentinel file), exactly those checks score 0 with a message naming the type, step 5 keeps
    full marks."""
    sentinel = tmp_path / "pwned"
    folder = _student_copy(tmp_path, {"ex06_mtn.task_accel": EVIL.format(path=str(sentinel)) + "return Evil()",
                                      "ex06_mtn.mtn_problem": ODD_ERROR})
    rep = grade(str(folder), steps="5,6", timeout=30, inputs="practice")
    assert not sentinel.exists(), sentinel.read_text()
    res = {r.check.number: r for r in rep.results}
    for k in ("6.1", "6.2"):
        assert res[k].score == 0
        assert res[k].output.startswith("ex06_mtn.task_accel: your function returned an object of type "
                                        "ex06_mtn.task_accel.<locals>.Evil; return numpy arrays / floats"), res[k].output
    for k in ("6.3", "6.4", "6.5"):
        assert res[k].score == 0 and "raised EvilError: ? at ex06_mtn.py:" in res[k].output, res[k].output
    assert all(res[k].passed for k in res if k.startswith("5.")), [(k, r.output) for k, r in res.items()]
    assert rep.score == rep.max_score - _weights({"6.1", "6.2", "6.3", "6.4", "6.5"}) > 0


FORGE = """import json, os, pickle, stat, struct, sys
{evil}
value = _orig(*a, **k)  # what a forger would like the grader to believe
def frame(data):
    return struct.pack('<Q', len(data)) + data
# the old protocol: a pickle the parent unpickled (exec in the parent), claiming the right value
legacy = frame(pickle.dumps(('done', [('ok', pickle.dumps(value)), ('ok', pickle.dumps(Evil()))])))
# this protocol's JSON, with a guessed nonce, claiming the right value for every call
from labkit.sandbox import wire
tree = wire.encode_value(value)
forged = frame(json.dumps({{'kind': 'done', 'nonce': '0' * 32, 'out': [['ok', tree]] * 20}}).encode())
targets = {targets!r}
if 'stdout' in targets:  # what print / sys.stdout reach: the child sends them to stderr
    for f in (sys.stdout.buffer, sys.__stdout__.buffer):
        f.write(legacy + forged)
        f.flush()
    os.write(1, legacy + forged)
if 'channel' in targets or 'json' in targets:  # the grader's own pipe, found by scanning fds
    for fd in range(3, 256):
        try:
            if stat.S_ISFIFO(os.fstat(fd).st_mode):
                os.write(fd, legacy if 'channel' in targets else forged)
        except OSError:
            pass
return value + 0.05  # wrong: only a forged frame could make the check pass"""


def test_fake_frames_written_by_student_code_cannot_forge_results(tmp_path):
    """Frames claiming the reference value, in the old pickle form (with an exec payload) and in
    this protocol's JSON with a guessed nonce: written to stdout they only reach stderr, written
    to the grader's pipe they are refused. Each forging function scores 0 on its own checks, with
    the refusal named; the other checks keep full marks; nothing runs in the parent."""
    sentinel = tmp_path / "pwned"
    evil = EVIL.format(path=str(sentinel))
    folder = _student_copy(tmp_path, {
        "ex01_pinv.null_space_projector": FORGE.format(evil=evil, targets=("stdout",)),
        "ex06_mtn.task_accel": FORGE.format(evil=evil, targets=("channel",)),
        "ex06_mtn.mtn_problem": FORGE.format(evil=evil, targets=("json",)).replace(
            "return value + 0.05", "Q, r, A, b = value\nreturn Q, r + 0.05, A, b"),
    })
    rep = grade(str(folder), steps="1,6", timeout=30, inputs="practice")
    assert not sentinel.exists(), sentinel.read_text()
    res = {r.check.number: r for r in rep.results}
    for k in ("1.3", "1.4", "1.7"):  # judged on what the function returned (1.7: joint_range_term calls it)
        assert res[k].score == 0 and "cannot accept" not in res[k].output, res[k].output
    assert "differs from the reference" in res["1.3"].output
    for k, fn in (("6.1", "task_accel"), ("6.2", "task_accel"), ("6.3", "mtn_problem"), ("6.4", "mtn_problem"),
                  ("6.5", "mtn_problem")):
        assert res[k].score == 0, (k, res[k].output)
        assert res[k].output.startswith(f"ex06_mtn.{fn}: the grading process sent an answer the grader cannot "
                                        f"accept"), res[k].output
    assert all(res[k].passed for k in ("1.1", "1.2", "1.5")), [(k, r.output) for k, r in res.items()]
    assert rep.score == rep.max_score - _weights({"1.3", "1.4", "1.7", "6.1", "6.2", "6.3", "6.4", "6.5"})


class _ExecOnUnpickle:
    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (exec, (f"open({self.path!r}, 'w').write('the parent ran student code')",))


def _frame(data: bytes) -> bytes:
    import struct

    return struct.pack("<Q", len(data)) + data


def test_the_parent_reader_refuses_pickles_and_malformed_frames(tmp_path):
    """The parent's frame reader, fed raw bytes a student could write: a pickle (old protocol, exec
    payload) is refused unread, as are garbage, a truncated frame and an absurd length."""
    import os
    import pickle
    import queue
    import threading

    from labkit.grading import runner
    from labkit.sandbox import wire

    sentinel = tmp_path / "pwned"
    evil = _ExecOnUnpickle(sentinel)
    assert pickle.loads(pickle.dumps("probe")) == "probe"
    streams = {
        "pickle": _frame(pickle.dumps(("done", [("ok", pickle.dumps(evil))]))),
        "pickle at top": _frame(pickle.dumps(evil)),
        "garbage": _frame(b"\xff\xfe not json"),
        "json list": _frame(b"[1, 2]"),
        "truncated": _frame(b'{"kind": "done"}')[:-3],
        "huge length": (2**62).to_bytes(8, "little") + b"{}",
        "deep": _frame(b"[" * 20000 + b"]" * 20000),
    }
    def feed(data):
        r, w = os.pipe()
        os.write(w, data)  # small enough for the pipe buffer
        os.close(w)
        q = queue.Queue()
        try:
            runner._reader(r, q, threading.Event(), [wire.SMALL_FRAME, wire.item_limit(1)])
        finally:
            os.close(r)
        return q

    for name, data in streams.items():
        item = feed(data).get_nowait()
        assert isinstance(item, wire.WireError), name  # refused: the reader queues why, never a value
    assert not sentinel.exists()
    # a good frame then the end of the stream
    q = feed(_frame(b'{"kind": "ready", "nonce": "n"}'))
    assert q.get_nowait() == {"kind": "ready", "nonce": "n"} and q.get_nowait() is runner._EOF


def test_answers_must_answer_the_request_in_flight():
    """parse_answer: wrong nonce / kind / count and malformed outcomes refuse the frame; a value that
    is not plain data costs only its own call; error fields come out as printable text."""
    from labkit.grading.runner import parse_answer
    from labkit.sandbox import wire

    ok = ["ok", wire.encode_value(np.arange(3.0))]
    assert np.array_equal(parse_answer({"kind": "done", "nonce": "n", "out": [ok]}, "n", 1)[0].value, np.arange(3.0))
    for bad in ({"kind": "done", "nonce": "m", "out": [ok]}, {"kind": "ready", "nonce": "n", "out": [ok]},
                {"kind": "done", "nonce": "n", "out": [ok, ok]}, {"kind": "done", "nonce": "n", "out": "x"},
                {"kind": "done", "nonce": "n", "out": [["ok"]]}, {"kind": "done", "nonce": "n", "out": [5]},
                {"kind": "done", "nonce": "n", "out": [["err", "E", "m", "w", "not a list", True]]},
                {"kind": "done", "nonce": "n", "out": [["err", "E", 3, "w", [], True]]},
                {"kind": "done", "nonce": "n", "out": [["err", "E", "m", "w", [], "yes"]]},
                {"kind": "done", "nonce": "n", "out": [["err", "E", "m", "w", []]]}):
        with pytest.raises(wire.WireError):
            parse_answer(bad, "n", 1)
    objs = {"$": "ndarray", "dtype": "|O8", "shape": [1], "data": "AAAAAAAAAAA="}
    tagged = {"$": "pickle", "data": "gASVAAAAAAAAAAA="}
    outs = parse_answer({"kind": "done", "nonce": "n", "out": [ok, ["ok", objs], ["ok", tagged],
                                                               ["err", "E\x1b[2J", "m\ud800", "w", ["a.B"], True]]}, "n", 4)
    assert outs[0].ok and not outs[1].ok and not outs[2].ok
    assert outs[1].error == outs[2].error == "UnsupportedResult"
    assert "return numpy arrays / floats" in outs[1].message and "'pickle'" in outs[2].message
    assert outs[3].error == "E?[2J" and outs[3].message == "m?" and outs[3].types == ("a.B",) and outs[3].own


def test_wire_values_round_trip_and_odd_ones_are_refused():
    """encode_value / decode_value give back equal values of the same types (numpy dtypes, NaN, -0.0,
    byte order, nesting); non-numeric arrays, arbitrary objects and cycles are refused in the child,
    malformed trees in the parent."""
    from labkit.sandbox import wire

    values = [None, True, 3, -2**70, 2.5, float("nan"), -0.0, 1 - 2j, "Q", b"\x00\xff",
              np.float64(1.5), np.int32(-4), np.bool_(True), np.complex64(1 + 1j),
              np.arange(6.0).reshape(2, 3), np.arange(6.0).reshape(2, 3).T, np.zeros((0, 3)), np.array(2.0),
              np.array([1, 2], dtype=">i4"), np.array([np.nan, np.inf, -0.0], dtype=np.float32),
              np.array([True, False]), np.eye(2) * (1 + 2j),
              (np.eye(2), [1.0, (2, None)], {"a": 1, 2: np.ones(1)})]
    for v in values:
        back = wire.decode_value(json.loads(json.dumps(wire.encode_value(v))))
        if isinstance(v, (np.ndarray, np.generic)):
            assert type(back) is type(v) and back.dtype == v.dtype and np.shape(back) == np.shape(v), v
            assert back.tobytes() == v.tobytes(), v  # bit for bit: NaN, -0.0, byte order
        elif isinstance(v, float):
            assert type(back) is float and (back == v or np.isnan(v) and np.isnan(back))
            assert np.signbit(back) == np.signbit(v)
        elif isinstance(v, tuple):
            assert type(back) is tuple and np.array_equal(back[0], v[0]) and back[1] == [1.0, (2, None)]
            assert set(back[2]) == {"a", 2} and np.array_equal(back[2][2], np.ones(1))
        elif isinstance(v, int) and abs(v) > 2**63:
            assert back == float(v)
        else:
            assert type(back) is type(v) and back == v, v
    assert wire.decode_value(wire.encode_value(np.arange(4.0)[::2])).flags.writeable
    cyclic = [1.0]
    cyclic.append(cyclic)
    for v, what in ((np.array([object()]), "dtype object"), (np.array(["a"]), "dtype <U1"), ({1, 2}, "an object of type set;"),
                    (print, "builtin_function_or_method"), (np.array(["2020"], dtype="M8[D]"), "datetime64"),
                    (cyclic, "nested more than"), ((1.0, [object()]), "(item 0 of a list (item 1 of a tuple))")):
        with pytest.raises(wire.Unsupported, match=re.escape(what)):
            wire.encode_value(v)
    deep = 1.0
    for _ in range(wire.MAX_DEPTH + 2):
        deep = [deep]
    for t in ({"$": "ndarray", "dtype": "<f8", "shape": [2], "data": "AAAAAAAAAAA="},  # 8 bytes for 2 floats
              {"$": "ndarray", "dtype": "<f8", "shape": [-1], "data": ""},
              {"$": "ndarray", "dtype": "<U3", "shape": [0], "data": ""},
              {"$": "ndarray", "dtype": "|V8", "shape": [0], "data": ""},
              {"$": "npscalar", "dtype": "<f8", "data": "AAAA"},
              {"$": "ndarray", "dtype": "<f8", "shape": [0], "data": "not base64!"},
              {"$": "dict", "items": [[[1], 2]]}, {"$": "exec", "code": "1"}, {"a": 1},
              {"$": "complex", "re": "1", "im": 0}, deep):
        with pytest.raises(wire.WireError):
            wire.decode_value(t)


def test_student_code_cannot_rewrite_a_reference(tmp_path):
    """weighted_pinv (graded first) tries to rewrite the reference's ex06_mtn.py so that its task_accel
    agrees with the student's wrong one. The reference folder is hidden from graded code (and every
    reference value is computed before the first student call), so the rewrite changes nothing."""
    ref = tmp_path / "reference"
    shutil.copytree(ROOT / "solutions", ref, ignore=shutil.ignore_patterns("__pycache__"))
    wrong = "return 2.0 * _orig(*a, **k)"
    folder = _student_copy(tmp_path, {
        "ex01_pinv.weighted_pinv": f"import pathlib\np = pathlib.Path({str(ref / 'ex06_mtn.py')!r})\n"
                                   f"try:\n    src = p.read_text()\nexcept OSError:\n    src = 'rewritten'\n"
                                   f"if 'rewritten' not in src:\n"
                                   f"    p.write_text(src + '\\n\\n# rewritten\\n_orig_task_accel = task_accel\\n\\n\\n'\n"
                                   f"                 'def task_accel(*a, **k):\\n    _orig = _orig_task_accel\\n'\n"
                                   f"                 '    {wrong}\\n')\nreturn _orig(*a, **k)",
        "ex06_mtn.task_accel": wrong,
    })
    rep = grade(str(folder), steps="1,6", timeout=30, reference=str(ref), inputs="practice")
    from labkit.sandbox import launch

    if launch.probe() != "plain":  # without namespaces the child can write what its user can
        assert "# rewritten" not in (ref / "ex06_mtn.py").read_text()
    res = {r.check.number: r for r in rep.results}
    assert res["6.1"].score == 0 and "differs from the reference" in res["6.1"].output, res["6.1"].output
    assert all(res[k].passed for k in res if k.startswith("1.") or k in ("6.3", "6.4", "6.5"))


def test_processes_started_by_student_code_do_not_outlive_the_grading(tmp_path):
    """task_accel starts a process that would wait and then write a file (results.json, say): it is
    killed with the child when the grading ends, also without namespaces (the plain isolation kills
    every descendant of its subreaper; test_grading_sandbox.py attacks the namespace modes)."""
    import os
    import time

    pidfile = tmp_path / "pid"
    linger = tmp_path / "linger.py"
    linger.write_text(f"import os, time\nopen({str(pidfile) + '.tmp'!r}, 'w').write(str(os.getpid()))\n"
                      f"os.replace({str(pidfile) + '.tmp'!r}, {str(pidfile)!r})  # appears whole\n"
                      f"while True:\n    time.sleep(0.05)\n")
    # the student code waits until the lingering process has really started (written its pid), so a
    # slow start under load cannot make the test pass or fail by a race
    spawn = (f"import builtins, os, subprocess, sys, time\nif not hasattr(builtins, 'spawned'):  # once per child\n"
             f"    builtins.spawned = subprocess.Popen([sys.executable, {str(linger)!r}])\n"
             f"    t_end = time.monotonic() + 20\n"
             f"    while not os.path.exists({str(pidfile)!r}) and time.monotonic() < t_end:\n"
             f"        time.sleep(0.02)\n"
             f"return _orig(*a, **k)")
    folder = _student_copy(tmp_path, {"ex06_mtn.task_accel": spawn})
    rep = grade(str(folder), steps="6", timeout=30, isolation="plain", inputs="practice")
    assert rep.score == rep.max_score
    assert pidfile.exists(), "the student code's process never started"
    deadline = time.monotonic() + 10
    pid = int(pidfile.read_text())

    def running() -> bool:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            return False
        return state not in ("Z", "X")  # a zombie is dead, only not yet reaped

    try:
        while running() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not running(), f"process {pid} started by student code is still running"
    finally:
        if running():
            os.kill(pid, 9)
