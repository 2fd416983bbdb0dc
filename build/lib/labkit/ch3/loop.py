"""The discrete-time torque-optimization loop of thesis Ch. 3 (Sec. 3.2-3.3): at every sample t_k
read the state (q_k, q̇_k) from the plant, evaluate the model, build the LQ problem (3.1) of the
chosen method, solve it in closed form (3.8), apply τ_k = M_k q̈_k + n_k (3.1b) for one sample.

Methods (the math lives in ``solutions/`` or a student's folder, reached via :mod:`labkit.impl`):

- ``mtn``  minimum torque norm, Hollerbach & Suh (3.10)-(3.11);
- ``mtnd`` MTN with momentum damping τ_D = −D M q̇ (3.23)-(3.26);
- ``mbp``  model-based preview over [t_k, t_k + T] (3.13)-(3.22): only q̈_k is applied;
- ``mbpd`` MBP with damping at both instants (3.27).

In every method the task PD (3.12) enters the current instant only; the preview instant uses the
feed-forward ẍ_d(t_k + T) (text after (3.22)).

Example:
    >>> from labkit.ch3.loop import simulate
    >>> run = simulate("planar3r-hs", "short", "mbpd", plant="model", tf=0.05)
    >>> run.status, run.q.shape
    ('ok', (51, 3))
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from labkit import impl as impl_mod
from labkit.errors import DivergenceError, InputError, LabkitError, SingularityError

METHODS = ("mtn", "mtnd", "mbp", "mbpd")
PREVIEW_METHODS = ("mbp", "mbpd")
DAMPED_METHODS = ("mtnd", "mbpd")
PLANTS = ("pybullet", "model")
#: a run is stopped when ‖q̇‖ exceeds this multiple of ‖q̇_max‖ (issue 4: "beyond the limits by 10×")
DIVERGENCE_FACTOR = 10.0
#: a completed run whose max task error ‖x_d − f(q)‖ exceeds this [m] is flagged with a warning:
#: 100× the thesis' order of 1e-4 m (Sec. 3.5) and ~5× the worst of labkit's registered runs
#: (2.1e-3 m, MTN on the LWR circle), so only a run that does not follow the path (e.g. T_s far
#: too coarse) trips it
TASK_ERROR_WARN = 0.01
#: a completed run is flagged when its oscillation number (metrics.oscillation: RMS of ‖q̇‖ minus
#: its 0.1 s moving average) exceeds OSC_WARN_REL × its own max ‖q̇‖ and OSC_WARN_ABS [rad/s].
#: Measured on labkit's runs (model plant; ratio osc / max‖q̇‖): the 20 registered task × method
#: runs are ≤ 0.055 except MTN on the LWR circle (0.103, the oscillation the thesis shows for
#: MTN); the sweeps' healthy previews ≤ 0.047, the ones the thesis calls bad 0.096-0.18 (LWR line
#: T ≥ 15 T_s: 0.096, 0.102, 0.130; UR10 T ≥ 60 T_s: 0.120, 0.179). 0.075 sits in that gap;
#: the floor keeps round-off of a run at rest from tripping it
OSC_WARN_REL = 0.075
OSC_WARN_ABS = 0.01


@dataclass
class Run:
    """One closed-loop run. Arrays are sampled at t_k = k T_s, k = 0..N (N = t_f / T_s); the
    last sample's τ is what the controller would command at t_f (it is not applied)."""

    robot: str
    task: str
    method: str
    params: dict
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    x: np.ndarray
    x_d: np.ndarray
    xd: np.ndarray
    xd_d: np.ndarray
    status: str = "ok"  # "ok", "warning: ..." (completed, see warnings) or "diverged at ..."
    diverged_at: Optional[float] = None
    qp_gap: Optional[float] = None  # worst relative gap closed form vs OSQP (check_qp only)
    timings: dict = field(default_factory=dict)  # µs per step: model, build, solve, plant, total
    wall: float = 0.0  # wall time of the loop [s]
    warnings: list = field(default_factory=list)  # full sentences: what is off and what to do
    tau_limit_ratio: Optional[float] = None  # max_{k,i} |τ_i|/τ_max,i (> 1: limits exceeded)
    q_limit_violations: list = field(default_factory=list)  # metrics.joint_limit_violations

    @property
    def ok(self) -> bool:
        return self.diverged_at is None

    @property
    def real_time_factor(self) -> float:
        """Simulated time / wall time (> 1: faster than real time)."""
        return float(self.t[-1] - self.t[0]) / self.wall if self.wall > 0 else float("inf")


# -- argument checks ------------------------------------------------------------------------------
def check_method(method: str) -> str:
    m = str(method).lower()
    if m not in METHODS:
        raise InputError(f"unknown method {method!r}; allowed methods: {', '.join(METHODS)} "
                         "(the CLI also takes 'all')")
    return m


def _gain(value, size: int, what: str, allow_zero: bool) -> np.ndarray:
    """A scalar d -> d I, a vector -> diag, a matrix as is; non-negative (or positive) diagonal."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = a * np.eye(size)
    elif a.ndim == 1:
        if a.size != size:
            raise InputError(f"{what} must be a number or {size} numbers, got {a.size}")
        a = np.diag(a)
    elif a.shape != (size, size):
        raise InputError(f"{what} must be a number, {size} numbers or a {size}x{size} matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} has NaN or infinite entries")
    d = np.diag(a)
    if np.any(d < 0) or (not allow_zero and np.any(d <= 0)):
        rule = "non-negative" if allow_zero else "positive"
        raise InputError(f"{what} must be {rule} (got diagonal {d.tolist()}); give e.g. 10")
    return a


def _robot(robot):
    from labkit.model.robot import Robot, load

    return robot if isinstance(robot, Robot) else load(str(robot))


def _task(robot, task):
    from labkit.ch3 import tasks as track_tasks

    return task if isinstance(task, track_tasks.TrackTask) else track_tasks.get(robot.name, str(task))


def resolve_params(robot, task, method, ts=None, preview=None, damping=None, damping_next=None,
                   kp=None, kd=None, weights=None, tf=None) -> dict:
    """The parameters of one run: the task's thesis defaults, overridden by what is given.

    ``damping`` is D of MTND and D_k of MBPD; ``damping_next`` is D_{k+1} of MBPD. A preview
    T ≤ 0, a negative damping, non-positive gains or a weight ≤ 0 raise InputError.
    """
    n, m = robot.dof, robot.m
    ts = task.ts if ts is None else float(ts)
    if not np.isfinite(ts) or ts <= 0:
        raise InputError(f"--ts must be a positive sample time in seconds, got {ts}")
    tf = task.tf if tf is None else float(tf)
    if not np.isfinite(tf) or tf <= 0:
        raise InputError(f"the horizon t_f (--tf) must be a positive, finite time in seconds, got {tf}")
    if tf < ts * (1 - 1e-9):
        raise InputError(f"t_f = {tf:g} s is shorter than one sample T_s = {ts:g} s: give --tf ≥ {ts:g} "
                         "(or a smaller --ts)")
    default_preview = preview is None
    if default_preview:
        preview = task.preview
    preview = float(preview)
    if not np.isfinite(preview) or preview <= 0:
        raise InputError(f"--preview T must be > 0 seconds (T = T_s is the shortest preview, "
                         f"T_s = {ts:g} s here), got {preview:g}")
    # Sec. 3.3 derives the preview from T = T_s (3.13) and widens it: a window ending before the
    # next sample previews nothing the plant will see (a 1e-4 s window behaves like MTN, silently)
    if method in PREVIEW_METHODS and preview < ts * (1 - 1e-9):
        which = "the task's default preview" if default_preview else "--preview"
        raise InputError(f"{method.upper()}: {which} T = {preview:g} s is shorter than the sample time "
                         f"T_s = {ts:g} s; T = T_s is the shortest preview: give --preview {ts:g} or more")
    if damping is None:
        damping = task.damping_mtnd if method == "mtnd" else task.damping_k
    if damping_next is None:
        damping_next = task.damping_k1
    D = _gain(damping, n, "--damping D", allow_zero=True)
    D1 = _gain(damping_next, n, "--damping-next D_{k+1}", allow_zero=True)
    Kp = _gain(task.kp if kp is None else kp, m, "--kp", allow_zero=False)
    Kd = _gain(task.kd if kd is None else kd, m, "--kd", allow_zero=False)
    w = task.weights if weights is None else weights
    try:
        wk, wk1 = (float(v) for v in w)
    except (TypeError, ValueError):
        raise InputError(f"weights must be two numbers (w_k, w_k+1), got {w!r}") from None
    # App. C: zᵀQz = w_k‖M_k v₁‖² + w_k+1‖M_k+ v₂ + T S_k+ v₁‖² (3.19); with w_k+1 = 0 every
    # z = (0, v₂) is in Q's null space, with w_k = 0 every z = (v₁, −T M_k+⁻¹ S_k+ v₁)
    if not (np.isfinite(wk) and np.isfinite(wk1) and wk > 0 and wk1 > 0):
        raise InputError(f"--weights w_k,w_k+1 of (3.14) must both be > 0 (Q of (3.19) is singular if "
                         f"either is 0, App. C), got {wk:g},{wk1:g}; give e.g. 1,1")
    return {"ts": ts, "tf": tf, "preview": preview, "D": D, "D_next": D1, "Kp": Kp, "Kd": Kd,
            "weights": (wk, wk1)}


# -- the loop -------------------------------------------------------------------------------------
def _problem_builder(mod, robot, method, p) -> Callable:
    """fn(dyn, xdd_k, xdd_k1) -> (Q, r, A, b) for one method of one implementation."""
    T, D, D1 = p["preview"], p["D"], p["D_next"]
    wk, wk1 = p["weights"]
    if method == "mtn":
        f = mod.ex06_mtn.mtn_problem
        return lambda dyn, xk, xk1: f(dyn, xk)
    if method == "mtnd":
        f = mod.ex07_mtnd.mtnd_problem
        return lambda dyn, xk, xk1: f(dyn, xk, D)
    if method == "mbp":
        f = mod.ex08_mbp.mbp_problem
        return lambda dyn, xk, xk1: f(robot, dyn, xk, xk1, T, wk, wk1)
    f = mod.ex09_mbpd.mbpd_problem
    return lambda dyn, xk, xk1: f(robot, dyn, xk, xk1, T, D, D1, wk, wk1)


def _where(k, t, q) -> str:
    return f"at step k = {k} (t = {t:.4f} s), q = [{', '.join(f'{v:.4f}' for v in q)}]"


def _qp_gap(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖ / max(‖b‖, 1): relative, but not inflated near rest where OSQP's absolute
    tolerance dominates."""
    return float(np.linalg.norm(a - b) / max(float(np.linalg.norm(b)), 1.0))


def simulate(robot, task, method, impl="solutions", plant="pybullet", ts=None, preview=None,
             damping=None, damping_next=None, kp=None, kd=None, weights=None, check_qp=False,
             q0=None, progress=None, tf=None) -> Run:
    """Run ``method`` on ``task`` in closed loop (Sec. 3.2-3.3): τ_k = M_k q̈_k + n_k (3.1b) with
    q̈_k the first n entries of the closed-form solution (3.8) of the method's LQ problem.

    ``robot`` and ``task`` are objects or registry names (``track_tasks``); parameters left None
    take the task's thesis defaults. ``tf`` shortens (or lengthens) the horizon; desired values
    past the timing law's end hold the final point at rest. ``progress(k, N)`` is called now and
    then. With ``check_qp`` every step is also solved by OSQP (``impl.load("solutions").ex05_lq.lq_solve_qp``)
    and the worst relative gap is kept in ``Run.qp_gap``.

    A run whose ‖q̇‖ exceeds 10 ‖q̇_max‖ stops: ``status`` says when and the arrays hold the
    valid part. A singular task matrix raises SingularityError naming step, time and q.

    Example:
        >>> run = simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.02)
        >>> float(run.t[-1]), run.status
        (0.02, 'ok')
    """
    robot = _robot(robot)
    task = _task(robot, task)
    method = check_method(method)
    if plant not in PLANTS:
        raise InputError(f"unknown plant {plant!r}; allowed plants: {', '.join(PLANTS)}")
    p = resolve_params(robot, task, method, ts, preview, damping, damping_next, kp, kd, weights, tf)
    q0 = task.q0 if q0 is None else robot.check_q(q0, "q0")
    mod = impl_mod.load(impl)
    try:
        lq_solve = mod.ex05_lq.lq_solve
        task_accel = mod.ex06_mtn.task_accel
        build = _problem_builder(mod, robot, method, p)
    except (ImportError, AttributeError) as e:
        raise InputError(f"--impl {impl}: cannot load the Ch. 3 steps ({e}); give 'solutions', "
                         "'exercises' or a folder holding ex05_lq.py ... ex09_mbpd.py") from None
    # the reference QP, not student work (exercises/ has no lq_solve_qp), through the one switch
    qp_solve = impl_mod.load("solutions").ex05_lq.lq_solve_qp if check_qp else None

    ts_, T = p["ts"], p["preview"]
    # up to and including the first sample at or after t_f, so the run ends on x_d(t_f) at rest
    N = int(np.ceil(p["tf"] / ts_ - 1e-9))  # ≥ 1: resolve_params refuses t_f < T_s
    t = np.arange(N + 1) * ts_
    xs_d, xds_d, xdds_d = task.desired(t)
    xdds_d1 = task.desired(t + T)[2] if method in PREVIEW_METHODS else xdds_d
    Kp, Kd = p["Kp"], p["Kd"]
    n, m = robot.dof, robot.m
    out = {k: np.full((N + 1, s), np.nan) for k, s in
           (("q", n), ("qd", n), ("qdd", n), ("tau", n), ("x", m), ("xd", m))}
    limit = DIVERGENCE_FACTOR * float(np.linalg.norm(robot.qd_max))
    status, diverged_at, why, worst_gap = "ok", None, "", 0.0
    t_model = t_build = t_solve = t_plant = 0.0  # seconds (plain floats: cheap to add)
    every = max(1, N // 100)
    clock = time.perf_counter
    out_q, out_qd, out_qdd, out_tau, out_x, out_xd = (out[k] for k in ("q", "qd", "qdd", "tau", "x", "xd"))

    from labkit.sim.plant import make_plant

    pl = make_plant(robot, kind=plant, dt=ts_)
    last = N
    t_start = clock()
    try:
        pl.reset(q0, np.zeros(n))
        for k in range(N + 1):
            c0 = clock()
            q, qd = pl.state()
            vnorm = math.sqrt(qd.dot(qd))
            if not math.isfinite(vnorm) or vnorm > limit:
                diverged_at, last = float(t[k]), k - 1
                why = f"‖q̇‖ = {vnorm:.3g} rad/s > {DIVERGENCE_FACTOR:g}·‖q̇_max‖ = {limit:.3g} rad/s"
                break
            dyn = robot.dynamics(q, qd)
            c1 = clock()
            xdd_k = task_accel(xdds_d[k], xds_d[k], xs_d[k], dyn.xd, dyn.x, Kp, Kd)
            Q, r, A, b = build(dyn, xdd_k, xdds_d1[k])
            c2 = clock()
            try:
                sol = np.asarray(lq_solve(Q, r, A, b), float)
            except (SingularityError, np.linalg.LinAlgError) as e:
                raise SingularityError(
                    f"{method.upper()}: the LQ problem is singular {_where(k, t[k], q)}: {e}. The task "
                    "matrix A lost full row rank (a singular configuration): start elsewhere (--q0) "
                    "or move the path away from the workspace boundary") from None
            # a NaN/inf makes the sum non-finite; np.isfinite decides only then (sums overflow)
            if sol.shape[0] < n or not (math.isfinite(sum(sol.tolist()))
                                        or np.all(np.isfinite(sol))):
                raise SingularityError(
                    f"{method.upper()}: lq_solve returned a non-finite or short q̈ {_where(k, t[k], q)}; "
                    "A has probably lost full row rank there (singular configuration)")
            qdd = sol[:n]
            tau = dyn.M.dot(qdd) + dyn.n  # a.dot(b): the BLAS call of a @ b, less overhead
            c3 = clock()
            if qp_solve is not None:
                worst_gap = max(worst_gap, _qp_gap(sol, np.asarray(qp_solve(Q, r, A, b), float)))
            c3b = clock()
            if k < N:
                if not (math.isfinite(sum(tau.tolist())) or np.all(np.isfinite(tau))):
                    diverged_at, last, why = float(t[k]), k - 1, "non-finite torque"
                    break
                try:
                    pl.step(tau)
                except DivergenceError:
                    # the plant's own blow-up guard (|q̇_i| > 1e3 rad/s) fired within the step to
                    # t_k+1: the state at t_k+1 is lost, t_k is the last valid sample
                    diverged_at, last = float(t[k + 1]), k
                    why = (f"the plant's velocity guard |q̇_i| > 1e3 rad/s fired in the step from "
                           f"t = {t[k]:.3f} s")
            c4 = clock()
            t_model += c1 - c0
            t_build += c2 - c1
            t_solve += c3 - c2
            t_plant += c4 - c3b
            out_q[k], out_qd[k], out_qdd[k], out_tau[k] = q, qd, qdd, tau
            out_x[k], out_xd[k] = dyn.x, dyn.xd
            if diverged_at is not None:
                break
            if progress is not None and (k % every == 0 or k == N):
                progress(k, N)
    except NotImplementedError as e:
        raise InputError(f"--impl {impl}: {e} (implement it, or run with --impl solutions)") from None
    finally:
        wall = clock() - t_start
        pl.close()
    if diverged_at is not None:
        # diverged_at = the first sample whose state is invalid; the arrays end one sample earlier
        status = (f"diverged at t = {diverged_at:.3f} s ({why}); run stopped, metrics on "
                  f"[0, {float(t[max(last, 0)]):.3f}] s")
    if last < 1:
        raise DivergenceError(f"{method.upper()} diverged at the first sample: {status}")
    steps = max(last, 1)
    timings = {"model_us": t_model / steps * 1e6, "build_us": t_build / steps * 1e6,
               "solve_us": t_solve / steps * 1e6, "plant_us": t_plant / steps * 1e6}
    timings["controller_us"] = timings["model_us"] + timings["build_us"] + timings["solve_us"]
    timings["total_us"] = timings["controller_us"] + timings["plant_us"]
    sl = slice(0, last + 1)
    from labkit.ch3.metrics import joint_limit_violations

    q_viol = joint_limit_violations(t[sl], out["q"][sl], robot.q_min, robot.q_max)
    warnings, ratio = run_warnings(robot, out["x"][sl], xs_d[sl], out["tau"][sl], stopped_at=diverged_at,
                                   q_violations=q_viol, t=t[sl], qd=out["qd"][sl])
    if diverged_at is None and warnings:
        status = "warning: " + "; ".join(w.split(":")[0] for w in warnings)
    params = {"ts": ts_, "tf": p["tf"], "preview": T if method in PREVIEW_METHODS else None,
              "D": np.diag(p["D"]).tolist() if method in DAMPED_METHODS else None,
              "D_next": np.diag(p["D_next"]).tolist() if method == "mbpd" else None,
              "Kp": np.diag(Kp).tolist(), "Kd": np.diag(Kd).tolist(),
              "weights": list(p["weights"]) if method in PREVIEW_METHODS else None,
              "plant": plant, "impl": str(impl), "q0": np.asarray(q0).tolist()}
    return Run(robot=robot.name, task=task.name, method=method, params=params, t=t[sl], q=out["q"][sl],
               qd=out["qd"][sl], qdd=out["qdd"][sl], tau=out["tau"][sl], x=out["x"][sl],
               x_d=xs_d[sl], xd=out["xd"][sl], xd_d=xds_d[sl], status=status,
               diverged_at=diverged_at, qp_gap=worst_gap if check_qp else None,
               timings=timings, wall=wall, warnings=warnings, tau_limit_ratio=ratio,
               q_limit_violations=q_viol)


def run_warnings(robot, x, x_d, tau, stopped_at=None, q_violations=(), t=None,
                 qd=None) -> tuple[list[str], Optional[float]]:
    """What is wrong with a run: a max task error above TASK_ERROR_WARN, torques beyond the
    robot's limits (peak |τ_i|/τ_max,i > 1), joint positions outside [q_min, q_max]
    (``q_violations`` of metrics.joint_limit_violations) and, for a run that completed with ``t``
    and ``qd`` given, an oscillation number above OSC_WARN_REL·max‖q̇‖ (and OSC_WARN_ABS).
    None stops a run: the thesis' runs have
    no torque limits, the PyBullet plant reports position limits but does not enforce them, and
    divergence is the ‖q̇‖ > 10 ‖q̇_max‖ rule. ``stopped_at`` is the divergence time
    of a run that was stopped (the wording then says so). Each warning is one sentence, its part
    before the first ':' short enough for a status line.
    Returns (warnings, the torque-limit ratio or None when the robot has no limits)."""
    from labkit.ch3.metrics import task_error, tau_limit_ratio

    out = []
    e = float(np.max(task_error(x, x_d)))
    if e > TASK_ERROR_WARN:
        out.append(f"task error {e:.2g} m > {TASK_ERROR_WARN:g} m: the arm does not follow the path "
                   f"(the thesis' runs stay near 1e-4 m); a shorter --ts, other --kp/--kd or a --q0 on "
                   "the path's start usually help")
    ratio = None
    if robot.tau_max is not None and np.all(np.asarray(robot.tau_max) > 0):
        ratio, k, i = tau_limit_ratio(tau, robot.tau_max)
        if ratio > 1.0:
            head = (f"|τ| {ratio:.3g}× τ_max: joint {i + 1} commands {tau[k, i]:.4g} Nm against "
                    f"τ_max = {float(robot.tau_max[i]):g} Nm; ")
            if stopped_at is None:
                out.append(head + "the run was not stopped (the thesis' Ch. 3 runs have no torque "
                           "limits), but a real arm would saturate")
            else:
                out.append(head + "torque limits stop no run (the thesis' Ch. 3 runs have none); this "
                           f"one was stopped by the divergence rule at t = {stopped_at:.3f} s. A real "
                           "arm would saturate")
    if stopped_at is None and t is not None and qd is not None and len(t) >= 3:
        from labkit.ch3.metrics import norms, oscillation

        osc, vmax = oscillation(t, qd), float(np.max(norms(qd)))
        if osc > OSC_WARN_REL * vmax and osc > OSC_WARN_ABS:
            out.append(f"oscillation {osc:.2g} rad/s > {OSC_WARN_REL:g}·max‖q̇‖ = {OSC_WARN_REL * vmax:.2g} rad/s: "
                       "‖q̇‖ oscillates fast (MTN's symptom in Figs. 3.7, 3.12; MBP with too long a "
                       "preview in Figs. 3.6, 3.10); MTND/MBPD or a shorter --preview usually help")
    if q_violations:
        joints = ", ".join(str(v["joint"]) for v in q_violations)
        detail = "; ".join(f"joint {v['joint']} reaches {v['worst']:.4g} rad outside [{v['range'][0]:g}, "
                           f"{v['range'][1]:g}] rad, first at t = {v['first_t']:.3f} s" for v in q_violations)
        out.append(f"q outside its limits (joint{'s' if len(q_violations) > 1 else ''} {joints}): {detail}; "
                   "the run was not stopped (the plant does not enforce position limits, nor does the "
                   "controller of Ch. 3), but a real arm would hit its stops: another --q0 or path placement")
    return out, ratio


def simulate_all(robot, task, methods=METHODS, **kw) -> list[Run]:
    """The same task with several methods (``labkit track --method all``)."""
    return [simulate(robot, task, m, **kw) for m in methods]


__all__ = ["METHODS", "PLANTS", "Run", "simulate", "simulate_all", "check_method", "resolve_params",
           "run_warnings", "TASK_ERROR_WARN", "OSC_WARN_REL", "OSC_WARN_ABS", "LabkitError"]
