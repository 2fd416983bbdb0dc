"""One control step of Ch. 3 in compiled code, made of the solutions' own functions.

:func:`steps` hands ``solutions/ex05_lq.py`` ... ``ex09_mbpd.py`` and this module to
:func:`labkit.jit.as_written`, so a step is the reference itself: ``task_accel`` (3.12), the
method's problem (``mtn_problem`` (3.11), ``mtnd_problem`` (3.26), ``mbp_problem`` (3.17)-(3.21),
``mbpd_problem`` (3.27)), ``lq_solve`` (3.8), then τ_k = M_k q̈_k + n_k (3.1b), with the model terms
from the compiled chain (:func:`labkit.ch2.fast.chain.dynamics_terms`) inside the same call, at
(q_k, q̇_k) and for a preview method at the k+ state of ``_preview_state``, ``_preview_drift``
(3.15)-(3.16): one compiled call from state to torque. Only ``impl="solutions"`` on a revolute chain
runs here; a student's code runs as written, and the handout has no such module.

Every step takes ``(geo, shape, gravity, q, q̇, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, T, Dk, Dk1, wk,
wk1) -> (q̈_k, τ_k, x_k, ẋ_k)`` (``geo, shape``: the chain packed by :func:`chain`) and ignores what
its method does not use.

Example:
    >>> import numpy as np
    >>> from labkit.model.robot import load
    >>> r = load("planar3r-hs")
    >>> q, qd = r.home, np.array([0.1, -0.2, 0.3])
    >>> d = r.dynamics(q, qd)
    >>> I, z, D = np.eye(2), np.zeros(2), np.zeros((3, 3))
    >>> qdd, tau, x, xd = steps()["mtn"](*chain(r), q, qd, z, d.xd, d.x, I, I, z, 0.0, D, D, 1.0, 1.0)  # on the path
    >>> bool(np.allclose(qdd, lq_solve(*mtn_problem(d, z))) and np.allclose(tau, d.M @ qdd + d.n))
    True
"""
from __future__ import annotations

import dataclasses
import sys
import time
from typing import NamedTuple

import numpy as np

from labkit import impl
from labkit.ch2.fast import chain as _chain
from labkit.ch2.fast.chain import dynamics_terms, preview_terms, unpack
from labkit.model.robot import Dynamics

#: the reference's step modules, through the one switch; the names the steps below call
_REF = impl.load("solutions")
MODULES = (_chain, _REF.ex01_pinv, _REF.ex05_lq, _REF.ex06_mtn, _REF.ex07_mtnd, _REF.ex08_mbp, _REF.ex09_mbpd,
           _REF.ex10_adaptive)
lq_solve, task_accel, mtn_problem = _REF.ex05_lq.lq_solve, _REF.ex06_mtn.task_accel, _REF.ex06_mtn.mtn_problem
mtnd_problem, mbp_problem, mbpd_problem = (_REF.ex07_mtnd.mtnd_problem, _REF.ex08_mbp.mbp_problem,
                                           _REF.ex09_mbpd.mbpd_problem)
adaptive_problem = _REF.ex10_adaptive.adaptive_problem
# what ex08's preview_quantities composes (private there: a part of that exercise, not one of its own)
_preview_state, _preview_drift = _REF.ex08_mbp._preview_state, _REF.ex08_mbp._preview_drift


#: :class:`labkit.model.robot.Dynamics` (a dataclass) as a NamedTuple, which numba takes
Terms = NamedTuple("Terms", [(f.name, np.ndarray) for f in dataclasses.fields(Dynamics)])


def chain(robot) -> tuple:
    """``(geo, shape, gravity)`` of the steps: the robot's chain packed in one array (one array to
    unbox a call, :func:`labkit.ch2.fast.chain.pack`), (n, m, tool link), Pinocchio's gravity."""
    ch = _chain.chain_of(robot)
    return (_chain.pack(ch), np.array([ch.n, ch.m, ch.tool_link], np.int64),
            np.array(robot.model.gravity.linear, float))


# -- the compiled steps ----------------------------------------------------------------------------
def _state(geo, shape, gravity, q, qd):
    """The chain and ``robot.dynamics(q, q̇)`` as :class:`Terms`, from the compiled chain."""
    ch = unpack(geo, shape[0], shape[1], shape[2])
    x, xd, J, h, M, S, g, n = dynamics_terms(ch, gravity, q, qd)
    return ch, Terms(q, qd, x, xd, J, h, M, S, g, n)


def _plus(ch, gravity, dyn, T):
    """The k+ terms of the reference's ``preview_quantities`` (3.15)-(3.16), from the chain."""
    M, S, g, J = preview_terms(ch, gravity, _preview_state(dyn, T), dyn.qd)
    return M, S, g, J, _preview_drift(dyn, J, T)


def _plus_set(ch, gravity, dyn, windows):
    """The reference's ``preview_set`` (ex10): the k+ terms of every window, stacked."""
    nw, nq, m = windows.shape[0], dyn.q.shape[0], dyn.J.shape[0]
    Mp, Sp, gp = np.empty((nw, nq, nq)), np.empty((nw, nq, nq)), np.empty((nw, nq))
    Jp, hp = np.empty((nw, m, nq)), np.empty((nw, m))
    for j in range(nw):
        M, S, g, J, h = _plus(ch, gravity, dyn, windows[j])
        Mp[j], Sp[j], gp[j], Jp[j], hp[j] = M, S, g, J, h
    return Mp, Sp, gp, Jp, hp


def _applied(dyn, Q, r, A, b):
    """q̈_k, the first n entries of the solution (3.8), τ_k = M_k q̈_k + n_k (3.1b), and the task
    point and velocity of the state (what the loop records)."""
    qdd = lq_solve(Q, r, A, b)[:dyn.M.shape[0]]
    return qdd, dyn.M.dot(qdd) + dyn.n, dyn.x, dyn.xd


def mtn(geo, shape, gravity, q, qd, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, T, Dk, Dk1, wk, wk1):
    ch, dyn = _state(geo, shape, gravity, q, qd)
    Q, r, A, b = mtn_problem(dyn, task_accel(xdd_d, xd_d, x_d, dyn.xd, dyn.x, Kp, Kd))
    return _applied(dyn, Q, r, A, b)


def mtnd(geo, shape, gravity, q, qd, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, T, Dk, Dk1, wk, wk1):
    ch, dyn = _state(geo, shape, gravity, q, qd)
    Q, r, A, b = mtnd_problem(dyn, task_accel(xdd_d, xd_d, x_d, dyn.xd, dyn.x, Kp, Kd), Dk)
    return _applied(dyn, Q, r, A, b)


def mbp(geo, shape, gravity, q, qd, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, T, Dk, Dk1, wk, wk1):
    ch, dyn = _state(geo, shape, gravity, q, qd)
    xdd_k = task_accel(xdd_d, xd_d, x_d, dyn.xd, dyn.x, Kp, Kd)
    Q, r, A, b = mbp_problem(dyn, _plus(ch, gravity, dyn, T), xdd_k, xdd_d1, T, wk, wk1)
    return _applied(dyn, Q, r, A, b)


def mbpd(geo, shape, gravity, q, qd, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, T, Dk, Dk1, wk, wk1):
    ch, dyn = _state(geo, shape, gravity, q, qd)
    xdd_k = task_accel(xdd_d, xd_d, x_d, dyn.xd, dyn.x, Kp, Kd)
    Q, r, A, b = mbpd_problem(dyn, _plus(ch, gravity, dyn, T), xdd_k, xdd_d1, T, Dk, Dk1, wk, wk1)
    return _applied(dyn, Q, r, A, b)


def ambpd(geo, shape, gravity, q, qd, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, windows, Dk, Dk1, wk, wk1, eta, v0,
          families):
    """A-MBPD (ex10): the k+ terms of every window, ``xdd_d1`` (J, m); the windows, the admission rule
    and the families (A.1)-(A.4), (A.6) in place of T."""
    ch, dyn = _state(geo, shape, gravity, q, qd)
    xdd_k = task_accel(xdd_d, xd_d, x_d, dyn.xd, dyn.x, Kp, Kd)
    Q, r, A, b, T = adaptive_problem(dyn, _plus_set(ch, gravity, dyn, windows), xdd_k, xdd_d1, windows, Dk, Dk1,
                                     wk, wk1, eta, v0, families)
    return _applied(dyn, Q, r, A, b)


# -- building them -------------------------------------------------------------------------------
_STEPS: dict = {}
#: the methods that have a compiled step (the names of the functions above)
METHODS = ("mtn", "mtnd", "mbp", "mbpd", "ambpd")


def steps() -> dict:
    """The compiled step of each method in :data:`METHODS` by name (compiled or loaded at first call)."""
    if not _STEPS:
        from labkit import jit

        # LLVM at -O1, as the Ch. 2 path: -O3 made a step a few per cent faster for a build half as long
        # again, which lies on the path of every fresh make test (the measurements: docs/development.md)
        ns = jit.as_written(*MODULES, sys.modules[__name__], opt=1)
        _STEPS.update({m: getattr(ns[__name__.rsplit(".", 1)[-1]], m) for m in METHODS})
    return _STEPS


def ready(method: str) -> bool:
    """The compiled step of ``method`` is built, in this process or in the disk cache for these sources."""
    d = steps()[method]
    if d.overloads:
        return True
    try:  # the cache index of this function, empty when nothing is cached for these sources
        return bool(d._cache._cache_file._load_index())
    except Exception:  # another numba layout: say "not built", the steps run as written
        return False


def controller(robot, st):
    """``step(q, q̇, xdd_d, xd_d, x_d, xdd_d1) -> (q̈_k, τ_k, x_k, ẋ_k)`` for ``st``'s method and parameters,
    one compiled call from state to torque, on a chain (:func:`labkit.ch2.fast.chain.why_not`)."""
    from labkit.ch3.methods import step_args

    fast, Kp, Kd, args = steps()[st.method.name], st.Kp, st.Kd, step_args(robot, st.params)
    if st.windows is not None:  # A-MBPD: the windows, the admission rule (η, v₀) and the families, in place of T
        p = st.params
        args = (np.asarray(st.windows, float),) + args[1:] + (float(p.eta), float(p.v0), p.candidate_families())
    model = chain(robot)

    def step(q, qd, xdd_d, xd_d, x_d, xdd_d1):
        return fast(*model, q, qd, xdd_d, xd_d, x_d, Kp, Kd, xdd_d1, *args)

    return step


def first_call(label: str, call, cached: bool):
    """``call()``; a step not ``cached`` (numba compiles it now, once) says so on stderr before and how
    long it took after; a cached one says nothing."""
    if cached:
        return call()
    sys.stderr.write(f"labkit: compiling the {label} control step from the solutions (numba; once, "
                     f"then cached) ...\n")
    start = time.perf_counter()
    try:
        return call()
    finally:
        sys.stderr.write(f"labkit: compiled the {label} step in {time.perf_counter() - start:.1f} s\n")


__all__ = ["METHODS", "MODULES", "Terms", "chain", "controller", "first_call", "ready", "steps"]


if __name__ == "__main__":  # make test: build every compiled step once (or load it), so no test pays for it
    from labkit.ch3.loop import simulate

    t0 = time.perf_counter()
    for m in METHODS:
        simulate("planar3r-hs", "long", m, plant="model", tf=0.002, compiled=True)
    print(f"labkit.ch3.compiled: the compiled control steps are ready in {time.perf_counter() - t0:.1f} s")
