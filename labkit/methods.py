"""One record per method: name, label, chapter and order, equations and exercise step, parameters (a
dataclass of :func:`param` fields), colour, and ``build``, which reaches the chosen implementation (Ch. 2
``build(impl, robot, path, params)``: the joint-path right-hand side in s; Ch. 3 ``build(impl, robot,
params)``: a control step's LQ problem). Every layer reads :data:`METHODS`; a new method is one record.

Example:
    >>> from dataclasses import dataclass
    >>> @dataclass
    ... class ToyParams:
    ...     gain: float = param(1.0, lo=0.0, help="a non-negative gain", eq="(9.9)")
    >>> toy = Method(name="toy", label="TOY", chapter=2, order=99, title="a toy", equations="(9.9)",
    ...              step="ex02_pgv", functions=("ex02_pgv.pgv_qp",), params=ToyParams,
    ...              colour="#000000", build=lambda *a: None)
    >>> toy.make_params({"gain": 2}).gain, toy.param_names()
    (2.0, ['gain'])
    >>> try:
    ...     toy.make_params({"gain": -1})
    ... except InputError as e:
    ...     print(e.name, e.value, "|", e)
    gain -1.0 | gain = -1: expected a number ≥ 0 (a non-negative gain, (9.9))
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from labkit.errors import InputError
from labkit.registry import Registry
from labkit.schema import Number


def param(default, *, lo: Optional[float] = None, hi: Optional[float] = None, lo_open: bool = False,
          hi_open: bool = False, choices: tuple = (), help: str = "", eq: str = "", unit: str = "",
          sweep: tuple = (), thesis: bool = True, quiet: bool = False):
    """A method parameter: a dataclass field with its default and valid values (a number in [lo, hi], or
    one of ``choices``). ``sweep``: the range a search explores (Fig. 2.11); ``thesis=False``: labkit
    chose the default; ``quiet``: left out of results, titles and file names while at its default."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "choices": tuple(choices),
            "help": help, "eq": eq, "unit": unit, "sweep": tuple(sweep), "thesis": bool(thesis),
            "quiet": bool(quiet)}
    return field(default=default, metadata={"labkit": meta})


#: the metadata of a plain field: no range
_PLAIN = param(None).metadata["labkit"]


def spec_of(f: dataclasses.Field) -> dict:
    """The validity metadata of a parameter field (no range for a plain field)."""
    return f.metadata.get("labkit", _PLAIN)


def check_value(name: str, value, meta: dict):
    """``value`` checked against ``meta`` (:func:`param`): one of its choices, or a number in its range
    (:class:`labkit.schema.Number`); else an InputError with fields name, value, expected."""
    why = ", ".join(x for x in (meta.get("help"), meta.get("eq")) if x)
    if meta["choices"]:
        if not isinstance(value, str) or value.strip().lower() not in meta["choices"]:
            raise InputError(name=name, value=value, expected="one of " + ", ".join(map(str, meta["choices"]))
                             + (f" ({why})" if why else ""))
        return value.strip().lower()
    lo, hi = meta["lo"], meta["hi"]
    return Number(-math.inf if lo is None else lo, math.inf if hi is None else hi, positive=meta["lo_open"],
                  hi_open=meta["hi_open"], why=why).check(value, name)


@dataclass(frozen=True)
class Method:
    """A redundancy-resolution method of the thesis (see the module docstring)."""

    name: str  #: registry name, lower case ("pgv")
    label: str  #: how figures and tables call it ("PGV")
    chapter: int  #: 2 (time-optimal planning) or 3 (torque optimization)
    order: int  #: place in the course and in every listing
    title: str  #: one line: what it is
    equations: str  #: the thesis' equations it implements, e.g. "(2.12)-(2.14)"
    step: str  #: the exercise step holding its functions ("ex02_pgv")
    functions: tuple  #: the impl functions it calls, "step.function"
    params: type  #: dataclass of its parameters (fields made with :func:`param`)
    colour: str  #: one colour per method in every figure
    build: Callable  #: reaches the implementation; signature per chapter (module docstring)
    style: str = "-"  #: line style in figures
    #: chapter-specific facts other layers read (Ch. 2: "scheme" = 1 or 2; Ch. 3: "preview",
    #: "damped"), kept as data so that no layer tests the method's name
    traits: dict = field(default_factory=dict)
    #: the step functions' argument names that differ from the parameter names ({"mode":
    #: "gamma_mode"}): an error a step raises is renamed with it, so it names what the caller set
    arg_names: dict = field(default_factory=dict)

    def param_fields(self) -> list[dataclasses.Field]:
        return list(dataclasses.fields(self.params))

    def param_names(self) -> list[str]:
        return [f.name for f in self.param_fields()]

    def param_spec(self, name: str) -> dict:
        """The metadata of parameter ``name`` (:func:`param`): range, help, equation, sweep."""
        return spec_of({f.name: f for f in self.param_fields()}[name])

    def defaults(self):
        return self.params()

    def make_params(self, given: Optional[dict] = None, base: Optional[dict] = None):
        """The parameters from ``base`` (a task's values) updated by ``given`` (not None), each checked."""
        values: dict[str, Any] = {k: v for src in (base or {}, given or {}) for k, v in src.items() if v is not None}
        known = {f.name: f for f in self.param_fields()}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise InputError(name=unknown[0], value=None,
                             expected=f"a parameter of {self.label}: {', '.join(known) or 'none'}")
        checked = {k: check_value(k, v, spec_of(known[k])) for k, v in values.items()}
        return self.params(**checked)

    def used(self, p) -> dict:
        """The parameter values results report: the params class's ``report()``, else its fields."""
        report = getattr(p, "report", None)
        out = report() if callable(report) else dataclasses.asdict(p)
        for f in self.param_fields():  # a quiet parameter at its default: not said
            if spec_of(f)["quiet"] and getattr(p, f.name) == f.default:
                out.pop(f.name, None)
        return out

    def describe(self, p=None) -> str:
        """'PGV δ = 5': the label with the parameter values, for titles and tables."""
        p = p if p is not None else self.defaults()
        vals = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                         for k, v in self.used(p).items())
        return f"{self.label} {vals}".strip()

    def tag(self, p=None) -> str:
        """A file-name tag: 'pgv_delta5', 'wpv_gamma1.3_gamma_mode-matrix'."""
        p = p if p is not None else self.defaults()
        parts = [f"{k}{v:g}" if isinstance(v, float) else f"{k}-{v}" for k, v in self.used(p).items()]
        return "_".join([self.name, *parts]).replace("/", "-")


#: every method labkit knows, filled by the chapters' method modules on first use
METHODS: Registry[Method] = Registry("method", providers=("labkit.ch2.methods", "labkit.ch3.methods"))


def register(m: Method) -> Method:
    return METHODS.add(m.name, m)


def get(name: str) -> Method:
    return METHODS.get(name)


def of_chapter(chapter: int) -> list[Method]:
    """The methods of one chapter, in course order."""
    return sorted((m for m in METHODS.values() if m.chapter == chapter), key=lambda m: m.order)


def names(chapter: Optional[int] = None) -> list[str]:
    return [m.name for m in (of_chapter(chapter) if chapter else
                             sorted(METHODS.values(), key=lambda m: (m.chapter, m.order)))]
