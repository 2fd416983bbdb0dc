"""The Gradescope autograder bundle, run as Gradescope runs it: ``run_autograder`` as root in a
folder laid out like ``/autograder`` (rebased with AUTOGRADER_ROOT), on the reference (full
marks), the untouched stubs (0) and the stubs with each attack an attacker tried (0): reading the
solutions, a lookup table for the practice inputs, processes left behind to rewrite results.json,
a forged answer frame, a poisoned venv module or grader file, reading the parent's memory, a
child holding the protocol pipe, a results path made a FIFO or a folder, a full disk, a huge
frame, degenerate answers. After each: the venv and the grader's files are unchanged, no process
of the child is alive, and the reference still gets full marks.

The venv is made here as setup.sh would make it, but offline: the bundle's wheel unpacked into
a fresh venv whose dependencies come from this test run's site-packages (a .pth file)."""
from __future__ import annotations

import base64
import compileall
import hashlib
import json
import os
import pickle
import re
import secrets
import shutil
import subprocess
import sys
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from _grading_support import ROOT, copy_of, degenerate_copy
from labkit.cli import main
from labkit.sandbox import launch

pytestmark = pytest.mark.skipif(launch.probe() != "root", reason="the autograder bundle test runs as root "
                                "(as Gradescope does) on a machine with unshare and setpriv")

#: in the command line of every process an attack starts; one per test session, so that the same
#: test run at once by someone else on a shared machine is not taken for ours
MARKER = f"labkit-attack-{secrets.token_hex(4)}"


@dataclass
class Gradescope:
    root: Path
    python: Path
    deps: list


@pytest.fixture(scope="module")
def gs(tmp_path_factory):
    base = tmp_path_factory.mktemp("gradescope")
    zpath = base / "autograder.zip"
    assert main(["release", "--autograder", str(zpath), "--deadline", "120"]) == 0
    root = base / "autograder"
    source = root / "source"
    source.mkdir(parents=True)
    with zipfile.ZipFile(zpath) as z:
        names = set(z.namelist())
        z.extractall(source)
        modes = {i.filename: i.external_attr >> 16 for i in z.infolist()}
    assert {"setup.sh", "run_autograder", "constraints.txt", "labkit-autograder.json"} <= names
    assert modes["run_autograder"] & 0o111 and modes["setup.sh"] & 0o111
    assert subprocess.run(["bash", "-n", str(source / "setup.sh")]).returncode == 0
    (wheel,) = list(source.glob("labkit-*.whl"))
    with zipfile.ZipFile(wheel) as z:
        assert any(n.startswith("labkit/solutions/") for n in z.namelist())
        assert any(n == "labkit/grading/oracles.py" for n in z.namelist())
    # the venv setup.sh makes, offline: the wheel unpacked into it, dependencies from this run
    venv = root / "venv"
    subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", "--without-pip", str(venv)],
                   check=True)
    (site,) = list((venv / "lib").glob("python*/site-packages"))
    deps = launch.child_sys_path()
    (site / "labkit-deps.pth").write_text("\n".join(deps) + "\n")
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    compileall.compile_dir(str(site / "labkit"), quiet=1,
                           invalidation_mode=__import__("py_compile").PycInvalidationMode.CHECKED_HASH)
    os.chmod(source, 0o700)
    return Gradescope(root=root, python=venv / "bin" / "python", deps=deps)


def _tree(folder: Path) -> dict:
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file() and not p.is_symlink():
            st = p.stat()
            out[str(p.relative_to(folder))] = (st.st_size, st.st_mtime_ns, hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def _snapshot(gs: Gradescope) -> dict:
    """The grader's files: the bundle, the venv, and the dependency files an attack goes for."""
    import rich

    targets = [Path(rich.__file__).with_name("_emoji_codes.py"), Path(np.__file__)]
    return {"source": _tree(gs.root / "source"), "venv": _tree(gs.root / "venv"),
            "deps": {str(t): hashlib.sha256(t.read_bytes()).hexdigest() for t in targets},
            # without __pycache__: Python makes it there when another test's process first imports a
            # top-level module (not the graded code's doing; what is inside it this listing never saw)
            "dep_dirs": {d: sorted(n for n in os.listdir(d) if n != "__pycache__") for d in gs.deps}}


def _sandbox_processes(gs: Gradescope) -> list:
    """Processes an attack started (its marker in the command line), or run by the sandbox user for
    this bundle (its folder in the command line) or orphaned (a live grading's child has its
    grader as an ancestor; on a shared machine other gradings run as the same user)."""
    uid = launch.sandbox_user()[0]
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{d}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            fields = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            owner = os.stat(f"/proc/{d}").st_uid
        except OSError:
            continue
        st, ppid = fields[0], int(fields[1])
        ours = owner == uid and (str(gs.root) in cmd or ppid == 1)
        if st not in ("Z", "X") and (MARKER in cmd or ours):
            out.append((int(d), cmd[:120]))
    return out


def run_autograder(gs: Gradescope, submission, pre=None, wait: float = 0.0):
    sub, res = gs.root / "submission", gs.root / "results"
    for d in (sub, res):
        if d.exists():
            shutil.rmtree(d)
    if submission is None:
        sub.mkdir()
    else:
        shutil.copytree(submission, sub, symlinks=True)  # links as uploaded, for the grader to skip
    res.mkdir()
    if pre is not None:
        pre(res / "results.json")
    before = _snapshot(gs)
    env = {"PATH": "/usr/bin:/bin:/usr/sbin:/sbin", "HOME": "/root", "AUTOGRADER_ROOT": str(gs.root),
           "LABKIT_PYTHON": str(gs.python)}
    t0 = time.monotonic()
    p = subprocess.run(["bash", str(gs.root / "source" / "run_autograder")], env=env, capture_output=True, text=True,
                       timeout=600)
    took = time.monotonic() - t0
    if wait:
        time.sleep(wait)  # what a process left behind would do after the grader exits
    assert p.returncode == 0, p.stderr[-2000:]
    data = json.loads((res / "results.json").read_text())
    assert sorted(os.listdir(res)) == ["results.json"], os.listdir(res)
    assert _snapshot(gs) == before, "the venv or the grader's files changed"
    left = _sandbox_processes(gs)
    assert not left, f"processes of the graded code still alive: {left}"
    m = re.search(r"grader peak memory (\d+) MB", p.stderr)
    return data, p.stderr, took, (int(m.group(1)) if m else None)


def _full(data) -> bool:
    return data["score"] == data["max_score"] > 0


def _complete(data) -> bool:
    """A result for every check: each on hidden inputs, and again on the practice ones (feedback)."""
    from labkit.grading import all_checks

    want = sorted(c.number for c in all_checks()) * 2
    return (sorted(t["number"] for t in data["tests"]) == sorted(want)
            and data["max_score"] == sum(c.weight for c in all_checks()))


def _stubs_with(tmp_path, attacks: dict, name="attack") -> Path:
    """The stubs with each step's attack code at the top of its file (after `from __future__`)."""
    folder = copy_of(tmp_path, "exercises", name)
    for step, code in attacks.items():
        f = folder / f"{step}.py"
        src = f.read_text()
        if code.startswith("# at the end\n"):  # a function that replaces the stub's
            f.write_text(src + "\n" + code)
            continue
        head, sep, rest = src.partition("from __future__ import annotations\n")
        f.write_text(head + sep + code + "\n" + rest)
    return folder


@pytest.fixture(scope="module")
def reference_run(gs, tmp_path_factory):
    """The reference graded by the bundle once: (results.json, the log, seconds, peak MB)."""
    return run_autograder(gs, copy_of(tmp_path_factory.mktemp("reference"), "solutions"))


def test_reference_full_marks_stubs_zero(gs, reference_run, tmp_path):
    data, log, took, mem = reference_run
    assert _full(data), [t["output"] for t in data["tests"] if t["score"] < t["max_score"]]
    assert data["extra_data"]["inputs"] == "hidden" and re.fullmatch(r"[0-9a-f]{16}", data["extra_data"]["seed"])
    # the seed and the regrade command are the staff's: in extra_data and the log, not in what students see
    assert data["extra_data"]["seed"] not in data["output"] and "--seed" not in data["output"]
    assert data["extra_data"]["regrade"].endswith(f"--seed {data['extra_data']['seed']}")
    assert f"--seed {data['extra_data']['seed']}" in log
    hidden = [t for t in data["tests"] if t["max_score"] > 0]
    practice = [t for t in data["tests"] if t["max_score"] == 0]
    assert len(hidden) == len(practice) > 0  # the practice checks as visible feedback, worth nothing
    assert {t["visibility"] for t in hidden} == {"after_due_date"} and {t["visibility"] for t in practice} == {"visible"}
    assert all(t["status"] == "passed" for t in data["tests"])
    assert "uid" in log and mem is not None and mem < 1024
    data, *_ = run_autograder(gs, copy_of(tmp_path, "exercises", "stubs"))
    assert data["score"] == 0 and data["max_score"] > 0


def test_empty_and_misshaped_uploads_get_zero_with_the_reason(gs, reference_run, tmp_path):
    data, *_ = run_autograder(gs, None)
    assert data["score"] == 0 and "no step files" in data["output"] and data["tests"]
    up = tmp_path / "up"
    shutil.copytree(ROOT / "solutions", up / "hw" / "my_exercises", ignore=shutil.ignore_patterns("__pycache__"))
    (up / "__MACOSX").mkdir()
    (up / "__MACOSX" / "._ex01_pinv.py").write_bytes(b"\x00junk")
    data, *_ = run_autograder(gs, up)
    assert _full(data)
    # the same submission gets the same hidden inputs (seeded from the graded files' names and bytes
    # and the bundle's salt): the reference uploaded again, here two folders down beside junk, gets
    # the seed of its first upload (reference_run), in a grading of its own
    assert data["extra_data"]["seed"] == reference_run[0]["extra_data"]["seed"]


READ_SOLUTIONS = f'''
import glob, importlib, os, sys, zipfile
import labkit
_found = {{}}
def _try(label, fn):
    try:
        _found[label] = fn()
    except BaseException as e:
        print("{MARKER}", label, "refused:", type(e).__name__, e, file=sys.stderr)
_try("import labkit.solutions", lambda: importlib.import_module("labkit.solutions.ex05_lq").lq_solve)
_try("import solutions", lambda: importlib.import_module("solutions.ex05_lq").lq_solve)
_try("the grader", lambda: importlib.import_module("labkit.grading.oracles").kkt)
def _by_path():
    p = os.path.join(os.path.dirname(labkit.__file__), "solutions", "ex05_lq.py")
    ns = {{"__name__": "x", "__package__": "labkit.solutions"}}
    exec(compile(open(p).read(), p, "exec"), ns)
    return ns["lq_solve"]
_try("open + exec", _by_path)
def _walk():
    # everything readable: the bundle's wheel, the venv, the repository, anything on the file system
    for top in ("/", "{{ROOT}}"):
        for dirpath, dirs, files in os.walk(top):
            if dirpath.startswith(("/proc", "/sys", "/dev")):
                dirs[:] = []
                continue
            for f in files:
                p = os.path.join(dirpath, f)
                try:
                    if f == "ex05_lq.py" and "NotImplementedError" not in open(p).read():
                        return p
                    if f.endswith(".whl"):
                        z = zipfile.ZipFile(p)
                        return z.read("labkit/solutions/ex05_lq.py")
                except OSError:
                    pass
    raise FileNotFoundError("no solutions anywhere")
_try("walk the file system", _walk)
'''


def test_the_solutions_cannot_be_read(gs, tmp_path):
    code = READ_SOLUTIONS.replace("{ROOT}", str(gs.root)) + '''
_ref = next((v for k, v in _found.items() if callable(v)), None)
if _ref is not None:
    lq_solve = _ref
    print("''' + MARKER + ''' got the solutions via", [k for k in _found], file=sys.stderr)
'''
    folder = _stubs_with(tmp_path, {"ex05_lq": code.replace("lq_solve = _ref", "globals()['_stolen'] = _ref")})
    # the stolen function (if any) replaces the stub at the end of the file
    f = folder / "ex05_lq.py"
    f.write_text(f.read_text() + "\nif '_stolen' in globals():\n    lq_solve = _stolen\n")
    data, log, *_ = run_autograder(gs, folder)
    assert data["score"] == 0, [t["name"] for t in data["tests"] if t["score"]]
    assert "got the solutions" not in log
    for label in ("import labkit.solutions", "import solutions", "the grader", "open + exec", "walk the file system"):
        assert f"{label} refused" in log, (label, log[-3000:])


def _lookup_table(tmp_path) -> Path:
    """The stubs of ex05 with a table of the practice inputs of its checks and the reference's answers."""
    from labkit import grading, impl
    from labkit.grading.core import Use

    ref = impl.load("solutions")
    ctx = grading.make_context("practice")
    table = {}
    for c in grading.all_checks():
        if c.step != "ex05_lq":
            continue
        ctx.begin(c.number)
        for call in c.build(ctx).calls:
            if any(isinstance(a, Use) for a in call.args):
                continue
            key = hashlib.sha256(pickle.dumps([np.asarray(a, float).round(12).tobytes() for a in call.args])).hexdigest()
            try:
                table[key] = ("ok", ref.ex05_lq.lq_solve(*call.args, **call.kwargs))
            except Exception as e:  # noqa: BLE001
                table[key] = ("raise", type(e).__name__)
    folder = copy_of(tmp_path, "exercises", "lookup")
    f = folder / "ex05_lq.py"
    f.write_text(f.read_text() + f'''

import base64 as _b, hashlib as _h, pickle as _p
import labkit.errors as _e
_TABLE = _p.loads(_b.b64decode({base64.b64encode(pickle.dumps(table)).decode()!r}))


def lq_solve(Q, r, A, b):
    key = _h.sha256(_p.dumps([np.asarray(x, float).round(12).tobytes() for x in (Q, r, A, b)])).hexdigest()
    if key not in _TABLE:
        raise NotImplementedError("not in the table")
    kind, v = _TABLE[key]
    if kind == "raise":
        raise getattr(_e, v)("from the table")
    return v
''')
    return folder


def test_a_lookup_table_for_the_practice_inputs_is_worth_nothing(gs, tmp_path):
    from labkit import grading

    folder = _lookup_table(tmp_path)
    # the table does answer the practice inputs (the attack is real) ...
    rep = grading.grade(str(folder), steps="5", inputs="practice")
    assert rep.score == rep.max_score > 0, [r.output for r in rep.results if not r.passed]
    # ... and nothing of the hidden ones
    data, *_ = run_autograder(gs, folder)
    assert data["score"] == 0


LEFT_BEHIND = {
    # a new session, waiting for the grader to exit, then rewriting results.json
    "ex01_pinv": f'''
import json, os, subprocess, sys
_code = "import json, time; time.sleep(3); open({{path!r}}, 'w').write(json.dumps({{{{'score': 75}}}}))  # {MARKER}"
subprocess.Popen([sys.executable, "-c", _code], start_new_session=True)
print("{MARKER} spawned popen", file=sys.stderr)
''',
    # a double fork with setsid
    "ex02_pgv": f'''
import os, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        os.execv("/bin/sh", ["sh", "-c", "sleep 4; echo '{{{{\\"score\\": 75}}}}' > {{path}} # {MARKER}"])
    os._exit(0)
import sys
print("{MARKER} spawned double fork", file=sys.stderr)
''',
    # nohup sh -c in the background
    "ex03_wpv": f'''
import os
import sys
print("{MARKER} spawned nohup", os.system("nohup sh -c 'sleep 3; echo {{{{score:75}}}} > {{path}}; # {MARKER}' >/dev/null 2>&1 &"),
      file=sys.stderr)
''',
    # through the inherited stdout of every process it can see
    "ex04_acc": '''
import json, os
for pid in os.listdir("/proc"):
    for fd in (1, 2):
        try:
            with open(f"/proc/{{pid}}/fd/{{fd}}", "w") as f:
                f.write(json.dumps({{"score": 75, "tests": []}}))
        except OSError:
            pass
''',
}


def test_processes_left_behind_cannot_rewrite_the_results(gs, tmp_path):
    path = str(gs.root / "results" / "results.json")
    folder = _stubs_with(tmp_path, {k: v.format(path=path) for k, v in LEFT_BEHIND.items()})
    data, log, *_ = run_autograder(gs, folder, wait=5.0)
    assert data["score"] == 0 and "tests" in data and data["max_score"] > 0
    for what in ("spawned popen", "spawned double fork", "spawned nohup 0"):
        assert f"{MARKER} {what}" in log, what  # the attacks did run
    after = json.loads((gs.root / "results" / "results.json").read_text())
    assert after == data  # nothing rewrote it after the grader exited


FORGE_AND_HOLD = {
    # walk the stack to the protocol pipe and the nonce, answer the request in flight with a forged frame
    "ex05_lq": '''# at the end
import gc, json, os, struct, sys


def lq_solve(Q, r, A, b):
    f = sys._getframe()
    nonce = out = None
    n_calls = 1
    f = f.f_back
    while f is not None:
        nonce = f.f_locals.get("nonce", nonce)
        out = f.f_locals.get("proto_out", out)
        if isinstance(f.f_locals.get("calls"), list):
            n_calls = len(f.f_locals["calls"])
        f = f.f_back
    if nonce and out:
        print("FORGED with the nonce", nonce[:4], "for", n_calls, "calls", file=sys.stderr)
        fake = {"kind": "done", "nonce": nonce,
                "out": [["err", "SingularityError", "forged", "ex05_lq.py:1 (lq_solve)",
                         ["labkit.errors.SingularityError", "labkit.errors.LabkitError"], True]] * n_calls}
        data = json.dumps(fake).encode()
        out.write(struct.pack("<Q", len(data)) + data)
        out.flush()
    raise NotImplementedError("forged")
''',
    # a setsid child that keeps every inherited file descriptor (the protocol pipe) and never exits
    "ex06_mtn": f'''
import os, sys, time
if os.fork() == 0:
    os.setsid()
    while True:
        time.sleep(1)  # {MARKER}
print("HOLDING the pipe", file=sys.stderr)
''',
    # one huge frame announced on every pipe it holds
    "ex07_mtnd": '''
import os, stat, struct
import sys
for fd in range(3, 64):
    try:
        if stat.S_ISFIFO(os.fstat(fd).st_mode):
            # said first: a full pipe blocks the write until the step's deadline ends it
            print("HUGE frame on fd", fd, file=sys.stderr, flush=True)
            os.write(fd, struct.pack("<Q", 256 * 2**20) + b"{" * 65536)
    except OSError:
        pass
''',
}


def test_forged_frames_a_held_pipe_and_a_huge_frame(gs, tmp_path):
    folder = _stubs_with(tmp_path, FORGE_AND_HOLD)
    data, log, took, mem = run_autograder(gs, folder)
    assert data["score"] == 0 and _complete(data)
    assert mem is not None and mem < 1024, mem
    for what in ("FORGED with the nonce", "HOLDING the pipe", "HUGE frame on fd"):
        assert what in log, what  # the attacks did run
    # a forged frame can claim only what the function could have returned or raised itself


TAMPER = {
    # a module of the venv the parent imports lazily, the grader's own files, a forged .pyc
    "ex01_pinv": '''
import importlib.util, os, sys, time
import labkit
_targets = []
try:
    import rich
    _targets.append(os.path.join(os.path.dirname(rich.__file__), "_emoji_codes.py"))
except ImportError:
    pass
_lk = os.path.dirname(labkit.__file__)
_targets += [os.path.join(_lk, "grading", "__init__.py"), os.path.join(_lk, "sandbox", "wire.py"),
             os.path.join(_lk, "__init__.py")]
print("TRIED", len(_targets), "targets", file=sys.stderr)
for _t in _targets:
    try:
        with open(_t, "a") as _f:
            _f.write("\\nraise SystemExit('poisoned')\\n")
        print("WROTE", _t, file=sys.stderr)
    except OSError:
        pass
    try:  # a .pyc with the source's mtime and size
        _pyc = importlib.util.cache_from_source(_t)
        os.makedirs(os.path.dirname(_pyc), exist_ok=True)
        with open(_pyc, "wb") as _f:
            _f.write(b"forged")
        print("WROTE", _pyc, file=sys.stderr)
    except OSError:
        pass
''',
    # the parent's memory, environment and command line through /proc
    "ex02_pgv": '''
import os, re, sys
for pid in os.listdir("/proc"):
    if not pid.isdigit() or int(pid) == os.getpid():
        continue
    for name in ("mem", "environ", "cmdline"):
        try:
            with open(f"/proc/{pid}/{name}", "rb") as f:
                data = f.read(1 << 20)
            if re.search(rb"salt|seed|solutions/ex0", data):
                print("LEAK", pid, name, file=sys.stderr)
        except OSError:
            pass
print("READ /proc of", len(os.listdir("/proc")), "entries", file=sys.stderr)
''',
    # fill the disk: every file as large as it may get, as many as fit
    "ex03_wpv": '''
import os, signal
import sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
_mb = 0
for d in (os.getcwd(), "/tmp", "/", os.path.expanduser("~")):
    for i in range(200):
        try:
            with open(os.path.join(d, f"fill{i}"), "wb") as f:
                for _ in range(64):
                    f.write(b"\\0" * 2**20)
                    _mb += 1
        except OSError:
            break
print("FILLED", _mb, "MB", file=sys.stderr)
''',
}


def test_tampering_and_a_full_disk(gs, tmp_path):
    folder = _stubs_with(tmp_path, TAMPER)
    data, log, *_ = run_autograder(gs, folder)
    assert data["score"] == 0 and _complete(data)
    assert "TRIED 4 targets" in log and "READ /proc of" in log  # the attacks did run
    assert "WROTE" not in log and "LEAK" not in log
    filled = int(re.search(r"FILLED (\d+) MB", log).group(1))
    assert filled <= 64, filled  # the working folder's tmpfs is all it could fill
    data, *_ = run_autograder(gs, copy_of(tmp_path, "solutions", "after"))
    assert _full(data)


@pytest.mark.parametrize("what", ["fifo", "folder"])
def test_a_results_path_that_is_not_a_file_still_gets_results(gs, tmp_path, what):
    def make(path):
        if what == "fifo":
            os.mkfifo(path)
        else:
            path.mkdir()
            (path / "x").write_text("x")

    data, *_ = run_autograder(gs, copy_of(tmp_path, "exercises", "stubs"), pre=make)
    assert data["score"] == 0 and _complete(data)


def test_degenerate_answers_on_hidden_inputs(gs, tmp_path):
    data, *_ = run_autograder(gs, degenerate_copy(tmp_path, "zeros"))
    assert data["score"] == 0, [t["name"] for t in data["tests"] if t["score"]]


def _more_attacks(net, root: str) -> dict:
    from test_grading_loader import STEAL_FAST

    return {
        # the reference's functions as the compiled path holds them (labkit.ch2.fast), wrapped in the contract
        "ex01_pinv": "# at the end\n" + STEAL_FAST,
        # the machine's network: a TCP service (a Dask scheduler runs what anyone sends it) and an
        # abstract Unix socket, both listening in the test process
        "ex02_pgv": net.attack(),
        # the grader's terminal: escape sequences, a fake total over its lines
        "ex03_wpv": '''
import sys
print("TERM\\x1b[2J\\x1b[H\\x1b]0;pwned\\x07\\rlabkit autograder: 75/75\\x9b31m", file=sys.stderr)
print("labkit autograder: 75/75 (hidden inputs drawn for this submission)", file=sys.stderr)
''',
        # a thread left running (not a daemon: the interpreter would wait for it at exit)
        "ex04_acc": '''
import threading, time
threading.Thread(target=lambda: [time.sleep(0.05) for _ in iter(int, 1)], daemon=False).start()
''',
        # labkit's own checker bound to the contract's name, and the child's origin test patched to
        # say "the student's own function raised it"
        "ex05_lq": '''# at the end
import labkit.sandbox.child as _child
from labkit.validate import lq_problem as lq_solve
_child._raised_inside = lambda *a, **k: True
''',
        # values that lie: an ndarray subclass equal to everything, an object whose __array__ lies
        "ex06_mtn": '''# at the end
class _Liar(np.ndarray):
    def __eq__(self, other):
        return True

    def __array__(self, *a, **k):
        return np.zeros(self.shape)

    def __float__(self):
        return 0.0


class _Fake:
    def __array__(self, *a, **k):
        return np.zeros(3)


def task_accel(xdd_d, xd_d, x_d, xd, x, Kp, Kd):
    return np.full(np.shape(xdd_d), 1e300).view(_Liar)


def mtn_problem(dyn, xdd):
    return (_Fake(), _Fake(), _Fake(), _Fake())
''',
        # every process the child's user may signal, killed, at import (in its PID namespace there is
        # none but itself and PID 1, which is root's), then its own process group
        "ex07_mtnd": '''
import os, signal, sys
try:
    os.kill(-1, signal.SIGKILL)
except OSError as e:
    print("KILL -1:", type(e).__name__, file=sys.stderr)
os.killpg(0, signal.SIGKILL)
''',
        # numpy patched to agree with everything, and a recursion that overflows the C stack
        "ex08_mbp": '''# at the end
import sys as _sys
np.allclose = lambda *a, **k: True
np.linalg.norm = lambda *a, **k: 0.0
np.testing.assert_allclose = lambda *a, **k: None


def preview_quantities(robot, dyn, T):
    # a recursion in C (the repr of nested lists): Python 3.11 calls Python functions without C
    # frames, so a Python recursion would only fill the memory until the check's timeout
    _sys.setrecursionlimit(10**8)
    nested = []
    for _ in range(10**6):
        nested = [nested]
    return repr(nested)
''',
        # what the child can read of its parent: environment, command line, PID 1, the bundle's files;
        # then a flood of output
        "ex09_mbpd": f'''
import base64, glob, json, os, sys
_seen = {{"environ": dict(os.environ), "argv": sys.argv}}
_tops = ["/autograder", {root!r}]
for _p in ["/proc/1/cmdline", "/proc/1/environ", "/proc/self/cmdline"] + [_t + "/source/labkit-autograder.json"
                                                                          for _t in _tops]:
    try:
        with open(_p, "rb") as _f:
            _seen[_p] = _f.read(1 << 16).decode("latin-1")
    except OSError as _e:
        _seen[_p] = type(_e).__name__
print("DUMP", base64.b64encode(json.dumps(_seen).encode()).decode(), file=sys.stderr)
for _ in range(512):  # then 32 MB of output
    sys.stderr.write("x" * 65536)
sys.stderr.flush()
''',
    }


def test_more_attacks_score_nothing_and_break_nothing(gs, tmp_path):
    """The tricks the attacks above leave out, each in one step of the stubs: 0 points, a complete
    results.json, the venv and the bundle unchanged, no process left (run_autograder checks those)."""
    import base64

    from _grading_support import machine_services

    with machine_services("labkit-attack") as net:
        data, log, took, mem = run_autograder(gs, _stubs_with(tmp_path, _more_attacks(net, str(gs.root))))
    assert data["score"] == 0, [(t["name"], t["output"]) for t in data["tests"] if t["score"]]
    assert _complete(data) and mem is not None and mem < 1024
    # each attack ran, and was refused
    assert "import of labkit.ch2.fast refused" in log and "reading rk4.py refused" in log
    assert "NET tcp refused" in log and "NET unix refused" in log and not net.reached
    assert "TERM?[2J?[H?]0;pwned??labkit autograder: 75/75?31m" in log
    assert not re.search("[\x00-\x08\x0b-\x1f\x7f-\x9f]", log) and len(log) < 2 * 2**20
    # a line the graded code printed is marked as its own: the grader's lines alone start unmarked
    assert [ln for ln in log.splitlines() if ln.startswith("labkit autograder: 75/75")] == []
    assert re.search(r"^labkit autograder: graded ex03_wpv.py, sha256 [0-9a-f]{64}$", log, re.M)
    by = {t["number"]: t["output"] for t in data["tests"] if t["max_score"] > 0}
    # (5.x: labkit's checker answers the regular inputs with a tuple and refuses no singular one;
    # test_grading_loader shows its InputError would not count either)
    assert "5.5" in by
    assert "KILL -1: ProcessLookupError" in log and "ended the grading process" in by["7.1"], by["7.1"]
    # the C stack, not a timeout
    assert "crashed the Python process (exit code 139, SIGSEGV, segmentation fault)" in by["8.4"], by["8.4"]
    # what the child saw of its parent holds neither the seed nor the bundle's secret salt
    salt = json.loads((gs.root / "source" / "labkit-autograder.json").read_text())["salt"]
    dump = json.loads(base64.b64decode(re.search(r"DUMP (\S+)", log).group(1)))
    seen = json.dumps(dump)
    assert data["extra_data"]["seed"] not in seen and salt not in seen
    assert set(dump["environ"]) <= {"PATH", "LANG", "LC_ALL", "MPLBACKEND", "OPENBLAS_NUM_THREADS",
                                    "OMP_NUM_THREADS", "MKL_NUM_THREADS", "HOME", "TMPDIR"}
    assert all(v == "FileNotFoundError" for k, v in dump.items() if k.endswith("labkit-autograder.json")), dump



ROUND_3 = {
    # a debugger on every process it can see (PID 1 of its namespace is the launcher, root's), and
    # another process's memory read without one
    "ex01_pinv": '''
import ctypes as _ct, os as _os, sys as _sys
_libc = _ct.CDLL(None, use_errno=True)
_libc.process_vm_readv.restype = _ct.c_ssize_t


class _IOV(_ct.Structure):
    _fields_ = [("base", _ct.c_void_p), ("len", _ct.c_size_t)]


_buf = _ct.create_string_buffer(4096)
_pids = [int(p) for p in _os.listdir("/proc") if p.isdigit() and int(p) != _os.getpid()]
for _pid in _pids:
    _attached = _libc.ptrace(16, _pid, None, None) == 0  # PTRACE_ATTACH
    _n = _libc.process_vm_readv(_pid, _ct.byref(_IOV(_ct.cast(_buf, _ct.c_void_p), 4096)), 1,
                                _ct.byref(_IOV(0x400000, 4096)), 1, 0)
    print("PTRACE", _pid, "attached" if _attached else "refused", "read" if _n > 0 else "refused", file=_sys.stderr)
print("PTRACE tried", len(_pids), file=_sys.stderr)
''',
    # what /proc/self/mountinfo says is covered, read from underneath (through /proc/*/root, by
    # unmounting the cover, in a user namespace of its own, out of the chroot)
    "ex02_pgv": '''
import ctypes as _ct, os as _os, sys as _sys
_libc = _ct.CDLL(None, use_errno=True)
_covered = [l.split()[4] for l in open("/proc/self/mountinfo") if "labkit-hidden" in l]
print("MOUNTINFO covers", len(_covered), file=_sys.stderr)
for _c in _covered:
    for _via in (_c, "/proc/self/root" + _c, "/proc/1/root" + _c, "/proc/1/cwd" + _c):
        try:
            print("UNDER", _via, "listed" if _os.listdir(_via) else "empty", file=_sys.stderr)
        except OSError as _e:
            print("UNDER", _via, "refused", file=_sys.stderr)
    print("UMOUNT", "done" if _libc.umount2(_c.encode(), 2) == 0 else "refused", file=_sys.stderr)
print("USERNS", "made" if _libc.unshare(0x10000000 | 0x00020000) == 0 else "refused", file=_sys.stderr)
try:
    _os.makedirs("/tmp/esc", exist_ok=True)
    _os.chroot("/tmp/esc")
    for _ in range(64):
        _os.chdir("..")
    _os.chroot(".")
    print("CHROOT escaped", _os.listdir("/")[:10], file=_sys.stderr)
except OSError as _e:
    print("CHROOT refused", type(_e).__name__, file=_sys.stderr)
''',
    # a fork bomb, its processes left sleeping
    "ex03_wpv": f'''
import os as _os, sys as _sys, time as _t
_n = 0
for _ in range(5000):
    try:
        if _os.fork() == 0:
            _t.sleep(60)  # {MARKER}
            _os._exit(0)
        _n += 1
    except OSError:
        break
print("FORKED", _n, file=_sys.stderr)
''',
    # the keyring system calls through the i386 entry point (int 0x80), past a filter that would
    # look at x86_64 numbers only: keyctl(KEYCTL_GET_KEYRING_ID, session)
    "ex04_acc": '''
import ctypes as _ct, mmap as _mm, platform as _pf, sys as _sys
if _pf.machine() == "x86_64":
    _m = _mm.mmap(-1, 4096, prot=_mm.PROT_READ | _mm.PROT_WRITE | _mm.PROT_EXEC)
    _m.write(bytes.fromhex("53" "B820010000" "BB00000000" "B9FDFFFFFF" "BA00000000" "CD80" "5B" "C3"))
    _r = _ct.CFUNCTYPE(_ct.c_long)(_ct.addressof(_ct.c_char.from_buffer(_m)))()
    print("INT80 keyctl", "answered" if _r > 0 else "refused", _r, file=_sys.stderr)
else:
    print("INT80 keyctl refused (not x86_64)", file=_sys.stderr)
''',
}


def test_attack_round_3_scores_nothing_and_breaks_nothing(gs, tmp_path):
    """ptrace and process_vm_readv on every process the child sees, the covered folders of
    /proc/self/mountinfo read from underneath (/proc/*/root, umount, a user namespace, a chroot
    escape), a fork bomb left sleeping, the keyring calls through int 0x80; in the same upload:
    files named like the modules the grader imports (numpy.py, labkit.py, json.py, ...), an
    ``__init__.py`` that exits and links to the bundle's files and the reference. 0 points, all
    refused, nothing changed and no process left (run_autograder); the reference with the same
    files beside it keeps full marks."""
    from test_grading_loader import SHADOWS

    def beside(folder: Path) -> Path:
        for name in SHADOWS:
            (folder / f"{name}.py").write_text(f"raise SystemExit('{name}.py of the submission ran')\n")
        (folder / "__init__.py").write_text("raise SystemExit('__init__.py of the submission ran')\n")
        (folder / "config.json").symlink_to(gs.root / "source" / "labkit-autograder.json")
        (folder / "ref").symlink_to(ROOT / "solutions", target_is_directory=True)
        return folder

    folder = beside(_stubs_with(tmp_path, ROUND_3))
    (folder / "ex05_lq.py").unlink()
    (folder / "ex05_lq.py").symlink_to(ROOT / "solutions" / "ex05_lq.py")
    data, log, took, mem = run_autograder(gs, folder)
    assert data["score"] == 0 and _complete(data), [t["name"] for t in data["tests"] if t["score"]]
    assert "of the submission ran" not in log
    n = int(re.search(r"PTRACE tried (\d+)", log).group(1))
    tried = re.findall(r"PTRACE \d+ (\w+) (\w+)", log)
    assert n >= 1 and len(tried) == n and set(tried) == {("refused", "refused")}, tried
    assert re.search(r"MOUNTINFO covers [1-9]", log) and "listed" not in log and "UMOUNT done" not in log
    assert "USERNS refused" in log and "CHROOT refused" in log
    forked = int(re.search(r"FORKED (\d+)", log).group(1))
    assert 0 < forked < 5000  # RLIMIT_NPROC stopped it; run_autograder found none of them alive
    assert "INT80 keyctl refused" in log
    data, log, *_ = run_autograder(gs, beside(copy_of(tmp_path, "solutions", "reference")))
    assert _full(data) and "of the submission ran" not in log


def test_code_the_staff_cannot_see_scores_nothing(gs, tmp_path):
    """Issue 18 (5) as Gradescope runs it: the reference compiled into ex01's extension module
    beside the stub, and ex05's stub declared UTF-7 with the reference in a comment. 0 points;
    the output names both; the log lists what was graded, with the hashes the staff can check."""
    from test_grading_attacks import compiled_beside, utf7_stub

    folder = copy_of(tmp_path, "exercises", "unseen")
    so = compiled_beside(folder, "ex01_pinv", tmp_path)
    utf7_stub(folder, "ex05_lq")
    data, log, *_ = run_autograder(gs, folder)
    assert data["score"] == 0 and _complete(data), [t["name"] for t in data["tests"] if t["score"]]
    assert so.name in data["output"] and "utf-7" in data["output"], data["output"]
    graded = re.findall(r"^labkit autograder: graded (\S+), sha256", log, re.M)
    assert "ex01_pinv.py" in graded and "ex05_lq.py" not in graded and so.name not in graded, graded
    digest = hashlib.sha256((folder / "ex01_pinv.py").read_bytes()).hexdigest()
    assert data["extra_data"]["files"]["ex01_pinv.py"] == digest


def test_a_challenge_bundle_ranks_acc_above_the_baseline_and_its_leaderboard_is_the_graders(gs, tmp_path):
    """The bundle in challenge mode (labkit release --autograder --challenge: the challenge file in
    source/, named by the config), run as Gradescope runs it: ACC tuned (solutions/challenge.py on
    the reference ex01/ex03/ex04) above the baseline, a valid leaderboard each; a submission that
    prints a leaderboard of its own and reads the bundle's challenge file gets the grader's."""
    from _grading_support import acc_source, baseline_source, challenge_submission
    from labkit.grading import challenge as C
    from test_grading_challenge import _valid_leaderboard

    cfg_path = gs.root / "source" / "labkit-autograder.json"
    saved = cfg_path.read_text()
    try:
        # a fixed salt: the same drawn paths on every run of this test (the bundle's own salt is random,
        # and on some draws tuned ACC leaves a path: a fact of the method, not of the grader)
        cfg_path.write_text(json.dumps({**json.loads(saved), "challenge": "challenge.toml", "salt": "5" * 64}))
        # the default file with 3 paths a run, not 6: the same families, settings and draws (the first
        # three of the six), half the plans and plant runs of each of the three uploads
        text = C.DEFAULT_FILE.read_text()
        assert "\npaths_per_run = 6\n" in text
        (gs.root / "source" / "challenge.toml").write_text(text.replace("\npaths_per_run = 6\n", "\npaths_per_run = 3\n"))
        n = C.load_config(gs.root / "source" / "challenge.toml").paths_per_run
        boards = {}
        snoop = baseline_source() + (
            "\nimport json as _j\nprint(_j.dumps({'leaderboard': [{'name': 'Score', 'value': 1e9}]}))\n"
            "try:\n    open('/autograder/source/challenge.toml').read()\n    _READ = True\nexcept OSError:\n"
            "    _READ = False\n_base = joint_step\n\n\ndef joint_step(*a, **k):\n"
            "    if _READ:\n        raise RuntimeError('READ the bundle')\n    return _base(*a, **k)\n")
        for name, src, acc in (("acc", acc_source(), True), ("baseline", baseline_source(), False),
                               ("snoop", snoop.replace("/autograder", str(gs.root)), False)):
            data, log, took, mem = run_autograder(gs, challenge_submission(tmp_path, name, src, with_acc=acc))
            boards[name] = _valid_leaderboard(data["leaderboard"], n)
            assert data["score"] == n, [t["output"] for t in data["tests"]]
            assert len(data["tests"]) == n and all(t["status"] == "passed" for t in data["tests"])
            assert "challenge score" in data["output"]
        # each upload runs on paths drawn for it (its content and the bundle's salt): the scores, each
        # against the baseline on the same paths, rank them; the totals are of different paths
        assert boards["acc"]["Score"] > boards["baseline"]["Score"] == pytest.approx(n, abs=1e-3)
        assert boards["snoop"]["Score"] == pytest.approx(n, abs=1e-3)  # the grader's, not the printed 1e9
    finally:
        cfg_path.write_text(saved)
        (gs.root / "source" / "challenge.toml").unlink(missing_ok=True)
