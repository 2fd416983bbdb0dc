"""What a graded check is, the context it is built in, and the helpers that judge what student
code returned.

A :class:`Check` builds a :class:`Plan` in the parent from a :class:`Context`: the calls to make
in the child and a ``judge`` of their outcomes that returns a pass note or raises :class:`Fail`
saying what was expected (reference values live only in its closure). **Practice** inputs (a
fixed seed) are judged against the reference or, in a handout, its practice data
(:mod:`labkit.grading.practice`); **hidden** ones (the run's seed) against the reference, with
messages that say what differs, never by how much.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from labkit.grading.inputs import seeded
from labkit.grading.runner import Outcome
from labkit.registry import Registry
from labkit.sandbox.child import NO_INPUT, Use  # noqa: F401  (Use: checks feed one answer to another call)
from labkit.sandbox.wire import UNSUPPORTED

INPUT_SETS = ("practice", "hidden")
#: the labkit errors a check may expect; an exception must be one of them and none of the others
ERROR_CLASSES = ("InputError", "SingularityError", "InfeasibleError", "DivergenceError", "WorkspaceError")


class Fail(Exception):
    """A check failed; ``str(f)`` says what was expected (never a reference value), ``hidden`` the
    same without a measured size."""

    def __init__(self, message: str, hidden: Optional[str] = None, todo: bool = False):
        super().__init__(message)
        self.hidden = hidden if hidden is not None else message
        self.todo = todo  # a function the check calls is still the stub (NotImplementedError)


class PracticeDataError(Exception):
    """The stored practice data do not match this check's inputs (a handout built from other code)."""


@dataclass
class Call:
    path: str  # "ex04_acc.acc_qpp"
    args: tuple = ()
    kwargs: dict = field(default_factory=dict)
    label: str = ""  # which input: "ur10, input 2"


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
    kind: str  # "numeric" (against the reference), "property" (an identity) or "error" (must raise)
    build: Callable  # build(ctx) -> Plan

    @property
    def name(self) -> str:
        return f"{self.number} {self.step}: {self.title}"

    @property
    def steps(self) -> tuple:
        """Every step file the check needs."""
        return tuple(dict.fromkeys([self.step] + [f.split(".")[0] for f in self.functions]))


#: every graded check, by its number ("5.2")
CHECKS: Registry[Check] = Registry("check")


def check(number: str, step: str, title: str, functions, weight: int = 1, kind: str = "numeric"):
    """Register ``build(ctx) -> Plan`` as a graded check."""
    if isinstance(functions, str):
        functions = (functions,)
    functions = tuple(f if "." in f else f"{step}.{f}" for f in functions)

    def deco(build):
        CHECKS.add(number, Check(number, step, title, int(weight), functions, kind, build))
        return build

    return deco


# -- the context a check is built in ------------------------------------------------------------------
class Context:
    """Inputs and references for one grading run: ``ref`` the reference (:func:`labkit.impl.load`)
    or None, then ``store`` (:class:`labkit.grading.practice.Store`); ``oracle``
    (:mod:`labkit.grading.oracles`) or None; ``refs``: the current check's references so far, in
    the order it asked (what the practice data store)."""

    def __init__(self, inputs: str = "practice", seed: str = "", ref=None, store=None, oracle=None):
        self.inputs, self.seed, self.ref, self.store, self.oracle = inputs, seed, ref, store, oracle
        self.number = ""
        self.refs: list = []
        self._stored = None

    @property
    def hidden(self) -> bool:
        return self.inputs == "hidden"

    @property
    def stored(self) -> bool:
        return self.ref is None

    def begin(self, number: str) -> None:
        self.number = number
        self.refs = []
        if self.stored:
            if self.store is None:
                raise PracticeDataError("no reference solutions and no practice data are installed")
            self._stored = self.store.entries(number)

    def rng(self, key: str = "") -> np.random.Generator:
        """The generator of the current check (and ``key``): practice inputs are the same everywhere."""
        base = "practice" if self.inputs == "practice" else f"hidden:{self.seed}"
        return seeded("labkit-grade", base, self.number, key)

    def compute(self, fn: Callable, refuse_ok: bool = False):
        """``fn(ref)``, or its stored practice sketch; ``refuse_ok``: None where the reference refuses."""
        i = len(self.refs)
        if not self.stored:
            from labkit.errors import LabkitError

            try:
                v = fn(self.ref)
                v = tuple(np.asarray(x, float) for x in v) if isinstance(v, tuple) else np.asarray(v, float)
                if not all(np.all(np.isfinite(x)) for x in (v if isinstance(v, tuple) else (v,))):
                    raise LabkitError("not finite")
            except LabkitError:
                if not refuse_ok:
                    raise
                v = None
            self.refs.append(v)
            return v
        if self._stored is None or i >= len(self._stored):
            raise PracticeDataError(f"the practice data of check {self.number} hold fewer values than it needs")
        self.refs.append(self._stored[i])
        return self._stored[i]

    def reference(self, path: str, *args, refuse_ok: bool = False, **kwargs):
        """The reference's ``path`` ("ex02_pgv.k_dyn") on these arguments (:meth:`compute`)."""
        return self.compute(lambda ref: _function(ref, path)(*args, **kwargs), refuse_ok=refuse_ok)

    def expect_raises(self, path: str, args, kwargs, error: str, label: str) -> None:
        """The reference must raise ``labkit.errors.<error>`` here (practice data were checked when built)."""
        if self.stored:
            return
        from labkit import errors

        try:
            _function(self.ref, path)(*args, **kwargs)
        except getattr(errors, error):
            return
        except Exception as e:  # noqa: BLE001
            raise RuntimeError(f"the reference raised {type(e).__name__}, not {error}, on {label!r}") from None
        raise RuntimeError(f"the reference did not raise {error} on {label!r}")

    def fingerprint(self, calls) -> float:
        """This check's inputs summed with fixed random weights: practice data can tell other inputs."""
        vals = []

        def walk(v):
            if isinstance(v, (Use, str)) or v is None:
                return
            if isinstance(v, (list, tuple)):
                for x in v:
                    walk(x)
            elif isinstance(v, dict):
                walk([v[k] for k in sorted(v)])
            elif isinstance(v, (int, float, np.ndarray, np.generic)) and not isinstance(v, bool):
                vals.extend(np.asarray(v, float).ravel().tolist())
            elif hasattr(v, "qd") and hasattr(v, "M"):  # a Dynamics record: its state
                walk((v.q, v.qd))
            elif hasattr(v, "dof") and hasattr(v, "name"):  # a Robot: by its number of joints
                vals.append(float(v.dof))

        walk([(c.args, c.kwargs) for c in calls])
        a = np.asarray(vals, float)
        a = a[np.isfinite(a)]  # ±inf: a joint without a range (1.6, 1.7), which would make the sum inf or NaN
        w = np.random.default_rng(7).uniform(0.5, 1.5, a.size)
        return float(a @ w) if a.size else 0.0


def _function(impl, path: str):
    step, _, fn = path.partition(".")
    return getattr(getattr(impl, step), fn)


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


def _raised(call: Call, out: Outcome, expected: str) -> Fail:
    if out.error == UNSUPPORTED:  # the value could not be sent as plain data: the child's message names its type
        return Fail(f"{call.path}: {out.message}{_where(call)}")
    if out.error == NO_INPUT:
        return Fail(f"{call.path}: not run, it needs the answer of another of your functions and that failed "
                    f"({out.message}){_where(call)}")
    if out.error == "NotImplementedError":
        return Fail(f"{call.path}: not implemented yet ({out.message or 'NotImplementedError'})", todo=True)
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
    return tuple(to_array(Call(f"{call.path} -> {name}", label=call.label), Outcome(True, item), shape)
                 for item, shape, name in zip(v, shapes, names))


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
    """Pass when the student's function itself raised ``labkit.errors.<error>`` (or a subclass)
    that is no other labkit error; else Fail saying what happened instead.

    Example:
        >>> c = Call("ex01_pinv.weighted_pinv")
        >>> expect_error(c, Outcome(False, error="SingularityError", own=True,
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
    if out.error in (UNSUPPORTED, NO_INPUT, "NotImplementedError"):
        raise _raised(call, out, f"{want}")
    at = f" at {out.where}" if out.where else ""
    if want in out.types:
        others = [e for e in ERROR_CLASSES if e != error and f"labkit.errors.{e}" in out.types
                  and not _related(e, error)]
        if others:
            raise Fail(f"{call.path}: raised an exception that is both {error} and {others[0]}{at}{_where(call)}; "
                       f"raise the one error that says what is wrong")
        if not out.own:
            raise Fail(f"{call.path}: a {error} was raised{at}, but not by a run of your {call.path.split('.')[1]} "
                       f"(the file does not load, the function takes other arguments, or it is not a function of "
                       f"your file){_where(call)}")
        return
    if out.error == error:
        raise Fail(f"{call.path}: raised a {error} that is not {want} (a class of your own?){at}{_where(call)}; "
                   f"use `from labkit.errors import {error}`")
    raise Fail(f"{call.path}: expected {want} ({why}), but it raised {out.error}: {out.message}{at}{_where(call)}; "
               f"catch this case yourself and raise {error} with a message that says what is wrong and what to do")


def _related(a: str, b: str) -> bool:
    from labkit import errors

    ca, cb = getattr(errors, a), getattr(errors, b)
    return issubclass(ca, cb) or issubclass(cb, ca)


def error_plan(ctx: Context, path: str, cases, error: str, controls=(), tol: float = 1e-6) -> Plan:
    """Plan: each case ``(label, args, kwargs, why)`` must raise ``labkit.errors.<error>`` from the
    student's own function (the reference's too, or the promise is nobody's), and each control
    ``(label, args, kwargs)`` be answered as the reference does (a function that always raises fails).
    """
    for label, args, kwargs, _ in cases:
        ctx.expect_raises(path, args, kwargs, error, label)
    answered = reference_check(ctx, path, [(label + " (a regular input: must not raise)", args, kwargs)
                                           for label, args, kwargs in controls], tol)
    calls = [Call(path, args, kwargs, label) for label, args, kwargs, _ in cases]

    def judge(outs):
        for c, o, (_, _, _, why) in zip(calls, outs, cases):
            expect_error(c, o, error, why)
        answered.judge(outs[len(calls):])
        return f"raised {error} on all {len(calls)} inputs"

    return Plan(calls + answered.calls, judge)


def _parts(ref):
    from labkit.grading.practice import Sketched

    return ref.parts() if isinstance(ref, Sketched) else ref if isinstance(ref, tuple) else None


def _as(call: Call, out: Outcome, ref, names=None):
    """The outcome read as ``ref`` (array, tuple or stored sketch) is shaped."""
    def shape(x):
        return x.shape if hasattr(x, "shape") else np.shape(x)

    parts = _parts(ref)
    if parts is not None:
        return to_tuple(call, out, [shape(p) for p in parts], names or [f"item {i + 1}" for i in range(len(parts))])
    return to_float(call, out) if shape(ref) == () else to_array(call, out, shape(ref))


def rel_err(got, ref) -> float:
    """max |got - ref| relative to the largest entry of ref (absolute when ref is ~0).

    Example:
        >>> round(rel_err([1.0, 2.002], [1.0, 2.0]), 12)
        0.001
    """
    got, ref = np.asarray(got, float), np.asarray(ref, float)
    scale = max(float(np.max(np.abs(ref))) if ref.size else 0.0, 1e-12)
    return float(np.max(np.abs(got - ref))) / scale if ref.size else 0.0


def null_projector(J) -> np.ndarray:
    """I − J⁺J, numpy's SVD pseudoinverse."""
    J = np.asarray(J, float)
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


def ortho(J, w) -> float:
    """‖(I − J⁺J) w‖ relative to ‖w‖: zero when w lies in range(Jᵀ)."""
    return float(np.linalg.norm(null_projector(J) @ w)) / max(1e-300, float(np.linalg.norm(w)))


class Tally:
    """The worst error of a check, for its pass note."""

    def __init__(self):
        self.worst = 0.0
        self.measured = False  # an error or residual was computed (a stored sketch only bounds one)
        self.sketched = False  # an answer matched a stored practice reference
        self.pending: list = []  # stored scalar references: judged together in finish()

    def close(self, call: Call, got, ref, tol: float, what: str = "", hint: str = "", names=None) -> float:
        """Fail unless ``got`` equals ``ref`` (a stored sketch, or a tuple judged item by item) to ``tol``."""
        from labkit.grading.practice import Sketched

        parts = _parts(ref)
        if parts is not None and isinstance(got, tuple):
            for name, g, part in zip(names or [f"item {i + 1}" for i in range(len(parts))], got, parts):
                self.close(call, g, part, tol, what=f"-> {name}", hint=hint)
            return self.worst
        what_s = f" {what}" if what else ""
        hint_s = f"; {hint}" if hint else ""
        if isinstance(ref, Sketched):
            e = ref.error(np.asarray(got, float), pending=self.pending, call=call, what=what_s, hint=hint_s, tol=tol)
            if e is None:
                return self.worst
            if not e <= tol:
                raise Fail(f"{call.path}{what_s}: differs from the practice reference by more than the tolerance "
                           f"{tol:.0e}{_where(call)}{hint_s}")
            self.sketched = True
            return e
        e = rel_err(got, ref)
        self.worst, self.measured = max(self.worst, e), True
        if not e <= tol:
            full = (f"{call.path}{what_s}: differs from the reference by {e:.2e} (relative to its largest entry; "
                    f"tolerance {tol:.0e}){_where(call)}{hint_s}")
            short = f"{call.path}{what_s}: differs from the reference (tolerance {tol:.0e}){_where(call)}{hint_s}"
            raise Fail(full, short)
        return e

    def holds(self, call: Call, residual: float, tol: float, identity: str, hint: str = "") -> float:
        """Fail unless an identity holds: the relative ``residual`` <= tol."""
        self.worst, self.measured = max(self.worst, residual), True
        if not residual <= tol:
            hint = f"; {hint}" if hint else ""
            raise Fail(f"{call.path}: expected {identity}, off by {residual:.2e} (tolerance {tol:.0e})"
                       f"{_where(call)}{hint}",
                       f"{call.path}: expected {identity} (tolerance {tol:.0e}){_where(call)}{hint}")
        return residual

    def note(self) -> str:
        from labkit.grading.practice import judge_pending

        if judge_pending(self.pending) is not None:  # the stored scalars, sketched together
            self.sketched = True
        if not self.sketched:
            return f"max relative error {self.worst:.1e}"
        # the hashes tell within the tolerance, not by how much: no number for them
        return "matches the practice reference within the tolerance" + (
            f"; identities hold to {self.worst:.1e}" if self.measured else "")


def judged(ctx: Context, calls, each) -> Plan:
    """Plan: ``each(tally, outs)`` judges the outcomes of ``calls``; the note is the worst error."""
    def judge(outs):
        tl = Tally()
        each(tl, outs)
        return tl.note()

    return Plan(list(calls), judge)


def per_case(ctx: Context, cases, calls_of, judge_case) -> Plan:
    """Plan: the calls ``calls_of(*case)`` of each case (a :class:`Use` counts from the case's
    first), judged with ``judge_case(tally, calls, outs, *case)`` (one Call: ``call, out``)."""
    cases, flat, groups = list(cases), [], []
    for case in cases:
        g = calls_of(*case)
        one = isinstance(g, Call)
        g = [g] if one else list(g)
        groups.append((len(flat), len(g), one))
        flat += [_rebased(c, len(flat)) for c in g]

    def each(tl, outs):
        for case, (k, n, one) in zip(cases, groups):
            cs, os_ = flat[k:k + n], outs[k:k + n]
            judge_case(tl, *((cs[0], os_[0]) if one else (cs, os_)), *case)

    return judged(ctx, flat, each)


def _rebased(call: Call, k: int) -> Call:
    def fix(a):
        return Use(a.index + k, a.item, a.star) if isinstance(a, Use) else a

    return Call(call.path, tuple(map(fix, call.args)), {n: fix(v) for n, v in call.kwargs.items()}, call.label)


def arrays(calls, outs, shape) -> list:
    return [to_array(c, o, shape) for c, o in zip(calls, outs)]


def resid(x, scale, floor: float = 1.0) -> float:
    """max |x| relative to the largest entry of ``scale`` (at least ``floor``)."""
    return float(np.max(np.abs(x))) / max(floor, float(np.max(np.abs(scale))))


def reference_plan(ctx: Context, calls, refs, tol: float, hint: str = "", names=None) -> Plan:
    """Plan: each call's output equals ``refs[i]`` to ``tol`` (:meth:`Tally.close`; ``names``: a tuple's items).

    Example:
        >>> ctx = Context("practice", ref=object())
        >>> c = Call("ex06_mtn.task_accel", label="m = 2")
        >>> reference_plan(ctx, [c], [np.array([1.0, 2.0])], 1e-6).judge([Outcome(True, [1.0, 2.0])])
        'max relative error 0.0e+00'
        >>> try:
        ...     reference_plan(ctx, [c], [np.array([1.0, 2.0])], 1e-6).judge([Outcome(True, [1.0, 2.1])])
        ... except Fail as f:
        ...     print(f)  # doctest: +ELLIPSIS
        ex06_mtn.task_accel: differs from the reference by 5.00e-02 (...tolerance 1e-06) (input: m = 2)
    """
    def each(tl, outs):
        for c, o, r in zip(calls, outs, refs):
            tl.close(c, _as(c, o, r, names), r, tol, hint=hint, names=names)

    return judged(ctx, calls, each)


def reference_check(ctx: Context, path: str, cases, tol: float, names=None, hint: str = "",
                    refuse_ok=False) -> Plan:
    """Plan: ``path`` on each case ``(label, args[, kwargs])`` equals the reference's (``refuse_ok``, True
    or a test of a case's kwargs: but for those cases the reference refuses; another refusal is a grader bug)."""
    cases = [(c[0], tuple(c[1]), c[2] if len(c) > 2 else {}) for c in cases]
    refs = [ctx.reference(path, *args, refuse_ok=refuse_ok(kwargs) if callable(refuse_ok) else refuse_ok, **kwargs)
            for _, args, kwargs in cases]
    kept = [(Call(path, args, kwargs, label), r) for (label, args, kwargs), r in zip(cases, refs) if r is not None]
    return reference_plan(ctx, [c for c, _ in kept], [r for _, r in kept], tol, hint=hint, names=names)


def numeric(number: str, step: str, title: str, functions, cases, tol: float, weight: int = 1, names=None,
            hint: str = "", path: str = "") -> None:
    """Register a check: ``path`` (default the first of ``functions``) on ``cases(ctx)`` equals the reference."""
    first = functions if isinstance(functions, str) else functions[0]
    target = path or (first if "." in first else f"{step}.{first}")
    check(number, step, title, functions, weight)(
        lambda ctx: reference_check(ctx, target, cases(ctx), tol, names=names, hint=hint))
