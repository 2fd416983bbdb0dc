"""The compiled joint path: the solutions' own PGV (2.12), WPV (2.15) and ACC (2.28) integrated by
RK4 in compiled code. :func:`compiled` hands ``solutions/ex01``-``ex04`` as written, the chain model
and the RK4 loops to :func:`labkit.jit.as_written`; docs/development.md ("The compiled joint path")
says where each function comes from, when it runs and how it is checked.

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
import sys
import time
import types
import weakref
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from labkit import jit, methods

#: largest difference from the readable solution, relative to max(1, ‖value‖∞), accepted at the first
#: sample of every compiled path (else the readable integrator runs) and by the tests on whole paths
TOLERANCE = 1e-10

METHODS = ("pgv", "wpv", "acc")
CODES = {"pgv": 1, "wpv": 2, "acc": 3}  # rk4.PGV, WPV, ACC
#: the parameters each method reads (plan's names)
PARAMS = {"pgv": ("delta",), "wpv": ("gamma", "gamma_mode"),
          "acc": ("gamma", "gamma_mode", "delta2", "delta1_max", "null_damping", "kp", "kd")}
MODES = ("matrix", "elementwise")
#: what the first compilation costs, said once on stderr before it starts
COMPILE_NOTE = "about a minute or two of CPU"
STOPPED = 3  # a Run's status when the solution raised inside the compiled loop

#: the chain of each robot object (a robot file's arm may share a registered arm's name)
_CHAINS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()
_COMPILED: Optional[types.SimpleNamespace] = None
_SAID = False  # the first compilation in this process was announced


def available() -> bool:
    """The compiler is there (numba imports, its JIT is on)."""
    return jit.AVAILABLE


def compiled() -> types.SimpleNamespace:
    """:func:`labkit.jit.as_written` over ex01-ex04, the chain and RK4, once a process (``compiled().ex04_acc.acc``)."""
    global _COMPILED
    if _COMPILED is None:
        from labkit.ch2.fast import chain, rk4
        from labkit.solutions import ex01_pinv, ex02_pgv, ex03_wpv, ex04_acc

        # LLVM at -O1: these functions are LAPACK calls and loops over 2- to 7-element arrays, which
        # -O3's passes do not make faster (labkit bench --only fast); they took most of the compilation
        _COMPILED = types.SimpleNamespace(**jit.as_written(ex01_pinv, ex02_pgv, ex03_wpv, ex04_acc, chain, rk4,
                                                           opt=1))
    return _COMPILED


def _loop(method: str):
    rk4 = compiled().rk4
    return rk4.second_order if str(method).lower() == "acc" else rk4.first_order


def _entry(d, args):
    """Dispatcher ``d``'s compiled function for ``args``' types (built or loaded now; the first build says so)."""
    import numba

    global _SAID
    sig = tuple(numba.typeof(a) for a in args)
    if sig not in d.overloads and not _SAID:
        try:
            cached = d._cache._index_key(sig, d.targetctx.codegen()) in d._cache._cache_file._load_index()
        except Exception:  # another numba layout: say nothing
            cached = True
        if not cached:
            _SAID = True
            sys.stderr.write(f"labkit: compiling the Ch. 2 joint path from solutions/ex01-ex04 (numba, once for these "
                             f"sources: {COMPILE_NOTE}; cached in {jit.cache_root()})\n")
    d.compile(sig)
    return d.overloads[sig].entry_point


def ready(method: str = "acc") -> bool:
    """The compiled loop of ``method`` is built, in this process or in the disk cache for these sources."""
    if not jit.AVAILABLE:
        return False
    d = _loop(method)
    if d.overloads:
        return True
    try:  # the cache index of this function, empty when nothing is cached for these sources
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


def _get(params, name, default=None):
    if params is None:
        return default
    v = params.get(name, default) if isinstance(params, dict) else getattr(params, name, default)
    return default if v is None else v


def why_not(robot, method: str, params: Any = None) -> Optional[str]:
    """None when :func:`scheme` can compile ``method`` for ``robot``, else the reason."""
    if not jit.AVAILABLE:
        return jit.WHY_NOT
    method = str(method).lower()
    if method not in METHODS:
        return f"no compiled scheme for method {method!r} (there are {', '.join(METHODS)})"
    ch, reason = _chain(robot)
    if ch is None:
        return f"{robot.name} is not a chain the compiled model covers: {reason}"
    missing = [k for k in PARAMS[method] if _get(params, k) is None]
    if missing:
        return f"the parameters miss {', '.join(missing)}"
    if _get(params, "joint_range", 0.0):
        return "the joint-range term of (1.15) runs as written (joint_range > 0)"
    if _get(params, "gamma_mode", "matrix") not in MODES:
        return f"no compiled scheme for gamma_mode {_get(params, 'gamma_mode')!r}"
    return None


@dataclass
class Run:
    """A compiled loop's return: ``status`` (0: whole path), step ``k`` reached, samples, worst task error, why."""

    status: int
    k: int
    Q: np.ndarray
    QP: np.ndarray
    QPP: Optional[np.ndarray]
    worst: float
    reason: str = "ok"

    @property
    def ok(self) -> bool:
        return self.status == 0


class Scheme:
    """``method`` compiled with its parameters bound, on one robot and path; ``order`` 1 (q' = f(s, q))
    or 2 (q'' = f(s, q, q')). :meth:`rhs` at one point, :meth:`method_rhs` with the path values given,
    :meth:`run` the whole path (``labkit.ch2.joint_path``'s ``compiled=``)."""

    def __init__(self, robot, chain, path, method, params, par):
        self.robot, self.chain, self.path = robot, chain, path
        self.method, self.params, self.par = method, dict(params), par
        self.order = 2 if method == "acc" else 1
        self.n, self.m = chain.n, chain.m
        self._rhs: Any = None
        self._packed: tuple = ()

    def __repr__(self):
        vals = ", ".join(f"{k}={v}" for k, v in self.params.items())
        return f"Scheme({self.method}, {self.robot.name}, {vals})"

    def method_rhs(self, q, qp=None, x=None, xp=None, xpp=None) -> np.ndarray:
        """q' (PGV, WPV) or q'' (ACC) at one point, path values given; a refused state raises the solution's error."""
        if self._rhs is None:
            from labkit.ch2.fast.chain import pack

            p = self.par
            pf = np.concatenate([[p.gamma, p.delta, p.delta2, p.delta1_max], p.D.ravel(), p.Kp.ravel(), p.Kd.ravel()])
            self._packed = (pack(self.chain), self.chain.tool_link, pf, p.method, p.mode == "elementwise")
        c = np.ascontiguousarray
        z = np.zeros(self.m) if x is None or xpp is None else None
        args = self._packed + (c(q, dtype=float), np.zeros(self.n) if qp is None else c(qp, dtype=float),
                               z if x is None else c(x, dtype=float), c(xp, dtype=float),
                               z if xpp is None else c(xpp, dtype=float))
        if self._rhs is None:  # the compiled function itself: numba's dispatch would type every argument
            self._rhs = _entry(compiled().rk4.rhs_packed, args)
        return self._rhs(*args)

    def rhs(self, s, q, qp=None) -> np.ndarray:
        """The scheme's right-hand side at path parameter s (as plan's readable one)."""
        p, s = self.path, float(s)
        if self.order == 1:
            return self.method_rhs(q, xp=p.xp(s))
        return self.method_rhs(q, qp, p.x(s), p.xp(s), p.xpp(s))

    def samples(self, s: np.ndarray):
        """x, x', x'' at the grid, the half steps and the step ends: the RK4 loop's three (N, 3, m) arrays."""
        h = 1.0 / (s.size - 1)
        out = []
        for u in (s, s[:-1] + 0.5 * h, s[:-1] + h):
            a = np.empty((u.size, 3, self.m))
            for i, d in enumerate((self.path.x, self.path.xp, self.path.xpp)):
                a[:, i] = np.asarray(d(u), float).reshape(u.size, self.m)
            out.append(a)
        return out

    def _args(self, s, q0, qp0, xs, limit):
        """The loop's arguments for the grid ``s`` (``load`` compiles for exactly these types),
        and the arrays it fills: the rows Q, Q' (and Q''), the largest task error, the step."""
        N = s.size - 1
        check = xs is not None
        xs = np.ascontiguousarray(xs if check else np.zeros((N + 1, self.m)), dtype=float)
        rows = tuple(np.empty((N + 1, self.n)) for _ in range(self.order + 1))
        worst, at = np.full(1, -math.inf if check else 0.0), np.zeros(1, np.int64)
        start = (np.ascontiguousarray(q0, dtype=float),)
        if self.order == 2:
            start += (np.ascontiguousarray(qp0, dtype=float),)
        args = (self.chain, self.par, *start, 1.0 / N, *self.samples(s), check, xs, float(limit), *rows, worst, at)
        return args, rows, worst, at

    def load(self) -> float:
        """Load or build this scheme's compiled loop, so a timed :meth:`run` is the integration alone; its seconds."""
        d = _loop(self.method)
        if d.overloads:
            return 0.0
        t0 = time.perf_counter()
        _entry(d, self._args(np.linspace(0.0, 1.0, 3), np.zeros(self.n), np.zeros(self.n), None, math.inf)[0])
        return time.perf_counter() - t0

    def run(self, s, q0, qp0=None, xs=None, limit=math.inf) -> Run:
        """RK4 over the uniform grid ``s`` from q0 (q'0 for ACC); ``xs``: the task error checked against ``limit``."""
        self.load()
        args, rows, worst, at = self._args(np.asarray(s, float), q0, qp0, xs, limit)
        Q, QP, QPP = rows if self.order == 2 else rows + (None,)
        try:
            st, k = _loop(self.method)(*args)
        except Exception as e:  # noqa: BLE001 - the solution refused a state: the readable loop says why
            return Run(STOPPED, int(at[0]), Q, QP, QPP, float(worst[0]), f"{type(e).__name__}: {e}")
        reason = ("ok", "the joint path became non-finite", "the task point left the path")[int(st)]
        return Run(int(st), int(k), Q, QP, QPP, float(worst[0]), reason)


def scheme(robot, path, method: str, params: Any = None) -> Optional[Scheme]:
    """The compiled scheme of ``method`` on ``robot`` along ``path``, ``params`` (a mapping or object)
    holding its :data:`PARAMS` (null_damping: D = d·I; kp, kd: K = k·I), or None (:func:`why_not`).
    Values are not range-checked here: the readable right-hand side, called once at s = 0, refuses bad
    ones in the solution's words."""
    from labkit.ch2.fast.rk4 import Params

    method = str(method).lower()
    if why_not(robot, method, params) is not None:
        return None
    vals = {k: _get(params, k) for k in PARAMS[method]}
    try:
        num = {k: float(v) for k, v in vals.items() if k != "gamma_mode"}
    except (TypeError, ValueError):
        return None
    if not all(math.isfinite(v) for v in num.values()):
        return None
    ch, _ = _chain(robot)
    g = num.get
    par = Params(CODES[method], str(vals.get("gamma_mode", "matrix")), g("gamma", 0.0), g("delta", 0.0),
                 g("delta2", 0.0), g("delta1_max", 0.0), g("null_damping", 0.0) * np.eye(ch.n),
                 g("kp", 0.0) * np.eye(ch.m), g("kd", 0.0) * np.eye(ch.m))
    return Scheme(robot, ch, path, method, vals, par)


def kernel_of(method) -> Optional[str]:
    """The compiled scheme of a method name or record with the same step and build (a renamed PGV is PGV), or None."""
    if isinstance(method, str):
        name = method.strip().lower()
        return name if name in METHODS else None

    for name in METHODS:
        try:
            ref = methods.get(name)
        except Exception:  # noqa: BLE001 - a registry without it: no scheme
            continue
        if getattr(method, "build", None) is ref.build and getattr(method, "step", None) == ref.step:
            return name
    return None


def for_plan(robot, path, method, params: Any, impl: str = "solutions",
             fast: Optional[bool] = None):
    """(scheme, None) for labkit.ch2.plan, or (None, why not). ``method``: a name or a Ch. 2 record
    (:func:`kernel_of`); ``fast`` None: only when built (:func:`ready`), True: build if needed, False:
    never. Only ``impl="solutions"`` is compiled: a student's code always runs as written."""
    name = kernel_of(method)
    if name is None:
        return None, f"no compiled scheme for method {getattr(method, 'name', method)!r}"
    if fast is False:
        return None, "the readable joint path was asked for (fast=False)"
    if impl != "solutions":
        return None, f"impl={impl!r} runs as written (only the reference solutions are compiled)"
    reason = why_not(robot, name, params)
    if reason is not None:
        return None, reason
    if fast is None and not ready(name):
        return None, ("the compiled joint path is not built yet: `python -m labkit.ch2.fast` builds it once "
                      f"({COMPILE_NOTE}), then plans run their joint paths compiled")
    return scheme(robot, path, name, params), None


__all__ = ["scheme", "for_plan", "kernel_of", "why_not", "available", "ready", "compiled", "Scheme", "Run",
           "TOLERANCE", "METHODS"]
