"""Rest-to-rest timing laws (3.30)-(3.33) of Ch. 3 along a path's arc length: :func:`trapezoid`,
:func:`bang_bang` give a :class:`TimingLaw` σ(t); :func:`desired` gives x_d, ẋ_d, ẍ_d by (3.29) with
s = σ/l (3.30).

Example:
    >>> law = trapezoid(1.885, v_max=0.2, a_max=0.2)
    >>> round(law.tf, 3)
    10.425
"""
from __future__ import annotations

import math

import numpy as np

from labkit.errors import InputError
from labkit.paths.geometry import CartesianPath

__all__ = ["TimingLaw", "trapezoid", "bang_bang", "desired", "law_from_spec", "LAWS", "TIMING_KEYS"]

#: the timing laws a task names (``[timing] law``)
LAWS = ("trapezoid", "bang-bang")
#: the keys of a timing spec besides ``law``, with their units
TIMING_KEYS = {"v_max": "m/s", "a_max": "m/s²", "t_f": "s"}


def _num(v, name: str, where: str, positive: bool = False) -> float:
    try:
        x = float(v) if not isinstance(v, bool) else None
    except (TypeError, ValueError):
        x = None
    if x is None:
        raise InputError(f"{where}: {name} must be a number, got {v!r}")
    if not math.isfinite(x):
        raise InputError(f"{where}: {name} must be finite, got {v!r}")
    if positive and x <= 0:
        raise InputError(f"{where}: {name} must be > 0, got {x}")
    return x


# -- timing laws (3.30)-(3.33) ----------------------------------------------------------------
class TimingLaw:
    """Rest-to-rest trapezoidal speed along the arc length (3.31)-(3.33): a_max for t_s, coast at v_p,
    −a_max; with l ≤ v_max²/a_max no coast (bang-bang: v_p = √(l a_max), t_s = √(l/a_max), t_f = 2 t_s);
    outside [0, t_f] the ends at rest. ``length`` (l), ``v_max``, ``a_max``, ``v_peak``, ``ts``, ``tf``."""

    def __init__(self, length, v_max, a_max):
        self.length = _num(length, "length", "timing law", positive=True)
        self.a_max = _num(a_max, "a_max", "timing law", positive=True)
        if v_max is None or (isinstance(v_max, float) and math.isinf(v_max) and v_max > 0):
            self.v_max = math.inf
        else:
            self.v_max = _num(v_max, "v_max", "timing law", positive=True)
        # peak speed: v_max if the coast phase exists, else the bang-bang peak
        self.v_peak = min(self.v_max, math.sqrt(self.length * self.a_max))
        self.ts = self.v_peak / self.a_max  # (3.32)
        self.tf = self.length / self.v_peak + self.v_peak / self.a_max  # (3.32) when coasting
        self.coast = self.v_max ** 2 / self.a_max < self.length

    def to_spec(self) -> dict:
        """The plain-data description: ``law_from_spec(law.to_spec(), law.length)`` rebuilds it."""
        if math.isinf(self.v_max):
            return {"law": "bang-bang", "a_max": self.a_max}
        return {"law": "trapezoid", "v_max": self.v_max, "a_max": self.a_max}

    def __repr__(self):
        return (f"TimingLaw(length={self.length:.6g}, v_max={self.v_max:.6g}, "
                f"a_max={self.a_max:.6g}, ts={self.ts:.6g}, tf={self.tf:.6g})")

    def _t(self, t):
        a = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(a)):
            raise InputError("timing law: t has NaN or infinite entries")
        return np.atleast_1d(a), a.ndim == 0

    def _phases(self, t):
        tc = np.clip(t, 0.0, self.tf)
        acc = tc <= self.ts
        dec = tc >= self.tf - self.ts
        return tc, acc, dec

    def sigma(self, t):
        """σ(t), the arc length covered at time t (3.31)."""
        t, scalar = self._t(t)
        tc, acc, dec = self._phases(t)
        a, v, tf = self.a_max, self.v_peak, self.tf
        out = v * tc - v * v / (2 * a)
        out = np.where(acc, 0.5 * a * tc ** 2, out)
        out = np.where(dec & ~acc, -0.5 * a * (tc - tf) ** 2 + v * tf - v * v / a, out)
        # the bang-bang law meets at t_s exactly: both branches give l/2 there
        return out[0] if scalar else out

    def sigma_d(self, t):
        """σ̇(t) (3.33), zero outside [0, t_f]."""
        t, scalar = self._t(t)
        tc, acc, dec = self._phases(t)
        out = np.full(tc.shape, self.v_peak)
        out = np.where(acc, self.a_max * tc, out)
        out = np.where(dec & ~acc, self.a_max * (self.tf - tc), out)
        out = np.where((t < 0) | (t > self.tf), 0.0, out)
        return out[0] if scalar else out

    def sigma_dd(self, t):
        """σ̈(t) (3.33): +a_max on [0, t_s), 0 coasting, −a_max on [t_f − t_s, t_f), zero outside [0, t_f)."""
        t, scalar = self._t(t)
        out = np.zeros(t.shape)
        out = np.where((t >= 0) & (t < self.ts), self.a_max, out)
        # half-open phases: at a switching instant the later phase's value is taken
        # (bang-bang: −a_max at t_s; 0 from t_f on, the arm is at rest)
        out = np.where((t >= self.tf - self.ts) & (t >= self.ts) & (t < self.tf), -self.a_max, out)
        return out[0] if scalar else out

    def s(self, t):
        """s(t) = σ(t)/l (3.30)."""
        return self.sigma(t) / self.length

    def s_d(self, t):
        return self.sigma_d(t) / self.length

    def s_dd(self, t):
        return self.sigma_dd(t) / self.length

    def times(self, Ts):
        """Sample instants 0, T_s, 2T_s, … up to and including the first ≥ t_f."""
        Ts = _num(Ts, "Ts", "timing law", positive=True)
        n = int(math.ceil(self.tf / Ts - 1e-9))
        return np.arange(n + 1) * Ts


def trapezoid(length, v_max, a_max) -> TimingLaw:
    """Rest-to-rest trapezoidal speed profile (3.31)-(3.32) along arc length ``length``.

    Example:
        >>> round(trapezoid(0.5, 0.2, 0.2).tf, 6), round(trapezoid(0.5, 0.2, 0.2).ts, 6)
        (3.5, 1.0)
    """
    return TimingLaw(length, v_max, a_max)


def bang_bang(length, a_max) -> TimingLaw:
    """Bang-bang speed (no coast): accelerate at a_max to half way, then decelerate.

    Example:
        >>> round(bang_bang(1.1738, math.sqrt(2)).ts, 4)
        0.911
    """
    return TimingLaw(length, math.inf, a_max)


def desired(path: CartesianPath, law: TimingLaw, t, arc_length: bool = False):
    """(x_d, ẋ_d, ẍ_d) at time(s) t along ``path`` timed by ``law`` (3.28): as written, s = σ/l, ṡ = σ̇/l,
    s̈ = σ̈/l (3.30) and ẋ = x' ṡ, ẍ = x' s̈ + x'' ṡ² (3.29), the law's speed only where ‖x'‖ is constant
    (every path of the thesis). ``arc_length=True``, the other reading, inverts the arc length so that
    ‖ẋ‖ = σ̇ on any path (ṡ = σ̇/‖x'‖, s̈ = σ̈/‖x'‖ − (x'·x'') σ̇²/‖x'‖⁴). ``law.length`` must equal
    ``path.length``.

    Example:
        >>> from labkit.paths.geometry import Line
        >>> p = Line((0, 0), (0.5, 0))
        >>> xd, vd, ad = desired(p, trapezoid(p.length, 0.2, 0.2), 3.5)
        >>> xd.tolist(), vd.tolist(), ad.tolist()
        ([0.5, 0.0], [0.0, 0.0], [0.0, 0.0])
    """
    if abs(law.length - path.length) > 1e-6 * max(1.0, path.length):
        raise InputError(f"timing law length {law.length:.6g} differs from the path's arc length "
                         f"{path.length:.6g}; build the law with length=path.length")
    tt = np.asarray(t, dtype=float)
    scalar = tt.ndim == 0
    tt = np.atleast_1d(tt)
    if arc_length:
        sig = law.sigma(tt)
        s = path.s_of_arc_length(sig)
        xp, xpp = path.xp(s), path.xpp(s)
        sp = np.linalg.norm(xp, axis=1)
        sd = law.sigma_d(tt) / sp
        curv = np.einsum("ij,ij->i", xp, xpp)
        sdd = law.sigma_dd(tt) / sp - curv * law.sigma_d(tt) ** 2 / sp ** 4
    else:
        s, sd, sdd = law.s(tt), law.s_d(tt), law.s_dd(tt)
        xp, xpp = path.xp(s), path.xpp(s)
    x = path.x(s)
    xd = xp * sd[:, None]
    xdd = xp * sdd[:, None] + xpp * (sd ** 2)[:, None]
    return (x[0], xd[0], xdd[0]) if scalar else (x, xd, xdd)


def _positive(spec: dict, key: str) -> float:
    v = spec[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(float(v)) or v <= 0:
        raise InputError(name=key, value=v, expected=f"a positive number in {TIMING_KEYS[key]}")
    return float(v)


def law_from_spec(spec: dict, length: float) -> TimingLaw:
    """The law (3.31)-(3.33) a timing spec describes along arc length ``length`` [m]. ``"trapezoid"``:
    two of ``v_max``, ``a_max``, ``t_f`` (from v_max, t_f: a_max = v_max² / (v_max t_f − l) by (3.32),
    needs l < v_max t_f ≤ 2l; from a_max, t_f: v_max the smaller root of v² − a_max t_f v + a_max l = 0,
    needs t_f ≥ 2√(l/a_max)); ``"bang-bang"``: one of ``a_max``, ``t_f`` (a_max = 4l/t_f²). Wrong or
    missing keys raise InputError naming the key.

    Example:
        >>> law = law_from_spec({"law": "trapezoid", "v_max": 0.2, "t_f": 3.5}, 0.5)
        >>> round(law.a_max, 12), round(law.tf, 12)
        (0.2, 3.5)
        >>> round(law_from_spec({"law": "bang-bang", "t_f": 2.0}, 1.0).a_max, 12)
        1.0
    """
    if not isinstance(spec, dict):
        raise InputError(name="timing", value=spec, expected="a table with law = \"trapezoid\" or \"bang-bang\"")
    law = spec.get("law")
    if law not in LAWS:
        raise InputError(name="law", value=law, expected="one of " + ", ".join(f'"{x}"' for x in LAWS))
    extra = sorted(set(spec) - {"law"} - set(TIMING_KEYS))
    if extra:
        raise InputError(name=extra[0], value=spec[extra[0]],
                         expected="a key of the timing law: law, " + ", ".join(TIMING_KEYS))
    given = {k: _positive(spec, k) for k in TIMING_KEYS if k in spec}
    l = float(length)
    if law == "bang-bang":
        if "v_max" in given:
            raise InputError(name="v_max", value=given["v_max"],
                             expected="no v_max for a bang-bang law (it has no coast phase; use law = \"trapezoid\")")
        if len(given) != 1:
            raise InputError(name="a_max", value=None, expected="exactly one of a_max, t_f for a bang-bang law")
        a = given["a_max"] if "a_max" in given else 4.0 * l / given["t_f"] ** 2
        return bang_bang(l, a)
    if len(given) != 2:
        raise InputError(name="t_f" if "t_f" in given else "v_max", value=None,
                         expected="exactly two of v_max, a_max, t_f for a trapezoid law")
    if "t_f" not in given:
        return trapezoid(l, given["v_max"], given["a_max"])
    tf = given["t_f"]
    if "v_max" in given:
        v = given["v_max"]
        if not l < v * tf <= 2.0 * l:
            raise InputError(name="t_f", value=tf, expected=f"a motion time in ({l / v:.6g}, {2 * l / v:.6g}] s "
                             f"for v_max = {v:g} m/s along {l:.6g} m (l < v_max t_f ≤ 2l)")
        return trapezoid(l, v, v * v / (v * tf - l))
    a = given["a_max"]
    disc = a * a * tf * tf - 4.0 * a * l
    if disc < 0:
        raise InputError(name="t_f", value=tf, expected=f"a motion time ≥ {2 * math.sqrt(l / a):.6g} s "
                         f"(the bang-bang time 2√(l/a_max) for a_max = {a:g} m/s² along {l:.6g} m)")
    return trapezoid(l, 0.5 * (a * tf - math.sqrt(disc)), a)
