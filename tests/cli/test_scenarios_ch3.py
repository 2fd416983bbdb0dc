"""The Ch. 3 scenarios (quick variants, from the suite's one ``labkit reproduce all --quick`` run)
and the Ch. 3 bench items: structure, the thesis' numbers printed beside ours, and the behaviour
each scenario is about."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import quick_result
from labkit.cli.common import jsonable

CH3 = ["fig-3.2", "fig-3.3", "fig-3.4", "fig-3.6", "fig-3.10", "table-3.1", "table-3.2", "table-3.3"]


@pytest.fixture(scope="module")
def results(reproduce_quick):
    """Each scenario's quick result, from the suite's one ``labkit reproduce all --quick`` run."""
    return {n: quick_result(reproduce_quick, n) for n in CH3}


def test_registered_and_well_formed(results):
    for name, res in results.items():
        assert res["scenario"] == name
        assert res["rows"] and res["notes"]
        for c in res["columns"]:
            assert all(c in r for r in res["rows"]), (name, c)
        json.dumps(jsonable(res))  # printable with --json


def test_fig_3_3_claims(results):
    res = results["fig-3.3"]
    assert all(res["claims"].values()), res["claims"]
    by = {r["method"]: r for r in res["rows"]}
    assert by["MTN"]["peak_ratio_2nd_1st_half"] >= 5
    assert min(by, key=lambda m: by[m]["mean_tau_norm"]) == "MBP"
    # MTN's late peak exceeds the 1000 Nm limits: flagged in its status and in the notes, but
    # it completed (so the claims, which need completed runs, hold)
    assert by["MTN"]["tau_limit_ratio"] > 1 and by["MTN"]["status"].startswith("warning: |τ|")
    assert any(n.startswith("warning (MTN): |τ|") for n in res["notes"])
    for m in ("MTND", "MBP", "MBPD"):
        assert by[m]["tau_limit_ratio"] < 1 and by[m]["status"] == "ok"


def test_fig_3_2_short_path_all_at_rest(results):
    for r in results["fig-3.2"]["rows"]:
        assert r["final_qd_norm"] <= 0.05 and r["status"] == "ok"


def test_fig_3_4_sweep_shows_the_interval(results):
    res = results["fig-3.4"]
    rows = {r["T"]: r for r in res["rows"]}
    assert rows[0.0]["method"] == "MTN" and not rows[0.0]["good"]
    assert not rows[0.001]["good"]  # T = T_s behaves like MTN: late peak
    assert rows[0.001]["peak_ratio_2nd_1st_half"] >= 5
    assert rows[0.1]["good"] and rows[0.5]["good"]
    assert res["interval"].startswith("good interval T ∈ [0.1,")


def test_fig_3_10_long_preview_oscillation_is_flagged(results):
    # quick sweep T = T_s, 10 T_s, 30 T_s: only 30 T_s oscillates. That run is unstable: its digits
    # follow the rounding of the model (a 1e-15 change moves them by tens of %), its verdict does not
    rows = {r["T"]: r for r in results["fig-3.10"]["rows"]}
    assert rows[0.3]["status"].startswith("warning: ") and "oscillation" in rows[0.3]["status"]
    assert rows[0.0]["status"] == rows[0.01]["status"] == rows[0.1]["status"] == "ok"


def test_fig_3_6_and_3_10_report_an_interval(results):
    for name in ("fig-3.6", "fig-3.10"):
        res = results[name]
        assert "good interval" in res["interval"], (name, res["interval"])
        mtn = res["rows"][0]
        assert mtn["method"] == "MTN" and not mtn["good"]
        # the smallest preview T = T_s is good on both spatial arms (as in the thesis)
        assert res["rows"][1]["good"]


@pytest.mark.parametrize("name, keys", [("table-3.1", ("thesis_mean_tau_norm", "thesis_peak_tau_norm")),
                                        ("table-3.2", ("thesis_mean_tau_norm", "thesis_experiment")),
                                        ("table-3.3", ("thesis_mean_tau_norm", "thesis_experiment"))])
def test_tables_print_the_thesis_numbers_beside_ours(results, name, keys):
    res = results[name]
    own = [r for r in res["rows"] if r.get("intent") == "variant"]  # labkit's own setup, beside the fit
    assert [r["method"] for r in own] == ["MTN", "MTND", "MBP", "MBPD"]
    for r in own:
        for k in keys:
            assert isinstance(r[k], float)
        if name == "table-3.3":
            # our circle placement takes LWR joint 4 (and 5) past its limits (a warning, not a stop)
            assert r["status"].startswith("warning: ") and r["completed"]
            assert "q outside its limits (joint" in r["status"]
            # MTN's oscillation (the thesis' point) is above the OSC_WARN_REL rule, the others' not
            assert ("oscillation" in r["status"]) == (r["method"] == "MTN")
        else:
            assert r["status"] == "ok"
        assert 0.5 * r["thesis_mean_tau_norm"] < r["mean_tau_norm"] < 2 * r["thesis_mean_tau_norm"]
    assert any("ordering" in n for n in res["notes"])
    assert any("models differ" in n for n in res["notes"])
    # the notes cite what is in the repository (robot-data.md is not)
    assert any("labkit/model/urdfgen.py" in n and "docs/robots.md" in n for n in res["notes"])
    assert not any("robot-data" in n for n in res["notes"])


def test_lwr_tables_mtn_oscillates_most(results):
    for name in ("table-3.2", "table-3.3"):
        osc = {r["method"]: r["oscillation"] for r in results[name]["rows"] if r.get("intent") == "variant"}
        assert osc["MTN"] > 2 * max(v for k, v in osc.items() if k != "MTN"), (name, osc)


def test_figures_written_with_out(results, reproduce_quick):
    _, out = reproduce_quick
    assert [p.split("/")[-1] for p in results["fig-3.10"]["figures"]] == ["fig-3.10_sweep.png"]
    assert (out / "fig-3.10" / "fig-3.10_sweep.png").stat().st_size > 10_000


def test_bench_items_run_quickly():
    from labkit import bench
    from labkit.bench import ch3 as B

    items = {k: v for k, v in bench.all_benches().items() if k.startswith("ch3")}
    assert set(items) == {"ch3-controller", "ch3-realtime"}
    every = items["ch3-controller"](True)
    rows = [r for r in every if "robot" in r]
    names = {(r["robot"], r["method"]) for r in rows}
    assert ("lwr4", "mbpd") in names and ("planar3r-hs", "mtn") in names and ("ur10", "mbp") in names
    for r in rows:
        assert r["us_per_step"] > 0 and r["qp_us_per_step"] > 0 and r["qp_speedup"] > 0
        assert r["repeats"] == 3
        # the median of the pairs' ratios (closed-form repeat, then the OSQP repeat after it)
        assert len(r["qp_speedups"]) == 3 and r["qp_speedup"] == pytest.approx(float(np.median(r["qp_speedups"])))
        assert "goal" not in r  # the goals are the ratio rows below the table
    # the two goals on the LWR's MBPD (issues 4 and 17), each with the verdict of its own ratio
    lwr = next(r for r in rows if (r["robot"], r["method"]) == ("lwr4", "mbpd"))
    step, qp = (r for r in every if "verdict" in r)
    assert step["seconds"] == pytest.approx(lwr["us_per_step"] * 1e-6)
    assert qp["ratio"] == pytest.approx(lwr["qp_speedup"], rel=1e-3)
    assert qp["verdict"] == ("met" if qp["ratio"] >= B.QP_GOAL == 30 else "not met")
    assert step["verdict"] == ("met" if step["ratio"] <= step["goal_ratio"] else "not met")
    rt = items["ch3-realtime"](True)
    assert [r["method"] for r in rt] == ["mtn", "mbpd"]
    for r in rt:
        assert r["real_time_factor"] > 0 and r["verdict"] in ("met", "not met") and r["steps"] == 300
        assert r["verdict"] == ("met" if r["ratio"] <= r["goal_ratio"] else "not met")
        assert r["median_real_time_factor"] == pytest.approx(1e-3 / r["seconds"])


def test_controller_cost_warms_up_untimed(monkeypatch):
    """A solver whose first call costs 1 s (OSQP's one-off set-up) must not enter the per-step
    cost: a fake clock that only the solver advances makes the timing exact."""
    import numpy as np

    from labkit.bench import ch3 as B
    from labkit.ch3 import tasks as TT
    from labkit.model.robot import load
    from labkit.solutions.ex05_lq import lq_solve

    now = [0.0]
    monkeypatch.setattr(B, "_clock", lambda: now[0])
    calls = []

    def solver(Q, r, A, b):
        calls.append(1)
        now[0] += 1.0 if len(calls) == 1 else 2e-6
        return lq_solve(Q, r, A, b)

    rob, task = load("planar3r-hs"), TT.get("planar3r-hs", "long")
    st = B._states(rob, task, 6)
    parts = B.controller_cost(rob, task, "mtn", st, warmup=2, solve=solver)
    assert len(calls) == 8
    assert parts.tolist() == pytest.approx([0.0, 0.0, 2.0])
    # without the warm-up the one-off second is spread over the 6 timed steps
    calls.clear()
    cold = B.controller_cost(rob, task, "mtn", st, warmup=0, solve=solver)
    assert cold[2] == pytest.approx((1.0 + 5 * 2e-6) / 6 * 1e6)
    # the median repeat is the middle one by total, its parts kept together
    reps = [np.array([1.0, 1.0, 9.0]), np.array([1.0, 1.0, 1.0]), np.array([2.0, 2.0, 1.0])]
    assert B.median_repeat(reps).tolist() == [2.0, 2.0, 1.0]


def test_no_note_cites_a_file_outside_the_repository(results):
    for name, res in results.items():
        assert not any("robot-data" in n for n in res["notes"]), name


def test_the_thesis_numbers_come_from_labkit_thesis(results):
    """Every thesis number a Ch. 3 table prints is the one labkit.thesis holds for it (one
    place, with its source), and the registered tasks carry the thesis' parameters."""
    from labkit import thesis
    from labkit.ch3 import tasks as TT

    for name, T in (("table-3.1", thesis.TABLE_3_1), ("table-3.2", thesis.TABLE_3_2), ("table-3.3", thesis.TABLE_3_3)):
        for r in results[name]["rows"]:
            m = r["method"].lower()
            for key, vals in T.items():
                if isinstance(vals, dict):
                    assert r[f"thesis_{key}"] == vals[m], (name, key, m)
        assert T["source"] in results[name]["notes"][0]
    lwr, ur, r3 = TT.get("lwr4", "line"), TT.get("ur10", "half-circle"), TT.get("planar3r-hs", "long")
    assert (lwr.ts, lwr.kp, lwr.kd) == (thesis.CH3_LWR["ts"], thesis.CH3_LWR["kp"], thesis.CH3_LWR["kd"])
    assert lwr.method_params("mbpd")["damping_next"] == thesis.CH3_LWR["damping_next"]
    assert ur.method_params("mtnd")["damping"] == thesis.CH3_UR10["damping_mtnd"]
    assert ur.method_params("mbpd")["damping"] == thesis.CH3_UR10["damping_mbpd"]
    assert ur.method_params("mbp")["preview"] == thesis.CH3_UR10["preview"]
    assert r3.method_params("mbp")["preview"] == thesis.CH3_3R["preview"] and r3.kp == thesis.CH3_3R["kp"]
    # the figures' notes quote the thesis' intervals from the same place
    lo, hi = thesis.FIG_3_4["good"]
    assert f"T ∈ [{lo:g}, {hi:g}] s good" in results["fig-3.4"]["notes"][0]


def test_the_limits_note_is_built_from_the_runs_violations():
    from types import SimpleNamespace as NS

    from labkit.scenarios.ch3 import _limits_note

    def v(joint, worst, lim):
        return {"joint": joint, "worst": worst, "range": [-lim, lim], "excess": abs(worst) - lim, "first_t": 1.0}

    runs = {"mtn": NS(q_limit_violations=[v(4, 2.186, 2.0944)]),
            "mtnd": NS(q_limit_violations=[v(4, 2.185, 2.0944), v(5, 3.276, 2.9671)]),
            "mbp": NS(q_limit_violations=[v(4, 2.186, 2.0944), v(5, 3.009, 2.9671)])}
    assert _limits_note("circle", runs) == (
        " The circle takes joint 4 to 2.19 rad (limit 2.09) and, except under MTN, joint 5 to 3.0-3.3 rad "
        "(limit 2.97): reported as a warning (q_limit_violations); the plants do not enforce position limits.")
    only = {"mtn": NS(q_limit_violations=[]), "mtnd": NS(q_limit_violations=[]),
            "mbp": NS(q_limit_violations=[v(2, -1.5, 1.0)])}
    assert _limits_note("line", only).startswith(" The line takes, under MBP, joint 2 to -1.50 rad (limit 1.00)")
    assert _limits_note("line", {"mtn": NS(q_limit_violations=[])}) == ""


def test_every_result_gets_a_status_for_the_report(results):
    """What `labkit reproduce all` says of each scenario (labkit.report.compare), on the runs above."""
    from labkit.report import compare

    for name, res in results.items():
        v = compare.verdict(res)
        assert v["status"] in (compare.REPRODUCED, compare.DIFFERS, compare.NOT_COMPARABLE) and v["reason"], name
    # the 3R figures: the thesis' claims hold on our runs
    assert compare.verdict(results["fig-3.3"])["status"] == compare.REPRODUCED


@pytest.mark.parametrize("name", ["table-3.1", "table-3.2", "table-3.3"])
def test_tables_fit_one_number_and_hold_out_the_rest(results, name):
    """The reconstructed rows: MBPD's mean ‖τ‖ is the calibration target (shown, not counted), every
    other number of the thesis' row is held out; labkit's own setup is a variant; the fit reports
    its residual and flatness, and the plant comparison covers the plants it ran."""
    from labkit.report import compare

    res = results[name]
    fit = [r for r in res["rows"] if r.get("intent") != "variant"]
    assert [r["method"] for r in fit] == ["MTN", "MTND", "MBP", "MBPD"]
    assert [r.get("fitted") for r in fit] == [None, None, None, ["mean_tau_norm"]]
    roles = {(p["label"], p["role"]) for p in compare.pairs(res)}
    assert any(role == compare.CALIBRATION and "MBPD mean_tau_norm" in lab for lab, role in roles)
    held = [p for p in compare.pairs(res) if p["role"] == compare.HELD_OUT]
    assert len(held) == (7 if name == "table-3.1" else 3)
    f = res["fit"]
    assert abs(f["residual"]) < 0.05 and 0 <= f["flatness"]["share_within"] <= 1
    assert "held-out" in compare.verdict(res)["reason"]
    assert set(res["plants"]) == {"kinematic", "model", "zoh"} and res["closest_plant"] in res["plants"]
    assert any(n.startswith("calibration target (declared before the search)") for n in res["notes"])


@pytest.mark.slow  # a whole search / bundle / handout run: the full suite, not the quick lane
def test_the_registered_fits_are_what_the_search_finds():
    """The variants registered in labkit.ch3.tasks (and their task files) are the fitted setups of
    a full search (the quick one may land elsewhere on a flat target: Table 3.2's)."""
    from pathlib import Path

    import numpy as np

    from labkit.ch3 import reconstruct as R
    from labkit.ch3 import tasks as TT
    from labkit.paths import load_task_file

    root = Path(__file__).resolve().parents[2]
    for name, fit in R.FITS.items():
        reg = TT.get(fit.robot, fit.variant)
        res = R.search(fit)
        built = fit.task_at(res["value"])
        np.testing.assert_allclose(reg.q0, built.q0, atol=1e-6)
        assert reg.spec["type"] == built.spec["type"]
        tf = load_task_file(root / "examples" / f"ch3_{fit.robot}_{fit.variant.replace('-', '_')}.toml")
        np.testing.assert_allclose(tf.robot["q0"], reg.q0, atol=1e-9)
