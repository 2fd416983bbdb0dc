"""labkit plan: the pipeline (method -> joint path -> TOPP) and the CLI.

Independent checks: torques are recomputed from M(q) q̈ + n(q, q̇) (not toppra's or labkit's
RNEA call), the task point is compared with the path through the robot's own forward
kinematics, and the bang-bang property is read from the recomputed torques/velocities.
Coarse Δs and grids keep the file fast."""
import json
import os
import subprocess
import sys

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest

from conftest import run_main
from labkit.errors import InputError, UnknownNameError
from labkit import methods
from labkit.ch2.methods import thesis_delta
from labkit.ch2.plan import plan
from labkit.ch2.topp import ARC_KINDS, bang_bang_report, profile_arcs
from labkit.cli.errors import user_message
from labkit.model.robot import load

FAST = ["--ds", "0.01", "--topp-grid", "100"]


def run_cli(args, capsys):
    return run_main(capsys, *args)


# -- the trajectory keeps the bounds and is bang-bang (Sec. 2.2, Fig. 2.5) -------------------------
@pytest.fixture(scope="module", params=["pgv", "wpv", "acc"])
def planned(request):
    # velocity limits on, so both kinds of bound take part; the grid fine enough to resolve switches
    return plan("planar3r", "line", request.param, velocity_limits=True, ds=0.004, grid=1000)


def test_bounds_hold_when_resampled(planned):
    r, t = planned.robot, planned.topp
    tau = np.array([r.M(q) @ a + r.n(q, v) for q, v, a in zip(t.q, t.qd, t.qdd)])
    assert len(t.t) >= 10 * 1000  # resampled at 10× the grid density
    assert np.max(np.abs(tau) / r.tau_max) <= 1.01
    assert np.max(np.abs(t.qd) / r.qd_max) <= 1.01
    assert planned.summary()["max_tau_ratio"] == pytest.approx(np.max(np.abs(tau) / r.tau_max), abs=1e-6)


#: (method, params, grid at which the bang-bang property holds to 2 % outside the switch segments:
#: with Δs = 0.004 and velocity limits on; the shortfall halves each time N doubles)
BANG_BANG = [
    ("pgv", {"delta": 5.0}, 1000),
    ("wpv", {"gamma": 1.3, "gamma_mode": "matrix"}, 8000),
    ("wpv", {"gamma": 1.3, "gamma_mode": "elementwise"}, 4000),
    ("wpv", {"gamma": 1.0, "gamma_mode": "matrix"}, 8000),
    ("acc", {"gamma_mode": "matrix"}, 4000),
    ("acc", {"gamma_mode": "elementwise"}, 1000),
]


@pytest.fixture(scope="module", params=BANG_BANG, ids=lambda c: f"{c[0]}-{'-'.join(map(str, c[1].values()))}")
def bb_case(request):
    method, params, n_ok = request.param
    return plan("planar3r", "line", method, velocity_limits=True, ds=0.004, grid=1000, **params), n_ok


def _independent_saturation(r, t):
    tau = np.array([r.M(q) @ a + r.n(q, v) for q, v, a in zip(t.q, t.qd, t.qdd)])
    return np.maximum(np.max(np.abs(tau) / r.tau_max, axis=1), np.max(np.abs(t.qd) / r.qd_max, axis=1))


def test_bang_bang_every_segment_is_at_a_bound_or_a_switch(bb_case):
    """Sec. 2.2: s̈ is β (accelerate) or α (decelerate) or the profile rides MVC_v. In the discrete
    profile the only segments with no bound active at either end are the β → α switches, one
    segment each (the constant s̈ there is intermediate)."""
    pl, _ = bb_case
    rep = bang_bang_report(pl.robot, pl.topp)
    assert rep["unbounded"] == [], rep["unbounded"]
    assert 1 <= len(rep["switches"]) <= 4
    assert all(d["segments"] == 1 and (d["from"], d["to"]) == ("accel", "decel") for d in rep["switches"])
    arcs = profile_arcs(pl.robot, pl.topp)
    inner = (arcs.grid[:-1] > 0.02) & (arcs.grid[1:] < 0.98)
    bound = np.maximum(arcs.start_sat, arcs.end_sat)
    at_v = arcs.kind == "velocity"
    ok = (arcs.kind == "switch") | at_v | (bound >= 1 - 1e-4)
    assert ok[inner].all()
    assert set(arcs.kind) <= set(ARC_KINDS)


def test_bang_bang_within_2_percent_outside_switches(bb_case):
    """At every sample away from the ends and outside the switch segments some joint is within 2 %
    of a bound (Fig. 2.5), at the grid of BANG_BANG; on coarser grids the shortfall is the drift of
    the active joint's torque across one segment of constant s̈ (grid lag): it equals the lag and
    halves when the grid doubles."""
    from labkit.ch2 import topp as T

    pl, n_ok = bb_case
    r, t = pl.robot, pl.topp
    rep = bang_bang_report(r, t)
    # the gap from independently computed torques (M q̈ + n) equals the report's
    arcs = profile_arcs(r, t)
    seg = np.clip(np.searchsorted(arcs.grid, t.s_t, side="right") - 1, 0, arcs.kind.size - 1)
    keep = (t.s_t >= 0.02) & (t.s_t <= 0.98) & (arcs.kind[seg] != "switch")
    gap = float(np.max(1 - _independent_saturation(r, t)[keep]))
    assert gap == pytest.approx(rep["gap"], abs=1e-6)
    assert rep["gap"] <= rep["lag"] + 1e-3  # one end of the segment is at the bound
    if rep["gap"] > 0.02:
        assert rep["cause"] in ("grid lag", "zero-inertia")
        t2 = T.solve(r, pl.jpath, velocity_limits=True, grid=2000)
        assert bang_bang_report(r, t2)["gap"] <= 0.6 * rep["gap"]
    fine = t if n_ok == 1000 else T.solve(r, pl.jpath, velocity_limits=True, grid=n_ok)
    rf = bang_bang_report(r, fine)
    assert rf["gap"] <= 0.02 and rf["unbounded"] == []


def test_switch_segments_are_really_unbounded(bb_case):
    """Leaving the switch segments out matters: their samples fall more than 2 % short of every
    bound, and each is one segment of Δs = 0.001."""
    pl, _ = bb_case
    r, t = pl.robot, pl.topp
    rep = bang_bang_report(r, t)
    arcs = profile_arcs(r, t)
    sat = _independent_saturation(r, t)
    inner = (t.s_t >= 0.02) & (t.s_t <= 0.98)
    assert rep["gap_all"] > 0.02 and rep["gap_all"] == pytest.approx(float(np.max(1 - sat[inner])), abs=1e-6)
    seg = np.clip(np.searchsorted(arcs.grid, t.s_t, side="right") - 1, 0, arcs.kind.size - 1)
    in_switch = inner & (arcs.kind[seg] == "switch")
    assert sat[in_switch].min() < 0.98
    for d in rep["switches"]:
        k = int(np.argmin(np.abs(arcs.grid - d["s"])))
        assert arcs.grid[k + 1] - arcs.grid[k] == pytest.approx(0.001)


def test_joint_path_follows_the_cartesian_path(planned):
    r, jp, path = planned.robot, planned.jpath, planned.path
    err = np.array([np.linalg.norm(path.x(s) - r.fk(q)) for s, q in zip(jp.s, jp.q)])
    if planned.method == "acc":
        # the PD term of (2.28) removes the 7.1 mm start offset of q0 = (π/4, π/4, π/4)
        assert err[0] == pytest.approx(0.0071068, abs=1e-6)
        assert err[-1] < 1e-5
    else:
        # first-order schemes integrate x' only: the offset is carried unchanged
        assert np.allclose(err, 0.0071068, atol=2e-4)
    assert planned.summary()["final_task_error"] == pytest.approx(err[-1], abs=1e-9)


def test_max_task_error_is_the_largest_over_every_sample():
    # the start is on the path, so what is reported is the integrator's own tracking error
    r = plan("ur10", "circle", "acc", q0_policy="shift", ds=0.002, grid=50)
    jp, rob = r.jpath, r.robot
    err = np.array([np.linalg.norm(r.path.x(s) - rob.fk(q)) for s, q in zip(jp.s, jp.q)])
    assert r.initial_task_error < 1e-12 and err.max() > 1e-5
    assert r.max_task_error == pytest.approx(err.max(), rel=1e-9)
    assert r.final_task_error == pytest.approx(err[-1], rel=1e-9, abs=1e-15)
    assert jp.info["max_task_error"] == r.max_task_error


def test_tf_is_the_integral_of_ds_over_sdot(planned):
    t = planned.topp
    s, sd = t.grid, t.sd
    tf = np.sum(2 * np.diff(s) / (sd[1:] + sd[:-1]))
    assert planned.tf == pytest.approx(tf, rel=1e-9)
    assert planned.tf == pytest.approx(t.t[-1], rel=1e-9)


# -- joint ranges: reported, not imposed (the thesis' Ch. 2 experiments ignore them) ---------------
def test_q_limit_violations_found_by_an_independent_scan():
    r = plan("lwr4", "line", "acc", ds=0.005, grid=50)
    rob, q, s = r.robot, r.jpath.q, r.jpath.s
    lo, hi = np.array(rob.model.lowerPositionLimit), np.array(rob.model.upperPositionLimit)
    expect = {}
    for i in range(rob.dof):
        out = (q[:, i] < lo[i]) | (q[:, i] > hi[i])
        if out.any():
            worst = q[:, i].max() if q[:, i].max() - hi[i] > lo[i] - q[:, i].min() else q[:, i].min()
            expect[i + 1] = (worst, s[np.flatnonzero(out)[0]])
    got = {v["joint"]: (v["worst"], v["s"]) for v in r.q_limit_violations}
    assert 5 in got and got.keys() == expect.keys()  # the issue: q5 ends near 4.96 (range ±2.97)
    for j, (w, s0) in expect.items():
        assert got[j] == (pytest.approx(w), pytest.approx(s0))
    assert abs(got[5][0]) > 4.5
    assert len(r.warnings) == len(got) and "do not impose joint position limits" in r.warnings[0]
    assert r.summary()["q_limit_violations"] == r.q_limit_violations


def test_cli_warns_about_joint_ranges_and_json_lists_them(capsys):
    code, out, err = run_cli(["plan", "--robot", "lwr4", "--task", "line", "--method", "pgv",
                              "--ds", "0.005", "--topp-grid", "50",
                              "--q0", "-1.12,1.80,-0.55,1.71,3.1,0.29"], capsys)
    text = " ".join(out.split())
    assert code == 0, err
    assert "warning: q0 is outside the joint range: joint 5 = 3.1 rad (range ±2.97 rad)" in text
    assert "joint 5 (joint5) range ±2.97 rad: q(s) is outside it from s = 0 (q0)" in text
    code, out, err = run_cli(["plan", "--json", *FAST], capsys)
    d = json.loads(out)
    assert code == 0 and d["q_limit_violations"] == [] and d["warnings"] == []  # planar3r: no limits


# -- the start: refused when absurd, noted only when it matters -----------------------------------
def test_far_start_is_refused_with_the_ways_out():
    # a Python caller reads the keywords to pass, the command line its options (same error)
    with pytest.raises(InputError, match=r"192\.1 cm .*q0_policy='shift' .*auto_q0=True .*a q0 whose f\(q0\) "
                                         r"is on x\(0\)") as ei:
        plan("planar3r", "line", "pgv", q0=[0.0, 0.0, 0.0], ds=0.02, grid=50)
    assert "use --shift-path (translate the path" in user_message(ei.value) and "--auto-q0" in user_message(ei.value)


@pytest.mark.parametrize("offset,noted", [(1e-5, False), (2e-4, True), (0.04, True)])
def test_start_offset_note_only_from_a_tenth_of_a_millimetre(offset, noted):
    from labkit.paths import from_spec

    r = load("planar3r")
    q0 = np.array([np.pi / 4] * 3)
    x0 = r.fk(q0) + np.array([offset, 0.0])
    res = plan(r, None, "wpv", gamma=0.0, path=from_spec({"type": "line", "p0": x0.tolist(), "p1": [0.75, 0.2]}),
               q0=q0, ds=0.02, grid=50)
    assert res.initial_task_error == pytest.approx(offset, rel=1e-6)
    assert any(n.startswith("f(q0) is") for n in res.summary()["notes"]) == noted


def test_huge_q0_is_refused_before_integrating_without_numpy_warnings(capsys):
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        code, out, err = run_cli(["plan", "--q0", "2**1000,1,1", *FAST], capsys)
    assert code == 2 and not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    text = " ".join(err.split())
    assert "q0 = [1.07e+301, 1, 1]: joint 1 is beyond ±1000 rad" in text and "NaN" not in text
    assert plan("planar3r", "line", "pgv", q0=[np.pi / 4 + 2 * np.pi, np.pi / 4, np.pi / 4], ds=0.02,
                grid=50).tf > 0  # a turn or two is fine


# -- conventions -----------------------------------------------------------------------------------
def test_thesis_delta_is_per_sample():
    assert thesis_delta(0.005) == pytest.approx(5.0)
    assert thesis_delta(0.005, ds=0.002) == pytest.approx(2.5)


def test_pgv_delta_zero_is_plain_pseudoinverse():
    # PGV with δ = 0 and WPV with γ = 0 (matrix) are both (2.11): same joint path
    a = plan("planar3r", "line", "pgv", delta=0.0, ds=0.02, grid=50)
    b = plan("planar3r", "line", "wpv", gamma=0.0, ds=0.02, grid=50)
    assert np.allclose(a.jpath.q, b.jpath.q, atol=1e-10)


def test_shift_and_project_start_on_the_path():
    r = load("planar3r")
    sh = plan("planar3r", "line", "wpv", gamma=0.0, q0_policy="shift", ds=0.02, grid=50)
    assert sh.initial_task_error < 1e-12
    assert np.allclose(sh.path.x(0.0), r.fk(sh.q0))
    pr = plan("planar3r", "line", "wpv", gamma=0.0, auto_q0=True, ds=0.02, grid=50)
    assert pr.initial_task_error < 1e-4 and pr.q0_policy == "project"


def test_method_params_refuse_bad_values():
    with pytest.raises(UnknownNameError, match="pgv"):
        plan("planar3r", "line", "foo")
    acc = methods.get("acc")
    with pytest.raises(InputError, match=r"^kp = -1: expected a number ≥ 0") as ei:
        acc.make_params({"kp": -1})
    assert (ei.value.name, ei.value.value) == ("kp", -1.0)
    with pytest.raises(InputError, match=r"^delta2 = 1.5: expected a number in \[0, 1\] \(δ2 of the δ1 bound, \(2.25\)\)"):
        acc.make_params({"delta2": 1.5})
    with pytest.raises(InputError, match="gamma_mode = exp: expected one of matrix, elementwise"):
        acc.make_params({"gamma_mode": "exp"})
    # a parameter the method does not have is refused, not ignored (a typo would change nothing)
    with pytest.raises(InputError, match="gamma: expected a parameter of PGV: delta"):
        plan("planar3r", "line", "pgv", gamma=1.0, ds=0.02, grid=50)


# -- CLI -------------------------------------------------------------------------------------------
def test_cli_json_keys(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(["plan", "--method", "acc", "--json", *FAST], capsys)
    assert code == 0, err
    d = json.loads(out)
    for k in ("tf", "joint_path_length", "max_tau_ratio", "max_qd_ratio", "method", "params", "robot",
              "task", "q0", "final_task_error", "figures"):
        assert k in d
    assert d["method"] == "acc" and d["robot"] == "planar3r" and d["task"] == "line"
    assert d["params"]["gamma"] == 0.8 and d["params"]["delta2"] == 0.1  # Table 2.1's ACC
    assert d["figures"] == [] and list(tmp_path.iterdir()) == []  # no figure unless asked


def test_cli_writes_figures_only_with_out(capsys, tmp_path):
    out_dir = tmp_path / "figs"
    code, out, err = run_cli(["plan", "--method", "wpv", "--gamma", "0.5", "--json", "--out", str(out_dir),
                              *FAST], capsys)
    assert code == 0, err
    figs = json.loads(out)["figures"]
    assert len(figs) == 4
    for f in figs:
        assert os.path.getsize(f) > 5000 and f.endswith(".png")


def test_cli_text_output(capsys):
    code, out, err = run_cli(["plan", "--method", "pgv", "--delta", "5", *FAST], capsys)
    assert code == 0, err
    for word in ("t_f", "joint path length", "max |τ|/τ_max", "delta = 5", "7.11 mm"):
        assert word in out


def test_cli_task_list(capsys):
    code, out, _ = run_cli(["plan", "--task", "list", "--json"], capsys)
    assert code == 0
    names = {(t["robot"], t["name"]) for t in json.loads(out)}
    assert {("planar3r", "line"), ("ur10", "line"), ("ur10", "circle"), ("lwr4", "line"),
            ("lwr4", "ellipse")} <= names


def test_cli_task_file(capsys, tmp_path):
    f = tmp_path / "t.toml"
    f.write_text('[robot]\nname = "planar3r"\nq0 = [0.7853981634, 0.7853981634, 0.7853981634]\n'
                 '[path]\ntype = "line"\np0 = [0.0, 1.2071067812]\np1 = [0.5, 0.6]\n'
                 '[method]\nname = "wpv"\ngamma = 0.5\n')
    code, out, err = run_cli(["plan", "--task-file", str(f), "--json", *FAST], capsys)
    assert code == 0, err
    d = json.loads(out)
    assert d["method"] == "wpv" and d["params"]["gamma"] == 0.5 and d["initial_task_error"] < 1e-9


BAD = [
    (["--method", "foo"], "known methods: acc, pgv, wpv"),
    (["--task", "nope"], "line"),
    (["--robot", "r2d2"], "planar3r"),
    (["--null-damping", "-1"], "--null-damping = -1: expected a number ≥ 0 (null-space damping D = d·I, (2.24))"),
    (["--kp", "-5"], "--kp = -5: expected a number ≥ 0"),
    (["--q0", "1,2"], "3"),
    (["--ds", "0"], "--ds"),
    (["--tau-scale", "2"], "--tau-scale = 2: expected a number in [0.001, 1]: the fraction of the robot's nominal τ_max"),
    (["--qd-scale", "1.5"], "--qd-scale = 1.5: expected a number in [0.001, 1]"),
    (["--tau-scale", "0"], "--tau-scale = 0: expected a number in [0.001, 1]"),
    (["--method", "ACC", "--topp-grid", "5"], "--topp-grid = 5: expected an integer ≥ 10"),
    (["--q0", "0,0,0"], "is 192.1 cm from the path start x(0) = [0.0, 1.2] m (more than 5 cm)"),
]


@pytest.mark.parametrize("args,msg", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_cli_bad_input_exit_2(args, msg, capsys):
    code, out, err = run_cli(["plan", *FAST, *args], capsys)
    assert code == 2
    assert "error" in err and msg in err.replace("\n", " ")
    assert "Traceback" not in err + out


def test_cli_path_leaving_workspace(capsys, tmp_path):
    # planar3r reaches 1.5 m; a line to (2, 0) leaves the workspace
    f = tmp_path / "far.toml"
    f.write_text('[path]\ntype = "line"\np0 = [0.0, 1.2071067812]\np1 = [2.0, 0.0]\n')
    code, out, err = run_cli(["plan", "--task-file", str(f), "--method", "wpv", "--gamma", "0", *FAST], capsys)
    assert code == 2 and "s = " in err and "workspace" in err.replace("\n", " ")
    assert "a smaller --ds" in err.replace("\n", " ")  # FAST's Δs = 0.01 is coarser than the thesis'
    assert "Traceback" not in err
    code, out, err = run_cli(["plan", "--task-file", str(f), "--method", "wpv", "--gamma", "0",
                              "--ds", "0.001", "--topp-grid", "100"], capsys)
    assert code == 2 and "workspace" in err.replace("\n", " ") and "--ds" not in err


def test_workspace_error_at_a_coarse_ds_suggests_a_smaller_one():
    from labkit.errors import WorkspaceError

    # the UR10 circle with ACC: RK4 at Δs = 0.005 drifts > 1 mm off the path, Δs = 0.002 does not
    with pytest.raises(WorkspaceError, match=r"At ds=0.005 .* a smaller ds \(thesis: 0.001\) may help") as ei:
        plan("ur10", "circle", "acc", ds=0.005, grid=50)
    assert "At --ds 0.005 the RK4 error alone" in user_message(ei.value) and not ei.value.singular
    assert 0 < ei.value.s < 1 and ei.value.error > 1e-3  # the fields say where and how far
    assert plan("ur10", "circle", "acc", ds=0.002, grid=50).max_task_error < 1e-3


def test_cli_bounds_too_tight(capsys):
    # the UR10 cannot even hold itself against gravity with 1 % of its torques
    code, out, err = run_cli(["plan", "--robot", "ur10", "--task", "line", "--method", "wpv",
                              "--tau-scale", "0.01", *FAST], capsys)
    assert code == 2 and "joint" in err and "Traceback" not in err


def test_cli_subprocess_no_traceback():
    p = subprocess.run([sys.executable, "-m", "labkit", "plan", "--method", "bogus"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    assert "Traceback" not in p.stderr and "bogus" in p.stderr


# -- student code that is not written yet ----------------------------------------------------------
@pytest.mark.parametrize("method,step,left", [
    ("pgv", "ex02: implement pgv_qp (eq. 2.12)", "weighted_pinv (ex01); grad_k_dyn, grad_k_of, k_dyn, k_of, pgv (ex02)"),
    ("wpv", "ex03: implement wpv_qp (eq. 2.15)", "weighted_pinv (ex01); q_gamma, torque_weight, wpv (ex03)"),
    ("acc", "ex04: implement initial_pseudo_velocity (eq. 2.30)",
     "weighted_pinv (ex01); acc_qpp, initial_configuration, acc, delta1_bound, dq_gamma, grad_k1, k1, k1_of, "
     "weighted_pinv_and_grad_k1 (ex04)")])
def test_cli_impl_exercises_names_the_missing_step(method, step, left, capsys):
    """The stub met first, and every other stub the method runs or its step file holds: a
    student sees what is left at once, not one stub a run."""
    code, out, err = run_cli(["plan", "--impl", "exercises", "--method", method, *FAST], capsys)
    flat = " ".join(err.split())
    assert code == 2, err
    assert (f"error: --impl exercises: {step}; still to write for {method.upper()}: {left}; implement them, "
            f"or run with --impl solutions") in flat
    assert "Traceback" not in err + out and len(err.strip().splitlines()) <= 4


def test_cli_impl_folder_with_a_missing_step(capsys, tmp_path):
    # a student's folder: the reference steps, except ex02 still the stub
    import shutil
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    folder = tmp_path / "mine"
    shutil.copytree(root / "solutions", folder)
    shutil.copy(root / "exercises" / "ex02_pgv.py", folder / "ex02_pgv.py")
    code, out, err = run_cli(["plan", "--impl", str(folder), "--method", "pgv", *FAST], capsys)
    assert code == 2 and "ex02: implement pgv_qp (eq. 2.12)" in err and "Traceback" not in err
    assert f"--impl{folder}:" in "".join(err.split())  # rich may wrap the long path
    code, out, err = run_cli(["plan", "--impl", str(folder), "--method", "wpv", "--json", *FAST], capsys)
    assert code == 0, err  # the steps that exist run
    assert json.loads(out)["impl"] == str(folder)


def test_cli_3d_path_without_robot_names_the_assumed_robot(capsys, tmp_path):
    f = tmp_path / "spatial.toml"
    f.write_text('[path]\ntype = "line"\np0 = [0.3, 0.5, 1.0]\np1 = [0.3, 0.9, 0.5]\n')
    code, out, err = run_cli(["plan", "--task-file", str(f), *FAST], capsys)
    flat = " ".join(err.split())
    assert code == 2 and "Traceback" not in err + out
    assert "the path is 3-D but planar3r (the default robot" in flat and "is 2-D" in flat
    assert "--robot NAME" in flat and '[robot] name = "NAME"' in flat and "ur10, lwr4" in flat
    # naming the robot explicitly: no "default" in the message, and a 3-D robot runs the file
    code, out, err = run_cli(["plan", "--task-file", str(f), "--robot", "planar3r-hs", *FAST], capsys)
    assert code == 2 and "planar3r-hs is 2-D" in " ".join(err.split()) and "default" not in err
    code, out, err = run_cli(["plan", "--task-file", str(f), "--robot", "ur10", "--method", "wpv",
                              "--gamma", "0", "--json", *FAST], capsys)
    assert code == 0, err
    assert json.loads(out)["robot"] == "ur10"


def test_plan_refuses_a_path_of_the_wrong_dimension():
    from labkit.paths import Line

    with pytest.raises(InputError, match="the path is 3-D but planar3r is 2-D"):
        plan("planar3r", path=Line((0.3, 0.5, 1.0), (0.3, 0.9, 0.5)), method="wpv", ds=0.02, grid=50)


# -- --auto-q0: (2.29) on each task, its options ---------------------------------------------------
def test_cli_auto_q0_settles_on_the_default_task(capsys):
    from labkit.solutions.ex04_acc import k1

    code, out, err = run_cli(["plan", "--auto-q0", "--json", *FAST], capsys)
    assert code == 0, err
    d = json.loads(out)
    r = load("planar3r")
    q0 = np.array(d["q0"])
    # (2.29) put f(q0) on x(0) and lowered k1 (2.23) along the null space, from q0 = (π/4, π/4, π/4)
    assert np.linalg.norm(r.fk(q0) - np.array([0.0, 1.2])) < 1e-6 and d["initial_task_error"] < 1e-6
    t0 = np.array([0.6, -0.8])
    assert k1(r, q0, t0, 0.8) < 0.8 * k1(r, np.full(3, np.pi / 4), t0, 0.8)
    assert any("(2.29)" in n and "δ1 = 10" in n for n in d["notes"])


@pytest.mark.parametrize("robot,task", [("ur10", "line"), ("ur10", "circle"), ("lwr4", "line"),
                                        ("lwr4", "ellipse")])
def test_auto_q0_settles_on_every_spatial_task(robot, task):
    from labkit import impl
    from labkit.ch2 import tasks as plan_tasks
    from labkit.ch2.start import AUTO_Q0, resolve_q0

    tk = plan_tasks.get(robot, task)
    r, path = load(robot), tk.path()
    acc = methods.get("acc")
    q, _, notes = resolve_q0(r, path, np.array(tk.q0), "project", impl.load("solutions"), acc,
                             acc.make_params(tk.params["acc"]), tk.auto_q0_params)
    assert np.linalg.norm(r.fk(q) - path.x(0.0)) < 1e-4  # on x(0) (the task's q0 is 0-2 mm off)
    assert f"D = {AUTO_Q0['damping']:g}·I" in notes[0]


def test_cli_auto_q0_failure_names_real_options(capsys):
    # the old defaults (δ1 = 1, D = 2) creep on past t_max: the advice must name options that exist
    code, out, err = run_cli(["plan", "--auto-q0", "--q0-delta1", "1", "--q0-damping", "2", "--q0-tmax", "5",
                              *FAST], capsys)
    flat = " ".join(err.split())
    assert code == 2 and "Traceback" not in err
    assert "--auto-q0: (2.29) did not settle within --q0-tmax 5 s" in flat
    assert "raise --q0-damping or --q0-tmax, or lower --q0-delta1" in flat
    assert "now --q0-delta1 1, --q0-damping 2" in flat
    import re

    from labkit.cli.app import app
    from typer.testing import CliRunner

    helptext = CliRunner().invoke(app, ["plan", "--help"], terminal_width=200).output
    for opt in re.findall(r"--q0-[a-z0-9]+", flat):
        assert opt in helptext, opt
    code, out, err = run_cli(["plan", "--auto-q0", "--q0-tmax", "0", *FAST], capsys)
    assert code == 2 and "--q0-tmax" in err


def test_cli_refuses_to_overwrite_figures_without_force(capsys, tmp_path):
    folder = tmp_path / "figs"
    args = ["plan", "--method", "pgv", "--out", str(folder), "--figures", "phase", *FAST]
    code, out, err = run_cli(args, capsys)
    assert code == 0, err
    (fig,) = folder.iterdir()
    fig.write_bytes(b"mine")  # stands for a figure the user wants to keep
    code, out, err = run_cli(args, capsys)
    flat = " ".join(err.split())
    assert code == 2 and "Traceback" not in err + out
    assert "exists: rerun with --force to overwrite it" in flat
    assert fig.read_bytes() == b"mine"
    code, out, err = run_cli([*args, "--force"], capsys)
    assert code == 0, err
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("method,mode,reading", [
    ("wpv", "elementwise", r"$\gamma$ = 1.3, $Q_\gamma = Q^{\circ\gamma}$ (entry-wise)"),
    ("acc", "matrix", r"$\gamma$ = 0.8, $Q_\gamma = \exp(\gamma \ln Q)$ (matrix)"),
    ("pgv", "matrix", None)])
def test_figures_say_which_q_gamma_reading(method, mode, reading, tmp_path, monkeypatch):
    from labkit.figures import ch2 as plots
    from labkit.figures.plan import write_figures

    titles = {}

    def record(name):
        def fake(*a, title="", **k):
            path = a[1] if name == "phase" else a[2]
            titles[path.name] = title
            return path
        return fake

    monkeypatch.setattr(plots, "save_phase_plane", record("phase"))
    monkeypatch.setattr(plots, "save_normalized", record("normalized"))
    monkeypatch.setattr(plots, "save_strobe", record("strobe"))
    pl = plan("planar3r", "line", method, **({"gamma_mode": mode} if method != "pgv" else {}), ds=0.02, grid=50)
    write_figures(pl, tmp_path)
    assert len(titles) == 4
    for name, title in titles.items():
        assert ("_elementwise_" in name) == (mode == "elementwise")
        if reading:
            assert reading in title, title
        else:
            assert "Q_" not in title and "Q_γ" not in title


# -- messages a new user reads ---------------------------------------------------------------------
def test_cli_header_says_d_once_and_ratios_against_what(capsys):
    code, out, err = run_cli(["plan", "--tau-scale", "0.95", "--json", *FAST], capsys)
    d = json.loads(out)
    code, out, err = run_cli(["plan", "--tau-scale", "0.95", *FAST], capsys)
    assert code == 0, err
    head = out.splitlines()[0]
    assert "D = 0.5·I" in head and "damping" not in head
    row = next(ln for ln in out.splitlines() if "max |τ|/τ_max" in ln)
    # the peak against τ_max, and against the bound imposed (0.95 τ_max), both from the JSON ratio
    assert f"{d['max_tau_ratio'] * 0.95:.4f}" in row and "imposed bound 0.95·τ_max" in row
    assert f"{d['max_tau_ratio']:.4f} of it" in row
    assert d["max_tau_ratio"] <= 1.01 and d["tau_scale"] == 0.95


def test_cli_step_messages_name_cli_options(capsys):
    code, out, err = run_cli(["plan", "--method", "wpv", "--gamma-mode", "elementwise", "--gamma", "0", *FAST],
                             capsys)
    flat = " ".join(err.split())
    assert code == 2 and "use --gamma-mode matrix or another --gamma" in flat and "mode='" not in flat
    assert "Q.^γ, the elementwise reading of (2.17), is not positive definite" in flat
    # the same error from Python names the keywords of plan(): the step's mode is plan's gamma_mode
    with pytest.raises(InputError, match=r"^Q.\^γ, the elementwise reading .*use gamma_mode='matrix'"):
        plan("planar3r", "line", "wpv", gamma=0.0, gamma_mode="elementwise", ds=0.02, grid=50)


def test_cli_task_file_folder_and_robot_table_without_name(capsys, tmp_path):
    code, out, err = run_cli(["plan", "--task-file", str(tmp_path), *FAST], capsys)
    assert code == 2 and "is a folder" in err and "does not exist" not in err
    f = tmp_path / "noname.toml"
    f.write_text('[robot]\nq0 = [0.7, 0.7, 0.7]\n[path]\ntype = "line"\np0 = [0.0, 1.2]\np1 = [0.5, 0.6]\n')
    code, out, err = run_cli(["plan", "--task-file", str(f), *FAST], capsys)
    assert code == 2 and '[robot] needs name = "' in err and "Traceback" not in err


@pytest.mark.parametrize("args,word", [
    (["--method", "pgv", "--gamma", "1.0"], "--gamma applies to WPV and ACC only; ignored with --method pgv"),
    (["--method", "wpv", "--delta2", "0.3"], "--delta2 applies to ACC only; ignored with --method wpv"),
    (["--method", "pgv", "--gamma-mode", "elementwise"], "--gamma-mode applies to WPV and ACC only"),
    (["--method", "wpv", "--q0-tmax", "5"], "--q0-tmax applies with --auto-q0 only"),
])
def test_cli_warns_about_options_the_method_ignores(args, word, capsys):
    code, out, err = run_cli(["plan", *args, "--json", *FAST], capsys)
    assert code == 0, err
    assert f"warning: {word}" in " ".join(err.split())
    assert len([ln for ln in err.splitlines() if ln.startswith("warning")]) == 1
    json.loads(out)  # stdout stays clean JSON
    code, out, err = run_cli(["plan", "--method", "acc", "--gamma", "1.0", "--delta2", "0.3", *FAST], capsys)
    assert code == 0 and "warning" not in err


def test_cli_help_names_the_tasks_the_task_file_page_and_the_records_parameters():
    import re

    from labkit.cli.app import app
    from typer.testing import CliRunner

    text = " ".join(CliRunner().invoke(app, ["plan", "--help"], terminal_width=400).output.split())
    text = re.sub(r"\s+", " ", text)
    assert "ur10: line, circle" in text and "lwr4: line, ellipse" in text  # the Task panel
    assert "docs/task-file.md" in text
    # the options come from the records: who has the parameter, its equation, its default
    assert "PGV: gain δ per unit s" in text and "ACC: δ of the initial q'(0) (2.30)" in text
    assert "WPV, ACC: exponent γ of Q_γ (2.17), ≥ 0 (default 1)" in text


def test_docstring_examples():
    import doctest

    import labkit.ch2.limits
    import labkit.ch2.methods
    import labkit.ch2.plan
    import labkit.ch2.start
    import labkit.cli.errors

    for mod in (labkit.ch2.plan, labkit.ch2.start, labkit.ch2.limits, labkit.ch2.methods, labkit.cli.errors):
        res = doctest.testmod(mod)
        assert res.attempted >= 1 and res.failed == 0, mod.__name__


# -- messages say what the user wrote, once ------------------------------------------------------
_LINE = '[path]\ntype = "line"\np0 = [0.0, 1.2]\np1 = [0.75, 0.2]\n'


@pytest.mark.parametrize("table,cli_args,words", [
    ('[method]\nname = "pgv"\ndelta = -3\n', [], "[method] delta = -3: expected a number ≥ 0"),
    ('[method]\nname = "pgv"\ndelta = -3\n', ["--delta", "-2"], "--delta = -2: expected a number ≥ 0"),
    ('[method]\nname = "acc"\ndelta2 = 3\n', [], "[method] delta2 = 3: expected a number in [0, 1] (δ2 of the δ1 "
                                                  "bound, (2.25))"),
    ('[method]\nname = "wpv"\ngama = 0.5\n', [],
     "[method] gama is not a method parameter; allowed: name, delta, gamma, gamma_mode, delta2"),
    ('[limits]\ntau_scale = 1.5\n', [], "[limits] tau_scale = 1.5: expected a number in [0.001, 1]: the fraction"),
    ('[limits]\ntau_scale = 1.5\n', ["--tau-scale", "3"], "--tau-scale = 3: expected a number in [0.001, 1]: the fraction"),
])
def test_cli_names_the_task_file_key_or_the_option(table, cli_args, words, capsys, tmp_path):
    f = tmp_path / "t.toml"
    f.write_text(table + _LINE)
    code, out, err = run_cli(["plan", "--task-file", str(f), *FAST, *cli_args], capsys)
    text = " ".join(err.split())
    assert code == 2 and words in text
    if not cli_args:
        assert f"{f}: [" in text and " --" not in text.split("(")[0]


def test_singular_q0_is_said_once(capsys, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[robot]\nname = "planar3r"\nq0 = [1.5707963267948966, 0.0, 0.0]\n[path]\ntype = "line"\np0 = [0.0, 1.5]\n'
                 'p1 = [0.5, 0.5]\n')
    for m in ("pgv", "acc"):
        code, out, err = run_cli(["plan", "--task-file", str(f), "--method", m, *FAST], capsys)
        text = " ".join(err.split())
        assert code == 2 and "q0 = [1.5708, 0.0, 0.0] is singular (J has lost row rank" in text
        assert text.count("lost row rank") == 1 and "move the robot away" not in text
        assert "--ds" not in text  # not an integration drift


def test_cli_other_messages(capsys, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    code, out, err = run_cli(["plan", "--impl", str(f), *FAST], capsys)
    assert code == 2 and "is a file, not a folder" in " ".join(err.split())
    code, out, err = run_cli(["plan", "--robot", "planar3r-hs", *FAST], capsys)
    text = " ".join(err.split())
    assert code == 2 and "planar3r-hs has no Ch. 2 task" in text and "--task-file" in text
    assert "(none" not in text
    code, out, err = run_cli(["plan", "--robot", "ur10", "--task", "line", "--method", "wpv",
                              "--gamma-mode", "elementwise", *FAST], capsys)
    text = " ".join(err.split())
    assert code == 2 and "no weight for (1.3); use --gamma-mode matrix or another --gamma" in text
    from labkit.ch2.plan import times

    assert [times(n) for n in (1, 2, 5)] == ["once", "twice", "5 times"]


# -- the thesis' number beside ours (issue 19) ------------------------------------------------------
def test_a_thesis_task_prints_the_thesis_tf_and_the_reading_that_gives_it(capsys):
    """ACC on the thesis' 3R line: the thesis' 0.3840 s beside ours under (2.17) as written, and the
    element-wise reading named as the one that reproduces it; PGV at the thesis' δ matches with no
    reading to offer; other parameters than the thesis' get no comparison."""
    code, out, err = run_main(capsys, "plan", "--robot", "planar3r", "--task", "line", "--method", "acc", "--json")
    th = json.loads(out)["thesis"]
    assert code == 0 and th["tf"] == 0.384 and th["source"] == "Table 2.1" and th["diff_%"] > 100
    assert th["other_reading"]["gamma_mode"] == "elementwise" and abs(th["other_reading"]["diff_%"]) < 1.5
    code, out, err = run_main(capsys, "plan", "--robot", "planar3r", "--task", "line", "--method", "acc")
    line = next(ln for ln in out.splitlines() if "thesis prints" in ln)
    assert "0.3840 s (Table 2.1)" in line and "--gamma-mode elementwise" in line and "as written" in line
    code, out, err = run_main(capsys, "plan", "--robot", "ur10", "--task", "circle", "--method", "acc")
    line = next(ln for ln in out.splitlines() if "thesis prints" in ln)  # both readings give the same t_f here
    assert "1.1293 s (Table 2.5)" in line and "--gamma-mode" not in line and "dynamic model" in line
    code, out, err = run_main(capsys, "plan", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--json")
    th = json.loads(out)["thesis"]
    assert abs(th["diff_%"]) < 0.1 and "other_reading" not in th
    code, out, err = run_main(capsys, "plan", "--robot", "planar3r", "--task", "line", "--method", "acc",
                              "--gamma", "0.5", "--json")
    assert json.loads(out)["thesis"] is None
