"""The grade at a glance: a line a step (its points, checks passed, first failure) and what to
do next, printed by ``labkit grade`` and in results.json's top-level output (for the checks
shown now).

Example:
    >>> from labkit.grading import Result, all_checks
    >>> c11, c12 = [c for c in all_checks() if c.number in ("1.1", "1.2")]
    >>> rs = [Result(c11, 0, "ex01_pinv.weighted_pinv: not implemented yet (ex01: implement it)", 0.0, todo=True),
    ...       Result(c12, 1, "passed", 0.0, passed=True)]
    >>> print("\\n".join(lines(rs)))
    ex01_pinv   1/3     1/2  checks  1.1 weighted_pinv: not implemented yet (ex01: implement it)
    >>> print(next_step(rs))
    Next: ex01_pinv.py passes 1 of its 2 checks; labkit grade --step ex01 shows each check and what it expects.
    >>> print(next_step([Result(c11, 0, "ex01_pinv.py could not be loaded: it does not compile", 0.0)]))
    Next: fix ex01_pinv.py, which could not be loaded (it does not compile).
"""
from __future__ import annotations

from labkit.grading.submission import missing
from labkit.impl import STEPS


def rows(results) -> list:
    """(step, points, max, checks passed, checks, first failed Result or None) a step, in course order."""
    by: dict = {}
    for r in results:
        by.setdefault(r.check.step, []).append(r)
    out = []
    for step in sorted(by, key=lambda s: STEPS.index(s) if s in STEPS else len(STEPS)):  # the challenge last
        rs = by[step]
        failed = [r for r in rs if not r.passed]
        out.append((step, sum(r.score for r in rs), sum(r.max for r in rs), len(rs) - len(failed), len(rs),
                    failed[0] if failed else None))
    return out


def in_words(r) -> str:
    """What a failed check says, after its number and without the step's name it repeats."""
    text = r.output
    if text.startswith(r.check.step + ".") and not text.startswith(r.check.step + ".py "):  # a function's name
        text = text[len(r.check.step) + 1:]
    return f"{r.check.number} {text}"


def lines(results, points: bool = True) -> list[str]:
    """One line a step; ``points``: with its points (not for checks worth none, as practice feedback)."""
    out, table = [], rows(results)
    w = max([9] + [len(r[0]) for r in table])  # the step names in one column
    for step, score, top, ok, n, first in table:
        pts = f"{score:>2}/{top:<3}  " if points else ""
        out.append(f"{step:<{w}}  {pts}{ok:>2}/{n:<2} checks  {'all passed' if first is None else in_words(first)}")
    return out


def next_step(results) -> str | None:
    """What to do next about the first step with a failed check (None: every check passed)."""
    for step, _, _, ok, n, first in rows(results):
        if first is None:
            continue
        short = step.split("_")[0]
        if step not in STEPS:  # the class challenge: its paths, not checks of a step
            return (f"Next: challenge.py runs {ok} of its {n} paths feasibly; labkit grade --challenge says why each "
                    f"other one is not (on the practice paths).")
        unloaded = f"{step}.py could not be loaded: "
        if first.output.startswith(unloaded):  # no check of the step can run: the load error is what to fix
            why = first.output[len(unloaded):]
            if why == missing(step):
                return f"Next: add {step}.py to the submission, beside the other step files."
            return f"Next: fix {step}.py, which could not be loaded ({why})."
        if ok == 0 and first.todo:
            return (f"Next: implement {step}.py (exercises/README.md gives the order and the hints); "
                    f"labkit grade --step {short} then shows its checks one by one.")
        return (f"Next: {step}.py passes {ok} of its {n} checks; labkit grade --step {short} shows each check and "
                f"what it expects.")
    return None


def for_student(results) -> list[str]:
    """results.json's top-level lines after its summary, of the checks shown now only."""
    shown = [r for r in results if r.visibility == "visible"]
    if not shown:
        return []
    out = lines(shown, points=any(r.max for r in shown))
    nxt = next_step(shown)
    return out + [nxt or "Every check shown here passed."]
