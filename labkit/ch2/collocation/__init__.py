"""Global minimum-time point-to-point motion (2.31) by direct collocation (CasADi + IPOPT):
:mod:`~labkit.ch2.collocation.symbolic` (symbolic dynamics), :mod:`~labkit.ch2.collocation.nlp`
(guess, transcription, :func:`min_time_ptp`), :mod:`~labkit.ch2.collocation.verify` (the check, the
paths handed on, TOPP on the optimum). The thesis (Sec. 2.3, Fig. 2.3) solves (2.31) from q0 at rest
to f(q(t_f)) = x_f (2.32)/(2.34) or q(t_f) = q_f (2.35) with OptimTraj and hands the Cartesian curve
of the optimum (:func:`cartesian_path_of`) to ACC/WPV/PGV. Here: state (q, q̇), control τ, N
intervals of h = t_f / N, t_f a variable, τ = M q̈ + n imposed implicitly (q̈ a variable, no symbolic
inverse), ``"trapezoidal"`` or separated ``"hermite-simpson"``; IPOPT finds a *local* optimum
("global": not restricted to a path) from a straight joint line to the IK solution nearest q0.
"""
from labkit.ch2.collocation.nlp import (CollocationResult, ik_closest, min_time_ptp,  # noqa: F401
                                        straight_line_guess)
from labkit.ch2.collocation.symbolic import (SCHEMES, SymbolicModel, planar_arm_dynamics,  # noqa: F401
                                             planar_fk_sx, rnea_dynamics, rnea_fk_sx, rnea_sx, symbolic_model)
from labkit.ch2.collocation.verify import cartesian_path_of, check_solution, joint_path_of, topp_gap  # noqa: F401

__all__ = ["min_time_ptp", "CollocationResult", "ik_closest", "straight_line_guess", "symbolic_model",
           "SymbolicModel", "planar_arm_dynamics", "rnea_dynamics", "planar_fk_sx", "rnea_fk_sx", "rnea_sx",
           "check_solution", "cartesian_path_of", "joint_path_of", "topp_gap", "SCHEMES"]
