"""Step 2 of Ch. 2: the time-optimal parameterization of a joint path under the torque (2.4) and
velocity (2.7) bounds (Sec. 2.2) with TOPP-RA: ``constraints``, ``solver`` (:func:`solve`), ``result``
(:class:`ToppResult`), ``phase`` (the MVCs), ``profile`` (bang-bang, Fig. 2.5), ``diagnose``.

Example:
    >>> from labkit.model.robot import load
    >>> from labkit.ch2.joint_path import JointPath
    >>> import numpy as np
    >>> s = np.linspace(0, 1, 11)
    >>> jp = JointPath(s, np.outer(s, [1.0, -0.5, 0.8]))
    >>> res = solve(load("planar3r"), jp, grid=100)
    >>> bool(res.max_tau_ratio <= 1.000001), bool(res.tf > 0)
    (True, True)
"""
from labkit.ch2.topp.phase import abc, mvc_t, mvc_torque, mvc_velocity, segment_times
from labkit.ch2.topp.profile import ARC_KINDS, ProfileArcs, bang_bang_report, profile_arcs
from labkit.ch2.topp.result import ToppResult
from labkit.ch2.topp.solver import BOUND_TOL, MAX_REFINEMENTS, refinement_text, solve

__all__ = ["solve", "ToppResult", "mvc_torque", "mvc_velocity", "mvc_t", "abc", "segment_times", "BOUND_TOL",
           "MAX_REFINEMENTS", "refinement_text", "profile_arcs", "ProfileArcs", "bang_bang_report", "ARC_KINDS"]
