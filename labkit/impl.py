"""The one switch between the reference math and a student's: every method labkit runs is reached through
:func:`load`, on ``solutions`` (default), ``exercises`` (the stubs a student fills in) or a folder of the same files.

Example:
    >>> from labkit import impl
    >>> m = impl.load("solutions")
    >>> m.ex01_pinv.weighted_pinv  # doctest: +ELLIPSIS
    <function weighted_pinv at ...>
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import importlib
import importlib.util
import sys
from pathlib import Path

from labkit.errors import InputError, LabkitError, Param

#: the two implementations shipped with labkit, by the name users type and the package that holds
#: them (installed under labkit's own namespace: no top-level ``solutions`` in site-packages)
PACKAGES = {"solutions": "labkit.solutions", "exercises": "labkit.exercises"}
#: the package a student folder given to --impl is imported as (its name + a digest of its path)
STUDENT_PACKAGE = "labkit_student_"


def is_students(module: str) -> bool:
    """Whether ``module`` (a ``__name__``) is a student's: the installed exercises or an ``--impl`` folder."""
    return module.split(".")[0] == "exercises" or module.startswith((PACKAGES["exercises"], STUDENT_PACKAGE))


@functools.cache
def _steps() -> tuple:
    """The exercise steps in course order: per method record those of its functions, then its own (ex01 with PGV)."""
    from labkit import methods

    steps = [s for m in sorted(methods.METHODS.values(), key=lambda m: (m.chapter, m.order))
             for s in [f.split(".")[0] for f in m.functions] + [m.step]]
    return tuple(dict.fromkeys(steps))


def __getattr__(name):
    if name == "STEPS":  # computed on first use: importing labkit.impl stays free of the records
        return list(_steps())
    raise AttributeError(name)


class LoadError(LabkitError):
    """A step file cannot be imported; not an InputError, which a check may expect the student's function to raise."""


#: what every refusal of a run that needs the reference says (``labkit grade``, ``plan``, ``reproduce``, ...)
NO_REFERENCE = "the reference solutions are not installed here (a student handout has none)"


class NoReferenceError(LoadError):
    """``what`` needs the reference solutions, which a student handout has not; ``advice``: what to do instead."""

    def __init__(self, what: str = "--impl solutions", advice: str = "run with --impl exercises or your folder"):
        super().__init__(f"{what}: {NO_REFERENCE}; {advice}")


def require_reference(what: str, advice: str) -> None:
    """:class:`NoReferenceError` before any work where the reference is missing (for what needs it whatever --impl)."""
    if not available("solutions"):
        raise NoReferenceError(what, advice)


class NotImplementedYet(InputError):
    """A run met an unwritten stub (``todo``, "ex04: implement k1_of (eq. 2.23)"): the demo tells it from a failure."""

    def __init__(self, message=None, *, todo: str = "", left: tuple = (), **fields):
        super().__init__(message, **fields)
        self.todo = todo
        self.left = tuple(left)  #: the other stubs the run calls ("ex01_pinv.weighted_pinv", ...)

    @property
    def step(self) -> str | None:
        """The step file to write ("ex04_acc.py"), where ``todo`` names it as the stubs do."""
        head = self.todo.split(":", 1)[0].strip()
        return next((s + ".py" for s in _steps() if head and s.split("_")[0] == head), None)

    @property
    def steps(self) -> list:
        """Every step file the run still needs written, in course order: ``step`` and those of ``left``."""
        named = {self.todo.split(":", 1)[0].strip()} | {f.split("_")[0] for f in self.left}
        return [s + ".py" for s in _steps() if s.split("_")[0] in named]


def not_yet(impl, e: NotImplementedError, method=None) -> NotImplementedYet:
    """The line for a stub's NotImplementedError: its words, the other stubs ``method`` runs, how to run without."""
    what = str(e) or "a step raised NotImplementedError"
    stubs = set(not_implemented(str(impl))) if method is not None else set()
    # the stub that raised names its function ("ex06: implement task_accel (eq. 3.12)")
    own = [f for f in sorted(stubs) if f.split(".")[0] == getattr(method, "step", None)]  # its own step file's
    left = [f for f in dict.fromkeys((*getattr(method, "functions", ()), *own))
            if f in stubs and f" {f.split('.')[1]} " not in f" {what} "]
    by_step: dict = {}
    for f in left:
        by_step.setdefault(f.split(".")[0].split("_")[0], []).append(f.split(".")[1])
    also = (f"; still to write for {method.label}: " + "; ".join(f"{', '.join(fs)} ({st})" for st, fs in by_step.items())
            if left else "")
    ref = available("solutions")
    tail = (("; implement them, or run with ", Param("impl", "solutions")) if left else
            (" (implement it, or run with ", Param("impl", "solutions"), ")")) if ref else ()
    return NotImplementedYet((Param("impl", str(impl)), f": {what}{also}", *tail), name="impl", value=str(impl),
                             expected="an implementation with this step written", todo=what, left=tuple(left))


def available(name: str = "solutions") -> bool:
    """Is the implementation ``name`` installed (a handout has no solutions)? Found without importing it."""
    try:
        return importlib.util.find_spec(PACKAGES[name]) is not None
    except (ImportError, ValueError, KeyError):
        return False


#: the line of default() was written in this process
_NOTED = False


def default(given=None, note: bool = True) -> str:
    """What ``--impl`` means: ``given``; else the reference where installed, else the ``exercises`` and, with
    ``note``, a line on stderr saying so and which steps are not implemented yet."""
    if given:
        return given
    if available("solutions"):
        return "solutions"
    global _NOTED
    if note and not _NOTED:
        _NOTED = True  # once a process: the demo's steps, each a command, would repeat it
        todo, short = not_implemented("exercises"), [s.split("_")[0] for s in _steps()]
        left = [i for i, s in enumerate(_steps()) if any(f.startswith(s + ".") for f in todo)]
        # one line that fits a terminal: the steps by number, a run of them as "ex03-ex10"
        runs = [[i for _, i in g] for _, g in itertools.groupby(enumerate(left), lambda t: t[1] - t[0])]
        which = ", ".join(short[r[0]] if len(r) == 1 else f"{short[r[0]]}-{short[r[-1]]}" for r in runs)
        rest = (f"; not written yet: {which} (labkit grade --step STEP checks one)" if left
                else "; every step is written")
        sys.stderr.write(f"labkit: running --impl exercises, your code (a student handout has no reference){rest}\n")
    return "exercises"


def _functions(impl: str) -> list:
    """(step.function, still the stub?) for every public function of ``impl``'s step files, read from the source."""
    import ast

    folder = folder_of(impl)
    if folder is None:
        return []
    out = []
    for step in _steps():
        f = folder / f"{step}.py"
        try:
            tree = ast.parse(f.read_text())
        except (OSError, SyntaxError, ValueError):
            continue
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
                body = [b for b in node.body if not (isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant))]
                stub = len(body) == 1 and isinstance(body[0], ast.Raise) and "NotImplementedError" in ast.dump(body[0])
                out.append((f"{step}.{node.name}", stub))
    return out


def chosen(given=None) -> str:
    """``--impl`` (:func:`default`) loaded before any work: refused by the command, never a failure of each plan."""
    name = default(given)
    load(name)
    return name


def not_implemented(impl: str) -> list:
    """The contract functions of ``impl`` still raising the stub's NotImplementedError, read from the source."""
    return [f for f, stub in _functions(impl) if stub]


def written(impl: str) -> list:
    """The public functions of ``impl``'s step files that are no longer the stub."""
    return [f for f, stub in _functions(impl) if not stub]


class Impl:
    """Attribute access to the step modules of one implementation: ``impl.ex04_acc.acc_qpp``."""

    def __init__(self, name: str, package: str):
        self.name, self.package = name, package

    def __getattr__(self, step):
        if step not in _steps():
            raise AttributeError(step)
        try:
            return importlib.import_module(f"{self.package}.{step}")
        except SyntaxError as e:
            bad = Path(e.filename).name if e.filename else f"{step}.py"
            raise LoadError(f"--impl {self.name}: {bad} does not compile: {e.msg} at line "
                            f"{e.lineno}; fix it (python -m py_compile {e.filename})") from None
        except ImportError as e:
            if getattr(e, "name", None) == f"{self.package}.{step}":
                if self.name == "solutions" and not available("solutions"):
                    raise NoReferenceError() from None
                raise LoadError(f"--impl {self.name}: there is no {step}.py; the folder must hold "
                                f"the step files {', '.join(s + '.py' for s in _steps())} (copy exercises/)") from None
            raise LoadError(f"--impl {self.name}: importing {step}.py failed: {e}") from None

    def __repr__(self):
        return f"Impl({self.name!r})"


def check_folder(impl: str) -> Path:
    """The ``--impl`` folder, checked without importing (the grader's parent never runs student code): a step file."""
    folder = Path(impl).expanduser().resolve()
    listed = ", ".join(s + ".py" for s in _steps())
    if folder.is_file():
        hint = f" (this one is a step file: --impl {folder.parent})" if folder.stem in _steps() else ""
        raise InputError(f"--impl {impl}: is a file, not a folder; give the folder that holds the step files "
                         f"({listed}; e.g. a copy of exercises/), or 'solutions' / 'exercises'{hint}")
    if not folder.is_dir():
        raise InputError(f"--impl {impl}: no such folder; give 'solutions', 'exercises' or a folder "
                         f"holding {listed}")
    if not any((folder / f"{s}.py").exists() for s in _steps()):
        raise InputError(f"--impl {impl}: the folder holds none of the step files ({listed}); "
                         f"point it at your copy of exercises/")
    return folder


def _package_for_folder(folder: Path) -> str:
    folder = check_folder(str(folder))
    pkg = STUDENT_PACKAGE + hashlib.sha1(str(folder).encode()).hexdigest()[:10]
    if pkg not in sys.modules:
        spec = importlib.util.spec_from_file_location(
            pkg, folder / "__init__.py", submodule_search_locations=[str(folder)])
        assert spec is not None and spec.loader is not None  # a .py location always has its loader
        mod = importlib.util.module_from_spec(spec)
        sys.modules[pkg] = mod
        if (folder / "__init__.py").exists():
            spec.loader.exec_module(mod)
    return pkg


def folder_of(impl: str) -> Path | None:
    """The folder of ``impl``'s step files, found without importing it (None: a package not installed here)."""
    name = package_name(impl)
    if name is None:
        return Path(impl).expanduser()
    spec = importlib.util.find_spec(PACKAGES[name])
    locs = list(spec.submodule_search_locations or []) if spec is not None else []
    return Path(locs[0]) if locs else None


def package_name(impl) -> str | None:
    """'solutions' or 'exercises' when ``impl`` names one (any case, unless a folder of that spelling exists)."""
    key = str(impl).strip().lower()
    if key in PACKAGES and (key == str(impl) or not Path(impl).expanduser().exists()):
        return key
    return None


def load(impl: str = "solutions") -> Impl:
    """``solutions``, ``exercises`` or a path to a folder with the same step files."""
    name = package_name(impl)
    if name == "solutions" and not available("solutions"):
        # here, not at the first step: a run must not get as far as code that only the reference has
        # (labkit.ch2.fast) or count the missing import as a failure of its own
        raise NoReferenceError()
    if name is not None:
        return Impl(name, PACKAGES[name])
    return Impl(impl, _package_for_folder(Path(impl)))
