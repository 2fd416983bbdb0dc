"""The lab book (labbook/, labkit/labbook.py): every notebook, built from its jupytext source, in
a student handout with the reference copied into exercises/, runs top to bottom on the practice
data with full self-check marks, figures and the 3-D replay and nothing on stderr (the first also
in the checkout on the reference, LABKIT_IMPL=solutions); on the stubs it stops at its first
unwritten step with one line; the notebooks cover all nine steps; a notebook's self-check prints
what ``labkit grade --step`` prints.

Each notebook runs in a fresh kernel with a per-cell timeout and the quick settings
(``LABKIT_LABBOOK_QUICK=1``: shorter sweeps)."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError

from labkit import impl, labbook
from labkit.cli import main
from labkit.sandbox import launch

ROOT = Path(__file__).resolve().parents[2]
SOURCES = sorted((ROOT / "labbook").glob("[0-9][0-9]_*.py"))
#: seconds a cell may take (the longest takes a few seconds on the reference)
CELL_TIMEOUT = 60
TOTAL = re.compile(r"Total: (\d+)/(\d+) points")


def _env(monkeypatch, impl_name):
    monkeypatch.setenv(labbook.ENV_IMPL, impl_name)
    monkeypatch.setenv(labbook.ENV_QUICK, "1")


def _execute(path: Path, cwd: Path):
    """The executed notebook and the CellExecutionError that stopped it (None: ran to the end)."""
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, startup_timeout=60, kernel_name="python3",
                            resources={"metadata": {"path": str(cwd)}})
    try:
        client.execute()
    except CellExecutionError as e:
        return nb, e
    return nb, None


def _outputs(cell):
    return cell.get("outputs", []) if cell.cell_type == "code" else []


def _text(cell) -> str:
    return "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "") for o in _outputs(cell))


def _checks(source: str) -> list[str]:
    return re.findall(r'lb\.check\("([^"]+)"\)', source)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("labbook")
    return {p.stem: p for p in labbook.build(out=out)}


def test_every_source_is_built_without_outputs(built):
    assert SOURCES and sorted(built) == [p.stem for p in SOURCES]
    for src in SOURCES:
        nb = nbformat.read(built[src.stem], as_version=4)
        nbformat.validate(nb)
        # one cell per percent marker of the source, none executed
        assert len(nb.cells) == len(re.findall(r"^# %%", src.read_text(), flags=re.M))
        assert all(not _outputs(c) and c.get("execution_count") is None for c in nb.cells if c.cell_type == "code")
        assert nb.metadata["jupytext"]["formats"] == "ipynb,py:percent"


def test_the_notebooks_cover_all_nine_steps_each_with_its_idea_its_equations_and_questions():
    stepped, checked = set(), set()
    for src in SOURCES:
        text = src.read_text()
        steps = [impl_step(s) for s in re.findall(r'lb\.step\("(ex\d\d)"\)', text)]
        stepped.update(steps)
        for c in _checks(text):
            checked.update(impl_step(s) for s in c.split(","))
        assert re.search(r"\\qquad \(\d\.\d+\)", text), f"{src.name}: no numbered equation"
        assert "## Questions to explore" in text, src.name
        assert "lb.replay(" in text and "plt.show()" in text, src.name
        # each step a notebook runs is self-checked after it
        for m in re.finditer(r'lb\.step\("(ex\d\d)"\)', text):
            later = [impl_step(x) for c in _checks(text[m.end():]) for x in c.split(",")]
            assert impl_step(m.group(1)) in later, (src.name, m.group(1))
    assert stepped == checked == set(impl.STEPS)


def impl_step(short: str) -> str:
    return next(s for s in impl.STEPS if s.startswith(short))


def _assert_full_run(nb) -> None:
    """Every self-check of the executed notebook at full marks, a figure and the 3-D replay shown,
    nothing on a cell's stderr."""
    cells = [c for c in nb.cells if c.cell_type == "code"]
    totals = [TOTAL.findall(_text(c)) for c in cells if _checks(c.source)]
    assert totals and all(len(t) == 1 and t[0][0] == t[0][1] != "0" for t in totals), totals
    data = [o.get("data", {}) for c in cells for o in _outputs(c)]
    assert any("image/png" in d for d in data), "no figure"
    assert any("labkit-data" in d.get("text/html", "") and "three.js" in d["text/html"] for d in data), "no replay"
    # no walls of warnings: nothing reaches a cell's stderr
    noise = [o.text[:300] for c in cells for o in _outputs(c) if o.output_type == "stream" and o.name == "stderr"]
    assert not noise, noise


# every notebook runs in the handout (below) on the stored practice data; here the first runs on the
# reference in the checkout (LABKIT_IMPL=solutions, the references computed), as `make lab` does
@pytest.mark.parametrize("name", [p.stem for p in SOURCES[:1]])
def test_notebook_runs_on_the_reference_with_full_self_check_marks(name, built, tmp_path, monkeypatch):
    _env(monkeypatch, "solutions")
    nb, err = _execute(built[name], tmp_path)
    assert err is None, str(err)[-3000:]
    _assert_full_run(nb)


@pytest.mark.parametrize("name", [p.stem for p in SOURCES])
def test_notebook_stops_at_its_first_unwritten_step_with_one_line_on_the_stubs(name, built, tmp_path, monkeypatch):
    _env(monkeypatch, "exercises")
    nb, err = _execute(built[name], tmp_path)
    assert err is not None, "the stubs ran to the end"
    code = [c for c in nb.cells if c.cell_type == "code"]
    failed = [i for i, c in enumerate(code) if any(o.output_type == "error" for o in _outputs(c))]
    assert len(failed) == 1, failed
    cell = code[failed[0]]
    first_step = next(i for i, c in enumerate(code) if "lb.step(" in c.source)
    assert failed[0] == first_step, cell.source
    (error,) = [o for o in _outputs(cell) if o.output_type == "error"]
    assert error.ename == "NotWritten" and len(error.traceback) == 1, error.traceback
    line = error.traceback[0]
    assert "not written yet" in line and "NotImplementedError" in line and "\n" not in line, line
    assert all(not _outputs(c) for c in code[failed[0] + 1:]), "cells ran after the stop"


@pytest.fixture(scope="module")
def handout(tmp_path_factory):
    """A student handout with the reference copied into its exercises/, installed in a venv of
    its own (the dependencies of this run through a .pth, as tests/grading/test_grading_handout.py)."""
    base = tmp_path_factory.mktemp("handout")
    out = base / "handout"
    assert main(["release", "--student", str(out)]) == 0
    for f in (ROOT / "solutions").glob("ex*.py"):
        shutil.copy2(f, out / "exercises" / f.name)
    venv = base / "venv"
    subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", "--without-pip", str(venv)],
                   check=True)
    (site,) = list((venv / "lib").glob("python*/site-packages"))
    (site / "labkit-deps.pth").write_text("\n".join(launch.child_sys_path()) + "\n")
    # the build backend (setuptools) from this run's environment, as tests/docs/test_packaging.py builds
    # the wheel: no isolated build environment installed for it first (offline, 2 s a handout)
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "-q",
                        "--disable-pip-version-check", "--no-deps", "--no-build-isolation", "-e", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr[-2000:]
    return out, venv


#: every notebook given, one after the other, each in a kernel of its own started for it; one
#: interpreter for all (it imports nbclient once): "== NAME" on stdout and stderr before each, then its
#: self-check totals and the lab book's first line
_RUN_IN_HANDOUT = """
import re, sys, nbformat
from nbclient import NotebookClient
timeout, out = int(sys.argv[1]), sys.argv[2]
for path in sys.argv[3:]:
    name = path.rsplit("/", 1)[-1]
    print("==", name, flush=True)
    print("==", name, file=sys.stderr, flush=True)
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=timeout, startup_timeout=60, kernel_name="python3").execute()
    nbformat.write(nb, out + "/" + name)
    text = "".join(o.get("text", "") + o.get("data", {}).get("text/plain", "")
                   for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))
    print("\\n".join(re.findall(r"Total: \\d+/\\d+ points", text)))
    print(next(line for line in text.splitlines() if line.startswith("labkit lab book:")), flush=True)
"""


def test_the_handout_carries_the_lab_book_and_it_runs_on_the_reference_copied_in(handout, tmp_path):
    out, venv = handout
    nbs = sorted((out / "labbook").glob("*.ipynb"))
    assert [p.stem for p in nbs] == [p.stem for p in SOURCES]
    assert not list((out / "labbook").glob("*.py")), "the handout carries the notebooks, not their sources"
    assert "jupytext" not in nbformat.read(nbs[0], as_version=4).metadata
    # the six in one interpreter, each in a fresh kernel (as before, one process each: the same runs,
    # the same checks a notebook; nbclient imported once instead of six times)
    p = subprocess.run([str(venv / "bin" / "python"), "-c", _RUN_IN_HANDOUT, str(CELL_TIMEOUT), str(tmp_path),
                        *map(str, nbs)], capture_output=True, text=True, cwd=out, timeout=600 * len(nbs),
                       env={"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(venv.parent), labbook.ENV_QUICK: "1"})
    assert p.returncode == 0, p.stderr[-3000:]
    runs = dict(re.findall(r"^== (\S+)\n(.*?)(?=^== |\Z)", p.stdout, flags=re.M | re.S))
    assert sorted(runs) == [nb.name for nb in nbs], p.stdout
    for nb in nbs:
        stdout = runs[nb.name]
        totals = TOTAL.findall(stdout)
        assert totals and all(a == b != "0" for a, b in totals), (nb.name, stdout)
        assert f"running your code in {out / 'exercises'}" in stdout, (nb.name, stdout)
        _assert_full_run(nbformat.read(tmp_path / nb.name, as_version=4))


def test_a_self_check_prints_what_labkit_grade_prints(capsys):
    report = labbook.check("ex01", impl="exercises")
    ours = capsys.readouterr().out
    code = main(["grade", "--step", "ex01", "--impl", "exercises", "--inputs", "practice", "--no-results"])
    cli = capsys.readouterr().out
    assert code == 0 and report.score == 0 and report.max_score > 0
    for r in report.results:  # every check, its points and its result in the same words
        assert r.check.number in ours and r.check.number in cli
    total = lambda text: re.sub(r", [\d.]+ s;", ",", re.search(r"Total: .*", text).group(0))  # noqa: E731
    assert total(ours) == total(cli) == f"Total: 0/{report.max_score} points (0/{len(report.results)} checks passed, " \
                                        f"practice inputs)"


def test_step_names_what_is_missing_in_one_line_and_returns_the_module(tmp_path, monkeypatch):
    folder = tmp_path / "mine"
    shutil.copytree(ROOT / "solutions", folder, ignore=shutil.ignore_patterns("__pycache__"))
    stub = (ROOT / "exercises" / "ex06_mtn.py").read_text()
    (folder / "ex06_mtn.py").write_text(stub)
    monkeypatch.setattr(labbook, "IMPL", str(folder))
    assert labbook.step("ex05").lq_solve  # written: the module of the folder
    assert labbook.needs("ex07") == ["ex05_lq", "ex06_mtn", "ex07_mtnd"]
    for s in ("ex06", "ex07"):
        with pytest.raises(labbook.NotWritten) as e:
            labbook.step(s)
        msg = str(e.value)
        assert "\n" not in msg and "ex06_mtn.py" in msg and e.value._render_traceback_() == [msg]
    assert "task_accel, mtn_problem still raise NotImplementedError" in str(pytest.raises(
        labbook.NotWritten, labbook.step, "ex06").value)


def test_a_labkit_error_in_a_notebook_is_one_line(tmp_path, monkeypatch):
    _env(monkeypatch, "solutions")
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("from labkit import labbook as lb\nIMPL = lb.start()"),
        nbformat.v4.new_code_cell('from labkit.ch2.plan import plan\nplan("planar3r", "line", "pgv", ds=5.0)')])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    path = tmp_path / "bad.ipynb"
    nbformat.write(nb, path)
    done, err = _execute(path, tmp_path)
    assert err is not None
    (error,) = [o for o in done.cells[1].outputs if o.output_type == "error"]
    assert error.ename == "InputError" and len(error.traceback) == 1, error.traceback
    assert error.traceback[0].startswith("InputError: ds = 5") and "\n" not in error.traceback[0]


def _free_after_a_step(src: Path) -> list:
    """Assignments that follow a cell's ``lb.step(...)``, use nothing of it (nor IMPL, which runs it) and set a
    name a later cell uses: on blank code the step refuses, they are never made, later cells fail on the name."""
    import ast

    found = []
    cells = [c for c in src.read_text().split("# %%") if not c.startswith(" [markdown]")]
    for i, cell in enumerate(cells):
        if "lb.step(" not in cell:
            continue
        names = [n for c in cells[i + 1:] for n in ast.walk(ast.parse(c)) if isinstance(n, ast.Name)]
        later = {n.id for n in names} - {n.id for n in names if isinstance(n.ctx, ast.Store)}  # used, not set again
        tainted, after = {"IMPL"}, False
        for node in ast.parse(cell).body:
            used = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}
            if not after:
                after = "lb.step(" in ast.unparse(node)
                tainted |= {n.id for t in getattr(node, "targets", ()) for n in ast.walk(t) if isinstance(n, ast.Name)}
                continue
            targets = {n.id for t in getattr(node, "targets", ()) for n in ast.walk(t) if isinstance(n, ast.Name)}
            if isinstance(node, ast.Assign) and not (used - targets) & tainted and targets & later:
                found.append(f"{src.name} cell {i}: {ast.unparse(node)[:60]}")
            tainted |= targets if (used & tainted) else set()
    return found


def test_what_a_cell_sets_up_comes_before_its_step_so_the_refusal_is_the_only_error():
    """Notebook 01 ran `robot = load(...)` after `lb.step("ex01")`: on blank code every later cell using robot
    failed with NameError after the one-line refusal."""
    assert [f for src in SOURCES for f in _free_after_a_step(src)] == []
