"""The compiled joint-path schemes: PGV (2.12), WPV (2.15) and ACC (2.28) integrated by RK4 in
compiled code, for sweeps and tuning runs that plan hundreds of paths.

The reference math stays in ``solutions/`` (readable, what students learn from); this package
holds a second, compiled copy of it (numba), used only for ``--impl solutions``, and proves
itself against the readable one:

* the model terms (f, J, M, ∂M/∂q, ∂J/∂q, J'q') come from the same Pinocchio model
  (:mod:`labkit.ch2.fast.chain`), and the tests hold them against Pinocchio to rounding;
* the right-hand sides (:mod:`labkit.ch2.fast.kernels`) follow the solutions step by step, with
  the solutions' thresholds, and the tests hold whole joint paths against the readable
  integrator to :data:`TOLERANCE` on every robot, method and reading of (2.17);
* at run time the first value of every compiled path is compared with the readable right-hand
  side at s = 0 (one readable call); a difference beyond :data:`TOLERANCE` hands the path to the
  readable integrator;
* anything the solutions would refuse (a singular J, Q_γ out of range, a path that leaves the
  workspace, a diverging state) stops the compiled loop, and the readable integrator then runs
  the same path and raises its own error with its own words.

Where no scheme exists, :func:`scheme` returns None and :func:`why_not` says why: numba missing,
a robot that is not a serial chain of revolute joints about a frame axis, an unknown method.

Example:
    >>> import numpy as np
    >>> from labkit.model.robot import load
    >>> from labkit.paths import Line
    >>> r = load("planar3r")
    >>> sch = scheme(r, Line((0, 1.2), (0.75, 0.2)), "wpv", {"gamma": 1.3, "gamma_mode": "matrix"})
    >>> sch.order, sch.method
    (1, 'wpv')
    >>> qp = sch.rhs(0.0, np.full(3, np.pi / 4))
    >>> bool(np.allclose(r.J(np.full(3, np.pi / 4)) @ qp, [0.75, -1.0]))
    True
"""
from __future__ import annotations

import math
import time
import weakref
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from labkit.ch2.fast import jit
from labkit.ch2.fast import kernels as K

#: largest difference from the readable solution accepted, relative to max(1, ‖value‖∞): at the
#: first sample of every compiled path (else the readable integrator runs), and in the tests for
#: whole paths
TOLERANCE = 1e-10

METHODS = tuple(K.METHOD_CODES)
#: the parameters each method reads (plan's names)
PARAMS = {"pgv": ("delta",), "wpv": ("gamma", "gamma_mode"),
          "acc": ("gamma", "gamma_mode", "delta2", "delta1_max", "damping", "kp", "kd")}

#: the chain of each robot object (a robot file's arm may share a registered arm's name)
_CHAINS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def available() -> bool:
    """The compiler is there (numba imports)."""
    return jit.AVAILABLE


def ready(method: str = "acc") -> bool:
    """The compiled loop of ``method`` is built: in this process, or in numba's on-disk cache for
    these sources (loading it then takes about a second, building it a minute or more, once)."""
    if not jit.AVAILABLE:
        return False
    from labkit.ch2.fast import rk4

    d = rk4.second_order if str(method).lower() == "acc" else rk4.first_order
    if d.overloads:
        return True
    try:  # numba's cache index of this function, empty when missing or built from other sources
        return bool(d._cache._cache_file._load_index())
    except Exception:  # another numba layout: say "not built", the readable path runs
        return False


def _chain(robot):
    from labkit.ch2.fast import chain as C

    try:
        return _CHAINS[robot]
    except (KeyError, TypeError):
        pass
    reason = C.why_not(robot)
    out = (None, reason) if reason else (C.chain_of(robot), None)
    try:
        _CHAINS[robot] = out
    except TypeError:  # not weak-referenceable: no cache
        pass
    return out


def why_not(robot, method: str, params: Any = None) -> Optional[str]:
    """None when :func:`scheme` can compile ``method`` for ``robot``, else the reason."""
    if not jit.AVAILABLE:
        return jit.WHY_NOT
    if str(method).lower() not in K.METHOD_CODES:
        return f"no compiled scheme for method {method!r} (there are {', '.join(METHODS)})"
    ch, reason = _chain(robot)
    if ch is None:
        return f"{robot.name} is not a chain the compiled model covers: {reason}"
    missing = [k for k in PARAMS[str(method).lower()] if _get(params, k) is None]
    if missing:
        return f"the parameters miss {', '.join(missing)}"
    mode = _get(params, "gamma_mode", "matrix")
    if mode not in K.MODE_CODES:
        return f"no compiled scheme for gamma_mode {mode!r}"
    if _thresholds() is None:
        return "the solutions' thresholds (ex01_pinv.RCOND, ex03_wpv.POW_RANGE) are not found"
    return None


def _get(params, name, default=None):
    if params is None:
        return default
    if isinstance(params, dict):
        v = params.get(name, default)
    else:
        v = getattr(params, name, default)
    return default if v is None else v


def _thresholds():
    """(RCOND, POW_RANGE) of the readable solutions, so that both decide alike."""
    from labkit import impl

    try:
        sol = impl.load("solutions")
        rcond = float(sol.ex01_pinv.RCOND)
        lo, hi = (float(v) for v in sol.ex03_wpv.POW_RANGE)
    except Exception:  # a reorganized solution: no compiled scheme rather than a wrong one
        return None
    return rcond, (lo, hi)


@dataclass
class Run:
    """What a compiled loop returned: ``status`` (0 = the whole path), the step ``k`` where it
    stopped, the samples and the largest task error seen."""

    status: int
    k: int
    Q: np.ndarray
    QP: np.ndarray
    QPP: Optional[np.ndarray]
    worst: float

    @property
    def ok(self) -> bool:
        return self.status == K.OK

    @property
    def reason(self) -> str:
        return K.REASONS.get(self.status, f"status {self.status}")


class Scheme:
    """A compiled joint-path scheme: ``method`` with its parameters bound, on one robot and path.

    ``order`` is 1 (q' = f(s, q): PGV, WPV) or 2 (q'' = f(s, q, q'): ACC). :meth:`rhs` evaluates
    the right-hand side at one point (path sampled in Python), :meth:`method_rhs` the method with
    the path values given (as the solution's function takes them), :meth:`run` integrates the
    whole path (what ``labkit.ch2.joint_path`` calls with ``compiled=``).
    """

    def __init__(self, robot, chain, path, method, mode, params, ints, par):
        self.robot, self.chain, self.path = robot, chain, path
        self.method, self.mode, self.params = method, mode, dict(params)
        self.order = 2 if method == "acc" else 1
        self.n, self.m = chain.n, chain.m
        self._geo = K.pack_chain(chain)
        self._ints = ints
        self._par = par

    def __repr__(self):
        vals = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"Scheme({self.method}, {self.robot.name}, {vals})"

    # -- one call --------------------------------------------------------------------------------
    def method_rhs(self, q, qp=None, x=None, xp=None, xpp=None, out=None) -> np.ndarray:
        """q' (PGV, WPV: from q and x') or q'' (ACC: from q, q', x, x', x'') at one point.
        A state the solution would refuse raises ValueError with the reason (the solution's own
        error says more: call it)."""
        n, m = self.n, self.m
        q = np.ascontiguousarray(q, dtype=float)
        z = np.zeros(m)
        qp = np.zeros(n) if qp is None else np.ascontiguousarray(qp, dtype=float)
        x = z if x is None else np.ascontiguousarray(x, dtype=float)
        xpp = z if xpp is None else np.ascontiguousarray(xpp, dtype=float)
        xp = np.ascontiguousarray(xp, dtype=float)
        out = np.empty(n) if out is None else out
        st = K.rhs_packed(self._geo, self._ints, self._par, q, qp, x, xp, xpp, out)
        if st != K.OK:
            raise ValueError(K.REASONS.get(st, f"status {st}"))
        return out

    def rhs(self, s, q, qp=None) -> np.ndarray:
        """The scheme's right-hand side at path parameter s (as plan's readable one)."""
        p = self.path
        s = float(s)
        if self.order == 1:
            return self.method_rhs(q, xp=np.asarray(p.xp(s), float))
        return self.method_rhs(q, qp, np.asarray(p.x(s), float), np.asarray(p.xp(s), float),
                               np.asarray(p.xpp(s), float))

    # -- a whole path ----------------------------------------------------------------------------
    def load(self) -> float:
        """Make this scheme's compiled loop ready in this process (load it from numba's on-disk
        cache, or build it) without running it, so that a timed :meth:`run` is the integration
        alone; the seconds it took (0.0 when it was ready already)."""
        from labkit.ch2.fast import rk4

        d = rk4.second_order if self.order == 2 else rk4.first_order
        if d.overloads:
            return 0.0
        import numba

        t0 = time.perf_counter()
        n, m, N = self.n, self.m, 2
        vec, rows, path = np.zeros(n), np.zeros((N + 1, n)), np.zeros((N, 3, m))
        head = (self._geo, self._ints, self._par, vec) + ((vec,) if self.order == 2 else ())
        tail = (0.5, np.zeros((N + 1, 3, m)), path, path, True, np.zeros((N + 1, m)), 1.0,
                rows, rows) + ((rows,) if self.order == 2 else ()) + (np.zeros(1),)
        d.compile(tuple(numba.typeof(a) for a in head + tail))  # the types run() passes
        return time.perf_counter() - t0

    def samples(self, s: np.ndarray):
        """x, x', x'' at the grid, the half steps and the step ends, as the RK4 loop needs them:
        three (N, 3, m) arrays."""
        h = 1.0 / (s.size - 1)
        pts = (s, s[:-1] + 0.5 * h, s[:-1] + h)
        out = []
        for u in pts:
            a = np.empty((u.size, 3, self.m))
            a[:, 0] = np.asarray(self.path.x(u), float).reshape(u.size, self.m)
            a[:, 1] = np.asarray(self.path.xp(u), float).reshape(u.size, self.m)
            a[:, 2] = np.asarray(self.path.xpp(u), float).reshape(u.size, self.m)
            out.append(a)
        return out

    def run(self, s, q0, qp0=None, xs=None, limit=math.inf) -> Run:
        """RK4 over the grid ``s`` (uniform, s[0] = 0, s[-1] = 1) from q0 (and q'0 for ACC).
        With ``xs`` (the path at the grid) the task error is checked against ``limit``."""
        from labkit.ch2.fast import rk4

        s = np.asarray(s, float)
        N = s.size - 1
        h = 1.0 / N
        G, H, E = self.samples(s)
        n = self.n
        q0 = np.ascontiguousarray(q0, dtype=float)
        check = xs is not None
        xs = np.ascontiguousarray(xs if check else np.zeros((N + 1, self.m)), dtype=float)
        Q = np.empty((N + 1, n))
        QP = np.empty((N + 1, n))
        worst = np.zeros(1)
        if check:
            worst[0] = -math.inf
        if self.order == 1:
            st, k = rk4.first_order(self._geo, self._ints, self._par, q0, h, G, H, E, check, xs,
                                    float(limit), Q, QP, worst)
            return Run(int(st), int(k), Q, QP, None, float(worst[0]))
        QPP = np.empty((N + 1, n))
        qp0 = np.ascontiguousarray(qp0, dtype=float)
        st, k = rk4.second_order(self._geo, self._ints, self._par, q0, qp0, h, G, H, E, check, xs,
                                 float(limit), Q, QP, QPP, worst)
        return Run(int(st), int(k), Q, QP, QPP, float(worst[0]))


def scheme(robot, path, method: str, params: Any = None) -> Optional[Scheme]:
    """The compiled scheme of ``method`` ("pgv", "wpv", "acc") on ``robot`` along ``path`` with
    ``params`` (a mapping, or an object such as a method record's parameters, holding the method's
    :data:`PARAMS`: delta; gamma, gamma_mode; delta2, delta1_max, damping (D = d·I), kp, kd
    (Kp = kp·I, Kd = kd·I)), or None when there is none (:func:`why_not` says why).

    The values are not range-checked here: the readable right-hand side, which the integrator
    calls once at s = 0, checks them and refuses bad ones in the solution's words."""
    method = str(method).lower()
    if why_not(robot, method, params) is not None:
        return None
    vals = {k: _get(params, k) for k in PARAMS[method]}
    if any(v is None for v in vals.values()):
        return None
    mode = vals.get("gamma_mode", "matrix")
    try:
        num = {k: float(v) for k, v in vals.items() if k != "gamma_mode"}
    except (TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in num.values()):
        return None
    ch, _ = _chain(robot)
    n, m = ch.n, ch.m
    rcond, pow_range = _thresholds()
    g = num.get
    par = K.pack_params(n, m, g("gamma", 0.0), g("delta", 0.0), g("delta2", 0.0),
                        g("delta1_max", 0.0), g("damping", 0.0) * np.eye(n),
                        g("kp", 0.0) * np.eye(m), g("kd", 0.0) * np.eye(m), rcond, pow_range)
    ints = np.array([K.METHOD_CODES[method], K.MODE_CODES[mode], ch.tool_link, m], dtype=np.int64)
    return Scheme(robot, ch, path, method, mode, vals, ints, par)


def kernel_of(method) -> Optional[str]:
    """The compiled kernel ("pgv", "wpv", "acc") of a method given by name, or by its Ch. 2
    record: the kernel whose record has the same exercise step and the same build (a renamed
    copy of PGV is PGV); None when there is none."""
    if isinstance(method, str):
        name = method.strip().lower()
        return name if name in K.METHOD_CODES else None
    from labkit import methods

    for name in K.METHOD_CODES:
        try:
            ref = methods.get(name)
        except Exception:  # noqa: BLE001 - a registry without it: no kernel
            continue
        if getattr(method, "build", None) is ref.build and getattr(method, "step", None) == ref.step:
            return name
    return None


def for_plan(robot, path, method, params: Any, impl: str = "solutions",
             fast: Optional[bool] = None):
    """(scheme, why) for labkit.ch2.plan: the compiled scheme of ``method`` (a name or a Ch. 2
    record, see :func:`kernel_of`), or None and the reason there is none. ``fast`` None: only
    when the kernels are built already (:func:`ready`; ``make setup`` and ``python -m
    labkit.ch2.fast`` build them), True: build them if needed, False: never. Only
    ``impl="solutions"`` has a compiled copy: a student's code always runs as written."""
    kernel = kernel_of(method)
    if kernel is None:
        return None, f"no compiled scheme for method {getattr(method, 'name', method)!r}"
    method = kernel
    if fast is False:
        return None, "the readable joint path was asked for (fast=False)"
    if impl != "solutions":
        return None, f"impl={impl!r} runs as written (only the reference solutions have a compiled copy)"
    reason = why_not(robot, method, params)
    if reason is not None:
        return None, reason
    if fast is None and not ready(method):
        return None, ("the compiled kernels are not built yet: `python -m labkit.ch2.fast` builds "
                      "them once (a minute or more), then plans run their joint paths compiled")
    return scheme(robot, path, method, params), None


__all__ = ["scheme", "for_plan", "kernel_of", "why_not", "available", "ready", "Scheme", "Run", "TOLERANCE",
           "METHODS"]
