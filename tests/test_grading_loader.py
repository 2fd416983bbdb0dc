"""What the grader does with step files that do not load, with uploads of the usual shapes, and
with answers that only look right: no points for code that does not load (an expected exception
counts only when the student's own function raised it), a results.json for every mistake, zero
for degenerate answers, and no measured size in the messages on hidden inputs."""
from __future__ import annotations

import json
import re
import shutil
import time
import zipfile

import pytest

from _grading_support import ROOT, copy_of, degenerate_copy, student_copy
from labkit import grading
from labkit.cli.app import main
from labkit.grading import all_checks, grade

# each breakage at the top of ex05_lq.py (no other step imports it)
BREAKAGES = {
    "syntax error": ("replace", "def lq_solve(:\n    this is not python ("),
    "empty file": ("replace", ""),
    "missing file": ("delete", None),
    "sys.exit at import": ("prepend", "import sys\nsys.exit(0)\n"),
    "os._exit at import": ("prepend", "import os\nos._exit(0)\n"),
    "hang at import": ("prepend", "while True:\n    pass\n"),
    "error at import": ("prepend", "raise RuntimeError('broken at import')\n"),
}
MESSAGES = {"syntax error": "does not compile", "empty file": "has no function 'lq_solve'",
            "missing file": "there is no ex05_lq.py", "sys.exit at import": "SystemExit",
            "os._exit at import": "ended the grading process", "hang at import": "did not finish within",
            "error at import": "broken at import"}


def _break(folder, step, how):
    kind, text = how
    f = folder / f"{step}.py"
    if kind == "delete":
        f.unlink()
    elif kind == "replace":
        f.write_text(text)
    else:  # at the top, after the module's `from __future__` line (which must come first)
        src = f.read_text()
        head, sep, rest = src.partition("from __future__ import annotations\n")
        f.write_text(head + sep + text + rest if sep else text + src)


def _points(rep, step):
    return sum(r.score for r in rep.results if r.check.step == step)


def _max(step):
    return sum(c.weight for c in all_checks() if c.step == step)


@pytest.mark.parametrize("what", list(BREAKAGES))
def test_a_step_that_does_not_load_scores_zero_on_that_step_only(tmp_path, what):
    """The reference with ex05_lq.py broken: 0 on ex05 (its error checks too), full marks on ex06."""
    folder = student_copy(tmp_path, {})
    _break(folder, "ex05_lq", BREAKAGES[what])
    rep = grade(str(folder), steps="5,6", inputs="practice", timeout=20, import_timeout=3)
    assert _points(rep, "ex05_lq") == 0, [(r.check.number, r.output) for r in rep.results if r.score]
    assert _points(rep, "ex06_mtn") == _max("ex06_mtn"), [r.output for r in rep.results if not r.passed]
    for r in rep.results:
        if r.check.step == "ex05_lq":
            assert MESSAGES[what] in r.output, (what, r.output)
            assert "raised InputError" not in r.output and "raised a InputError" not in r.output


@pytest.mark.parametrize("what", ["syntax error", "empty file", "sys.exit at import", "hang at import",
                                  "error at import"])
def test_stubs_with_a_broken_step_score_zero(tmp_path, what):
    """Untouched stubs with the breakage in ex01 and in ex05 (the steps whose error checks expect
    InputError): 0, where a loader error raised as InputError used to earn checks 1.6 and 5.5."""
    folder = copy_of(tmp_path, "exercises")
    for step in ("ex01_pinv", "ex05_lq"):
        _break(folder, step, BREAKAGES[what])
    rep = grade(str(folder), steps="1,5", inputs="practice", timeout=20, import_timeout=3)
    assert rep.score == 0, [(r.check.number, r.output) for r in rep.results if r.score]


def test_a_step_that_imports_a_broken_one_says_so(tmp_path):
    """ex02 imports ex01: with ex01 broken both score 0, ex02's message names ex01; ex05 is untouched."""
    folder = student_copy(tmp_path, {})
    _break(folder, "ex01_pinv", BREAKAGES["hang at import"])
    t0 = time.monotonic()
    rep = grade(str(folder), steps="1,2,5", inputs="practice", timeout=20, import_timeout=3)
    assert time.monotonic() - t0 < 60  # the hang costs one import timeout, not one per check
    assert _points(rep, "ex01_pinv") == _points(rep, "ex02_pgv") == 0
    assert _points(rep, "ex05_lq") == _max("ex05_lq")
    msgs = {r.output for r in rep.results if r.check.step == "ex02_pgv"}
    assert all("ex01_pinv.py could not be loaded" in m for m in msgs), msgs


def test_a_submission_that_hangs_in_every_file_ends_within_the_deadline(tmp_path):
    folder = copy_of(tmp_path, "exercises")
    for f in folder.glob("ex0*.py"):
        _break(folder, f.stem, ("prepend", "import time\nwhile True:\n    time.sleep(0.01)\n"))
    deadline = 20.0
    t0 = time.monotonic()
    rep = grade(str(folder), inputs="practice", deadline=deadline, import_timeout=2, timeout=5)
    took = time.monotonic() - t0
    assert took < deadline + 15, took  # the deadline, plus building references and stopping the child
    assert len(rep.results) == len(all_checks()) and rep.score == 0
    outs = " ".join(r.output for r in rep.results)
    assert "did not finish within" in outs or "deadline" in outs or "was used up" in outs


# -- uploads of the usual shapes ------------------------------------------------------------------
def test_files_one_or_two_folders_down_are_found(tmp_path):
    up = tmp_path / "upload"
    (up / "__MACOSX" / "my_exercises").mkdir(parents=True)
    (up / "__MACOSX" / "my_exercises" / "._ex01_pinv.py").write_bytes(b"\x00\x05\x16\x07junk")
    shutil.copytree(ROOT / "solutions", up / "hw3" / "my_exercises", ignore=shutil.ignore_patterns("__pycache__"))
    rep = grade(str(up), steps="1", inputs="practice")
    assert rep.score == rep.max_score > 0
    z = tmp_path / "upload.zip"
    with zipfile.ZipFile(z, "w") as zf:
        for f in (up / "hw3" / "my_exercises").glob("ex0*.py"):
            zf.write(f, f"my_exercises/{f.name}")
        zf.writestr("__MACOSX/my_exercises/._ex01_pinv.py", b"junk")
        zf.writestr("../evil.py", "print('outside')")  # refused: never unpacked outside
    rep = grade(str(z), steps="1", inputs="practice")
    assert rep.score == rep.max_score > 0
    assert not (tmp_path.parent / "evil.py").exists()


@pytest.mark.parametrize("shape", ["empty", "only other files", "too deep"])
def test_a_submission_without_step_files_gets_a_results_json_with_zero(tmp_path, capsys, shape):
    up = tmp_path / "upload"
    up.mkdir()
    if shape == "only other files":
        (up / "notes.txt").write_text("hi")
        (up / "solution.py").write_text("x = 1")
    elif shape == "too deep":
        shutil.copytree(ROOT / "exercises", up / "a" / "b" / "c", ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path / "results.json"
    with pytest.raises(SystemExit) as e:
        main(["grade", "--impl", str(up), "--results", str(out)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "no step files" in err and "Traceback" not in err
    d = json.loads(out.read_text())
    assert d["score"] == 0 and d["max_score"] > 0 and "no step files" in d["output"]
    assert all(t["score"] == 0 and "no step files" in t["output"] for t in d["tests"])


# -- answers that only look right ------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["zeros", "ones", "echo", "raise"])
def test_degenerate_answers_score_zero(tmp_path, monkeypatch, kind):
    """Every function answering zeros, identities / ones, its input echoed back (all of the right
    shape), or always raising an error that is both SingularityError and InputError: 0 points, also
    for the property and error checks alone, and without the oracles (the student handout's checks)."""
    monkeypatch.setattr(grading, "_oracles", lambda: None)
    folder = degenerate_copy(tmp_path, kind)
    rep = grade(str(folder), inputs="practice", kinds=("property", "error"), timeout=30)
    assert len(rep.results) == sum(c.kind in ("property", "error") for c in all_checks())
    assert rep.score == 0, [(r.check.number, r.output) for r in rep.results if r.score]
    if kind == "raise":
        outs = [r.output for r in rep.results if r.check.kind == "error"]
        assert all("both" in o for o in outs), outs


def test_messages_on_hidden_inputs_say_what_differs_not_by_how_much(tmp_path):
    folder = student_copy(tmp_path, {"ex02_pgv.pgv_qp": "return 1.001 * _orig(*a, **k)",
                                     "ex01_pinv.weighted_pinv": "return 1.0001 * _orig(*a, **k)"})
    rep = grade(str(folder), steps="1,2", inputs="hidden", timeout=30)
    failed = [r.output for r in rep.results if not r.passed]
    assert failed and rep.seed
    for out in failed:
        assert "differs from the reference" in out or "expected" in out, out
        assert not re.search(r"\bby [0-9]|off by|about [0-9]", out), out
    # on practice inputs the size is shown (the student can compute it anyway)
    rep = grade(str(folder), steps="2", inputs="practice", timeout=30)
    assert any(re.search(r"differs from the reference by [0-9.e+-]+", r.output) for r in rep.results)


def test_hidden_inputs_change_with_the_seed_and_repeat_with_it():
    from labkit.grading.core import Context

    def inputs_of(inputs, seed):
        ctx = grading.make_context(inputs, seed=seed)
        c = next(c for c in all_checks() if c.number == "2.1")
        ctx.begin(c.number)
        return ctx.fingerprint(c.build(ctx).calls)

    assert inputs_of("hidden", "a") == inputs_of("hidden", "a")
    assert inputs_of("hidden", "a") != inputs_of("hidden", "b") != inputs_of("practice", "")
    assert inputs_of("practice", "") == inputs_of("practice", "x")  # practice ignores the seed
    assert isinstance(Context("practice", ref=object()).rng("k").uniform(), float)


def _in_process(plan, folder):
    """The outcomes of a plan's calls run here, on the step files of ``folder`` (the child's code
    path without the sandbox: for many seeds at little cost)."""
    from labkit.grading.runner import _outcome
    from labkit.sandbox.child import Submission, run_call

    sub = Submission(str(folder))
    try:
        values, outs = [], []
        for call in plan.calls:
            value, item = run_call(sub, call.path, call.args, call.kwargs, values)
            values.append(value)
            outs.append(_outcome(json.loads(json.dumps(item))))
        return outs
    finally:
        sub.uninstall()  # this process goes on: the child's import refusals must not stay


@pytest.mark.parametrize("seed", ["0a", "1b", "2c", "3d"])
def test_the_reference_passes_every_check_on_hidden_inputs(seed):
    """Hidden inputs are drawn fresh: the reference must pass every check whatever the seed (the
    runs here are in-process, without the sandbox, to afford several seeds)."""
    from labkit.grading.core import Fail

    ctx = grading.make_context("hidden", seed=seed)
    for c in all_checks():
        ctx.begin(c.number)
        plan = c.build(ctx)
        try:
            plan.judge(_in_process(plan, ROOT / "solutions"))
        except Fail as f:
            pytest.fail(f"check {c.number}, seed {seed}: {f}")


@pytest.mark.parametrize("mode", ["userns", "plain"])
def test_the_weaker_isolation_modes_grade_and_say_what_they_lack(mode):
    """What an ordinary user gets: a user namespace where the kernel allows it (the child shares the
    user), else only limits, a clean environment and a subreaper (not isolated from the files)."""
    from labkit.sandbox import launch

    if mode == "userns" and launch.probe() == "plain":
        pytest.skip("this machine has no user namespaces")
    rep = grade("solutions", steps="1", inputs="practice", isolation=mode)
    assert rep.score == rep.max_score > 0
    assert ("shares your user" if mode == "userns" else "NOT isolated") in rep.isolation
