"""The grader behind ``labkit grade``: checks of every contract function, run on a submission in
a sandboxed child (:mod:`labkit.sandbox`) and judged here. :func:`grade` returns a :class:`Report`
and never raises for student errors; inputs are hidden where the reference is installed, else
practice (:mod:`labkit.grading.core`).

Example:
    >>> from labkit.grading import all_checks
    >>> c = [c for c in all_checks() if c.number == "5.2"][0]
    >>> c.step, c.functions, c.kind
    ('ex05_lq', ('ex05_lq.lq_solve',), 'property')
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import secrets
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from labkit import __version__
from labkit.errors import InputError, UnknownNameError
from labkit.impl import PACKAGES, STEPS, available, check_folder, folder_of
from labkit.grading import checks_ch2  # noqa: F401  — registers the checks
from labkit.grading import checks_ch3  # noqa: F401
from labkit.grading import checks_ex10  # noqa: F401  — beyond the thesis (issue 23)
from labkit.grading import practice as practice_data
from labkit.grading import summary
from labkit.grading.core import CHECKS, INPUT_SETS, Check, Context, Fail, PracticeDataError
from labkit.grading.runner import BatchFailure, Worker
from labkit.grading.submission import NoSubmission, Submission, missing, read as read_submission
from labkit.sandbox import launch
from labkit.sandbox.child import WARM

#: Gradescope's visibility values
VISIBILITY = ("visible", "hidden", "after_due_date", "after_published")
#: seconds the whole grading of one submission may take, by default
DEADLINE = 300.0
#: seconds importing one step file may take
IMPORT_TIMEOUT = 10.0


#: when a check of each visibility is shown to the student
_WHEN = {"after_due_date": "after the due date", "after_published": "once the grades are published",
         "hidden": "to the course staff only"}


@dataclass
class Result:
    check: Check
    score: int
    output: str
    seconds: float
    max_score: Optional[int] = None  # None: the check's weight (0 for feedback-only practice checks)
    visibility: str = "visible"
    inputs: str = "practice"
    passed: bool = False  # also for a feedback-only check worth 0 points
    todo: bool = False  # failed because a function it calls is still the stub
    problem: str = ""  # "killed" (at its time limit) or "crashed" (the process): the grader's own word

    @property
    def max(self) -> int:
        return self.check.weight if self.max_score is None else self.max_score


@dataclass
class Report:
    impl: str
    results: list = field(default_factory=list)
    execution_time: float = 0.0
    inputs: str = "practice"
    seed: str = ""
    isolation: str = ""
    notes: list = field(default_factory=list)
    files: dict = field(default_factory=dict)  # the step files graded: name -> sha256, for the staff
    unloaded: dict = field(default_factory=dict)  # step -> why it could not be loaded (its checks all fail)
    #: the class challenge's entry (Gradescope's ``leaderboard``: name, value, order), empty otherwise
    leaderboard: list = field(default_factory=list)
    runs: list = field(default_factory=list)  # the challenge's (case, baseline, run), for its figures
    challenge_config: object = None  # the challenge file graded (labkit.grading.challenge.Config)
    #: graded for Gradescope (a ``visibility`` given, as the autograder does): the summary then counts
    #: only the checks students see now; a local run's (a batch's, labkit grade's) says the score
    gradescope: bool = False

    @property
    def score(self) -> int:
        return sum(r.score for r in self.results)

    @property
    def max_score(self) -> int:
        return sum(r.max for r in self.results)

    def step_scores(self) -> dict:
        """step -> (score, max) of every step graded or carrying points."""
        return {step: (score, top) for step, score, top, *_ in summary.rows(self.results)}

    def inputs_text(self, for_student: bool = False) -> str:
        """Which inputs; for the staff with the hidden seed and the regrade command (only theirs to use)."""
        if self.inputs == "hidden" and for_student:
            return "hidden inputs drawn for this submission"
        if self.inputs == "hidden":
            return f"hidden inputs, seed {self.seed} ({self.regrade_command()} regrades them)"
        return "practice inputs"

    def regrade_command(self, impl: str = "SUBMISSION") -> str:
        challenge = " --challenge" if self.challenge_config is not None else ""
        return f"labkit grade{challenge} --impl {impl} --inputs hidden --seed {self.seed}" if self.inputs == "hidden" else ""

    def visible_summary(self) -> str:
        """The summary as a student may read it now (the seed and regrade command are the staff's, in
        ``extra_data``; the folder graded is the grader's path); the always-visible top-level output must
        not tell how checks shown later went, so it counts those shown now and says when the others are."""
        held = [r for r in self.results if r.visibility != "visible"] if self.gradescope else []
        if not held:
            steps = {r.check.step for r in self.results}
            return (f"labkit grade: {self.score}/{self.max_score} points ({sum(r.passed for r in self.results)}/"
                    f"{len(self.results)} checks passed, {len(steps)} step{'s' if len(steps) != 1 else ''}; "
                    f"{self.inputs_text(for_student=True)})")
        shown = [r for r in self.results if r.visibility == "visible"]
        when = sorted({_WHEN.get(r.visibility, r.visibility) for r in held})
        now = (f"{sum(r.passed for r in shown)}/{len(shown)} of the checks shown now passed"
               + (f" ({sum(r.score for r in shown)}/{sum(r.max for r in shown)} points)" if any(r.max for r in shown)
                  else " (feedback only, 0 points)")) if shown else "no check is shown now"
        return (f"labkit grade: {now}; the {len(held)} graded check{'s' if len(held) != 1 else ''} "
                f"({sum(r.max for r in held)} points, {self.inputs_text(for_student=True)}) {'are' if len(held) != 1 else 'is'} "
                f"shown {' or '.join(when)}")

    def to_gradescope(self) -> dict:
        """Gradescope's results.json (autograder specification: top level + tests[])."""
        from labkit.grading.challenge import NO_TF

        board = {"leaderboard": [{**e, "value": NO_TF if e["value"] is None else e["value"]}
                                 for e in self.leaderboard]} if self.leaderboard else {}
        return {
            **board,
            "score": self.score,
            "max_score": self.max_score,
            "execution_time": round(self.execution_time, 3),
            "output": "\n".join([self.visible_summary()] + summary.for_student(self.results) + self.notes),
            "visibility": "visible",
            "stdout_visibility": "hidden",
            # extra_data and the log (stdout_visibility "hidden") are the course staff's only
            "extra_data": {"labkit": __version__, "inputs": self.inputs, "seed": self.seed,
                           "regrade": self.regrade_command(), "isolation": self.isolation, "files": self.files},
            "tests": [
                {
                    "name": r.check.name + (" (practice inputs, feedback only)" if r.max == 0 and r.check.weight else ""),
                    "number": r.check.number,
                    "score": r.score,
                    "max_score": r.max,
                    "status": "passed" if r.passed else "failed",
                    "output": r.output,
                    "visibility": r.visibility,
                }
                for r in self.results
            ],
        }


def all_checks() -> list[Check]:
    """The registered checks in course order (step, then check number)."""
    return sorted(CHECKS.values(), key=lambda c: tuple(map(int, c.number.split("."))))


def select_steps(text) -> list[str]:
    """``None`` -> every step; otherwise ``ex04_acc`` / ``ex04`` / ``4``, comma-separated (or a list)."""
    if isinstance(text, (list, tuple)):
        text = ",".join(text)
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
    """The folder ``labkit.impl.load(name)`` imports ``name`` from, found without running it: the
    package ``labkit plan --impl NAME`` runs, never a same-named folder in the cwd.

    Example:
        >>> from pathlib import Path
        >>> Path(package_folder("exercises")).name
        'exercises'
    """
    try:
        folder = folder_of(name) if name in PACKAGES else None
    except (ImportError, ValueError):
        folder = None
    if folder is None:
        if name == "solutions":
            from labkit.impl import NoReferenceError

            raise NoReferenceError(advice="grade --impl exercises or your own folder")
        raise InputError(f"--impl {name}: no package {name!r} is importable here; reinstall labkit "
                         f"(pip install -e .) or give the folder holding your step files")
    return str(folder.resolve())


def resolve_impl(impl: str) -> str:
    """``--impl`` checked *without importing it* (student code runs only in the child): the folder
    or zip path of a package name, a folder or a zip (whether it holds step files is for
    :func:`labkit.grading.submission.locate` to say)."""
    from labkit.impl import package_name

    if package_name(impl) is not None:  # 'SOLUTIONS' too, as every name labkit knows
        return package_folder(package_name(impl))
    p = Path(impl).expanduser()
    listed = ", ".join(s + ".py" for s in STEPS)
    if p.is_file() and p.suffix.lower() == ".zip":
        return str(p.resolve())
    if p.is_file():
        raise InputError(f"--impl {impl}: is a file; give the folder that holds the step files ({listed}; e.g. a "
                         f"copy of exercises/), a zip of it, or 'solutions' / 'exercises'")
    if not p.is_dir():
        raise InputError(f"--impl {impl}: no such folder; give 'solutions', 'exercises' or a folder holding {listed}")
    return str(p.resolve())


def default_inputs() -> str:
    return "hidden" if available("solutions") else "practice"


def hidden_paths(extra=()) -> list:
    """What the child must not see: the reference, the grader, the compiled joint path
    (``labkit/ch2/fast`` and labkit.jit's cache hand out the reference's functions), and in a
    checkout the tests and the git history (both hold solution code), plus ``extra``."""
    from labkit.cachedir import cache_root  # labkit.jit's, without importing numba

    # a path that does not exist is left out where the child's root is built (launch.plan)
    out = [os.path.dirname(os.path.abspath(__file__)), str(Path(__file__).resolve().parents[1] / "ch2" / "fast"),
           str(cache_root())]
    if available("solutions"):
        out.append(package_folder("solutions"))
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "labkit").is_dir():
        out += [str(root / name) for name in ("solutions", "tests", ".git")]
        git = root / ".git"
        if git.is_file():  # a worktree: the history lives in the main checkout's .git
            with contextlib.suppress(OSError):
                text = git.read_text().strip()
                if text.startswith("gitdir:"):
                    common = Path(text.split(":", 1)[1].strip()).resolve().parents[1]
                    if common.name == ".git":
                        out.append(str(common))
    out.extend(str(x) for x in extra)
    return out


def _quiet(fn, *args):
    # every problem a numpy warning hints at is reported by the check's own message
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        return fn(*args)


def _oracles():
    """The grader's own math, where installed (a student handout has none)."""
    with contextlib.suppress(ImportError):
        from labkit.grading import oracles
        return oracles
    return None


def make_context(inputs: str, seed: str = "", reference: str = "solutions") -> Context:
    """The context of a grading run: the reference where it is installed, else the practice data."""
    from labkit import impl as impl_mod

    if inputs not in INPUT_SETS:
        raise UnknownNameError("input set", inputs, INPUT_SETS)
    if reference in PACKAGES:
        ref = impl_mod.load(reference) if available(reference) else None
    else:
        ref = impl_mod.load(str(check_folder(reference)))
    if ref is not None:
        for step in STEPS:  # every reference module before the first student call (also those only a judge uses)
            with contextlib.suppress(Exception):  # the builds below report a reference that cannot load
                getattr(ref, step)
    if inputs == "hidden" and ref is None:
        raise InputError("--inputs hidden needs the reference solutions, which a student handout does not have; "
                         "grade on the practice inputs (--inputs practice)")
    return Context(inputs, seed=seed, ref=ref, store=None if ref is not None else practice_data.load(), oracle=_oracles())


def _build(c: Check, ctx: Context):
    """(plan or why it cannot be built, seconds)."""
    t0 = time.monotonic()
    try:
        ctx.begin(c.number)
        plan = _quiet(c.build, ctx)
        if ctx.stored:
            want = ctx.store.fingerprint(c.number)
            got = ctx.fingerprint(plan.calls)
            if want is None or abs(got - want) > 1e-8 * max(1.0, abs(want)):
                raise PracticeDataError(f"the practice inputs of check {c.number} are not those its data were made for")
    except PracticeDataError as e:
        plan = (f"cannot grade this check on the practice inputs: {e}; this handout's practice data do not belong to "
                f"this labkit (rebuild it with labkit release --student)")
    except Exception as e:  # noqa: BLE001
        plan = (f"grader error while computing the reference ({type(e).__name__}: {e}); please report this "
                f"to the course staff")
    return plan, time.monotonic() - t0


def grade(impl: str = "exercises", steps=None, timeout: float = 20.0, inputs: Optional[str] = None,
          seed: Optional[str] = None, deadline: float = DEADLINE, import_timeout: float = IMPORT_TIMEOUT,
          reference: str = "solutions", isolation: Optional[str] = None, hide=(), limits=None,
          progress: Optional[Callable[[Result], None]] = None, kinds=None, log=None,
          visibility: Optional[str] = None, practice_feedback: bool = False, challenge=None,
          keep_runs: bool = False, planned: Optional[dict] = None) -> Report:
    """Grade ``impl`` (``exercises``, ``solutions``, a folder or a zip) on the checks of ``steps``
    (:func:`select_steps`). ``seed``: the hidden inputs' (default fresh); ``isolation``: a mode of
    :mod:`labkit.sandbox.launch` (default the strongest); ``timeout`` per check, ``import_timeout``
    per step file, ``deadline`` for the whole grading. References come from ``reference`` in this
    process before any student call; a failure of student code costs only its check, and the
    report has one result per selected check. ``practice_feedback``: the practice checks too, at 0
    points. ``challenge``: the class challenge instead (True or an instructor's TOML path;
    :mod:`labkit.grading.challenge`); ``keep_runs``: its judged runs in ``Report.runs``;
    ``planned``: its paths and baselines made once for a batch (:func:`challenge.planned_data`).
    """
    if challenge:
        from labkit.grading import challenge as challenge_mod

        return challenge_mod.grade(impl, inputs=inputs, seed=seed, config=None if challenge is True else challenge,
                                   deadline=deadline, isolation=isolation, hide=hide, limits=limits, log=log,
                                   progress=progress, reference=reference, keep_runs=keep_runs,
                                   planned=planned)
    if visibility is not None and visibility not in VISIBILITY:
        raise UnknownNameError("visibility", visibility, VISIBILITY)
    t_start = time.monotonic()
    t_end = t_start + deadline
    step_names = select_steps(steps)
    sub, report = open_report(impl, inputs, seed)
    report.gradescope = visibility is not None
    selected = [c for c in all_checks() if c.step in step_names and (kinds is None or c.kind in kinds)]
    sets = ["practice", "hidden"] if practice_feedback and report.inputs == "hidden" else [report.inputs]
    runs = []
    for kind in sets:
        ctx = make_context(kind, seed=report.seed, reference=reference)
        runs += [(c, ctx) for c in selected]
    # every reference value is computed before the first student call
    plans = [_build(c, cx) for c, cx in runs]

    def results(w):
        broken: dict = {}
        for s in [s for s in STEPS if any(s in c.steps for c, _ in runs)]:
            if s not in sub.steps or t_end > time.monotonic():  # out of time: the checks say so
                why = load_step(w, sub, s, t_end, import_timeout)
                if why:
                    broken[s] = report.unloaded[s] = why
        for (c, cx), (plan, build_s) in zip(runs, plans):
            r = _run_check(c, cx, plan, build_s, w, timeout, t_end, broken, deadline)
            r.inputs = cx.inputs
            r.visibility = visibility or ("after_due_date" if cx.hidden else "visible")
            if practice_feedback and not cx.hidden:
                r.max_score, r.score = 0, 0
                r.visibility = "visible"
            yield r

    hide = list(hide) + ([] if reference in PACKAGES else [reference])
    return sandboxed(sub, report, hide, isolation, limits, log, t_start, progress, results)


def open_report(impl: str, inputs: Optional[str], seed: Optional[str]):
    """(submission read in the parent, never imported; empty Report), a fresh seed for hidden inputs."""
    inputs = inputs or default_inputs()
    seed = seed or (secrets.token_hex(8) if inputs == "hidden" else "")
    sub = read_submission(resolve_impl(impl))
    return sub, Report(impl=impl, inputs=inputs, seed=seed, notes=list(sub.notes),
                       files={n: hashlib.sha256(d).hexdigest() for n, d in sub.files.items()})


def sandboxed(sub: Submission, report: Report, hide, isolation, limits, log, t_start: float, progress, results,
              warm=WARM):
    """``report`` with every Result of ``results(worker)`` (each passed to ``progress``), run with
    the sandboxed child of a grading (started at its first request, stopped at the end). This
    process holds the references: PR_SET_DUMPABLE = 0 keeps a process of the same user out of its
    memory (ptrace). ``warm``: the modules the child imports before its first call."""
    launch.prctl(launch.PR_SET_DUMPABLE, 0)
    w = Worker(sub.files, mode=isolation, hide=hidden_paths(hide), limits=limits, log=log, warm=warm)
    report.isolation = w.description()
    try:
        for r in results(w):
            report.results.append(r)
            if progress is not None:
                progress(r)
    finally:
        w.stop()
        report.execution_time = time.monotonic() - t_start
    return report


def load_step(w: Worker, sub: Submission, step: str, t_end: float, timeout: float = IMPORT_TIMEOUT) -> str:
    """Import ``step`` in the child: '' when it loaded, else why not (not in the submission too)."""
    if step not in sub.steps:
        return sub.refused.get(step, missing(step))
    try:
        ok, why = w.load(step, timeout, t_end=t_end)
    except BatchFailure as e:
        return str(e)
    return "" if ok else why


def _run_check(c: Check, ctx: Context, plan, build_s: float, w: Worker, timeout: float, t_end: float,
               broken: dict, deadline: float) -> Result:
    t0 = time.monotonic() - build_s

    def failed(message: str, todo: bool = False, problem: str = "") -> Result:
        return Result(c, 0, message, time.monotonic() - t0, todo=todo, problem=problem)

    if isinstance(plan, str):
        return failed(plan)
    s = next((s for s in c.steps if s in broken), None)
    if s:
        return failed((f"{s}.py could not be loaded" if s == c.step else f"needs {s}.py, which could not be loaded")
                      + f": {broken[s]}")
    if t_end <= time.monotonic():
        return failed(f"not run: the grading of a whole submission may take {deadline:g} s and that time was used up "
                      f"(endless loops, or code that waits?)")
    fn = ", ".join(sorted({k.path for k in plan.calls}))
    try:
        outs = w.run([(k.path, k.args, k.kwargs) for k in plan.calls], timeout, t_end=t_end)
    except BatchFailure as e:
        return failed(f"{fn}: {e}", problem=e.kind if e.kind in ("killed", "crashed") else "")
    try:
        note = _quiet(plan.judge, outs)
        return Result(c, c.weight, f"passed ({note})" if note else "passed", time.monotonic() - t0, passed=True)
    except Fail as f:
        return failed(f.hidden if ctx.hidden else str(f), todo=f.todo)
    except Exception as e:  # noqa: BLE001 — odd student output the helpers did not foresee
        return failed(f"{fn}: returned something the check cannot use ({type(e).__name__}: {e})")


def failed_report(impl: str, message: str, steps=None, challenge=None) -> dict:
    """results.json of a submission that could not be graded: every check (or challenge path,
    leaderboard 0) failed with ``message``."""
    if challenge:
        from labkit.grading import challenge as challenge_mod

        rep = challenge_mod.failed(impl, message, None if challenge is True else challenge)
    else:
        names = select_steps(steps)
        rep = Report(impl=impl, results=[Result(c, 0, message, 0.0) for c in all_checks() if c.step in names])
    d = rep.to_gradescope()
    d["output"] = f"labkit grade could not grade this submission: {message}"
    return d


__all__ = ["grade", "all_checks", "select_steps", "Report", "Result", "failed_report",
           "NoSubmission", "Submission", "BatchFailure", "InputError", "UnknownNameError", "launch"]
