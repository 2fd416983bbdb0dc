"""The class challenge (``labkit grade --challenge``, docs/grading.md "The class challenge"): a
student's joint-path method (``challenge.py``, :mod:`labkit.ch2.challenge`) on paths drawn per
run, timed by TOPP under the bounds (2.4)-(2.8), played on the PyBullet plant under Table 2.8's
controller, ranked by the fastest feasible motion.

The child integrates the joint path (driver ``labkit:challenge``) and returns the samples only;
:func:`judge` makes every check that scores, in the parent. A feasible path scores the
baseline's t_f (PGV at δ = 0, (2.11)) over the student's; the paths are the instructor's TOML
(:func:`load_config`).

Example:
    >>> cfg = load_config()
    >>> cfg.paths_per_run >= 1, {f["shape"] for f in cfg.families} <= set(SHAPES)
    (True, True)
"""
from __future__ import annotations

import hashlib
import math
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from labkit.errors import InputError, LabkitError
from labkit.grading.inputs import seeded, unit

#: the instructor's challenge file shipped with labkit
DEFAULT_FILE = Path(__file__).with_name("challenge.toml")
#: the call the child runs: labkit's integrator around the submission's challenge.py
DRIVER = "labkit:challenge"
#: what the child imports before the first path: the driver's modules (labkit.ch2.challenge
#: integrates with numpy and the robot model only; the steps' scipy.linalg is not needed here)
CHILD_WARM = ("numpy", "labkit.errors", "labkit.model.robot", "labkit.ch2.challenge")
#: draws tried per path before a family is given up (the baseline must run each path feasibly)
MAX_DRAWS = 16
SHAPES = ("line", "circle")
_FRACTION = (float, lambda v: 0.05 <= v <= 1.0, "a fraction in [0.05, 1] of the robot's bound")
_POSITIVE = (float, lambda v: math.isfinite(v) and v > 0, "a number > 0")
#: every key of the file: (type, the values it may take, what they are)
_KEYS = {"paths_per_run": (int, lambda v: 1 <= v <= 20, "an integer in [1, 20]"),
         "points_per_path": (int, lambda v: 0 <= v <= 100, "an integer in [0, 100]"),
         "ds": (float, lambda v: 1e-4 <= v <= 0.01, "a number in [0.0001, 0.01] (the thesis' is 0.001)"),
         "grid": (int, lambda v: 50 <= v <= 2000, "an integer in [50, 2000]"),
         "tau_scale": _FRACTION, "qd_scale": _FRACTION, "controller": (str, None, ""), "mismatch": (str, None, ""),
         "max_path_error": _POSITIVE, "min_singular_value": _POSITIVE, "timeout": _POSITIVE}


@dataclass(frozen=True)
class Config:
    paths_per_run: int
    points_per_path: int
    ds: float
    grid: int
    tau_scale: float
    qd_scale: float
    controller: str
    mismatch: str
    max_path_error: float
    min_singular_value: float
    timeout: float
    families: tuple
    digest: str  # of the file's text: the practice data say which file they were made for
    source: str = ""


def load_config(path=None) -> Config:
    """The challenge TOML at ``path`` (default :data:`DEFAULT_FILE`), checked: an InputError names
    the file, the key and what it must be."""
    from labkit.ch2.execute import controller_name
    from labkit.model.robot import load

    p = Path(path) if path is not None else DEFAULT_FILE
    try:
        text = p.read_text()
        data = tomllib.loads(text)
    except OSError as e:
        raise InputError(f"--challenge-file {p}: cannot be read ({e.strerror or e}); give the challenge TOML file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"--challenge-file {p}: not a TOML file ({e}); start from labkit's own "
                         f"(labkit/grading/challenge.toml)") from None

    def bad(key, what):
        return InputError(f"{p.name}: {key} = {data.get(key)!r}: expected {what}")

    vals = {}
    for key, (typ, _, _) in _KEYS.items():
        if key not in data:
            raise InputError(f"{p.name}: {key} is missing; labkit/grading/challenge.toml shows every key")
        v = data[key]
        v = float(v) if typ is float and type(v) is int else v
        if not isinstance(v, typ) or isinstance(v, bool):
            raise bad(key, f"a {typ.__name__}")
        vals[key] = v
    unknown = sorted(set(data) - set(_KEYS) - {"family"})
    if unknown:
        raise InputError(f"{p.name}: unknown key {unknown[0]!r}; known: {', '.join([*_KEYS, 'family'])}")
    for key, (_, ok, what) in _KEYS.items():
        if ok is not None and not ok(vals[key]):
            raise bad(key, what)
    from labkit.sim.plant import Mismatch

    try:
        controller_name(vals["controller"])
        Mismatch.parse(vals["mismatch"])
    except LabkitError as e:
        raise InputError(f"{p.name}: {e}") from None
    fams = data.get("family")
    if not isinstance(fams, list) or not fams:
        raise InputError(f"{p.name}: no [[family]] tables; give at least one path family (robot, shape, posture, ...)")
    out = []
    for i, f in enumerate(fams, 1):
        where = f"{p.name}: family {i}"
        if not isinstance(f, dict):
            raise InputError(f"{where}: expected a table")
        try:
            rob = load(f.get("robot", ""))
        except LabkitError as e:
            raise InputError(f"{where}: {e}") from None
        if rob.m != 3 and f.get("shape") == "circle":
            raise InputError(f"{where}: a circle needs a spatial arm (m = 3); {rob.name} is planar")
        if f.get("shape") not in SHAPES:
            raise InputError(f"{where}: shape = {f.get('shape')!r}: expected one of {', '.join(SHAPES)}")
        size = "length" if f["shape"] == "line" else "radius"
        rng = f.get(size)
        if not (isinstance(rng, list) and len(rng) == 2 and all(isinstance(x, (int, float)) for x in rng)
                and 0 < rng[0] <= rng[1] <= 2.0):
            raise InputError(f"{where}: {size} = {rng!r}: expected [lo, hi] in metres, 0 < lo ≤ hi ≤ 2")
        posture = rob.check_q(f.get("posture"), f"{where}: posture")  # an InputError naming it
        spread = f.get("q0_spread", 0.2)
        if isinstance(spread, bool) or not isinstance(spread, (int, float)) or not 0 <= spread <= 1.0:
            raise InputError(f"{where}: q0_spread = {spread!r}: expected a number of radians in [0, 1]")
        extra = sorted(set(f) - {"robot", "shape", "posture", "q0_spread", size})
        if extra:
            raise InputError(f"{where}: unknown key {extra[0]!r} (a {f['shape']} takes robot, shape, posture, "
                             f"q0_spread, {size})")
        out.append({"robot": rob.name, "shape": f["shape"], "posture": [float(x) for x in posture],
                    "q0_spread": float(spread), size: [float(rng[0]), float(rng[1])]})
    return Config(**vals, families=tuple(out), digest=hashlib.sha256(text.encode()).hexdigest()[:16], source=str(p))


# -- the paths of a run ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One path of a run: the robot, the start q0 and the Cartesian path (a labkit.paths spec)."""

    label: str
    robot: str
    q0: tuple
    spec: dict


def _rng(base: str, k: int, attempt: int) -> np.random.Generator:
    return seeded("labkit-challenge", base, k, attempt)


def draw(config: Config, k: int, rng: np.random.Generator, family: Optional[int] = None) -> Case:
    """Path ``k`` of a run from ``family`` (default: ``k`` mod their number), drawn with ``rng``."""
    from labkit.model.robot import load

    fam = config.families[(k if family is None else family) % len(config.families)]
    rob = load(fam["robot"])
    q0 = np.asarray(fam["posture"]) + rng.uniform(-fam["q0_spread"], fam["q0_spread"], rob.dof)
    q0 = np.clip(q0, rob.q_min + 0.05, rob.q_max - 0.05)
    x0 = rob.fk(q0)
    if fam["shape"] == "line":
        L = rng.uniform(*fam["length"])
        d = unit(rng, rob.m)
        spec = {"type": "line", "p0": x0.round(12).tolist(), "p1": (x0 + L * d).round(12).tolist()}
        what = f"line {L:.2f} m"
    else:
        R = rng.uniform(*fam["radius"])
        n = unit(rng, 3)
        u = unit(rng, 3)
        u = u - n * (u @ n)
        u /= np.linalg.norm(u)
        spec = {"type": "circle", "center": (x0 - R * u).round(12).tolist(), "start": x0.round(12).tolist(),
                "normal": n.round(12).tolist()}
        what = f"circle r = {R:.2f} m"
    return Case(f"path {k + 1}: {rob.name} {what}", rob.name, tuple(float(x) for x in q0), spec)


# -- judging one joint path -----------------------------------------------------------------------
@dataclass
class Run:
    """One joint path judged: feasible with ``tf``, or not with ``why`` (one line)."""

    feasible: bool
    tf: Optional[float] = None
    why: str = ""
    jpath: object = None
    topp: object = None
    execution: object = None
    details: dict = field(default_factory=dict)


def _infeasible(why: str, **kw) -> Run:
    return Run(False, None, why, **kw)


def judge(case: Case, s, q, config: Config) -> Run:
    """What a real arm would check of the joint path samples (s, q) of ``case``: start, path
    error, singularities, joint ranges, TOPP within the bounds, the plant."""
    from labkit.ch2 import topp as T
    from labkit.ch2.challenge import in_mm
    from labkit.ch2.execute import execute
    from labkit.ch2.joint_path import JointPath, grid
    from labkit.ch2.limits import q_limit_violations, ranges_text
    from labkit.ch2.plan import TRACKING_TOL, PlanResult
    from labkit.model.robot import load
    from labkit.paths.geometry import from_spec

    rob = load(case.robot)
    path = from_spec(case.spec)
    want = grid(config.ds)
    try:
        s, q = np.asarray(s, float), np.asarray(q, float)
    except (TypeError, ValueError):
        return _infeasible("the joint path is not an array of numbers")
    if s.shape != want.shape or not np.allclose(s, want, atol=1e-12, rtol=0):
        return _infeasible(f"the joint path is not sampled at s = k·{config.ds:g} over [0, 1]")
    if q.shape != (want.size, rob.dof):
        return _infeasible(f"the joint path has shape {q.shape}, expected ({want.size}, {rob.dof})")
    if not np.all(np.isfinite(q)):
        return _infeasible("the joint path has NaN or infinite samples (a diverging method?)")
    q0 = np.asarray(case.q0, float)
    if not np.allclose(q[0], q0, atol=1e-9, rtol=0):
        return _infeasible("the joint path does not start at the given q0")
    xs = path.x(s)
    err = np.array([np.linalg.norm(xs[k] - rob.fk(q[k])) for k in range(s.size)])
    e0 = float(err[0])
    if err.max() > e0 + TRACKING_TOL:
        k = int(np.argmax(err > e0 + TRACKING_TOL))
        return _infeasible(f"leaves the path: the task point is {in_mm(err[k], e0 + TRACKING_TOL)} mm from x(s) at "
                           f"s = {s[k]:.3f} (at most {TRACKING_TOL * 1000:g} mm)")
    sv = np.array([np.linalg.svd(rob.J(qk), compute_uv=False)[-1] for qk in q])
    if sv.min() < config.min_singular_value:
        k = int(np.argmin(sv))
        return _infeasible(f"passes a singularity: σ_min(J) = {sv[k]:.2g} at s = {s[k]:.3f} (at least "
                           f"{config.min_singular_value:g})")
    jp = JointPath(s, q)
    viol = q_limit_violations(rob, jp)
    if viol:
        return _infeasible(f"leaves the joint ranges: {ranges_text(viol)}", jpath=jp)
    try:
        res = T.solve(rob, jp, tau_scale=config.tau_scale, qd_scale=config.qd_scale, velocity_limits=True,
                      grid=config.grid)
    except LabkitError as e:
        return _infeasible(f"TOPP finds no motion within the bounds: {_line(str(e))}", jpath=jp)
    over = max(res.max_tau_ratio, res.max_qd_ratio)
    if not over <= 1.0 + T.BOUND_TOL:
        return _infeasible(f"the timed motion exceeds the bounds by {100 * (over - 1):.1f} % (torque "
                           f"{res.max_tau_ratio:.3f}, velocity {res.max_qd_ratio:.3f} of the bound)", jpath=jp, topp=res)
    pr = PlanResult(robot=rob, task=case.label, method="challenge", params=None, path=path, q0=q0, jpath=jp, topp=res,
                    tau_scale=config.tau_scale, qd_scale=config.qd_scale, velocity_limits=True, ds=config.ds,
                    grid=config.grid, q0_policy="keep", initial_task_error=e0, final_task_error=float(err[-1]),
                    max_task_error=float(err.max()), timing={}, impl="challenge")
    try:
        ex = execute(pr, controller=config.controller, mismatch=config.mismatch, joint_limits="stop")
    except LabkitError as e:
        return _infeasible(f"the plant cannot play it: {_line(str(e))}", jpath=jp, topp=res)
    summ = ex.summary()
    details = {"peak_error": summ["peak_error"], "mean_error": summ["mean_error"],
               "clipped_fraction": summ["clipped_fraction"]}
    if ex.stopped_at is not None or ex.diverged_at is not None:
        return _infeasible(f"on the plant: {ex.status}", jpath=jp, topp=res, execution=ex, details=details)
    if summ["peak_error"] > config.max_path_error:
        return _infeasible(f"on the plant the arm is {summ['peak_error'] * 1000:.0f} mm off the planned motion at "
                           f"t = {summ['peak_error_t']:.3f} s (at most {config.max_path_error * 1000:.0f} mm)",
                           jpath=jp, topp=res, execution=ex, details=details)
    return Run(True, float(res.tf), "", jp, res, ex, details)


def _line(text: str, limit: int = 240) -> str:
    one = " ".join(str(text).split())
    return one if len(one) <= limit else one[: limit - 1] + "…"


def method_run(impl_mod, method: str, params: dict, case: Case, config: Config) -> Run:
    """A Ch. 2 method of ``impl_mod`` (the reference: the baseline, the bar) on ``case``, judged as a
    student's joint path is."""
    from labkit import methods
    from labkit.ch2.plan import joint_path_for
    from labkit.model.robot import load
    from labkit.paths.geometry import from_spec

    m = methods.get(method)
    rob = load(case.robot)
    path, p = from_spec(case.spec), m.make_params(params)
    compiled = None
    if getattr(impl_mod, "name", None) == "solutions":
        # the reference's joint path compiled where that is built, as `labkit plan --impl solutions`
        # runs it (the readable right-hand side still checks the start; a student's code runs as written)
        from labkit.ch2 import fast

        compiled, _ = fast.for_plan(rob, path, m, p, impl="solutions", fast=None)
    try:
        jp = joint_path_for(impl_mod, rob, path, np.asarray(case.q0), m, p, config.ds, compiled=compiled)
    except LabkitError as e:
        return _infeasible(_line(e.render(hint=False) if hasattr(e, "render") else str(e)))
    return judge(case, jp.s, jp.q, config)


#: the baseline every path is scored against: PGV at δ = 0, q' = J⁺x' (2.11)
BASELINE = ("pgv", {"delta": 0.0})
#: a drawn path is kept when the baseline's peak error on the plant is at most this fraction of
#: ``max_path_error`` (a method a little off the baseline must not fail for it)
ACCEPT_MARGIN = 0.75


def cases(config: Config, base: str, ref, progress: Optional[Callable] = None) -> list:
    """(case, baseline Run) for the paths of the run seeded ``base``, each drawn again (up to
    :data:`MAX_DRAWS` a family, its own first) until the baseline runs it within :data:`ACCEPT_MARGIN`."""
    out = []
    for k in range(config.paths_per_run):
        for attempt in range(MAX_DRAWS * len(config.families)):
            case = draw(config, k, _rng(base, k, attempt), family=k + attempt // MAX_DRAWS)
            try:
                run = method_run(ref, *BASELINE, case, config)
            except LabkitError:
                continue
            if run.feasible and run.details["peak_error"] <= ACCEPT_MARGIN * config.max_path_error:
                break
        else:
            raise InputError(f"{Path(config.source).name}: no family gave a path the baseline runs feasibly in "
                             f"{MAX_DRAWS} draws each; widen the postures, shrink the paths or relax the bounds")
        out.append((case, run))
        if progress:
            progress(case)
    return out


#: the baseline's joint path is stored for the handout's figures at every FIGURE_STEP-th sample
FIGURE_STEP = 5


def planned_data(config: Config, base: str, ref, figures: bool = False) -> dict:
    """:func:`cases` as JSON (the config's digest, the seed base, each case and its baseline's t_f;
    ``figures``: its joint path every FIGURE_STEP-th sample): the handout's practice paths, and a
    batch's class seed computed once for every submission (:func:`grade`'s ``planned``)."""
    return {"config": config.digest, "base": base,
            "cases": [{**asdict(c), "q0": list(c.q0), "baseline_tf": r.tf,
                       **({"baseline_q": np.round(r.jpath.q[::FIGURE_STEP], 7).tolist()} if figures else {})}
                      for c, r in cases(config, base, ref)]}


def _cases_of(data: dict) -> list:
    """The (case, baseline run) pairs of :func:`planned_data`'s JSON."""
    return [(Case(d["label"], d["robot"], tuple(map(float, d["q0"])), dict(d["spec"])),
             Run(True, float(d["baseline_tf"]), details={"q": d.get("baseline_q")})) for d in data["cases"]]


def _stored_cases(config: Config, store) -> list:
    data = (store.data.get("challenge") if store is not None else None) or {}
    if not data:
        raise InputError("this handout's practice data hold no challenge paths; ask for a handout built by this "
                         "labkit (labkit release --student)")
    if data.get("config") != config.digest:
        raise InputError("--challenge-file: not the challenge file this handout's practice paths were made for; "
                         "grade without it (the handout's own, labkit/grading/challenge.toml)")
    return _cases_of(data)


# -- grading ------------------------------------------------------------------------------------
def _check(k: int, title: str, weight: int):
    from labkit.grading.core import Check

    return Check(f"C.{k + 1}", "challenge", title, weight, ("challenge.joint_step",), "property", None)


#: Gradescope's leaderboard value of a t_f there is none of (an infeasible path, an entry infeasible on
#: a path, one not graded): a number, which its ascending columns sort last; Report.leaderboard holds None
NO_TF = 9999.0


def _board(score, total, per_path) -> list:
    """The ``leaderboard`` (Gradescope): the score, the total t_f and t_f per path (None: none)."""
    return [{"name": "Score", "value": score, "order": "desc"}, {"name": "Total t_f [s]", "value": total, "order": "asc"}
            ] + [{"name": f"t_f path {k} [s]", "value": v, "order": "asc"} for k, v in enumerate(per_path, 1)]


def _student_run(w, case: Case, config: Config, t_end: float, deadline: float):
    """(the student's joint path of ``case`` from the child, judged; todo)."""
    from labkit.grading.runner import BatchFailure
    from labkit.model.robot import load

    if t_end <= time.monotonic():
        return _infeasible(f"not run: the grading of a whole submission may take {deadline:g} s and that time was "
                           f"used up"), False
    call = (DRIVER, (load(case.robot), case.spec, np.asarray(case.q0, float), float(config.ds)), {})
    try:
        (out,) = w.run([call], config.timeout, t_end=t_end)
    except BatchFailure as e:
        return _infeasible(f"your joint path: {_line(str(e))}"), False
    if not out.ok:
        if out.error == "NotImplementedError":
            return _infeasible("challenge.py: not implemented yet (NotImplementedError)"), True
        if out.error == "JointPathError":  # labkit's integrator stopped it: where and why (labkit.ch2.challenge.short)
            return _infeasible(f"your joint path {_line(out.message, 200)}"), False
        at = f" at {out.where}" if out.where else ""
        # labkit's own errors are sentences already; another exception's type says what went wrong
        kind = "" if any(t.startswith("labkit.errors.") for t in out.types) else f"{out.error}: "
        return _infeasible(f"your joint path: {kind}{_line(out.message, 200)}{at}"), False
    v = out.value
    if not isinstance(v, dict) or set(v) != {"s", "q"}:
        return _infeasible("your joint path: the challenge driver's answer was changed (it must be {'s', 'q'})"), False
    return judge(case, v["s"], v["q"], config), False


def leaderboard(runs) -> list:
    """:func:`_board` of ``runs`` [(case, baseline Run, Run)]: the score sums the baseline's t_f over
    the run's (an infeasible path 0)."""
    score = sum((base.tf / run.tf) if run.feasible else 0.0 for (_, base, run) in runs)
    feasible = [run for (_, _, run) in runs if run.feasible]
    total = round(sum(r.tf for r in feasible), 4) if len(feasible) == len(runs) else None
    return _board(round(score, 4), total, [round(run.tf, 4) if run.feasible else None for _, _, run in runs])


def grade(impl: str, inputs: Optional[str] = None, seed: Optional[str] = None, config=None,
          deadline: float = 300.0, isolation: Optional[str] = None, hide=(), limits=None, log=None,
          progress: Optional[Callable] = None, reference: str = "solutions", keep_runs: bool = False,
          planned: Optional[dict] = None):
    """The :class:`labkit.grading.Report` of ``impl``'s challenge.py, one result per path and the
    ``leaderboard``; ``config``: a TOML path or a :class:`Config`. Hidden inputs draw the paths
    from ``seed``, practice ones are the fixed practice paths; ``planned``: their
    :func:`planned_data` made once for a batch (used when its config and seed base are this run's)."""
    from labkit import grading as G

    t_start = time.monotonic()
    t_end = t_start + deadline
    cfg = config if isinstance(config, Config) else load_config(config)
    sub, report = G.open_report(impl, inputs, seed)
    inputs = report.inputs
    ctx = G.make_context(inputs, seed=report.seed, reference=reference)
    seed_base = "practice" if inputs == "practice" else f"hidden:{report.seed}"
    if ctx.stored:
        paths = _stored_cases(cfg, ctx.store)
    elif planned and not keep_runs and (planned.get("config"), planned.get("base")) == (cfg.digest, seed_base):
        paths = _cases_of(planned)  # the baselines of a batch's class seed, computed once (batch.run)
    else:
        paths = cases(cfg, seed_base, ctx.ref)
    runs = []

    def results(w):
        why = G.load_step(w, sub, "challenge", t_end)
        said: dict = {}  # a reason already given -> the path that gave it (said once, then referred to)
        for k, (case, base) in enumerate(paths):
            t0 = time.monotonic()
            if why:
                run, todo = _infeasible(why if why.startswith("challenge.py") else
                                        f"challenge.py could not be loaded: {why}"), False
            else:
                run, todo = _student_run(w, case, cfg, t_end, deadline)
                if "importing challenge.py" in run.why:  # it will not import faster on the next path
                    why = run.why
            runs.append((case, base, run))
            c = _check(k, case.label, cfg.points_per_path)
            if run.feasible:
                out = (f"t_f = {run.tf:.4f} s, baseline {base.tf:.4f} s: score {base.tf / run.tf:.3f} "
                       f"(plant: peak error {run.details['peak_error'] * 1000:.1f} mm of the "
                       f"{cfg.max_path_error * 1000:.0f} mm allowed)")
            elif run.why in said:
                out = f"infeasible, scores 0: the same as path {said[run.why]}"
            else:
                said[run.why] = k + 1
                out = f"infeasible, scores 0: {run.why}"
            yield G.Result(c, c.weight if run.feasible else 0, out, time.monotonic() - t0, passed=run.feasible,
                           visibility="visible", inputs=inputs, todo=todo)

    G.sandboxed(sub, report, list(hide), isolation, limits, log, t_start, progress, results, warm=CHILD_WARM)
    report.leaderboard = board = leaderboard(runs)
    score, total = board[0]["value"], board[1]["value"]
    bad = sum(not r.passed for r in report.results)
    tot = f"total t_f {total:.4f} s" if total is not None else f"infeasible on {bad} of {len(runs)} paths"
    report.notes.append(f"challenge score {score:.3f} over {len(board) - 2} paths (1 per path = the baseline, PGV at "
                        f"δ = 0; more is faster); {tot}")
    report.challenge_config = cfg
    if keep_runs:
        report.runs = runs
    return report


def failed(impl: str, message: str, config=None):
    """The report of a challenge submission that could not be graded: each path 0 with ``message``."""
    from labkit import grading as G

    try:
        cfg = config if isinstance(config, Config) else load_config(config)
        n, weight = cfg.paths_per_run, cfg.points_per_path
    except InputError:  # the challenge file itself is what broke
        n, weight = 1, 0
    rep = G.Report(impl=impl, results=[G.Result(_check(k, f"path {k + 1}", weight), 0, message, 0.0)
                                       for k in range(n)])
    rep.leaderboard = _board(0.0, None, [None] * n)
    return rep


def bar(config=None, entries=None, seeds=("practice",), ref=None) -> list:
    """The instructor's bar: a row per reference method (label, method, params) of ``entries`` and
    seed base ("practice", "hidden:SEED") with t_f per path and the score."""
    from labkit import impl as impl_mod

    cfg = config if isinstance(config, Config) else load_config(config)
    ref = ref or impl_mod.load("solutions")
    rows = []
    for base in seeds:
        planned = cases(cfg, base, ref)
        for label, method, params in entries or REFERENCE_ENTRIES:
            runs = [(c, b, method_run(ref, method, params, c, cfg)) for c, b in planned]
            board = leaderboard(runs)
            rows.append({"seed": base, "entry": label, "score": board[0]["value"], "total_tf": board[1]["value"],
                         "tf": [r.tf for _, _, r in runs], "why": [r.why for _, _, r in runs]})
    return rows


#: the reference methods an instructor's bar lists (docs/teaching.md): untuned (the records'
#: defaults, the thesis' LWR line values) and tuned (what labkit tune found on the thesis' LWR
#: ellipse, docs/results.md); solutions/challenge.py, ACC tuned per robot, is graded as a file
REFERENCE_ENTRIES = (
    ("PGV δ = 0 (the baseline)", "pgv", {"delta": 0.0}),
    ("PGV δ = 0.3 (the thesis' LWR line)", "pgv", {"delta": 0.3}),
    ("WPV γ = 1", "wpv", {"gamma": 1.0}),
    ("WPV γ = 0.284 (tuned, LWR ellipse)", "wpv", {"gamma": 0.28449}),
    ("ACC defaults", "acc", {}),
    ("ACC, the thesis' LWR line", "acc", {"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "null_damping": 5.0}),
    ("ACC tuned (LWR ellipse), every robot", "acc",
     {"gamma": 0.25, "delta2": 1.0, "delta1_max": 2.8998, "null_damping": 300.0}),
)


__all__ = ["Config", "Case", "Run", "load_config", "draw", "judge", "method_run", "cases", "grade", "leaderboard",
           "bar", "DEFAULT_FILE", "BASELINE", "REFERENCE_ENTRIES"]
