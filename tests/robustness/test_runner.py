"""labkit.cli.runner: every command runs through it, and whatever happens the user reads one line
with the right exit code (0 / 1 a failed run / 2 refused / 70 a bug / 130 interrupted)."""
from __future__ import annotations

import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
import typer

from conftest import LABKIT, USER_ENV
from labkit.cli import runner

REPO = Path(__file__).resolve().parents[2]


def test_every_registered_command_runs_through_the_runner():
    from labkit.cli.app import app

    assert isinstance(app, runner.LabkitTyper)
    names = []
    for c in app.registered_commands:
        assert getattr(c.callback, "__labkit_runner__", False), f"{c.name or c.callback.__name__} bypasses the runner"
        names.append(c.name or c.callback.__name__)
    assert {"plan", "track", "grade", "show", "execute", "robots", "reproduce", "bench", "demo"} <= set(names)
    assert not app.registered_groups, "a sub-app would need to be a LabkitTyper too"


@pytest.fixture
def extra_command():
    """A command registered for one test and removed after."""
    from labkit.cli.app import app

    before = list(app.registered_commands)

    def add(fn, name):
        app.command(name)(fn)

    yield add
    app.registered_commands[:] = before


def test_an_unexpected_exception_is_one_line_exit_70_and_a_saved_trace(extra_command, capsys, tmp_path,
                                                                        monkeypatch):
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))

    def boom():
        {}["missing"]

    extra_command(boom, "boom-probe")
    assert runner.invoke(["boom-probe"]) == runner.BUG
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("labkit bug: KeyError"), err
    assert "Traceback" not in err
    crash = sorted((tmp_path / "labkit").glob("labkit-crash-*.txt"))
    assert len(crash) == 1 and str(crash[0]) in err
    assert "Traceback" in crash[0].read_text() and "boom" in crash[0].read_text()


def test_warnings_before_an_error_are_not_printed(extra_command, capsys):
    from labkit.errors import InputError

    def warns():
        import numpy as np

        np.float64(1e308) * 10  # RuntimeWarning: overflow
        warnings.warn("a library's complaint", UserWarning, stacklevel=2)
        raise InputError(name="x", value=1, expected="something else")

    extra_command(warns, "warn-probe")
    assert runner.invoke(["warn-probe"]) == runner.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == ["error: --x = 1: expected something else"], err


def test_an_exit_code_on_purpose_keeps_its_files(extra_command, tmp_path, capsys):
    from labkit import outputs

    def failed_run():
        outputs.write_text(tmp_path / "table.txt", "the runs")
        raise typer.Exit(1)  # a Ch. 3 run diverged: the table is the result

    extra_command(failed_run, "exit-probe")
    assert runner.invoke(["exit-probe"]) == runner.FAILED_RUN
    assert (tmp_path / "table.txt").read_text() == "the runs"


def test_an_error_after_writing_removes_the_files_and_says_so(extra_command, tmp_path, capsys):
    from labkit import outputs
    from labkit.errors import InputError

    def half():
        outputs.write_text(tmp_path / "a.png", "x")
        outputs.write_text(tmp_path / "b.png", "y")
        raise InputError("the third figure failed")

    extra_command(half, "half-probe")
    assert runner.invoke(["half-probe"]) == runner.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err == "error: the third figure failed (removed the 2 figures this run wrote)"
    assert list(tmp_path.iterdir()) == []


def test_did_you_mean_offers_no_hidden_renamed_option(capsys):
    """release's hidden --seed (renamed --hidden-inputs) is not a suggestion for --seeds."""
    assert runner.invoke(["release", "--seeds", "3"]) == runner.BAD_INPUT
    err = capsys.readouterr().err
    assert "has no option --seeds (did you mean --step?)" in err, err


@pytest.mark.parametrize("argv, says", [
    (["plan", "--ds", "abc"], "--ds 'abc': expected a number"),
    (["plan", "--topp-grid", "1.5"], "--topp-grid '1.5': expected a whole number"),
    (["plan", "--nope"], "has no option --nope"),
    (["nope"], "nope"),
    (["plan", "--ds"], "--ds"),
])
def test_usage_errors_are_one_line(argv, says, capsys):
    assert runner.invoke(argv) == runner.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("error: ") and says in err, err
    assert "Usage" not in err and "╭" not in err


@pytest.mark.parametrize("sep", ["\x85", "\u2028", "\u2029", "\x1c", "\r", "\v", "\x1b[2J", "\t"])
@pytest.mark.parametrize("argv", [["sweep", "--method", "wpv", "--axis", "a{}b"], ["tune", "--params", "a{}b"],
                                  ["plan", "--task-file", "/nonexistent/x{}y.toml"]])
def test_an_echoed_value_stays_on_one_line(argv, sep, capsys, tmp_path, monkeypatch):
    """Found by the long fuzz run: a NEL (U+0085) in a --axis value, echoed by its message, made
    the one line five for every reader that splits lines; control characters (an escape sequence
    would reach the terminal) are written as their escapes too."""
    monkeypatch.chdir(tmp_path)
    assert runner.invoke([a.format(sep) for a in argv]) == runner.BAD_INPUT
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith("error: "), repr(err)
    assert not any(c in err[:-1] for c in "\x85\u2028\u2029\x1c\r\v\x1b\t"), repr(err)
    assert repr(sep)[1:-1][:4] in err, repr(err)  # the value is still told, as its escape


def test_ascii_only_stream_gets_ascii_spellings():
    r = subprocess.run([sys.executable, "-m", "labkit", "plan", "--ds", "0.01", "--topp-grid", "100", "--tau-scale", "2"],
                       capture_output=True, cwd=REPO, env={**__import__("os").environ, "PYTHONIOENCODING": "ascii"})
    assert r.returncode == 2
    err = r.stderr.decode("ascii")  # would fail on a τ
    assert "tau_max" in err and "Traceback" not in err


def test_an_interrupt_inside_a_demo_step_ends_the_demo(monkeypatch, capsys, tmp_path):
    """An interrupt inside one of demo's steps is not that step's failure: the demo ends (exit 130,
    one line) and the folder it made is gone."""
    from labkit.cli import demo

    calls = []

    def step(args):
        calls.append(args)
        raise runner.Interrupted()

    monkeypatch.setattr(demo, "_run_command", step)
    out = tmp_path / "d"
    assert runner.invoke(["demo", "--out", str(out), "--quick"]) == runner.INTERRUPTED
    assert len(calls) == 1  # the first step only
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.match(r"interrupted(;| \()", err), err
    assert not out.exists()


def test_an_exception_of_the_students_own_code_is_theirs_not_a_labkit_bug(tmp_path, capsys, monkeypatch):
    """A student's step file that raises (here numpy, called from a helper the method calls) is
    reported as their code's error at their own line, with its trace from their file on, exit 1, no
    crash report; it was "labkit bug ... please report it", exit 70 (a new-user finding)."""
    import shutil

    from conftest import ROOT, run_main

    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    mine = tmp_path / "mine"
    shutil.copytree(ROOT / "solutions", mine, ignore=shutil.ignore_patterns("__pycache__"))
    src = (mine / "ex02_pgv.py").read_text()
    bad = "    np.reshape(np.arange(3), (2, 2))"
    (mine / "ex02_pgv.py").write_text(src.replace("def grad_k_of(M, J, dM, dJ, t) -> np.ndarray:\n",
                                                  f"def grad_k_of(M, J, dM, dJ, t) -> np.ndarray:\n{bad}\n", 1))
    line = (mine / "ex02_pgv.py").read_text().splitlines().index(bad) + 1
    code, _, err = run_main(capsys, "plan", "--robot", "planar3r", "--task", "line", "--method", "pgv",
                            "--impl", mine)
    assert code == runner.FAILED_RUN, err
    head, *trace = err.splitlines()
    assert head.startswith("error: your code raised ValueError: cannot reshape") and \
        head.endswith(f"(at {mine / 'ex02_pgv.py'}:{line}); its trace:"), head
    files = [ln.split('"')[1] for ln in trace if ln.lstrip().startswith("File ")]
    assert files[0] == str(mine / "ex02_pgv.py") and "numpy" in files[-1], trace  # theirs, down into numpy
    assert "labkit bug" not in err and not (tmp_path / "state").exists()


def _raised_in(module: str, source: str = "raise ValueError('x')", **names):
    """The exception ``source`` raises in a function of a module named ``module``."""
    ns: dict = {"__name__": module, **names}
    exec(compile(f"def step():\n    {source}\n", f"/somewhere/{module}.py", "exec"), ns)
    try:
        ns["step"]()
    except Exception as e:  # noqa: BLE001
        return e


def test_whose_code_raised_is_read_from_the_module_names():
    """--impl exercises runs labkit.exercises.* (the review found the fix above missed it: the
    installed exercises, a handout's default, still said "labkit bug"); the reference's and labkit's
    own frames stay a bug; a student exception whose message cannot be read is still one line."""
    for module, theirs in (("labkit.exercises.ex02_pgv", True), ("labkit_student_0123456789.ex02_pgv", True),
                           ("labkit.solutions.ex02_pgv", False), ("labkit.ch2.plan", False), ("numpy.core", False)):
        trace, at = runner._student_trace(_raised_in(module))
        assert bool(trace) is theirs, module
        assert not theirs or trace[at].filename == f"/somewhere/{module}.py"

    class Unreadable(Exception):
        def __str__(self):
            raise RuntimeError("no")

    e = _raised_in("labkit.exercises.ex02_pgv", "raise E()", E=Unreadable)
    trace, at = runner._student_trace(e)
    assert runner._students_error(e, trace, at, ["plan"]) == runner.FAILED_RUN


def test_the_bug_handler_never_raises(capsys, tmp_path, monkeypatch):
    """Issue 18 (8): a frame whose file name holds "labkit" only inside a folder name (a venv in
    /opt/labkit-env, scipy below it) made ``_bug`` take max() of nothing and exit 1 with a
    traceback; and if the crash report cannot be saved either, the bug is still one line, exit 70."""
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    ns: dict = {}
    try:
        exec(compile("raise ValueError('x must be finite')", "/opt/labkit-env/site-packages/scipy/_cubic.py",
                     "exec"), ns)
    except ValueError as e:
        err = e
    assert runner._bug(err, ["plan"]) == runner.BUG
    line = capsys.readouterr().err.strip()
    assert line.startswith("labkit bug: ValueError: x must be finite") and len(line.splitlines()) == 1, line
    from labkit import outputs

    def no_room(text):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs, "write_crash_report", no_room)
    assert runner._bug(err, ["plan"]) == runner.BUG
    line = capsys.readouterr().err.strip()
    assert line.startswith("labkit bug: ValueError") and len(line.splitlines()) == 1, line


def test_a_task_file_with_huge_spline_points_is_refused_in_one_line(tmp_path, capsys):
    """Issue 18 (8): spline points of the order of 1e308 reached scipy (inf chords) and ended as a bug."""
    f = tmp_path / "t.toml"
    f.write_text('[robot]\nname = "planar3r"\n[path]\ntype = "spline"\n'
                 'points = [[0.0, 1.2071], [1e308, 0.9], [0.45, 1e308], [0.7, 0.3]]\n')
    assert runner.invoke(["plan", "--task-file", str(f), "--method", "pgv"]) == runner.BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "points" in err and "bug" not in err, err


@pytest.mark.parametrize("args", [["robots"], ["reproduce", "list"], ["plan", "--task", "list"]])
def test_a_reader_that_went_away_is_exit_141_in_silence(args):
    """``labkit ... | head -1``: the pipe's reader is gone before the output is written; the
    command exits 141 (as if killed by SIGPIPE), whether rich or typer meets the broken pipe."""
    r, w = os.pipe()
    os.close(r)  # no reader: the first write fails
    try:
        p = subprocess.run([str(LABKIT), *args], stdout=w, stderr=subprocess.PIPE, env=USER_ENV, timeout=300)
    finally:
        os.close(w)
    assert p.returncode == 141 and p.stderr == b"", (p.returncode, p.stderr[-2000:])
