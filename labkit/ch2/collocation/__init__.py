"""Global minimum-time point-to-point motion (2.31) by direct collocation (CasADi + IPOPT):
:mod:`~labkit.ch2.collocation.symbolic` (symbolic dynamics), :mod:`~labkit.ch2.collocation.nlp`
(guess, transcription, :func:`min_time_ptp`), :mod:`~labkit.ch2.collocation.verify` (the
independent check, the paths handed to the two-step methods, TOPP on the optimum).

The thesis (Sec. 2.3, Fig. 2.3) solves (2.31) from q0 at rest to f(q(t_f)) = x_f (2.32)/(2.34) or
q(t_f) = q_f (2.35), reads off the Cartesian curve of the optimum (:func:`cartesian_path_of`) and
hands it to ACC/WPV/PGV. It used OptimTraj (MATLAB); here, in CasADi: state χ = (q, q̇), control τ,
N intervals h = t_f / N with t_f a variable; τ = M(q) q̈ + n(q, q̇) imposed implicitly with q̈ a
variable (no symbolic inverse); ``"trapezoidal"`` (τ piecewise linear) or ``"hermite-simpson"``
(separated form, τ piecewise quadratic). M and n are closed-form for planar arms
(:func:`planar_arm_dynamics`) and a symbolic RNEA over Pinocchio's tree otherwise
(:func:`rnea_dynamics`: ``pinocchio.casadi`` is not in the pin wheel). IPOPT finds a *local*
optimum ("global": not restricted to a path), from a straight joint line to the IK solution of x_f
nearest q0.
"""
from labkit.ch2.collocation.nlp import (CollocationResult, ik_closest, min_time_ptp,  # noqa: F401
                                        straight_line_guess)
from labkit.ch2.collocation.symbolic import (SCHEMES, SymbolicModel, planar_arm_dynamics,  # noqa: F401
                                             planar_fk_sx, rnea_dynamics, rnea_fk_sx, rnea_sx, symbolic_model)
from labkit.ch2.collocation.verify import cartesian_path_of, check_solution, joint_path_of, topp_gap  # noqa: F401

__all__ = ["min_time_ptp", "CollocationResult", "ik_closest", "straight_line_guess", "symbolic_model",
           "SymbolicModel", "planar_arm_dynamics", "rnea_dynamics", "planar_fk_sx", "rnea_fk_sx", "rnea_sx",
           "check_solution", "cartesian_path_of", "joint_path_of", "topp_gap", "SCHEMES"]
