"""The README and docs/ cannot rot: every command they show names a labkit command and options
that exist (checked against ``labkit COMMAND --help``), and the commands of the ``console`` blocks
that finish in seconds are run, their exit code checked and every number the block quotes found
in the real output (as a number, to the printed precision).

Both run in this process (``conftest.labkit_inprocess``): what is checked is the text a command
prints (its help, its numbers) and its exit code, which ``labkit.cli.main`` gives as the shell
does; the console script and its process are tests/cli's. The help is rendered at the width the
subprocess had (COLUMNS=200), a command's output at the console width COLUMNS=80 gave it."""
import functools
import math
import re
import shlex
from pathlib import Path

import pytest

from conftest import columns, labkit_inprocess

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
#: commands the doc test does not run (minutes of work), only checks: the slow scenarios, the
#: whole reproduction, the demo, the benchmarks
SLOW = re.compile(r"^(reproduce (all|table|fig)|demo|bench|execute|sweep|tune|compare)\b")
NUMBER = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])")


def _blocks(path: Path):
    """(command, expected output lines, line number) from console blocks and code lines."""
    text = path.read_text()
    out = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.strip().startswith("```console"):
            j = i + 1
            cmd, expect, at = None, [], None
            while j < len(lines) and not lines[j].strip().startswith("```"):
                ln = lines[j]
                if ln.startswith("$ "):
                    if cmd:
                        out.append((cmd, expect, at, True))
                    cmd, expect, at = ln[2:].strip(), [], j + 1
                elif cmd:
                    expect.append(ln)
                j += 1
            if cmd:
                out.append((cmd, expect, at, True))
            i = j + 1
            continue
        s = line.strip()
        if (line.startswith("    ") or line.startswith("\t")) and s.startswith("labkit "):
            at = i + 1
            while s.endswith("\\") and i + 1 < len(lines):  # a command continued on the next line
                i += 1
                s = s[:-1] + " " + lines[i].strip()
            out.append((s, [], at, False))
        i += 1
    return out


def _all():
    return [(p, cmd, expect, at, console) for p in DOCS for cmd, expect, at, console in _blocks(p)]


def _words(cmd: str) -> list[str]:
    cmd = re.sub(r"\s+#.*$", "", cmd)  # a trailing comment
    cmd = cmd.replace("[", " ").replace("]", " ")  # [--optional parts]: their options are checked too
    return shlex.split(cmd)


@functools.lru_cache(maxsize=None)
def _help(sub: str) -> str:
    with columns(200):
        r = labkit_inprocess(*([sub] if sub else []), "--help")
    assert r.returncode == 0, (sub, r.stderr)
    return r.stdout


def test_the_docs_show_commands():
    found = _all()
    assert sum(1 for *_, console in found if console) >= 3
    assert len(found) >= 20


@pytest.mark.parametrize("path,cmd,at", [(p, c, a) for p, c, _, a, _ in _all()],
                         ids=lambda v: v.name if isinstance(v, Path) else str(v)[:50] if isinstance(v, str) else str(v))
def test_every_command_and_option_exists(path, cmd, at):
    words = _words(cmd)
    assert words[0] == "labkit", f"{path.name}:{at}: {cmd}"
    if len(words) < 2 or words[1].startswith("-"):
        return
    sub = words[1]
    top = _help("")  # labkit's own help lists the commands
    assert re.search(rf"^\s+{re.escape(sub)}\s", top, re.M), f"{path.name}:{at}: no command {sub!r}"
    text = _help(sub)
    for w in words[2:]:
        if w.startswith("--"):
            opt = w.split("=", 1)[0]
            assert re.search(rf"(?<![\w-]){re.escape(opt)}(?![\w-])", text), \
                f"{path.name}:{at}: labkit {sub} has no option {opt}"


def _numbers(text: str) -> list[float]:
    return [float(x) for x in NUMBER.findall(text)]


def _runnable():
    return [(p, c, e, a) for p, c, e, a, console in _all() if console and not SLOW.match(" ".join(_words(c)[1:]))]


@pytest.mark.parametrize("path,cmd,expect,at", _runnable(),
                         ids=lambda v: v.name if isinstance(v, Path) else str(v)[:50] if isinstance(v, str) else "")
def test_quick_commands_run_and_print_the_quoted_numbers(path, cmd, expect, at, tmp_path, monkeypatch):
    words = _words(cmd)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    with columns(80):
        r = labkit_inprocess(*words[1:])
    assert r.returncode == 0, f"{path.name}:{at}: {cmd}\n{r.stderr[-2000:]}"
    got = _numbers(r.stdout + r.stderr)
    missing = [x for x in _numbers("\n".join(expect))
               if not any(math.isclose(x, y, rel_tol=1e-3, abs_tol=1e-12) for y in got)]
    assert not missing, f"{path.name}:{at}: {cmd}: quoted numbers not in the output: {missing}\n{r.stdout[-3000:]}"


def test_the_check_and_point_counts_in_the_docs_are_the_graders():
    """The docs quote how many checks and points the grader has and what the reference scores;
    they went stale once (60 checks, 83 points, 75/75 after ex10 was added)."""
    from labkit.grading import all_checks

    checks = all_checks()
    points = sum(c.weight for c in checks)
    quoted = 0
    for path in DOCS:
        text = path.read_text()
        for n, p in re.findall(r"\b(\d+) checks \((\d+) points", text):
            assert (int(n), int(p)) == (len(checks), points), f"{path.name}: {n} checks ({p} points)"
            quoted += 1
        for got, of in re.findall(r"\((\d+)/(\d+)\)", text):
            assert int(of) == points, f"{path.name}: ({got}/{of}) out of {points} points"
    assert quoted >= 2
