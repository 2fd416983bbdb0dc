"""The bounds of Sec. 2.2 as toppra constraints, |τ| ≤ τ_lim (2.4) and |q̇| ≤ q̇_lim (2.7), and their checks."""
from __future__ import annotations

import math

import numpy as np
import toppra.constraint as tc

from labkit.errors import InputError


def path_of(jpath):
    """The toppra geometric path of a JointPath (or a toppra path given directly)."""
    p = getattr(jpath, "spline", jpath)
    if not hasattr(p, "path_interval") or not callable(p):
        raise InputError("TOPP needs a labkit JointPath (or a toppra geometric path), got "
                         f"{type(jpath).__name__}")
    return p


def limits(robot, tau_scale, qd_scale):
    for name, v in (("tau_scale", tau_scale), ("qd_scale", qd_scale)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or \
                not math.isfinite(v) or v <= 0:
            raise InputError(f"{name} must be a number > 0 (the thesis' experiments use 0.95), "
                             f"got {v!r}")
    tau = float(tau_scale) * np.asarray(robot.tau_max, float)
    qd = float(qd_scale) * np.asarray(robot.qd_max, float)
    if np.any(tau <= 0) or np.any(qd <= 0):
        raise InputError(f"{robot.name}: torque and velocity limits must be positive, got "
                         f"tau_max={tau.tolist()}, qd_max={qd.tolist()}")
    return tau, qd


def inv_dyn(robot):
    """τ = rnea(q, q̇, q̈) as a bare Pinocchio call for a labkit Robot (a fresh array: no copy), 3x cheaper
    than the checked wrapper; TOPP calls it 3(N+1) times a solve, the resampling 10N more."""
    model, data = getattr(robot, "model", None), getattr(robot, "data", None)
    if model is not None and data is not None and hasattr(model, "nv"):
        import pinocchio as pin

        rnea = pin.rnea
        return lambda q, v, a: rnea(model, data, q, v, a)
    return robot.rnea


def constraints(robot, tau_lim, qd_lim, velocity_limits, scheme):
    """The toppra constraints: |τ| ≤ τ_lim (2.3), along the path (2.4), and optionally |q̇| ≤ q̇_lim (2.7)."""
    torque = tc.JointTorqueConstraint(inv_dyn(robot), np.vstack([-tau_lim, tau_lim]).T, np.zeros(tau_lim.size),
                                      discretization_scheme=scheme)
    return [tc.JointVelocityConstraint(np.vstack([-qd_lim, qd_lim]).T), torque] if velocity_limits else [torque]
