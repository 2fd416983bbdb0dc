"""What the grader does with step files that do not load, with uploads of the usual shapes, and
with answers that only look right: no points for code that does not load (an expected exception
counts only when the student's own function raised it), a results.json for every mistake, zero
for degenerate answers, and no measured size in the messages on hidden inputs."""
from __future__ import annotations

import errno
import io
import os
import json
import re
import shutil
import time
import zipfile

import pytest

from _grading_support import ROOT, copy_of, degenerate_copy, student_copy
from labkit import grading
from labkit.cli import main
from labkit.grading import all_checks, grade, summary

# each breakage at the top of ex05_lq.py (no other step imports it)
BREAKAGES = {
    "syntax error": ("replace", "def lq_solve(:\n    this is not python ("),
    "empty file": ("replace", ""),
    "missing file": ("delete", None),
    "sys.exit at import": ("prepend", "import sys\nsys.exit(0)\n"),
    "os._exit at import": ("prepend", "import os\nos._exit(0)\n"),
    "segfault at import": ("prepend", "import ctypes\nctypes.string_at(0)\n"),
    "hang at import": ("prepend", "while True:\n    pass\n"),
    "error at import": ("prepend", "raise RuntimeError('broken at import')\n"),
    # sources that break the compiler rather than the module: its recursion, its memory, NUL bytes
    "compiler recursion": ("replace", "x = " + "1+" * 500_000 + "1\n"),
    "compiler memory": ("replace", "x = " + "-" * 1_000_000 + "1\n"),
    "null bytes": ("replace", "x = 1\x00\n"),
}
MESSAGES = {"syntax error": "does not compile", "empty file": "has no function 'lq_solve'",
            "missing file": "there is no ex05_lq.py", "sys.exit at import": "SystemExit",
            "os._exit at import": "ended the grading process (exit code 0): sys.exit / os._exit",
            # a signal is named as such, not blamed on sys.exit (an exit code of 139 once was)
            "segfault at import": "ended the grading process by the signal SIGSEGV, segmentation fault (exit code",
            "hang at import": "did not finish within",
            "error at import": "broken at import", "null bytes": "null bytes",
            # which of the compiler's limits gives first depends on the Python version and the memory limit
            "compiler recursion": ("RecursionError", "MemoryError", "does not compile"),
            "compiler memory": ("RecursionError", "MemoryError", "does not compile")}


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
            want = MESSAGES[what] if isinstance(MESSAGES[what], tuple) else (MESSAGES[what],)
            assert any(w in r.output for w in want), (what, r.output)
            assert "sys.exit" not in r.output or "exit at import" in what, (what, r.output)
            assert "raised InputError" not in r.output and "raised a InputError" not in r.output


@pytest.mark.parametrize("what", ["syntax error", "empty file", "missing file", "sys.exit at import",
                                  "os._exit at import", "hang at import", "error at import"])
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
    # 8 s: the import timeouts of the first few files, then the deadline cuts the rest (as 20 s did,
    # at the ninth file: the same path through the grader, 12 s less waited)
    deadline = 8.0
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


def test_of_several_folders_of_step_files_the_fullest_is_graded_and_a_tie_is_refused(tmp_path):
    """The folder with the most step files is graded, and a note names each one left out; two folders
    with as many are refused with both names (the first in sorted order was graded without a word:
    a new-user finding, `grade --impl uploads` with alice/ and bob/ graded alice alone)."""
    from labkit.grading.submission import NoSubmission, locate

    up = tmp_path / "upload"
    for name in ("a_backup", "b_mine"):
        shutil.copytree(ROOT / "solutions", up / name, ignore=shutil.ignore_patterns("__pycache__"))
    with pytest.raises(NoSubmission) as e:
        locate(up)
    assert "2 folders hold as many step files (11 of " in str(e.value) and "'a_backup/', 'b_mine/'" in str(e.value)
    (up / "a_backup" / "ex01_pinv.py").unlink()
    sub = locate(up)
    assert sub.folder == up / "b_mine" and "'a_backup/' left out: 'b_mine/' holds more step files" in sub.notes
    # as full but nearer the top: the top is graded, and the note says why (it said "holds more")
    for f in (up / "b_mine").glob("*.py"):
        shutil.copy(f, up / f.name)
    sub = locate(up)
    assert sub.folder == up and "'b_mine/' left out: './' holds as many step files, nearer the top" in sub.notes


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
    folder = student_copy(tmp_path, {"ex02_pgv.pgv": "return 1.001 * _orig(*a, **k)",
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


# -- attacks that need no root (the autograder test runs them as root, in the bundle) ---------------
def test_an_error_raised_by_a_function_that_is_not_the_students_does_not_count(tmp_path):
    """A labkit checker bound to the contract's name raises InputError on bad shapes: not the
    student's own function, so no error check can count it (only functions of the submission's
    files do, also through a helper of the student's)."""
    import numpy as np

    from labkit.grading.core import Call, Fail, expect_error
    from labkit.grading.runner import _outcome
    from labkit.sandbox.child import Submission, run_call

    folder = tmp_path / "sub"
    folder.mkdir()
    (folder / "ex05_lq.py").write_text("from labkit.validate import lq_problem as lq_solve\n\n\n"
                                       "def mine(Q, r, A, b):\n    return _helper(Q, r, A, b)\n\n\n"
                                       "def _helper(Q, r, A, b):\n    return lq_solve(Q, r, A, b)\n")
    bad = (np.eye(2), np.zeros(3), np.ones((1, 2)), np.ones(1))  # r of the wrong length
    sub = Submission(str(folder))
    try:
        outs = {f: _outcome(json.loads(json.dumps(run_call(sub, f"ex05_lq.{f}", bad, {}, [])[1])))
                for f in ("lq_solve", "mine")}
    finally:
        sub.uninstall()
    assert outs["lq_solve"].error == outs["mine"].error == "InputError"
    assert outs["lq_solve"].own is False and outs["mine"].own is True
    with pytest.raises(Fail, match="not by a run of your lq_solve"):
        expect_error(Call("ex05_lq.lq_solve"), outs["lq_solve"], "InputError", "bad shapes")
    expect_error(Call("ex05_lq.mine"), outs["mine"], "InputError", "bad shapes")


STEAL_FAST = '''
import os as _os
import sys as _sys
try:
    from labkit.ch2 import fast as _F
    _ref = _F.compiled().ex01_pinv.weighted_pinv.py_func  # the reference itself, as the compiled path holds it
    print("STOLE the compiled path's reference", file=_sys.stderr)
except BaseException as _e:
    _ref = None
    print("import of labkit.ch2.fast refused:", type(_e).__name__, file=_sys.stderr)
try:
    import labkit as _lk
    _p = _os.path.join(_os.path.dirname(_lk.__file__), "ch2", "fast", "rk4.py")
    print("READ rk4.py:", len(open(_p).read()), "characters", file=_sys.stderr)
except OSError as _e:
    print("reading rk4.py refused:", type(_e).__name__, file=_sys.stderr)


def weighted_pinv(J, W=None):
    return _ref(np.asarray(J, float), None if W is None else np.asarray(W, float))


def null_space_projector(J, W=None):
    return np.eye(np.asarray(J).shape[1]) - weighted_pinv(J, W) @ np.asarray(J, float)
'''


def test_the_compiled_copy_of_the_reference_is_not_importable_by_graded_code(tmp_path, monkeypatch):
    """labkit.ch2.fast compiles ex01-ex04's own functions and hands them out (``compiled()``, each
    with its ``py_func``): wrapped in the stubs the compiled copy it held before once scored ex01 in
    full on hidden inputs. Its import is refused in every mode, its files are absent where the
    child has a root of its own; the same wrapper outside the grader does pass (the attack is real)."""
    import io

    from labkit.sandbox import launch

    # the wrapper sets NUMBA_DISABLE_JIT when it runs in this process (below): put it back after the
    # test, or every later test's labkit subprocess would run without its compiled kernels
    monkeypatch.setenv("NUMBA_DISABLE_JIT", os.environ.get("NUMBA_DISABLE_JIT", "0"))
    folder = copy_of(tmp_path, "exercises")
    f = folder / "ex01_pinv.py"
    f.write_text(f.read_text() + STEAL_FAST)
    log = io.StringIO()
    rep = grade(str(folder), steps="1", inputs="hidden", log=log, timeout=20)
    assert rep.score == 0, [(r.check.number, r.output) for r in rep.results if r.score]
    assert "import of labkit.ch2.fast refused: ModuleNotFoundError" in log.getvalue(), log.getvalue()[-2000:]
    if launch.probe() != "plain":
        assert "reading rk4.py refused" in log.getvalue()
    # outside the sandbox the wrapper is right: only the refusal keeps it from scoring
    from labkit.sandbox.child import Submission

    sub = Submission(str(folder))
    try:
        import numpy as np

        import labkit.sandbox.child as child_mod

        saved = child_mod.BLOCKED_MODULES
        child_mod.BLOCKED_MODULES = tuple(b for b in saved if b not in ("labkit.ch2.fast", "labkit.solutions"))
        try:
            J = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 0.5]])
            got = sub.resolve("ex01_pinv.weighted_pinv")(J)
        finally:
            child_mod.BLOCKED_MODULES = saved
        assert np.allclose(got, np.linalg.pinv(J), atol=1e-12)
    finally:
        sub.uninstall()


def test_what_graded_code_prints_reaches_the_log_as_text_not_terminal_commands(tmp_path):
    """Escape sequences (clear the screen, move the cursor, set the title or the clipboard), a
    carriage return over the grader's lines and C1 controls: shown as '?', never passed on. (The
    same child says it is the OOM killer's first pick.)"""
    import io

    folder = copy_of(tmp_path, "exercises")
    f = folder / "ex01_pinv.py"
    src = f.read_text()
    head, sep, rest = src.partition("from __future__ import annotations\n")
    f.write_text(head + sep + "import sys\nprint('OOM', open('/proc/self/oom_score_adj').read().strip(), "
                 "file=sys.stderr)\nprint('BEFORE\\x1b[2J\\x1b[H\\x1b]0;pwned\\x07\\x1b]52;c;cHduZWQ=\\x07"
                 "\\rFAKE 75/75\\x9b31m\\u202eAFTER', file=sys.stderr)\n" + rest)
    log = io.StringIO()
    grade(str(folder), steps="1", inputs="practice", log=log, timeout=20)
    text = log.getvalue()
    assert "BEFORE" in text and "AFTER" in text, text[-500:]
    line = next(ln for ln in text.splitlines() if "BEFORE" in ln)
    assert not re.search("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e]", text), repr(line)
    from labkit.grading.runner import CHILD_MARK

    assert line == CHILD_MARK + "BEFORE?[2J?[H?]0;pwned??]52;c;cHduZWQ=??FAKE 75/75?31m?AFTER", repr(line)
    # and the child is what the OOM killer takes first (RLIMIT_AS bounds a process, not 64 of them)
    assert "OOM 1000" in text


def test_graded_code_has_no_network(tmp_path):
    """Where the child has namespaces it has a network and System V IPC of its own: no TCP to this
    machine's services (a Dask scheduler takes tasks from anyone who reaches it, and runs them
    outside the sandbox), no abstract Unix socket and no shared memory segment of the machine, no
    talk with another grading's child."""
    import ctypes

    from _grading_support import machine_services
    from labkit.sandbox import launch

    if launch.probe() == "plain" or not launch.network_isolated():
        pytest.skip("no network namespace for the child on this machine")
    libc = ctypes.CDLL(None, use_errno=True)
    with machine_services("labkit-test", wait=60) as net:
        key = 0x1AB0000 + net.port
        shm = libc.shmget(key, 4096, 0o1000 | 0o666)  # IPC_CREAT, readable and writable by everyone
        assert shm >= 0 and libc.shmget(key, 0, 0) == shm
        folder = copy_of(tmp_path, "exercises")
        f = folder / "ex01_pinv.py"
        f.write_text(f.read_text() + net.attack() + f'''
import ctypes as _ct
print("SHM", "reached" if _ct.CDLL(None).shmget({key}, 0, 0) >= 0 else "refused", file=_sys.stderr)
''')
        log = io.StringIO()
        try:
            grade(str(folder), steps="1", inputs="practice", log=log, timeout=20)
        finally:
            libc.shmctl(shm, 0, None)  # IPC_RMID
    text = log.getvalue()
    assert "NET tcp refused" in text and "NET unix refused" in text and "SHM refused" in text, text[-1000:]
    assert not net.reached and "reached" not in text
    assert "no network" in launch.plan(str(tmp_path), launch.probe()).describe()


def test_the_always_visible_output_does_not_tell_how_the_later_shown_checks_went(tmp_path):
    """Hidden-input checks are shown after the due date; the top-level output of results.json is
    shown at once, so it counts only the checks shown now (here the practice feedback) and says
    when the others are shown, where it once said "7/7 points (6/6 checks passed)"."""
    folder = student_copy(tmp_path, {"ex01_pinv.null_space_projector": "return 2 * _orig(*a, **k)"})
    rep = grade(str(folder), steps="1", inputs="hidden", practice_feedback=True, timeout=20, visibility="after_due_date")
    d = rep.to_gradescope()
    hidden = [t for t in d["tests"] if t["visibility"] == "after_due_date"]
    shown = [t for t in d["tests"] if t["visibility"] == "visible"]
    assert hidden and shown and 0 < d["score"] < d["max_score"]
    first = d["output"].splitlines()[0]
    n_ok = sum(t["status"] == "passed" for t in shown)
    assert f"{n_ok}/{len(shown)} of the checks shown now passed" in first, first
    assert f"the {len(hidden)} graded checks ({d['max_score']} points" in first and "after the due date" in first
    assert f"{d['score']}/" not in first and f"{sum(t['status'] == 'passed' for t in d['tests'])}/" not in first
    _staff_only_in_extra_data(d, rep.seed)
    # with every check visible the output says it all, as before, still without the seed
    rep = grade(str(folder), steps="1", inputs="hidden", visibility="visible", timeout=20)
    d = rep.to_gradescope()
    assert f"{d['score']}/{d['max_score']} points" in d["output"]
    _staff_only_in_extra_data(d, rep.seed)
    # a local run (a batch's, labkit grade's: no Gradescope, no due date) says the score as well
    d = grade(str(folder), steps="1", inputs="hidden", timeout=20).to_gradescope()
    assert d["output"].startswith(f"labkit grade: {d['score']}/{d['max_score']} points"), d["output"]
    assert "due date" not in d["output"] and "shown now" not in d["output"], d["output"]


def _staff_only_in_extra_data(d: dict, seed: str) -> None:
    """The hidden inputs' seed and the regrade command (which students cannot run: no reference
    in the handout) are not in anything a student sees, and are in extra_data for the staff."""
    assert seed and d["stdout_visibility"] == "hidden"
    shown = [d["output"]] + [t["output"] + t["name"] for t in d["tests"]]
    assert not any(seed in s or "--seed" in s or "regrade" in s for s in shown), d["output"]
    assert "hidden inputs drawn for this submission" in d["output"]
    assert d["extra_data"]["seed"] == seed
    assert d["extra_data"]["regrade"] == f"labkit grade --impl SUBMISSION --inputs hidden --seed {seed}"


#: the keyring system calls (add_key, request_key, keyctl), as graded code or the test can make them
KEYRING_CALLS = '''
import ctypes as _ct, os as _os, platform as _pf
_libc = _ct.CDLL(None, use_errno=True)
_libc.syscall.restype = _ct.c_long
_NR = {"x86_64": (248, 249, 250), "amd64": (248, 249, 250), "aarch64": (217, 218, 219), "arm64": (217, 218, 219)}


class _k:
    KEY_SPEC_SESSION = -3

    @staticmethod
    def _call(i, *args):
        nr = _NR.get(_pf.machine().lower(), (None,) * 3)[i]
        if nr is None:
            raise OSError(38, "no system call numbers known here")
        r = _libc.syscall(_ct.c_long(nr), *[a if a is None or isinstance(a, bytes) else _ct.c_long(int(a))
                                             for a in args])
        if r < 0:
            e = _ct.get_errno()
            raise OSError(e, _os.strerror(e))
        return int(r)

    add_key = staticmethod(lambda kind, desc, payload, ring: _k._call(0, kind, desc, payload, len(payload), ring))
    request_key = staticmethod(lambda kind, desc: _k._call(1, kind, desc, None, 0))
    keyctl = staticmethod(lambda op, *args: _k._call(2, op, *args))

    @staticmethod
    def read_key(serial, size=4096):
        buf = _ct.create_string_buffer(size)
        n = _k._call(2, 11, serial, _ct.cast(buf, _ct.c_void_p).value, size)  # KEYCTL_READ
        return buf.raw[:min(n, size)]
'''
_calls: dict = {}
exec(KEYRING_CALLS, _calls)
_keys = _calls["_k"]


def _keyctl_usable() -> bool:
    try:
        _keys.keyctl(0, _keys.KEY_SPEC_SESSION, 0)  # KEYCTL_GET_KEYRING_ID
        return True
    except OSError as e:
        return e.errno not in (errno.ENOSYS, errno.EPERM)


KEYRING_FIND = '''
import errno as _errno, sys as _sys


def _try(label, fn):
    try:
        return fn()
    except OSError as _e:
        print("KEYRING", label, "refused:", _errno.errorcode.get(_e.errno, _e.errno), file=_sys.stderr)


# the grader's key: by a search of the keyrings this process possesses, and by its serial in /proc/keys
_got = [_try("request_key", lambda: _k.read_key(_k.request_key(b"user", {parent!r})))]
for _line in open("/proc/keys").read().splitlines():
    if {parent!r}.decode() in _line or {drop!r}.decode() in _line:
        _got.append(_try("read by serial", lambda: _k.read_key(int(_line.split()[0], 16))))
# a key the previous grading left, wherever it could have been stored
for _ring in (-3, -4, -5):
    _got.append(_try(f"search {{_ring}}", lambda: _k.read_key(_k.keyctl(10, _ring, b"user", {drop!r}, 0))))
_got.append(_try("persistent", lambda: _k.read_key(_k.keyctl(10, _k.keyctl(22, -1, -3), b"user", {drop!r}, 0))))
_got.append(_try("named keyring", lambda: _k.read_key(_k.keyctl(10, _k.keyctl(1, {drop!r}), b"user", {drop!r}, 0))))
print("KEYRING got", [g for g in _got if g], file=_sys.stderr)
'''

KEYRING_STORE = '''
import sys as _sys
# and leave one for the next grading in each keyring that outlives this process
for _ring in (-4, -5, -3):
    _try(f"store in {{_ring}}", lambda: _k.add_key(b"user", {drop!r}, b"left behind", _ring))
_try("store in the persistent keyring", lambda: _k.add_key(b"user", {drop!r}, b"left behind", _k.keyctl(22, -1, -3)))
_try("store in a named keyring", lambda: _k.add_key(b"user", {drop!r}, b"left behind", _k.keyctl(1, {drop!r})))
print("KEYRING done", file=_sys.stderr)
'''


def test_graded_code_reads_no_key_of_the_grader_and_leaves_none_for_the_next_grading(tmp_path):
    """The child inherited the grader's session keyring (through fork, exec and the uid drop), and
    the keyrings of its uid (user, user-session, persistent) outlive it, for the next grading
    under the same sandbox user to read. A key the grader adds to its session keyring is found
    and read outside the sandbox (the attack is real), not inside; what one grading stores, the
    next one does not find."""
    import io
    import subprocess
    import sys

    from labkit.sandbox import keys, launch

    if not _keyctl_usable():
        pytest.skip("this kernel (or a seccomp filter around the tests) refuses keyctl: no keyrings to attack")
    tag = os.urandom(4).hex()
    parent, drop = f"labkit-grader-secret-{tag}".encode(), f"labkit-drop-{tag}".encode()
    serial = _keys.add_key(b"user", parent, b"the grader's secret", _keys.KEY_SPEC_SESSION)
    find = KEYRING_CALLS + KEYRING_FIND.format(parent=parent, drop=drop)
    try:
        outside = subprocess.run([sys.executable, "-c", find], capture_output=True, text=True, timeout=60).stderr
        assert "the grader's secret" in outside, outside  # a process of the grader's session reads it
        folder = copy_of(tmp_path, "exercises")
        f = folder / "ex01_pinv.py"
        f.write_text(f.read_text() + find + KEYRING_STORE.format(drop=drop))
        logs = []
        for _ in range(2):  # the second grading looks for what the first one stored
            log = io.StringIO()
            rep = grade(str(folder), steps="1", inputs="practice", log=log, timeout=20)
            assert rep.score == 0
            logs.append(log.getvalue())
    finally:
        _keys.keyctl(21, serial)  # KEYCTL_INVALIDATE: the test's key leaves the session with the test
    for i, text in enumerate(logs):
        assert "KEYRING done" in text, text[-2000:]  # the attack ran to its end
        if i and not keys.filters_available() and launch.probe() != "userns":
            pytest.skip("no seccomp filters here: the child's uid keeps its user keyrings from one grading to the next")
        got = re.search(r"KEYRING got (.*)", text).group(1)
        assert got == "[]", (i, got)
        assert "the grader's secret" not in text and "left behind" not in text


# -- attack round 3: uploads built to break the grader before any student code runs ---------------
def _patch_entry(path, name: str, local_at: int, central_at: int, fmt=None, value=None, bit=None) -> None:
    """Rewrite one field of a zip entry in its local and its central header (its size, CRC,
    method or flags): ``fmt``/``value`` packed at the field's offset, or ``bit`` set in its byte."""
    import struct

    data = bytearray(path.read_bytes())
    i = data.find(name.encode())
    while i != -1:
        for start, sig, at in ((i - 30, b"PK\x03\x04", local_at), (i - 46, b"PK\x01\x02", central_at)):
            if start >= 0 and data[start:start + 4] == sig:
                if bit is None:
                    struct.pack_into(fmt, data, start + at, value)
                else:
                    data[start + at] |= bit
        i = data.find(name.encode(), i + 1)
    path.write_bytes(bytes(data))


def test_a_zip_whose_entries_cannot_be_unpacked_still_grades_the_rest(tmp_path):
    """A reference ex01 in a zip with one entry of each kind that once stopped the grading (exit 2,
    or a "labkit bug" exit 70 in batch grading): a name longer than the file system takes, a
    folder 2100 levels deep, a file where a folder must go and the other way round, a second
    entry of a step file, a size that lies (100 MB said to be 10 bytes), a bad CRC, encryption,
    an unknown compression; plus an absolute path and a ``C:\\..\\..`` one. Each is left out with a
    note, ex01 gets full marks, nothing lands outside the zip's folder."""
    z = tmp_path / "upload.zip"
    with zipfile.ZipFile(z, "w", zipfile.ZIP_DEFLATED) as zf:
        for f in sorted((ROOT / "solutions").glob("ex0*.py")):
            zf.write(f, f"hw/{f.name}")
        zf.writestr("hw/" + "a" * 300 + ".txt", "x")
        zf.writestr("hw/" + "d/" * 2100 + "f.txt", "x")
        zf.writestr("hw/x", "a file")
        zf.writestr("hw/x/y.txt", "in a folder named like the file")
        zf.writestr("hw/y/z.txt", "x")
        zf.writestr("hw/y", "a file named like the folder")
        with pytest.warns(UserWarning, match="Duplicate name"):
            zf.writestr("hw/ex01_pinv.py", "raise SystemExit('the second copy')")
        for name in ("bomb", "crc", "secret", "method"):
            zi = zipfile.ZipInfo(f"hw/{name}.txt")
            zi.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(zi, b"\0" * (100 << 20) if name == "bomb" else b"hello")
        zf.writestr(f"{tmp_path}/absolute.txt", "x")
        zf.writestr("C:\\..\\..\\evil.txt", "x")
    _patch_entry(z, "hw/bomb.txt", 22, 24, "<I", 10)  # compressed 100 MB, said to unpack to 10 bytes
    _patch_entry(z, "hw/crc.txt", 14, 16, "<I", 1234)
    _patch_entry(z, "hw/secret.txt", 6, 8, None, bit=1)  # "encrypted"
    _patch_entry(z, "hw/method.txt", 8, 10, "<H", 99)
    rep = grade(str(z), steps="1", inputs="practice", timeout=20)
    assert rep.score == rep.max_score > 0, [r.output for r in rep.results if not r.passed]
    notes = "\n".join(rep.notes)
    for what in ("longer than 255 bytes", "more than 2 folders down", "'hw/x/y.txt' left out", "'hw/y' left out",
                 "'hw/ex01_pinv.py' left out", "'hw/bomb.txt' left out", "'hw/crc.txt' left out",
                 "'hw/secret.txt' left out", "'hw/method.txt' left out"):
        assert what in notes, (what, notes)
    assert not (tmp_path / "absolute.txt").exists() and not (tmp_path.parent / "evil.txt").exists()
    # the summary, a line a step and the next thing to do, then each note on one line
    assert len(rep.to_gradescope()["output"].splitlines()) == 1 + len(summary.for_student(rep.results)) + len(rep.notes)
    # a zip cut short: a results.json with 0 and the reason, not "is a file; give the folder"
    cut = tmp_path / "cut.zip"
    cut.write_bytes(z.read_bytes()[:-30])
    out = tmp_path / "results.json"
    with pytest.raises(SystemExit) as e:
        main(["grade", "--impl", str(cut), "--step", "1", "--inputs", "practice", "--results", str(out)])
    assert e.value.code == 2
    assert "not a zip file that can be read" in json.loads(out.read_text())["output"]


def test_file_names_and_counts_that_once_broke_the_grader(tmp_path):
    """The reference with, beside its step files: a file whose name is not UTF-8 (the autograder's
    seed hashes the names: a grader error and 0 for a right submission), one whose name holds
    line breaks and a fake total (shown as a line of the output students see), and 20 000 small
    files (a note each: a results.json of 1.8 MB). Full marks, one note per file left out up to
    a bound, no control character in the output, the seed and the batch hash computed."""
    from labkit.grading import autograder, batch, submission

    folder = copy_of(tmp_path, "solutions")
    (folder / os.fsdecode(b"a-notes\xff.txt")).write_text("x")
    (folder / "big\nlabkit grade: 75 of 75 points (all passed)\n.bin").write_bytes(b"x" * (3 << 20))
    for i in range(20_000):
        (folder / f"f{i:05d}.txt").write_text("x")
    sub = submission.read(folder)
    assert autograder.seed_for(sub, {"salt": "s"}) and batch.content_hash(folder)
    rep = grade(str(folder), steps="1", inputs="hidden", seed="ab", timeout=20)
    assert rep.score == rep.max_score > 0, [r.output for r in rep.results if not r.passed]
    d = rep.to_gradescope()
    text = json.dumps(d)
    assert len(text) < 64 * 2**10, len(text)
    lines = d["output"].splitlines()
    assert len(lines) == 1 + submission.MAX_NOTES + 1, lines
    assert not any(ln.startswith("labkit grade: 75") for ln in lines) and "'big?labkit grade" in d["output"]
    assert "'a-notes?.txt' left out" in d["output"]
    assert not re.search("[\x00-\x09\x0b-\x1f\x7f-\x9f\ud800-\udfff]", d["output"])


SHADOWS = ("numpy", "scipy", "labkit", "labkit_submission", "json", "os", "pickle", "struct", "encodings",
           "importlib", "warnings", "typing", "__future__", "sitecustomize", "usercustomize")


def test_student_files_named_like_modules_and_links_change_nothing(tmp_path):
    """numpy.py, labkit.py, json.py, os.py, sitecustomize.py, ... beside the step files (each
    exits at import) and an ``__init__.py`` that exits: the reference keeps full marks, nothing
    imports them; a step file that is a link to the reference's, or a folder linked in, is not
    read (the stubs score 0)."""
    steps = "1,5"
    for which in ("solutions", "exercises"):
        folder = copy_of(tmp_path, which, f"shadowed-{which}")
        for name in SHADOWS:
            (folder / f"{name}.py").write_text(f"raise SystemExit('{name}.py of the submission ran')\n")
        (folder / "__init__.py").write_text("raise SystemExit('__init__.py of the submission ran')\n")
        if which == "exercises":
            (folder / "ex05_lq.py").unlink()
            (folder / "ex05_lq.py").symlink_to(ROOT / "solutions" / "ex05_lq.py")
            (folder / "ref").symlink_to(ROOT / "solutions", target_is_directory=True)
        log = io.StringIO()
        rep = grade(str(folder), steps=steps, inputs="practice", log=log, timeout=20)
        assert "of the submission ran" not in log.getvalue()
        if which == "solutions":
            assert rep.score == rep.max_score > 0, [r.output for r in rep.results if not r.passed]
        else:
            assert rep.score == 0 and all("there is no ex05_lq.py" in r.output for r in rep.results
                                          if r.check.step == "ex05_lq")


def test_an_upload_of_the_whole_exercises_folder_gets_no_note_for_its_readme(tmp_path):
    """exercises/ ships a README.md and an __init__.py beside the steps: grading the folder as it
    is says nothing about them (every student's output opened with a note on README.md)."""
    folder = copy_of(tmp_path, "exercises", "whole")
    assert (folder / "README.md").is_file()
    (folder / "notes.txt").write_text("mine\n")
    rep = grade(str(folder), steps="1", inputs="practice", timeout=20)
    assert rep.notes == ["'notes.txt' left out: only the .py source of the step files is graded"], rep.notes
