"""Helpers the test files share: running the CLI (in process and as the installed console script),
finite differences, seeded robot states. Import them by name (``from conftest import run_main``):
pytest puts this folder on ``sys.path`` for the test modules in it."""
from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

# The CLI's console is as wide as COLUMNS says, else 160 when piped. pytest-xdist's workers inherit
# COLUMNS=80 from the terminal that started them; the tests read the piped default, as a CI log does.
os.environ.pop("COLUMNS", None)

# Byte code written and read as in a user's shell, whatever the shell that started the run says: with
# PYTHONDONTWRITEBYTECODE set (or python -B), no .pyc is ever written, so every process the suite starts
# (each sandbox child, each notebook kernel, each `labkit` subprocess, each batch worker) compiled numpy,
# scipy, matplotlib and labkit from source again, 1-2 s a process on the 2-core VM. The sandbox's own
# processes keep their -B (they read byte code, never write it); a test that needs a module re-read
# from its source after an edit sets the variable for its own subprocess (tests/math/test_fast.py).
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

# -- the CLI ----------------------------------------------------------------------------------------
#: the console script of this venv: a subprocess runs what a user runs (exit codes, stderr, no traceback)
LABKIT = Path(sys.executable).with_name("labkit")
#: a user's shell without our venv on PATH: no display, a wide terminal (rich wraps at COLUMNS), and
#: LABKIT_CACHE_DIR where this run has it (the compiled paths `make test` built are there: without it
#: each such command compiled them again, minutes, into the venv's own cache)
USER_ENV = {"MPLBACKEND": "Agg", "COLUMNS": "200", "PATH": "/usr/bin:/bin",
            **{k: os.environ[k] for k in ("LABKIT_CACHE_DIR",) if k in os.environ}}


def labkit_subprocess(*args, cwd=None, timeout: float = 300, env: dict | None = None) -> subprocess.CompletedProcess:
    """``labkit *args`` as a subprocess of the console script with :data:`USER_ENV` (plus ``env``);
    whatever the exit code, neither stream may hold a Python traceback."""
    r = subprocess.run([str(LABKIT), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=timeout,
                       env={**USER_ENV, **(env or {})})
    assert "Traceback" not in r.stdout + r.stderr, r.stdout + r.stderr
    return r


def run_main(capsys, *args) -> tuple[int, str, str]:
    """``labkit *args`` in this process (``labkit.cli.main``): (exit code, stdout, stderr) as the
    shell would see them (no exit: 0; ``sys.exit("text")``: 1)."""
    code = _exit_code_of_main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def _exit_code_of_main(args) -> int:
    """``labkit.cli.main(args)``'s exit code as the shell sees it (no exit: 0; ``sys.exit("text")``: 1)."""
    from labkit.cli import main

    try:
        main([str(a) for a in args])
    except SystemExit as e:
        return 0 if e.code is None else e.code if isinstance(e.code, int) else 1
    return 0


def labkit_inprocess(*args) -> subprocess.CompletedProcess:
    """``labkit *args`` in this process (``labkit.cli.main``), returned as :func:`labkit_subprocess`
    returns it and held to the same: no traceback in either stream. For a test whose point is what
    the command computes or writes, not the process (its exit code, signals, streams, the console
    script: those run :func:`labkit_subprocess`): no interpreter to start and nothing to import
    again, seconds a command."""
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = _exit_code_of_main(args)
    r = subprocess.CompletedProcess(["labkit", *map(str, args)], code, out.getvalue(), err.getvalue())
    assert "Traceback" not in r.stdout + r.stderr, r.stdout + r.stderr
    return r


@contextlib.contextmanager
def columns(n: int):
    """A terminal ``n`` columns wide for :func:`labkit_inprocess` / :func:`run_main` in the block, as
    ``COLUMNS=n`` gives a subprocess: COLUMNS set (typer makes each help's console then, as wide as
    it says) and labkit's own consoles (made at import: 160 wide when piped) ``n`` wide."""
    from labkit.cli import common

    before, widths = os.environ.get("COLUMNS"), (common.console.width, common.err_console.width)
    os.environ["COLUMNS"] = str(n)
    common.console.width = common.err_console.width = n
    try:
        yield
    finally:
        common.console.width, common.err_console.width = widths
        if before is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = before


def labkit_wide(*args) -> subprocess.CompletedProcess:
    """:func:`labkit_inprocess` in a terminal as wide as :data:`USER_ENV`'s (COLUMNS=200): the lines
    :func:`labkit_subprocess` would give, with the exit code as the shell sees it, and no interpreter
    started. For a command's many refusals, each its exit 2 and its one line, where one of them runs
    the console script (the process: its exit code and stderr) and the others its ``main`` here."""
    with columns(int(USER_ENV["COLUMNS"])):
        return labkit_inprocess(*args)


# -- the one quick run of every scenario -------------------------------------------------------------
@pytest.fixture(scope="session")
def reproduce_quick(tmp_path_factory):
    """``labkit reproduce all --quick --json --out DIR`` as a user runs it, once a suite: the first
    pytest-xdist worker that asks runs it under a lock, the other reads its files. Returns (the
    process's returncode, stdout, stderr as a namespace; DIR, with a scenario's JSON in DIR/NAME.json)."""
    import fcntl
    import json
    from types import SimpleNamespace

    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):  # the run's folder the workers share
        base = base.parent
    folder, out = base / "reproduce-all-quick", base / "reproduce-all-quick" / "run"
    folder.mkdir(exist_ok=True)
    with open(folder / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        done = folder / "process.json"
        if not done.is_file():
            r = subprocess.run([sys.executable, "-m", "labkit", "reproduce", "all", "--quick", "--json", "--out", str(out)],
                               capture_output=True, text=True, timeout=3600,
                               env={**os.environ, "MPLBACKEND": "Agg", "COLUMNS": "80"})
            done.write_text(json.dumps({"returncode": r.returncode, "stdout": r.stdout, "stderr": r.stderr}))
        return SimpleNamespace(**json.loads(done.read_text())), out


def quick_result(quick, name: str) -> dict:
    """Scenario ``name``'s result in :func:`reproduce_quick`'s run ``quick`` (what ``labkit
    reproduce NAME --quick --json`` prints); a scenario that failed, or a run that stopped before
    it, fails the caller with why."""
    import json

    proc, out = quick
    f = out / f"{name}.json"
    assert f.is_file(), f"reproduce all --quick wrote no {f.name} (exit {proc.returncode}): {proc.stderr[-2000:]}"
    d = json.loads(f.read_text())
    assert d["result"] is not None, f"{name} failed in reproduce all --quick: {d.get('error')}"
    return d["result"]


# -- finite differences -----------------------------------------------------------------------------
def central_diff(f, x, h: float, direction=None):
    """(f(x + h·d) − f(x − h·d)) / 2h: the derivative of f at x along d (d = 1 when x is a number),
    error O(h²); f may return a number or an array."""
    d = 1.0 if direction is None else np.asarray(direction, float)
    return (np.asarray(f(x + h * d)) - np.asarray(f(x - h * d))) / (2 * h)


def gradient_fd(f, q, h: float) -> np.ndarray:
    """∇f(q) of a scalar f by fourth-order central differences, error O(h⁴)."""
    q = np.asarray(q, float)
    g = np.empty(q.size)
    for i, e in enumerate(np.eye(q.size)):
        g[i] = (-f(q + 2 * h * e) + 8 * f(q + h * e) - 8 * f(q - h * e) + f(q - 2 * h * e)) / (12 * h)
    return g


# -- seeded states ----------------------------------------------------------------------------------
def configurations(robot, count: int = 3, seed: int = 0, spread: float = 0.3, sigma_min: float = 0.05):
    """``count`` seeded configurations home + spread·N(0, I) whose Jacobian keeps its smallest singular
    value above ``sigma_min`` (away from singularities); returns (rng, [q, ...]) so a test draws its
    other inputs from the same stream."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        q = robot.home + spread * rng.standard_normal(robot.dof)
        if np.linalg.svd(robot.J(q), compute_uv=False)[-1] > sigma_min:
            out.append(q)
    return rng, out


def random_state(robot, rng, speed: float = 0.5):
    """A random (q, q̇): q inside the joint limits (or ±π where a joint has none), q̇ a fraction
    ``speed`` of its limit (at most 3 rad/s)."""
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    q = lo + (hi - lo) * rng.uniform(0.1, 0.9, robot.dof)
    qd = speed * robot.qd_max.clip(max=3.0) * rng.uniform(-1, 1, robot.dof)
    return q, qd


def unit(rng, m: int) -> np.ndarray:
    """A random unit vector of R^m."""
    t = rng.standard_normal(m)
    return t / np.linalg.norm(t)


def spd(rng, n: int) -> np.ndarray:
    """A random symmetric positive definite n×n matrix (eigenvalues ≥ n)."""
    A = rng.standard_normal((n, n))
    return A @ A.T + n * np.eye(n)


# -- the quick lane -----------------------------------------------------------------------------------
#: the files whose runs take most of the suite's time (an autograder bundle, a wheel in a fresh venv,
#: every scenario, the examples, GIFs and videos, the grader's hang cases and attacks, the student handout
#: built and run), the longest first: marked ``slow``, which ``make check`` (the edit loop's lane) leaves out and
#: ``make test`` runs; a single test that waits out a hang or a timeout carries the mark itself
SLOW_FILES = ("test_results_doc.py", "test_labbook.py", "test_grading_autograder.py", "test_hostile.py",
              "test_grading_handout.py", "test_grading_loader.py", "test_tune_compare.py", "test_grading_batch.py",
              "test_grading_attacks.py", "test_media.py", "test_examples.py", "test_scenarios_ch3.py",
              "test_grading_challenge.py", "test_execute.py", "test_sweep.py", "test_outputs.py",
              "test_grading_wrong_math.py", "test_robotfile.py", "test_cli_finish.py", "test_progress_and_paths.py",
              "test_packaging.py", "test_grading_summary.py", "test_collocation.py", "test_demo.py", "test_fuzz.py")


#: the quick lane's longest files (10-50 s each), the longest first: they go out right after the slow
#: files (in ``make check``: first), so that the last files of either lane are short ones
LONG_FILES = ("test_grading.py", "test_rollout.py", "test_fast.py", "test_plan.py", "test_docs.py", "test_cli_foundation.py",
              "test_track_cli.py", "test_scenarios_ch2.py")


def pytest_collection_modifyitems(config, items):
    """Mark the slow files, and run them first, the longest first, then the quick lane's long files:
    pytest-xdist hands out whole files (``--dist loadfile --no-loadscope-reorder``) in this order, so
    the suite's last minutes are short files on both workers, not one long file on one of them."""
    import pytest

    for item in items:
        if item.path.name in SLOW_FILES:
            item.add_marker(pytest.mark.slow)
    rank = {name: i for i, name in enumerate(SLOW_FILES + LONG_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: a file's own order kept
