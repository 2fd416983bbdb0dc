"""The thesis' numbers in one place: every parameter set and every printed result that labkit's
tasks, scenarios, bench and tests use, each with the table, figure or equation it comes from
(K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sapienza 2018).

Nothing here is computed: these are the values as printed (units converted to SI only where
the thesis prints another unit, and said so). Where labkit's reading of a value differs from the
thesis' units (PGV's δ per sample of Δs), the conversion lives with the code that reads it.
"""
from __future__ import annotations

# -- Chapter 2: time-optimal motion along a Cartesian path -----------------------------------------
#: Table 2.8: LWR linear path, ACC, 95 % of q̇_max and the τ_max percentage of each row, executed
#: on the real robot (FRI, position control): (τ %, t_f* [s], mean Cartesian error norm [m])
TABLE_2_8 = ((35, 0.556, 0.0068), (45, 0.530, 0.0072), (55, 0.518, 0.0075), (65, 0.510, 0.0080),
             (75, 0.505, 0.0087), (85, 0.501, 0.0094), (95, 0.496, 0.0095))
#: Sec. 2.4 after Table 2.7: ACC re-planned with 95 % of τ_max and q̇_max for the experiments
#: (Figs. 2.16-2.19): t_f [s] of the linear and the ellipse task
EXPERIMENT_TF_95 = {"line": 0.496, "ellipse": 1.081}

# -- Chapter 3: stable torque optimization ----------------------------------------------------------
