"""labkit sweep: the axes from the method records, the failure causes read from real plans, the
same rows in this process, on local workers and on a Dask LocalCluster, rows on disk as they
finish, an interrupted sweep resumed without planning its rows again, and bad input as one line.

Plans are coarse (Δs = 0.02, a TOPP grid of 50) so that a point takes a fraction of a second."""
import json
import math
import os
import re
import signal
import subprocess
import time

import numpy as np
import pytest

from conftest import LABKIT, labkit_subprocess as run, labkit_wide
from labkit import methods
from labkit.errors import InfeasibleError, InputError
from labkit.study import causes
from labkit.study.axes import check_axes, parse_axis, points, search_dims
from labkit.study.problem import Problem, evaluate
from labkit.study.sweep import sweep

COARSE = ["--ds", "0.02", "--topp-grid", "50"]
WPV_LINE = Problem(robot="planar3r", method="wpv", task="line", ds=0.02, grid=50)


# -- axes ------------------------------------------------------------------------------------------
def test_axes_come_from_the_record_with_its_ranges():
    acc = methods.get("acc")
    a = parse_axis("gamma=0:1.5:31", acc)
    assert len(a.values) == 31 and a.values[0] == 0.0 and a.values[-1] == 1.5
    assert np.allclose(np.diff(a.values), 0.05, atol=1e-12)
    log = parse_axis("delta1_max=10:1000:3:log", acc)
    assert log.values == (10.0, 100.0, 1000.0) and log.scale == "log"
    assert parse_axis("gamma_mode=matrix,elementwise", acc).values == ("matrix", "elementwise")
    assert parse_axis("tau_scale=0.5,1", acc).values == (0.5, 1.0)
    pts = points([parse_axis("gamma=0,1", acc), parse_axis("delta2=0.1,0.4", acc)])
    assert pts == [{"gamma": 0.0, "delta2": 0.1}, {"gamma": 0.0, "delta2": 0.4}, {"gamma": 1.0, "delta2": 0.1},
                   {"gamma": 1.0, "delta2": 0.4}]
    # every numeric parameter with a search range in the record is searched by tune
    assert [d.name for d in search_dims(acc)] == ["gamma", "delta2", "delta1_max", "null_damping"]
    assert [(d.name, d.scale) for d in search_dims(methods.get("pgv"))] == [("delta", "linear")]


@pytest.mark.parametrize("text, says", [
    ("gamma=0:1:0", "no points"),
    ("gamma=", "no points"),
    ("gamma=2:1:1", "ambiguous"),
    ("gamma=-1,1", "out of range"),
    ("delta2=0.5,2", "out of range"),  # δ2 ≤ 1 in the record
    ("gamma=0:1:3:log", "LO > 0"),
    ("gamma=0:1:x", "whole number"),
    ("gamma_mode=0:1:3", "a choice"),
    ("gamma_mode=matrix,other", "out of range"),
    ("gamma=1,1", "repeated"),
    ("tau_scale=0.0005,1", "in [0.001, 1]"),  # labkit plan's lower end, refused before any plan
    ("gamma", "expected"),
])
def test_bad_axes_are_refused_with_what_to_give(text, says):
    with pytest.raises(InputError) as e:
        parse_axis(text, methods.get("acc"))
    assert says in str(e.value) and e.value.name == "axis"


def test_an_unknown_parameter_lists_the_methods_parameters():
    with pytest.raises(InputError) as e:
        parse_axis("delta=0,1", methods.get("wpv"))
    msg = str(e.value)
    assert "'delta' is not a parameter of WPV" in msg and "gamma, gamma_mode" in msg and "tau_scale" in msg
    with pytest.raises(InputError):
        check_axes([parse_axis("gamma=0,1", methods.get("wpv")), parse_axis("gamma=2,3", methods.get("wpv"))])
    with pytest.raises(InputError):
        check_axes([])


# -- causes from real plans -------------------------------------------------------------------------
def test_failures_are_marked_by_their_real_cause():
    bad_q = evaluate(WPV_LINE, {"gamma": 0.0, "gamma_mode": "elementwise"}, 0)
    assert (bad_q["status"], bad_q["cause"], bad_q["tf"]) == ("failed", "q_gamma", None)
    ws = evaluate(Problem(robot="planar3r", method="acc", task="line", ds=0.02, grid=50), {"gamma": 1.5}, 1)
    assert ws["cause"] in ("workspace", "singular") and ws["s"] is not None
    # TOPP infeasible: UR10 cannot hold its own weight at 5 % of τ_max
    inf = evaluate(Problem(robot="ur10", method="pgv", task="circle", ds=0.02, grid=50), {"tau_scale": 0.05}, 2)
    assert inf["cause"] == "topp" and inf["bound"] is not None
    ok = evaluate(WPV_LINE, {"gamma": 1.0}, 3)
    assert ok["status"] == "ok" and ok["cause"] is None and ok["tf"] > 0
    assert ok["joint_path_length"] > 0 and 0.95 <= ok["max_tau_ratio"] <= 1.05  # TOPP saturates a torque (a coarse grid overshoots a little)
    assert math.isclose(sum(ok["bound_shares"].values()), 1.0, rel_tol=1e-9)
    assert causes.classify(InfeasibleError(s=0.1, joint=1, bound="torque")) == "topp"
    assert causes.classify(ZeroDivisionError()) == "error"


def test_a_sweep_point_is_the_plan_labkit_plan_makes():
    from labkit.ch2.plan import plan

    row = evaluate(WPV_LINE, {"gamma": 0.7, "tau_scale": 0.8}, 0)
    r = plan("planar3r", task="line", method="wpv", gamma=0.7, tau_scale=0.8, ds=0.02, grid=50)
    assert row["tf"] == pytest.approx(r.tf, rel=1e-12)


# -- where it runs: the same rows -------------------------------------------------------------------
AXES = ["gamma=0:2:5", "gamma_mode=matrix,elementwise"]


def _rows(res):
    return json.loads(json.dumps(res["rows"] if isinstance(res, dict) else res.rows))


def _cli_rows(res):
    """The rows as the command line's JSON has them: their messages in options (a row's message
    is a Message, which the API and the sweep's files read with Python names)."""
    from labkit.cli.errors import render_messages

    return json.loads(json.dumps(render_messages(res.rows)))


@pytest.fixture(scope="module")
def local(tmp_path_factory):
    """The sweep of AXES on two local worker processes, with its folder."""
    out = tmp_path_factory.mktemp("local")
    return sweep(WPV_LINE, [parse_axis(t, methods.get("wpv")) for t in AXES], workers=2, out=out), out


def test_one_process_and_local_workers_give_identical_rows(local, tmp_path):
    two, folder = local
    one = sweep(WPV_LINE, [parse_axis(t, methods.get("wpv")) for t in AXES], workers=1)
    assert _rows(one) == _rows(two) and one.where == "this process" and "2 local worker" in two.where
    assert [r["index"] for r in one.rows] == list(range(10))
    causes_seen = {r["cause"] for r in one.rows}
    assert "q_gamma" in causes_seen and None in causes_seen
    # what is on disk is what was returned
    disk = json.loads((folder / "sweep.json").read_text())
    assert disk["rows"] == _rows(two)
    lines = [json.loads(x) for x in (folder / "sweep-rows.jsonl").read_text().splitlines()]
    assert sorted(r["index"] for r in lines) == list(range(10))
    csv = (folder / "sweep-rows.csv").read_text().splitlines()
    assert csv[0].startswith("index,gamma,gamma_mode,status,tf,cause") and len(csv) == 11
    assert (folder / "sweep_tf_gamma_gamma_mode.png").stat().st_size > 10_000


def test_a_dask_local_cluster_gives_the_same_rows_as_local_workers(local, tmp_path):
    """labkit sweep --scheduler (a client in another process, the points serialized to the
    cluster's workers over TCP) against the local pool's rows."""
    distributed = pytest.importorskip("distributed")
    # workers as threads of this process: a real scheduler and real serialization, without two
    # more processes importing labkit on a 2-core CI machine
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address=None) as c:
        r = run("sweep", "--method", "wpv", *sum((["--axis", a] for a in AXES), []), *COARSE,
                "--scheduler", c.scheduler_address, "--json", "--out", str(tmp_path / "dask"))
    assert r.returncode == 0, r.stderr
    b = json.loads(r.stdout)
    assert "Dask cluster" in b["where"] and "2 workers" in b["where"]
    assert b["rows"] == _cli_rows(local[0]) and b["summary"] == local[0].summary()  # said in options
    assert json.loads((tmp_path / "dask" / "sweep.json").read_text())["rows"] == _rows(local[0])  # Python names


# -- interrupted and resumed --------------------------------------------------------------------------
def test_an_interrupted_sweep_keeps_its_rows_and_resume_plans_only_the_rest(tmp_path):
    out = tmp_path / "sw"
    # enough points that the compiled path (tens of ms a point) cannot finish them between the third
    # row and the signal
    n = 64
    args = ["sweep", "--method", "wpv", "--axis", f"gamma=0:3:{n}", *COARSE, "--workers", "1", "--out", str(out)]
    # OpenBLAS's kernel choice (OPENBLAS_CORETYPE) moves the last bits of the compiled path's LAPACK
    # calls: the sweep below must run with the same BLAS as this process's fresh one
    blas = {k: v for k, v in os.environ.items() if k.startswith(("OPENBLAS_", "LABKIT_CACHE_DIR"))}
    env = {"MPLBACKEND": "Agg", "COLUMNS": "200", "PATH": "/usr/bin:/bin", **blas}  # and the compiled path's cache
    p = subprocess.Popen([str(LABKIT), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    rows = out / "sweep-rows.jsonl"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 240:
        if rows.exists() and len(rows.read_text().splitlines()) >= 3:
            break
        if p.poll() is not None:
            break
        time.sleep(0.05)
    assert p.poll() is None, "the sweep finished before it could be interrupted"
    p.send_signal(signal.SIGINT)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 130, stderr
    assert "Traceback" not in stdout + stderr and "--resume" in stderr
    lines = [x for x in stderr.splitlines() if x.strip()]
    # one line, from the sweep (how to continue), said once
    assert len(lines) == 1 and re.match(rf"interrupted: \d+ of {n} points finished; their rows are in ", lines[0]), stderr
    kept = [json.loads(x) for x in rows.read_text().splitlines() if x.strip()]
    assert 3 <= len(kept) < n and not (out / "sweep.json").exists()
    # without --resume or --force the folder is not overwritten (main() here: the refusal, not the process)
    again = labkit_wide(*args)
    assert again.returncode == 2 and "--resume" in again.stderr
    done = run(*args, "--resume", "--json", env=blas)
    assert done.returncode == 0, done.stderr
    res = json.loads(done.stdout)
    assert res["resumed"] == len(kept) and len(res["rows"]) == n
    by_index = {r["index"]: r for r in res["rows"]}
    for r in kept:  # the kept rows are the ones reported, not planned again
        assert by_index[r["index"]] == r
    lines = [json.loads(x) for x in rows.read_text().splitlines() if x.strip()]
    assert sorted(r["index"] for r in lines) == list(range(n))  # each point once
    fresh = sweep(WPV_LINE, [parse_axis(f"gamma=0:3:{n}", methods.get("wpv"))], workers=1)
    # to rounding, not bit for bit: the console script's t_f differed from this process's in the last
    # digits once in four runs of an unchanged tree, with the same BLAS settings
    tf = [[np.nan if r["tf"] is None else r["tf"] for r in rs] for rs in (res["rows"], fresh.rows)]  # None: no plan
    assert np.allclose(*tf, rtol=1e-12, atol=0, equal_nan=True)
    # a resume with other settings is refused
    other = labkit_wide("sweep", "--method", "wpv", "--axis", "gamma=0:3:15", *COARSE, "--workers", "1", "--out",
                        str(out), "--resume")
    assert other.returncode == 2 and "other settings" in other.stderr


# -- the command ---------------------------------------------------------------------------------------
def test_sweep_cli_prints_the_table_and_marks_causes(tmp_path):
    r = labkit_wide("sweep", "--method", "wpv", "--axis", "gamma=0,1", "--axis", "gamma_mode=matrix,elementwise",
                    *COARSE, "--workers", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "Q_γ not positive definite" in r.stdout and "best: gamma = " in r.stdout
    assert (tmp_path / "sweep_tf_gamma_gamma_mode.png").exists()


@pytest.mark.parametrize("args, says", [
    (["--axis", "gamma=0:1:0"], "--axis gamma=0:1:0: the grid has no points"),
    (["--axis", "nope=1,2"], "its parameters are gamma, gamma_mode"),
    (["--axis", "gamma=0,1", "--gamma", "0.5"], "not both"),
    (["--axis", "gamma=0,1", "--workers", "0"], "--workers"),
    (["--axis", "gamma=0,1", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "1"],
     "no Dask scheduler answered at tcp://127.0.0.1:9 within 1 s"),
    (["--axis", "gamma=0,1", "--resume"], "--resume needs"),
    ([], "labkit sweep needs --axis (NAME=LO:HI:N"),
])
def test_bad_sweep_input_is_one_line_exit_2(args, says):
    # the case that asks a Dask scheduler as the console script (the process: its exit code and stderr),
    # the others through the same main() in this process, as wide as the script's terminal
    r = (run if "--scheduler-timeout" in args else labkit_wide)("sweep", "--method", "wpv", *COARSE, *args)
    assert r.returncode == 2, r.stdout + r.stderr
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and says in lines[0], r.stderr


@pytest.mark.parametrize("module", ["axes", "causes", "problem", "runner", "store", "sweep", "explain"])
def test_docstring_examples(module):
    import doctest
    import importlib

    res = doctest.testmod(importlib.import_module(f"labkit.study.{module}"))
    assert res.attempted > 0 and res.failed == 0


def test_a_sweep_on_a_step_not_written_yet_is_refused_in_one_line(tmp_path):
    """Every point of a sweep on the stubs fails alike: one line naming the step and exit 2, not a
    table of refused points and exit 0; nothing is written."""
    p = run("sweep", "--impl", "exercises", "--method", "pgv", "--axis", "delta=0:10:2", "--workers", "2",
            "--out", str(tmp_path / "out"))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and lines == [
        "error: --impl exercises: ex02: implement pgv_qp (eq. 2.12); still to write for PGV: weighted_pinv (ex01); grad_k_dyn, grad_k_of, k_dyn, k_of, pgv (ex02); implement them, or run with --impl solutions"], p.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_best_beyond_a_joint_range_is_said_beside_the_best_within_them():
    """The fastest point leaves a joint's range: the summary says by how much, and gives the
    fastest that stays within them (None where none does)."""
    from labkit.study.sweep import SweepResult

    def row(i, tf, beyond):
        return {"index": i, "point": {"joint_range": 1000.0 * i}, "status": "ok", "tf": tf, "cause": None,
                "beyond_range": beyond}

    rows = [row(0, 0.77, 1.99), row(1, 0.87, 0.0), row(2, 1.09, 0.0), row(3, 0.80, 0.3)]
    s = SweepResult(problem=None, axes=[], rows=rows, where="here").summary()
    assert s["best"] == {"index": 0, "point": {"joint_range": 0.0}, "tf": 0.77, "beyond_range": 1.99}
    assert s["best_within_ranges"] == {"index": 1, "point": {"joint_range": 1000.0}, "tf": 0.87}
    assert SweepResult(None, [], rows[:1], "here").summary()["best_within_ranges"] is None
    # within the ranges (or a robot without finite ranges: None) the summary is as it was
    for beyond in (0.0, None):
        s = SweepResult(None, [], [row(0, 0.77, beyond)], "here").summary()
        assert s["best"] == {"index": 0, "point": {"joint_range": 0.0}, "tf": 0.77} and "best_within_ranges" not in s


def test_task_list_needs_no_axis():
    r = labkit_wide("sweep", "--task", "list")
    assert r.returncode == 0 and "planar3r line:" in r.stdout and not r.stderr, r.stderr
