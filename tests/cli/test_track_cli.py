"""``labkit track``: every option path, JSON and table output, figures, and clean errors (exit 2,
one message, no traceback)."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import run_main as run_cli
from labkit.model.robot import load

SHORT = ["--robot", "planar3r-hs", "--task", "short", "--plant", "model", "--tf", "0.1"]


def test_json_single_method(capsys):
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "mbpd", "--json")
    assert code == 0, err
    d = json.loads(out)
    for k in ("method", "mean_tau_norm", "peak_tau_norm", "final_qd_norm", "max_task_error", "oscillation",
              "status", "q_limit_violations", "diverged_at"):
        assert k in d
    assert d["method"] == "mbpd" and d["status"] == "ok" and d["q_limit_violations"] == [] and d["diverged_at"] is None
    assert d["params"]["preview"] == 0.1 and d["params"]["D"] == [10.0] * 3


def test_json_all_methods_and_overrides(capsys):
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "all", "--json", "--preview", "0.05",
                             "--damping", "4", "--damping-next", "2", "--ts", "0.002", "--kp", "20",
                             "--kd", "2", "--weights", "1,0.5", "--q0", "pi,pi/2,-2*pi/3")
    assert code == 0, err
    rows = json.loads(out)
    assert [r["method"] for r in rows] == ["mtn", "mtnd", "mbp", "mbpd"]
    mbpd = rows[3]["params"]
    assert mbpd["preview"] == 0.05 and mbpd["D"] == [4.0] * 3 and mbpd["D_next"] == [2.0] * 3
    assert mbpd["ts"] == 0.002 and mbpd["Kp"] == [20.0] * 2 and mbpd["Kd"] == [2.0] * 2
    assert mbpd["weights"] == [1.0, 0.5]
    assert rows[1]["params"]["D"] == [4.0] * 3 and rows[0]["params"]["D"] is None
    assert rows[0]["t_end"] == pytest.approx(0.1)


def test_check_qp_table_output(capsys):
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "mbp", "--check-qp")
    assert code == 0, err
    assert "MBP" in out and "worst relative gap" in out
    gap = float(out.split("worst relative gap over all steps")[1].split()[0])
    assert gap <= 1e-6


def test_check_qp_json(capsys):
    code, out, _ = run_cli(capsys, "track", *SHORT, "--method", "mtnd", "--check-qp", "--json")
    assert code == 0 and json.loads(out)["qp_gap"] <= 1e-6


def test_pybullet_plant_and_impl_path(capsys):
    code, out, err = run_cli(capsys, "track", "--robot", "planar3r-hs", "--task", "short", "--tf", "0.05",
                             "--plant", "pybullet", "--impl", str(Path(__file__).resolve().parents[2] / "solutions"),
                             "--method", "mtn", "--json")
    assert code == 0, err
    assert json.loads(out)["params"]["plant"] == "pybullet"


def test_figures_only_with_out(tmp_path, capsys):
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "all", "--out", str(tmp_path))
    assert code == 0, err
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["planar3r-hs_short_all_joints.png", "planar3r-hs_short_all_norms.png",
                    "planar3r-hs_short_all_strobe.png"]
    # --sweep runs only the sweep: one figure, no run of the default method
    code, out, err = run_cli(capsys, "track", *SHORT, "--out", str(tmp_path / "s"), "--sweep", "0.001,0.1")
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "s").glob("*.png")) == ["planar3r-hs_short_mbp_sweep.png"]
    pngs = list(tmp_path.glob("*.png")) + list((tmp_path / "s").glob("*.png"))
    for p in tmp_path.glob("*.png"):
        w, h = Image.open(p).size
        assert w > 300 and h > 200
    code, out, _ = run_cli(capsys, "track", *SHORT, "--method", "mtn")
    assert "figure:" not in out


def test_spatial_robot_default_task_and_list(capsys, tmp_path):
    code, out, err = run_cli(capsys, "track", "--robot", "lwr4", "--tf", "0.1", "--plant", "model",
                             "--method", "mtn", "--json", "--out", str(tmp_path))
    assert code == 0, err
    d = json.loads(out)
    assert d["task"] == "line" and d["robot"] == "lwr4" and len(d["figures"]) == 3
    code, out, _ = run_cli(capsys, "track", "--task", "list", "--json")
    assert code == 0
    assert {(r["robot"], r["task"]) for r in json.loads(out)} == {
        ("planar3r-hs", "short"), ("planar3r-hs", "long"), ("ur10", "half-circle"), ("lwr4", "line"),
        ("lwr4", "circle"),
        # the setups reconstructed for Tables 3.1-3.3 (labkit.ch3.reconstruct), beside labkit's own
        ("ur10", "half-circle-fit"), ("lwr4", "line-fit"), ("lwr4", "circle-fit")}


@pytest.mark.parametrize("args, msg", [
    (["--preview", "0"], "--preview = 0: expected a number > 0"),
    (["--preview", "-1"], "--preview = -1: expected a number > 0"),
    (["--damping", "-1"], "--damping = -1: expected a number ≥ 0"),
    (["--damping-next", "-1"], "--damping-next = -1: expected a number ≥ 0"),
    # the wording of plan --method foo, every method of the registry and track's own 'all'
    (["--method", "mpc"], "unknown method 'mpc'; known methods: all, ambpd, mbp, mbpd, mtn, mtnd, rollout"),
    (["--method", "acc"], "known methods: all, ambpd, mbp, mbpd, mtn, mtnd, rollout; acc is a Ch. 2 method"),
    (["--plant", "vrep"], "--plant = vrep: expected one of pybullet, model, zoh, kinematic"),
    (["--robot", "puma"], "unknown robot"),
    (["--task", "circle"], "planar3r-hs has no Ch. 3 task 'circle'; `labkit track` has: short, long"),
    (["--robot", "planar3r"], "`labkit track` has tasks for planar3r-hs, ur10, lwr4, none for planar3r; `labkit "
                              "plan` has: line (the 3R arm of Ch. 3 is planar3r-hs"),
    (["--q0", "1,2"], "--q0 must have 3"),
    (["--weights", "1"], "--weights must have 2"),
    (["--weights", "0,0"], "--weights (w_k) = 0: expected a number > 0"),
    (["--weights", "1,0"], "--weights (w_k+1) = 0: expected a number > 0 (weight ω_k+1; Q of (3.19) is singular "
                           "if a weight is 0, App. C"),
    (["--weights", "1,-1"], "--weights (w_k+1) = -1: expected a number > 0"),
    (["--ts", "0"], "--ts = 0: expected a positive, finite sample time"),
    (["--kp", "-3"], "--kp = -3: expected a positive number"),
    (["--sweep", "0,0.1", "--out", "OUT"], "--sweep = [0]: expected previews T ≥ the sample time T_s = 0.001 s"),
    (["--impl", "/nonexistent/folder"], "no such folder"),
    (["--impl", "exercises"], "implement"),
    (["--q0", "0,0,0"], "--q0: f(q0) = [3, 0] m is 489.2 cm from the path start x(0) = [-1.866, -0.5] m (more than "
                        "5 cm): the method would not follow this path; use --shift-path (translate the path to start "
                        "at f(q0)), or give a q0 whose f(q0) is on x(0)"),
    (["--q0", "0,0,0", "--shift-path"], "the task matrix A lost row rank at t = 0, q = [0, 0, 0] (smallest singular "
                                        "value 0)"),
    (["--preview", "0.0001", "--method", "mbp"], "--preview = 0.0001: expected a preview T ≥ the sample time T_s = "
                                                 "0.001 s for MBP"),
    (["--preview", "0.0001", "--method", "all"], "--preview = 0.0001: expected a preview T ≥ the sample time"),
    (["--ts", "1", "--tf", "2"], "--preview = 0.1: expected a preview T ≥ the sample time T_s = 1 s for MBPD (T = "
                                 "T_s is the shortest, (3.13); 0.1 s is the task's value)"),
    (["--tf", "0.0005"], "--tf = 0.0005: expected a horizon ≥ one sample T_s = 0.001 s"),
    (["--sweep", "0.0005,0.1", "--method", "mbp"], "--sweep = [0.0005]: expected previews T ≥ the sample time T_s "
                                                   "= 0.001 s"),
    (["--sweep", "0.1", "--method", "mtnd"], "--method = mtnd: expected a method with a preview for --sweep: mbp, mbpd"),
    (["--sweep", "0.1", "--preview", "0.2"], "--sweep gives the previews itself; drop --preview"),
    (["--sweep", "0.1", "--check-qp"], "--check-qp is not available with --sweep"),
])
def test_errors_exit_2_without_traceback(capsys, tmp_path, args, msg):
    args = [str(tmp_path) if a == "OUT" else a for a in args]
    code, out, err = run_cli(capsys, "track", *SHORT, *args)
    assert code == 2, (out, err)
    assert msg in " ".join(err.split())  # rich wraps long lines
    assert "Traceback" not in err + out


def test_a_sample_time_longer_than_the_tasks_horizon_names_ts(capsys):
    """--ts beyond the task's own t_f (no --tf given) named --tf, which was not given."""
    code, _, err = run_cli(capsys, "track", "--robot", "planar3r-hs", "--task", "long", "--method", "mtn", "--ts", "5")
    assert code == 2 and "--ts = 5: expected a sample time ≤ the task's horizon t_f = 1.82209 s" in " ".join(err.split())


def test_a_run_past_t_f_and_a_preview_past_the_motion_are_said(capsys):
    """--ts 0.2 on a 1.822 s task runs 10 whole samples to 2 s, and a preview longer than the
    motion previews the task at rest: both said, neither refused."""
    code, out, err = run_cli(capsys, "track", "--robot", "planar3r-hs", "--task", "long", "--method", "mtn",
                             "--ts", "0.2", "--plant", "model")
    assert code == 0 and "t_f = 1.82209 s (run to 2 s: 10 whole samples)" in " ".join(out.split())
    code, out, err = run_cli(capsys, "track", "--robot", "planar3r-hs", "--task", "long", "--method", "mtn",
                             "--plant", "model", "--tf", "0.05")
    assert code == 0 and "whole samples" not in out  # 50 samples of 1 ms end at t_f
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "mbp", "--preview", "100")
    assert code == 0 and "preview T = 100 s reaches past the motion's end" in " ".join(err.split()), err
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "mbp", "--preview", "0.01")
    assert code == 0 and "reaches past" not in err


def test_a_method_on_the_stubs_names_every_stub_it_runs(capsys, monkeypatch):
    """MBPD on the exercises met task_accel first and said only that; the line names every stub
    the method runs, by step, and a lone stub keeps the short form."""
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "mbpd", "--impl", "exercises")
    assert code == 2 and out == "", err
    assert ("error: --impl exercises: ex06: implement task_accel (eq. 3.12); still to write for MBPD: lq_solve "
            "(ex05); preview_quantities (ex08); mbpd_problem (ex09); implement them, or run with --impl "
            "solutions") in " ".join(err.split())
    from labkit import impl

    monkeypatch.setattr(impl, "not_implemented", lambda name: ["ex06_mtn.task_accel"])
    code, out, err = run_cli(capsys, "track", *SHORT, "--method", "mbpd", "--impl", "exercises")
    assert code == 2 and ("error: --impl exercises: ex06: implement task_accel (eq. 3.12) (implement it, or run "
                          "with --impl solutions)") in " ".join(err.split()), err


def test_usage_error_exit_2():
    # a real process: click's own usage error (a float option given text) and ours, no traceback
    exe = [sys.executable, "-m", "labkit", "track", "--preview", "abc"]
    p = subprocess.run(exe, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "labkit", "track", *SHORT, "--method", "nope"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "unknown method 'nope'" in p.stderr and "Traceback" not in p.stderr


def test_warnings_in_table_and_json(capsys):
    # T_s = 0.5 s on the long path: MTN completes but does not follow the path (and needs more
    # torque than the 1000 Nm limits allow): not a silent "ok"
    args = ["track", "--robot", "planar3r-hs", "--task", "long", "--plant", "model", "--method", "mtn", "--ts", "0.5"]
    code, out, err = run_cli(capsys, *args, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["completed"] and d["status"].startswith("warning: task error")
    assert d["max_task_error"] > 0.01 and any("task error" in w for w in d["warnings"])
    assert (d["tau_limit_ratio"] > 1) == ("|τ|" in d["status"])
    code, out, err = run_cli(capsys, *args)
    assert code == 0 and "warning (MTN): task error" in out.replace("\n", " ")
    code, out, _ = run_cli(capsys, "track", *SHORT, "--method", "mtn", "--json")
    d = json.loads(out)
    assert d["status"] == "ok" and d["warnings"] == [] and 0 < d["tau_limit_ratio"] < 1


def test_sweep_without_out_prints_its_table(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may be written anywhere without --out
    code, out, err = run_cli(capsys, "track", *SHORT, "--sweep", "0.001,0.05")
    assert code == 0, err
    assert "MBP preview sweep" in out and "the sweep's figure needs --out FOLDER" in out
    lines = [ln for ln in out.splitlines() if ln.startswith("│")]
    sweep = [ln.split("│")[1:3] for ln in lines]  # the sweep's rows only: no MBPD (default) row
    assert [(a.strip(), b.strip()) for a, b in sweep] == [("0", "MTN"), ("0.001", "MBP"), ("0.05", "MBP")]
    assert "MBPD" not in out and "a warning above 0.075·max‖q̇‖" in out.replace("\n", " ")
    assert list(tmp_path.iterdir()) == []
    code, out2, err = run_cli(capsys, "track", *SHORT, "--method", "mbp", "--sweep", "0.001,0.05")
    assert code == 0 and out2 == out  # --method mbp is the sweep's own method: allowed, same result


def test_sweep_json_matches_direct_runs(capsys):
    from labkit.ch3.loop import simulate
    from labkit.ch3.metrics import summary

    code, out, err = run_cli(capsys, "track", *SHORT, "--sweep", "0.02", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert set(d) == {"sweep", "figures"} and [r["T"] for r in d["sweep"]] == [0.0, 0.02]
    assert [r["method"] for r in d["sweep"]] == ["mtn", "mbp"] and d["figures"] == []
    assert "needs --out" in err
    direct = summary(simulate("planar3r-hs", "short", "mbp", plant="model", tf=0.1, preview=0.02))
    assert d["sweep"][1]["mean_tau_norm"] == pytest.approx(direct["mean_tau_norm"], rel=1e-12)
    mtn = summary(simulate("planar3r-hs", "short", "mtn", plant="model", tf=0.1))
    assert d["sweep"][0]["peak_tau_norm"] == pytest.approx(mtn["peak_tau_norm"], rel=1e-12)


def test_existing_figures_need_force(capsys, tmp_path):
    args = ["track", *SHORT, "--method", "mtn", "--tf", "0.05", "--out", str(tmp_path)]
    code, out, err = run_cli(capsys, *args)
    assert code == 0, err
    pngs = sorted(tmp_path.glob("*.png"))
    assert len(pngs) == 3
    before = {p: p.stat().st_mtime_ns for p in pngs}
    code, out, err = run_cli(capsys, *args)
    assert code == 2 and "exists: rerun with --force" in err.replace("\n", " ") and "Traceback" not in err + out
    assert {p: p.stat().st_mtime_ns for p in pngs} == before and out == ""  # refused before running
    for p in pngs:
        p.write_bytes(b"old")
    code, out, err = run_cli(capsys, *args, "--force")
    assert code == 0, err
    for p in pngs:
        assert Image.open(p).size[0] > 300  # rewritten as real PNGs


# -- figures: readable titles, distinguishable strobe panels --------------------------------------
@pytest.fixture(scope="module")
def lwr_runs():
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import names

    return [simulate("lwr4", "circle", m, plant="model") for m in names()]  # the whole circle: 0.6 s


def _boxes(fig, texts):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    return [t.get_window_extent(r) for t in texts if t.get_visible() and getattr(t, "get_text", lambda: "x")()]


def test_joints_title_fits_and_legend_is_outside_the_curves(lwr_runs):
    import matplotlib.pyplot as plt

    from labkit.figures import ch3 as P
    from labkit.ch3 import tasks as TT

    tk = TT.get("lwr4", "circle")
    title = f"Joint positions — lwr4, circle: {tk.title}; {tk.title}"  # as long as a task file's may be
    fig = P.joints_figure(lwr_runs, title)
    try:
        W, H = fig.bbox.width, fig.bbox.height
        raw = fig.text(0.5, 0.5, title, ha="center", fontsize=11)  # the old one-line title
        wide = _boxes(fig, [raw])[0]
        raw.remove()
        assert wide.width > W  # so the check below is not vacuous
        (bb,) = _boxes(fig, [fig._suptitle])
        assert bb.x0 >= 0 and bb.x1 <= W and bb.y1 <= H, (bb, W, H)
        assert fig._suptitle.get_text().replace("\n", " ") == title
        ax0 = fig.axes[0]
        (leg,) = _boxes(fig, [ax0.get_legend()])
        assert leg.x0 >= ax0.get_window_extent().x1 and leg.x1 <= W
    finally:
        plt.close(fig)


@pytest.mark.parametrize("robot", ["lwr4", "planar3r-hs"])
def test_strobe_panels_one_colour_per_method_final_pose_highlighted(robot, lwr_runs):
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_hex

    from labkit.figures import ch3 as P
    from labkit.ch3.loop import simulate
    from labkit.ch3.methods import chapter_methods
    from labkit.methods import get

    rob = load(robot)
    runs = lwr_runs if robot == "lwr4" else [simulate(robot, "long", m, plant="model", tf=0.3)
                                             for m in chapter_methods()]
    colours = {m.name: m.colour for m in chapter_methods()}  # one colour per method, from its record
    fig = P.strobe_figure(rob, runs, "Stroboscopic view")
    try:
        axes = fig.axes
        assert len(axes) == 4
        for ax, run in zip(axes, runs):
            mine = get(run.method).colour
            cols = {to_hex(ln.get_color()) for ln in ax.get_lines()}
            assert mine in cols and not cols & (set(colours.values()) - {mine}), (run.method, cols)
            assert to_hex(ax.title.get_color()) == mine
            # the thickest line is the final pose, in the method's colour, ending at f(q(t_f))
            thick = max(ax.get_lines(), key=lambda ln: ln.get_linewidth())
            assert to_hex(thick.get_color()) == mine
            xyz = np.array(thick.get_data_3d() if robot == "lwr4" else thick.get_xydata().T)
            assert np.allclose(xyz[:, -1], rob.fk(run.q[-1])[:xyz.shape[0]], atol=1e-9)
            # few x ticks whose labels do not overlap
            lo, hi = sorted(ax.xaxis.get_view_interval())
            shown = [lab for loc, lab in zip(ax.xaxis.get_majorticklocs(), ax.xaxis.get_ticklabels())
                     if lo - 1e-9 <= loc <= hi + 1e-9]
            labels = _boxes(fig, shown)
            assert 2 <= len(labels) <= 5
            for a, b in zip(labels, labels[1:]):
                # a clear gap between neighbours (touching labels read as one number: "−0.5−0.4")
                gap = max(b.x0 - a.x1, a.x0 - b.x1, b.y0 - a.y1, a.y0 - b.y1)
                assert gap >= 3, (run.method, a, b)
    finally:
        plt.close(fig)


DIVERGE = ["--robot", "planar3r-hs", "--task", "short", "--plant", "model", "--ts", "0.01", "--kp", "1e5",
           "--kd", "1"]


def test_a_diverged_run_exits_1_and_still_prints(capsys):
    code, out, err = run_cli(capsys, "track", *DIVERGE, "--method", "mtn", "--json")
    assert code == 1, err
    d = json.loads(out)
    assert d["completed"] is False and d["t_end"] == pytest.approx(0.06) and d["diverged_at"] == pytest.approx(0.07)
    assert "diverged at t = 0.070 s" in d["status"] and "metrics on [0, 0.060] s" in d["status"]
    assert not any("not stopped" in w for w in d["warnings"])
    assert "exit code 1: MTN diverged at t = 0.070 s" in err and "Traceback" not in err
    code, out, err = run_cli(capsys, "track", *DIVERGE, "--method", "mtn")
    assert code == 1 and "diverged at t = 0.070 s" in out


def test_method_all_exits_1_if_any_diverged(capsys):
    # --tf 0.08: MTN diverges at 0.07 s; exit 1 although the other rows are printed too
    code, out, err = run_cli(capsys, "track", *DIVERGE, "--method", "all", "--json", "--tf", "0.08")
    assert code == 1, err
    rows = json.loads(out)
    assert [r["method"] for r in rows] == ["mtn", "mtnd", "mbp", "mbpd"]
    bad = [r["method"] for r in rows if not r["completed"]]
    assert "mtn" in bad and all(f"{m.upper()} " in err for m in bad)
    code, _, _ = run_cli(capsys, "track", *SHORT, "--method", "all", "--json")
    assert code == 0


def test_log_axes_show_every_curve_down_to_its_minimum(tmp_path):
    # a peak 1e4× the others forces the log axis; the dips (2 Nm, 0.17 Nm at the end, as MTN and
    # MTND on the 3R long path) must lie inside the axis, not below it (a percentile cut them)
    from types import SimpleNamespace

    import matplotlib.pyplot as plt

    from labkit.figures import ch3 as P

    t = np.linspace(0.0, 1.8, 1801)
    base = 5.0 + 100.0 * np.exp(-((t - 0.85) / 0.15) ** 2)
    dip = base - 3.0 * np.exp(-((t - 1.15) / 0.03) ** 2)  # down to 2 Nm
    spike = dip + 1.4e4 * np.exp(-((t - 1.78) / 0.005) ** 2)
    end = base.copy()
    end[-1] = 0.17

    def run(m, tn, T=None):
        tau = np.column_stack([tn, 0 * t, 0 * t])
        return SimpleNamespace(method=m, t=t, tau=tau, qd=np.column_stack([1 + 0 * t, 0 * t, 0 * t]),
                               params={"preview": T}, ok=True, diverged_at=None)

    runs = [run("mtn", spike), run("mtnd", end), run("mbp", dip, 0.1)]
    fig, (a1, a2) = plt.subplots(2, 1)
    P.norms_over_time(a1, a2, runs)
    lo, hi = a2.get_ylim()
    assert a2.get_yscale() == "log" and lo <= 0.17 and hi >= 1.4e4
    for line in a2.get_lines():
        y = np.asarray(line.get_ydata(), float)
        assert lo <= y[y > 0].min() and y.max() <= hi
    plt.close(fig)
    # the sweep figure uses the same rule
    path = P.save_preview_sweep(runs, tmp_path / "sweep.png")
    assert path.exists()
    fig, ax = plt.subplots()
    P._clip_axis(ax, [spike, end, dip])
    assert ax.get_ylim()[0] == pytest.approx(0.8 * 0.17)
    plt.close(fig)


def test_one_methods_strobe_keeps_its_legend_inside_the_figure():
    """track with one method draws one strobe panel: the legend below it fits the figure's width
    (five keys in one row are wider than one panel) and does not cover the panel."""
    from labkit.ch3.loop import simulate
    from labkit.figures import ch3 as P

    for n in (1, 2, 4):
        runs = [simulate("planar3r-hs", "short", m, plant="model", tf=0.05) for m in ("mtn", "mtnd", "mbp", "mbpd")[:n]]
        fig = P.strobe_figure(load("planar3r-hs"), runs)
        fig.canvas.draw()
        box, leg = fig.bbox, fig.legends[0].get_window_extent()
        assert box.x0 <= leg.x0 and leg.x1 <= box.x1 and box.y0 <= leg.y0, (n, leg, box)
        for ax in fig.axes:  # the panels (and their x labels) sit above the legend
            assert ax.get_tightbbox().y0 >= leg.y1 - 1, n
        P.plt.close(fig)


def test_track_help_lists_every_method_of_the_registry_and_all(capsys):
    """exercises/README runs `labkit track --method ambpd`: --help lists every Ch. 3 record a user can pick."""
    from labkit import methods

    code, out, _ = run_cli(capsys, "track", "--help")
    text = " ".join(out.split())
    assert code == 0 and all(f"{n} (" in text for n in methods.names(3)) and "all (the thesis' four)" in text
