"""What a graded check is, and the helpers checks use to judge what student code returned.

A :class:`Check` builds a :class:`Plan` in the parent process: the calls to make in the child
(function path, arguments, a label saying which input it is) and a ``judge`` that receives the
outcomes and either returns a short pass note or raises :class:`Fail` with a message saying what
was expected. Reference values live only in the judge's closure, in the parent.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from labkit.grading.runner import Outcome
from labkit.grading.wire import UNSUPPORTED


class Fail(Exception):
    """A check failed; the message says what was expected (and never prints a reference value)."""


@dataclass
class Call:
    path: str  # "ex04_acc.acc_qpp"
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    label: str = ""  # which input: "ur10, input 2"

    def wire(self):
        return (self.path, self.args, self.kwargs)


@dataclass
class Plan:
    calls: list
    judge: Callable[[list], Optional[str]]


@dataclass
class Check:
    number: str  # "4.3": step.check
    step: str  # "ex04_acc"
    title: str  # one line: what is checked
    weight: int
    functions: tuple  # every student function the check calls ("ex04_acc.grad_k1", ...)
    kind: str  # "numeric" (against the reference) or "property" (an identity the answer must obey)
    build: Callable  # build(ref) -> Plan; ref is the reference implementation (labkit.impl.Impl)

    @property
    def name(self) -> str:
        return f"{self.number} {self.step}: {self.title}"


CHECKS: list[Check] = []


def check(number: str, step: str, title: str, functions, weight: int = 1, kind: str = "numeric"):
    """Register ``build(ref) -> Plan`` as a graded check."""
    if isinstance(functions, str):
        functions = (functions,)
    functions = tuple(f if "." in f else f"{step}.{f}" for f in functions)

    def deco(build):
        CHECKS.append(Check(number, step, title, int(weight), functions, kind, build))
        return build

    return deco


# -- judging helpers --------------------------------------------------------------------------
def _shape_text(shape) -> str:
    return "(" + ", ".join(str(s) for s in shape) + (",)" if len(shape) == 1 else ")")


def _describe(v) -> str:
    if v is None:
        return "None"
    if isinstance(v, np.ndarray):
        return f"an array of shape {_shape_text(v.shape)} (dtype {v.dtype})"
    if isinstance(v, (tuple, list)):
        return f"a {type(v).__name__} of {len(v)} items"
    if isinstance(v, (float, int, np.floating, np.integer)):
        return f"the number {float(v):.3g}"
    return f"a {type(v).__name__}"


def _where(call: Call) -> str:
    return f" (input: {call.label})" if call.label else ""


def _unsupported(call: Call, out: Outcome) -> Fail:
    """The value could not be sent as plain data: the child's message names its type."""
    return Fail(f"{call.path}: {out.message}{_where(call)}")


def _raised(call: Call, out: Outcome, expected: str) -> Fail:
    if out.error == UNSUPPORTED:
        return _unsupported(call, out)
    if out.error == "NotImplementedError":
        return Fail(f"{call.path}: not implemented yet ({out.message or 'NotImplementedError'})")
    at = f" at {out.where}" if out.where else ""
    return Fail(f"{call.path}: expected {expected}, but it raised {out.error}: {out.message}{at}{_where(call)}")


def to_array(call: Call, out: Outcome, shape) -> np.ndarray:
    """The outcome as a finite float array of exactly ``shape``, or Fail saying what was expected."""
    expected = f"an array of shape {_shape_text(shape)}"
    if not out.ok:
        raise _raised(call, out, expected)
    v = out.value
    if v is None or isinstance(v, (str, bytes, dict)) or np.ndim(v) == 0 and len(shape) > 0:
        raise Fail(f"{call.path}: expected {expected}, got {_describe(v)}{_where(call)}")
    try:
        if np.iscomplexobj(v):
            raise Fail(f"{call.path}: expected real numbers, got complex values{_where(call)}")
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise Fail(f"{call.path}: expected {expected} of real numbers, got {_describe(v)}{_where(call)}") from None
    if a.shape != tuple(shape):
        raise Fail(f"{call.path}: expected {expected}, got an array of shape {_shape_text(a.shape)}{_where(call)}")
    if not np.all(np.isfinite(a)):
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise Fail(f"{call.path}: expected finite numbers of shape {_shape_text(shape)}, got {bad} NaN/inf "
                   f"entries{_where(call)}")
    return a


def to_float(call: Call, out: Outcome) -> float:
    """The outcome as a finite Python float (a 0-d array or numpy scalar is fine)."""
    if not out.ok:
        raise _raised(call, out, "a float")
    v = out.value
    if v is None or isinstance(v, (str, bytes, dict, bool)) or np.ndim(v) != 0:
        raise Fail(f"{call.path}: expected a float, got {_describe(v)}{_where(call)}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise Fail(f"{call.path}: expected a float, got {_describe(v)}{_where(call)}") from None
    if isinstance(v, complex) or np.iscomplexobj(v):
        raise Fail(f"{call.path}: expected a real float, got a complex number{_where(call)}")
    if not math.isfinite(f):
        raise Fail(f"{call.path}: expected a finite float, got {f}{_where(call)}")
    return f


def to_tuple(call: Call, out: Outcome, shapes, names) -> tuple:
    """The outcome as a tuple of arrays with the given shapes (e.g. (Q, r, A, b))."""
    expected = "a tuple (" + ", ".join(f"{n} {_shape_text(s)}" for n, s in zip(names, shapes)) + ")"
    if not out.ok:
        raise _raised(call, out, expected)
    v = out.value
    if not isinstance(v, (tuple, list)) or len(v) != len(shapes):
        raise Fail(f"{call.path}: expected {expected}, got {_describe(v)}{_where(call)}")
    res = []
    for item, shape, name in zip(v, shapes, names):
        sub = Call(f"{call.path} -> {name}", label=call.label)
        res.append(to_array(sub, Outcome(True, item), shape))
    return tuple(res)


def _value_text(v) -> str:
    """What came back instead of an exception, with its size (never a reference value)."""
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        return _describe(v)
    if a.size == 0:
        return _describe(v)
    if not np.all(np.isfinite(a)):
        return f"{_describe(v)} with NaN/inf entries"
    return f"{_describe(v)} with entries up to {float(np.max(np.abs(a))):.1e}"


def expect_error(call: Call, out: Outcome, error: str, why: str) -> None:
    """Pass when the call raised ``labkit.errors.<error>`` (or a subclass); otherwise Fail saying
    what happened instead: a returned value, another exception, or a look-alike class.

    Example:
        >>> c = Call("ex01_pinv.weighted_pinv")
        >>> expect_error(c, Outcome(False, error="SingularityError",
        ...              types=("labkit.errors.SingularityError", "builtins.Exception")), "SingularityError", "")
        >>> try:  # doctest: +ELLIPSIS
        ...     expect_error(c, Outcome(True, np.full((3, 2), 1e16)), "SingularityError", "J lost rank")
        ... except Fail as f:
        ...     print(f)
        ex01_pinv.weighted_pinv: expected it to raise labkit.errors.SingularityError (J lost rank), but it ...up to 1.0e+16
    """
    want = f"labkit.errors.{error}"
    if out.ok:
        raise Fail(f"{call.path}: expected it to raise {want} ({why}), but it returned "
                   f"{_value_text(out.value)}{_where(call)}")
    if out.error == UNSUPPORTED:
        raise _unsupported(call, out)
    if out.error == "NotImplementedError":
        raise Fail(f"{call.path}: not implemented yet ({out.message or 'NotImplementedError'})")
    if want in out.types:
        return
    at = f" at {out.where}" if out.where else ""
    if out.error == error:
        raise Fail(f"{call.path}: raised a {error} that is not {want} (a class of your own?){at}{_where(call)}; "
                   f"use `from labkit.errors import {error}`")
    raise Fail(f"{call.path}: expected {want} ({why}), but it raised {out.error}: {out.message}{at}{_where(call)}; "
               f"catch this case yourself and raise {error} with a message that says what is wrong and what to do")


def error_plan(path: str, cases, error: str, ref_fn) -> Plan:
    """Plan: each case ``(label, args, kwargs, why)`` must raise ``labkit.errors.<error>``.

    The reference ``ref_fn`` must raise it too on every case (checked here, in the parent): an
    input the reference accepts would grade the student against a promise nobody keeps.
    """
    from labkit import errors

    cls = getattr(errors, error)
    for label, args, kwargs, _ in cases:
        try:
            ref_fn(*args, **kwargs)
        except cls:
            continue
        except Exception as e:  # noqa: BLE001
            raise RuntimeError(f"the reference raised {type(e).__name__}, not {error}, on {label!r}") from None
        raise RuntimeError(f"the reference did not raise {error} on {label!r}")
    calls = [Call(path, args, kwargs, label) for label, args, kwargs, _ in cases]

    def judge(outs):
        for c, o, (_, _, _, why) in zip(calls, outs, cases):
            expect_error(c, o, error, why)
        return f"raised {error} on all {len(calls)} inputs"

    return Plan(calls, judge)


def rel_err(got, ref) -> float:
    """max |got - ref| relative to the largest entry of ref (absolute when ref is ~0).

    Example:
        >>> round(rel_err([1.0, 2.002], [1.0, 2.0]), 12)
        0.001
    """
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    scale = max(float(np.max(np.abs(ref))) if ref.size else 0.0, 1e-12)
    return float(np.max(np.abs(got - ref))) / scale if ref.size else 0.0


class Tally:
    """Collects the worst error of a check so the pass note can show it."""

    def __init__(self):
        self.worst = 0.0

    def close(self, call: Call, got, ref, tol: float, what: str = "", hint: str = "") -> float:
        """Fail unless ``got`` equals ``ref`` to ``tol`` (relative to ref's largest entry)."""
        e = rel_err(got, ref)
        self.worst = max(self.worst, e)
        if not e <= tol:
            what = f" {what}" if what else ""
            hint = f"; {hint}" if hint else ""
            raise Fail(f"{call.path}{what}: differs from the reference by {e:.2e} (relative to its largest "
                       f"entry; tolerance {tol:.0e}){_where(call)}{hint}")
        return e

    def holds(self, call: Call, residual: float, tol: float, identity: str, hint: str = "") -> float:
        """Fail unless an identity holds: ``residual`` (already relative) <= tol."""
        self.worst = max(self.worst, residual)
        if not residual <= tol:
            hint = f"; {hint}" if hint else ""
            raise Fail(f"{call.path}: expected {identity}, off by {residual:.2e} (tolerance {tol:.0e})"
                       f"{_where(call)}{hint}")
        return residual

    def note(self) -> str:
        return f"max relative error {self.worst:.1e}"


def reference_plan(calls, refs, tol: float, *, scalar: bool = False, names=None, hint: str = "") -> Plan:
    """Plan: each call's output equals its reference value ``refs[i]`` to ``tol`` (:meth:`Tally.close`).

    The output is read as a float (``scalar``), as a tuple of arrays named ``names`` (each item
    compared on its own, the message saying which) or as an array of the reference's shape.

    Example:
        >>> c = Call("ex06_mtn.task_accel", label="m = 2")
        >>> reference_plan([c], [np.array([1.0, 2.0])], 1e-6).judge([Outcome(True, [1.0, 2.0])])
        'max relative error 0.0e+00'
        >>> try:
        ...     reference_plan([c], [np.array([1.0, 2.0])], 1e-6).judge([Outcome(True, [1.0, 2.1])])
        ... except Fail as f:
        ...     print(f)  # doctest: +ELLIPSIS
        ex06_mtn.task_accel: differs from the reference by 5.00e-02 (...tolerance 1e-06) (input: m = 2)
    """
    if names is not None:
        refs = [tuple(np.asarray(v, float) for v in r) for r in refs]

    def judge(outs):
        tl = Tally()
        for c, o, r in zip(calls, outs, refs):
            if names is not None:
                got = to_tuple(c, o, [v.shape for v in r], names)
                for name, g, rv in zip(names, got, r):
                    tl.close(c, g, rv, tol, what=f"-> {name}", hint=hint)
            elif scalar:
                tl.close(c, to_float(c, o), r, tol, hint=hint)
            else:
                tl.close(c, to_array(c, o, r.shape), r, tol, hint=hint)
        return tl.note()

    return Plan(calls, judge)


def reference_check(path: str, cases, ref_fn, tol: float, **how) -> Plan:
    """Plan: ``path`` called on each case ``(label, args, kwargs)`` equals ``ref_fn(*args, **kwargs)``
    (the reference runs here, in the parent); ``how`` as in :func:`reference_plan`."""
    cases = list(cases)
    calls = [Call(path, tuple(args), kwargs, label) for label, args, kwargs in cases]
    refs = [ref_fn(*args, **kwargs) for _, args, kwargs in cases]
    return reference_plan(calls, refs, tol, **how)
