"""Reconstructing what the thesis leaves out of Tables 3.1-3.3 (q0, where the path lies): fit on one
number, test on the rest. Its text fixes all but one unknown per experiment; one printed number,
declared before any search (:data:`FITS`: MBPD's mean ‖τ‖, which measures the setup's gravity load,
not the method), is the calibration target, every other one is held out (``labkit.report.compare``,
row key ``"fitted"``). Each fit says how flat its search was (:func:`search`); q0 at every candidate
is where the IK solution nearest labkit's q0 settles under MTND (:func:`labkit.ch3.research.settle_start`).
``python -m labkit.ch3.reconstruct`` recomputes the registered variants (``--write``: their task files).

Example:
    >>> FITS["table-3.1"].target, FITS["table-3.1"].variant
    (('mbpd', 'mean_tau_norm'), 'half-circle-fit')
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

#: a held-out or target number "matches" within this (labkit.report.compare.TOLERANCE)
MATCH = 0.05
#: the plant on which :func:`search` asks whether the target implies the others (every method completes)
IMPLIED_PLANT = "model"
#: the plant the thesis' Ch. 3 UR10 and LWR numbers come from (V-REP's static mode: labkit.thesis.CH3_PLANTS)
THESIS_PLANT = "kinematic"


@dataclass(frozen=True)
class Fit:
    """One reconstruction: the task, the one unknown its ``constraints`` leave, the grid, the declared target."""

    experiment: str  #: the scenario, e.g. "table-3.1"
    robot: str
    task: str  #: labkit's own task of the experiment
    variant: str  #: the registered task of the reconstruction
    unknown: str  #: what is searched, in words
    unit: str
    grid: tuple  #: the values searched (full run)
    own: float  #: the unknown's value in labkit's own setup (ties go to the nearest)
    constraints: str  #: what the thesis' text fixes, in words
    build: Callable  #: value -> (q0, path spec) of the setup
    target: tuple = ("mbpd", "mean_tau_norm")

    def thesis_target(self) -> float:
        m, q = self.target
        return float(self.base().thesis[q][m])

    def base(self):
        from labkit.ch3 import tasks as TT

        return TT.get(self.robot, self.task)

    def task_at(self, value: float, name: Optional[str] = None):
        """The TrackTask of the setup at ``value`` (named ``name``, default the variant's)."""
        q0, spec = self.build(float(value))
        return dataclasses.replace(self.base(), name=name or self.variant, q0=tuple(float(v) for v in q0),
                                   spec=spec, default=False)


def _settled(robot: str, q_near, x0):
    """q0 at the point x0: the IK solution nearest ``q_near``, settled under MTND."""
    from labkit.ch2.collocation.nlp import ik_closest
    from labkit.ch3.research import settle_start
    from labkit.model.robot import load

    r = load(robot)
    q, _, _ = settle_start(robot, ik_closest(r, q_near, np.asarray(x0, float)))
    return np.asarray(q, float), r.fk(q)


def _ur10_half_circle(z: float):
    """The R = 0.6 m half circle about the base axis at height z, from labkit's start azimuth (gravity is symmetric)."""
    from labkit.ch3 import tasks as TT
    from labkit.model.robot import load

    x_own = load("ur10").fk(np.array(TT.Q0_UR10))
    az = math.atan2(x_own[1], x_own[0])
    R = 0.6
    q0, x0 = _settled("ur10", TT.Q0_UR10, [R * math.cos(az), R * math.sin(az), z])
    centre = [0.0, 0.0, float(x0[2])]
    return q0, {"type": "arc", "center": centre, "start": x0.tolist(), "angle": math.pi,
                "normal": [0.0, 0.0, 1.0]}


def _lwr_at_height(task: str):
    """labkit's own LWR path (line or circle) moved to start at (−0.4, 0.25, z), z the unknown (Ch. 2's x0)."""
    def build(z: float):
        from labkit import thesis
        from labkit.ch3 import tasks as TT
        from labkit.tasks import translate_spec

        base = TT.get("lwr4", task)
        x, y, _ = thesis.LWR_PATHS["line_x0"]
        q0, x0 = _settled("lwr4", TT.Q0_LWR, [x, y, z])
        start = np.asarray(base.path().x(0.0), float)
        return q0, translate_spec(base.spec, x0 - start)
    return build


_HEIGHTS_LWR = tuple(round(z, 3) for z in np.arange(0.0, 0.651, 0.05))

#: the reconstructions, by scenario; the target of each is declared here, before any search
FITS = {
    "table-3.1": Fit(
        experiment="table-3.1", robot="ur10", task="half-circle", variant="half-circle-fit",
        unknown="height z of the half circle's plane", unit="m",
        grid=tuple(round(z, 3) for z in np.arange(-0.2, 1.151, 0.1)), own=0.9974,
        constraints="R = 0.6 m, 1.885 m in 10.4 s (Sec. 3.5); the torque norms 'almost constant along the "
                    "path' (Fig. 3.8) and mean ≈ peak (Table 3.1) ask for a constant gravity load: a "
                    "horizontal half circle about the base axis; Kp = 300, Kd = 50 (the LWR's, none printed)",
        build=_ur10_half_circle),
    "table-3.2": Fit(
        experiment="table-3.2", robot="lwr4", task="line", variant="line-fit",
        unknown="height z of the line's start (−0.4, 0.25, z)", unit="m", grid=_HEIGHTS_LWR, own=0.3003,
        constraints="0.5 m in 3.5 s (Sec. 3.5); 'the same positional Cartesian tasks' as the experiments, "
                    "whose LWR line starts at x0 = (−0.4, 0.25, 0.3) in Ch. 2: (x0, y0) kept, the height "
                    "searched; labkit's horizontal direction −y kept",
        build=_lwr_at_height("line")),
    "table-3.3": Fit(
        experiment="table-3.3", robot="lwr4", task="circle", variant="circle-fit",
        unknown="height z of the circle's start (−0.4, 0.25, z)", unit="m", grid=_HEIGHTS_LWR, own=0.3003,
        constraints="R = 0.2 m, 1.256 m in 7.28 s (Sec. 3.5); start (x0, y0) as the line's; labkit's "
                    "horizontal plane and centre direction (45°) kept, the height searched",
        build=_lwr_at_height("circle")),
}


def target_value(fit: Fit, value: float, plant: str = THESIS_PLANT) -> float:
    """Our value of the calibration target for the setup at ``value`` (nan where the run fails)."""
    return values_at(fit, value, (fit.target[0],), plant)[fit.target[0]]


def values_at(fit: Fit, value: float, methods, plant: str = THESIS_PLANT) -> dict:
    """The target's quantity under each of ``methods`` for the setup at ``value`` (nan where a run fails or stops)."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.metrics import summary
    from labkit.errors import LabkitError

    tk, out = fit.task_at(value), {}
    for m in methods:
        try:
            s = summary(simulate(fit.robot, tk, m, plant=plant))
        except LabkitError:
            out[m] = math.nan
            continue
        out[m] = float(s[fit.target[1]]) if s["completed"] else math.nan
    return out


def search(fit: Fit, quick: bool = False, progress=None) -> dict:
    """The unknown of ``fit`` that matches its target: the grid (every second value with ``quick``),
    then a bounded scalar search of |ours/thesis − 1| around the best match nearest labkit's value.
    Returns value, ours, thesis, residual and the flatness (the grid's target values, the share and
    interval within :data:`MATCH`, the range, and the other methods' ``implied`` values)."""
    from scipy.optimize import minimize_scalar

    from labkit.ch3.methods import names

    th = fit.thesis_target()
    grid = list(fit.grid[::2] if quick else fit.grid)
    every, vals = [], []
    for i, z in enumerate(grid):
        vals.append(target_value(fit, z))
        # every method on the grid, on the plant where all of them complete: does the target imply them?
        every.append(values_at(fit, z, names(), IMPLIED_PLANT))
        if progress is not None:
            progress(i, len(grid))
    vals = np.array(vals)
    gap = np.abs(vals / th - 1.0)
    gap[~np.isfinite(gap)] = np.inf
    # the best grid values, ties (all within MATCH) going to the one nearest labkit's own setup
    ok = np.flatnonzero(gap <= MATCH)
    best = (int(ok[np.argmin(np.abs(np.asarray(grid)[ok] - fit.own))]) if ok.size else int(np.argmin(gap)))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    cache: dict = {}

    def cost(z):
        if z not in cache:
            cache[z] = target_value(fit, z)
        v = cache[z]
        return abs(v / th - 1.0) if math.isfinite(v) else 1e3

    r = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 2e-3 if quick else 5e-4})
    z = float(r.x) if cost(float(r.x)) <= gap[best] else float(grid[best])
    ours = cache.get(z, vals[best] if z == grid[best] else target_value(fit, z))
    within = [g for g, v in zip(grid, gap) if v <= MATCH]
    finite = vals[np.isfinite(vals)]
    return {"value": z, "ours": float(ours), "thesis": th, "residual": float(ours / th - 1.0),
            "evaluations": len(grid) + len(cache),
            "flatness": {"grid": [float(g) for g in grid], "target": [float(v) for v in vals],
                         "share_within": len(within) / len(grid),
                         "range": [float(finite.min()), float(finite.max())] if finite.size else None,
                         "within": [float(min(within)), float(max(within))] if within else None,
                         "implied": _implied(fit, every)}}


def _implied(fit: Fit, every: list) -> dict:
    """Per other method, the range over the grid of its value over the target method's (runs that
    completed): a narrow range means the target implies that held-out number, which then tests little."""
    t = fit.target[0]
    out = {}
    for m in every[0]:
        if m == t:
            continue
        r = [e[m] / e[t] for e in every if math.isfinite(e[m]) and math.isfinite(e[t]) and e[t] > 0]
        out[m] = {"min": float(min(r)), "max": float(max(r)), "completed": len(r), "of": len(every)} if r else None
    return out


def implied_text(fit: Fit, res: dict) -> str:
    """One sentence: how far the target implies each held-out value of the same quantity."""
    imp, (t, q) = res["flatness"]["implied"], fit.target
    parts = []
    for m, v in imp.items():
        if v is None:
            parts.append(f"{m.upper()} completes nowhere")
            continue
        spread = max(abs(v["min"] - 1), abs(v["max"] - 1))
        parts.append(f"{m.upper()} {v['min']:.3f}-{v['max']:.3f}"
                     + ("" if v["completed"] == v["of"] else f" ({v['completed']} of {v['of']} complete)")
                     + (" (implied)" if spread <= 0.01 else ""))
    return (f"over the grid ({IMPLIED_PLANT} plant), each held-out {q} over {t.upper()}'s: " + ", ".join(parts)
            + "; 'implied' (within 1 % everywhere) numbers confirm the setup's load more than they test it")


def flatness_text(fit: Fit, res: dict) -> str:
    """One sentence: how flat the search was."""
    f, (m, q) = res["flatness"], fit.target
    share = f"{f['share_within']:.0%} of the {len(f['grid'])} grid values"
    span = (f"{fit.unknown} ∈ [{f['within'][0]:g}, {f['within'][1]:g}] {fit.unit}" if f["within"]
            else "none of them")
    rng = f"{f['range'][0]:.1f}-{f['range'][1]:.1f}" if f["range"] else "no completed run"
    return (f"search over {fit.unknown} ∈ [{f['grid'][0]:g}, {f['grid'][-1]:g}] {fit.unit}: our {m.upper()} "
            f"{q} ranges {rng} against the thesis' {res['thesis']:g}; {share} are within {MATCH:.0%} "
            f"({span}), so the target {'pins the unknown down' if f['share_within'] <= 0.25 else 'is flat: it tests little'}")


# -- the registered variants and their task files ------------------------------------------------
def task_file_text(fit: Fit, res: dict) -> str:
    """The TOML task file of the fitted setup (examples/ch3_*_fit.toml), values written as dump_task_file's."""
    from labkit.paths.taskfile import toml_value as _toml_value

    tk = fit.task_at(res["value"])
    lines = [f"# {fit.experiment}: the setup reconstructed by fitting {fit.unknown} to the thesis' "
             f"{fit.target[0].upper()} {fit.target[1]}",
             f"# = {res['thesis']:g} (ours {res['ours']:.2f}, residual {100 * res['residual']:+.2f} %; "
             f"labkit reproduce {fit.experiment} shows the held-out numbers). The thesis' plant: V-REP's",
             f"# static mode, i.e. labkit track --task-file THIS --method all --plant {THESIS_PLANT}",
             "# Recomputed by: python -m labkit.ch3.reconstruct --write",
             "[robot]", f'name = "{fit.robot}"', f"q0 = {_toml_value([float(v) for v in tk.q0])}", "",
             f"[path]                      # {fit.unknown} = {res['value']:.4f} {fit.unit}"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in tk.spec.items()]
    lines += ["", "[timing]"] + [f"{k} = {_toml_value(v)}" for k, v in tk.timing.items()]
    lines += ["", "[controller]"] + [f"{k} = {_toml_value(float(v))}" for k, v in tk.controller.items()]
    shared = {k: v for k, v in tk.method.items() if not isinstance(v, dict)}
    lines += ["", "[method]", 'name = "mbpd"'] + [f"{k} = {_toml_value(float(v))}" for k, v in shared.items()]
    for m, tab in tk.method.items():
        if isinstance(tab, dict):
            lines += ["", f"[method.{m}]"] + [f"{k} = {_toml_value(float(v))}" for k, v in tab.items()]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":  # recompute the fits; print the registered values and write the task files
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    for name, fit in FITS.items():
        res = search(fit)
        tk = fit.task_at(res["value"])
        print(f"{name}: {fit.unknown} = {res['value']:.4f} {fit.unit}, residual {100 * res['residual']:+.3f} %")
        print(f"  q0 = {tuple(round(v, 6) for v in tk.q0)}")
        print(f"  spec = {tk.spec}")
        print("  " + flatness_text(fit, res))
        if "--write" in sys.argv:  # the generator's purpose is to replace them
            from labkit import outputs

            with outputs.allow_overwrite(True):
                outputs.write_text(root / "examples" / f"ch3_{fit.robot}_{fit.variant.replace('-', '_')}.toml",
                                   task_file_text(fit, res))
