"""What an instructor hands out (docs/grading.md, "The student handout" and "The Gradescope
autograder"): :func:`student` writes the handout folder (labkit without the reference, the
oracles, this module, the autograder entry and the compiled paths; the exercises, the students'
README and docs, the lab book, the practice data and checks); :func:`autograder` writes
Gradescope's zip (``AUTOGRADER_ROOT`` and ``LABKIT_PYTHON`` move it for a local test).
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import secrets
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from labkit import __version__, outputs
from labkit.errors import InputError

#: the repository this labkit was installed from (a source checkout is needed to release)
ROOT = Path(__file__).resolve().parents[2]
#: what of labkit/ a handout leaves out: the grader's independent math, the instructor's tools,
#: and the compiled paths (the reference's ex01-ex04 and ex05-ex09 compiled as written)
NOT_IN_HANDOUT = ("labkit/grading/oracles.py", "labkit/grading/release.py", "labkit/grading/autograder.py",
                  "labkit/ch2/fast", "labkit/ch3/compiled.py")
#: top-level files and folders a handout copies (besides labkit/, exercises/, urdf/, its own README,
#: Makefile and pyproject.toml, and the docs below)
HANDOUT_FILES = ("constraints.txt", ".gitignore", "examples")
#: the docs a student reads; the grader's internals and the instructor's stay out
HANDOUT_DOCS = ("contract.md", "equations.md", "robots.md", "task-file.md", "results.md", "sweep.md")
HANDOUT_README = "docs/handout.md"
#: what runs the reference whatever the student's code is (refused in a handout): a handout's copy
#: of a doc that names one says so up front
NEEDS_REFERENCE = ("labkit reproduce", "labkit bench", "--impl solutions", "--check-qp")


def _source_root() -> Path:
    if not ((ROOT / "pyproject.toml").is_file() and (ROOT / "solutions").is_dir() and (ROOT / "exercises").is_dir()):
        raise InputError("labkit release needs labkit's source checkout with solutions/ (it runs from the course "
                         "repository, not from a handout or a wheel)")
    return ROOT


def _claim_out(out: Path, force: bool, kind: str) -> Path:
    """``out`` claimed through labkit.outputs before the work."""
    with outputs.allow_overwrite(force):
        if kind == "folder":
            return outputs.claim(out, folder=True)
        if Path(out).suffix.lower() != ".zip":
            raise InputError(f"{out}: the autograder is a zip file; give a name ending in .zip")
        try:
            return outputs.claim(out)
        except outputs.OverwriteError:  # its own advice would name --out
            raise InputError(f"--autograder {out} exists: pass --force to replace it, or give another "
                             f"--autograder name") from None


def _check_autograder_options(visibility: str, seed: str) -> None:
    from labkit.grading import VISIBILITY

    if visibility not in VISIBILITY:
        raise InputError(f"--visibility {visibility}: one of {', '.join(VISIBILITY)}")
    if seed not in ("submission", "clock"):
        raise InputError(f"--hidden-inputs {seed}: 'submission' (from the submission's content and a secret salt: a regrade "
                         f"gives the same inputs) or 'clock' (fresh each run)")


def claim_outputs(student=None, autograder=None, force: bool = False, visibility: str = "after_due_date",
                  seed: str = "submission") -> None:
    """Every option checked and both outputs claimed before any is built."""
    if autograder is not None:
        _check_autograder_options(visibility, seed)
    _source_root()
    if student is not None:
        _claim_out(Path(student), force, "folder")
    if autograder is not None:
        _claim_out(Path(autograder), force, "file")


def _ignore(src_root: Path):
    skip = {str(src_root / p) for p in NOT_IN_HANDOUT}
    built = shutil.ignore_patterns("__pycache__", ".pytest_cache", ".venv", "*.pyc", "*.egg-info")
    return lambda folder, names: built(folder, names) | {n for n in names if os.path.join(folder, n) in skip}


def handout_pyproject(text: str) -> str:
    """pyproject.toml without the solutions package and numba (only the compiled paths use it),
    with the practice data and a ``dev`` extra of pytest for the tests of ``tests/``."""
    text = re.sub(r'^\s*"numba[^"]*",[^\n]*\n', "", text, flags=re.M)
    text = re.sub(r'^dev = \[.*?\]\n', 'dev = ["pytest>=8"]  # tests/test_exercises.py, the docstrings\' examples\n',
                  text, flags=re.M | re.S)
    text = re.sub(r'^testpaths = \[[^\]]*\]', 'testpaths = ["tests"]', text, flags=re.M)
    text = re.sub(r'"labkit\.solutions",\s*', "", text)
    text = re.sub(r'"labkit\.ch2\.fast",\s*', "", text)
    text = re.sub(r'^"labkit/ch2/fast/[^\n]*\n', "", text, flags=re.M)
    text = re.sub(r'^"labkit\.solutions"\s*=\s*"solutions"\s*\n', "", text, flags=re.M)
    return re.sub(r'^"labkit\.grading"\s*=\s*\["challenge\.toml"\]',
                  '"labkit.grading" = ["challenge.toml", "practice.json"]', text, count=1, flags=re.M)


#: the Makefile targets a handout has no use for (its ``make test`` is the student's own)
_NOT_IN_HANDOUT_MAKEFILE = ("sysdeps", "lint", "compiled", "prepared", "test", "check")


def handout_makefile(text: str) -> str:
    """The Makefile without the developers' targets (the paragraphs defining one) and with a
    ``test`` of the student's practice checks."""
    drop = "|".join(_NOT_IN_HANDOUT_MAKEFILE)
    paras = [p for p in re.split(r"\n[ \t]*\n", text) if not re.search(rf"^({drop}):", p, flags=re.M)]
    out = "\n\n".join(paras).rstrip("\n") + "\n"
    out = re.sub(r"^\.PHONY:[^\n]*", ".PHONY: setup demo lab test clean", out, count=1, flags=re.M)
    return out + ("\n# your exercises against the practice checks, a test a step (labkit grade --step ex02 shows one "
                  "step's\n# checks as a table)\ntest: $(STAMP)\n\tMPLBACKEND=Agg $(BIN)/python -m pytest "
                  "tests/test_exercises.py\n")


def handout_doc(text: str, folder: Path, where: Path) -> str:
    """A doc as the handout ``folder`` has it (``where``: the doc's folder there): a row naming a
    file under solutions/ names the exercise's, a row naming what the handout has not goes, a
    link to a page it has not is plain text, a path in the text names the exercise's file or says
    it is not in the handout, and the comments to the maintainers go."""
    def keep_row(line: str):
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        for i, c in enumerate(cells):
            if not re.fullmatch(r"(solutions|exercises|labkit)/[\w/]+\.py", c):
                continue
            c = re.sub(r"^solutions/", "exercises/", c)
            f = folder / c
            if not f.is_file():
                return None
            name = cells[i + 1].strip("`") if i + 1 < len(cells) else ""
            if c.startswith("exercises/") and re.fullmatch(r"\w+", name) and not re.search(
                    rf"^def {name}\(", f.read_text(), flags=re.M):
                return None
            line = line.replace(cells[i], c)
        return line

    rows = [keep_row(line) if line.startswith("|") else line for line in text.splitlines(keepends=True)]

    def link(m):
        target = m.group(2).split("#")[0]
        if not target or re.match(r"[a-z]+:", target) or (where / target).exists():
            return m.group(0)
        return m.group(1)

    def path(m):  # in the prose as in the rows: the exercise's file for the solution's, else say it is not here
        p = m.group(1)
        mine = re.sub(r"^solutions/(?=\w)", "exercises/", p)
        if "NN" in p or any(folder.glob(re.split(r"[:#]", mine)[0].rstrip("/"))):  # file:function, file#part
            return f"`{mine}`"
        return f"`{p}` (not in this handout)"

    # without the notes to the maintainers
    text = re.sub(r"<!--.*?-->\n*", "", "".join(r for r in rows if r is not None), flags=re.S)
    text = re.sub(r"\[([^\]]+)\]\(([^)\s]+)\)", link, text)
    text = re.sub(r"`((?:solutions|labkit|tests|tools)/[^`\s]*)`", path, text)
    note = reference_note(text)
    if note:  # under the title: the page's own words promise runs a handout cannot make
        text = re.sub(r"^(# [^\n]*\n)", lambda m: f"{m.group(1)}\n{note}", text, count=1, flags=re.M)
    return text


def reference_note(text: str) -> str | None:
    """The note of a handout's copy of a doc that names what needs the reference, else None."""
    named = [n for n in NEEDS_REFERENCE if re.search(rf"{re.escape(n)}(?![\w-])", text)]
    if not named:
        return None
    listed = ", ".join(f"`{n}`" for n in named[:-1]) + (" and " if len(named) > 1 else "") + f"`{named[-1]}`"
    runs = (" The numbers on this page are the course's runs of the reference, not something to re-run here."
            if "labkit reproduce" in named else "")
    verb, refuse = ("run", "they refuse") if len(named) > 1 else ("runs", "it refuses")
    return (f"> **In this handout:** {listed}, named on this page, {verb} the reference solutions, which a student "
            f"handout does not hold: here {refuse}, saying so.{runs} Your own code runs with `labkit plan`, "
            f"`labkit track` and the other commands (on `exercises/`, their default here).\n")


HANDOUT_TEST = '''"""Your exercises against the practice checks, one test a step (what `labkit grade` runs).

    pytest tests/test_exercises.py            # every step
    pytest tests/test_exercises.py -k ex02    # one step

A step whose functions are all still the stubs is skipped; a step begun must pass every check,
and one whose functions are not all written fails, naming them. `labkit grade --impl exercises
--step ex02` shows the same checks as a table.
"""
import pytest

from labkit import grading, impl

STEPS = impl.STEPS


@pytest.mark.parametrize("step", STEPS)
def test_step(step):
    todo = [f for f in impl.not_implemented("exercises") if f.startswith(step + ".")]
    if todo and not any(f.startswith(step + ".") for f in impl.written("exercises")):
        pytest.skip(f"not implemented yet: {', '.join(todo)}")
    rep = grading.grade("exercises", steps=step, inputs="practice", timeout=60)
    failed = [f"{r.check.number} {r.check.title}: {r.output}" for r in rep.results if not r.passed]
    assert not (todo or failed), "\\n".join(([f"not implemented yet: {', '.join(todo)}"] if todo else []) + failed)
'''


def student(out, force: bool = False) -> dict:
    """Write the student handout to the folder ``out``; returns a summary (files, checks)."""
    from labkit import impl, labbook
    from labkit.grading import practice

    src = _source_root()
    out = _claim_out(Path(out), force, "folder")
    with outputs.allow_overwrite(force), outputs.writing(out, folder=True) as tmp:
        for name in ("labkit", "exercises", "urdf") + HANDOUT_FILES:
            p = src / name
            if p.is_dir():
                shutil.copytree(p, tmp / name, ignore=_ignore(src))
            elif p.is_file():
                shutil.copy2(p, tmp / name)
        (tmp / "pyproject.toml").write_text(handout_pyproject((src / "pyproject.toml").read_text()))
        (tmp / "Makefile").write_text(handout_makefile((src / "Makefile").read_text()))
        (tmp / "docs").mkdir()
        for name in HANDOUT_DOCS:  # after every other file: what a doc names must be there
            (tmp / "docs" / name).write_text(handout_doc((src / "docs" / name).read_text(), tmp, tmp / "docs"))
        (tmp / "README.md").write_text(handout_doc((src / HANDOUT_README).read_text(), tmp, tmp))
        (tmp / "tests").mkdir()
        (tmp / "tests" / "test_exercises.py").write_text(HANDOUT_TEST)
        # the lab book built from the checkout's jupytext sources, without outputs and without the pairing
        labbook.build(src / "labbook", tmp / "labbook", paired=False)
        data = practice.build(impl.load("solutions"), __version__)
        (tmp / "labkit" / "grading" / "practice.json").write_text(json.dumps(data, separators=(",", ":")) + "\n")
    return {"out": str(out), "files": sum(p.is_file() for p in out.rglob("*")), "practice_checks": len(data["checks"])}


SETUP_SH = r'''#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder image.
set -euo pipefail
ROOT="${AUTOGRADER_ROOT:-/autograder}"
SRC="$ROOT/source"
export DEBIAN_FRONTEND=noninteractive
need_py() { command -v "$1" >/dev/null && "$1" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; }
PY=""
for c in python3 python3.12 python3.11; do if need_py "$c"; then PY="$c"; break; fi; done
if [ -z "$PY" ] || ! "$PY" -m venv --help >/dev/null 2>&1 || ! command -v unshare >/dev/null || ! command -v setpriv >/dev/null; then
    apt-get update
    apt-get install -y --no-install-recommends python3 python3-venv python3-pip util-linux ca-certificates
    for c in python3 python3.12 python3.11; do if need_py "$c"; then PY="$c"; break; fi; done
    if [ -z "$PY" ]; then apt-get install -y --no-install-recommends python3.11 python3.11-venv && PY=python3.11; fi
fi
"$PY" -m venv "$ROOT/venv"
"$ROOT/venv/bin/pip" install --disable-pip-version-check -q -c "$SRC/constraints.txt" "$SRC"/labkit-*.whl
# graded code runs as this user: no home, no shell, no groups
id labkit-sandbox >/dev/null 2>&1 || useradd --system --no-create-home --shell /usr/sbin/nologin labkit-sandbox
# byte code checked against the source by hash: a .pyc forged with the source's mtime and size is ignored
"$ROOT/venv/bin/python" -m compileall -q --invalidation-mode checked-hash "$ROOT/venv/lib" || true
chown -R root:root "$ROOT/venv" "$SRC"
chmod -R go-w "$ROOT/venv" "$SRC"
chmod 0700 "$SRC"
'''

RUN_AUTOGRADER = r'''#!/usr/bin/env bash
# Gradescope runs this as root for every submission: grade /autograder/submission on hidden inputs
# into /autograder/results/results.json (always written, also for an empty or broken submission).
ROOT="${AUTOGRADER_ROOT:-/autograder}"
PY="${LABKIT_PYTHON:-$ROOT/venv/bin/python}"
cd "$ROOT" 2>/dev/null || cd /
exec "$PY" -I -m labkit.grading.autograder --root "$ROOT"
'''


@contextlib.contextmanager
def built_wheel():
    """labkit's wheel (with the solutions), built from a clean copy of the checkout, for the block."""
    src = _source_root()
    with tempfile.TemporaryDirectory(prefix="labkit-wheel-", ignore_cleanup_errors=True) as scratch:
        build = Path(scratch)
        shutil.copytree(src, build / "src", ignore=shutil.ignore_patterns(
            ".git", ".venv", "__pycache__", "*.egg-info", ".pytest_cache", "demo-output", "tests", "build", "dist"))
        p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                            "--disable-pip-version-check", "-w", str(build / "dist"), str(build / "src")],
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise RuntimeError(f"building labkit's wheel failed: {p.stderr.strip()[-600:]}")
        (wheel,) = list((build / "dist").glob("labkit-*.whl"))
        yield wheel


def autograder(out, force: bool = False, visibility: str = "after_due_date", seed: str = "submission",
               deadline: float = 300.0, timeout: float = 20.0, practice_feedback: bool = True,
               challenge=None, steps=None) -> dict:
    """Write the Gradescope autograder zip ``out``; returns a summary. ``challenge``: the class
    challenge's bundle (True or the instructor's TOML, copied in), posting a leaderboard entry.
    ``steps``: grade only these (a week's assignment; :func:`labkit.grading.select_steps`), else all."""
    from labkit.grading import select_steps

    _check_autograder_options(visibility, seed)
    steps = None if steps is None else select_steps(steps)  # a bad step: one line, before the work
    challenge_text = None
    if challenge:
        from labkit.grading import challenge as challenge_mod

        cfg = challenge_mod.load_config(None if challenge is True else challenge)  # a bad file: one line, before the work
        challenge_text = Path(cfg.source).read_text()
    src = _source_root()
    out = _claim_out(Path(out), force, "file")
    config = {"labkit": __version__, "visibility": visibility, "seed": seed, "salt": secrets.token_hex(32),
              "deadline": deadline, "timeout": timeout, "practice_feedback": practice_feedback}
    if challenge_text is not None:
        config["challenge"] = "challenge.toml"
    if steps is not None:
        config["steps"] = steps
    with built_wheel() as wheel, outputs.allow_overwrite(force), outputs.writing(out) as tmp, \
            zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for name, text in (("setup.sh", SETUP_SH), ("run_autograder", RUN_AUTOGRADER)):
            info = zipfile.ZipInfo(name)
            info.external_attr = 0o100755 << 16  # executable
            z.writestr(info, text, compress_type=zipfile.ZIP_DEFLATED)
        z.write(wheel, wheel.name)
        z.write(src / "constraints.txt", "constraints.txt")
        z.writestr("labkit-autograder.json", json.dumps(config, indent=2) + "\n")
        if challenge_text is not None:
            z.writestr("challenge.toml", challenge_text)
    return {"out": str(out), "wheel": wheel.name, "visibility": visibility, "seed": seed,
            "challenge": bool(challenge_text), "steps": steps}
