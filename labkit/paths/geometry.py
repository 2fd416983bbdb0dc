"""Parametrized Cartesian paths x(s), s ∈ [0, 1], in R^m (m = 2 planar, 3 spatial), with
``xp(s) = x'(s)`` and ``xpp(s) = x''(s)`` (' = d/ds, as in (2.2)); vectorized: scalar s gives (m,),
N values give (N, m). :class:`Line` (the thesis' (2.33) is ``Line((0, 1.2), (0.75, 0.2))``),
:class:`Arc` / :class:`Circle`, :class:`Ellipse`, :class:`Spline` (chord-length cubic spline);
:func:`from_spec` / ``to_spec``: the ``[path]`` table of a task file (docs/task-file.md, :data:`_SPEC_KEYS`).

Example:
    >>> p = Line((0, 1.2), (0.75, 0.2))
    >>> p.x(0.5).tolist(), round(p.length, 4)
    ([0.375, 0.7], 1.25)
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np

from labkit import budget, schema
from labkit.errors import InputError

__all__ = ["CartesianPath", "Line", "Arc", "Circle", "Ellipse", "Spline", "from_spec", "thesis_line"]

_TOL_UNIT = 1e-6  # how far from 1 the norm of a "unit" normal may be (rounding in typed data)


# -- input checks -----------------------------------------------------------------------------
def _vec(v, name: str, m: int | None = None, where: str = "path") -> np.ndarray:
    """``v`` as a float vector; of length m if given (the schema of :func:`from_spec` checked the rest)."""
    a = np.asarray(v, dtype=float)
    if m is not None and a.size != m:
        raise InputError(f"{where}: {name} must have {m} coordinates like the other points, "
                         f"got {a.size}: {v!r}")
    return a


def _angle(v, where: str) -> float:
    if float(v) == 0:
        raise InputError(f"{where}: angle must not be 0 (the path would have zero length)")
    return float(v)


def _plane_frame(center: np.ndarray, normal, first_dir: np.ndarray, where: str):
    """Orthonormal in-plane axes (u, v), v = n × u; in 2-D the x-y plane (a normal (0, 0, ±1) gives the sense)."""
    m = center.size
    nrm = float(np.linalg.norm(first_dir))
    if nrm < 1e-12:
        raise InputError(f"{where}: the in-plane direction is zero (start point equal to the "
                         f"center, or a zero major_axis_dir); give a point/direction off the "
                         f"center")
    if m == 2:
        sign = 1.0
        if normal is not None:
            n3 = np.asarray(normal, float).reshape(-1)
            off_z = abs(n3[0]) + abs(n3[1]) > _TOL_UNIT if n3.size == 3 else True
            if n3.size != 3 or abs(abs(n3[2]) - 1) > _TOL_UNIT or off_z:
                raise InputError(f"{where}: a planar path lies in the x-y plane; omit normal or "
                                 f"give [0, 0, 1] / [0, 0, -1], got {normal!r}")
            sign = float(np.sign(n3[2]))
        u = first_dir / nrm
        v = sign * np.array([-u[1], u[0]])
        return u, v, (None if normal is None else [0.0, 0.0, sign])
    if normal is None:
        raise InputError(f"{where}: a spatial (3-D) path needs normal, a unit 3-vector")
    n = _vec(normal, "normal", 3, where)
    nn = np.linalg.norm(n)
    if nn < 1e-12:
        raise InputError(f"{where}: normal is the zero vector; give the unit normal of the plane")
    if abs(nn - 1) > _TOL_UNIT:
        raise InputError(f"{where}: normal must be a unit vector, its norm is {nn:.6g}; "
                         f"divide it by its norm")
    if abs(first_dir @ n) > 1e-6 * max(1.0, nrm):
        raise InputError(f"{where}: the in-plane direction {first_dir.tolist()} is not "
                         f"perpendicular to normal {n.tolist()} (dot = {first_dir @ n:.3g}); "
                         f"the start point / axis must lie in the plane")
    u = first_dir / nrm
    v = np.cross(n, u)
    return u, v, n.tolist()


def _with_normal(normal, **spec) -> dict:
    """An arc's or ellipse's spec, with the plane's normal where one was given (always in 3-D)."""
    return spec if normal is None else {**spec, "normal": list(normal)}


# -- paths ------------------------------------------------------------------------------------
class CartesianPath(ABC):
    """A task-space path x(s), s ∈ [0, 1], in R^m (2.9); subclasses give ``_x``, ``_xp``, ``_xpp`` (N, m)."""

    m: int
    type: str = ""

    # -- the three derivatives, vectorized ----------------------------------------------------
    @staticmethod
    def _s(s):
        a = np.asarray(s, dtype=float)
        if a.ndim > 1:
            raise InputError(f"s must be a number or a 1-D array, got shape {a.shape}")
        return np.atleast_1d(a), a.ndim == 0

    # a scalar s takes _x1, _xp1, _xpp1 (4 calls an RK4 step: the overhead counts), arrays _x, _xp, _xpp
    def _at(self, s, one, many):
        if type(s) is float or isinstance(s, (int, np.floating)) and not isinstance(s, bool):
            return one(float(s))
        a, scalar = self._s(s)
        out = many(a)
        return out[0] if scalar else out

    def x(self, s):
        """Position x(s): (m,) for scalar s, (N, m) for an array."""
        return self._at(s, self._x1, self._x)

    def xp(self, s):
        """First derivative x'(s) = dx/ds."""
        return self._at(s, self._xp1, self._xp)

    def xpp(self, s):
        """Second derivative x''(s) = d²x/ds²."""
        return self._at(s, self._xpp1, self._xpp)

    def tangent(self, s):
        """Unit tangent t(s) = x'(s)/‖x'(s)‖ (the t of (2.14) and (2.23))."""
        d = self.xp(s)
        if d.ndim == 1:
            n = math.sqrt(float(d @ d))
            if n < 1e-12:
                raise InputError(f"x'(s) = 0 at s = {float(s):g}: the tangent is undefined there")
            return d / n
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        if np.any(n < 1e-12):
            raise InputError("the path has a point with x'(s) = 0, where the tangent is undefined")
        return d / n

    def _x1(self, s: float) -> np.ndarray:
        return self._x(np.array([s]))[0]

    def _xp1(self, s: float) -> np.ndarray:
        return self._xp(np.array([s]))[0]

    def _xpp1(self, s: float) -> np.ndarray:
        return self._xpp(np.array([s]))[0]

    def speed(self, s):
        """‖x'(s)‖: the arc length per unit s."""
        return np.linalg.norm(self.xp(s), axis=-1)

    @property
    def length(self) -> float:
        """Arc length l = ∫₀¹ ‖x'(s)‖ ds (exact where there is a closed form)."""
        if not hasattr(self, "_length"):
            self._length = self._arc_length()
        return self._length

    def _arc_length(self) -> float:
        from scipy.integrate import quad  # here: a line or circle never needs scipy (the grader's child)

        val, _ = quad(lambda s: float(np.linalg.norm(self._xp(np.array([s]))[0])), 0.0, 1.0,
                      limit=200, epsabs=1e-12, epsrel=1e-12)
        return float(val)

    # -- arc-length table for the arc-length reading of (3.30) --------------------------------
    def arc_length(self, s):
        """σ(s) = ∫₀ˢ ‖x'‖ ds, vectorized (from a fine Gauss-Legendre table, error < 1e-10 l)."""
        grid, sig = self._sigma_table()
        a, scalar = self._s(s)
        # table value at the knot below, plus Gauss-Legendre over the rest: exact, not linear
        k = np.clip(np.searchsorted(grid, a) - 1, 0, grid.size - 2)
        out = sig[k] + self._gl_integral(grid[k], a)
        return out[0] if scalar else out

    def s_of_arc_length(self, sigma):
        """The inverse of :meth:`arc_length`: s with σ(s) = sigma (Newton from the table)."""
        grid, sig = self._sigma_table()
        a, scalar = self._s(sigma)
        s = np.interp(a, sig, grid)
        for _ in range(3):
            sp = np.maximum(self.speed(s), 1e-12)
            s = np.clip(s - (self.arc_length(s) - a) / sp, 0.0, 1.0)
        return s[0] if scalar else s

    _GL_X, _GL_W = np.polynomial.legendre.leggauss(10)

    def _gl_integral(self, a, b):
        """∫_a^b ‖x'‖ ds by 10-point Gauss-Legendre, elementwise over arrays a, b."""
        a, b = np.atleast_1d(a), np.atleast_1d(b)
        half = 0.5 * (b - a)
        mid = 0.5 * (b + a)
        pts = mid[:, None] + half[:, None] * self._GL_X[None, :]
        sp = np.linalg.norm(self._xp(pts.reshape(-1)), axis=1).reshape(pts.shape)
        return half * (sp @ self._GL_W)

    def _sigma_table(self):
        if not hasattr(self, "_sig_tab"):
            grid = np.linspace(0.0, 1.0, 257)
            seg = self._gl_integral(grid[:-1], grid[1:])
            self._sig_tab = (grid, np.concatenate([[0.0], np.cumsum(seg)]))
        return self._sig_tab

    # -- data --------------------------------------------------------------------------------
    @abstractmethod
    def to_spec(self) -> dict:
        """The plain-data description, ``from_spec(p.to_spec())`` rebuilds the same path."""

    @abstractmethod
    def _x(self, s: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def _xp(self, s: np.ndarray) -> np.ndarray: ...

    @abstractmethod
    def _xpp(self, s: np.ndarray) -> np.ndarray: ...

    def __repr__(self):
        keys = ", ".join(f"{k}={v}" for k, v in self.to_spec().items() if k != "type")
        return f"{type(self).__name__}({keys})"


class Line(CartesianPath):
    """Straight segment x(s) = p0 + s (p1 − p0); the thesis' (2.33), x(s) = (a s, b − s) with a = 0.75,
    b = 1.2, is ``Line((0, 1.2), (0.75, 0.2))``.

    Example:
        >>> p = Line((0, 1.2), (0.75, 0.2))
        >>> p.x(1.0).tolist(), p.xp(0.3).tolist()
        ([0.75, 0.2], [0.75, -1.0])
    """

    type = "line"

    def __init__(self, p0, p1):
        self.p0 = _vec(p0, "p0", where="line")
        self.p1 = _vec(p1, "p1", self.p0.size, where="line")
        self.m = self.p0.size
        self.d = self.p1 - self.p0
        self._length = float(np.linalg.norm(self.d))
        if self._length < 1e-12:
            raise InputError(f"line: p0 and p1 are the same point {self.p0.tolist()}; a path "
                             f"needs nonzero length")

    def _x(self, s):
        # (1 − s) p0 + s p1 hits p1 exactly at s = 1 (p0 + s d can be off by one ulp)
        return (1.0 - s)[:, None] * self.p0[None, :] + s[:, None] * self.p1[None, :]

    def _xp(self, s):
        return np.broadcast_to(self.d, (s.size, self.m)).copy()

    def _xpp(self, s):
        return np.zeros((s.size, self.m))

    def _x1(self, s):
        return (1.0 - s) * self.p0 + s * self.p1

    def _xp1(self, s):
        return self.d.copy()

    def _xpp1(self, s):
        return np.zeros(self.m)

    def to_spec(self):
        return {"type": "line", "p0": self.p0.tolist(), "p1": self.p1.tolist()}


def thesis_line() -> Line:
    """The path (2.33) of Table 2.1: x(s) = (0.75 s, 1.2 − s), 1.25 m long."""
    return Line((0.0, 1.2), (0.75, 0.2))


class Arc(CartesianPath):
    """Circular arc from ``start`` about ``center``, sweeping ``angle`` rad right-handed about the unit
    ``normal`` (negative: clockwise): x(s) = c + R (cos θ u + sin θ v), θ = angle·s, u = (start − c)/R,
    v = n × u. In 2-D the plane is x-y and the normal (+z) is implicit.

    Example:
        >>> a = Arc((0, 0), None, (1, 0), math.pi / 2)
        >>> [round(float(v), 12) for v in a.x(1.0)], round(a.length, 6)
        ([0.0, 1.0], 1.570796)
    """

    type = "arc"

    def __init__(self, center, normal, start, angle):
        where = self.type
        self.center = _vec(center, "center", where=where)
        self.m = self.center.size
        self.start = _vec(start, "start", self.m, where=where)
        self.angle = _angle(angle, where)
        r = self.start - self.center
        self.R = float(np.linalg.norm(r))
        self.u, self.v, self.normal = _plane_frame(self.center, normal, r, where)
        self._length = self.R * abs(self.angle)

    def _cs(self, s):
        th = self.angle * s
        return np.cos(th)[:, None], np.sin(th)[:, None]

    def _x(self, s):
        c, sn = self._cs(s)
        return self.center + self.R * (c * self.u + sn * self.v)

    def _xp(self, s):
        c, sn = self._cs(s)
        return self.R * self.angle * (-sn * self.u + c * self.v)

    def _xpp(self, s):
        c, sn = self._cs(s)
        return -self.R * self.angle ** 2 * (c * self.u + sn * self.v)

    def _x1(self, s):
        th = self.angle * s
        return self.center + (self.R * math.cos(th)) * self.u + (self.R * math.sin(th)) * self.v

    def _xp1(self, s):
        th, k = self.angle * s, self.R * self.angle
        return (-k * math.sin(th)) * self.u + (k * math.cos(th)) * self.v

    def _xpp1(self, s):
        th, k = self.angle * s, -self.R * self.angle ** 2
        return (k * math.cos(th)) * self.u + (k * math.sin(th)) * self.v

    def to_spec(self):
        return _with_normal(self.normal, type=self.type, center=self.center.tolist(), start=self.start.tolist(),
                            angle=self.angle)


class Circle(Arc):
    """A full turn (angle = ±2π) of :class:`Arc`; the sign of ``angle`` gives the direction."""

    type = "circle"

    def __init__(self, center, normal, start, angle=2 * math.pi):
        super().__init__(center, normal, start, angle)


class Ellipse(CartesianPath):
    """Elliptic arc x(s) = c + a cos φ u + b sin φ v, φ = phase + angle·s, with u the unit
    ``major_axis_dir`` (normalized here; it must lie in the plane) and v = n × u.

    Example:
        >>> e = Ellipse((0, 0), None, (1, 0), 2.0, 1.0)
        >>> e.x(0.25).round(12).tolist(), round(e.length, 6)
        ([0.0, 1.0], 9.688448)
    """

    type = "ellipse"

    def __init__(self, center, normal, major_axis_dir, a, b, angle=2 * math.pi, phase=0.0):
        where = self.type
        self.center = _vec(center, "center", where=where)
        self.m = self.center.size
        self.major_axis_dir = _vec(major_axis_dir, "major_axis_dir", self.m, where=where)
        self.a, self.b, self.phase = float(a), float(b), float(phase)
        self.angle = _angle(angle, where)
        self.u, self.v, self.normal = _plane_frame(self.center, normal, self.major_axis_dir, where)

    def _cs(self, s):
        ph = self.phase + self.angle * s
        return np.cos(ph)[:, None], np.sin(ph)[:, None]

    def _x(self, s):
        c, sn = self._cs(s)
        return self.center + self.a * c * self.u + self.b * sn * self.v

    def _xp(self, s):
        c, sn = self._cs(s)
        return self.angle * (-self.a * sn * self.u + self.b * c * self.v)

    def _xpp(self, s):
        c, sn = self._cs(s)
        return -self.angle ** 2 * (self.a * c * self.u + self.b * sn * self.v)

    def _x1(self, s):
        ph = self.phase + self.angle * s
        return self.center + (self.a * math.cos(ph)) * self.u + (self.b * math.sin(ph)) * self.v

    def _xp1(self, s):
        ph = self.phase + self.angle * s
        return (-self.angle * self.a * math.sin(ph)) * self.u + \
            (self.angle * self.b * math.cos(ph)) * self.v

    def _xpp1(self, s):
        ph, k = self.phase + self.angle * s, -self.angle ** 2
        return (k * self.a * math.cos(ph)) * self.u + (k * self.b * math.sin(ph)) * self.v

    def _arc_length(self):
        # quadrature of ‖x'‖ = |angle| sqrt(a² sin²φ + b² cos²φ) in φ (no elementary closed form)
        f = lambda ph: math.sqrt((self.a * math.sin(ph)) ** 2 + (self.b * math.cos(ph)) ** 2)
        lo, hi = sorted((self.phase, self.phase + self.angle))
        from scipy.integrate import quad

        val, _ = quad(f, lo, hi, limit=400, epsabs=1e-13, epsrel=1e-13)
        return float(val)

    def to_spec(self):
        return _with_normal(self.normal, type="ellipse", center=self.center.tolist(),
                            major_axis_dir=self.major_axis_dir.tolist(), a=self.a, b=self.b, angle=self.angle,
                            phase=self.phase)


_SPLINE_BC = ("not-a-knot", "natural", "clamped", "periodic")


class Spline(CartesianPath):
    """Cubic spline through ``points`` (K ≥ 2) at normalized chord length s_k = Σ_{j<k} ‖p_{j+1} − p_j‖
    / Σ ‖p_{j+1} − p_j‖. ``bc``: CubicSpline's end condition, "not-a-knot" (default), "natural",
    "clamped" (x' = 0 at both ends: the path stops in s) or "periodic" (first point = last point).

    Example:
        >>> sp = Spline([[0, 0], [1, 0], [2, 0]])
        >>> sp.x(0.25).round(12).tolist(), round(sp.length, 9)
        ([0.5, 0.0], 2.0)
    """

    type = "spline"

    def __init__(self, points, bc="not-a-knot"):
        where = "spline"
        P = np.asarray(points, dtype=float)
        if np.max(np.abs(P)) > MAX_COORDINATE:  # 1e308 would overflow the chords to inf
            raise InputError(f"{where}: points must lie within ±{MAX_COORDINATE:g} m (the arms reach 1-2 m), got a "
                             f"coordinate of {float(np.max(np.abs(P))):.3g}")
        chords = np.linalg.norm(np.diff(P, axis=0), axis=1)
        if np.any(chords < 1e-12):
            k = int(np.argmin(chords))
            raise InputError(f"{where}: points {k} and {k + 1} coincide ({P[k].tolist()}); "
                             f"remove the duplicate")
        if bc == "periodic" and np.linalg.norm(P[0] - P[-1]) > 1e-12:
            raise InputError(f"{where}: bc='periodic' needs the last point equal to the first")
        self.points = P
        self.bc = bc
        self.m = P.shape[1]
        self.knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
        from scipy.interpolate import CubicSpline

        # not-a-knot on 2 or 3 points degenerates to the line / parabola, which scipy handles
        self._cs = CubicSpline(self.knots, P, bc_type=bc, axis=0)
        self._d1 = self._cs.derivative(1)
        self._d2 = self._cs.derivative(2)

    def _x(self, s):
        return self._cs(s)

    def _xp(self, s):
        return self._d1(s)

    def _xpp(self, s):
        return self._d2(s)

    def _arc_length(self):
        # Gauss-Legendre on each knot interval: the integrand is smooth there (sqrt of a quartic)
        tot = 0.0
        for a, b in zip(self.knots[:-1], self.knots[1:]):
            sub = np.linspace(a, b, 9)
            tot += float(self._gl_integral(sub[:-1], sub[1:]).sum())
        if not tot > 1e-12:
            raise InputError("spline: the path has zero length")
        return tot

    def to_spec(self):
        d = {"type": "spline", "points": self.points.tolist()}
        if self.bc != "not-a-knot":
            d["bc"] = self.bc
        return d


# -- specs and task files ---------------------------------------------------------------------
_SPEC_KEYS = {
    # type: (required keys, optional keys)
    "line": (("p0", "p1"), ()),
    "arc": (("center", "start", "angle"), ("normal",)),
    "circle": (("center", "start"), ("normal", "angle")),
    "ellipse": (("center", "major_axis_dir", "a", "b"), ("normal", "angle", "phase")),
    "spline": (("points",), ("bc",)),
}


def from_spec(spec: dict) -> CartesianPath:
    """Build a path from its plain-data description (the keys: :data:`_SPEC_KEYS`).

    Example:
        >>> from_spec({"type": "line", "p0": [0, 1.2], "p1": [0.75, 0.2]}).length
        1.25
    """
    if isinstance(spec, CartesianPath):
        return spec
    if not isinstance(spec, dict):
        raise InputError(f"a path spec must be a table/dict with a 'type' key, got {spec!r}")
    if "type" not in spec:
        raise InputError(f"path spec: needs type = one of {', '.join(_SPEC_KEYS)}")
    typ = schema.Choice(tuple(_SPEC_KEYS)).check(spec["type"], "path spec: type")
    spec = {**spec, "type": typ}
    req, opt = _SPEC_KEYS[typ]
    missing = [k for k in req if k not in spec]
    if missing:
        raise InputError(f"path spec of type {typ!r}: missing {', '.join(missing)}; required "
                         f"keys: {', '.join(req)}; optional: {', '.join(opt) or 'none'}")
    extra = sorted(set(spec) - set(req) - set(opt) - {"type"})
    if extra:
        raise InputError(f"path spec of type {typ!r}: unknown key(s) {', '.join(extra)}; allowed: "
                         f"{', '.join(('type',) + req + opt)}")
    k = {key: _kind(key).check(spec[key], f"path spec of type {typ!r}: {key}")
         for key in req + opt if key in spec}
    path = _build(typ, k)
    if not path.length >= MIN_LENGTH:  # below it TOPP's floor of t_f, not the robot, would set the time
        raise InputError(f"path spec of type {typ!r}: the path is {path.length:.3g} m long, shorter than "
                         f"{MIN_LENGTH:g} m, which no robot here resolves; give a longer path")
    return path


#: the shortest path a spec may describe [m]
MIN_LENGTH = 1e-6
#: the largest coordinate, radius or axis of a spec [m] (the arms reach 1-2 m)
MAX_COORDINATE = 100.0
#: the largest |angle| of an arc, circle or ellipse [rad]: four turns (more would alias the s grid)
MAX_ANGLE = 8 * math.pi


def _kind(key: str):
    """How ``key`` of a spec is checked (:mod:`labkit.schema`); a point or direction otherwise."""
    if key in ("a", "b"):
        return schema.Number(0.0, MAX_COORDINATE, positive=True, unit="m")
    if key in ("angle", "phase"):
        return schema.Number(-MAX_ANGLE, MAX_ANGLE, unit="rad")
    if key == "bc":
        return schema.Choice(_SPLINE_BC)
    if key == "points":
        return schema.Points(min_points=2, max_points=int(budget.SPLINE_POINTS * budget.scale()))
    return schema.Vector(lengths=(2, 3), of=schema.Number(-MAX_COORDINATE, MAX_COORDINATE, unit="m"))


def _build(typ: str, k: dict) -> CartesianPath:
    cls = {"line": Line, "arc": Arc, "circle": Circle, "ellipse": Ellipse, "spline": Spline}[typ]
    return cls(**({"normal": None} if "normal" in _SPEC_KEYS[typ][1] else {}) | k)
