"""The student handout (``labkit release --student``), built in a temporary folder and installed
in a fresh venv: it holds no solution code (every solution function's body is searched for) and
no reference value in readable form, grades the reference copied into its exercises to full
marks on the practice checks and the untouched stubs to 0, and runs ``labkit plan`` once ex01 and
ex02 are filled in."""
from __future__ import annotations

import ast
import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from _grading_support import ROOT, contract_functions
from labkit.cli import main
from labkit.sandbox import launch


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    base = tmp_path_factory.mktemp("handout")
    out = base / "handout"
    assert main(["release", "--student", str(out)]) == 0
    venv = base / "venv"
    subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", "--without-pip", str(venv)],
                   check=True)
    (site,) = list((venv / "lib").glob("python*/site-packages"))
    # the dependencies of this run (an offline stand-in for pip install's downloads), numba not among
    # them: a handout does not install it, and nothing a student runs needs it
    blocked = base / "no-numba"
    (blocked / "numba").mkdir(parents=True)
    (blocked / "numba" / "__init__.py").write_text("raise ImportError('numba is not installed in a handout')\n")
    (site / "labkit-deps.pth").write_text("\n".join([str(blocked), *launch.child_sys_path()]) + "\n")
    # the console script pip writes for the handout's dev extra (pytest), which the .pth cannot give
    script = venv / "bin" / "pytest"
    script.write_text(f"#!{venv / 'bin' / 'python'}\nimport sys\nimport pytest\nsys.exit(pytest.console_main())\n")
    script.chmod(0o755)
    # the build backend (setuptools) from this run's environment, as tests/docs/test_packaging.py builds
    # the wheel: no isolated build environment installed for it first (offline, 2 s a handout)
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "-q",
                        "--disable-pip-version-check", "--no-deps", "--no-build-isolation", "-e", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
    return out, venv


def _labkit(handout, *args, timeout=300):
    out, venv = handout
    return subprocess.run([str(venv / "bin" / "labkit"), *args], capture_output=True, text=True, cwd=out,
                          timeout=timeout, env={"PATH": "/usr/bin:/bin", "HOME": "/root", "MPLBACKEND": "Agg"})


def _body_lines(src: str) -> set:
    """The lines of every function body of a module (docstrings left out), stripped, long enough
    to be code that says something."""
    tree = ast.parse(src)
    lines = src.splitlines()
    out = set()
    for node in ast.walk(tree):
        if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        body = node.body
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
            body = body[1:]
        for stmt in body:
            for ln in lines[stmt.lineno - 1:stmt.end_lineno]:
                t = ln.strip()
                if len(t) >= 25 and not t.startswith(("#", '"', "'")):
                    out.add(t)
    return out


def _text_files(folder: Path):
    for p in folder.rglob("*"):
        if p.is_file() and "egg-info" not in str(p) and "__pycache__" not in p.parts:
            try:
                yield p, p.read_text()
            except UnicodeDecodeError:
                yield p, None


def _bodies(src: str) -> list:
    """Every function body of a module (docstring left out), whitespace collapsed."""
    tree = ast.parse(src)
    lines = src.splitlines()
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                body = body[1:]
            if body:
                text = "\n".join(lines[body[0].lineno - 1:body[-1].end_lineno])
                out.append(re.sub(r"\s+", " ", text).strip())
    return out


def test_the_handout_holds_no_solution_code(handout):
    """Every function body of solutions/ and of the grader's oracles, whole and line by line (the
    lines no file the handout may hold has anyway), searched in every file of the handout."""
    out, venv = handout
    assert not (out / "solutions").exists() and not (out / "labkit" / "solutions").exists()
    assert not (out / "labkit" / "grading" / "oracles.py").exists()
    from labkit.grading import oracles

    sources = list((ROOT / "solutions").glob("ex0*.py")) + [Path(oracles.__file__)]
    # lines any handout file may hold: those of the package and the stubs outside the secret files
    allowed = set()
    for f in list((ROOT / "labkit").rglob("*.py")) + list((ROOT / "exercises").glob("*.py")):
        if f.resolve() not in {x.resolve() for x in sources}:
            allowed |= {ln.strip() for ln in f.read_text().splitlines()}
    secret_lines, bodies = set(), []
    for f in sources:
        src = f.read_text()
        secret_lines |= {ln for ln in _body_lines(src) if ln not in allowed}
        bodies += [b for b in _bodies(src) if len(b) >= 40]
    assert len(secret_lines) > 100 and len(bodies) > 40  # the search looks for a lot
    found = []
    for p, text in _text_files(out):
        if text is None:  # the docs' figures are the only binary files a handout may hold
            assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "docs" in p.relative_to(out).parts, \
                f"{p}: a binary file in the handout"
            continue
        flat = re.sub(r"\s+", " ", text)
        found += [(str(p.relative_to(out)), ln) for ln in secret_lines if ln in text]
        found += [(str(p.relative_to(out)), b[:60]) for b in bodies if b in flat]
    assert not found, found[:10]
    # nor another copy of the reference's math under other code: labkit/ch2/fast (a compiled copy
    # of ex01-ex04 for --impl solutions) once shipped weighted_pinv, torque_weight, q_gamma and the
    # method right-hand sides; no module outside exercises/ defines a function of the contract
    assert not (out / "labkit" / "ch2" / "fast").exists() and not (out / "labkit" / "ch3" / "compiled.py").exists()
    contract = {f for fs in contract_functions().values() for f in fs}
    copies = [(str(p.relative_to(out)), n.name) for p in out.rglob("*.py") if "exercises" not in p.parts
              for n in ast.walk(ast.parse(p.read_text())) if isinstance(n, ast.FunctionDef) and n.name in contract]
    assert not copies, copies
    assert "labkit.ch2.fast" not in (out / "Makefile").read_text()
    for mod in ("labkit.solutions", "solutions", "labkit.ch2.fast", "labkit.ch3.compiled"):
        p = subprocess.run([str(venv / "bin" / "python"), "-c", f"import {mod}"], capture_output=True, text=True,
                           cwd=out)
        assert p.returncode != 0 and f"No module named '{mod}'" in p.stderr, mod


def _reference_values() -> list:
    """Every reference value of the practice checks, as the reference solutions compute them."""
    from labkit import grading, impl
    from labkit.grading.core import Context

    ctx, vals = Context("practice", ref=impl.load("solutions")), []
    for c in grading.all_checks():
        ctx.begin(c.number)
        c.build(ctx)
        for x in ctx.refs:
            for part in (x if isinstance(x, tuple) else (x,)):
                if part is not None:
                    vals.extend(np.asarray(part, float).ravel().tolist())
    return vals


NUMBER = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?|-?\d+[eE][-+]?\d+")


def _rounded(x: float, digits: int = 10):
    if x == 0 or not math.isfinite(x):
        return None
    return float(f"{x:.{digits - 1}e}")


def test_the_handout_holds_no_reference_value_in_readable_form(handout):
    out, _ = handout
    refs = {_rounded(x) for x in _reference_values() if abs(x) > 1e-6}
    refs.discard(None)
    assert len(refs) > 1000
    seen = set()
    for p, text in _text_files(out):
        for m in NUMBER.findall(text or ""):
            digits = len(re.sub(r"[^0-9]", "", m.split("e")[0].split("E")[0]).lstrip("0"))
            if digits >= 10:
                seen.add(_rounded(float(m)))
    leaked = refs & seen
    assert not leaked, sorted(leaked)[:10]
    data = json.loads((out / "labkit" / "grading" / "practice.json").read_text())
    assert data["format"] == 2 and len(data["checks"]) > 40


def test_practice_checks_full_marks_for_the_reference_and_zero_for_the_stubs(handout):
    out, _ = handout
    p = _labkit(handout, "grade", "--json", "--no-results")
    assert p.returncode == 0, p.stderr[-2000:]
    d = json.loads(p.stdout)
    assert d["score"] == 0 and d["max_score"] > 0 and d["extra_data"]["inputs"] == "practice"
    saved = {f.name: f.read_text() for f in (out / "exercises").glob("ex[0-9][0-9]_*.py")}
    try:
        for f in (ROOT / "solutions").glob("ex[0-9][0-9]_*.py"):
            shutil.copy(f, out / "exercises" / f.name)
        p = _labkit(handout, "grade", "--json", "--no-results")
        assert p.returncode == 0, p.stderr[-2000:]
        d = json.loads(p.stdout)
        assert d["score"] == d["max_score"] > 0, [t["output"] for t in d["tests"] if t["status"] != "passed"]
        assert {t["visibility"] for t in d["tests"]} == {"visible"}
    finally:
        for name, text in saved.items():
            (out / "exercises" / name).write_text(text)
    p = _labkit(handout, "grade", "--inputs", "hidden", "--no-results")
    assert p.returncode == 2 and "needs the reference solutions" in p.stderr and "Traceback" not in p.stderr


@pytest.mark.slow  # a whole search / bundle / handout run: the full suite, not the quick lane
def test_the_challenge_runs_in_the_handout_on_its_practice_paths(handout, tmp_path):
    """The baseline challenge file of a fresh handout scores 1 a practice path (the handout's stored
    baselines), and labkit grade --challenge prints t_f per path and the total, with the figures."""
    out, _ = handout
    # one grading: its text on stdout, its results.json (what --json prints: the same to_gradescope()) in --out
    p = _labkit(handout, "grade", "--challenge", "--out", str(tmp_path / "figs"))
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.splitlines()
    from labkit.grading.challenge import load_config

    n = load_config().paths_per_run
    assert "practice inputs" in lines[0]
    assert sum(ln.startswith("path ") and "score 1.000" in ln for ln in lines) == n, p.stdout
    text = " ".join(p.stdout.split())
    assert "Total: t_f " in text and f"over {n} paths; score {n:.3f}" in text, p.stdout
    assert len(list((tmp_path / "figs").glob("challenge_path*.png"))) == n
    board = json.loads((tmp_path / "figs" / "results.json").read_text())["leaderboard"]
    assert board[0] == {"name": "Score", "value": float(n), "order": "desc"}


def test_plan_runs_on_the_students_code_once_ex01_and_ex02_are_filled_in(handout):
    out, _ = handout
    p = _labkit(handout, "plan", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--json")
    assert p.returncode == 2 and "not written yet: ex01-ex10" in p.stderr and "Traceback" not in p.stderr
    saved = {n: (out / "exercises" / n).read_text() for n in ("ex01_pinv.py", "ex02_pgv.py")}
    try:
        for n in saved:
            shutil.copy(ROOT / "solutions" / n, out / "exercises" / n)
        p = _labkit(handout, "plan", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--json")
        assert p.returncode == 0, p.stderr[-2000:]
        assert "running --impl exercises" in p.stderr and "not written yet: ex03-ex10 (" in p.stderr
        assert json.loads(p.stdout)["tf"] > 0
    finally:
        for n, text in saved.items():
            (out / "exercises" / n).write_text(text)


def test_demo_leaves_out_what_needs_the_reference_and_says_what_is_not_implemented(handout, tmp_path):
    p = _labkit(handout, "demo", "--quick", "--json", "--out", str(tmp_path / "demo"))
    assert "Traceback" not in p.stderr
    assert "running --impl exercises" in p.stderr and "not written yet: ex01-ex10 (" in p.stderr
    steps = {s["name"]: s for s in json.loads(p.stdout)["steps"]}
    # no reproduce, no grading of the solutions: the first method of each chapter on the student's code
    assert sorted(steps) == ["execute-lwr4", "grade-exercises", "plan-pgv", "track-mtn"]
    assert steps["grade-exercises"]["status"] == "ran"
    # the untouched stubs cannot plan: those steps wait for the steps they call, and are no failure
    assert {n: s["status"] for n, s in steps.items() if n != "grade-exercises"} == dict.fromkeys(
        ["execute-lwr4", "plan-pgv", "track-mtn"], "skipped")
    # every step file the run waits for, not only the one whose stub raised first
    assert steps["execute-lwr4"]["reason"] == SKIP_LINE.removeprefix("skipped: ").replace(
        "exercises/ex04_acc.py is", "exercises/ex01_pinv.py and exercises/ex04_acc.py are")
    assert p.stderr.count("labkit: running --impl exercises") == 1  # once, not once a step
    assert p.returncode == 0


#: what the demo says of its LWR step until ex04 is written (the stub ACC's start meets first), ex01 written
SKIP_LINE = "skipped: until exercises/ex04_acc.py is written: ex04: implement initial_pseudo_velocity (eq. 2.30)"


def test_make_demo_runs_what_the_students_steps_allow(handout, tmp_path):
    """ex01 and ex02 written: PGV on the 3R line runs on them, the LWR step (ACC, ex04) and MTN
    (ex05, ex06) are skipped in one line each, the grader's section names the student's code, and the
    demo exits 0 (it failed on every handout before; then it ran none of the student's methods)."""
    out, _ = handout
    saved = {n: (out / "exercises" / n).read_text() for n in ("ex01_pinv.py", "ex02_pgv.py")}
    try:
        for n in saved:
            shutil.copy(ROOT / "solutions" / n, out / "exercises" / n)
        p = _labkit(handout, "demo", "--quick", "--out", str(tmp_path / "demo"))
    finally:
        for n, text in saved.items():
            (out / "exercises" / n).write_text(text)
    assert p.returncode == 0, (p.stdout[-2000:], p.stderr[-2000:])
    lines = p.stdout.splitlines()
    assert SKIP_LINE in lines, p.stdout
    assert "The grader on your exercises (your code in ex01_pinv, ex02_pgv)" in p.stdout
    assert "untouched" not in p.stdout and "failed" not in p.stdout + p.stderr
    assert any(ln.startswith("2 of 4 steps ran in ") and "2 skipped until the steps they call are written" in ln
               for ln in lines), p.stdout
    assert any(ln.startswith("ran: t_f = ") and "s (TOPP on the joint path)" in ln for ln in lines), p.stdout
    status = {s["name"]: s["status"] for s in json.loads((tmp_path / "demo" / "summary.json").read_text())["steps"]}
    assert status == {"plan-pgv": "ran", "track-mtn": "skipped", "execute-lwr4": "skipped", "grade-exercises": "ran"}
    assert list((tmp_path / "demo" / "plan-pgv").glob("*_phase.png"))  # its figures, as labkit plan writes them


#: in a handout, what needs the reference: the one line each says (exit 2), before any work
NO_REFERENCE = "the reference solutions are not installed here (a student handout has none); "
INSTRUCTOR_ONLY = {
    "reproduce": "it is an instructor command (the thesis' tables and figures on the reference); run your own "
                 "steps with labkit plan or labkit track",
    "bench": "it is an instructor command (it times the reference's hot paths against labkit's goals)",
}
REFUSED = [
    (("reproduce", "table-2.1", "--quick"), f"error: labkit reproduce: {NO_REFERENCE}{INSTRUCTOR_ONLY['reproduce']}"),
    (("reproduce", "table-2.8", "--quick"), f"error: labkit reproduce: {NO_REFERENCE}{INSTRUCTOR_ONLY['reproduce']}"),
    (("reproduce", "fig-3.3", "--quick"), f"error: labkit reproduce: {NO_REFERENCE}{INSTRUCTOR_ONLY['reproduce']}"),
    (("bench", "--quick"), f"error: labkit bench: {NO_REFERENCE}{INSTRUCTOR_ONLY['bench']}"),
    (("plan", "--impl", "solutions"), f"error: --impl solutions: {NO_REFERENCE}run with --impl exercises or your folder"),
    (("sweep", "--robot", "planar3r", "--method", "pgv", "--axis", "delta=0:1:2", "--workers", "1", "--impl", "solutions"),
     f"error: --impl solutions: {NO_REFERENCE}run with --impl exercises or your folder"),
    (("study-preview", "--impl", "solutions", "--robot", "planar3r-hs", "--lines", "1"),
     f"error: --impl solutions: {NO_REFERENCE}run with --impl exercises or your folder"),
    (("grade", "--impl", "solutions"), f"error: --impl solutions: {NO_REFERENCE}grade --impl exercises or your own folder"),
    (("track", "--robot", "planar3r-hs", "--task", "long", "--method", "mtn", "--impl", "exercises", "--check-qp"),
     f"error: --check-qp: {NO_REFERENCE}it checks each step's closed form against the reference's OSQP solve; "
     "drop --check-qp"),
]


#: run in the handout's venv, from the handout's folder: labkit's main() on each argv of the JSON list
#: argv[1], one after the other in this one interpreter (as conftest.labkit_inprocess runs it): prints
#: [exit code as the shell sees it, stdout, stderr, ./results.json's text after it] for each, as JSON
MAIN_EACH = r'''
import contextlib, io, json, sys
from labkit.cli import main
done = []
for argv in json.loads(sys.argv[1]):
    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        try:
            code = main(argv) or 0
        except SystemExit as x:
            code = 0 if x.code is None else x.code if isinstance(x.code, int) else 1
    done.append([code, o.getvalue(), e.getvalue(), open("results.json").read()])
print(json.dumps(done))
'''


def test_what_needs_the_reference_refuses_in_one_line(handout):
    """reproduce and bench crashed in labkit.ch2.fast's import (exit 70) or named a failed import,
    plan --impl solutions crashed alike, and a sweep counted every point refused with exit 0: now
    each says what is missing and what to do instead."""
    out, venv = handout
    mark = "the student's last grade\n"
    (out / "results.json").write_text(mark)  # a refused command must not replace it
    try:
        # the first as the handout's console script (the process's exit code and streams), the others
        # through its main() in one interpreter of the handout's venv, not one started for each
        (args, line), rest = REFUSED[0], REFUSED[1:]
        p = _labkit(handout, *args, timeout=120)
        assert (p.returncode, p.stderr.strip().splitlines(), p.stdout) == (2, [line], ""), args
        assert (out / "results.json").read_text() == mark, args
        p = subprocess.run([str(venv / "bin" / "python"), "-c", MAIN_EACH, json.dumps([list(a) for a, _ in rest])],
                           capture_output=True, text=True, cwd=out, timeout=300,
                           env={"PATH": "/usr/bin:/bin", "HOME": "/root", "MPLBACKEND": "Agg"})
        assert p.returncode == 0 and "Traceback" not in p.stderr, p.stderr[-2000:]
        for (args, line), (code, stdout, stderr, after) in zip(rest, json.loads(p.stdout), strict=True):
            assert (code, stderr.strip().splitlines(), stdout) == (2, [line], ""), args
            assert after == mark, args
    finally:
        (out / "results.json").unlink()


def test_study_preview_counts_no_missing_step_as_unstable(handout):
    """On the stubs it printed every setting 100 % unstable and exit 0: the stubs' NotImplementedError
    was counted as the settings' instability. It runs on the student's code and says what to write."""
    p = _labkit(handout, "study-preview", "--robot", "planar3r-hs", "--lines", "1", timeout=120)
    assert p.returncode == 2 and p.stdout == "", p.stdout[-2000:]
    assert " ".join(p.stderr.split()).endswith(
        "error: --impl exercises: ex06: implement task_accel (eq. 3.12); still to write for MBP: lq_solve (ex05); "
        "preview_quantities, preview_cost, preview_constraint, mbp_problem (ex08)"), p.stderr
    assert "running --impl exercises" in p.stderr


def test_the_handouts_docs_say_what_needs_the_reference(handout):
    """The handout's docs name labkit reproduce (results.md throughout), labkit bench and --impl
    solutions, which refuse there: each page that names one says so under its title."""
    out, _ = handout
    from labkit.grading.release import NEEDS_REFERENCE

    noted = []
    for page in sorted((out / "docs").glob("*.md")):
        head = page.read_text().split("\n")[:3]
        if any(n in page.read_text() for n in NEEDS_REFERENCE):
            noted.append(page.name)
            assert head[0].startswith("# ") and head[2].startswith("> **In this handout:** "), (page.name, head)
        else:
            assert "In this handout" not in page.read_text(), page.name
    assert {"results.md", "sweep.md", "robots.md"} <= set(noted)
    results = (out / "docs" / "results.md").read_text().split("\n")[2]
    assert results == ("> **In this handout:** `labkit reproduce`, `--impl solutions` and `--check-qp`, named on this "
                       "page, run the "
                       "reference solutions, which a student handout does not hold: here they refuse, saying so. The "
                       "numbers on this page are the course's runs of the reference, not something to re-run here. "
                       "Your own code runs with `labkit plan`, `labkit track` and the other commands (on "
                       "`exercises/`, their default here).")


def test_the_handouts_own_tests_run(handout):
    out, venv = handout
    p = subprocess.run([str(venv / "bin" / "python"), "-m", "pytest", "-o", "addopts=", "-q", "tests/test_exercises.py"],
                       cwd=out, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout[-2000:]
    assert "10 skipped" in p.stdout  # every step still the stub (ex01-ex10)
    # a step begun runs its checks: ex01 with joint_range_term still the stub fails, naming it
    f = out / "exercises" / "ex01_pinv.py"
    saved, body = f.read_text(), "    return null_space_projector(J).dot(weight * joint_range_gradient(q, q_min, q_max))\n"
    try:
        f.write_text((ROOT / "solutions" / "ex01_pinv.py").read_text().replace(
            body, "    raise NotImplementedError('ex01: implement joint_range_term')\n"))
        p = subprocess.run([str(venv / "bin" / "python"), "-m", "pytest", "-o", "addopts=", "-q",
                            "tests/test_exercises.py", "-k", "ex01"], cwd=out, capture_output=True, text=True, timeout=300)
    finally:
        f.write_text(saved)
    assert p.returncode == 1 and "1 failed" in p.stdout, p.stdout[-2000:]
    assert "not implemented yet: ex01_pinv.joint_range_term" in p.stdout and "1.7 " in p.stdout, p.stdout[-2000:]


#: what only the course staff run: a student's README must not send them there
INSTRUCTOR = re.compile(r"solutions|labkit (release|reproduce|bench)\b|--batch|--gradebook|--scheduler|--inputs hidden|"
                        r"--seed|autograder|oracle")


def test_the_handouts_readme_and_docs_are_the_students(handout):
    """Its own README (install, the steps, the self-checks, the lab book, submitting), only the docs
    a student reads, and every page they link is in the handout."""
    out, _ = handout
    readme = (out / "README.md").read_text()
    for section in ("## Install", "## The steps", "## Check yourself", "## The lab book", "## Submit"):
        assert section in readme, section
    assert not INSTRUCTOR.search(readme), INSTRUCTOR.search(readme)
    assert "make lab" in readme and "labkit grade --step" in readme
    from labkit.grading.release import HANDOUT_DOCS

    assert sorted(p.name for p in (out / "docs").iterdir()) == sorted(HANDOUT_DOCS)
    for page in [out / "README.md", out / "exercises" / "README.md", *(out / "docs").glob("*.md")]:
        for target in re.findall(r"\]\(([^)\s#]+)(?:#[^)]*)?\)", page.read_text()):
            if not re.match(r"[a-z]+:", target):
                assert (page.parent / target).exists(), (page.relative_to(out), target)
    # the table of equations names the exercises, never a file the handout has not
    files = re.findall(r"\| ((?:exercises|labkit|solutions)/[\w/]+\.py) \|", (out / "docs" / "equations.md").read_text())
    assert files and all((out / f).is_file() for f in files), [f for f in files if not (out / f).is_file()]


#: run in the handout's venv: every name a stub's docstrings refer to (:func:`…`, ``…``, labkit.…,
#: the examples' imports) resolves there; prints those that do not
REFERENCES = r'''
"""Every name a stub's docstrings refer to, resolved in this Python (run in the handout's venv,
from the handout's folder): prints one line per name that does not resolve."""
import ast
import builtins
import importlib
import re
import sys
from pathlib import Path

import numpy as np

from labkit.model.robot import Dynamics, Robot

folder = Path(sys.argv[1])
steps = {p.stem: ast.parse(p.read_text()) for p in sorted(folder.glob("ex*.py"))}
defined = {s: {n.name for n in t.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
           | {a.asname or a.name for n in t.body if isinstance(n, (ast.Import, ast.ImportFrom)) for a in n.names}
           | {t_.id for n in t.body if isinstance(n, ast.Assign) for t_ in n.targets if isinstance(t_, ast.Name)}
           for s, t in steps.items()}
ROOTS = {"np": np, "numpy": np, "robot": Robot, "r": Robot, "dyn": Dynamics}


def attr_chain(obj, parts):
    for p in parts:
        if not hasattr(obj, p):
            return False
        obj = getattr(obj, p)
    return True


def importable(dotted):
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            mod = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        return attr_chain(mod, parts[i:])
    return False


def resolves(step, name, params, modules=()):
    name = re.sub(r"\(.*$", "", name)  # robot.h(q, q') -> robot.h
    if any(importable(f"{m}.{name}") for m in modules):  # named beside its module: (labkit.ch3.methods, X.y)
        return True
    parts = name.split(".")
    head = parts[0]
    if head in steps:  # another step: ex08_mbp.mbp_problem
        return len(parts) == 2 and parts[1] in defined[head]
    if head in ROOTS:
        return attr_chain(ROOTS[head], parts[1:])
    if head == "labkit":
        return importable(name)
    if len(parts) == 1:
        return (head in params or head in defined[step] or hasattr(builtins, head)
                or any(head in d for d in defined.values()))
    return head in defined[step] and attr_chain(importlib.import_module(f"exercises.{step}"), parts)


bad = []
for step, tree in steps.items():
    params = {a.arg for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) for a in n.args.args + n.args.kwonlyargs}
    docs = [ast.get_docstring(tree) or ""] + [ast.get_docstring(n) or "" for n in ast.walk(tree)
                                              if isinstance(n, ast.FunctionDef)]
    for doc in docs:
        names = re.findall(r":(?:func|class|mod|meth|data|attr):`~?([^`]+)`", doc)
        names += re.findall(r"``([A-Za-z_][\w.]*(?:\([^`]*\))?)``", doc)
        names += re.findall(r"(?<![\w.`])(labkit(?:\.\w+)+)", doc)
        for line in doc.splitlines():  # the examples' imports
            m = re.match(r"\s*>>> from ([\w.]+) import (.+)", line) or re.match(r"\s*>>> import ([\w.]+)()", line)
            if m:
                names += [m.group(1)] if not m.group(2) else [f"{m.group(1)}.{x.strip().split(' as ')[0]}"
                                                              for x in m.group(2).split(",")]
        modules = [n for n in names if n.startswith("labkit.") and importable(n)]
        for n in names:
            ok = importable(n) if n.startswith(("labkit.", "numpy")) and "(" not in n else resolves(step, n, params,
                                                                                                    modules)
            if not ok:
                bad.append(f"{step}: {n}")
print("\n".join(sorted(set(bad))))
print(f"CHECKED {len(steps)} stubs")
'''


def test_every_name_a_stub_refers_to_resolves_in_the_handout(handout):
    out, venv = handout
    p = subprocess.run([str(venv / "bin" / "python"), "-c", REFERENCES, str(out / "exercises")], capture_output=True,
                       text=True, cwd=out, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    n = len(list((out / "exercises").glob("ex*.py")))
    assert p.stdout.strip().endswith(f"CHECKED {n} stubs") and p.stdout.strip().splitlines()[:-1] == [], p.stdout


def test_numba_is_not_required(handout):
    """Only the compiled paths use numba and a handout has none: its pyproject does not install it,
    and every other test of this file runs where it cannot be imported."""
    import tomllib

    out, venv = handout
    project = tomllib.loads((out / "pyproject.toml").read_text())["project"]
    assert not any(d.startswith("numba") for d in project["dependencies"]), project["dependencies"]
    assert project["optional-dependencies"]["dev"] == ["pytest>=8"]
    p = subprocess.run([str(venv / "bin" / "python"), "-c", "import numba"], capture_output=True, text=True)
    assert p.returncode != 0 and "not installed in a handout" in p.stderr
    assert "lint" not in (out / "Makefile").read_text() and "test_exercises.py" in (out / "Makefile").read_text()


def _documented_checks(out):
    """The commands of the self-check sections of the handout's README and exercises/README.md."""
    cmds = []
    for page, title in ((out / "README.md", "## Check yourself"), (out / "exercises" / "README.md",
                                                                     "## How to check yourself")):
        text = page.read_text()
        section = text[text.index(title):]
        section = section[:section.find("\n## ", 1)]
        cmds += [re.sub(r"\s+#.*$", "", ln).strip() for ln in section.splitlines() if ln.startswith("    ")]
    assert len(cmds) >= 8, cmds
    return cmds


def test_every_documented_self_check_runs_as_written(handout):
    """On the stubs (where it says what is not implemented yet) and on steps filled in: each command
    of the self-check sections as a student types it, in the handout with its venv activated."""
    out, venv = handout
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": "/root", "MPLBACKEND": "Agg", "VIRTUAL_ENV": str(venv)}

    def run(cmd):
        if cmd.startswith("make "):  # the targets exist and say what they run (not run: they install)
            cmd = cmd.replace("make ", "make -n ", 1)
        return subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, cwd=out, env=env, timeout=600)

    # both pages give some of the same commands (labkit grade, --step ex02, the doctests): each
    # distinct command run once a pass, its output asserted as for every line that gives it
    cmds = list(dict.fromkeys(_documented_checks(out)))
    saved = {n: (out / "exercises" / n).read_text() for n in ("ex01_pinv.py", "ex02_pgv.py")}
    try:
        for solved in (False, True):
            if solved:
                for n in saved:
                    shutil.copy(ROOT / "solutions" / n, out / "exercises" / n)
            for cmd in cmds:
                p = run(cmd)
                said = p.stdout + p.stderr
                assert "Traceback" not in p.stderr and "ImportError" not in said, (cmd, said[-2000:])
                stub = "--doctest-modules" in cmd and not (solved and any(n in cmd for n in saved))
                if stub:  # a stub's examples fail, saying what to implement
                    assert p.returncode == 1 and "NotImplementedError: ex0" in said and "implement" in said, \
                        (cmd, said[-2000:])
                else:
                    assert p.returncode == 0, (cmd, solved, said[-2000:])
                if cmd.startswith("make ") and "test" in cmd:
                    assert "pytest tests/test_exercises.py" in p.stdout, p.stdout
                if cmd == "labkit grade" and not solved:
                    assert "Next: implement ex01_pinv.py" in p.stdout, p.stdout
    finally:
        for n, text in saved.items():
            (out / "exercises" / n).write_text(text)
        (out / "results.json").unlink(missing_ok=True)
