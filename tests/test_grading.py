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
        assert re.fullmatch(r"passed \((max relative error [0-9.e+-]+|raised \w+Error on all \d+ inputs)\)",
                            r.output), r.output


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


# checks a broken body never reaches: on singular / malformed problems the reference raises before
# the answer is sliced, so the wrong-shape lq_solve still raises the promised errors
UNREACHED = {"ex05_lq.lq_solve": {"5.4", "5.5"}}


def test_broken_functions_lose_exactly_their_checks(tmp_path, solutions_report):
    folder = _student_copy(tmp_path, BROKEN)
    rep = grade(str(folder), timeout=3.0)
    assert len(rep.results) == len(all_checks())
    for r in rep.results:
        hit = [f for f in r.check.functions if f in BROKEN and r.check.number not in UNREACHED.get(f, ())]
        if hit:
            assert r.score == 0, (r.check.number, r.output)
            assert re.search(EXPECT[hit[0]], r.output), (r.check.number, r.output)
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
    assert rep.score == 0 and len(rep.results) == sum(c.step in ("ex01_pinv", "ex02_pgv") for c in all_checks())
    assert all("my __init__ is broken" in r.output for r in rep.results)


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
    """Right answers on regular input but no SingularityError / InputError: exactly the error checks fail."""
    folder = _student_copy(tmp_path, {"ex01_pinv.weighted_pinv": NAIVE_PINV, "ex05_lq.lq_solve": NAIVE_LQ})
    rep = grade(str(folder), steps="1,5", timeout=30)
    res = {r.check.number: r for r in rep.results}
    assert all(res[k].passed for k in ("1.1", "1.2", "1.3", "1.4", "5.1", "5.2", "5.3")), \
        [(k, r.output) for k, r in res.items() if not r.passed]
    for k, err in (("1.5", "SingularityError"), ("1.6", "InputError"), ("5.4", "SingularityError"),
                   ("5.5", "InputError")):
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
    assert "raised SingularityError" in res["1.6"].output or "is not labkit.errors.InputError" in res["1.6"].output
    assert res["5.4"].passed and res["5.5"].passed and res["1.1"].passed


def test_child_reports_exception_types():
    """The child sends class names (module.qualname of the class and its bases), not exception objects."""
    from labkit.grading.runner import Worker
    from labkit.robots import load

    J = load("planar3r").J(np.array([0.7, 0.0, 0.0]))  # stretched: rank 1
    w = Worker("solutions", grading.package_folder("solutions"))
    try:
        sing, bad, ok = w.run([("ex01_pinv.weighted_pinv", (J,), {}),
                               ("ex01_pinv.weighted_pinv", (J,), {"W": np.eye(2)}),
                               ("ex01_pinv.weighted_pinv", (np.eye(2, 3),), {})], timeout=30)
    finally:
        w.stop()
    assert not sing.ok and sing.error == "SingularityError"
    assert sing.types[:2] == ("labkit.errors.SingularityError", "labkit.errors.LabkitError")
    assert "lost row rank" in sing.message and sing.where.startswith("ex01_pinv.py:")
    assert "labkit.errors.InputError" in bad.types and "builtins.ValueError" in bad.types
    assert ok.ok and ok.types == () and ok.value.shape == (3, 2)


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
    rep = grade(str(folder), steps="8", timeout=30)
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
    rep = grade(str(folder), steps="8,9", timeout=30)
    assert rep.score == rep.max_score, [(r.check.number, r.output) for r in rep.results if not r.passed]


# -- which code `--impl exercises` means ------------------------------------------------------------
def _exercises_modules():
    import sys

    return {k: v for k, v in sys.modules.items() if k == "exercises" or k.startswith("exercises.")}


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

    # and when the parent itself resolves 'exercises' to that folder, the child follows it
    saved = _exercises_modules()
    for k in saved:
        del sys.modules[k]
    monkeypatch.syspath_prepend(str(tmp_path))
    try:
        here = Path(impl.load("exercises").ex01_pinv.__file__).resolve().parent
        assert here == (tmp_path / "exercises").resolve()
        assert grading.package_folder("exercises") == str(here)
        rep = grade("exercises", steps="1", timeout=30)
        assert rep.score == rep.max_score
    finally:
        for k in _exercises_modules():
            del sys.modules[k]
        sys.modules.update(saved)


def test_grade_help_says_how_to_grade_your_own_folder(capsys):
    try:
        rc = main(["grade", "--help"])
    except SystemExit as e:
        rc = e.code
    assert rc == 0
    text = re.sub(r"[\s│]+", " ", capsys.readouterr().out)
    assert "--impl ./exercises" in text and "--impl PATH" in text
    assert "installed" in text
