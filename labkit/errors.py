"""Errors labkit raises on bad input or on a problem it cannot solve: each carries its context as
fields, the message is built from them when none is given, and callers read the fields, never the
text. Core code names parameters by their Python names; only :mod:`labkit.cli` says ``--option``.

Example:
    >>> e = InputError(name="ds", value=-1.0, expected="a number in (0, 0.1]")
    >>> str(e), e.name, e.value
    ('ds = -1: expected a number in (0, 0.1]', 'ds', -1.0)
    >>> e = SingularityError(s=0.25, q=[1.0, 0.0], sigma_min=0.0, what="J")
    >>> str(e)
    'J lost row rank at s = 0.25, q = [1, 0] (smallest singular value 0)'
    >>> e.s, e.sigma_min
    (0.25, 0.0)

A message names a parameter with :class:`Param`, not in its text (Python reads ``ds=0.005``, the
command line ``--ds 0.005``; :meth:`LabkitError.rename`), so rewording can never break the advice:

    >>> e = InputError((Param("mode", "elementwise"), " with ", Param("gamma", 0.0), " is singular"),
    ...                hint=("use ", Param("mode", "matrix")), name="gamma", value=0.0)
    >>> str(e)
    "mode='elementwise' with gamma=0 is singular; use mode='matrix'"
    >>> str(e.rename({"mode": "gamma_mode"}))
    "gamma_mode='elementwise' with gamma=0 is singular; use gamma_mode='matrix'"
    >>> e.render(lambda name, *value: "--" + name.replace("_", "-") + "".join(f" {v}" for v in value))
    '--gamma-mode elementwise with --gamma 0.0 is singular; use --gamma-mode matrix'
"""
from __future__ import annotations

import inspect
import math
from typing import Any, ClassVar


def _fmt(v) -> str:
    """A field value in a message: numbers with up to 4 significant digits, vectors as lists."""
    if v is None:
        return "—"
    if isinstance(v, int) and abs(v) < 10 ** 7:
        return str(v)  # a count as written (100000 workers, not 1e+05), True as True
    if isinstance(v, (int, float)) or type(v).__name__.startswith(("float", "int")):
        x = float(v)
        return f"{x:.4g}" if math.isfinite(x) else str(x)
    if hasattr(v, "tolist"):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


#: no value given to :class:`Param`
_UNSET = object()


class Param:
    """A parameter named in a message, ``Param("ds", 0.005)``, rendered by ``namer(name[, value])``."""

    __slots__ = ("name", "value")

    def __init__(self, name: str, value=_UNSET):
        self.name, self.value = str(name), value

    def __reduce__(self):  # without a value across processes too (pickling would copy _UNSET)
        return (Param, (self.name,) if self.value is _UNSET else (self.name, self.value))

    def render(self, namer=None) -> str:
        namer = namer or python_name
        return namer(self.name) if self.value is _UNSET else namer(self.name, self.value)

    def renamed(self, mapping: dict) -> "Param":
        return Param(mapping.get(self.name, self.name), self.value)


def python_name(name: str, *value) -> str:
    """How a Python caller reads a parameter reference: ``ds``, ``ds=0.005``, ``mode='matrix'``."""
    if not value:
        return name
    v = value[0]
    return f"{name}={v!r}" if isinstance(v, str) else f"{name}={_fmt(v)}"


def _parts(msg):
    """A message as a tuple of parts (str, :class:`Param`, nested :class:`LabkitError`), or None."""
    if msg is None:
        return None
    if isinstance(msg, (str, Param, LabkitError)):
        return (msg,)
    return tuple(msg)


class Message(str):
    """Text with :class:`Param` parts: a ``str`` with Python names, ``render(namer)`` with others;
    ``limit`` cuts every rendering.

    Example:
        >>> m = Message(("use ", Param("q0_policy", "shift"), " to start on the path"))
        >>> str(m), m.render(lambda name, *v: "--shift-path")
        ("use q0_policy='shift' to start on the path", 'use --shift-path to start on the path')
    """

    parts: tuple
    limit: int | None

    def __new__(cls, parts, limit=None):
        parts = _parts(parts) or ()
        text = _render(parts, None)
        obj = super().__new__(cls, text if limit is None else text[:limit])
        obj.parts, obj.limit = parts, limit
        return obj

    def render(self, namer=None) -> str:
        text = _render(self.parts, namer)
        return text if self.limit is None else text[:self.limit]


def _render(parts, namer) -> str:
    return "".join(x.render(namer, hint=False) if isinstance(x, LabkitError) else
                   x.render(namer) if isinstance(x, (Param, Message)) else str(x) for x in parts)


def _renamed(parts, mapping):
    """``parts`` with their :class:`Param` references renamed (a quoted error renamed in place)."""
    return None if parts is None else tuple(
        x.renamed(mapping) if isinstance(x, Param) else x.rename(mapping) if isinstance(x, LabkitError) else x
        for x in parts)


class LabkitError(Exception):
    """Every error labkit raises on purpose: a message (text, or parts: strings, :class:`Param`, quoted
    errors) or the subclass's keyword fields it is built from; ``hint`` (same parts) follows after "; "."""

    #: the fields a subclass knows, in message order: the inherited ones, then its own annotations
    FIELDS: tuple[str, ...] = ()

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        own = [k for k in inspect.get_annotations(cls) if k != "FIELDS"]  # the class's own (3.14: lazily made)
        cls.FIELDS = tuple(dict.fromkeys((*cls.FIELDS, *own)))

    def __init__(self, message=None, *, hint=None, **fields):
        self._known(fields)
        for k in self.FIELDS:
            setattr(self, k, fields.get(k))
        self._msg, self._hint = _parts(message), _parts(hint)
        self._where: dict = {}
        self._sync()

    def __reduce__(self):  # fields and parts across processes, not rebuilt from the text
        return (_restored, (type(self), self.args, self.__dict__.copy()))

    def _known(self, names) -> None:
        unknown = set(names) - set(self.FIELDS)
        if unknown:
            raise TypeError(f"{type(self).__name__} has no field(s) {', '.join(sorted(unknown))}")

    @property
    def _replaced(self) -> bool:  # the message was replaced from outside (``e.args = (...)``)
        return bool(self.args) and getattr(self, "_said", None) is not None and self.args[0] != self._said

    def _sync(self) -> None:
        self.hint = _render(self._hint, None) if self._hint else None
        self._said = self.render(None)
        Exception.__init__(self, self._said)

    def _at(self, keys) -> str:
        """'s = 0.25, q = [1, 0]': the fields of ``keys`` that are set."""
        return ", ".join(f"{k} = {_fmt(getattr(self, k))}" for k in keys if getattr(self, k) is not None)

    #: the message built from the fields: ``HEAD``, " at " the fields of ``AT`` that are set, then each
    #: ``TAIL`` part (fields, text) whose fields are all set (as :func:`_fmt` writes them, unset ones empty)
    HEAD: ClassVar[str] = ""
    AT: ClassVar[tuple] = ()
    TAIL: ClassVar[tuple] = ()
    DEFAULT: ClassVar[dict] = {}

    def describe(self, namer=None) -> str:
        """The message built from the fields (without ``HEAD``: 'Name: field = value, ...')."""
        if not self.HEAD:
            parts = self._at(self.FIELDS)
            return type(self).__name__ + (": " + parts if parts else "")
        v = {k: "" if getattr(self, k) is None else _fmt(getattr(self, k)) for k in self.FIELDS}
        v.update({k: d for k, d in self.DEFAULT.items() if not v[k]})
        where = self._at(self.AT)
        return (self.HEAD.format(**v) + (f" at {where}" if where else "")
                + "".join(t.format(**v) for keys, t in self.TAIL if all(getattr(self, k) is not None for k in keys)))

    @property
    def hint_parts(self):  # the hint's parts, for an error that wraps this one
        return self._hint

    @property
    def hand_written(self) -> bool:
        return self._msg is not None

    def render(self, namer=None, hint: bool = True, where: bool = True) -> str:
        """The message, its :class:`Param` parts rendered by ``namer``, with the hint and where :meth:`locate`
        put it; a message replaced from outside (``e.args = (...)``) as it now reads."""
        if self._replaced:
            return str(self.args[0])
        head = self.describe(namer) if self._msg is None else _render(self._msg, namer)
        if self._msg is not None and self._where and where:
            head += " (at " + ", ".join(f"{k} = {_fmt(v)}" for k, v in self._where.items()) + ")"
        if hint and self._hint:
            head += "; " + _render(self._hint, namer)
        return head

    def rename(self, mapping: dict) -> "LabkitError":
        """Parameter references (and ``name``) renamed in place (a step's ``mode`` is ``gamma_mode``); returns self."""
        if not mapping:
            return self
        name = getattr(self, "name", None)
        if "name" in self.FIELDS and isinstance(name, str):
            self.name = mapping.get(name, name)
        self._msg, self._hint = _renamed(self._msg, mapping), _renamed(self._hint, mapping)
        if not self._replaced:
            self._sync()
        return self

    def locate(self, **where) -> "LabkitError":
        """Where it happened (``s``, ``t``, ``q``), said by the caller (the integrator): fields already set
        are kept; a hand-written message gets "(at s = …)". Returns self.

        Example:
            >>> str(SingularityError(what="J", sigma_min=0.0).locate(s=0.5, q=[1.0, 0.0]))
            'J lost row rank at s = 0.5, q = [1, 0] (smallest singular value 0)'
            >>> str(SingularityError("J has lost rank").locate(s=0.5))
            'J has lost rank (at s = 0.5)'
        """
        self._known(where)
        for k, v in where.items():
            if getattr(self, k) is None and v is not None:
                setattr(self, k, v)
                self._where[k] = v
        if not self._replaced:
            self._sync()
        return self

    def as_message(self, prefix: str = "", limit=None) -> "Message":
        """The error's text, hint included, as a :class:`Message` (for a note that quotes it)."""
        if self._replaced:  # plain text
            return Message(prefix + str(self.args[0]), limit=limit)
        return Message((prefix, self, *(("; ", *self._hint) if self._hint else ())), limit=limit)

    def fields(self) -> dict:
        return {k: getattr(self, k) for k in self.FIELDS if getattr(self, k) is not None}

    @property
    def message(self) -> str:
        return str(self)


def _restored(cls, args, state):
    """A LabkitError unpickled as it was (:meth:`LabkitError.__reduce__`)."""
    e = cls.__new__(cls)
    Exception.__init__(e, *args)
    e.__dict__.update(state)
    return e


class InputError(LabkitError, ValueError):
    """A value the user gave is malformed: ``name`` (a parameter or a task file's key), ``value``, ``expected``."""

    name: Any
    value: Any
    expected: Any

    def describe(self, namer=None) -> str:
        name = (namer or python_name)(self.name) if isinstance(self.name, str) else self.name
        head = name if self.value is None else f"{name} = {_fmt(self.value)}"
        return f"{head}: expected {self.expected}" if self.expected else f"{head} is not valid"


class UnknownNameError(InputError):
    """A name (robot, task, method, scenario) is not one labkit knows."""

    def __init__(self, kind: str, name: str, known, plural: str | None = None, said=None, hint=None):
        known = sorted(known)
        self.kind, self.known = kind, known
        plural = plural or kind + "s"
        listed = ", ".join(known) if known else "(none)"
        # ``said``: the whole message where the name is known elsewhere (a task of the other chapter)
        super().__init__(said or f"unknown {kind} {name!r}; known {plural}: {listed}", hint=hint)
        self.name, self.value, self.expected = kind, name, listed

    def rename(self, mapping: dict) -> "UnknownNameError":
        return self  # its name field is the kind of thing, not a parameter


class SingularityError(LabkitError):
    """A Jacobian / task matrix ``what`` ("J", "A") lost full row rank at ``s`` (Ch. 2) or ``t`` (Ch. 3), ``q``."""

    what: Any
    s: Any
    t: Any
    q: Any
    sigma_min: Any
    HEAD, AT, DEFAULT = "{what} lost row rank", ("s", "t", "q"), {"what": "the task matrix"}
    TAIL = ((("sigma_min",), " (smallest singular value {sigma_min})"),)


class InfeasibleError(LabkitError):
    """A path cannot be time-parameterized under the bounds: at ``s``, ``joint`` (1-based), ``bound``
    ("torque" or "velocity"), ``value`` (what the joint would need there), ``limit``."""

    s: Any
    joint: Any
    bound: Any
    value: Any
    limit: Any
    HEAD, AT = "no feasible time parameterization", ("s",)
    TAIL = ((("joint",), ": joint {joint} {bound} bound"), (("value", "limit"), " ({value} needed, {limit} allowed)"))


class DivergenceError(LabkitError):
    """A simulation blew up (velocities far beyond their limits): at ``t`` (or ``s``), ``q``; ``cause``: what grew."""

    t: Any
    s: Any
    q: Any
    cause: Any
    HEAD, AT, TAIL = "the simulation diverged", ("t", "s", "q"), ((("cause",), ": {cause}"),)


class WorkspaceError(LabkitError):
    """A path leaves the reachable workspace: at ``s``, ``q``, path point ``x``, task ``error`` [m];
    ``singular``: True when a singular configuration is the cause rather than drift."""

    s: Any
    q: Any
    x: Any
    error: Any
    singular: Any
    HEAD, AT, TAIL = "the path leaves the workspace", ("s",), ((("x",), " (path point {x} m)"),)


class WeightError(InputError):
    """Q_γ of (2.17) is no weight for (1.3): not positive definite, or numerically singular (too large a γ).
    Raised by the math with a constant message and a positional ``mode``, as compiled code can.

    Example:
        >>> e = WeightError("Q_gamma is numerically singular")
        >>> str(e), e.name
        ('Q_gamma is numerically singular; lower gamma (the thesis uses γ ≤ 1.3)', 'gamma')
        >>> WeightError("Q.^gamma is not positive definite", "elementwise").hint
        "use mode='matrix' or another gamma"
    """

    def __init__(self, message=None, mode="matrix", **fields):
        hint = (("lower ", Param("gamma"), " (the thesis uses γ ≤ 1.3)") if mode == "matrix" else
                ("use ", Param("mode", "matrix"), " or another ", Param("gamma")))
        fields.setdefault("name", "gamma")
        super().__init__(message, hint=fields.pop("hint", hint), **fields)


class StartOffPathError(InputError):
    """f(q0) is far from the path start x(0): ``name`` (what gave q0), ``value`` (q0), ``distance``
    ‖f(q0) − x(0)‖ and its ``limit`` [m], ``x0``, ``fx0``, ``remedies`` ((parameter, what it does) pairs).

    Example:
        >>> e = StartOffPathError(name="q0", value=[0.0], distance=0.2, limit=0.05, x0=[0.0, 1.0],
        ...                       fx0=[0.2, 1.0], remedies=(("shift_path", "translate the path"),))
        >>> str(e).split("; ")[1]
        'use shift_path=True (translate the path), or give a q0 whose f(q0) is on x(0)'
    """

    distance: Any
    limit: Any
    x0: Any
    fx0: Any
    remedies: Any

    def __init__(self, message=None, *, hint=None, **fields):
        fields.setdefault("expected", f"f(q0) within {_fmt(fields.get('limit'))} m of the path start x(0)")
        if hint is None:
            remedies = [x for r, words in fields.get("remedies") or () for x in (Param(r, True), f" ({words}), ")]
            hint = ["use ", *remedies, "or give a q0 whose f(q0) is on x(0)"]
        super().__init__(message, hint=hint, **fields)

    def describe(self, namer=None) -> str:
        name = (namer or python_name)(self.name) if isinstance(self.name, str) else self.name
        return (f"{name}: f(q0) = {_fmt(self.fx0)} m is {self.distance * 100:.1f} cm from the path "
                f"start x(0) = {_fmt(self.x0)} m (more than {self.limit * 100:g} cm): the method would not "
                "follow this path")
