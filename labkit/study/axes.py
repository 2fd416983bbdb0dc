"""The axes of a sweep or a tuning run: a method parameter (range and search range from its record,
:func:`labkit.methods.param`) or ``tau_scale`` / ``qd_scale``, as ``NAME=LO:HI:N`` (ends included),
``NAME=LO:HI:N:log``, ``NAME=V1,V2,...`` or ``NAME=V``; every value checked before anything runs.

Example:
    >>> from labkit import methods
    >>> acc = methods.get("acc")
    >>> a = parse_axis("gamma=0:1:5", acc)
    >>> a.name, a.values
    ('gamma', (0.0, 0.25, 0.5, 0.75, 1.0))
    >>> [p for p in points([a, parse_axis("delta2=0.1,0.4", acc)])][:3]
    [{'gamma': 0.0, 'delta2': 0.1}, {'gamma': 0.0, 'delta2': 0.4}, {'gamma': 0.25, 'delta2': 0.1}]
    >>> parse_axis("null_damping=1:100:3:log", acc).values
    (1.0, 10.0, 100.0)
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from labkit import budget, literals
from labkit.ch2.plan import MIN_SCALE
from labkit.errors import InputError, Param
from labkit.methods import check_value

#: the run's limit fractions, axes like the method parameters (the τ/q̇ scales of labkit plan, with
#: its lower end: below MIN_SCALE the MVC underflows, so such a point is refused before the sweep)
LIMIT_AXES = {k: {"lo": MIN_SCALE, "hi": 1.0, "lo_open": False, "hi_open": False, "choices": (),
                  "help": f"fraction of {limit} TOPP imposes", "eq": eq, "unit": "", "sweep": (0.5, 1.0), "thesis": True}
              for k, limit, eq in (("tau_scale", "τ_max", "(2.4)"), ("qd_scale", "q̇_max", "(2.7)"))}
DIGITS = 12  #: significant digits a generated axis value keeps (0.15, not 0.15000000000000002)


@dataclass(frozen=True)
class Axis:
    """One axis: ``name``, its ``values`` in order, their spacing (``"linear"``, ``"log"``, ``"list"``), ``text``."""

    name: str
    values: tuple
    scale: str
    text: str

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, float) for v in self.values)


def axis_names(method) -> list[str]:
    """What a sweep of ``method`` can vary: its parameters, then the limit fractions."""
    return method.param_names() + list(LIMIT_AXES)


def spec_for(method, name: str) -> dict:
    """The range metadata of axis ``name`` (a parameter or a limit fraction), or an InputError listing the names."""
    if name in method.param_names():
        return method.param_spec(name)
    if name in LIMIT_AXES:
        return LIMIT_AXES[name]
    raise InputError((Param("axis", f"{name}=…"), f": {name!r} is not a parameter of {method.label}; its "
                      f"parameters are {', '.join(method.param_names()) or 'none'}, and the limit fractions "
                      f"{', '.join(LIMIT_AXES)}"),
                     name="axis", value=name, expected=f"one of {', '.join(axis_names(method))}")


def _round(x: float) -> float:
    return float(f"{x:.{DIGITS}g}")


def _bad(axis: str, text: str, expected: str) -> InputError:
    """The one error an axis is refused with: ``--axis AXIS: text``."""
    return InputError((Param("axis", axis), f": {text}"), name="axis", value=axis, expected=expected)


def parse_axis(text: str, method) -> Axis:
    """The axis ``text`` (``NAME=LO:HI:N[:log]`` or ``NAME=V1,V2,...``) of ``method``, values checked (InputError)."""
    raw = str(text).strip()
    name, eq, body = raw.partition("=")
    name, body = name.strip().lower().replace("-", "_"), body.strip()
    form = f"{name or 'NAME'}=LO:HI:N, {name or 'NAME'}=LO:HI:N:log or {name or 'NAME'}=V1,V2,..."
    if not eq and name in axis_names(method):
        raise _bad(raw, f"expected {form} (e.g. {name}=0.2:1:5)", form)
    if not eq or not name:
        # no NAME= before the values ('--axis -1', '--axis 0:1:5'): say what an axis is and which
        # names this method has, not a form built from the text given
        names = axis_names(method)
        raise _bad(raw, f"an axis is NAME=VALUES with NAME one of {', '.join(names)}; VALUES LO:HI:N (N points "
                   f"from LO to HI), LO:HI:N:log or V1,V2,... (e.g. {names[0] if names else 'tau_scale'}=0.2:1:5)",
                   f"NAME=LO:HI:N with NAME one of {', '.join(names)}")
    meta = spec_for(method, name)

    def number(t: str) -> float:
        try:
            return literals.number(t)
        except ValueError as e:
            raise _bad(raw, str(e), form) from None

    if not body:
        raise _bad(raw, f"the grid has no points; give {form}", form)
    if ":" in body:
        if meta["choices"]:
            listed = ",".join(meta["choices"])
            raise _bad(raw, f"{name} is a choice ({', '.join(meta['choices'])}); list the values, e.g. "
                       f"{name}={listed}", f"{name}={listed}")
        parts = [p.strip() for p in body.split(":")]
        log = len(parts) == 4 and parts[3].lower() == "log"
        if len(parts) not in (3, 4) or (len(parts) == 4 and not log):
            raise _bad(raw, f"expected {form}", form)
        lo, hi = number(parts[0]), number(parts[1])
        try:
            n = literals.whole(parts[2])
        except ValueError:
            raise _bad(raw, f"the number of points {parts[2]!r} is not a whole number", form) from None
        if n < 1:
            raise _bad(raw, f"the grid has no points (N = {n}); give N ≥ 1", "N ≥ 1 points")
        _check_points(raw, n)
        if n == 1 and lo != hi:
            raise _bad(raw, f"one point between {lo:g} and {hi:g} is ambiguous; give N ≥ 2, or the single value "
                       f"{name}={lo:g}", "N ≥ 2 points, or one value")
        if log and not (lo > 0 and hi > 0):
            raise _bad(raw, "a log-spaced axis needs LO > 0 and HI > 0", "LO > 0 and HI > 0 with :log")
        vals = np.geomspace(lo, hi, n) if log else np.linspace(lo, hi, n)
        values = tuple(_round(float(v)) for v in vals)  # linspace and geomspace end exactly at lo and hi
        scale = "log" if log else "linear"
    else:
        items = [p.strip() for p in body.split(",")]
        if any(not p for p in items):
            raise _bad(raw, "an empty value in the list", form)
        _check_points(raw, len(items))
        values = tuple(items if meta["choices"] else (number(p) for p in items))
        scale = "list"
    checked = []
    for v in values:
        try:
            checked.append(check_value(name, v, meta))
        except InputError as e:
            raise _bad(raw, f"{name} = {v if isinstance(v, str) else f'{v:g}'} is out of range: expected "
                       f"{e.expected}", e.expected) from None
    if len(set(checked)) != len(checked):
        raise _bad(raw, f"{name} has repeated values", "distinct values")
    return Axis(name=name, values=tuple(checked), scale=scale, text=raw)


def _check_points(axis: str, n: float) -> None:
    """A sweep of ``n`` points (one axis, or all of them) within the budget of plans, before any value is made."""
    budget.check_count("axis", axis, n, budget.PLANS, "plans", largest=lambda k: int(k),
                       what="a grid whose points (the product of its axes) number")


def check_axes(axes: list) -> None:
    """Each parameter on one axis only; all the points within the budget of plans."""
    seen: dict = {}
    for a in axes:
        if a.name in seen:
            raise _bad(a.text, f"{a.name} is already an axis ({seen[a.name]}); give it once",
                       "each parameter on one axis")
        seen[a.name] = a.text
    if not axes:
        raise InputError(("the sweep has no axes: give at least one ", Param("axis", "NAME=LO:HI:N")),
                         name="axis", value=None, expected="one axis or more")
    total = math.prod(len(a.values) for a in axes)
    _check_points(" ".join(a.text for a in axes), total)


def point_text(point: dict) -> str:
    """'gamma = 0.5, gamma_mode = matrix': a point (or parameters) in one line."""
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in point.items())


def points(axes: list) -> list[dict]:
    """Every combination of the axes' values, the first axis varying slowest."""
    return [dict(zip([a.name for a in axes], combo)) for combo in itertools.product(*[a.values for a in axes])]


# -- search ranges (labkit tune) -----------------------------------------------------------------------
@dataclass(frozen=True)
class Dim:
    """A tuning dimension: ``lo``..``hi`` (the record's ``sweep``), ``scale`` "log" (positive, a decade) or "linear"."""

    name: str
    lo: float
    hi: float
    scale: str

    def value(self, u: float) -> float:
        """The parameter value at the normalized coordinate u ∈ [0, 1], to 5 significant digits."""
        u = min(1.0, max(0.0, float(u)))
        x = self.lo * (self.hi / self.lo) ** u if self.scale == "log" else self.lo + u * (self.hi - self.lo)
        return float(f"{x:.5g}")

    def coord(self, x: float) -> float:
        """The normalized coordinate of the value x (clipped to [0, 1])."""
        x = float(x)
        u = (math.log(max(x, self.lo) / self.lo) / math.log(self.hi / self.lo) if self.scale == "log"
             else (x - self.lo) / (self.hi - self.lo))
        return min(1.0, max(0.0, u))


def search_dims(method, names: Optional[list] = None) -> list[Dim]:
    """``labkit tune``'s dimensions for ``method`` (``names``; default all with a search range), log over a decade."""
    have = method.param_names()
    default = [n for n in have if not method.param_spec(n)["choices"] and method.param_spec(n)["sweep"]]
    chosen = list(default if not names else names)

    def bad(text, value, expected) -> InputError:
        return InputError((Param("params", ",".join(chosen)), *text), name="params", value=value, expected=expected)

    out = []
    for n in chosen:
        if n not in have:
            raise bad((f": {n!r} is not a parameter of {method.label}; its parameters are {', '.join(have) or 'none'}",),
                      n, f"parameters of {method.label}: {', '.join(have)}")
        meta = method.param_spec(n)
        if meta["choices"]:
            raise bad((f": {n} is a choice ({', '.join(meta['choices'])}), not searched; set it with ",
                       Param(n, meta["choices"][0])), n, "numeric parameters")
        if not meta["sweep"]:
            raise bad((f": {method.label}'s {n} has no search range in its record (labkit.ch2.methods: "
                       f"param(..., sweep=(lo, hi))); searchable: {', '.join(default) or 'none'}",),
                      n, f"one of {', '.join(default)}")
        lo, hi = (float(v) for v in meta["sweep"])
        out.append(Dim(n, lo, hi, "log" if lo > 0 and hi / lo >= 10 else "linear"))
    if len({d.name for d in out}) != len(out):
        raise bad((": a parameter is named twice",), ",".join(chosen), "each parameter once")
    if not out:
        raise InputError(f"{method.label} has no parameter to tune", name="params", value=None,
                         expected="a method with parameters")
    return out
