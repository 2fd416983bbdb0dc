"""The thesis' numbers in one place: every parameter set and every printed result that labkit's
tasks, scenarios, bench and tests use, each with the table, figure or equation it comes from
(K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators", Sapienza 2018).

Nothing here is computed: these are the values as printed (units converted to SI only where
the thesis prints another unit, and said so). Where labkit's reading of a value differs from the
thesis' units (PGV's δ per sample of Δs), the conversion lives with the code that reads it.
"""
from __future__ import annotations

import math

_PI = math.pi

# -- Chapter 2: time-optimal motion along a Cartesian path -----------------------------------------
#: Table 2.8: LWR linear path, ACC, 95 % of q̇_max and the τ_max percentage of each row, executed
#: on the real robot (FRI, position control): (τ %, t_f* [s], mean Cartesian error norm [m])
TABLE_2_8 = ((35, 0.556, 0.0068), (45, 0.530, 0.0072), (55, 0.518, 0.0075), (65, 0.510, 0.0080),
             (75, 0.505, 0.0087), (85, 0.501, 0.0094), (95, 0.496, 0.0095))
#: Sec. 2.4 after Table 2.7: ACC re-planned with 95 % of τ_max and q̇_max for the experiments
#: (Figs. 2.16-2.19): t_f [s] of the linear and the ellipse task
EXPERIMENT_TF_95 = {"line": 0.496, "ellipse": 1.081}

#: Sec. 2.4: the sample of s of every joint path ("sampled every Δs = 0.001")
DS = 0.001
#: the method the thesis proposes (Sec. 2.3) and claims fastest in every comparison of Sec. 2.4
CH2_PROPOSED = "acc"

#: Sec. 2.4, first collection: the 3R arm's line x(s) = (a s, b − s) (2.33), a = 0.75 m, b = 1.2 m,
#: from q(0) = (π/4, π/4, π/4) without (2.29), torque bounds only ("kinematic constraints were
#: not considered")
PATH_2_33 = {"a": 0.75, "b": 1.2, "q0": (_PI / 4, _PI / 4, _PI / 4), "velocity_limits": False,
             "source": "Sec. 2.4, eq. (2.33)"}

#: Table 2.1: the best parameters of each method on path (2.33) and t_f* [s]. PGV's δ is printed
#: per sample of Δs (the gradient step of a discrete update): ``delta_per_step``
TABLE_2_1 = {
    "source": "Table 2.1",
    "rows": (
        {"method": "pgv", "params": {"delta_per_step": 0.0}, "tf": 0.6082},
        {"method": "pgv", "params": {"delta_per_step": 0.005}, "tf": 0.5535},
        {"method": "wpv", "params": {"gamma": 1.3}, "tf": 0.4346},
        {"method": "acc", "params": {"gamma": 0.8, "delta2": 0.1, "delta1_max": 100.0, "damping": 0.5},
         "tf": 0.3840},
    ),
    #: the text after Table 2.1: ACC improves on PGV by 30 % and on WPV by 12 %
    "acc_gain_%": {"pgv": 30.0, "wpv": 12.0},
}

#: Table 2.2: the second collection's tasks (q0 [rad], x_f [m]) and Table 2.3: t_f* [s] of direct
#: collocation and of each method with its best parameters {γ, δ2, δ1,max, D = d·I} / {γ} / {δ}
TABLE_2_3 = {
    "source": "Tables 2.2, 2.3",
    "tasks": {
        "Task 1": {"q0": (3 * _PI / 8, _PI / 4, -_PI / 4), "xf": (-0.4, 0.8),
                   "tf": {"collocation": 0.2499, "acc": 0.2689, "wpv": 0.3357, "pgv": 0.4394},
                   "params": {"acc": {"gamma": 0.655, "delta2": 1.0, "delta1_max": 210.0, "damping": 2.0},
                              "wpv": {"gamma": 0.5}, "pgv": {"delta": 0.0}}},
        "Task 2": {"q0": (_PI / 4, _PI / 4, _PI / 4), "xf": (-0.4, 0.4),
                   "tf": {"collocation": 0.2699, "acc": 0.3021, "wpv": 0.3100, "pgv": 0.3867},
                   "params": {"acc": {"gamma": 1.0, "delta2": 0.8, "delta1_max": 3500.0, "damping": 160.0},
                              "wpv": {"gamma": 1.0}, "pgv": {"delta": 0.1}}},
        "Task 3": {"q0": (_PI / 4, _PI / 4, _PI / 4), "xf": (0.0, -1.0),
                   "tf": {"collocation": 0.4415, "acc": 0.5332, "wpv": 0.5513, "pgv": 0.5550},
                   "params": {"acc": {"gamma": 0.0, "delta2": 0.6, "delta1_max": 300.0, "damping": 16.0},
                              "wpv": {"gamma": 0.1}, "pgv": {"delta": 1.0}}},
    },
    #: the text after Table 2.3: ACC on Task 1 is 7.6 % above the optimum; the average increase
    #: over the three tasks is 13.4 % (ACC), 24.7 % (WPV), 48.2 % (PGV)
    "task1_acc_above_optimum_%": 7.6,
    "average_increase_%": {"acc": 13.4, "wpv": 24.7, "pgv": 48.2},
}

#: Fig. 2.11: t_f* against PGV's δ (left) and WPV's γ (right) on path (2.33); "the trajectory
#: cannot be re-parameterized in time for values of the parameter lying outside the range shown"
FIG_2_11 = {"source": "Fig. 2.11", "sweeps": (("pgv", "delta"), ("wpv", "gamma"))}

#: Fig. 2.12 (formulation (2.35), q(t_f) = q_f given): t_f* [s] of direct collocation and of the
#: methods; neither q0 ("chosen randomly") nor q_f is printed
FIG_2_12 = {"source": "Sec. 2.4, text on Fig. 2.12", "tf": {"collocation": 0.4544, "acc": 0.4502,
                                                           "wpv": 0.5673, "pgv": 0.6220}}

#: UR10 (Sec. 2.4): a 0.75 m line and a circle of radius 0.25 m in the xz-plane
UR10_PATHS = {"line_length": 0.75, "circle_radius": 0.25, "source": "Sec. 2.4, UR10 manipulator"}

#: Table 2.4: ACC on the UR10 line from three printed initial configurations, t_f* [s]; q0(a)
#: was found with (2.29), 8-9 % faster than (b) and (c)
TABLE_2_4 = {
    "source": "Table 2.4", "method": "acc", "task": "line",
    "rows": (("a", (0.87, -0.28, -1.29, -2.05, -2.49), 0.5924),
             ("b", (0.67, -1.26, 0.41, -4.69, -5.18), 0.6437),
             ("c", (0.62, -0.28, -1.34, -2.17, -0.76), 0.6511)),
    "a_gain_%": (8.0, 9.0),
}

#: Table 2.5: the UR10's best parameters per method and task, t_f* [s]; ACC is 23.9 % / 35.8 %
#: below WPV / PGV on the line and 40 % / 33.7 % on the circle (the text)
TABLE_2_5 = {
    "source": "Table 2.5",
    "line": {"pgv": ({"delta": 0.3}, 0.9231), "wpv": ({"gamma": 0.3}, 0.7786),
             "acc": ({"gamma": 1.0, "delta2": 0.1, "delta1_max": 1000.0, "damping": 1.0}, 0.5924)},
    "circle": {"pgv": ({"delta": 0.2}, 1.7034), "wpv": ({"gamma": 0.4}, 1.883),
               "acc": ({"gamma": 1.0, "delta2": 0.2, "delta1_max": 1000.0, "damping": 1.0}, 1.1293)},
    "acc_gain_%": {"line": {"wpv": 23.9, "pgv": 35.8}, "circle": {"wpv": 40.0, "pgv": 33.7}},
}

#: KUKA LWR IV (Sec. 2.4): a 0.66 m line from x0 and an ellipse with axes r_M = 0.2 m, r_m = 0.1 m
#: from q0, which corresponds to its x0
LWR_PATHS = {"line_length": 0.66, "line_x0": (-0.4, 0.25, 0.3), "ellipse_axes": (0.2, 0.1),
             "ellipse_q0": (1.15, -0.54, 0.10, 1.47, -0.30, 0.76), "ellipse_x0": (0.2, 0.6, 0.2),
             "source": "Sec. 2.4, KUKA LWR IV"}

#: Table 2.6: ACC on the LWR line from three printed initial configurations, t_f* [s]; q0(a)
#: (found with (2.29)) is 8.5-10.5 % faster
TABLE_2_6 = {
    "source": "Table 2.6", "method": "acc", "task": "line",
    "rows": (("a", (-1.12, 1.80, -0.55, 1.71, 2.43, 0.29), 0.4743),
             ("b", (-0.34, 1.94, 0.16, 1.71, 1.20, -0.43), 0.5144),
             ("c", (-0.72, 1.94, -0.08, 1.73, 1.60, 0.51), 0.5242)),
    "a_gain_%": (8.5, 10.5),
}

#: Table 2.7: the LWR's best parameters per method and task, t_f* [s]; ACC is 22.6 % / 31.7 %
#: below WPV / PGV on the line and 14.6 % below both on the ellipse (the text)
TABLE_2_7 = {
    "source": "Table 2.7",
    "line": {"pgv": ({"delta": 0.3}, 0.6901), "wpv": ({"gamma": 1.0}, 0.6127),
             "acc": ({"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "damping": 5.0}, 0.4743)},
    "ellipse": {"pgv": ({"delta": 0.6}, 1.2), "wpv": ({"gamma": 0.35}, 1.2),
                "acc": ({"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "damping": 5.0}, 1.0245)},
    "acc_gain_%": {"line": {"wpv": 22.6, "pgv": 31.7}, "ellipse": {"wpv": 14.6, "pgv": 14.6}},
}

#: the LWR experiments re-planned ACC with 95 % of the nominal τ_max and q̇_max: t_f* [s]
#: (EXPERIMENT_TF_95, with its source and scale)
LWR_95 = {"source": "Sec. 2.4, text after Table 2.7", "scale": 0.95, "tf": EXPERIMENT_TF_95}

#: the 3R arm's bounds in Ch. 2 (Sec. 2.4): ±20 Nm and ±10 rad/s on every joint (Table 2.1 imposes
#: only the torques, the second collection both)
PLANAR3R_LIMITS = {"tau_max": 20.0, "qd_max": 10.0, "source": "Sec. 2.4"}


# -- Chapter 3: stable torque optimization ----------------------------------------------------------
