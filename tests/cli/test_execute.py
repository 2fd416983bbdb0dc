"""labkit execute: a plan played on the plant (thesis Sec. 2.4, Figs. 2.16-2.21, Table 2.8). The
numbers checked are properties with an independent side: the plan itself, the other plant, the
clipping rule, the controller's definition."""
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import labkit_inprocess as inproc, labkit_subprocess as run
from conftest import labkit_wide, run_main
from labkit.ch2.execute import execute, gains, reference
from labkit.ch2.plan import plan
from labkit.errors import InputError, UnknownNameError
from labkit.sim.plant import DEFAULT_MISMATCH, Mismatch



@pytest.fixture(scope="module")
def lwr_line():
    """The issue's case: LWR line, ACC, 95 % of q̇_max and τ_max (thesis Sec. 2.4)."""
    return plan("lwr4", task="line", method="acc", tau_scale=0.95, qd_scale=0.95)


#: the issue's plan leaves q5's range (tests/cli/test_joint_ranges.py): these runs play on past it,
#: as the thesis' comparison does, so that the whole plan is executed
PAST = {"joint_limits": "report"}


@pytest.fixture(scope="module")
def lwr_exact(lwr_line):
    return execute(lwr_line, **PAST)


def test_computed_torque_without_mismatch_executes_the_plan(lwr_exact, lwr_line):
    s = lwr_exact.summary()
    print(f"LWR line ACC 95 %, computed torque, no mismatch: mean {s['mean_error']:.2e} m, "
          f"peak {s['peak_error']:.2e} m, final {s['final_error']:.2e} m")
    assert s["mean_error"] < 1e-4 and s["final_error"] < 1e-4
    assert s["tf"] == pytest.approx(lwr_line.tf) and s["clipped_fraction"] == 0.0
    # the plan's own Cartesian motion: x_planned(t) is f of TOPP's q(t), which starts at q0
    assert np.allclose(lwr_exact.x_ref[0], lwr_line.robot.fk(lwr_line.q0), atol=1e-12)
    # the run reaches the end of the plan: the last sample is at the first t_k ≥ t_f
    assert lwr_exact.t[-1] >= lwr_line.tf - 1e-12 and lwr_exact.t[-1] - lwr_line.tf < 1e-3


def test_the_plant_is_the_model_so_the_other_plant_gives_the_same_run(lwr_line, lwr_exact):
    """PyBullet and the Pinocchio model plant, both under the same controller: the same motion."""
    ex_m = execute(lwr_line, plant="model", **PAST)
    assert np.max(np.abs(ex_m.q - lwr_exact.q)) < 1e-8


def test_default_mismatch_makes_the_error_grow_and_reports_it(lwr_line, lwr_exact, tmp_path):
    ex = execute(lwr_line, mismatch=DEFAULT_MISMATCH, **PAST)
    s, s0 = ex.summary(), lwr_exact.summary()
    assert s["mismatch"] == {"payload": 0.5, "friction": 0.1, "torque_delay": 1}
    assert s["mean_error"] > 10 * s0["mean_error"] and s["peak_error"] > 10 * s0["peak_error"]
    # what the joints got is the command clipped at τ_max, one sample late
    r = lwr_line.robot
    assert np.all(np.abs(ex.tau) <= r.tau_max + 1e-12)
    assert np.allclose(ex.tau[1:], np.clip(ex.tau_cmd[:-1], -r.tau_max, r.tau_max), atol=0)
    assert np.allclose(ex.tau[0], r.g(lwr_line.q0))
    # the figures say the mismatch in their title without growing wider than the exact run's
    from PIL import Image

    from labkit.figures import execute as F

    for save in (F.save_path, F.save_joints):
        a, b = save(ex, tmp_path / f"m_{save.__name__}.png"), save(lwr_exact, tmp_path / f"e_{save.__name__}.png")
        assert Image.open(a).size[0] == Image.open(b).size[0], save.__name__


def test_clipping_is_counted_and_bounds_the_torque():
    """Planned at 100 % τ_max, the controller's corrections exceed τ_max: the plant clips them and
    the fraction of clipped samples is what the torques show."""
    pr = plan("planar3r", task="line", method="pgv", ds=0.005, grid=200)
    ex = execute(pr, mismatch=Mismatch(torque_delay=2))
    s = ex.summary()
    r = pr.robot
    over = np.any(np.abs(ex.tau_cmd[:-1]) > r.tau_max, axis=1)
    assert s["clipped_fraction"] == pytest.approx(over.mean()) and s["clipped_fraction"] > 0
    assert s["max_command_ratio"] == pytest.approx(float(np.max(np.abs(ex.tau_cmd[:-1]) / r.tau_max)))
    unclipped = execute(pr, mismatch=Mismatch(torque_delay=2), saturate=False).summary()
    assert unclipped["clipped_fraction"] == 0.0


def test_reference_is_the_plans_trajectory(lwr_line):
    ref = reference(lwr_line, dt=1e-3, hold=0.1)
    traj = lwr_line.topp.traj
    k = 137
    assert np.allclose(ref.q[k], traj(ref.t[k]), atol=1e-12)
    assert np.allclose(ref.qd[k], traj(ref.t[k], 1), atol=1e-12)
    assert np.allclose(ref.tau[k], lwr_line.robot.rnea(ref.q[k], ref.qd[k], ref.qdd[k]))
    after = ref.t > lwr_line.tf
    assert after.any() and np.allclose(ref.qd[after], 0) and np.allclose(ref.q[after], traj(lwr_line.tf))
    # ā_k moves the sampled velocity from q̇_r(t_k) to q̇_r(t_k+1) in one sample
    assert np.allclose(ref.qd[:-1] + 1e-3 * ref.qdd_mean[:-1], ref.qd[1:], atol=1e-12)


def test_pd_gains_scale_with_the_inertia_and_bad_gains_are_refused():
    from labkit.model.robot import load

    r = load("lwr4")
    g = gains(r, "pd", 30.0)
    assert np.allclose(g.kp, 900.0 * np.diag(r.M(r.home))) and np.allclose(g.kd, 60.0 * np.diag(r.M(r.home)))
    ct = gains(r, "computed-torque")
    assert np.allclose(ct.kp, 400.0) and np.allclose(ct.kd, 40.0)
    with pytest.raises(InputError, match="bandwidth"):
        gains(r, "pd", 1e4)
    with pytest.raises(InputError, match="bandwidth"):
        gains(r, "pd", -1.0)
    with pytest.raises(UnknownNameError, match="computed-torque, pd"):
        gains(r, "pid")


def test_position_loop_lags_more_than_computed_torque(lwr_line, lwr_exact):
    """The pd stand-in has no inertial feed-forward: on the same plan it tracks worse."""
    pd = execute(lwr_line, controller="pd", **PAST).summary()
    assert pd["mean_error"] > 10 * lwr_exact.summary()["mean_error"]
    assert pd["controller"] == "pd" and pd["gains"]["bandwidth"] == 30.0


# -- the command -----------------------------------------------------------------------------------
LWR_LINE = ("execute", "--robot", "lwr4", "--task", "line", "--method", "acc", "--tau-scale", "0.95",
            "--qd-scale", "0.95", "--joint-limits", "report", "--json")


def test_cli_the_issues_lwr_line_with_and_without_mismatch(capsys, lwr_exact):
    """The issue's command end to end: without mismatch plan and plant agree (mean and final
    Cartesian error below 0.1 mm), the JSON has the promised keys and is the run of the API;
    with --mismatch default the error grows and the JSON says what the plant had."""
    code, out, err = run_main(capsys, *LWR_LINE)
    assert code == 0, err
    d = json.loads(out)
    for k in ("mean_error", "peak_error", "final_error", "tf", "clipped_fraction"):
        assert isinstance(d[k], float), k
    assert d["mean_error"] < 1e-4 and d["final_error"] < 1e-4 and d["mean_error"] <= d["peak_error"]
    assert d["clipped_fraction"] == 0.0 and d["mismatch"] == Mismatch().as_dict()
    s = lwr_exact.summary()
    assert d["tf"] == pytest.approx(s["tf"], rel=1e-12) and d["mean_error"] == pytest.approx(s["mean_error"], rel=1e-9)
    code, out, err = run_main(capsys, *LWR_LINE, "--mismatch", "default")
    assert code == 0, err
    m = json.loads(out)
    assert m["mismatch"] == {"payload": 0.5, "friction": 0.1, "torque_delay": 1}
    assert m["mean_error"] > 10 * d["mean_error"] and m["final_error"] > d["final_error"]
    assert m["tf"] == pytest.approx(d["tf"], rel=1e-12)  # the same plan, executed on another plant


def test_cli_execute_json_has_the_promised_keys(tmp_path):
    r = inproc("execute", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--ds", "0.005",
            "--topp-grid", "200", "--mismatch", "default", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ("mean_error", "peak_error", "final_error", "tf", "clipped_fraction", "max_joint_error",
              "rms_tau_diff", "real_time_factor", "plan", "figures"):
        assert k in d, k
    assert d["mismatch"] == {"payload": 0.5, "friction": 0.1, "torque_delay": 1}
    assert d["tf"] == pytest.approx(d["plan"]["tf"])
    names = sorted(Path(f).name for f in d["figures"])
    assert names == ["planar3r_line_pgv_delta5_executed_joints.png", "planar3r_line_pgv_delta5_executed_path.png"]
    again = labkit_wide("execute", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--ds", "0.005",
                        "--topp-grid", "200", "--out", str(tmp_path))
    assert again.returncode == 2 and "--force" in again.stderr  # figures are not overwritten


BAD_OPTIONS = [
    (["--controller", "pid"], "unknown controller 'pid'"),
    (["--mismatch", "payload=-1"], "payload"),
    (["--mismatch", "mass=2"], "not key=value"),
    (["--bandwidth", "1e5"], "bandwidth"),
    (["--gif"], "--out"),
    (["--hold", "-1"], "hold"),
    (["--robot-file", "nope.toml"], "either --robot or --robot-file"),
]


@pytest.mark.parametrize("args, words", BAD_OPTIONS)
def test_cli_execute_refuses_bad_options(args, words):
    # the first as the console script (the process's exit code and stderr), the others through the same
    # main() in this process, in a terminal as wide as the script's: no interpreter started each
    via = run if args == BAD_OPTIONS[0][0] else labkit_wide
    r = via("execute", "--robot", "planar3r", "--task", "line", "--method", "pgv", "--ds", "0.005",
            "--topp-grid", "200", *args)
    assert r.returncode == 2 and words in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) <= 3  # one message (wrapped at most)


def test_bench_items_for_execute_run_and_report_the_ratio():
    """labkit bench times planning apart from playback and gives the playback's real-time factor
    (the run's simulated duration over its own wall time): the rows exist, nothing about speed is
    asserted."""
    r = inproc("bench", "--quick", "--only", "execute lwr4", "--json")
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    names = [row["name"] for row in rows]
    assert any("planning" in n for n in names) and sum("playback" in n for n in names) == 2
    assert all(row["seconds"] > 0 for row in rows)
    assert all("real-time factor" in row["note"] for row in rows if "playback" in row["name"])


def test_cli_execute_header_says_the_plans_parameters(capsys):
    """The human header names the method's parameters as `labkit plan`'s does, then the bounds."""
    code, out, err = run_main(capsys, "execute", "--robot", "planar3r", "--task", "line", "--method", "pgv",
                              "--delta", "3", "--ds", "0.005", "--topp-grid", "200")
    assert code == 0, err
    head = " ".join(out.split("t_f")[0].split())
    # planar3r's line is torque-bound only: no q̇ share is claimed (as in the captions)
    assert head == "PGV on planar3r, task line (solutions): delta = 3; planned with 1·τ_max, then executed"
    code, out, err = run_main(capsys, "execute", "--robot", "planar3r", "--task", "line", "--method", "pgv",
                              "--delta", "3", "--ds", "0.005", "--topp-grid", "200", "--velocity-limits")
    assert code == 0, err
    assert "; planned with 1·τ_max, 1·q̇_max, then executed" in " ".join(out.split("t_f")[0].split())
