"""Reconstructing what the thesis does not print about its UR10 and LWR paths (Sec. 2.4, Tables 2.4-2.7):
fit on declared numbers, test on the rest.

The thesis prints each path's length or shape and some of its start, not its direction, plane or centre.
A :class:`Fit` names an experiment's unknowns, the candidate paths they span, and, declared before any
search, the printed t_f* that calibrate them (``targets``). :func:`search` runs the targets' methods with
the thesis' parameters (Table 2.5 / 2.7) on every candidate, ranks by the residual

    r = sqrt(mean_k ln²(t_f,k / t*_f,k))    over the targets k,

and refines the best (Nelder-Mead). The share of feasible candidates with every target within
:data:`labkit.report.compare.TOLERANCE` says how *flat* the search was (a target many setups match tests
little). Every other printed number is held out: the ``*-fit`` tasks' scenario rows mark the targets
``"fitted"`` (:mod:`labkit.report.compare`).

Example (a 4-direction family, PGV alone, a coarse Δs):
    >>> f = FITS["ur10-line"]
    >>> res = search(f, n=4, settings={"ds": 0.02, "grid": 50}, refine=False)
    >>> res["fit"], res["candidates"], res["targets"]
    ('ur10-line', 4, {'pgv': 0.9231, 'wpv': 0.7786})
"""
from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from labkit import methods, thesis
from labkit.ch2 import tasks as plan_tasks
from labkit.ch2.methods import readings
from labkit.ch2.plan import plan
from labkit.errors import LabkitError
from labkit.model.robot import LWR4_ROTOR, Robot, load, spec
from labkit.paths import from_spec

#: the settings the search scans with (the quick tables'), and those it refines and reports at
#: (the thesis' Δs = 0.001 and labkit's full TOPP grid)
SCAN = {"ds": 0.005, "grid": 200}
FULL = {"ds": 0.001, "grid": 1000}


def sphere(n: int) -> np.ndarray:
    """n unit vectors spread evenly over the sphere (Fibonacci lattice), (n, 3).

    Example:
        >>> d = sphere(50)
        >>> d.shape, bool(np.allclose(np.linalg.norm(d, axis=1), 1.0))
        ((50, 3), True)
    """
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    ph = math.pi * (1.0 + math.sqrt(5.0)) * i
    r = np.sqrt(1.0 - z * z)
    return np.c_[r * np.cos(ph), r * np.sin(ph), z]


def angles(d) -> tuple[float, float]:
    """(azimuth, elevation) [rad] of a direction: d = (cos el cos az, cos el sin az, sin el)."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    return float(math.atan2(d[1], d[0])), float(math.asin(max(-1.0, min(1.0, d[2]))))


def direction(az: float, el: float) -> np.ndarray:
    """The unit vector of :func:`angles`."""
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


def _r(v: float) -> float:
    return round(float(v), 6)


# -- the families: unknowns -> a path spec ------------------------------------------------------
def line_spec(p0, length: float, az: float, el: float) -> dict:
    """A line of ``length`` from ``p0`` along direction (az, el) (the two unknown angles)."""
    p0 = np.asarray(p0, float)
    return {"type": "line", "p0": [_r(v) for v in p0],
            "p1": [_r(v) for v in p0 + length * direction(az, el)]}


def xz_circle_spec(x0, radius: float, alpha: float, sense: float) -> dict:
    """A circle of ``radius`` in the xz-plane through ``x0``, centre x0 + R (cos α, 0, sin α); ``sense``: ±y normal."""
    x0 = np.asarray(x0, float)
    c = x0 + radius * np.array([math.cos(alpha), 0.0, math.sin(alpha)])
    return {"type": "circle", "center": [_r(v) for v in c], "normal": [0.0, float(sense), 0.0],
            "start": [_r(v) for v in x0]}


def ellipse_spec(x0, a: float, b: float, az: float, el: float, beta: float) -> dict:
    """An ellipse (semi-axes ``a`` ≥ ``b``) from ``x0`` at the end of its major axis: centre x0 − a u, u =
    direction(az, el), the plane's normal turned by ``beta`` about u (beta + π: the other sense)."""
    x0 = np.asarray(x0, float)
    u = direction(az, el)
    e1 = np.cross(u, [0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.cross(u, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    n = math.cos(beta) * e1 + math.sin(beta) * e2
    return {"type": "ellipse", "center": [_r(v) for v in x0 - a * u], "major_axis_dir": [_r(v) for v in u],
            "a": float(a), "b": float(b), "normal": [_r(v) for v in n]}


@dataclass(frozen=True)
class Fit:
    """One experiment's reconstruction: its task, unknowns, candidates (unknowns -> spec) and declared targets."""

    name: str
    robot: str
    task: str
    unknowns: str
    targets: tuple  #: methods whose printed t_f the fit matches (declared, never reported as reproduced)
    candidates: Callable  #: n -> list of unknowns (tuples)
    spec: Callable  #: unknowns -> path spec
    held_out: str  #: what the fit leaves to test
    gamma_mode: str = "matrix"  #: the reading of (2.17) of the targets' runs ((2.17) as written)
    #: reflected rotor inertia [kg·m²] on every active joint (RobotSpec.armature): the values the
    #: scan tries; more than one makes it an unknown, refined with the others
    armature: tuple = (0.0,)
    #: indices of unknowns that are discrete (a sense of traversal): scanned, never refined
    discrete: tuple = ()
    #: the joints (0-based) the rotor inertia is on; () = every joint
    rotor_joints: tuple = ()

    def thesis_tf(self) -> dict:
        tk = plan_tasks.get(self.robot, self.task)
        return {m: tk.thesis_tf[m] for m in self.targets}


def _sphere_angles(n: int) -> list:
    return [angles(d) for d in sphere(n)]


def _ur10_x0():
    return plan_tasks.get("ur10", "line").spec["p0"]


def _ellipse_candidates(n: int) -> list:
    return [(az, el, b) for az, el in _sphere_angles(max(1, n // 6)) for b in np.arange(6) * math.pi / 3]


#: the rotor inertias [kg·m²] the "-rotor" fits scan (reflected: gear ratio² × rotor inertia; a
#: harmonic drive of ratio 100-160 makes 1e-5..1e-4 kg·m² of rotor 0.1..2 kg·m² at the link)
ROTOR_GRID = (0.0, 0.05, 0.1, 0.2, 0.35, 0.5, 1.0)

_UL = thesis.UR10_PATHS["line_length"]
_UR = thesis.UR10_PATHS["circle_radius"]
_LW = thesis.LWR_PATHS
_EA, _EB = _LW["ellipse_axes"]

FITS = {f.name: f for f in (
    Fit("ur10-line", "ur10", "line", "the line's direction (azimuth, elevation) from x(0) = f(q0(a))",
        ("pgv", "wpv"), _sphere_angles, lambda u: line_spec(_ur10_x0(), _UL, *u),
        "ACC t_f from q0(a), (b), (c) (Tables 2.4-2.5), the quoted 23.9 % / 35.8 % and 8-9 %"),
    Fit("ur10-circle", "ur10", "circle", "the centre's angle α from x(0) in the xz-plane and the sense",
        ("pgv",), lambda n: [(2 * math.pi * k / max(1, n // 2), s) for s in (1.0, -1.0) for k in range(max(1, n // 2))],
        lambda u: xz_circle_spec(_ur10_x0(), _UR, *u),
        "WPV and ACC t_f (Table 2.5), the quoted 40 % / 33.7 %", discrete=(1,)),
    Fit("lwr4-line", "lwr4", "line", "the line's direction (azimuth, elevation) from the printed x0",
        ("pgv", "wpv"), _sphere_angles, lambda u: line_spec(_LW["line_x0"], _LW["line_length"], *u),
        "ACC t_f from q0(a), (b), (c) (Tables 2.6-2.7), ACC at 95 % (0.496 s), 22.6 % / 31.7 %"),
    Fit("lwr4-ellipse", "lwr4", "ellipse", "the major axis' direction from x0 (two angles) and the plane's "
        "turn about it", ("pgv", "wpv"), _ellipse_candidates, lambda u: ellipse_spec(_LW["ellipse_x0"], _EA, _EB, *u),
        "ACC t_f (Table 2.7), ACC at 95 % (1.081 s), the quoted 14.6 %"),
    # the same with a rotor inertia on every joint as a third unknown, calibrated on ACC as well
    Fit("ur10-line-rotor", "ur10", "line", "the line's direction and a reflected rotor inertia on every joint",
        ("pgv", "wpv", "acc"), lambda n: _sphere_angles(max(1, n // len(ROTOR_GRID))),
        lambda u: line_spec(_ur10_x0(), _UL, *u),
        "ACC t_f from q0(b), (c) (Table 2.4), the 8-9 %, and the whole circle (WPV, ACC)", armature=ROTOR_GRID),
    Fit("ur10-line-wrist", "ur10", "line", "the line's direction and a rotor inertia on the wrist joints 4-5",
        ("pgv", "wpv", "acc"), lambda n: _sphere_angles(max(1, n // len(ROTOR_GRID))),
        lambda u: line_spec(_ur10_x0(), _UL, *u),
        "as ur10-line-rotor", armature=ROTOR_GRID, rotor_joints=(3, 4)),
    Fit("lwr4-line-rotor", "lwr4", "line", "the line's direction and a reflected rotor inertia on every joint",
        ("pgv", "wpv", "acc"), lambda n: _sphere_angles(max(1, n // len(ROTOR_GRID))),
        lambda u: line_spec(_LW["line_x0"], _LW["line_length"], *u),
        "ACC t_f from q0(b), (c) (Table 2.6), ACC at 95 %, the ellipse (ACC)", armature=ROTOR_GRID),
    # the ellipse on the LWR with the line's rotor inertia (labkit.model.robot.LWR4_ROTOR, robot lwr4-rotor)
    Fit("lwr4-ellipse-rotor", "lwr4", "ellipse", "the major axis' direction from x0 (two angles) and the "
        "plane's turn about it, on lwr4-rotor", ("pgv", "wpv"), _ellipse_candidates,
        lambda u: ellipse_spec(_LW["ellipse_x0"], _EA, _EB, *u),
        "ACC t_f (Table 2.7), ACC at 95 % (1.081 s), the quoted 14.6 %", armature=(LWR4_ROTOR,)),
)}


@functools.lru_cache(maxsize=None)  # one model per value, kept for the search's many plans
def robot_with_armature(name: str, armature: float, joints: tuple = ()):
    """The robot ``name`` with ``armature`` [kg·m²] added to M's diagonal at ``joints`` (0-based; (): every joint)."""
    if armature == 0.0:
        return load(name)
    n = load(name).dof
    arm = tuple(float(armature) if (i in joints or not joints) else 0.0 for i in range(n))
    return Robot(dataclasses.replace(spec(name), armature=arm))


def run_tf(fit: Fit, spec: dict, method: str, settings: dict, q0=None, armature: float = 0.0,
           **kw) -> Optional[float]:
    """t_f of ``method`` (the fit task's thesis parameters) on the path ``spec``, or None where the plan fails."""
    tk = plan_tasks.get(fit.robot, fit.task)
    rob = robot_with_armature(fit.robot, armature, fit.rotor_joints)
    params = dict(tk.params.get(method, {}), **kw)
    if "gamma" in methods.get(method).param_names():
        params.setdefault("gamma_mode", fit.gamma_mode)
    try:
        return plan(rob, None, method, path=from_spec(spec), q0=tk.q0 if q0 is None else q0,
                    velocity_limits=tk.velocity_limits, fast=True, **params, **settings).tf
    except LabkitError:
        return None


def residual(tfs: dict, theirs: dict) -> float:
    """sqrt(mean ln²(ours/theirs)) over the targets; inf where a target's plan failed.

    Example:
        >>> round(residual({"pgv": 1.1}, {"pgv": 1.0}), 4)
        0.0953
    """
    if any(tfs.get(m) is None for m in theirs):
        return math.inf
    return math.sqrt(sum(math.log(tfs[m] / t) ** 2 for m, t in theirs.items()) / len(theirs))


def search(fit: Fit, n: int = 400, settings: Optional[dict] = None, refine: bool = True) -> dict:
    """Scan ``n`` candidates of ``fit``, rank by :func:`residual`, refine the best at :data:`FULL`; how flat."""
    from labkit.report.compare import TOLERANCE
    from labkit.scenarios import steps

    st = dict(settings or SCAN)
    theirs = fit.thesis_tf()
    rows = []
    grid = [(tuple(u), a) for a in fit.armature for u in fit.candidates(n)]
    for u, arm in steps(grid, "candidates"):
        spec = fit.spec(u)
        tfs = {}
        for m in fit.targets:
            tfs[m] = run_tf(fit, spec, m, st, armature=arm)
            if tfs[m] is None:
                break  # the first failure rules the candidate out
        rows.append({"unknowns": [float(v) for v in u], "armature": arm, "tf": tfs,
                     "residual": residual(tfs, theirs)})
    ok = [r for r in rows if math.isfinite(r["residual"])]
    within = [r for r in ok if all(abs(r["tf"][m] / t - 1) <= TOLERANCE for m, t in theirs.items())]
    out = {"fit": fit.name, "unknowns": fit.unknowns, "targets": theirs, "candidates": len(rows),
           "feasible": len(ok), "within_tolerance": len(within), "settings": st,
           "within": [{k: r[k] for k in ("unknowns", "armature", "tf")} for r in within],
           "best_scan": min(ok, key=lambda r: r["residual"]) if ok else None}
    if refine and ok:
        from scipy.optimize import minimize

        best = out["best_scan"]
        free = [i for i in range(len(best["unknowns"])) if i not in fit.discrete]
        with_arm = len(fit.armature) > 1

        def unpack(x):
            u = list(best["unknowns"])
            for i, v in zip(free, x):
                u[i] = float(v)
            return u, (max(0.0, float(x[-1])) if with_arm else best["armature"])

        def cost(x):
            u, arm = unpack(x)
            spec = fit.spec(u)
            return residual({m: run_tf(fit, spec, m, FULL, armature=arm) for m in fit.targets}, theirs)

        x0 = [best["unknowns"][i] for i in free] + ([best["armature"]] if with_arm else [])
        res = minimize(cost, x0, method="Nelder-Mead", options={"xatol": 1e-3, "fatol": 1e-4, "maxfev": 80})
        u, arm = unpack(res.x)
        spec = fit.spec(u)
        tfs = {m: run_tf(fit, spec, m, FULL, armature=arm) for m in fit.targets}
        out["best"] = {"unknowns": u, "armature": arm, "spec": spec, "tf": tfs, "residual": residual(tfs, theirs),
                       "evaluations": int(res.nfev)}
    return out


def held_out(fit: Fit, spec: dict, settings: Optional[dict] = None, armature: float = 0.0) -> list[dict]:
    """Every method's t_f on the reconstructed path (both (2.17) readings where it has Q_γ): the held-out numbers."""
    st = dict(settings or FULL)
    tk = plan_tasks.get(fit.robot, fit.task)
    return [{"method": m.name, "reading": mode, "tf": run_tf(fit, spec, m.name, st, armature=armature,
                                                             **({} if mode is None else {"gamma_mode": mode})),
             "thesis_tf": tk.thesis_tf.get(m.name), "target": m.name in fit.targets and mode in (None, fit.gamma_mode)}
            for m in methods.of_chapter(2) for mode in readings(m)]


def main(argv=None) -> int:
    """``python -m labkit.study.reconstruct NAME [N]``: the search of one fit, as JSON."""
    import json
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] not in FITS:
        print(f"give a fit: {', '.join(FITS)} (and optionally the number of candidates)", file=sys.stderr)
        return 2
    try:
        n = int(args[1]) if len(args) > 1 else 400
    except ValueError:
        print(f"the number of candidates must be an integer, not {args[1]!r}", file=sys.stderr)
        return 2
    fit = FITS[args[0]]
    res = search(fit, n=n)
    if res.get("best"):
        res["held_out"] = held_out(fit, res["best"]["spec"], armature=res["best"]["armature"])
    # how much the held-out numbers vary over every candidate that met the targets (a flat search
    # leaves them free)
    others = [m for m in ("pgv", "wpv", "acc") if m not in fit.targets]
    res["held_out_spread"] = [dict(w, held_out={m: run_tf(fit, fit.spec(w["unknowns"]), m, SCAN, armature=w["armature"])
                                                for m in others}) for w in res["within"]]
    print(json.dumps(res, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
