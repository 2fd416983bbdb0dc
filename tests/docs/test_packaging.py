"""labkit installs anywhere, not only as an editable checkout: a wheel built from the checkout,
installed in a fresh venv outside it, finds its URDFs, plans and grades, and asks for the
dependency versions constraints.txt pins and declares every package it imports; nothing but ``labkit``
is installed at the top level (no ``solutions`` / ``exercises`` packages to collide with another
course's); ``labkit --version`` prints the version pyproject takes from ``labkit.__version__``."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_pyproject_lists_every_package_folder():
    """setuptools installs only the packages it is told of: a new folder under labkit/ that is not
    listed would be missing from every wheel."""
    listed = set(_pyproject()["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "labkit").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    assert found - listed == set(), f"add to pyproject [tool.setuptools] packages: {sorted(found - listed)}"
    mapped = _pyproject()["tool"]["setuptools"]["package-dir"]
    assert mapped == {"labkit.exercises": "exercises", "labkit.solutions": "solutions", "labkit.urdf": "urdf"}
    assert listed - found - set(mapped) == set(), "pyproject lists packages that do not exist"


def test_version_is_the_package_version(capsys):
    from labkit import __version__
    from labkit.cli import main

    try:
        rc = main(["--version"])
    except SystemExit as e:
        rc = e.code
    assert rc in (0, None)
    assert capsys.readouterr().out.strip() == f"labkit {__version__}"
    assert "version" in _pyproject()["project"]["dynamic"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # built from a copy of the sources: setuptools writes build/ into the source folder, and a
    # stale build/lib (a module since removed) would end up in the wheel and dirty the checkout
    src = tmp_path_factory.mktemp("src") / "labkit-src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache", "demo-output"))
    # no build isolation: the venv's setuptools builds it, no download of a build environment
    p = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                        "-w", str(out), str(src)], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-2000:]
    (w,) = out.glob("labkit-*.whl")
    return w


def test_wheel_holds_only_labkit_and_its_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert top == {"labkit"}, top
    for robot in ("planar3r", "planar3r_hs", "ur10", "lwr4"):
        assert f"labkit/urdf/{robot}.urdf" in names
    assert "labkit/solutions/ex04_acc.py" in names and "labkit/exercises/ex04_acc.py" in names


@pytest.fixture(scope="module")
def fresh_venv(wheel, tmp_path_factory) -> Path:
    """A new venv outside the checkout with the wheel installed by pip, its dependencies this
    run's (a .pth to their site folders, as tests/grading/test_grading_handout.py does): a full
    install from the index would repeat what ``make setup`` does; that the wheel asks for these
    very versions is :func:`test_the_wheel_requires_what_constraints_txt_pins`."""
    from labkit.sandbox import launch

    venv = tmp_path_factory.mktemp("venv") / "v"
    subprocess.run([getattr(sys, "_base_executable", sys.executable), "-m", "venv", "--without-pip", str(venv)],
                   check=True, timeout=300)
    (site,) = list((venv / "lib").glob("python*/site-packages"))
    (site / "labkit-deps.pth").write_text("\n".join(launch.child_sys_path()) + "\n")
    p = subprocess.run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "-q",
                        "--disable-pip-version-check", "--no-deps", str(wheel)],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    return venv


def _requirements(wheel):
    """The wheel's Requires-Dist: (the core ones, those of every extra)."""
    from packaging.requirements import Requirement

    with zipfile.ZipFile(wheel) as z:
        meta = z.read(next(n for n in z.namelist() if n.endswith(".dist-info/METADATA"))).decode()
    reqs = [Requirement(line.split(":", 1)[1].strip()) for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    return [r for r in reqs if r.marker is None or r.marker.evaluate({"extra": ""})], reqs


def _pulled_in(reqs) -> set:
    """The distributions ``reqs`` install, with what they require in turn (as installed here)."""
    from importlib import metadata

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    seen: set = set()
    todo = list(reqs)
    while todo:
        r = todo.pop()
        if (name := canonicalize_name(r.name)) in seen:
            continue
        seen.add(name)
        try:
            sub = [Requirement(x) for x in metadata.requires(r.name) or []]
        except metadata.PackageNotFoundError:
            continue
        todo += [q for q in sub if q.marker is None or any(q.marker.evaluate({"extra": e}) for e in ("", *r.extras))]
    return seen


#: import names whose distribution metadata.packages_distributions() cannot tell (installed under cmeel.prefix)
IMPORTED_FROM = {"pinocchio": "pin"}


def test_the_wheel_requires_what_constraints_txt_pins(wheel):
    """Every dependency the wheel declares (its METADATA, extras aside) is pinned in
    constraints.txt, and the pinned version, the one this run tests, satisfies it."""
    from importlib import metadata

    from packaging.utils import canonicalize_name

    core, _ = _requirements(wheel)
    assert len(core) >= 5, core  # numpy, pin, pybullet, toppra, osqp, typer, matplotlib, ...
    pins = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        name, sep, version = line.split("#")[0].strip().partition("==")
        if sep:
            pins[canonicalize_name(name)] = version.strip()
    for r in core:
        name = canonicalize_name(r.name)
        assert name in pins, f"{r.name} is not pinned in constraints.txt"
        assert r.specifier.contains(pins[name], prereleases=True), (str(r), pins[name])
        assert metadata.version(r.name) == pins[name], (r.name, metadata.version(r.name), pins[name])


def test_what_the_wheel_imports_it_declares(wheel):
    """Every third-party package the wheel's code imports (its source read, solutions included) is
    one its Requires-Dist installs: at a module's top, a core dependency (or one of theirs); inside
    a function, one of an extra's at least. The venv above sees this run's packages, so only this
    test would tell an import the wheel forgot to declare."""
    import ast
    from importlib import metadata

    from packaging.utils import canonicalize_name

    core, every = _requirements(wheel)
    from_core, from_any = _pulled_in(core), _pulled_in(every)
    known = metadata.packages_distributions()
    stdlib = set(sys.stdlib_module_names) | {"labkit", "__future__"}
    wrong = []
    with zipfile.ZipFile(wheel) as z:
        for f in (n for n in z.namelist() if n.endswith(".py")):
            def walk(node, inside: bool):
                for ch in ast.iter_child_nodes(node):
                    names = ([a.name for a in ch.names] if isinstance(ch, ast.Import) else
                             [ch.module] if isinstance(ch, ast.ImportFrom) and ch.level == 0 and ch.module else [])
                    for top in {n.split(".")[0] for n in names} - stdlib:
                        dists = {canonicalize_name(d) for d in known.get(top, [IMPORTED_FROM.get(top, top)])}
                        if not dists & (from_any if inside else from_core):
                            wrong.append(f"{f}: {'in a function' if inside else 'at the top'}: {top} ({', '.join(dists)})")
                    walk(ch, inside or isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef)))

            walk(ast.parse(z.read(f)), False)
    assert not wrong, "imports the wheel does not declare:\n" + "\n".join(wrong)


def _run(venv: Path, *args, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["MPLBACKEND"] = "Agg"
    return subprocess.run([str(venv / "bin" / args[0]), *args[1:]], capture_output=True, text=True,
                          timeout=900, cwd=cwd, env=env)


def test_installed_wheel_runs_outside_the_checkout(fresh_venv, tmp_path):
    p = _run(fresh_venv, "labkit", "robots", "--json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert [r["name"] for r in json.loads(p.stdout)] == ["planar3r", "planar3r-hs", "ur10", "lwr4", "lwr4-rotor"]

    p = _run(fresh_venv, "labkit", "plan", "--robot", "planar3r", "--task", "line", "--method", "pgv",
             "--json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    tf = json.loads(p.stdout)["tf"]
    assert 0.3 < tf < 2.0

    p = _run(fresh_venv, "labkit", "grade", "--impl", "solutions", "--no-results", cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]

    p = _run(fresh_venv, "labkit", "--version", cwd=tmp_path)
    assert p.returncode == 0 and p.stdout.startswith("labkit ")


def test_installed_wheel_has_nothing_top_level_but_labkit(fresh_venv, tmp_path):
    code = ("import importlib.util as u, labkit.solutions, labkit.exercises, labkit.urdf;"
            "print(u.find_spec('solutions') is None, u.find_spec('exercises') is None,"
            " labkit.__file__)")
    p = _run(fresh_venv, "python", "-c", code, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    no_sol, no_ex, where = p.stdout.split()
    assert no_sol == "True" and no_ex == "True"
    assert not Path(where).resolve().is_relative_to(ROOT), where


def test_what_make_prints_is_true_in_a_handout_too():
    """The handout's `make setup` printed 'the compiled joint path builds at its first use': a handout has no
    compiled path (labkit release leaves it out) and the reference's joint path is built by `make compiled`."""
    from labkit.grading.release import handout_makefile

    for text in ((ROOT / "Makefile").read_text(), handout_makefile((ROOT / "Makefile").read_text())):
        said = [ln for ln in text.splitlines() if "echo" in ln and "compiled" in ln and "make compiled" not in ln]
        assert not [ln for ln in said if "first use" in ln or "joint path" in ln], said


def test_a_handout_doc_names_the_students_file_or_says_a_path_is_not_there(tmp_path):
    """docs/equations.md sent students to `solutions/ex10_adaptive.py`, docs/results.md to `labkit/ch2/fast/`:
    neither is in a handout. The prose follows the rows' rule: the exercise's file, else said to be absent."""
    from labkit.grading.release import handout_doc

    (tmp_path / "exercises").mkdir()
    (tmp_path / "exercises" / "ex04_acc.py").write_text("")
    (tmp_path / "labkit" / "model").mkdir(parents=True)
    (tmp_path / "labkit" / "model" / "urdfgen.py").write_text("")
    text = ("# T\n\ndocumented in `solutions/ex04_acc.py`; the compiled path (`labkit/ch2/fast/`), "
            "`labkit/model/urdfgen.py:clip_inertia`, `exercises/exNN_*.py`.\n")
    out = handout_doc(text, tmp_path, tmp_path / "docs")
    assert "documented in `exercises/ex04_acc.py`;" in out
    assert "(`labkit/ch2/fast/` (not in this handout))" in out
    assert "`labkit/model/urdfgen.py:clip_inertia`," in out and "`exercises/exNN_*.py`." in out
