"""labkit tune (the same grid and coordinate search for every method, within a budget of plans) and
labkit compare (the Fig. 2.3 procedure for any start and goal): the best is the best of what was
planned, the search does not depend on where it runs, compare on Table 2.2's Task 1 is what
reproduce table-2.3 computes, and bad input is one line with exit 2.

Plans are coarse (Δs = 0.02, a TOPP grid of 50; the --quick settings for compare). A test about
what a command computes runs it in this process (conftest.labkit_inprocess); of a table of refusals
(exit 2, one line on stderr) one case runs the console script (:func:`run`), the others the same
main() here (conftest.labkit_wide)."""
import doctest
import importlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import labkit_inprocess as inproc, labkit_subprocess, labkit_wide
from labkit.errors import InputError
from labkit.study.problem import Problem
from labkit.study.tune import GRID_SHARE, tune

REPO = Path(__file__).resolve().parents[2]
COARSE = ["--ds", "0.02", "--topp-grid", "50"]


def run(*args, timeout=400, **kw):
    return labkit_subprocess(*args, timeout=timeout, **kw)


def one_line(r, says):
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode == 2 and len(lines) == 1 and says in lines[0], r.stdout + r.stderr


def run_or_here(args):
    """:func:`run` (the console script) for a refusal whose case asks a Dask scheduler, the one of its
    table that starts a process; the others through the same main() in this process, as wide as the
    script's terminal (conftest.labkit_wide): exit 2 and the one line, no interpreter started each."""
    return run if "--scheduler-timeout" in args else labkit_wide


# -- tune -------------------------------------------------------------------------------------------
def test_tune_does_not_depend_on_the_number_of_workers():
    p = Problem(robot="planar3r", method="wpv", task="line", ds=0.02, grid=50)
    a = tune(p, budget=12, workers=1)
    b = tune(p, budget=12, workers=2)
    assert [(h["point"], h["tf"], h["phase"]) for h in a.history] == [(h["point"], h["tf"], h["phase"])
                                                                      for h in b.history]
    assert a.plans == 12 and a.best == b.best
    # 1-D: a grid of budget·GRID_SHARE values, then the coordinate search
    assert a.grid_k == math.floor(12 * GRID_SHARE) and [h["phase"] for h in a.history][:1] == ["start"]
    assert a.best["tf"] <= a.start["tf"]


def test_tune_acc_json_is_no_worse_than_its_best_grid_point(tmp_path):
    r = inproc("tune", "--method", "acc", "--robot", "planar3r", "--task", "line", "--budget", "40", *COARSE,
            "--workers", "1", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    hist = d["history"]
    assert d["plans"] == len(hist) <= 40
    assert {s["name"] for s in d["searched"]} == {"gamma", "delta2", "delta1_max", "null_damping"}
    planned = [h["tf"] for h in hist if h["tf"] is not None]
    # 4 parameters, a budget of 40: k = ⌊(40 · GRID_SHARE)^(1/4)⌋ = 2 values each, 16 grid points
    assert d["search"]["grid_k"] == 2 and d["search"]["grid_points"] == 16
    grid_rows = [h for h in hist if h["phase"] == "grid"]
    assert len(grid_rows) == 16 and len({json.dumps(h["point"], sort_keys=True) for h in grid_rows}) == 16
    grid = [h["tf"] for h in grid_rows if h["tf"] is not None]
    assert grid, "no grid point of the search could be planned"
    assert d["best"]["tf"] == min(planned) and d["best"]["tf"] <= min(grid)
    assert d["best"]["tf"] <= d["start"]["tf"]
    # the best point planned again is the reported t_f, and its parameters are complete
    from labkit.ch2.plan import plan

    again = plan("planar3r", task="line", method="acc", ds=0.02, grid=50, **d["best"]["point"])
    assert again.tf == pytest.approx(d["best"]["tf"], rel=1e-12)
    assert {"gamma", "gamma_mode", "delta2", "delta1_max", "null_damping", "Kp", "Kd"} <= set(d["params"])
    sp = d["spread"]
    assert sp["tf_min"] <= sp["tf_median"] <= sp["tf_max"] and sp["planned"] == len(planned)
    assert json.loads((tmp_path / "tune.json").read_text())["best"] == d["best"]
    assert (tmp_path / "tune_search.png").stat().st_size > 10_000


def test_tune_prints_best_plans_and_spread():
    r = inproc("tune", "--method", "pgv", "--task", "line", "--budget", "6", *COARSE, "--workers", "1")
    assert r.returncode == 0, r.stderr
    for s in ("best: delta = ", "plans: 6 of a budget of 6", "spread: t_f"):
        assert s in r.stdout, r.stdout


@pytest.mark.parametrize("args, says", [
    (["--budget", "0"], "--budget = 0: expected a whole number ≥ 1"),
    (["--budget", "-5"], "--budget = -5"),
    (["--params", "gamma,nope"], "'nope' is not a parameter of ACC; its parameters are gamma, gamma_mode, delta2"),
    (["--params", "gamma_mode"], "is a choice"),
    (["--params", "gamma", "--gamma", "0.5"], "which tune searches"),
    (["--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "1"],
     "no Dask scheduler answered at tcp://127.0.0.1:9 within 1 s"),
])
def test_bad_tune_input_is_one_line_exit_2(args, says):
    one_line(run_or_here(args)("tune", "--method", "acc", *COARSE, *args), says)


def test_search_dims_refuse_what_they_cannot_search():
    from labkit import methods
    from labkit.study.axes import search_dims

    with pytest.raises(InputError, match="no search range"):
        search_dims(methods.get("acc"), ["kp"])
    with pytest.raises(InputError, match="named twice"):
        search_dims(methods.get("acc"), ["gamma", "gamma"])


# -- compare ----------------------------------------------------------------------------------------
def test_compare_task1_is_what_reproduce_table_2_3_computes():
    from labkit import thesis
    from labkit.model.robot import load
    from labkit.scenarios import collocation as S
    from labkit.study.compare import SETTINGS

    r = inproc("compare", "--task", "1", "--quick", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    task = thesis.TABLE_2_3["tasks"]["Task 1"]
    row, _ = S._row(load("planar3r"), "Task 1", np.array(task["q0"]), SETTINGS["quick"], task["tf"],
                    task["params"], xf=np.array(task["xf"]), notes=[])
    assert d["collocation"]["tf"] == pytest.approx(row["colloc"], rel=1e-6)
    assert d["topp_on_optimal_path"]["tf_topp"] == pytest.approx(row["topp_on_path"], rel=1e-6)
    by = {x["method"]: x for x in d["rows"]}
    for m in ("acc", "wpv", "pgv"):
        assert by[m.upper()]["tf"] == pytest.approx(row[m], rel=1e-6), m
        assert by[m.upper()]["over_optimum_%"] == pytest.approx(100 * (row[m] / row["colloc"] - 1), rel=1e-6)
        assert by[m.upper()]["plans"] == 1 and not by[m.upper()]["tuned"]
    assert by["PGV"]["null_space_share"] == pytest.approx(0.0, abs=1e-6)  # δ = 0: J⁺x' only
    assert d["ordering"].split(" < ")[0] == "ACC"


def test_compare_tuned_from_any_start_writes_table_and_figures(tmp_path):
    r = inproc("compare", "--q0", "pi/4,pi/4,pi/4", "--xf", "-0.4,0.4", "--methods", "wpv,pgv", "--tune", "--budget",
            "6", "--quick", "--workers", "1", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "WPV tuned" in r.stdout and "direct collocation" in r.stdout and "over the optimum" in r.stdout
    d = json.loads((tmp_path / "compare.json").read_text())
    for x in d["rows"]:
        assert x["tuned"] and x["plans"] <= 6 and x["tf"] <= x["tuned_from_tf"] + 1e-12
        assert x["tf"] > d["collocation"]["tf"]
    for f in ("compare_strobe.png", "compare_profiles.png"):
        assert (tmp_path / f).stat().st_size > 10_000


def test_compare_runs_on_a_robot_file_in_the_workers_too():
    """``--robot-file``: the collocation and every method on the user's robot; the tuning's two
    workers read the robot from its file (they are other processes)."""
    from labkit.model.robotfile import load_robot_file

    f = REPO / "examples" / "robots" / "planar4r.toml"
    r = inproc("compare", "--robot-file", str(f), "--q0", "0.6,0.5,0.4,0.3", "--xf", "0.9,0.5", "--methods", "pgv",
            "--tune", "--budget", "4", "--workers", "2", "--quick", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["robot"] == "planar4r" and len(d["q0"]) == 4
    rob = load_robot_file(f)
    for q in (d["collocation"]["q_final"], d["rows"][0]["q_final"]):  # both end on the goal, on this robot's f(q)
        assert np.allclose(rob.fk(np.asarray(q)), [0.9, 0.5], atol=2e-3)
    (row,) = d["rows"]
    assert row["tuned"] and 0 < row["plans"] <= 4 and row["tf"] > d["collocation"]["tf"]
    one_line(labkit_wide("compare", "--robot", "ur10", "--robot-file", str(f), "--q0", "0,0,0,0", "--xf", "1,1"),
             "give either --robot or --robot-file, not both")


@pytest.mark.parametrize("args, says", [
    (["--q0", "0,0,0", "--xf", "3,3"], "is not reachable by planar3r (no IK solution"),
    (["--q0", "0,0,0"], "give exactly one goal"),
    (["--q0", "0,0,0", "--xf", "0.5,0.5", "--tune", "--budget", "0"], "--budget = 0"),
    (["--task", "7"], "Table 2.2 task"),
    (["--q0", "0,0,0", "--xf", "0.5,0.5", "--methods", "acc,zzz"], "zzz"),
    # the scheduler is asked before the collocation runs, and only when there is tuning to send it
    (["--task", "1", "--tune", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "1"],
     "no Dask scheduler answered at tcp://127.0.0.1:9 within 1 s"),
    (["--task", "1", "--scheduler", "tcp://127.0.0.1:9"], "the scheduler runs the tuning: add --tune"),
    # --set names the parameter as given, not as an option compare does not have
    (["--task", "1", "--set", "acc.nope=1"], "--set acc.nope=1: 'nope' is not a parameter of ACC; its parameters are "
                                             "gamma, gamma_mode"),
    (["--task", "1", "--set", "acc.gamma=-1"], "--set acc.gamma=-1: expected a number ≥ 0"),
])
def test_bad_compare_input_is_one_line_exit_2(args, says):
    one_line(run_or_here(args)("compare", "--quick", *args), says)


@pytest.mark.parametrize("module", ["tune", "compare", "tables"])
def test_docstring_examples(module):
    res = doctest.testmod(importlib.import_module(f"labkit.study.{module}"))
    assert res.attempted > 0 and res.failed == 0


# -- reproduce --tuned ------------------------------------------------------------------------------
def test_reproduce_table_2_1_tuned_puts_thesis_parameters_beside_tuned_ones():
    r = inproc("reproduce", "table-2.1", "--tuned", "--quick", "--budget", "3", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["scenario"] == "table-2.1 --tuned" and d["budget"] == 3
    assert [x["method"] for x in d["rows"]] == ["PGV", "WPV", "ACC"]
    for x in d["rows"]:
        assert 1 <= x["plans"] <= 3 and x["tf_tuned"] <= x["tf_thesis_params"]
        assert x["gain_%"] == pytest.approx(100 * (x["tf_tuned"] / x["tf_thesis_params"] - 1), rel=1e-9)
    (o,) = d["orderings"]
    fastest = min(d["rows"], key=lambda x: x["tf_tuned"])["method"]
    assert o["acc_fastest_tuned"] == (fastest == "ACC") and o["tuned"].startswith(fastest)
    assert any(n.startswith("line: thesis' parameters") for n in d["notes"])
    # before the quiet minutes: what it does, how many plans, roughly how long (stderr; stdout stays JSON)
    assert ("labkit: table-2.1 --tuned: PGV, WPV, ACC tuned alike on 1 task, up to 3 plans each (9 plans, "
            "roughly 4-14 s") in " ".join(r.stderr.split())


def test_tuned_table_2_3_tunes_every_method_on_the_optimal_path():
    from labkit.study.tables import tuned_compare_table

    d = tuned_compare_table(budget=2, full=False, workers=1, tasks=("Task 1",), methods=("wpv", "pgv"))
    assert [(x["task"], x["method"]) for x in d["rows"]] == [("Task 1", "WPV"), ("Task 1", "PGV")]
    for x in d["rows"]:
        assert x["plans"] <= 2 and x["tf_thesis_params"] is not None
        assert x["tf_tuned"] > x["colloc"] and x["tf_tuned"] <= x["tf_thesis_params"]
    assert len(d["orderings"]) == 1 and d["orderings"][0]["acc_fastest_tuned"] is None  # ACC not compared


@pytest.mark.parametrize("args, says", [
    (["table-2.1", "--budget", "3"], "add --tuned"),
    (["fig-2.11", "--tuned"], "has no --tuned variant; the scenarios with one: table-2.1"),
    (["table-2.5", "--tuned", "--budget", "0"], "--budget = 0"),
])
def test_bad_reproduce_tuned_input_is_one_line_exit_2(args, says):
    # the first as the console script, the others in this process (conftest.labkit_wide)
    one_line((run if args[0] == "table-2.1" else labkit_wide)("reproduce", *args), says)


def test_bench_sweep_scaling_reports_a_ratio_against_one_worker(monkeypatch):
    from labkit.bench import study

    monkeypatch.setattr(study, "POINTS", 4)
    monkeypatch.setattr(study, "SETTINGS", {"quick": (0.02, 50), "full": (0.02, 50)})
    (row,) = study.sweep_scaling(quick=True)
    assert row["goal"] == "≤ 0.6×" and row["verdict"] in ("met", "not met")
    assert row["ratio"] == pytest.approx(row["seconds"] / row["baseline_s"], abs=1e-3)
    assert "identical rows" in row["note"]


def test_bench_sweep_scaling_is_the_median_ratio_of_pairs(monkeypatch):
    """A slow spell of the machine during one 2-worker run (3.0 of the 1-worker time) does not decide the
    goal: the pairs' ratios 0.50, 3.00, 0.55 give the pair of median ratio, 0.55 (met)."""
    from types import SimpleNamespace

    from labkit.bench import study

    walls = iter([10.0, 5.0, 10.0, 30.0, 10.0, 5.5])
    res = SimpleNamespace(rows=[{"status": "ok", "tf": 0.5}])
    monkeypatch.setattr(study, "best_of", lambda fn: (next(walls), res))
    monkeypatch.setattr(study, "POINTS", 4)
    monkeypatch.setattr(study, "SETTINGS", {"quick": (0.02, 50), "full": (0.02, 50)})
    (row,) = study.sweep_scaling(quick=False)
    assert row["ratio"] == pytest.approx(0.55) and row["verdict"] == "met", row
    assert "the pair of median ratio of 3 (ratios 0.50-3.00)" in row["note"] and "identical rows" in row["note"]


# -- the numbers docs/results.md quotes from the tuned tables ----------------------------------------
def _quoted_tuned_rows():
    """The rows of the first table under docs/results.md's 'Every method tuned alike' heading:
    (robot, task, method, tuned t_f as printed, the tuned parameters as printed)."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "results.md").read_text()
    sec = text.split("### Every method tuned alike", 1)[1]
    rows = []
    for line in sec.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 11 and cells[1] in ("planar3r", "ur10", "lwr4"):
            point = {k.strip(): float(v) for k, v in (kv.split("=") for kv in cells[6].split(","))}
            rows.append((cells[1], cells[2], cells[3].lower(), cells[5], point))
        elif rows and not line.startswith("|"):
            break
    return rows


def test_the_tuned_points_docs_results_quotes_give_the_t_f_it_quotes():
    """Each tuned point of the table (from `labkit reproduce table-2.N --tuned --budget 60`),
    planned again at the tables' settings (Δs = 0.001, TOPP grid 1000), gives the t_f printed
    beside it, to its printed precision (the parameters are printed to 5 significant digits)."""
    rows = _quoted_tuned_rows()
    assert len(rows) == 15 and {r[0] for r in rows} == {"planar3r", "ur10", "lwr4"}
    for robot, task, method, tf_text, point in rows:
        tf = Problem(robot=robot, method=method, task=task, ds=0.001, grid=1000).plan(point).tf
        assert abs(tf - float(tf_text)) <= 0.5 * 10 ** -(len(tf_text.split(".")[1])) + 2e-4, (robot, task, method, tf)


@pytest.mark.parametrize("tuned", [False, True])
def test_compare_on_a_step_not_written_yet_is_refused_in_one_line(tuned):
    """Without --tune it printed a table of 'refused' methods and exit 0 (with --tune it refused):
    a step not written yet stops the comparison in one line, with the option's name."""
    # without --tune as the console script; with it through the same main() here (conftest.labkit_wide)
    p = (labkit_wide if tuned else run)("compare", "--task", "1", "--quick", "--impl", "exercises",
                                        *(["--tune"] if tuned else []))
    assert p.returncode == 2 and p.stdout == "" and p.stderr.strip().splitlines() == [
        "error: --impl exercises: ex02: implement pgv_qp (eq. 2.12); still to write for PGV: weighted_pinv (ex01); grad_k_dyn, grad_k_of, k_dyn, k_of, pgv (ex02); implement them, or run with --impl solutions"]
