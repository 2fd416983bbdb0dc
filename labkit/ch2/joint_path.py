"""Joint paths q(s), s ∈ [0, 1], from a redundancy-resolution method: q' = f(s, q) (PGV (2.12), WPV
(2.15)) or q'' = f(s, q, q') (ACC (2.24)), by classical RK4 on s_k = k Δs (the thesis: Δs = 0.001),
into a :class:`JointPath` with a not-a-knot cubic spline through ALL samples, ready for TOPP (Sec.
2.4: "all the available joint configurations samples are used within the cubic splines
interpolation"). q'' of a first-order method is the derivative of the spline through the exact q'
samples, more accurate than differences of q' or q (tests/math/test_joint_path.py compares the three).

Example:
    >>> import numpy as np
    >>> jp = integrate_first_order(lambda s, q: -q, np.array([1.0]), ds=0.01)
    >>> bool(abs(jp.q[-1, 0] - np.exp(-1.0)) < 1e-9), round(jp.length, 6)
    (True, 0.632121)
"""
from __future__ import annotations

import math
import time

import numpy as np

from labkit.errors import DivergenceError, InputError, SingularityError, WorkspaceError

__all__ = ["JointPath", "integrate_first_order", "integrate_second_order", "grid"]


class JointPath:
    """Samples of a joint path q(s) (2.1): ``s`` (N+1,), ``q``, ``qp``, ``qpp`` (N+1, n), ``spline``
    (not-a-knot ``toppra.SplineInterpolator``), ``length`` = ∫‖q'‖ ds, ``dof``, ``info`` (order,
    evaluations, wall time, largest task error); ``jp(s, order)`` evaluates the spline like a toppra path."""

    def __init__(self, s, q, qp=None, qpp=None, info=None):
        s = np.asarray(s, float)
        q = np.asarray(q, float)
        if s.ndim != 1 or s.size < 2 or np.any(np.diff(s) <= 0):
            raise InputError("joint path: s must be an increasing 1-D array of at least 2 values")
        if q.ndim != 2 or q.shape[0] != s.size:
            raise InputError(f"joint path: q must have shape ({s.size}, n), got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InputError("joint path: q has NaN or infinite samples")
        import toppra
        from scipy.integrate import simpson

        self.s, self.q = s, q
        self.dof = q.shape[1]
        self.spline = toppra.SplineInterpolator(s, q, bc_type="not-a-knot")
        self.qp = self.spline(s, 1) if qp is None else np.asarray(qp, float)
        self.qpp = self.spline(s, 2) if qpp is None else np.asarray(qpp, float)
        self.info = dict(info or {})
        self.length = float(simpson(np.linalg.norm(self.qp, axis=1), x=s))

    @property
    def path_interval(self):
        return np.array([self.s[0], self.s[-1]])

    def __call__(self, s, order=0):
        """q(s), q'(s) or q''(s) from the spline; (n,) for scalar s, (N, n) for an array."""
        return self.spline(s, order)

    def __repr__(self):
        return (f"JointPath(dof={self.dof}, samples={self.s.size}, length={self.length:.4f} rad, "
                f"q0={np.round(self.q[0], 4).tolist()}, q1={np.round(self.q[-1], 4).tolist()})")


def grid(ds: float) -> np.ndarray:
    """The uniform grid s_k = k/N on [0, 1], N = round(1/ds), or ceil(1/ds) when 1/ds is not whole (step 1/N ≤ ds)."""
    try:
        ds = float(ds)
    except (TypeError, ValueError):
        raise InputError(f"ds must be a number, got {ds!r}") from None
    if not (math.isfinite(ds) and 0 < ds <= 0.5):
        raise InputError(f"ds must be in (0, 0.5], got {ds} (the thesis uses 0.001)")
    N = round(1.0 / ds)
    if abs(N * ds - 1.0) > 1e-9:
        N = math.ceil(1.0 / ds)
    return np.linspace(0.0, 1.0, N + 1)


class _TaskCheck:
    """‖x(s) − f(q(s))‖ along the integration: WorkspaceError past ‖e(0)‖ + tol (a start offset may persist)."""

    def __init__(self, path, robot, s, q0, tol):
        if (path is None) != (robot is None):
            raise InputError("give both path and robot to check the task error, or neither")
        self.on = path is not None
        if not self.on:
            return
        if robot.m != path.m:
            raise InputError(f"the path is {path.m}-D but {robot.name}'s task is {robot.m}-D")
        self.robot = robot
        self.xs = path.x(s)  # all path points at once: one vectorized call
        self.tol = float(tol)
        self.e0 = float(np.linalg.norm(self.xs[0] - robot.fk(q0)))
        self.limit = self.e0 + self.tol
        self.worst = self.e0

    def __call__(self, k, sk, q):
        e = self.xs[k] - self.robot.fk(q)
        d = math.sqrt(e.dot(e))
        if d > self.worst:
            self.worst = d
            if d > self.limit:
                raise WorkspaceError(
                    f"the joint path cannot follow the Cartesian path at s = {sk:.4f}: the task "
                    f"point is {d:.4g} m from x(s) = {np.round(self.xs[k], 4).tolist()} (start "
                    f"offset {self.e0:.3g} m, allowed growth {self.tol:g} m)",
                    hint="the path leaves the workspace there or the method cannot track it (near a "
                         "singularity); shorten or move the path, or change the start configuration",
                    s=float(sk), q=np.array(q), x=np.array(self.xs[k]), error=d, singular=False)


def _bad(v) -> bool:
    # one dot product is the cheapest NaN/inf test of a small vector
    return not math.isfinite(v.dot(v))


def _located(exc, sk, q):
    """The method's SingularityError (or numpy's LinAlgError as one) with where it happened (s, q)."""
    q = np.array(q, float)
    if isinstance(exc, SingularityError):
        return exc.locate(s=float(sk), q=q)
    return SingularityError(f"the method hit a singular matrix ({exc})",
                            hint="the configuration is singular (J has lost rank): move the path away "
                                 "from it").locate(s=float(sk), q=q)


def _diverged(what, sk, q, s_next=None):
    step = "" if s_next is None else f" within the RK4 step to s = {s_next:.4g}"
    cause = f"the method returned NaN/inf {what}{step}"
    raise DivergenceError(cause, cause=cause, hint="usually a singular configuration or a method that "
                                                   "diverges; check the method's parameters"
                          ).locate(s=float(sk), q=np.array(q, float))


def _start(q0, robot, what="q0"):
    if robot is not None:
        return robot.check_q(q0, what)
    try:
        a = np.asarray(q0, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a list of numbers, got {q0!r}") from None
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be a nonempty vector of finite numbers, got {q0!r}")
    return a


def _qpp_from_qp(s, qp):
    """q'' of a first-order method: derivative of the not-a-knot cubic spline through q'."""
    from scipy.interpolate import CubicSpline

    return CubicSpline(s, qp, bc_type="not-a-knot", axis=0)(s, 1)


def _info(order, s, t0, task_error, compiled, note):
    """``JointPath.info`` of a path integrated by RK4 (4N + 1 evaluations) since ``t0``."""
    elapsed = time.perf_counter() - t0
    N = s.size - 1
    return {"order": order, "ds": 1.0 / N, "samples": N + 1, "evaluations": 4 * N + 1,
            "elapsed_s": elapsed, "us_per_eval": 1e6 * elapsed / (4 * N + 1),
            "max_task_error": task_error, "compiled": compiled, "compiled_note": note}


def _run_compiled(compiled, f, s, y0, check, order):
    """The joint path from a compiled scheme, or (None, why) when the readable loop must run: f refuses
    the start, the compiled first value differs from f's beyond tolerance, or the compiled loop stopped
    (the readable loop then meets the same and raises its own error)."""
    from labkit.ch2 import fast

    t0 = time.perf_counter()
    try:
        ref = np.asarray(f(0.0, *y0), dtype=float)  # the readable right-hand side checks the inputs
    except Exception:
        return None, "the readable right-hand side refused s = 0"
    run = compiled.run(s, *y0, xs=check.xs if check.on else None,
                       limit=check.limit if check.on else math.inf)
    if not run.ok:
        return None, f"the compiled loop stopped at s = {s[run.k]:.4f}: {run.reason}"
    first = run.QP[0] if order == 1 else run.QPP[0]
    if ref.shape != first.shape:
        return None, f"the readable right-hand side returns shape {ref.shape}"
    diff = float(np.abs(first - ref).max()) / max(1.0, float(np.abs(ref).max()))
    if not diff <= fast.TOLERANCE:
        return None, f"the compiled right-hand side differs from the readable one by {diff:.3g} at s = 0"
    info = _info(order, s, t0, max(check.e0, run.worst) if check.on else None, True, None)
    return JointPath(s, run.Q, run.QP, run.QPP if order == 2 else _qpp_from_qp(s, run.QP), info), None


def _rk4(f, y0, s, check):
    """Classical RK4 over the grid ``s`` of q' = f(s, q) from y0 = (q0,), or of the state y = (q, q') of
    q'' = f(s, q, q') from (q0, q'0), with the checks after every step: the states (N+1, len(y)), the
    values of f (N+1, n) and the start of the clock."""
    order, n, N = len(y0), y0[0].size, s.size - 1
    asarray = np.asarray
    if order == 1:
        def F(sk, y):
            return asarray(f(sk, y), dtype=float)
    else:
        def F(sk, y):  # (q, q')' = (q', q'')
            return np.concatenate([y[n:], asarray(f(sk, y[:n], y[n:]), dtype=float)])
    what, moved = ("q'", "q") if order == 1 else ("q''", "q, q'")
    h = 1.0 / N
    h2, h6 = 0.5 * h, h / 6.0
    Y = np.empty((N + 1, order * n))
    D = np.empty((N + 1, n))
    t0 = time.perf_counter()
    y = np.concatenate(y0)
    Y[0] = y
    sk = 0.0
    sl = s.tolist()  # Python floats: the same numbers, cheaper to index and add
    try:
        k1 = np.asarray(f(0.0, *(v.copy() for v in y0)), dtype=float)
        if k1.shape != (n,):
            raise InputError(f"the method must return {what} of shape ({n},), got {k1.shape}")
        if order == 2:
            k1 = np.concatenate([y0[1], k1])
        for k in range(N):
            sk = sl[k]
            if _bad(k1[-n:]):
                _diverged(what, sk, y[:n])
            D[k] = k1[-n:]
            k2 = F(sk + h2, y + h2 * k1)
            k3 = F(sk + h2, y + h2 * k2)
            k4 = F(sk + h, y + h * k3)
            y = y + h6 * (k1 + 2.0 * (k2 + k3) + k4)
            if _bad(y[:n]) or (order == 2 and _bad(y[n:])):
                _diverged(moved, sk, Y[k, :n], sl[k + 1])
            Y[k + 1] = y
            if check.on:
                check(k + 1, sl[k + 1], y[:n])
            sk = sl[k + 1]
            k1 = F(sk, y)
        if _bad(k1[-n:]):
            _diverged(what, sk, y[:n])
        D[N] = k1[-n:]
    except (SingularityError, np.linalg.LinAlgError) as exc:
        raise _located(exc, sk, y[:n]) from (None if isinstance(exc, SingularityError) else exc)
    return Y, D, t0


def _prepare(f, s, y0, path, robot, task_tol, compiled):
    """The task check and, with ``compiled``, the compiled path (or None and why not)."""
    check = _TaskCheck(path, robot, s, y0[0], task_tol)
    jp, why = (None, None) if compiled is None else _run_compiled(compiled, f, s, y0, check, len(y0))
    return check, jp, why


def integrate_first_order(f, q0, ds=1e-3, path=None, robot=None, task_tol=0.01,
                          compiled=None, samples=False) -> JointPath | tuple:
    """Integrate q' = f(s, q) from q(0) = q0 over s ∈ [0, 1] by RK4 (PGV (2.12), WPV (2.15)). With ``path``
    and ``robot`` the task error ‖x(s) − f(q(s))‖ is checked at every sample (WorkspaceError beyond
    ``task_tol`` m of growth); the method's singular J re-raises as SingularityError with s, NaN/inf as
    DivergenceError. ``compiled``: a labkit.ch2.fast scheme of the same f (``info["compiled_note"]``
    says why this loop ran instead). ``samples``: only (s, q), no spline, q'' or length (the grader's
    child sends back nothing else, and then never imports toppra or scipy).

    Example:
        >>> import numpy as np
        >>> jp = integrate_first_order(lambda s, q: np.array([1.0, 2 * s]), [0.0, 0.0], ds=0.1)
        >>> np.round(jp.q[-1], 12).tolist(), np.round(jp.qpp[5], 9).tolist()
        ([1.0, 1.0], [0.0, 2.0])
    """
    s = grid(ds)
    q0 = _start(q0, robot)
    check, jp, why = _prepare(f, s, (q0,), path, robot, task_tol, compiled)
    if jp is not None:
        return (jp.s, jp.q) if samples else jp
    Q, QP, t0 = _rk4(f, (q0,), s, check)
    if samples:
        return s, Q
    info = _info(1, s, t0, check.worst if check.on else None, False, why)
    return JointPath(s, Q, QP, _qpp_from_qp(s, QP), info)


def integrate_second_order(f, q0, qp0, ds=1e-3, path=None, robot=None,
                           task_tol=0.01, compiled=None, samples=False) -> JointPath | tuple:
    """Integrate q'' = f(s, q, q') from (q0, q'0) by RK4 (ACC (2.24)); q'' samples are the method's own.
    Checks, errors, ``compiled`` and ``samples`` as in :func:`integrate_first_order`.

    Example:
        >>> import numpy as np
        >>> jp = integrate_second_order(lambda s, q, qp: -q, [1.0], [0.0], ds=0.01)
        >>> bool(abs(jp.q[-1, 0] - np.cos(1.0)) < 1e-9)
        True
    """
    s = grid(ds)
    q0 = _start(q0, robot)
    n = q0.size
    qp0 = _start(qp0, None, "qp0")
    if qp0.size != n:
        raise InputError(f"qp0 must have {n} entries like q0, got {qp0.size}")
    check, jp, why = _prepare(f, s, (q0, qp0), path, robot, task_tol, compiled)
    if jp is not None:
        return (jp.s, jp.q) if samples else jp
    Y, QPP, t0 = _rk4(f, (q0, qp0), s, check)
    if samples:
        return s, Y[:, :n].copy()
    info = _info(2, s, t0, check.worst if check.on else None, False, why)
    return JointPath(s, Y[:, :n].copy(), Y[:, n:].copy(), QPP, info)
