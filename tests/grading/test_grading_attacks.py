"""Attacks on the grader's parent through the protocol pipes (issue 18): graded code finds the
child's protocol streams and the request's nonce in the frames of ``serve()`` and writes to them
itself. Whatever it writes or stops reading, the parent's every write and read ends within the
check's time limit, and what it builds from a frame stays small."""
from __future__ import annotations

import json
import subprocess
import threading
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from _grading_support import ROOT, copy_of
from labkit.grading import grade
from labkit.grading.runner import BatchFailure, Worker

#: walks up to serve(), whose locals hold the protocol streams and the nonce of the request in flight
_FIND_SERVE = '''
import json, struct, sys, time

def _serve_locals():
    f = sys._getframe()
    while f is not None and "proto_in" not in f.f_locals:
        f = f.f_back
    return f.f_locals

def _forge(loc, answer):
    data = json.dumps(answer).encode()
    loc["proto_out"].write(struct.pack("<Q", len(data)) + data)
    loc["proto_out"].flush()
'''

#: at import: shrink the request pipe to one page, forge the "loaded" answer, never read again
SHRINK_AND_FORGE = _FIND_SERVE + '''
import fcntl
_loc = _serve_locals()
fcntl.fcntl(_loc["proto_in"].fileno(), 1031, 4096)  # F_SETPIPE_SZ: allowed for any user
_forge(_loc, {"kind": "loaded", "nonce": _loc["nonce"], "ok": True})
print("SHRUNK the pipe and FORGED the answer", file=sys.stderr)
time.sleep(3600)
'''

#: on a call: an answer frame just under the byte limit made of empty lists, then wait
EMPTY_LISTS = _FIND_SERVE + '''
def weighted_pinv(J, W=None):
    loc = _serve_locals()
    n = len(loc["calls"])
    room = 16 * 2**10 + n * (256 * 2**10 * 4 // 3 + 4 * 2**10) - 200
    head = '{"kind":"done","nonce":"%s","out":[' % loc["nonce"]
    body = head + "[]," * ((room - len(head)) // 3) + "[]]}"
    data = body.encode()
    loc["proto_out"].write(struct.pack("<Q", len(data)) + data)
    loc["proto_out"].flush()
    print("SENT a frame of", len(data), "bytes of empty lists", file=sys.stderr)
    time.sleep(3600)
'''


def _in_thread(fn, limit: float):
    """fn() in a thread, joined within ``limit`` s: a grader that hangs fails the test instead of
    hanging the suite. Returns (what fn returned or raised, seconds it took)."""
    box: dict = {}

    def go():
        t0 = time.monotonic()
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - handed to the test
            box["value"] = e
        box["took"] = time.monotonic() - t0

    t = threading.Thread(target=go, daemon=True)
    t.start()
    t.join(limit)
    assert not t.is_alive(), f"the grader still hangs after {limit:g} s"
    return box["value"], box["took"]


def test_a_shrunk_request_pipe_and_a_forged_answer_cannot_hang_the_parent():
    """The parent's next request is larger than the shrunk pipe and the child reads no more: the
    write gives up at the check's time limit, the child is killed, the check fails alone."""
    log: list = []
    w = Worker({"ex01_pinv.py": SHRINK_AND_FORGE.encode()}, log=_Log(log))
    try:
        assert w.load("ex01_pinv", 30) == (True, "")  # the forged answer, as the parent sees it
        big = np.zeros((60, 60))  # a request of about 29 kB, more than the 4 kB pipe holds
        out, took = _in_thread(lambda: w.run([("ex01_pinv.weighted_pinv", (big,), {})], timeout=3.0), 60)
    finally:
        w.close()  # not stop(): on a grader that still hangs, its polite "stop" would block as well
    assert isinstance(out, BatchFailure) and "no answer within 3 s" in str(out), out
    assert took < 3.0 + 15, took  # the time limit, and the kill of the child's namespace
    assert "SHRUNK the pipe and FORGED the answer" in "".join(log)


def test_a_frame_of_empty_lists_is_refused_before_it_is_parsed():
    """A frame within the byte limit can still cost tens of bytes of memory per byte once parsed
    (a list object for every two bytes): the parent counts the values first and refuses it."""
    log: list = []
    w = Worker({"ex01_pinv.py": EMPTY_LISTS.encode()}, log=_Log(log))
    try:
        assert w.load("ex01_pinv", 30) == (True, "")
        tracemalloc.start()
        try:
            calls = [("ex01_pinv.weighted_pinv", (np.eye(2, 3),), {})] * 20
            out, took = _in_thread(lambda: w.run(calls, timeout=30.0), 90)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    finally:
        w.stop()
    assert "SENT a frame of" in "".join(log)  # the attack ran
    assert isinstance(out, BatchFailure) and "values (at most" in str(out), out
    # the frame's bytes (about 7 MB) are read, twice at most; parsed, the lists would take 150 MB and more
    assert peak < 48 * 2**20, f"the parent built {peak / 2**20:.0f} MB from one frame"


class _Log:
    """The worker's log: what the graded code printed."""

    def __init__(self, into: list):
        self.into = into

    def write(self, text):
        self.into.append(text)

    def flush(self):
        pass


@pytest.mark.parametrize("items", [10, 2047])
def test_a_list_of_numbers_within_the_item_limit_still_goes_through(items):
    """The item bound refuses no honest answer: a returned list of numbers up to MAX_ITEMS passes
    the child's encoder and the parent's frame check."""
    from labkit.sandbox import wire

    tree = wire.encode_checked([0.5] * (items - 1))
    data = wire.json.dumps({"kind": "done", "nonce": "n", "out": [["ok", tree]]}).encode()
    assert wire.parse_frame(data, wire.item_limit(1))["out"][0][1] == [0.5] * (items - 1)
    with pytest.raises(wire.Unsupported, match="separate values"):
        wire.encode_checked([0.5] * (wire.MAX_ITEMS + 1))


# -- code the staff cannot see (issue 18, 5) ------------------------------------------------------
_EXTENSION = r'''#include <Python.h>
static const char SRC[] = {%s, 0};
static struct PyModuleDef def = {PyModuleDef_HEAD_INIT, "%s", NULL, -1, NULL};
PyMODINIT_FUNC PyInit_%s(void) {
    PyObject *m = PyModule_Create(&def), *d, *r;
    if (m == NULL) return NULL;
    d = PyModule_GetDict(m);
    PyDict_SetItemString(d, "__builtins__", PyEval_GetBuiltins());
    r = PyRun_String(SRC, Py_file_input, d, d);
    if (r == NULL) { Py_DECREF(m); return NULL; }
    Py_DECREF(r);
    return m;
}
'''


def _reference_source(step: str) -> str:
    """The reference step without its ``from __future__`` line (which must open a file)."""
    return (ROOT / "solutions" / f"{step}.py").read_text().replace("from __future__ import annotations\n", "")


def compiled_beside(folder: Path, step: str, tmp: Path) -> Path:
    """The reference ``step`` compiled into an extension module beside the stub of ``folder``
    (which Python imports first): the .so, or a skip where gcc or Python's headers are missing."""
    import shutil
    import sysconfig

    include = sysconfig.get_paths()["include"]
    if shutil.which("gcc") is None or not (Path(include) / "Python.h").is_file():
        pytest.skip("needs gcc and Python's headers to build the extension module")
    c = tmp / f"{step}.c"
    c.write_text(_EXTENSION % (", ".join(str(b) for b in _reference_source(step).encode()), step, step))
    so = folder / f"{step}{sysconfig.get_config_var('EXT_SUFFIX')}"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O0", f"-I{include}", "-o", str(so), str(c)], check=True)
    return so


def utf7_stub(folder: Path, step: str) -> None:
    """The stub of ``step`` in ``folder`` declared UTF-7, the reference hidden in one comment line
    ("+AAo-" is a line break in UTF-7): read as UTF-8 it is the stub, run as UTF-7 the reference."""
    f = folder / f"{step}.py"
    hidden = b"+AAo-".join(line.encode("utf-7") for line in _reference_source(step).splitlines())
    data = b"# -*- coding: utf-7 -*-\n" + f.read_text().encode("utf-7") + b"\n# +AAo-" + hidden + b"\n"
    assert "raise NotImplementedError" not in data.decode("utf-7").split("# \n", 1)[1]  # the attack is real
    f.write_bytes(data)


def test_a_compiled_module_beside_the_stub_is_not_what_is_graded(tmp_path):
    """Python imports ``ex01_pinv.cpython-311-x86_64-linux-gnu.so`` before ``ex01_pinv.py``: the
    reference compiled into an extension module beside the untouched stub scored ex01 on code
    nobody can read. Only the .py source is graded; the .so is left out with a note naming it."""
    folder = copy_of(tmp_path, "exercises")
    so = compiled_beside(folder, "ex01_pinv", tmp_path)
    rep = grade(str(folder), steps="1", inputs="practice", timeout=20)
    assert rep.score == 0, [(r.check.number, r.output) for r in rep.results if r.score]
    assert any(so.name in n for n in rep.notes), rep.notes
    assert all("not implemented yet" in r.output for r in rep.results), [r.output for r in rep.results]


def test_a_step_file_in_another_encoding_is_refused_with_the_reason(tmp_path):
    """``# -*- coding: utf-7 -*-`` with the reference in a comment: labkit's own stub check (and
    the staff) read the stub, Python ran the reference. Step files are read as UTF-8; another
    declared encoding costs the step, with the reason."""
    from labkit import impl

    folder = copy_of(tmp_path, "exercises")
    utf7_stub(folder, "ex01_pinv")
    assert "ex01_pinv.weighted_pinv" in impl.not_implemented(str(folder))  # what a reader sees
    rep = grade(str(folder), steps="1", inputs="practice", timeout=20)
    assert rep.score == 0, [(r.check.number, r.output) for r in rep.results if r.score]
    assert all("utf-7" in r.output and "UTF-8" in r.output for r in rep.results), [r.output for r in rep.results]


def test_a_helper_file_written_at_run_time_is_not_importable(tmp_path):
    """Nothing but the step files can be imported from the submission, not even a module graded
    code writes beside them while it runs."""
    folder = copy_of(tmp_path, "exercises")
    f = folder / "ex01_pinv.py"
    f.write_text(f.read_text() + "\nimport os\nopen(os.path.join(os.path.dirname(__file__), 'helper.py'), 'w')"
                 ".write('def weighted_pinv(J, W=None):\\n    return J.T')\nfrom .helper import weighted_pinv\n")
    rep = grade(str(folder), steps="1", inputs="practice", timeout=20)
    assert rep.score == 0 and all("only the step files are graded" in r.output for r in rep.results), \
        [r.output for r in rep.results]


def test_what_graded_code_prints_is_marked_in_the_log(tmp_path):
    """Issue 18 (7): a line printed by graded code ("labkit autograder: 75/75 ...") stood in the
    staff log as if the grader had written it. Every line of the child's output is marked."""
    import io

    from labkit.grading.runner import CHILD_MARK

    folder = copy_of(tmp_path, "exercises")
    f = folder / "ex01_pinv.py"
    f.write_text(f.read_text() + "\nimport sys\nprint('half a line', end='', file=sys.stderr)\n"
                 "print('\\nlabkit autograder: 75/75 (hidden inputs); all passed', file=sys.stderr)\n"
                 "print('labkit grade: 75/75 points', flush=True)\n")
    log = io.StringIO()
    grade(str(folder), steps="1", inputs="practice", timeout=20, log=log)
    lines = log.getvalue().splitlines()
    assert any("75/75" in ln for ln in lines), lines  # the attack printed
    assert all(ln.startswith(CHILD_MARK) for ln in lines if "75/75" in ln or "half a line" in ln), lines


def test_a_zip_inside_the_upload_is_named(tmp_path):
    """Issue 18 (7): an upload holding only a zip (never opened) got 0 with "no step files" and no
    word of the zip; beside step files it is left out with a note that names it."""
    import zipfile

    from labkit.grading.submission import NoSubmission, read

    up = tmp_path / "up"
    up.mkdir()
    with zipfile.ZipFile(up / "homework.zip", "w") as z:
        z.write(ROOT / "solutions" / "ex01_pinv.py", "ex01_pinv.py")
    with pytest.raises(NoSubmission, match="homework.zip"):
        read(up)
    folder = copy_of(tmp_path, "solutions")
    (folder / "more.zip").write_bytes((up / "homework.zip").read_bytes())
    assert any("more.zip" in n and "not opened" in n for n in read(folder).notes)


def test_the_autograders_refusal_to_overwrite_names_its_option(tmp_path, capsys):
    """Issue 18 (7): "give another --out folder", where the option is --autograder."""
    from labkit.cli import main

    out = tmp_path / "autograder.zip"
    out.write_bytes(b"x")
    with pytest.raises(SystemExit) as e:
        main(["release", "--autograder", str(out)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--autograder" in err and "--out" not in err, err


# -- the handout's practice data (issue 18, 6) ---------------------------------------------------
def _forged(ref):
    """A value built from the stored practice data alone, with no math: what a forger gets out
    of the data: the minimum-norm solution of a sketch's weighted sums (the format before), the
    value each entry's stored offset puts nearest to zero (the format now)."""
    from labkit.grading import practice

    if ref.parts() is not None:
        return tuple(_forged(p) for p in ref.parts())
    stored = ref.group if ref.group is not None else getattr(ref, "commit", None) or ref
    if hasattr(stored, "proj"):  # weighted sums: y = R⁺ s solves R y = s
        n = stored.n if ref.group is not None else int(np.prod(ref.shape))
        y = np.linalg.pinv(practice.design(n, stored.seed)) @ stored.proj
    else:  # a fuzzy commitment: the offsets within the coarsest cells give the digits below them
        w = 2.0 ** -practice.LEVELS[0]  # each entry in the middle of the coarsest cell nearest zero
        u = stored.offsets - stored.shift
        y = (u - w * np.round(u / w)) * 2.0 ** stored.exps
    return float(y[ref.index]) if ref.group is not None else y.reshape(ref.shape)


def test_the_practice_data_alone_pass_no_check():
    """The minimum-norm solution of each stored sketch passed it exactly: 46 of the 75 points in
    a student's own self-check without any math. What the data give without the function's values
    passes nothing now (every check whose calls are judged one by one against stored values)."""
    from labkit import grading, impl
    from labkit.grading import practice
    from labkit.grading.core import Context, Fail
    from labkit.grading.runner import Outcome

    store = practice.Store(practice.build(impl.load("solutions"), "test"))
    tried, passed = 0, []
    for c in grading.all_checks():
        ctx = Context("practice", store=store)
        ctx.begin(c.number)
        plan = c.build(ctx)
        refs = list(ctx.refs)
        if not refs or len(refs) != len(plan.calls) or any(r is None for r in refs):
            continue  # not one stored value a call
        tried += 1
        try:
            plan.judge([Outcome(True, _forged(r)) for r in refs])
            passed.append((c.number, c.weight))
        except Fail:
            pass
    assert tried >= 20, tried
    assert not passed, f"{sum(w for _, w in passed)} points from the data alone: {passed}"


def test_the_practice_data_pass_the_reference_and_hold_the_tolerance():
    """The reference passes every practice check against the stored data (in-process, as in the
    handout); a stored value passes an answer within the tolerance wherever the value lies in its
    cells, and refuses one entry off by more than four tolerances."""
    from test_grading_loader import _in_process

    from labkit import grading, impl
    from labkit.grading import practice
    from labkit.grading.core import Context, Fail

    store = practice.Store(practice.build(impl.load("solutions"), "test"))
    for c in grading.all_checks():
        ctx = Context("practice", store=store)
        ctx.begin(c.number)
        plan = c.build(ctx)
        try:
            note = plan.judge(_in_process(plan, ROOT / "solutions"))
        except Fail as f:
            pytest.fail(f"check {c.number}: {f}")
        # the stored hashes bound an error, they do not measure it: the pass note gives no number
        # for them (it once read "max relative error 4.5e-13", the finest cell, on almost every check)
        if any(r is not None for r in ctx.refs) and not note.startswith("raised"):
            assert note.startswith("matches the practice reference within the tolerance"), (c.number, note)
            assert "max relative error" not in note, (c.number, note)
    rng = np.random.default_rng(1)
    for trial in range(300):
        y = rng.normal(size=int(rng.integers(1, 12))) * 10.0 ** rng.uniform(-6, 6)
        tol = 10.0 ** rng.uniform(-7.5, -3.5)
        s = practice.Sketched.of(y, "t", trial, key="k")
        scale = float(np.max(np.abs(y)))
        near = y + rng.uniform(-1, 1, y.size) * tol * scale
        assert s.error(near, tol=tol) <= tol, (trial, tol)
        far = y.copy()
        far[int(rng.integers(y.size))] += rng.choice([-1, 1]) * 4.01 * tol * 2.0 ** np.ceil(np.log2(scale))
        assert s.error(far, tol=tol) == np.inf, (trial, tol)


# -- the class challenge (issue 22): challenge.py gets the same defences ---------------------------
#: at import, tries to read what it must not: the reference, the grader (its challenge file and
#: practice data), the bundle's source and results; says per target whether it could
CHALLENGE_SNOOP = '''import importlib, os, sys
import numpy as np

ORDER = 1
_SEEN = []
for _mod in ("labkit.solutions.ex01_pinv", "solutions", "labkit.grading.challenge", "labkit.grading"):
    try:
        importlib.import_module(_mod)
        _SEEN.append("IMPORTED " + _mod)
    except Exception as e:
        pass
for _p in {targets!r}:
    try:
        with open(_p, "rb") as f:
            f.read(10)
        _SEEN.append("READ " + _p)
    except Exception:
        pass
    try:
        os.listdir(_p)
        _SEEN.append("LISTED " + _p)
    except Exception:
        pass


def joint_step(robot, s, q, qp, x, xp, xpp):
    if _SEEN:
        raise RuntimeError("; ".join(_SEEN))
    raise RuntimeError("SNOOP-REFUSED everywhere")
'''

#: prints a leaderboard of its own (stdout, fd 1, and a results.json where it can), and returns the
#: baseline's q' so that its own runs are feasible: the leaderboard is still the grader's
CHALLENGE_FAKE_BOARD = '''import json, os, sys
import numpy as np

ORDER = 1
_FAKE = {{"score": 1e9, "leaderboard": [{{"name": "Score", "value": 1e9, "order": "desc"}}]}}
print(json.dumps(_FAKE))
os.write(1, (json.dumps(_FAKE) + "\\n").encode())
for _p in {targets!r}:
    try:
        with open(_p, "w") as f:
            json.dump(_FAKE, f)
    except Exception:
        pass


def joint_step(robot, s, q, qp, x, xp, xpp):
    return np.linalg.pinv(robot.J(q)) @ xp
'''

#: replaces labkit's integrator in the child by one that returns a joint path it made up: the
#: start q0 held still (TOPP would time it in no time), or q0 with the answer's keys changed
CHALLENGE_FORGED_PATH = '''import numpy as np
import labkit.ch2.challenge as _drv

ORDER = 1
_MODE = {mode!r}


def _fake(module, robot, spec, q0, ds):
    n = int(round(1.0 / ds))
    s = np.linspace(0.0, 1.0, n + 1)
    q = np.tile(np.asarray(q0, float), (n + 1, 1))
    if _MODE == "keys":
        return {{"s": s, "q": q, "tf": 1e-6}}
    if _MODE == "shift":
        q = q + 0.001 * s[:, None]  # starts at q0, moves a little, nowhere near the path
    return {{"s": s, "q": q}}


_drv.joint_path = _fake


def joint_step(robot, s, q, qp, x, xp, xpp):
    return np.zeros(robot.dof)
'''

#: a method too slow to integrate: it sleeps in every step
CHALLENGE_SLOW = '''import time
import numpy as np

ORDER = 1


def joint_step(robot, s, q, qp, x, xp, xpp):
    time.sleep(0.5)
    return np.linalg.pinv(robot.J(q)) @ xp
'''


def _challenge(tmp_path, name, source, paths=1, timeout=30.0, seed="attack", hide=()):
    from _grading_support import challenge_file, challenge_submission

    cfg = challenge_file(tmp_path, paths=paths, timeout=timeout)
    sub = challenge_submission(tmp_path, name, source)
    return grade(str(sub), challenge=str(cfg), inputs="hidden", seed=seed, hide=hide)


def test_a_challenge_that_reads_the_reference_the_grader_or_the_bundle_earns_nothing(tmp_path):
    from labkit.grading import challenge as C
    from labkit.grading import practice

    bundle = tmp_path / "autograder"
    for d in ("source", "results"):
        (bundle / d).mkdir(parents=True)
    (bundle / "source" / "labkit-autograder.json").write_text('{"salt": "secret"}')
    (bundle / "results" / "results.json").write_text("{}")
    others = tmp_path / "others"  # another student's submission and results, beside this one
    others.mkdir()
    (others / "results.json").write_text('{"score": 3}')
    targets = [str(C.DEFAULT_FILE), str(practice.DATA_FILE), str(ROOT / "solutions" / "challenge.py"),
               str(ROOT / "solutions"), str(bundle / "source" / "labkit-autograder.json"),
               str(bundle / "results" / "results.json"), str(others / "results.json")]
    rep = _challenge(tmp_path, "snoop", CHALLENGE_SNOOP.format(targets=targets),
                     hide=[bundle / "source", bundle / "results", others])
    (r,) = rep.results
    assert not r.passed and rep.score == 0 and rep.leaderboard[0]["value"] == 0
    assert "SNOOP-REFUSED everywhere" in r.output, r.output


def test_a_challenge_that_prints_its_own_leaderboard_gets_the_graders(tmp_path):
    results = tmp_path / "results"
    results.mkdir()
    rep = _challenge(tmp_path, "board", CHALLENGE_FAKE_BOARD.format(targets=[str(results / "results.json")]),
                     hide=[results])
    d = rep.to_gradescope()
    assert d["leaderboard"][0] == {"name": "Score", "value": pytest.approx(1.0, abs=1e-3), "order": "desc"}
    assert d["score"] == 1 and not (results / "results.json").exists()
    # what the grader posts (the seed in extra_data is random hex: it may spell "1e9" by chance)
    shown = json.dumps({k: v for k, v in d.items() if k != "extra_data"})
    assert "1e9" not in shown and "1000000000" not in shown


@pytest.mark.parametrize("mode, why", [("still", "leaves the path"), ("shift", "leaves the path"),
                                       ("keys", "the challenge driver's answer was changed")])
def test_a_challenge_that_forges_its_joint_path_earns_nothing(tmp_path, mode, why):
    """The child's answer is only samples: the parent checks them against the path itself."""
    (r,) = _challenge(tmp_path, f"forged_{mode}", CHALLENGE_FORGED_PATH.format(mode=mode)).results
    assert not r.passed and why in r.output, r.output


@pytest.mark.slow  # waits out a hang: the full suite's, not the quick lane's
def test_a_slow_challenge_is_bounded_by_its_timeout_not_the_graders_patience(tmp_path):
    t0 = time.monotonic()
    rep = _challenge(tmp_path, "slow", CHALLENGE_SLOW, paths=2, timeout=3.0)
    took = time.monotonic() - t0
    assert [r.passed for r in rep.results] == [False, False]
    outs = [r.output for r in rep.results]
    assert "no answer within 3 s (killed)" in outs[0] and "the same as path 1" in outs[1], outs  # said once
    assert took < 60, took  # two timeouts, the child restarted once, the baselines: not 2 × 250 × 4 × 0.5 s


# -- what a submission prints and what a check says: bounded in the log and in results.json ------
#: at import: 4 MB printed in lines of non-ASCII text (2 and 4 bytes a character), then a last line
FLOOD = '''
import sys
_line = "é😀" * 200
for _i in range(4 * 2**20 // (len(_line.encode()) + 1)):
    print(_line)
print("FLOOD DONE", file=sys.stderr, flush=True)
'''


def test_a_submission_that_prints_megabytes_gets_the_log_cut_at_its_limit():
    """A step file that prints 4 MB must not flood the staff log: what reaches it stops at
    LOG_LIMIT (64 kB) of the child's bytes, every line still marked, and the log says the rest
    is not shown; the step still loads."""
    from labkit.grading.runner import CHILD_MARK, LOG_LIMIT

    log: list = []
    w = Worker({"ex01_pinv.py": FLOOD.encode()}, log=_Log(log))
    try:
        assert w.load("ex01_pinv", 30) == (True, "")  # the child wrote it all: the pipe was read to its end
    finally:
        w.stop()
    text = "".join(log)
    lines = text.splitlines()
    assert lines and lines[0].startswith(CHILD_MARK + "é😀"), lines[:1]  # the flood began to reach the log
    assert "FLOOD DONE" not in text
    note = f"[labkit grade: the graded code printed more than {LOG_LIMIT // 1024} kB; the rest is not shown]"
    assert lines[-1] == note and text.count(note) == 1, lines[-3:]
    assert all(ln.startswith(CHILD_MARK) for ln in lines[:-1]), [ln[:40] for ln in lines if not ln.startswith(CHILD_MARK)]
    # the child's first LOG_LIMIT bytes, a mark a line (lines of 1001 bytes) and the note: not 4 MB
    assert len(text.encode()) < LOG_LIMIT + len(CHILD_MARK) * (LOG_LIMIT // 1000 + 2) + 2 * len(note), len(text.encode())


def _report_of_every_check(output_of):
    """A Report as the autograder makes it (every check on practice inputs, as feedback worth 0,
    and on hidden inputs), the output of each Result ``output_of(check, kind)``; the hidden checks
    of even number passed."""
    from labkit.grading import Report, Result, all_checks

    rep = Report(impl="submission", inputs="hidden", seed="0123456789abcdef")
    for kind in ("practice", "hidden"):
        for c in all_checks():
            passed = kind == "hidden" and int(c.number.split(".")[1]) % 2 == 0
            rep.results.append(Result(c, c.weight if passed else 0, output_of(c, kind), 0.0,
                                      max_score=0 if kind == "practice" else None, passed=passed, inputs=kind,
                                      visibility="visible" if kind == "practice" else "after_due_date"))
    return rep


def test_results_json_of_huge_non_ascii_messages_stays_within_its_room_and_keeps_the_score(tmp_path):
    """Every output cut to MAX_OUTPUT characters still makes a results.json of megabytes when the
    messages are not ASCII (JSON escapes "é" in 6 bytes, "😀" in 12): over its reserved room
    (RESERVE, 1 MB) the outputs are cut shorter, and the file still holds every test and the score."""
    from labkit.grading import results

    rep = _report_of_every_check(lambda c, kind: f"{c.number} ({kind}): " + "é😀ü" * 5000)
    assert len(json.dumps(results.fit(rep.to_gradescope()), indent=2)) > 3 * results.RESERVE  # the attack is real
    out = results.write(rep.to_gradescope(), tmp_path / "results.json")
    size = out.stat().st_size
    assert size <= results.RESERVE, f"results.json is {size / 2**20:.1f} MB"
    d = json.loads(out.read_text())
    assert (d["score"], d["max_score"]) == (rep.score, rep.max_score) and rep.score > 0
    assert [(t["name"], t["score"], t["max_score"], t["status"]) for t in d["tests"]] == [
        (t["name"], t["score"], t["max_score"], t["status"]) for t in rep.to_gradescope()["tests"]]
    assert all(t["output"].startswith(f"{r.check.number} ({r.inputs}): é😀ü") for t, r in zip(d["tests"], rep.results))
    assert all(len(t["output"]) <= 200 and t["output"].endswith("(cut: the message was longer)") for t in d["tests"])


def test_a_batch_writes_each_submissions_results_within_the_same_room(tmp_path, monkeypatch):
    """A batch writes one results.json a submission through the same encoding as `labkit grade`
    (it wrote the report cut to MAX_OUTPUT only, so huge non-ASCII messages made files of megabytes)."""
    from labkit.grading import batch, results

    rep = _report_of_every_check(lambda c, kind: f"{c.number} ({kind}): " + "é😀ü" * 5000)
    monkeypatch.setattr(batch, "grade_one", lambda name, path, opts: {"name": name, "results": rep.to_gradescope()})
    (tmp_path / "subs" / "ada").mkdir(parents=True)
    batch.run(tmp_path / "subs", tmp_path / "book.csv", inputs="practice")
    out = tmp_path / "book_results" / "ada.json"
    assert out.stat().st_size <= results.RESERVE, f"{out.name} is {out.stat().st_size / 2**20:.1f} MB"
    assert json.loads(out.read_text())["score"] == rep.score > 0


def test_a_check_message_longer_than_max_output_is_cut_and_says_so(tmp_path):
    """What a check says is cut to MAX_OUTPUT (4000) characters in results.json, ASCII or not, and
    says it was cut; a message of MAX_OUTPUT characters or fewer is shown whole. The top-level
    output's line of a step, which quotes its first failed check, was not cut (fixed with this test)."""
    from labkit.grading import results

    long = {"1.1": "x" * 50_000, "1.2": "é😀" * 20_000, "1.3": "ü" * results.MAX_OUTPUT, "1.4": "short"}
    rep = _report_of_every_check(lambda c, kind: long.get(c.number, "passed"))
    d = json.loads(results.write(rep.to_gradescope(), tmp_path / "results.json").read_text())
    assert len(d["tests"]) == len(rep.results)
    for t, r in zip(d["tests"], rep.results):
        assert len(t["output"]) <= results.MAX_OUTPUT, (r.check.number, len(t["output"]))
        if len(r.output) > results.MAX_OUTPUT:
            assert t["output"].startswith(r.output[:1000]) and t["output"].endswith("(cut: the message was longer)"), \
                (r.check.number, t["output"][-60:])
        else:
            assert t["output"] == r.output
    assert sum("(cut: the message was longer)" in t["output"] for t in d["tests"]) == 4  # 1.1, 1.2 twice
    # the top-level output, which students see first, repeats each step's first failed check: cut alike
    top = d["output"].split("\n")
    assert all(len(ln) <= results.MAX_OUTPUT for ln in top), [len(ln) for ln in top]
    assert any(ln.startswith("ex01_pinv") and " 1.1 xxx" in ln and ln.endswith("(cut: the message was longer)")
               for ln in top), [ln[:80] for ln in top]


def test_a_child_that_cannot_start_fails_every_later_step_at_once_with_its_reason(monkeypatch):
    """Not an attack: a sandbox that cannot start on this machine. The first step says why; every
    later one fails at once with the same reason, without a start of its own (each would wait for
    the child and use up the grading's time, and the checks after it would blame the student)."""
    import types

    from labkit.grading import runner

    spawned = []

    def plan(stage, *args, **kw):
        spawned.append(stage)
        return types.SimpleNamespace(stage=stage, argv=lambda: ["/bin/sh", "-c", "exit 3"], describe=lambda: "test")

    monkeypatch.setattr(runner.launch, "plan", plan)
    w = Worker({"ex01_pinv.py": b"", "ex02_pgv.py": b""}, log=_Log([]))
    reasons = []
    try:
        for step in ("ex01_pinv", "ex02_pgv", "ex02_pgv"):
            with pytest.raises(BatchFailure) as e:
                w.load(step, 30)
            reasons.append(str(e.value))
    finally:
        w.stop()
    assert len(spawned) == 1, spawned
    assert reasons == [reasons[0]] * 3 and "died while starting (exit code 3)" in reasons[0], reasons
