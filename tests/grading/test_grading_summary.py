"""What a student reads first fits a screen (issue 19, item 5): ``labkit grade`` prints one line a
step (its points, the checks it passed, the first failure in words) and what to do next;
``--verbose`` and ``--step`` show every check; results.json's top-level output, which Gradescope
shows at once, carries the same lines for the checks shown now."""
from __future__ import annotations

import os
import pty
import re
import subprocess

import pytest

from conftest import LABKIT, USER_ENV, columns, labkit_inprocess, labkit_subprocess
from labkit.grading import all_checks, grade
from labkit.impl import STEPS


def _grade_cli(*args, width=80):
    """``labkit grade --no-results ARGS`` as printed on a terminal ``width`` columns wide (run by
    labkit.cli.main in this process: the text is the point; the grading itself runs sandboxed as ever)."""
    with columns(width):
        p = labkit_inprocess("grade", "--no-results", *args)
    assert p.returncode == 0, p.stderr[-2000:]
    return p.stdout.splitlines()


def _grade_tty(*args, width=80):
    """``labkit grade --no-results ARGS`` as a terminal ``width`` columns wide shows it (the console
    script with its stdout on a pseudo-terminal)."""
    master, slave = pty.openpty()
    p = subprocess.Popen([str(LABKIT), "grade", "--no-results", *args], stdin=subprocess.DEVNULL, stdout=slave,
                         stderr=subprocess.PIPE, env={**USER_ENV, "COLUMNS": str(width), "TERM": "dumb"})
    os.close(slave)
    out = b""
    try:
        while chunk := os.read(master, 65536):
            out += chunk
    except OSError:  # EIO: the other end closed
        pass
    finally:
        os.close(master)
    assert p.wait(timeout=300) == 0, p.stderr.read()[-2000:]
    return [re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", ln) for ln in out.decode().replace("\r\n", "\n").splitlines()]


def _one_line_a_step(lines):
    for step in STEPS:
        assert sum(ln.startswith(step + " ") for ln in lines) == 1, (step, lines)


@pytest.mark.parametrize("impl, first_line, advice", [
    ("exercises", r"ex01_pinv +0/8 ", "Next: implement ex01_pinv.py"),
    ("solutions", r"ex01_pinv +8/8 ", "Every check passed."),
])
def test_the_default_output_fits_a_screen_and_names_every_step_once(impl, first_line, advice):
    lines = _grade_tty("--impl", impl)
    assert len(lines) <= 20, "\n".join(lines)
    assert all(len(ln) <= 80 for ln in lines), "\n".join(lines)
    _one_line_a_step(lines)
    assert any(re.match(first_line, ln) for ln in lines) and any(ln.startswith(advice) for ln in lines), lines
    assert any(ln.startswith("Total: ") for ln in lines)
    if impl == "exercises":  # the first failure, in words
        assert any(ln.startswith("ex04_acc") and "4.1 k1_of: not implemented yet" in ln for ln in lines), lines


@pytest.mark.parametrize("env", [{}, {"FORCE_COLOR": "1"}], ids=["plain", "FORCE_COLOR"])
def test_a_log_gets_every_line_in_full(env):
    """Written to a file or a pipe (a log), no line is cut at the width with "…": the terminal view
    alone is kept to a screen's width; FORCE_COLOR (a CI's colored log) makes rich call a pipe a
    terminal, which it is not."""
    p = labkit_subprocess("grade", "--no-results", "--impl", "exercises", env={"COLUMNS": "80", **env})
    assert p.returncode == 0, p.stderr[-2000:]
    lines = re.sub(r"\x1b\[[0-9;]*m", "", p.stdout).splitlines()  # FORCE_COLOR: its color codes
    assert "…" not in p.stdout, p.stdout
    assert any(ln.startswith("child ") and ln.rstrip().endswith(")") and len(ln) > 80 for ln in lines), lines
    assert any(ln.startswith("ex04_acc") and len(ln) > 80 for ln in lines), lines


def test_verbose_and_step_show_every_check():
    text = "\n".join(_grade_cli("--impl", "exercises", "--verbose"))
    assert all(c.number in text for c in all_checks())
    text = "\n".join(_grade_cli("--impl", "exercises", "--step", "ex04"))
    assert all(c.number in text for c in all_checks() if c.step == "ex04_acc")


def test_the_gradescope_summary_has_a_line_a_step_and_tells_nothing_of_later_checks():
    d = grade("exercises", inputs="hidden", visibility="visible").to_gradescope()
    lines = d["output"].splitlines()
    _one_line_a_step(lines)
    assert len(lines) <= 20 and any(ln.startswith("Next: implement ex01_pinv.py") for ln in lines), lines
    assert all(ln.split()[3] == "checks" for ln in lines if ln.startswith(tuple(STEPS)))  # points, then checks
    # hidden-input checks shown after the due date, practice checks as feedback now: the lines
    # count the feedback only, worth no points
    d = grade("exercises", inputs="hidden", visibility="after_due_date", practice_feedback=True).to_gradescope()
    lines = d["output"].splitlines()
    _one_line_a_step(lines)
    step_lines = [ln for ln in lines if ln.startswith(tuple(STEPS))]
    assert all(ln.split()[2] == "checks" for ln in step_lines), step_lines  # "ex01_pinv  0/5 checks ...": no points
    assert "graded checks" in lines[0] and "shown after the due date" in lines[0], lines[0]
    # nothing shown now: not a line of how the later checks went
    d = grade("exercises", inputs="hidden", visibility="after_due_date").to_gradescope()
    assert not any(ln.startswith(tuple(STEPS) + ("Next",)) for ln in d["output"].splitlines()), d["output"]


def test_a_step_that_does_not_load_is_named_whole_and_is_what_to_fix_next(tmp_path):
    """A syntax error in ex01: its line names ex01_pinv.py (it read 'py could not be loaded'), and
    Next says to fix the load error, not that 0 of the checks pass."""
    import shutil
    from pathlib import Path

    folder = tmp_path / "carol"
    shutil.copytree(Path(__file__).resolve().parents[2] / "solutions", folder)
    with open(folder / "ex01_pinv.py", "a") as f:
        f.write("\ndef broken(:\n")
    with columns(250):
        p = labkit_inprocess("grade", "--no-results", "--impl", str(folder))
    lines = p.stdout.splitlines()
    ex01 = next(ln for ln in lines if ln.startswith("ex01_pinv "))
    assert re.search(r"1\.1 ex01_pinv\.py could not be loaded: ex01_pinv\.py does not compile: invalid syntax", ex01)
    assert any(ln.startswith("ex02_pgv ") and "2.1 ex02_pgv.py could not be loaded" in ln for ln in lines)
    assert any(re.fullmatch(r"Next: fix ex01_pinv\.py, which could not be loaded \(ex01_pinv\.py does not compile: "
                            r"invalid syntax at line \d+\)\.", ln) for ln in lines), lines


def test_a_step_file_missing_from_the_submission_is_to_add_not_to_fix(tmp_path):
    """Next said "fix ex04_acc.py, which could not be loaded (there is no ex04_acc.py ...)" for a
    file that was never uploaded (a new-user finding)."""
    import shutil
    from pathlib import Path

    from labkit.grading import grade
    from labkit.grading.summary import next_step

    folder = tmp_path / "dan"
    shutil.copytree(Path(__file__).resolve().parents[2] / "solutions", folder)
    (folder / "ex04_acc.py").unlink()
    rep = grade(str(folder), steps="4", inputs="practice")
    assert next_step(rep.results) == "Next: add ex04_acc.py to the submission, beside the other step files."
