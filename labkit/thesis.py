"""The thesis' numbers in one place (K. Al Khudir, "Optimal Redundancy Control for Robot Manipulators",
Sapienza 2018): every parameter set and printed result labkit uses, each with its table, figure or
equation. Nothing is computed: the values as printed (SI where the thesis uses another unit, said so);
a reading in other units (PGV's δ per sample) converts where it is read."""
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
        {"method": "acc", "params": {"gamma": 0.8, "delta2": 0.1, "delta1_max": 100.0, "null_damping": 0.5},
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
                   "params": {"acc": {"gamma": 0.655, "delta2": 1.0, "delta1_max": 210.0, "null_damping": 2.0},
                              "wpv": {"gamma": 0.5}, "pgv": {"delta": 0.0}}},
        "Task 2": {"q0": (_PI / 4, _PI / 4, _PI / 4), "xf": (-0.4, 0.4),
                   "tf": {"collocation": 0.2699, "acc": 0.3021, "wpv": 0.3100, "pgv": 0.3867},
                   "params": {"acc": {"gamma": 1.0, "delta2": 0.8, "delta1_max": 3500.0, "null_damping": 160.0},
                              "wpv": {"gamma": 1.0}, "pgv": {"delta": 0.1}}},
        "Task 3": {"q0": (_PI / 4, _PI / 4, _PI / 4), "xf": (0.0, -1.0),
                   "tf": {"collocation": 0.4415, "acc": 0.5332, "wpv": 0.5513, "pgv": 0.5550},
                   "params": {"acc": {"gamma": 0.0, "delta2": 0.6, "delta1_max": 300.0, "null_damping": 16.0},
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
             "acc": ({"gamma": 1.0, "delta2": 0.1, "delta1_max": 1000.0, "null_damping": 1.0}, 0.5924)},
    "circle": {"pgv": ({"delta": 0.2}, 1.7034), "wpv": ({"gamma": 0.4}, 1.883),
               "acc": ({"gamma": 1.0, "delta2": 0.2, "delta1_max": 1000.0, "null_damping": 1.0}, 1.1293)},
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
             "acc": ({"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "null_damping": 5.0}, 0.4743)},
    "ellipse": {"pgv": ({"delta": 0.6}, 1.2), "wpv": ({"gamma": 0.35}, 1.2),
                "acc": ({"gamma": 0.5, "delta2": 0.4, "delta1_max": 100.0, "null_damping": 5.0}, 1.0245)},
    "acc_gain_%": {"line": {"wpv": 22.6, "pgv": 31.7}, "ellipse": {"wpv": 14.6, "pgv": 14.6}},
}

#: the LWR experiments re-planned ACC with 95 % of the nominal τ_max and q̇_max: t_f* [s]
#: (EXPERIMENT_TF_95, with its source and scale)
LWR_95 = {"source": "Sec. 2.4, text after Table 2.7", "scale": 0.95, "tf": EXPERIMENT_TF_95}

# -- Chapter 3: stable torque optimization ----------------------------------------------------------
# Every value below is quoted from Sec. 3.5 (the text around Figs. 3.1-3.10 and Tables 3.1-3.3).
# Method names are labkit's registry names (labkit.ch3.methods); torques in Nm, times in s.

#: the plant each Ch. 3 experiment ran on (labkit.sim.PLANTS names): the 3R runs in MATLAB "with a
#: fixed integration step T_s = 0.001" (integrator not printed: a dynamic plant, of which ``zoh`` is
#: the accurate one and ``model`` the one-step Euler), the UR10 and the LWR simulations in V-REP's
#: static mode at 10 ms ("the robot [reacts] only according to the desired commands", Appendices A
#: and B: ``kinematic``; the torques are the controller's τ = M q̈ + n of Gaz et al.'s models)
CH3_PLANTS = {
    "source": "Sec. 3.5; Appendix A (UR10) and Appendix B (LWR), the V-REP paragraphs",
    "3R arm": {"plant": "zoh or model (MATLAB, fixed step)", "names": ("zoh", "model")},
    "UR10 and LWR": {"plant": "kinematic (V-REP's static mode)", "names": ("kinematic",)},
}

#: the 3R planar arm of Hollerbach & Suh (Sec. 3.5, "3R planar arm", before Fig. 3.1)
CH3_3R = {
    "source": "Sec. 3.5, 3R planar arm (text before Fig. 3.1)",
    "link_length": 1.0,  # l [m], equal links
    "link_mass": 10.0,  # m_l [kg], uniformly distributed, I_l = m_l l² / 12
    "short_length": 0.2828,  # L_1 [m]
    "long_length": 1.1738,  # L_2 [m], "four times longer"
    "law": "bang-bang",
    "a_max": 1.4142,  # printed as √2 = 1.4142 [m/s²]
    "ts": 0.001,  # T_s [s], MATLAB, fixed step
    "kp": 10.0,  # K_p = 10 I
    "kd": 1.0,  # K_d = I
    "damping": 10.0,  # D_k = 10 I, "constant at all discrete times for both MTND and MBPD"
    "weights": (1.0, 1.0),  # ω_k = ω_k+1 = 1
    "preview": 0.1,  # T = 100 T_s for MBP and MBPD (Fig. 3.1)
    "long_switch_time": 0.91,  # t_s = √(L_2/a_max) ≈ 0.91 s (Fig. 3.3 text)
    "task_error": 1e-4,  # "in the order of 10^-4 [m]"
}

#: what Sec. 3.5 says of the four methods on the 3R arm (Figs. 3.1-3.3), as registry names
CH3_3R_CLAIMS = {
    "source": "Sec. 3.5, text of Figs. 3.2-3.3",
    "late_peak": "mtn",  # "the sudden and high peak in the joint torques near the end"
    "no_late_peak": ("mtnd", "mbp", "mbpd"),  # "this undesired behavior is eliminated"
    "lowest_mean_tau": "mbp",  # "with the MBP method having the minimum values for the joint torques norm"
    "end_at_rest": ("mtnd", "mbpd"),  # "the joint velocities vanishing at the end of the task"
}

#: Fig. 3.4: MBP on the 3R long line with preview windows T (text after Fig. 3.4)
FIG_3_4 = {
    "source": "Sec. 3.5, text of Fig. 3.4",
    "method": "mbp",
    "like_mtn": 0.001,  # T = T_s "had no practical effect and returned the same bad behavior of MTN"
    "good": (0.1, 0.9),  # "T ∈ [0.1, 0.9] s ... similarly good"
    "bad_again": 1.0,  # "the peaks appear back (here, for T = 1000 T_s = 1 [s])"
    "best_torque": 0.1,  # "T = 100 T_s = 0.1 [s] gives the best result in terms of torque norm"
    "best_velocity": 0.9,  # "T = 900 T_s = 0.9 s gives the best result for the joint velocity norm"
}

#: the UR10 half circle (Sec. 3.5, "UR10 manipulator"); the thesis gives no task gains for it
CH3_UR10 = {
    "source": "Sec. 3.5, UR10 manipulator",
    "radius": 0.6,  # R [m]
    "length": 1.885,  # l_c [m]
    "tf": 10.4,  # t_f [s] as printed ((3.32) gives 10.42)
    "law": "trapezoid",
    "v_max": 0.2,  # [m/s]
    "a_max": 0.2,  # [m/s²]
    "ts": 0.01,  # T_s = 10 ms (C++ and V-REP)
    "damping_mtnd": 10.0,  # D_k = 10 I for MTND
    "damping_mbpd": 1.0,  # D_k = D_k+1 = I for MBPD
    "weights": (1.0, 1.0),
    "preview": 0.5,  # T = 50 T_s for MBP and MBPD (text of Fig. 3.8)
    "tau_norm_spread": 1.0,  # "the difference between the torque norms is less than 1 [Nm]"
}

#: Fig. 3.6: MBP on the UR10 half circle with preview windows T
FIG_3_6 = {
    "source": "Sec. 3.5, text of Fig. 3.6",
    "method": "mbp",
    "unstable_from": 0.6,  # T = 60 T_s: "instability appears along the whole path"
}

#: Table 3.1: performance indices of the UR10 simulation [Nm]
TABLE_3_1 = {
    "source": "Table 3.1",
    "mean_tau_norm": {"mtn": 63.5, "mtnd": 63.0, "mbp": 63.2, "mbpd": 63.1},
    "peak_tau_norm": {"mtn": 63.9, "mtnd": 63.7, "mbp": 63.7, "mbpd": 63.7},
}

#: the text's statements beside Tables 3.1-3.3 (Sec. 3.5), held out with the tables' numbers: each
#: (the words, "highest", method, quantity) — that method has the largest value — or (the words,
#: "spread", Nm, quantity) — the four methods' values within that many Nm
CH3_TABLE_STATEMENTS = {
    "table-3.1": (("'the MTN method returns the maximum mean torque norms'", "highest", "mtn", "mean_tau_norm"),
                  ("'the difference between the torque norms is less than 1 [Nm]'", "spread", 1.0, "mean_tau_norm"),
                  ("'the MTN method suffers from frequent torque oscillations'", "highest", "mtn", "oscillation")),
    # the printed means span 35.8-35.9 and are all 34.1: "within 0.1 Nm" at the table's last digit
    "table-3.2": (("'the mean torque norms over the entire motion are all very similar'", "spread", 0.15,
                   "mean_tau_norm"),
                  ("'the fast oscillatory behavior ... generated by the MTN method'", "highest", "mtn", "oscillation")),
    "table-3.3": (("'the mean torque norms over the entire motion are equal'", "spread", 0.15, "mean_tau_norm"),
                  ("'a clear increasing trend of these [oscillations] ... when using the MTN method'", "highest",
                   "mtn", "oscillation")),
}

#: the KUKA LWR IV line and circle (Sec. 3.5, "KUKA LWR IV", Simulations)
CH3_LWR = {
    "source": "Sec. 3.5, KUKA LWR IV, Simulations",
    "line_length": 0.5,  # l [m]
    "line_tf": 3.5,  # t_f [s]
    "circle_radius": 0.2,  # R [m]
    "circle_length": 1.256,  # l_c [m]
    "circle_tf": 7.28,  # t_f [s]
    "law": "trapezoid",
    "v_max": 0.2,
    "a_max": 0.2,
    "ts": 0.01,  # T_s = 10 ms, "the lowest refresh rate for V-REP"
    "kp": 300.0,  # K_p = 300 I
    "kd": 50.0,  # K_d = 50 I
    "damping": 5.0,  # D_k = 5 I for MTND and MBPD
    "damping_next": 1.0,  # D_k+1 = I for MBPD
    "weights": (1.0, 1.0),
    "preview": 0.01,  # T = T_s (text before Figs. 3.11-3.13)
    "experiment_ts": 0.005,  # the lab experiments ran at T_s = 5 ms (FRI position mode)
    "circle_max_task_error": 7e-4,  # "about 7×10^-4 [m] for the circular path" (Fig. 3.17, experiments)
}

#: Fig. 3.10: MBP on the LWR line with preview windows T
FIG_3_10 = {
    "source": "Sec. 3.5, text of Fig. 3.10",
    "method": "mbp",
    "good": (0.01, 0.1),  # "Between T = T_s = 10 [ms] and T = 10 T_s = 100 [ms], MBP works fine"
    "bad_from": 0.15,  # "For T = 15 T_s = 150 [ms] or larger ... unacceptable again"
}

#: Table 3.2: mean joint torque norm [Nm], LWR line
TABLE_3_2 = {
    "source": "Table 3.2",
    "mean_tau_norm": {"mtn": 35.9, "mtnd": 35.8, "mbp": 35.9, "mbpd": 35.8},  # V-REP simulation
    "experiment": {"mtn": 36.3, "mtnd": 36.6, "mbp": 36.4, "mbpd": 36.6},  # lab experiment
}

#: Table 3.3: mean joint torque norm [Nm], LWR circle
TABLE_3_3 = {
    "source": "Table 3.3",
    "mean_tau_norm": {"mtn": 34.1, "mtnd": 34.1, "mbp": 34.1, "mbpd": 34.1},
    "experiment": {"mtn": 35.0, "mtnd": 35.0, "mbp": 35.0, "mbpd": 35.0},
}
