"""The Ch. 3 closed loop (labkit.ch3.loop) and its metrics (labkit.ch3.metrics).

The claims of thesis Sec. 3.5 on our 3R task, the loop's wiring against an independent
recomputation (task constraint, τ = M q̈ + n), the two plants against each other, the closed form
against OSQP, divergence and singularity reporting, bad input, and UR10/LWR behaviour.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from labkit.ch3 import metrics as MX
from labkit.ch3 import research as RS
from labkit.ch3 import tasks as TT
from labkit.ch3.loop import simulate
from labkit.ch3.methods import names
from labkit.errors import DivergenceError, InputError, SingularityError, StartOffPathError, UnknownNameError
from labkit.model.robot import load

METHODS = names()


@pytest.fixture(scope="module")
def long_runs():
    return {m: simulate("planar3r-hs", "long", m, plant="model", compiled=True) for m in METHODS}


@pytest.fixture(scope="module")
def short_runs():
    return {m: simulate("planar3r-hs", "short", m, plant="model") for m in METHODS}


# -- the thesis' claims on the 3R arm (Figs. 3.2-3.3) ---------------------------------------------
def test_long_path_mtn_peaks_near_the_end_others_do_not(long_runs):
    s = {m: MX.summary(r) for m, r in long_runs.items()}
    assert all(v["completed"] for v in s.values())
    assert s["mtn"]["peak_ratio_2nd_1st_half"] >= 5.0
    for m in ("mtnd", "mbp", "mbpd"):
        assert s[m]["peak_ratio_2nd_1st_half"] < 2.0, m
    # MTN's ‖q̇‖ grows towards the end: its late maximum is above everything it did before t_s
    v = MX.norms(long_runs["mtn"].qd)
    t = long_runs["mtn"].t
    assert v[t > 1.5].max() > 3 * v[t < 0.911].max()


def test_long_path_damped_methods_end_at_rest_and_mbp_uses_least_torque(long_runs):
    s = {m: MX.summary(r) for m, r in long_runs.items()}
    assert s["mtnd"]["final_qd_norm"] <= 0.05
    assert s["mbpd"]["final_qd_norm"] <= 0.05
    assert min(s, key=lambda m: s[m]["mean_tau_norm"]) == "mbp"


def test_short_path_all_end_near_rest_and_track(short_runs):
    for m, r in short_runs.items():
        s = MX.summary(r)
        assert s["status"] == "ok"
        assert s["final_qd_norm"] <= 0.05, m
        assert s["max_task_error"] < 2e-3, m
        # rather symmetric in time (Fig. 3.2): no late peak either
        assert s["peak_ratio_2nd_1st_half"] < 2.0


def test_task_error_small_on_long_path(long_runs):
    for m, r in long_runs.items():
        e = MX.task_error(r.x, r.x_d)
        assert e.max() < 2e-3, m
        # the trajectory really went along the path: end point within the error of x_d(t_f)
        assert np.linalg.norm(r.x_d[-1] - TT.get("planar3r-hs", "long").path().x(1.0)) < 1e-12


def test_torque_limit_exceedance_is_a_warning_not_a_stop(long_runs):
    """MTN's late peak on the long path goes past planar3r-hs's 1000 Nm: the run completes, but
    its status, warnings and tau_limit_ratio say so; the other methods stay within the limits."""
    lim = load("planar3r-hs").tau_max
    for m, run in long_runs.items():
        worst = max(abs(run.tau[k, i]) / lim[i] for k in range(len(run.t)) for i in range(3))
        assert run.tau_limit_ratio == pytest.approx(worst, rel=1e-12)
        assert run.ok and run.t[-1] == pytest.approx(TT.get("planar3r-hs", "long").tf, abs=1e-3)
        if m == "mtn":
            assert worst > 1.0
            assert run.status == f"warning: |τ| {worst:.3g}× τ_max"
            assert len(run.warnings) == 1 and "not stopped" in run.warnings[0]
            assert MX.summary(run)["tau_limit_ratio"] == pytest.approx(worst)
        else:
            assert worst < 1.0 and run.status == "ok" and run.warnings == []


def test_a_run_that_does_not_track_is_flagged():
    # T_s = 0.25 s on the 3R long path: the sampled PD cannot follow the path
    run = simulate("planar3r-hs", "long", "mtn", plant="model", ts=0.25)
    rob = load("planar3r-hs")
    e = max(np.linalg.norm(run.x_d[k] - rob.fk(run.q[k])) for k in range(len(run.t)))
    assert e > 0.01 and run.ok
    assert run.status.startswith(f"warning: task error {e:.2g} m > 0.01 m")
    assert any("a shorter sample time T_s" in w for w in run.warnings)
    assert not any("--" in w for w in run.warnings)  # core code names no CLI option
    # the same path at the thesis' 1 ms stays far below the threshold: no warning
    ok = simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.2)
    assert ok.status == "ok" and ok.warnings == [] and MX.task_error(ok.x, ok.x_d).max() < 1e-3


@pytest.mark.parametrize("method", ["mbp", "mbpd"])
def test_preview_shorter_than_the_sample_is_refused(method):
    with pytest.raises(InputError, match=r"T_s = 0.001 s") as e:
        simulate("planar3r-hs", "long", method, plant="model", tf=0.01, preview=1e-4)
    assert (e.value.name, e.value.value) == ("preview", 1e-4)
    # the task's T = 0.1 s against T_s = 1 s: refused the same way (the task's value is checked too)
    with pytest.raises(InputError, match=r"T_s = 1 s") as e:
        simulate("planar3r-hs", "long", method, plant="model", ts=1.0)
    assert (e.value.name, e.value.value) == ("preview", 0.1)
    # T = T_s is the shortest preview and is accepted (float noise included)
    run = simulate("planar3r-hs", "long", method, plant="model", tf=0.01, preview=0.1 * 0.01)
    assert run.params["preview"] == pytest.approx(1e-3)


def test_preview_is_not_checked_for_methods_without_one():
    # against T_s, that is: a preview of a method without one is ignored, but must still be a
    # valid preview (one set of values serves --method all)
    run = simulate("planar3r-hs", "long", "mtnd", plant="model", tf=0.01, preview=1e-4)
    assert run.params["preview"] is None
    with pytest.raises(InputError) as e:
        simulate("planar3r-hs", "long", "mtnd", plant="model", tf=0.01, preview=-1.0)
    assert e.value.name == "preview"


def test_preview_defaults_to_one_sample_where_no_task_sets_it():
    import dataclasses

    task = dataclasses.replace(TT.get("lwr4", "line"), method={})
    run = simulate("lwr4", task, "mbp", plant="model", tf=0.05, ts=0.02)
    assert run.params["preview"] == 0.02 and run.params["weights"] == [1.0, 1.0]
    run = simulate("lwr4", task, "mbpd", plant="model", tf=0.05, damping=3.0)
    assert run.params["D"] == run.params["D_next"] == [3.0] * 6  # D_k+1 = D_k unless given


def test_horizon_shorter_than_one_sample_is_refused():
    with pytest.raises(InputError, match=r"one sample T_s = 0.001 s") as e:
        simulate("planar3r-hs", "long", "mtn", plant="model", tf=5e-4)
    assert (e.value.name, e.value.value) == ("tf", 5e-4)
    run = simulate("planar3r-hs", "long", "mtn", plant="model", tf=1e-3)  # exactly one sample
    assert run.t.tolist() == [0.0, 0.001]


def test_claims_helper_agrees(long_runs, short_runs):
    L = {m: MX.summary(r) for m, r in long_runs.items()}
    S = {m: MX.summary(r) for m, r in short_runs.items()}
    assert all(RS.claims_3r(L, S).values())


# -- wiring of the loop, checked against an independent recomputation ----------------------------
@pytest.mark.parametrize("method", METHODS)
def test_every_step_meets_the_task_and_applies_inverse_dynamics(method):
    rob = load("planar3r-hs")
    task = TT.get("planar3r-hs", "long")
    run = simulate(rob, task, method, plant="model", tf=0.05)
    Kp, Kd = 10.0, 1.0
    for k in (0, 17, 49):
        q, qd, qdd = run.q[k], run.qd[k], run.qdd[k]
        x_d, xd_d, xdd_d = (a[0] for a in task.desired([run.t[k]]))
        xdd_cmd = xdd_d + Kd * (xd_d - rob.J(q) @ qd) + Kp * (x_d - rob.fk(q))  # (3.12)
        assert np.allclose(rob.J(q) @ qdd + rob.h(q, qd), xdd_cmd, atol=1e-9)
        assert np.allclose(run.tau[k], rob.rnea(q, qd, qdd), atol=1e-9)
    # the plant integrated exactly that acceleration (semi-implicit Euler of the model plant)
    k = 10
    assert np.allclose(run.qd[k + 1], run.qd[k] + 1e-3 * run.qdd[k], atol=1e-12)
    assert np.allclose(run.q[k + 1], run.q[k] + 1e-3 * run.qd[k + 1], atol=1e-12)


def test_mtn_minimizes_torque_among_task_consistent_accelerations():
    """MTN's q̈_k is the min-‖τ‖ solution of J q̈ = b: moving along the null space raises ‖τ‖."""
    rob = load("planar3r-hs")
    run = simulate(rob, "long", "mtn", plant="model", tf=0.3)
    k = 250
    q, qd, qdd = run.q[k], run.qd[k], run.qdd[k]
    z = np.linalg.svd(rob.J(q))[2][-1]  # null-space direction of J (independent of ex01)
    base = np.linalg.norm(rob.rnea(q, qd, qdd))
    for eps in (-1e-2, 1e-2):
        assert np.linalg.norm(rob.rnea(q, qd, qdd + eps * z)) > base


def test_plants_agree_on_a_one_second_run():
    a = simulate("planar3r-hs", "long", "mbpd", plant="model", tf=1.0)
    b = simulate("planar3r-hs", "long", "mbpd", plant="pybullet", tf=1.0)
    assert np.max(np.abs(a.q - b.q)) < 1e-6
    assert a.q.shape == b.q.shape == (1001, 3)


def test_closed_form_equals_osqp_at_every_step():
    for method in METHODS:
        run = simulate("planar3r-hs", "long", method, plant="model", tf=0.1, check_qp=True)
        assert run.qp_gap is not None and run.qp_gap <= 1e-6, method
    run = simulate("lwr4", "line", "mbpd", plant="model", tf=0.2, check_qp=True)
    assert run.qp_gap <= 1e-6


# -- divergence, singularity, bad input ----------------------------------------------------------
def test_divergence_is_stopped_and_reported():
    # MTN on the UR10 from the registry home pose: the wrist whips up within a fraction of a second
    rob = load("ur10")
    run = simulate(rob, "half-circle", "mtn", plant="model", q0=rob.home, tf=2.0)
    assert not run.ok and run.diverged_at is not None and 0 < run.diverged_at < 2.0
    assert run.status.startswith("diverged at t = ")
    assert np.all(np.isfinite(run.q)) and np.all(np.isfinite(run.tau))
    assert run.t[-1] < run.diverged_at
    assert run.diverged_at == pytest.approx(run.t[-1] + 0.01)  # the first invalid sample
    assert f"metrics on [0, {run.t[-1]:.3f}] s" in run.status and "‖q̇‖ = " in run.status
    # the cause travels as data
    d = run.divergence
    assert isinstance(d, DivergenceError) and d.t == run.diverged_at and d.cause.startswith("‖q̇‖ = ")
    assert np.linalg.norm(d.q - run.q[-1]) > 0  # the state of the first invalid sample
    assert np.linalg.norm(run.qd[-1]) <= 10 * np.linalg.norm(rob.qd_max)
    s = MX.summary(run)  # metrics on the valid part
    assert np.isfinite(s["mean_tau_norm"]) and s["status"] == run.status


def test_plant_guard_divergence_reports_consistent_times():
    # Kp = 1e5 at T_s = 10 ms: the plant's own guard fires within the step from 0.06 s to 0.07 s
    run = simulate("planar3r-hs", "short", "mtn", plant="model", ts=0.01, kp=1e5, kd=1.0)
    assert not run.ok and run.t[-1] == pytest.approx(0.06) and run.diverged_at == pytest.approx(0.07)
    assert run.status.startswith("diverged at t = 0.070 s (the plant's velocity guard")
    assert "from t = 0.060 s" in run.status and "run stopped, metrics on [0, 0.060] s" in run.status
    s = MX.summary(run)
    assert s["t_end"] == pytest.approx(0.06) and s["diverged_at"] == pytest.approx(0.07)
    tau_w = [w for w in run.warnings if w.startswith("|τ|")]
    assert tau_w and "not stopped" not in tau_w[0] and "stopped by the divergence rule at t = 0.070 s" in tau_w[0]


def test_absurd_gain_diverges_with_a_report():
    # Kd T_s = 5 > 2: the discrete task loop is unstable
    run = simulate("lwr4", "line", "mbp", plant="model", kd=500.0, tf=2.0)
    assert not run.ok and "diverged at t =" in run.status


def test_singular_start_reports_step_time_and_configuration():
    # q = 0 stretches the arm: f(q0) = (3, 0), so the path is moved to start there
    with pytest.raises(SingularityError, match=r"lost row rank at t = 0, q = \[0, 0, 0\]") as e:
        simulate("planar3r-hs", "long", "mtn", plant="model", q0=[0.0, 0.0, 0.0], tf=0.01, shift_path=True)
    assert e.value.t == 0.0 and e.value.q.tolist() == [0.0, 0.0, 0.0]
    assert e.value.sigma_min is not None and e.value.sigma_min < 1e-6


def test_a_start_off_the_path_is_refused_unless_the_path_is_shifted():
    with pytest.raises(StartOffPathError) as e:
        simulate("planar3r-hs", "long", "mtn", plant="model", q0=[0.0, 0.0, 0.0], tf=0.01)
    rob, task = load("planar3r-hs"), TT.get("planar3r-hs", "long")
    assert e.value.name == "q0" and e.value.distance == pytest.approx(
        np.linalg.norm(rob.fk(np.zeros(3)) - task.path().x(0.0)))
    assert e.value.remedies[0][0] == "shift_path" and "--" not in str(e.value)
    # 4 cm off is accepted (and reported), the path unchanged
    q0 = np.array(TT.Q0_3R) + [0.0, 0.0, 0.04]
    run = simulate(rob, task, "mbpd", plant="model", q0=q0, tf=0.01)
    assert run.start_offset == pytest.approx(np.linalg.norm(rob.fk(q0) - task.path().x(0.0)))
    assert 0.01 < run.start_offset < 0.05 and np.allclose(run.x_d[0], task.path().x(0.0))
    # shifted: the path starts at f(q0), same length and timing
    run = simulate(rob, task, "mbpd", plant="model", q0=q0, tf=0.01, shift_path=True)
    assert run.start_offset < 1e-12 and np.allclose(run.x_d[0], rob.fk(q0), atol=1e-12)


@pytest.mark.parametrize("kw, name, value, words", [
    ({"preview": 0.0}, "preview", 0.0, "a number > 0"),
    ({"preview": -0.1}, "preview", -0.1, "a number > 0"),
    ({"damping": -1.0}, "damping", -1.0, "a number ≥ 0"),
    ({"damping_next": -2.0}, "damping_next", -2.0, "a number ≥ 0"),
    ({"kp": 0.0}, "kp", 0.0, "positive"),
    ({"kd": [1.0, -1.0]}, "kd", [1.0, -1.0], "positive"),
    ({"ts": 0.0}, "ts", 0.0, "positive, finite sample time"),
    ({"tf": float("inf")}, "tf", float("inf"), "positive, finite horizon"),
    ({"weights": (0.0, 0.0)}, "wk", 0.0, "App. C"),
    ({"weights": (1.0, 0.0)}, "wk1", 0.0, "Q of (3.19) is singular if a weight is 0, App. C"),
    ({"weights": (0.0, 1.0)}, "wk", 0.0, "> 0"),
    ({"weights": (1.0, -1.0)}, "wk1", -1.0, "> 0"),
    ({"weights": (1.0,)}, "weights", (1.0,), "two numbers"),
    ({"q0": [0.1, 0.2]}, None, None, "must have 3 entries"),
    ({"q0": [1e4, 0.0, 0.0]}, "q0", None, "joint angles in"),
    ({"plant": "vrep"}, "plant", "vrep", "one of pybullet, model"),
])
def test_bad_input_is_an_input_error(kw, name, value, words):
    kw = {"plant": "model", "tf": 0.01, **kw}
    with pytest.raises(InputError) as e:
        simulate("planar3r-hs", "long", "mbpd", **kw)
    assert words in str(e.value)
    if name is not None:
        assert e.value.name == name
    if value is not None:
        assert e.value.value == value or (isinstance(value, list) and list(e.value.value) == value)
    assert "--" not in str(e.value)  # core code names parameters, not CLI options


def test_unknown_method_lists_the_allowed_ones():
    with pytest.raises(InputError, match="unknown method 'mpc'; known methods: ambpd, mbp, mbpd, mtn, mtnd, "
                                         "rollout$") as e:
        simulate("planar3r-hs", "long", "mpc", plant="model", tf=0.01)
    assert (e.value.name, e.value.value) == ("method", "mpc")


def test_unknown_task_and_robot():
    with pytest.raises(UnknownNameError, match="planar3r-hs has no Ch. 3 task 'circle'; `labkit track` has: short, long"):
        TT.get("planar3r-hs", "circle")
    with pytest.raises(UnknownNameError, match="`labkit track` has tasks for planar3r-hs, ur10, lwr4") as e:
        TT.get("planar3r", "long")
    assert "the 3R arm of Ch. 3 is planar3r-hs" in str(e.value) and e.value.known == ["lwr4", "planar3r-hs", "ur10"]
    with pytest.raises(UnknownNameError) as e:
        TT.get("ur10", "line")
    # where the name is known: the other chapter's command
    assert "`labkit track` has: half-circle, half-circle-fit; `labkit plan` has: line, circle" in str(e.value)


def test_unimplemented_exercises_give_a_clear_error():
    from labkit.impl import NotImplementedYet

    with pytest.raises(NotImplementedYet, match=r"^impl='exercises': ex06: implement task_accel \(eq\. 3\.12\)") as e:
        simulate("planar3r-hs", "long", "mtn", impl="exercises", plant="model", tf=0.01)
    assert e.value.name == "impl" and e.value.step == "ex06_mtn.py"  # the one wording of plan's (impl.not_yet)


# -- UR10 and LWR ---------------------------------------------------------------------------------
@pytest.mark.parametrize("robot, task, preview", [
    ("lwr4", "line", None),
    ("lwr4", "circle", None),
    # our UR10 model's good preview interval ends near 20-30 T_s (fig-3.6), below the thesis' 50 T_s
    ("ur10", "half-circle", 0.1),
])
def test_spatial_arms_complete_and_mtn_oscillates_most(robot, task, preview):
    runs = {m: simulate(robot, task, m, plant="model", preview=preview) for m in METHODS}
    s = {m: MX.summary(r) for m, r in runs.items()}
    assert all(v["completed"] for v in s.values())
    rob = load(robot)
    for m, run in runs.items():
        # no task-error or torque warning; the joint limits checked by a plain loop over samples
        assert not [w for w in run.warnings if w.startswith(("task error", "|τ|"))], (m, run.warnings)
        outside = sorted({i + 1 for k in range(len(run.t)) for i in range(rob.dof)
                          if not rob.q_min[i] <= run.q[k, i] <= rob.q_max[i]})
        assert [v["joint"] for v in s[m]["q_limit_violations"]] == outside
        assert bool(outside) == any(w.startswith("q outside its limits") for w in run.warnings)
        # the oscillation rule: only MTN on the LWR circle (osc / max‖q̇‖ = 0.10; the rest ≤ 0.055)
        flagged = any(w.startswith("oscillation") for w in run.warnings)
        assert flagged == (robot == "lwr4" and task == "circle" and m == "mtn"), (m, s[m]["oscillation"])
        if robot != "lwr4" or task != "circle":
            assert run.status == "ok"
    assert s["mtn"]["oscillation"] > 2 * max(s[m]["oscillation"] for m in ("mtnd", "mbp", "mbpd"))
    for v in s.values():
        assert v["max_task_error"] < 5e-3


def test_settled_starts_are_at_rest():
    for name, q0 in (("ur10", TT.Q0_UR10), ("lwr4", TT.Q0_LWR)):
        q, v, e = RS.settle_start(name, q0, seconds=1.0)
        assert v < 1e-4 and e < 1e-9  # Q0 is rounded to 4 decimals
        assert np.max(np.abs(q - np.array(q0))) < 1e-3


def test_task_geometry_matches_the_thesis():
    from labkit import thesis as TH

    bang = 2 * math.sqrt(TH.CH3_3R["long_length"] / TH.CH3_3R["a_max"])  # t_f of the bang-bang law
    cases = {("planar3r-hs", "short"): (TH.CH3_3R["short_length"], None),
             ("planar3r-hs", "long"): (TH.CH3_3R["long_length"], bang),
             ("ur10", "half-circle"): (TH.CH3_UR10["length"], TH.CH3_UR10["tf"]),
             ("lwr4", "line"): (TH.CH3_LWR["line_length"], TH.CH3_LWR["line_tf"]),
             ("lwr4", "circle"): (TH.CH3_LWR["circle_length"], TH.CH3_LWR["circle_tf"])}
    for (r, t), (L, tf) in cases.items():
        tk = TT.get(r, t)
        # the thesis prints 4 digits of lengths and 3 of times (10.4 for (3.32)'s 10.42 s)
        assert abs(tk.length - L) < 1e-3 and (tf is None or abs(tk.tf - tf) < 3e-2), (r, t, tk.length, tk.tf)
        assert np.allclose(load(r).fk(tk.q0), tk.path().x(0.0), atol=1e-12)  # the path data start at f(q0)
    assert TT.get("planar3r-hs", "long").law.ts == pytest.approx(TH.CH3_3R["long_switch_time"], abs=5e-3)
    d = TT.get("planar3r-hs", "long").path().x(1.0) - TT.get("planar3r-hs", "long").path().x(0.0)
    assert np.allclose(d, [0.83, 0.83])


# -- metrics against independent computations -----------------------------------------------------
def test_mean_torque_norm_is_the_time_average():
    t = np.linspace(0.0, 2.0, 2001)
    tau = np.column_stack([3 * np.sin(t), 3 * np.cos(t)])  # ‖τ‖ = 3
    assert MX.mean_tau_norm(t, tau) == pytest.approx(3.0, abs=1e-12)
    tau = np.column_stack([t, 0 * t])  # ∫ t dt / 2 = 1
    assert MX.mean_tau_norm(t, tau) == pytest.approx(1.0, abs=1e-9)
    with pytest.raises(InputError):
        MX.mean_tau_norm([0.0], [[1.0]])


def test_tau_limit_ratio_against_a_loop():
    rng = np.random.default_rng(3)
    tau = rng.normal(scale=50.0, size=(40, 3))
    lim = np.array([20.0, 100.0, 60.0])
    best = max((abs(tau[k, i]) / lim[i], k, i) for k in range(40) for i in range(3))
    assert MX.tau_limit_ratio(tau, lim) == (pytest.approx(best[0]), best[1], best[2])
    with pytest.raises(InputError, match="3 positive limits"):
        MX.tau_limit_ratio(tau, [1.0, 0.0, 2.0])


def test_peak_ratio_and_oscillation():
    t = np.linspace(0.0, 2.0, 2001)
    sym = np.column_stack([np.sin(np.pi * t / 2), 0 * t])
    late = sym.copy()
    late[1800] = [40.0, 0.0]
    assert MX.peak_ratio(t, sym) == pytest.approx(1.0, abs=1e-3)
    assert MX.peak_ratio(t, late) == pytest.approx(40.0, rel=1e-6)
    # ramp -> no oscillation (point-reflected ends), a 30 Hz ripple of 0.1 -> RMS ≈ 0.1/√2
    ramp = np.column_stack([t, 0 * t])
    assert MX.oscillation(t, ramp) < 1e-12
    rip = sym + np.column_stack([0.1 * np.sin(2 * np.pi * 30 * t) + 0.5, 0 * t])
    assert MX.oscillation(t, rip) == pytest.approx(0.1 / math.sqrt(2), rel=0.1)
    y = np.random.default_rng(1).normal(size=50)
    ma = MX.moving_average(y, 5)
    assert ma[10] == pytest.approx(y[8:13].mean())


@pytest.mark.parametrize("wk, wk1", [(1.0, 0.0), (0.0, 1.0)])
def test_a_zero_weight_makes_q_of_3_19_singular(wk, wk1):
    # the reason resolve_params refuses a zero weight: Q = PᵀWP of (3.19) built here from M, S
    # of the model (not from solutions/), and an explicit null vector
    r = load("planar3r-hs")
    q, qd, T = np.array([0.3, 1.1, -0.7]), np.array([0.4, -0.2, 0.5]), 0.1
    Mk, qp = r.M(q), q + T * qd
    Mp, Sp = r.M(qp), r.S(qp, qd)
    n = r.dof
    P = np.block([[Mk, np.zeros((n, n))], [T * Sp, Mp]])
    W = np.diag(np.repeat([wk, wk1], n))
    Q = P.T @ W @ P
    v1 = np.array([1.0, -2.0, 0.5])
    z = np.concatenate([np.zeros(n), v1]) if wk1 == 0 else np.concatenate([v1, -T * np.linalg.solve(Mp, Sp @ v1)])
    assert np.linalg.norm(Q @ z) <= 1e-9 * np.linalg.norm(Q) * np.linalg.norm(z)
    assert np.linalg.matrix_rank(Q) == n


def test_check_qp_goes_through_the_impl_switch(monkeypatch):
    # --check-qp's OSQP reference is reached via labkit.impl.load("solutions"), like every method
    from labkit import impl

    real, calls = impl.load, []

    class Spy:
        def __init__(self, m):
            self._m = m

        def __getattr__(self, step):
            mod = getattr(self._m, step)
            if step != "ex05_lq":
                return mod

            class L:
                lq_solve = staticmethod(mod.lq_solve)

                @staticmethod
                def lq_solve_qp(*a):
                    calls.append(1)
                    return mod.lq_solve_qp(*a)
            return L

    monkeypatch.setattr(impl, "load", lambda name="solutions": Spy(real(name)))
    run = simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.005, check_qp=True)
    assert len(calls) == len(run.t) and run.qp_gap <= 1e-6
    from labkit.bench import ch3 as B

    rob, task = load("planar3r-hs"), TT.get("planar3r-hs", "long")
    calls.clear()
    B.controller_cost(rob, task, "mtn", B._states(rob, task, 3), qp=True, warmup=1)
    assert len(calls) == 4


def test_joint_limit_violations_are_reported_not_stopped():
    from labkit.model.robot import Robot, spec

    rob = Robot(spec("planar3r-hs"))  # a private instance (copy.copy would return the cached one)
    q0 = np.array(TT.Q0_3R)
    # joint 1 may not move more than 0.01 rad above q0, joint 3 not below q0 − 0.02
    rob.q_min = np.array([-np.inf, -np.inf, q0[2] - 0.02])
    rob.q_max = np.array([q0[0] + 0.01, np.inf, np.inf])
    run = simulate(rob, "short", "mtn", plant="model", tf=0.6)
    assert run.ok and len(run.t) == 601  # not a stop
    expect = []
    for i in range(3):
        ks = [k for k in range(len(run.t)) if run.q[k, i] > rob.q_max[i] or run.q[k, i] < rob.q_min[i]]
        if ks:
            far = max(ks, key=lambda k: max(run.q[k, i] - rob.q_max[i], rob.q_min[i] - run.q[k, i]))
            expect.append((i + 1, run.q[far, i], run.t[ks[0]]))
    got = [(v["joint"], v["worst"], v["first_t"]) for v in run.q_limit_violations]
    assert expect and got == expect
    assert run.status.startswith("warning: q outside its limits (joint")
    w = [w for w in run.warnings if w.startswith("q outside")][0]
    assert f"first at t = {expect[0][2]:.3f} s" in w and "not stopped" in w
    assert MX.summary(run)["q_limit_violations"] == run.q_limit_violations


def test_oscillation_warning_rule():
    from labkit.ch3 import loop as C

    rob = load("planar3r-hs")
    t = np.linspace(0.0, 2.0, 201)
    smooth = np.column_stack([np.sin(np.pi * t / 2), 0 * t, 0 * t])
    x = np.zeros((t.size, 2))

    def warned(qd):
        w, _ = C.run_warnings(rob, x, x, np.zeros_like(qd), t=t, qd=qd)
        return [s for s in w if s.startswith("oscillation")]

    # a 25 Hz wiggle of amplitude a on a unit hump: RMS of the fast part ≈ a/√2 = 0.14 (independent of
    # labkit's moving average), so a = 0.2 (0.14 > 0.075·1.2) trips it and a = 0.05 (0.035) does not
    wig = np.column_stack([np.sin(2 * np.pi * 25 * t), 0 * t, 0 * t])
    assert warned(smooth) == [] and warned(smooth + 0.05 * wig) == []
    w = warned(smooth + 0.2 * wig)
    assert len(w) == 1 and w[0].startswith("oscillation 0.1") and "> 0.075·max‖q̇‖" in w[0]
    assert 0.12 <= float(w[0].split()[1]) <= 0.15
    # the same shape at rest-level speeds is round-off, not oscillation: the absolute floor
    assert warned(1e-4 * (smooth + 0.2 * wig)) == []
    # a stopped run is judged by its divergence, not its oscillation
    w, _ = C.run_warnings(rob, x, x, np.zeros((t.size, 3)), stopped_at=1.0, t=t, qd=smooth + 0.2 * wig)
    assert not [s for s in w if s.startswith("oscillation")]


# -- the compiled step (labkit.ch3.compiled) against the solutions as written ------------------------
#: Σ|τ| over the 3R long run on the model plant, computed before the step was compiled (and before
#: the argument checks left the steps); the runs must not move
TAU_ABS_SUM_BEFORE = {"mtn": 140991.22110110888, "mtnd": 76080.44068602938, "mbp": 41237.51271761504,
                      "mbpd": 73978.38122326141}


def test_the_compiled_step_gives_the_run_as_written_and_of_before(long_runs):
    """The reference runs compiled (one compiled call a step, timed as such); the same run with
    the solutions' functions as written in Python is the same run, and it is the run of before."""
    from labkit import jit

    for m in METHODS:
        fast, written = long_runs[m], simulate("planar3r-hs", "long", m, plant="model", compiled=False)
        assert ("compiled_us" in fast.timings) is jit.AVAILABLE and "build_us" in written.timings, m
        assert fast.t[-1] == written.t[-1] == pytest.approx(1.823)
        scale = float(np.abs(written.tau).max())
        assert float(np.abs(fast.tau - written.tau).max()) <= 1e-10 * scale, m
        assert float(np.abs(fast.q - written.q).max()) <= 1e-10, m
        assert float(np.abs(fast.tau).sum()) == pytest.approx(TAU_ABS_SUM_BEFORE[m], rel=1e-10), m


@pytest.mark.parametrize("robot, task", [("ur10", "half-circle"), ("lwr4", "line")])
def test_the_compiled_step_equals_the_written_one_on_the_spatial_arms(robot, task):
    for m in METHODS:
        fast = simulate(robot, task, m, plant="model", tf=0.3, compiled=True)
        written = simulate(robot, task, m, plant="model", tf=0.3, compiled=False)
        assert float(np.abs(fast.tau - written.tau).max()) <= 1e-10 * float(np.abs(written.tau).max()), m


def test_a_students_code_and_a_new_method_run_as_written():
    from labkit.ch3.loop import compiled_step, resolve
    from labkit.ch3.methods import method

    rob, task = load("planar3r-hs"), TT.get("planar3r-hs", "long")
    st = resolve(rob, task, method("mtn"))
    assert compiled_step("exercises", rob, st) is None and compiled_step("solutions", rob, st) is not None
    toy = dataclasses.replace(method("mtn"), name="toy")  # a record without a compiled step
    assert compiled_step("solutions", rob, dataclasses.replace(st, method=toy)) is None


def test_an_arm_the_chain_does_not_model_runs_as_written(monkeypatch):
    """The compiled step takes its model from the chain; an arm that is not a serial chain of
    revolute joints (here: said to be one that is not) runs the reference as written, with
    Pinocchio's model, to the same torques."""
    from labkit.ch2.fast import chain as CH
    from labkit.ch3.loop import compiled_step, resolve
    from labkit.ch3.methods import method

    rob, task = load("planar3r-hs"), TT.get("planar3r-hs", "long")
    fast = simulate("planar3r-hs", "long", "mbpd", plant="model", tf=0.05, compiled=True)
    monkeypatch.setattr(CH, "why_not", lambda robot: "a prismatic joint")
    assert compiled_step("solutions", rob, resolve(rob, task, method("mbpd"))) is None
    written = simulate("planar3r-hs", "long", "mbpd", plant="model", tf=0.05, compiled=True)
    assert "compiled_us" in fast.timings and "compiled_us" not in written.timings
    assert float(np.abs(fast.tau - written.tau).max()) <= 1e-10 * float(np.abs(written.tau).max())


def test_the_loop_refuses_a_desired_motion_with_a_nan():
    """The desired motion enters the loop once, up front: a NaN in it is refused by name."""
    from labkit.ch3.loop import simulate as sim

    task = TT.get("planar3r-hs", "long")

    class Broken(type(task)):
        def desired(self, t):
            x, xd, xdd = super().desired(t)
            xdd = xdd.copy()
            xdd[len(t) // 2, 0] = np.nan
            return x, xd, xdd

    bad = Broken(**{f: getattr(task, f) for f in task.__dataclass_fields__})
    with pytest.raises(InputError) as e:
        sim("planar3r-hs", bad, "mtn", plant="model", tf=0.05)
    assert e.value.name == "xdd_d"


def test_a_step_not_built_runs_as_written_unless_compiled_is_asked_for(monkeypatch):
    """compiled=None (the default) takes the compiled step only where it is built already, as plan's
    fast=None: a short run on a fresh install is faster as written than the step's compilation."""
    from labkit import jit
    from labkit.ch3 import compiled as C

    if not jit.AVAILABLE:
        pytest.skip(jit.WHY_NOT)
    monkeypatch.setattr(C, "ready", lambda method: False)
    assert "build_us" in simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.01).timings
    assert "compiled_us" in simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.01, compiled=True).timings
    monkeypatch.setattr(C, "ready", lambda method: True)
    assert "compiled_us" in simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.01).timings
