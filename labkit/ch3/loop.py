"""The discrete-time torque-optimization loop of thesis Ch. 3 (Sec. 3.2-3.3): at every sample t_k
read (q_k, q̇_k) from the plant, build the chosen method's LQ problem (3.1), solve it in closed form
(3.8) and apply τ_k = M_k q̈_k + n_k (3.1b) for one sample.

The methods are the records of :mod:`labkit.ch3.methods`, their math reached via :mod:`labkit.impl`;
with ``impl="solutions"`` a step is one call into those functions compiled as written
(:mod:`labkit.ch3.compiled`). The task PD (3.12) enters the current instant only; a preview method
gets the feed-forward ẍ_d(t_k + T) for the preview instant (text after (3.22)).

Example:
    >>> from labkit.ch3.loop import simulate
    >>> run = simulate("planar3r-hs", "short", "mbpd", plant="model", tf=0.05)
    >>> run.status, run.q.shape
    ('ok', (51, 3))
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from labkit import impl as impl_mod
from labkit.errors import DivergenceError, InputError, LabkitError, SingularityError
from labkit.methods import Method
from labkit.sim import PLANTS as _PLANTS

PLANTS = tuple(_PLANTS)  # the plant names (labkit.sim.PLANTS says what each integrates)
#: a run is stopped when ‖q̇‖ exceeds this multiple of ‖q̇_max‖ (issue 4: "beyond the limits by 10×")
DIVERGENCE_FACTOR = 10.0
#: a completed run whose max ‖x_d − f(q)‖ exceeds this [m] is warned about: 100× the thesis' 1e-4 m
#: (Sec. 3.5), so only a run that does not follow the path (T_s far too coarse) trips it
TASK_ERROR_WARN = 0.01
#: a completed run is warned about when metrics.oscillation exceeds OSC_WARN_REL × its max ‖q̇‖ and
#: OSC_WARN_ABS [rad/s]: the ratio separates the thesis' healthy runs from its oscillating ones (MTN on
#: the LWR circle; MBP with too long a preview, Figs. 3.6, 3.10; tests/math/test_control.py checks both
#: sides), the floor keeps round-off of a run at rest from tripping it
OSC_WARN_REL = 0.075
OSC_WARN_ABS = 0.01


@dataclass
class Run:
    """One closed-loop run sampled at t_k = k T_s, k = 0..N; the last τ is commanded at t_f, not applied."""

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
    #: why the run was stopped (fields t, q, cause), None for a run that completed
    divergence: Optional[DivergenceError] = None
    qp_gap: Optional[float] = None  # worst relative gap closed form vs OSQP (check_qp only)
    #: µs per step: model, build (the problem) and solve (3.8) in Python, or compiled (PD, problem and
    #: solve in one call, the model with the k+ terms), plant, total
    timings: dict = field(default_factory=dict)
    wall: float = 0.0  # wall time of the loop [s]
    #: wall time of each control step (controller and plant) [s]; labkit bench takes the median
    step_seconds: np.ndarray = field(default_factory=lambda: np.zeros(0))
    warnings: list = field(default_factory=list)  # full sentences: what is off and what to do
    tau_limit_ratio: Optional[float] = None  # max_{k,i} |τ_i|/τ_max,i (> 1: limits exceeded)
    q_limit_violations: list = field(default_factory=list)  # metrics.joint_limit_violations
    start_offset: float = 0.0  # ‖f(q0) − x_d(0)‖ [m] (after shift_path: ~0)

    @property
    def ok(self) -> bool:
        return self.diverged_at is None

    @property
    def real_time_factor(self) -> float:
        """Simulated time / wall time (> 1: faster than real time)."""
        return float(self.t[-1] - self.t[0]) / self.wall if self.wall > 0 else float("inf")

    @property
    def record(self) -> Method:
        """The method's record (label, colour, traits)."""
        from labkit.ch3.methods import method

        return method(self.method)


# -- the settings of one run ----------------------------------------------------------------------
@dataclass(frozen=True)
class Settings:
    """One run's method and parameters (preview None → T_s), sample time T_s, horizon t_f, PD gains of (3.12)."""

    method: Method
    params: object  #: the method's parameter dataclass
    ts: float
    tf: float
    Kp: np.ndarray
    Kd: np.ndarray

    @property
    def preview(self) -> Optional[float]:
        """T of a preview method, None for the others."""
        return self.params.preview if self.method.traits.get("preview") else None

    @property
    def windows(self) -> Optional[tuple]:
        """The candidate windows T_1 < ... < T_J of a method with trait ``windows``, None for the others."""
        return tuple(self.params.windows()) if self.method.traits.get("windows") else None

    def report(self, n: int) -> dict:
        """``Run.params``: D, D_next as n diagonal entries, the weights as a pair, None where the method has none."""
        v = dataclasses.asdict(self.params)
        return {"ts": self.ts, "tf": self.tf, "preview": self.preview,
                "D": [float(v["damping"])] * n if "damping" in v else None,
                "D_next": [float(v["damping_next"])] * n if "damping_next" in v else None,
                "Kp": np.diag(self.Kp).tolist(), "Kd": np.diag(self.Kd).tolist(),
                "weights": [v["wk"], v["wk1"]] if "wk" in v else None, "method_params": v}


def _gain(value, size: int, name: str) -> np.ndarray:
    """A task gain of (3.12) with a positive diagonal: k -> k I, a vector -> diag, a matrix as is."""
    expected = f"a positive number, {size} positive numbers or a {size} x {size} matrix with a positive diagonal"
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(name=name, value=value, expected=expected) from None
    if a.ndim == 0:
        a = a * np.eye(size)
    elif a.ndim == 1 and a.size == size:
        a = np.diag(a)
    if a.shape != (size, size) or not np.all(np.isfinite(a)) or np.any(np.diag(a) <= 0):
        raise InputError(name=name, value=value, expected=expected)
    if not np.isfinite(np.abs(a).sum()):  # every PD term of (3.12) would overflow: no run, a refusal
        raise InputError(name=name, value=value, expected="a gain whose entries sum to a finite float")
    return a


def _seconds(value, name: str, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    if not (math.isfinite(x) and x > 0):
        raise InputError(name=name, value=value, expected=f"a positive, finite {what} in seconds")
    return x


def method_values(preview=None, damping=None, damping_next=None, weights=None) -> dict:
    """:func:`simulate`'s method keywords by the records' names (``weights`` -> wk, wk1), None left out."""
    out = {"preview": preview, "damping": damping, "damping_next": damping_next}
    if weights is not None:
        try:
            wk, wk1 = weights
        except (TypeError, ValueError):
            raise InputError(name="weights", value=weights, expected="two numbers (w_k, w_k+1)") from None
        out.update(wk=wk, wk1=wk1)
    return {k: v for k, v in out.items() if v is not None}


def resolve(robot, task, method, ts=None, tf=None, kp=None, kd=None, **given) -> Settings:
    """The settings of one run: the task's thesis values, overridden by ``given`` (method parameters by
    name). A value for a parameter the method lacks is still range-checked, then left out (one set of
    values serves ``--method all``); bad values, T_s or t_f ≤ 0, t_f < T_s, T < T_s or gains ≤ 0 raise
    InputError naming the parameter."""
    from labkit import budget
    from labkit.ch3.methods import having, method as get_method

    rec = method if isinstance(method, Method) else get_method(method)
    ts_given, tf_given = ts is not None, tf is not None
    ts = _seconds(task.ts if ts is None else ts, "ts", "sample time T_s")
    tf = _seconds(task.tf if tf is None else tf, "tf", "horizon t_f")
    # t_f / T_s within budget.CONTROL_STEPS, refused naming ts when the sample time is what was changed
    steps = tf / ts if ts >= 1e-300 else math.inf
    if ts_given and not tf_given:
        budget.check_count("ts", ts, steps, budget.CONTROL_STEPS, f"control steps over t_f = {tf:g} s",
                           largest=lambda n: tf / n, kind="min", what="a sample time [s]")
    budget.check_count("tf", tf, steps, budget.CONTROL_STEPS, f"control steps of T_s = {ts:g} s",
                       largest=lambda n: n * ts, what="a horizon [s]")
    if tf < ts * (1 - 1e-9):
        if ts_given and not tf_given:  # the task's t_f: the sample time is what is wrong
            raise InputError(name="ts", value=ts, expected=f"a sample time ≤ the task's horizon t_f = {tf:g} s")
        raise InputError(name="tf", value=tf, expected=f"a horizon ≥ one sample T_s = {ts:g} s")
    given = {k: v for k, v in given.items() if v is not None}
    own = set(rec.param_names())
    for k, v in given.items():
        if k not in own:
            others = having(k)
            if not others:
                raise InputError(name=k, value=v, expected="a parameter of a Ch. 3 method")
            others[0].make_params({k: v})
    p = rec.make_params({k: v for k, v in given.items() if k in own}, base=task.method_params(rec.name))
    if rec.traits.get("preview"):
        if p.preview is None:
            p = dataclasses.replace(p, preview=ts)  # (3.13): T = T_s, the next sample
        # Sec. 3.3 derives the preview from T = T_s (3.13) and widens it: a window ending before
        # the next sample previews nothing the plant will see (a 1e-4 s window behaves like MTN)
        elif p.preview < ts * (1 - 1e-9):
            whose = "" if "preview" in given else f"; {p.preview:g} s is the task's value"
            raise InputError(name="preview", value=p.preview,
                             expected=f"a preview T ≥ the sample time T_s = {ts:g} s for {rec.label} "
                                      f"(T = T_s is the shortest, (3.13){whose})")
    if rec.traits.get("windows"):
        p = p.resolved(ts)  # T_min None -> T_s, and T_s ≤ T_min ≤ T_max (A.1)
    Kp = _gain(task.kp if kp is None else kp, robot.m, "kp")
    Kd = _gain(task.kd if kd is None else kd, robot.m, "kd")
    return Settings(method=rec, params=p, ts=ts, tf=tf, Kp=Kp, Kd=Kd)


# -- the loop -------------------------------------------------------------------------------------
def preview_accels(task, t, st: Settings, xdd: np.ndarray) -> np.ndarray:
    """ẍ_d at the preview instants of ``st``: ẍ_d(t + T), (N + 1, J, m) for A-MBPD's windows, else ``xdd`` itself."""
    if st.windows is not None:
        return np.stack([task.desired(t + w)[2] for w in st.windows], axis=1)
    return task.desired(t + st.preview)[2] if st.preview is not None else xdd


def problem_builder(impl, robot, settings: Settings):
    """``(problem, lq_solve, task_accel)`` of one implementation; InputError without the Ch. 3 steps."""
    mod = impl_mod.load(impl) if isinstance(impl, str) else impl
    try:
        return (settings.method.build(mod, robot, settings.params), mod.ex05_lq.lq_solve,
                mod.ex06_mtn.task_accel)
    except (ImportError, AttributeError) as e:
        raise InputError(name="impl", value=str(impl),
                         expected=f"'solutions', 'exercises' or a folder holding the Ch. 3 steps "
                                  f"ex05_lq.py ... ex09_mbpd.py ({e})") from None


def compiled_step(impl, robot, st: Settings, build: bool = True):
    """The reference's compiled step for ``st``'s method (:func:`labkit.ch3.compiled.controller`: one
    call from state to torque), or None: a student's code, no numba, no compiled step, no revolute chain,
    or (``build=False``) not built yet (``python -m labkit.ch3.compiled`` builds them once)."""
    name = impl if isinstance(impl, str) else getattr(impl, "name", None)
    if impl_mod.package_name(str(name)) != "solutions":
        return None  # numba not even imported: a student's run and a handout never need it
    from labkit import jit

    if not jit.AVAILABLE:
        return None
    from labkit.ch2.fast.chain import why_not
    from labkit.ch3 import compiled as fast

    if st.method.name not in fast.METHODS or why_not(robot) or not (build or fast.ready(st.method.name)):
        return None
    return fast.controller(robot, st)


def _singular(rec, t, q, A=None):
    """SingularityError of the task matrix at (t, q), with σ_min where A is known."""
    sigma = None
    if A is not None:
        try:
            sigma = float(np.linalg.svd(np.asarray(A, float), compute_uv=False)[-1])
        except (ValueError, np.linalg.LinAlgError):
            pass
    return SingularityError(what=f"{rec.label}: the task matrix A", t=t, q=q, sigma_min=sigma,
                            hint="a singular configuration: start elsewhere (q0) or move the path away "
                                 "from the workspace boundary")


def simulate(robot, task, method, impl="solutions", plant="pybullet", ts=None, preview=None,
             damping=None, damping_next=None, kp=None, kd=None, weights=None, check_qp=False,
             q0=None, progress=None, tf=None, shift_path=False, compiled=None, rollout_start=None) -> Run:
    """Run ``method`` on ``task`` in closed loop (Sec. 3.2-3.3): τ_k = M_k q̈_k + n_k (3.1b), q̈_k from the
    closed-form solution (3.8) of the method's LQ problem (3.1).

    ``robot``, ``task``, ``method``: objects or names; parameters left None take the task's thesis values
    (:func:`resolve`); ``weights`` = (w_k, w_k+1); ``tf`` changes the horizon (the end point held at rest
    past the law). ``q0`` replaces the start (f(q0) beyond ``labkit.tasks.FAR_START`` from x(0) raises
    StartOffPathError unless ``shift_path``). ``check_qp`` also solves every step by OSQP, the worst
    relative gap in ``Run.qp_gap``. ``compiled`` (as ``plan``'s ``fast``): True builds the compiled step,
    None uses it when built, False, ``check_qp`` and other implementations run as written. A rollout
    (A.7) follows its chosen base policy's compiled step; ``rollout_start`` (label -> τ rows from t = 0 on
    the model plant, None if unstable) hands it motions already run. ``progress(k, N)`` is called now and then.

    A run whose ‖q̇‖ exceeds 10 ‖q̇_max‖ stops (``status``, ``divergence``; the arrays hold the valid
    part), at its first sample it raises that DivergenceError; a singular task matrix raises
    SingularityError(t, q, σ_min).

    Example:
        >>> run = simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.02)
        >>> float(run.t[-1]), run.status
        (0.02, 'ok')
    """
    from labkit.ch3 import tasks as track_tasks
    from labkit.ch3.methods import method as get_method
    from labkit.model.robot import Robot, load
    from labkit.tasks import check_q0, check_start

    robot = robot if isinstance(robot, Robot) else load(str(robot))
    task = task if isinstance(task, track_tasks.TrackTask) else track_tasks.get(robot.name, str(task))
    rec = method if isinstance(method, Method) else get_method(method)
    if plant not in PLANTS:
        raise InputError(name="plant", value=plant, expected="one of " + ", ".join(PLANTS))
    st = resolve(robot, task, rec, ts, tf, kp, kd, **method_values(preview, damping, damping_next, weights))
    if q0 is not None or shift_path:
        q0 = task.q0 if q0 is None else check_q0(robot, q0, "q0")
        task = task.starting_at(q0, robot, shift_path=shift_path)
    q0 = np.asarray(task.q0, float)
    start_offset = check_start(robot, task.path(), q0)
    build, lq_solve, task_accel = problem_builder(impl, robot, st)
    # the reference's QP (exercises/ has none); it needs each step's (Q, r, A, b): a checked run is readable
    if check_qp:
        impl_mod.require_reference("--check-qp", "it checks each step's closed form against the reference's OSQP "
                                   "solve; drop --check-qp")
    qp_solve = impl_mod.load("solutions").ex05_lq.lq_solve_qp if check_qp else None
    fast = compiled_step(impl, robot, st, build=bool(compiled)) if compiled is not False and not check_qp else None
    planner = None
    if rec.traits.get("rollout"):  # (A.7): the study's settings simulated on the model, the best one followed
        # problem_builder has loaded impl: "solutions" here is installed
        name = impl if isinstance(impl, str) else getattr(impl, "name", None)
        if impl_mod.package_name(str(name)) != "solutions":
            raise InputError(name="impl", value=str(name),
                             expected=f"solutions for --method {rec.name} (it simulates the reference's compiled "
                                      "steps on the model as its base policies; your own code runs with the other "
                                      "methods)")
        from labkit.ch3.rollout import Planner

        planner = Planner(robot, task, st, st.params.interval, late=bool(st.params.late), start=rollout_start,
                          reuse=plant == "model")

    ts_ = st.ts
    # up to and including the first sample at or after t_f, so the run ends on x_d(t_f) at rest
    N = int(np.ceil(st.tf / ts_ - 1e-9))  # ≥ 1: resolve refuses t_f < T_s
    t = np.arange(N + 1) * ts_
    xs_d, xds_d, xdds_d = task.desired(t)
    xdds_d1 = preview_accels(task, t, st, xdds_d)
    # the desired motion enters here (resolve() checked the rest; the divergence rule the state)
    for name, a in (("x_d", xs_d), ("xd_d", xds_d), ("xdd_d", xdds_d), ("xdd_d_preview", xdds_d1)):
        if not np.all(np.isfinite(a)):
            raise InputError(name=name, expected=f"finite numbers (the desired motion of task {task.name})")
    Kp, Kd = st.Kp, st.Kd
    n, m = robot.dof, robot.m
    out_q, out_qd, out_qdd, out_tau, out_x, out_xd = (np.full((N + 1, s), np.nan) for s in (n, n, n, n, m, m))
    limit = DIVERGENCE_FACTOR * float(np.linalg.norm(robot.qd_max))
    status, divergence, last, worst_gap = "ok", None, N, 0.0
    t_model = t_build = t_solve = t_plant = 0.0  # seconds (plain floats: cheap to add)
    step_s = np.zeros(N + 1)
    every = max(1, N // 100)
    clock = time.perf_counter
    if fast is not None:
        from labkit.ch3.compiled import first_call, ready

        controller = fast
        # compiled (or loaded from the cache) before the clock starts; an error here is met again at k = 0
        try:
            first_call(rec.label, lambda: controller(q0, np.zeros(n), xdds_d[0], xds_d[0], xs_d[0], xdds_d1[0]),
                       cached=ready(st.method.name))
        except (LabkitError, np.linalg.LinAlgError):
            pass

    from labkit.sim.plant import make_plant

    pl = make_plant(robot, kind=plant, dt=ts_)
    t_start = clock()
    try:
        pl.reset(q0, np.zeros(n))
        for k in range(N + 1):
            c0 = clock()
            q, qd = pl.state()
            vnorm = math.sqrt(qd.dot(qd))
            if not math.isfinite(vnorm) or vnorm > limit:
                last = k - 1
                divergence = DivergenceError(
                    t=float(t[k]), q=q, cause=f"‖q̇‖ = {vnorm:.3g} rad/s > {DIVERGENCE_FACTOR:g}·‖q̇_max‖ = "
                                              f"{limit:.3g} rad/s")
                break
            if planner is not None and qp_solve is None:  # the chosen base policy's compiled step
                c1 = clock()
                try:
                    qdd, tau, x_k, xd_k = planner(k, q, qd)
                except (SingularityError, np.linalg.LinAlgError):
                    raise _singular(rec, float(t[k]), q) from None
                c2 = c3 = clock()
            elif fast is not None:  # the model terms inside the one compiled call
                c1 = clock()
                try:
                    qdd, tau, x_k, xd_k = controller(q, qd, xdds_d[k], xds_d[k], xs_d[k], xdds_d1[k])
                except (SingularityError, np.linalg.LinAlgError):
                    # the compiled error has no fields: σ_min from the readable problem of this state
                    dyn = robot.dynamics(q, qd)
                    A = build(dyn, task_accel(xdds_d[k], xds_d[k], xs_d[k], dyn.xd, dyn.x, Kp, Kd), xdds_d1[k])[2]
                    raise _singular(rec, float(t[k]), q, A) from None
                c2 = c3 = clock()
            else:
                dyn = robot.dynamics(q, qd)
                x_k, xd_k = dyn.x, dyn.xd
                c1 = clock()
                xdd_k = task_accel(xdds_d[k], xds_d[k], xs_d[k], dyn.xd, dyn.x, Kp, Kd)
                if planner is not None:  # --check-qp: the chosen setting's problem as written
                    planner.advance(k, q, qd)
                    Q, r, A, b = planner.readable_problem(k, dyn, xdd_k)
                else:
                    Q, r, A, b = build(dyn, xdd_k, xdds_d1[k])
                c2 = clock()
                try:
                    sol = np.asarray(lq_solve(Q, r, A, b), float)
                except (SingularityError, np.linalg.LinAlgError):
                    raise _singular(rec, float(t[k]), q, A) from None
                qdd = sol[:n]
                tau = dyn.M.dot(qdd) + dyn.n  # a.dot(b): the BLAS call of a @ b, less overhead
                if planner is not None:
                    planner.record(k, tau)
                c3 = clock()
                if qp_solve is not None:  # relative, but not inflated near rest (OSQP's absolute tolerance)
                    ref = np.asarray(qp_solve(Q, r, A, b), float)
                    worst_gap = max(worst_gap, float(np.linalg.norm(sol - ref) / max(float(np.linalg.norm(ref)), 1.0)))
            # a NaN/inf makes the sum non-finite; np.isfinite decides only then (sums overflow)
            if qdd.shape[0] < n or not (math.isfinite(sum(qdd.tolist())) or np.all(np.isfinite(qdd))):
                raise SingularityError(what=f"{rec.label}: the task matrix A", t=float(t[k]), q=q,
                                       hint="lq_solve returned a non-finite or short q̈; A has probably "
                                            "lost full row rank there (a singular configuration)")
            c3b = clock()
            if k < N:
                if not (math.isfinite(sum(tau.tolist())) or np.all(np.isfinite(tau))):
                    last = k - 1
                    divergence = DivergenceError(t=float(t[k]), q=q, cause="non-finite torque")
                    break
                try:
                    pl.step(tau, qdd)  # q̈ for the kinematic plant: it follows the command
                except DivergenceError:
                    # the plant's guard (|q̇_i| > 1e3 rad/s) fired: t_k is the last valid sample
                    last = k
                    divergence = DivergenceError(
                        t=float(t[k + 1]), q=q, cause=f"the plant's velocity guard |q̇_i| > 1e3 rad/s "
                                                      f"fired in the step from t = {t[k]:.3f} s")
            c4 = clock()
            t_model += c1 - c0
            t_build += c2 - c1
            t_solve += c3 - c2
            t_plant += c4 - c3b
            step_s[k] = c4 - c0 - (c3b - c3)  # the optional OSQP check is not part of the step
            out_q[k], out_qd[k], out_qdd[k], out_tau[k] = q, qd, qdd, tau
            out_x[k], out_xd[k] = x_k, xd_k
            if divergence is not None:
                break
            if progress is not None and (k % every == 0 or k == N):
                progress(k, N)
    except NotImplementedError as e:
        raise impl_mod.not_yet(impl, e, st.method) from None
    finally:
        wall = clock() - t_start
        pl.close()
    diverged_at = None if divergence is None else float(divergence.t)
    if divergence is not None:
        # diverged_at = the first sample whose state is invalid; the arrays end one sample earlier
        status = (f"diverged at t = {diverged_at:.3f} s ({divergence.cause}); run stopped, metrics on "
                  f"[0, {float(t[max(last, 0)]):.3f}] s")
    if last < 1:
        raise divergence
    steps = max(last, 1)
    # compiled, PD, problem and solve are one call: no split of build and solve
    us = ({"model_us": t_model, "compiled_us": t_build + t_solve} if fast is not None
          else {"model_us": t_model, "build_us": t_build, "solve_us": t_solve})
    us["plant_us"] = t_plant
    timings = {k: v / steps * 1e6 for k, v in us.items()}
    timings["controller_us"] = sum(v for k, v in timings.items() if k != "plant_us")
    timings["total_us"] = timings["controller_us"] + timings["plant_us"]
    sl = slice(0, last + 1)
    from labkit.ch3.metrics import joint_limit_violations

    q_viol = joint_limit_violations(t[sl], out_q[sl], robot.q_min, robot.q_max)
    warnings, ratio = run_warnings(robot, out_x[sl], xs_d[sl], out_tau[sl], stopped_at=diverged_at,
                                   q_violations=q_viol, t=t[sl], qd=out_qd[sl])
    if diverged_at is None and warnings:
        status = "warning: " + "; ".join(w.split(":")[0] for w in warnings)
    params = {**st.report(n), "plant": plant, "impl": str(impl), "q0": q0.tolist()}
    if planner is not None:
        params["rollout"] = planner.summary()
    return Run(robot=robot.name, task=task.name, method=rec.name, params=params, t=t[sl], q=out_q[sl],
               qd=out_qd[sl], qdd=out_qdd[sl], tau=out_tau[sl], x=out_x[sl],
               x_d=xs_d[sl], xd=out_xd[sl], xd_d=xds_d[sl], status=status,
               diverged_at=diverged_at, divergence=divergence, qp_gap=worst_gap if check_qp else None,
               timings=timings, wall=wall, step_seconds=step_s[:steps], warnings=warnings, tau_limit_ratio=ratio,
               q_limit_violations=q_viol, start_offset=start_offset)


def run_warnings(robot, x, x_d, tau, stopped_at=None, q_violations=(), t=None,
                 qd=None) -> tuple[list[str], Optional[float]]:
    """What is wrong with a run, one sentence each (its part before the first ':' fits a status line): a
    max task error above TASK_ERROR_WARN, peak |τ_i|/τ_max,i > 1, joints outside [q_min, q_max]
    (``q_violations``), and for a completed run with ``t``, ``qd`` an oscillation number above
    OSC_WARN_REL·max‖q̇‖ and OSC_WARN_ABS. None stops a run (the thesis' runs have no torque limits;
    ``stopped_at``, the divergence time, changes the wording). Returns (warnings, torque-limit ratio or
    None without limits)."""
    from labkit.ch3.metrics import task_error, tau_limit_ratio

    out = []
    e = float(np.max(task_error(x, x_d)))
    if e > TASK_ERROR_WARN:
        out.append(f"task error {e:.2g} m > {TASK_ERROR_WARN:g} m: the arm does not follow the path "
                   f"(the thesis' runs stay near 1e-4 m); a shorter sample time T_s, other task gains "
                   "Kp/Kd or a start q0 on the path usually help")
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
                       "preview in Figs. 3.6, 3.10); damping (MTND, MBPD) or a shorter preview T usually help")
    if q_violations:
        joints = ", ".join(str(v["joint"]) for v in q_violations)
        detail = "; ".join(f"joint {v['joint']} reaches {v['worst']:.4g} rad outside [{v['range'][0]:g}, "
                           f"{v['range'][1]:g}] rad, first at t = {v['first_t']:.3f} s" for v in q_violations)
        out.append(f"q outside its limits (joint{'s' if len(q_violations) > 1 else ''} {joints}): {detail}; "
                   "the run was not stopped (the plant does not enforce position limits, nor does the "
                   "controller of Ch. 3), but a real arm would hit its stops: another start q0 or path placement")
    return out, ratio


__all__ = ["PLANTS", "Run", "Settings", "simulate", "resolve", "problem_builder", "compiled_step",
           "method_values", "run_warnings", "TASK_ERROR_WARN", "OSC_WARN_REL", "OSC_WARN_ABS", "LabkitError"]
