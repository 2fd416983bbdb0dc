"""The Cartesian tracking tasks of thesis Sec. 3.5, with the thesis' parameters as defaults.

Each task is a path x(σ) (labkit.paths) with a rest-to-rest timing law (3.28)-(3.33), a start
configuration q0 with f(q0) = x(0), and the controller settings the thesis used for it.
What the thesis leaves out (q0, the path's placement and direction) is labkit's choice and is
documented in each task's ``note``.

Example:
    >>> from labkit.track_tasks import get
    >>> task = get("planar3r-hs", "long")
    >>> round(task.length, 4), round(task.tf, 3), task.ts
    (1.1738, 1.822, 0.001)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .errors import UnknownNameError

SQRT2 = math.sqrt(2.0)


@dataclass
class TrackTask:
    """One tracking task and its thesis defaults (gains as scalars: K = k I)."""

    name: str
    robot: str
    title: str
    path: object  # labkit.paths path
    law: object  # labkit.paths TimingLaw
    q0: np.ndarray
    ts: float
    kp: float
    kd: float
    preview: float  # T of MBP/MBPD [s]
    damping_mtnd: float  # D of MTND
    damping_k: float  # D_k of MBPD
    damping_k1: float  # D_{k+1} of MBPD
    weights: tuple = (1.0, 1.0)
    note: str = ""
    thesis: dict = field(default_factory=dict)  # the thesis' numbers for this task

    @property
    def tf(self) -> float:
        return float(self.law.tf)

    @property
    def length(self) -> float:
        return float(self.path.length)

    def desired(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_d, ẋ_d, ẍ_d (3.28)-(3.29) at the times ``t`` (shape (N, m) each); before 0 and
        after t_f the timing law holds the end points at rest."""
        from . import paths

        t = np.atleast_1d(np.asarray(t, float))
        x, xd, xdd = paths.desired(self.path, self.law, t)
        return np.atleast_2d(x), np.atleast_2d(xd), np.atleast_2d(xdd)


# -- path construction (thin adapters onto labkit.paths) ------------------------------------------
def line_from(p0, direction, length):
    """Straight segment from p0 along ``direction`` (normalized) of the given length."""
    from . import paths

    p0 = np.asarray(p0, float)
    u = np.asarray(direction, float)
    u = u / np.linalg.norm(u)
    return paths.Line(p0, p0 + length * u)


def arc_from(p0, center, normal, angle):
    """Arc starting at p0 around ``center`` (in the plane ⟂ ``normal``; None in 2-D), turning
    ``angle`` rad right-handed about ``normal``."""
    from . import paths

    return paths.Arc(np.asarray(center, float), normal, np.asarray(p0, float), angle)


# -- the registry ---------------------------------------------------------------------------------
# 3R (Hollerbach & Suh case): q0 and the direction were chosen by scripts/-free search in
# labkit.track_tasks.search_3r (see the note); the thesis prints neither.
Q0_3R = (-1.0, 2.0, 1.0)
DIR_3R = (1.0, 1.0)  # 45°: Δx = Δy = +0.2 / +0.83 m (robot-data.md §3)

_NOTE_3R = ("planar3r-hs: the thesis prints neither q0 nor the direction; Δx = Δy (45°, "
            "Δx = 0.2 / 0.83 m) is inferred from L1 = 0.2√2, L2 = 0.83√2 and a_max = √2 "
            "(1 m/s² per axis). q0 and the direction were chosen by a scripted search "
            "(track_tasks.search_3r) for a start where MTN's instability on the long path shows.")


def _planar3r(which: str) -> TrackTask:
    from . import paths
    from .robots import load

    r = load("planar3r-hs")
    q0 = np.array(Q0_3R, float)
    d = 0.2 if which == "short" else 0.83
    L = d * SQRT2
    path = line_from(r.fk(q0), DIR_3R, L)
    law = paths.bang_bang(L, SQRT2)
    return TrackTask(
        name=which, robot="planar3r-hs",
        title=f"3R planar arm, {'short' if which == 'short' else 'long'} line L = {L:.4f} m, bang-bang a_max = √2",
        path=path, law=law, q0=q0, ts=1e-3, kp=10.0, kd=1.0, preview=0.1,
        damping_mtnd=10.0, damping_k=10.0, damping_k1=10.0, note=_NOTE_3R,
        thesis={"figure": "Fig. 3.2" if which == "short" else "Fig. 3.3",
                "task_error": "order 1e-4 m"})


def _ur10() -> TrackTask:
    from . import paths
    from .robots import load

    r = load("ur10")
    q0 = r.home.copy()
    x0 = r.fk(q0)
    R = 0.6
    # centre R to the side of the start, circle in the horizontal plane through x0
    c = x0 + np.array([0.0, -R, 0.0]) * 1.0
    path = arc_from(x0, c, (0, 0, 1), math.pi)
    law = paths.trapezoid(math.pi * R, 0.2, 0.2)
    return TrackTask(
        name="half-circle", robot="ur10",
        title="UR10 half circle R = 0.6 m (1.885 m), trapezoid v_max = a_max = 0.2",
        path=path, law=law, q0=q0, ts=0.01, kp=300.0, kd=50.0, preview=50 * 0.01,
        damping_mtnd=10.0, damping_k=1.0, damping_k1=1.0,
        note="ur10: the thesis gives no q0, centre or gains for this task; q0 = q0(a) of Table 2.4 "
             "and the half circle in the horizontal plane through f(q0); Kp = 300, Kd = 50 (the LWR gains of the same V-REP setup at T_s = 10 ms; "
             "the thesis names none for the UR10).",
        thesis={"mean_tau_norm": {"mtn": 63.5, "mtnd": 63.0, "mbp": 63.2, "mbpd": 63.1},
                "peak_tau_norm": {"mtn": 63.9, "mtnd": 63.7, "mbp": 63.7, "mbpd": 63.7},
                "table": "Table 3.1"})


def _lwr(which: str) -> TrackTask:
    from . import paths
    from .robots import load

    r = load("lwr4")
    q0 = r.home.copy()
    x0 = r.fk(q0)
    if which == "line":
        L = 0.5
        path = line_from(x0, (0.0, 1.0, 0.0), L)
        title = "LWR line 0.5 m, trapezoid v_max = a_max = 0.2 (t_f = 3.5 s)"
        thesis = {"mean_tau_norm": {"mtn": 35.9, "mtnd": 35.8, "mbp": 35.9, "mbpd": 35.8},
                  "experiment": {"mtn": 36.3, "mtnd": 36.6, "mbp": 36.4, "mbpd": 36.6},
                  "table": "Table 3.2"}
    else:
        L = 2 * math.pi * 0.2
        path = arc_from(x0, x0 + np.array([0.0, 0.2, 0.0]), (0, 0, 1), 2 * math.pi)
        title = "LWR circle R = 0.2 m (1.256 m), trapezoid v_max = a_max = 0.2 (t_f = 7.28 s)"
        thesis = {"mean_tau_norm": {"mtn": 34.1, "mtnd": 34.1, "mbp": 34.1, "mbpd": 34.1},
                  "experiment": {"mtn": 35.0, "mtnd": 35.0, "mbp": 35.0, "mbpd": 35.0},
                  "table": "Table 3.3"}
    law = paths.trapezoid(L, 0.2, 0.2)
    return TrackTask(
        name=which, robot="lwr4", title=title, path=path, law=law, q0=q0, ts=0.01, kp=300.0,
        kd=50.0, preview=0.01, damping_mtnd=5.0, damping_k=5.0, damping_k1=1.0,
        note="lwr4: the thesis gives no q0 or placement; q0 = q0(a) of Table 2.6, path in the "
             "horizontal plane through f(q0).", thesis=thesis)


_BUILDERS: dict[str, dict[str, Callable[[], TrackTask]]] = {
    "planar3r-hs": {"short": lambda: _planar3r("short"), "long": lambda: _planar3r("long")},
    "ur10": {"half-circle": _ur10},
    "lwr4": {"line": lambda: _lwr("line"), "circle": lambda: _lwr("circle")},
}
_CACHE: dict[tuple, TrackTask] = {}


def names(robot: str | None = None) -> list[str]:
    if robot is None:
        return [f"{r} {t}" for r, ts in _BUILDERS.items() for t in ts]
    return list(_BUILDERS.get(robot, {}))


def get(robot: str, task: str) -> TrackTask:
    """The task registered for ``robot`` under ``task`` (e.g. ``get("planar3r-hs", "long")``)."""
    from .robots import spec

    rname = spec(robot).name
    if rname not in _BUILDERS:
        raise UnknownNameError("robot with tracking tasks", robot, _BUILDERS)
    if task not in _BUILDERS[rname]:
        raise UnknownNameError(f"task for {rname}", task, _BUILDERS[rname])
    key = (rname, task)
    if key not in _CACHE:
        _CACHE[key] = _BUILDERS[rname][task]()
    return _CACHE[key]
