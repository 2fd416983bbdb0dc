"""Global minimum-time point-to-point motion (2.31) by direct collocation (CasADi + IPOPT).

One module a job: :mod:`~labkit.ch2.collocation.symbolic` (the symbolic dynamics),
:mod:`~labkit.ch2.collocation.nlp` (the guess, the transcription, :func:`min_time_ptp`),
:mod:`~labkit.ch2.collocation.verify` (the independent check, the paths handed to the two-step
methods, TOPP on the optimum).

The thesis compares its two-step methods with a "global" time-optimal motion (Sec. 2.3, Fig. 2.3):
solve the PTP problem (2.31) from q0 at rest to a terminal constraint, either the task position
(2.32)/(2.34) f(q(t_f)) = x_f or a joint configuration (2.35) q(t_f) = q_f, read off the Cartesian
curve the optimal motion traces (:func:`cartesian_path_of`), and hand that curve to ACC/WPV/PGV.

The thesis used OptimTraj (MATLAB). Here the same transcription is written in CasADi:

* state χ = (q, q̇), control τ, N intervals of length h = t_f / N, t_f a decision variable;
* dynamics τ = M(q) q̈ + n(q, q̇) imposed at every collocation point in the implicit form, with q̈ as
  an extra decision variable (identical to q̈ = M⁻¹(τ − n), without a symbolic inverse);
* ``"trapezoidal"``: χ_{k+1} − χ_k = h/2 (f_k + f_{k+1}), τ piecewise linear;
  ``"hermite-simpson"``: the separated Hermite-Simpson form with a midpoint per interval,
  τ piecewise quadratic.

M and n are written symbolically: in closed form for planar arms (:func:`planar_arm_dynamics`),
and by a symbolic recursive Newton-Euler pass over the Pinocchio kinematic tree for the spatial
arms (:func:`rnea_dynamics`), because ``pinocchio.casadi`` is not in the pin wheel.

IPOPT finds a *local* optimum; "global" is the thesis' word for "not restricted to a path". The
default initial guess is a straight joint-space line to the IK solution of x_f closest to q0.
"""
from labkit.ch2.collocation.nlp import (CollocationResult, ik_closest, min_time_ptp,  # noqa: F401
                                        straight_line_guess)
from labkit.ch2.collocation.symbolic import (SCHEMES, SymbolicModel, planar_arm_dynamics,  # noqa: F401
                                             planar_fk_sx, rnea_dynamics, rnea_fk_sx, rnea_sx, symbolic_model)
from labkit.ch2.collocation.verify import cartesian_path_of, check_solution, joint_path_of, topp_gap  # noqa: F401

__all__ = ["min_time_ptp", "CollocationResult", "ik_closest", "straight_line_guess", "symbolic_model",
           "SymbolicModel", "planar_arm_dynamics", "rnea_dynamics", "planar_fk_sx", "rnea_fk_sx", "rnea_sx",
           "check_solution", "cartesian_path_of", "joint_path_of", "topp_gap", "SCHEMES"]
