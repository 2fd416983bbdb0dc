"""The grader behind ``labkit grade``: graded checks of every contract function, run on a
student's implementation in a child process, judged in the parent against ``solutions``.

Public functions:

* :func:`grade` — run the checks, return a :class:`Report` (never raises for student errors);
* :func:`all_checks` — the registered checks (number, step, title, weight, functions called);
* :func:`select_steps` — turn ``--step`` text (``ex04_acc``, ``ex04``, ``4``) into step names;
* :func:`write_results` — Gradescope's ``results.json``, refusing to overwrite without ``force``.

Example:
    >>> from labkit.grading import all_checks
    >>> c = [c for c in all_checks() if c.number == "5.2"][0]
    >>> c.step, c.functions, c.kind
    ('ex05_lq', ('ex05_lq.lq_solve',), 'property')
"""
from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from labkit.errors import InputError, UnknownNameError
from labkit.impl import PACKAGES, STEPS, check_folder
from labkit.grading import checks_ch2  # noqa: F401  — registers the checks
from labkit.grading import checks_ch3  # noqa: F401
from labkit.grading.core import CHECKS, Check, Fail
from labkit.grading.runner import BatchFailure, Worker


@dataclass
class Result:
    check: Check
    score: int
    output: str
    seconds: float

    @property
    def passed(self) -> bool:
        return self.score == self.check.weight


@dataclass
class Report:
    impl: str
    results: list = field(default_factory=list)
    execution_time: float = 0.0

    @property
    def score(self) -> int:
        return sum(r.score for r in self.results)

    @property
    def max_score(self) -> int:
        return sum(r.check.weight for r in self.results)

    def summary(self) -> str:
        steps = sorted({r.check.step for r in self.results}, key=STEPS.index)
        passed = sum(r.passed for r in self.results)
        return (f"labkit grade: {self.score}/{self.max_score} points on {self.impl!r} "
                f"({passed}/{len(self.results)} checks passed, {len(steps)} step{'s' if len(steps) != 1 else ''})")

    def to_gradescope(self) -> dict:
        """Gradescope's results.json (autograder specification: top level + tests[])."""
        return {
            "score": self.score,
            "max_score": self.max_score,
            "execution_time": round(self.execution_time, 3),
            "output": self.summary(),
            "visibility": "visible",
            "tests": [
                {
                    "name": r.check.name,
                    "number": r.check.number,
                    "score": r.score,
                    "max_score": r.check.weight,
                    "status": "passed" if r.passed else "failed",
                    "output": r.output,
                    "visibility": "visible",
                }
                for r in self.results
            ],
        }


def all_checks() -> list[Check]:
    """The registered checks in course order (step, then check number)."""
    def key(c):
        s, k = c.number.split(".")
        return int(s), int(k)

    return sorted(CHECKS, key=key)


def select_steps(text: Optional[str]) -> list[str]:
    """``None`` -> every step; otherwise comma-separated ``ex04_acc`` / ``ex04`` / ``4``."""
    if text is None or not str(text).strip():
        return list(STEPS)
    out = []
    for part in str(text).split(","):
        p = part.strip().lower().removesuffix(".py")
        hit = [s for s in STEPS if p == s or p == s.split("_")[0] or (p.isdigit() and int(p) == int(s[2:4]))]
        if not hit:
            raise UnknownNameError("step", part.strip(), STEPS)
        out.extend(h for h in hit if h not in out)
    return out


def package_folder(name: str) -> str:
    """The folder ``labkit.impl.load(name)`` imports ``name`` ("solutions"/"exercises") from in this
    process, found without running it. The child is told this folder, so ``labkit grade`` grades
    the very package ``labkit plan/track --impl NAME`` run, never a same-named folder in the cwd.

    Example:
        >>> from pathlib import Path
        >>> Path(package_folder("solutions")).name
        'solutions'
    """
    import importlib.util

    try:
        spec = importlib.util.find_spec(PACKAGES.get(name, name))
    except (ImportError, ValueError):
        spec = None
    locs = list(spec.submodule_search_locations or []) if spec is not None else []
    if not locs:
        raise InputError(f"--impl {name}: no package {name!r} is importable here; reinstall labkit "
                         f"(pip install -e .) or give the folder holding your step files")
    return str(Path(locs[0]).resolve())


def resolve_impl(impl: str) -> str:
    """Check ``--impl`` in the parent *without importing it* (student code only runs in the child)."""
    if impl in ("solutions", "exercises"):
        package_folder(impl)
        return impl
    return str(check_folder(impl))


def grade(impl: str = "solutions", steps=None, timeout: float = 20.0, reference: str = "solutions",
          progress: Optional[Callable[[Result], None]] = None) -> Report:
    """Grade ``impl`` on the checks of ``steps`` (list of step names or ``--step`` text; None = all).

    Student code runs in a child process, ``timeout`` seconds per check (the parent kills it on
    expiry); references come from ``reference`` in this process. Every failure of student code
    costs only its check; the report always has one result per selected check.
    """
    from labkit import impl as impl_mod

    if timeout is None or not timeout > 0:
        raise InputError(f"--timeout must be a positive number of seconds, got {timeout}")
    impl_name = resolve_impl(impl)
    step_names = select_steps(steps) if not isinstance(steps, (list, tuple)) else select_steps(",".join(steps))
    ref = impl_mod.load(reference)
    report = Report(impl=impl)
    t_start = time.monotonic()
    selected = [c for c in all_checks() if c.step in step_names]
    # every reference value is computed before the first student call: student code runs as the
    # same user, and could otherwise rewrite a reference file (or a package the reference imports
    # lazily, like osqp) that this process has not read yet
    for step in step_names:  # also the modules only a judge calls into
        try:
            getattr(ref, step)
        except Exception:  # noqa: BLE001 — the builds below report a reference that cannot load
            pass
    plans = [_build(c, ref) for c in selected]
    w = Worker(impl_name, package_folder(impl_name) if impl_name in ("solutions", "exercises") else None)
    try:
        for c, (plan, build_s) in zip(selected, plans):
            r = _run_check(c, plan, build_s, w, timeout)
            report.results.append(r)
            if progress is not None:
                progress(r)
    finally:
        w.stop()
        report.execution_time = time.monotonic() - t_start
    return report


def _quiet(fn, *args):
    # numpy warnings while building references or judging odd student values would only clutter
    # the table: every problem they hint at is reported by the check's own message
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return fn(*args)


def _build(c: Check, ref):
    """(plan, seconds), or (message, seconds) when the reference itself failed: a grader bug."""
    t0 = time.monotonic()
    try:
        plan = _quiet(c.build, ref)
    except Exception as e:  # noqa: BLE001
        plan = (f"grader error while computing the reference ({type(e).__name__}: {e}); please report this "
                f"to the course staff")
    return plan, time.monotonic() - t0


def _run_check(c: Check, plan, build_s: float, w: Worker, timeout: float) -> Result:
    t0 = time.monotonic() - build_s
    if isinstance(plan, str):
        return Result(c, 0, plan, time.monotonic() - t0)
    try:
        outs = w.run([k.wire() for k in plan.calls], timeout)
    except BatchFailure as e:
        fn = ", ".join(sorted({k.path for k in plan.calls}))
        return Result(c, 0, f"{fn}: {e}", time.monotonic() - t0)
    try:
        note = _quiet(plan.judge, outs)
        return Result(c, c.weight, f"passed ({note})" if note else "passed", time.monotonic() - t0)
    except Fail as f:
        return Result(c, 0, str(f), time.monotonic() - t0)
    except Exception as e:  # noqa: BLE001 — odd student output the helpers did not foresee
        fn = ", ".join(sorted({k.path for k in plan.calls}))
        return Result(c, 0, f"{fn}: returned something the check cannot use ({type(e).__name__}: {e})",
                      time.monotonic() - t0)


def write_results(report_json: dict, path, force: bool = False) -> Path:
    """Write results.json; an existing file is kept unless ``force`` (InputError saying so)."""
    p = Path(path)
    if p.is_dir():
        raise InputError(f"--results {p} is a folder; give a file name, e.g. --results {p / 'results.json'}")
    if p.exists() and not force:
        raise InputError(f"{p} already exists: not overwritten. Pass --force to replace it, or --results OTHER.json")
    if p.parent and not p.parent.exists():
        raise InputError(f"--results {p}: folder {p.parent} does not exist")
    p.write_text(json.dumps(report_json, indent=2) + "\n")
    return p


def failed_report(impl: str, message: str, steps=None) -> dict:
    """A results.json for a grader that could not run at all: every check failed with ``message``."""
    names = select_steps(steps) if isinstance(steps, (str, type(None))) else list(steps)
    rep = Report(impl=impl, results=[Result(c, 0, message, 0.0) for c in all_checks() if c.step in names])
    d = rep.to_gradescope()
    d["output"] = f"labkit grade could not run: {message}"
    return d
