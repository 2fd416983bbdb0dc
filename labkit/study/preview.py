"""Where fixed preview windows fail: MBP and MBPD at several fixed T and D, and A-MBPD (ex10), on many random
lines and starts of each Ch. 3 robot (issue 23; ``labkit study-preview``). :func:`random_tasks` draws from
one seed:

* planar3r-hs: q0 uniform in [−π, π]³ (σ_min(J(q0)) ≥ 0.2), a direction on the circle, a length in
  [0.8, 1.4] m (the long line is 1.17 m) within 0.3 m < ‖x‖ < 2.8 m, the long task's bang-bang law;
* ur10, lwr4: the registered start perturbed by N(0, 0.3² rad²) per joint and settled under the studied
  implementation's MTND (:func:`labkit.ch3.research.settle_start`, 5 s), a direction on the sphere, a
  length in [0.2, 0.4] m, the registered trapezoid v_max = a_max = 0.2.

Every setting of :func:`settings` runs on every line (model plant, the task's gains and T_s). Per run:
*stable* (no divergence, no singular task matrix), *late growth* (peak ‖τ‖ of the second half over the
first above :data:`LATE`, :mod:`labkit.ch3.research`'s "no late peak" threshold), peak ‖τ‖, final ‖q̇‖,
max task error. Per setting (:func:`table`): shares late or unstable, medians over the stable runs, the
lines where it is unstable while a fixed setting is stable, and its peak over the line's best fixed peak
(chosen after the fact), A-MBPD's yardstick. ``--rollout`` adds the rollout over the settings and A-MBPD
(:mod:`labkit.ch3.rollout`, (A.7)), reusing the line's runs as its first decision's.

Example:
    >>> rows = run_study(robots=("planar3r-hs",), lines={"planar3r-hs": 1}, seed=3, methods_only=("mbp",))
    >>> sorted(rows[0])[:4]
    ['final_qd', 'late', 'line', 'max_error']
"""
from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Optional

import numpy as np

from labkit.ch3 import tasks as TT
from labkit.ch3.metrics import norms, peak_ratio, task_error
from labkit.ch3.research import NO_PEAK, settle_start
from labkit.errors import DivergenceError, SingularityError
from labkit.model.robot import load

ROBOTS = ("planar3r-hs", "ur10", "lwr4")
#: the issue's sizes: at least 200 random 3R lines and 50 on each of the UR10 and the LWR
LINES = {"planar3r-hs": 200, "ur10": 50, "lwr4": 50}
#: ``--quick``: a few lines per robot (the tests)
QUICK_LINES = {"planar3r-hs": 4, "ur10": 2, "lwr4": 2}
#: late torque growth: peak ‖τ‖ of the second half over the first above this (research.NO_PEAK)
LATE = NO_PEAK
#: A-MBPD is "much worse" than the best fixed setting of a line when its peak ‖τ‖ exceeds this multiple
MUCH_WORSE = 1.5
ADAPTIVE = "ambpd"
#: the rollout over the fixed settings and A-MBPD (A.7): not a fixed setting either
ROLLOUT = "rollout"
#: the failures that make a run unstable: the setting's own numerical failure
NUMERICAL = (SingularityError, DivergenceError)


@dataclasses.dataclass(frozen=True)
class Setting:
    """One method with fixed parameters: ``label`` for the table, the record ``method``, ``params``."""

    label: str
    method: str
    params: dict

    def on(self, task):
        """``task`` with this setting's values as its [method.NAME] table: every record parameter."""
        own = {**task.method.get(self.method, {}), **self.params}
        return dataclasses.replace(task, method={**task.method, self.method: own})


def _base_task(robot: str):
    return TT.get(robot, {"planar3r-hs": "long", "ur10": "half-circle", "lwr4": "line"}[robot])


def settings(robot: str, damping: Optional[float] = None, rollout: bool = False) -> list[Setting]:
    """MBP and MBPD at three windows (MBPD with the task's D, and D/4 at the middle one) and A-MBPD on ``robot``,
    the windows spanning docs/results.md's good intervals; ``damping``: D for a robot outside :data:`ROBOTS`;
    ``rollout``: the rollout over these last (:mod:`labkit.ch3.rollout`, (A.7))."""
    if damping is None:
        damping = _base_task(robot).method_params("mbpd").get("damping", 10.0)
    d = float(damping)
    Ts = (0.02, 0.1, 0.5) if robot == "planar3r-hs" else (0.01, 0.05, 0.2)
    Td = (0.01, 0.05, 0.2)
    out = [Setting(f"MBP T={T:g}", "mbp", {"preview": T}) for T in Ts]
    out += [Setting(f"MBPD T={T:g} D={d:g}", "mbpd", {"preview": T, "damping": d}) for T in Td]
    out.append(Setting(f"MBPD T={Td[1]:g} D={d / 4:g}", "mbpd", {"preview": Td[1], "damping": d / 4}))
    out.append(Setting(f"A-MBPD D={d:g}", ADAPTIVE, {"damping": d}))
    if rollout:
        out.append(Setting("Rollout", ROLLOUT, {}))
    return out


def _line_3r(robot, base, rng):
    while True:
        q0 = rng.uniform(-math.pi, math.pi, robot.dof)
        u = rng.normal(size=2)
        u /= np.linalg.norm(u)
        L = rng.uniform(0.8, 1.4)
        x0 = robot.fk(q0)
        inside = all(0.3 < np.linalg.norm(x0 + s * L * u) < 2.8 for s in np.linspace(0.0, 1.0, 21))
        if inside and np.linalg.svd(robot.J(q0), compute_uv=False)[-1] >= 0.2:
            spec = {"type": "line", "p0": x0.tolist(), "p1": (x0 + L * u).tolist()}
            return dataclasses.replace(base, spec=spec, q0=tuple(float(v) for v in q0))


def _line_3d(robot, base, rng, impl="solutions"):
    q_reg = np.asarray(base.q0, float)
    lo, hi = robot.q_min + 0.1, robot.q_max - 0.1
    while True:
        guess = np.clip(q_reg + rng.normal(scale=0.3, size=robot.dof), lo, hi)
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        L = rng.uniform(0.2, 0.4)
        try:
            q0, v_end, _ = settle_start(robot.name, guess, seconds=5.0, impl=impl)
        except NUMERICAL:  # another draw; a step not written or no reference would fail every draw alike
            continue
        if v_end > 1e-2 or not np.all((q0 > robot.q_min) & (q0 < robot.q_max)):
            continue  # not at rest after 5 s, or settled outside the joint range: draw again
        x0 = robot.fk(q0)
        spec = {"type": "line", "p0": x0.tolist(), "p1": (x0 + L * u).tolist()}
        return dataclasses.replace(base, spec=spec, q0=tuple(float(v) for v in q0),
                                   timing={"law": "trapezoid", "v_max": 0.2, "a_max": 0.2},
                                   title=f"random line {L:.2f} m")


def random_tasks(robot: str, count: int, seed: int, impl: str = "solutions") -> list:
    """``count`` random lines of ``robot``, the same for a seed (and MTND: ``impl`` settles UR10 and LWR starts)."""
    r, base = load(robot), _base_task(robot)
    rng = np.random.default_rng([int(seed), ROBOTS.index(robot)])
    if robot == "planar3r-hs":
        return [_line_3r(r, base, rng) for _ in range(count)]
    return [_line_3d(r, base, rng, impl) for _ in range(count)]


def run_one(robot, task, s: Setting, impl: str = "solutions", keep: Optional[dict] = None) -> dict:
    """One run of setting ``s`` with ``impl``: the study's numbers; only numerical failures (:data:`NUMERICAL`) are
    unstable, other errors (an unwritten step, a bad input) are raised; ``keep`` gets the τ rows a rollout reuses."""
    from labkit.ch3.loop import simulate  # looked up at each call (tests replace it)

    task = s.on(task)
    extra = {"rollout_start": keep} if s.method == ROLLOUT else {}
    try:
        run = simulate(robot, task, s.method, impl=impl, plant="model", compiled=True, **extra)  # built once
    except NUMERICAL as e:  # a singular task matrix, or a divergence at the first sample
        if keep is not None:
            keep[s.label] = None
        return {"stable": False, "late": True, "peak_tau": math.inf, "final_qd": math.inf,
                "max_error": math.inf, "why": type(e).__name__}
    ok = run.ok
    if keep is not None:
        keep[s.label] = run.tau if ok else None
    return {"stable": ok, "late": (not ok) or peak_ratio(run.t, run.tau) > LATE,
            "peak_tau": float(norms(run.tau).max()) if ok else math.inf,
            "final_qd": float(norms(run.qd)[-1]) if ok else math.inf,
            "max_error": float(task_error(run.x, run.x_d).max()) if ok else math.inf,
            "why": "" if ok else "diverged"}


def run_study(robots=ROBOTS, lines: Optional[dict] = None, seed: int = 0,
              progress: Optional[Callable[[str, int, int], None]] = None, methods_only=None,
              impl: str = "solutions", rollout: bool = False) -> list[dict]:
    """One dict per run of every setting on every random line of every robot; ``lines``: robot -> count (:data:`LINES`);
    ``methods_only``: only those; ``rollout``: (A.7) last on each line, reusing its runs."""
    lines = dict(LINES if lines is None else lines)
    rows = []
    for robot in robots:
        r = load(robot)
        todo = [s for s in settings(robot, rollout=rollout) if methods_only is None or s.method in methods_only]
        tasks = random_tasks(robot, int(lines.get(robot, 0)), seed, impl)
        for i, task in enumerate(tasks):
            keep: dict = {}  # the line's motions: a rollout (last) takes them as its first decision's
            rows += [{"robot": robot, "line": i, "setting": s.label, "method": s.method,
                      **run_one(r, task, s, impl, keep if rollout else None)} for s in todo]
            if progress is not None:
                progress(robot, i + 1, len(tasks))
    return rows


def _median(v) -> float:
    v = [x for x in v if math.isfinite(x)]
    return float(np.median(v)) if v else math.nan


def table(rows: list[dict]) -> list[dict]:
    """Per robot and setting: runs, late and unstable shares, medians over stable runs (peak ‖τ‖, final ‖q̇‖, max
    error), ``best_fixed`` (lowest late share, then median peak), ``unstable_where_fixed_stable``, the peak over each
    line's best fixed peak (median, max, lines above :data:`MUCH_WORSE`), ``peak_over_setting_*`` over the best's."""
    out = []
    for robot in dict.fromkeys(r["robot"] for r in rows):
        rr = [r for r in rows if r["robot"] == robot]
        by_line: dict = {}
        for r in rr:
            by_line.setdefault(r["line"], {})[r["setting"]] = r
        # the lowest peak of the stable fixed runs of each line (None: none stable), chosen after the
        # fact: the yardstick of A-MBPD, and of each fixed setting for comparison (≥ 1 where it is the best)
        best = {k: min((r["peak_tau"] for r in line.values() if r["method"] not in (ADAPTIVE, ROLLOUT) and r["stable"]), default=None)
                for k, line in by_line.items()}
        summary = []
        for lab in dict.fromkeys(r["setting"] for r in rr):
            runs = [r for r in rr if r["setting"] == lab]
            stable = [r for r in runs if r["stable"]]
            mine = [(by_line[k][lab], b) for k, b in best.items() if b is not None]
            rel = [r["peak_tau"] / b for r, b in mine if r["stable"]]
            summary.append({"robot": robot, "setting": lab, "method": runs[0]["method"], "runs": len(runs),
                            "late_share": sum(r["late"] for r in runs) / len(runs),
                            "unstable_share": 1.0 - len(stable) / len(runs),
                            **{f"median_{k}": _median([r[k] for r in stable]) for k in ("peak_tau", "final_qd", "max_error")},
                            "best_fixed": False, "unstable_where_fixed_stable": sum(not r["stable"] for r, _ in mine),
                            "peak_over_best_median": _median(rel), "peak_over_best_max": max(rel) if rel else math.nan,
                            "much_worse_lines": sum(x > MUCH_WORSE for x in rel)})
        fixed = [s for s in summary if s["method"] not in (ADAPTIVE, ROLLOUT)]
        if fixed:
            top = min(fixed, key=lambda s: (s["late_share"], s["median_peak_tau"]))
            top["best_fixed"] = True
            # the other reading of "the best fixed setting chosen after the fact": the one setting
            # the study finds best, compared line by line (lines where it is stable)
            for s in summary:
                rel = [line[s["setting"]]["peak_tau"] / line[top["setting"]]["peak_tau"] for line in by_line.values()
                       if line[top["setting"]]["stable"] and line[s["setting"]]["stable"]]
                s.update({"peak_over_setting_median": _median(rel),
                          "peak_over_setting_max": max(rel) if rel else math.nan,
                          "much_worse_lines_setting": sum(x > MUCH_WORSE for x in rel)})
        out += summary
    return out


def study(robots=ROBOTS, lines: Optional[dict] = None, seed: int = 0, progress=None, impl: str = "solutions",
          rollout: bool = False) -> dict:
    """:func:`run_study` and :func:`table` with the wall time, what the command prints (``rollout``: (A.7) row)."""
    t0 = time.perf_counter()
    rows = run_study(robots, lines, seed, progress, impl=impl, rollout=rollout)
    return {"seed": seed, "lines": {r: int((lines or LINES).get(r, 0)) for r in robots},
            "late_threshold": LATE, "much_worse": MUCH_WORSE, "table": table(rows), "runs": rows,
            "seconds": time.perf_counter() - t0}
