"""reproduce table-2.1 (quick) and fig-2.11: structure, and the Table 2.1 numbers against the thesis'
(labkit.thesis): PGV within 1 %, WPV γ = 1.3 with Q.^γ within 2 % (≈ 0.60 s with the matrix power),
ACC with Q.^γ within 5 %; Tables 2.4-2.7 (UR10, LWR) quick."""
import json
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import numpy as np
import pytest

from labkit import scenarios, thesis
from conftest import run_main

#: Table 2.1's printed t_f [s] by (method, printed parameter)
T21 = {(r["method"], tuple(r["params"].items())): r["tf"] for r in thesis.TABLE_2_1["rows"]}


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return scenarios.get("table-2.1").fn(full=False, out=None)


def _row(table, method, **params):
    for r in table["rows"]:
        if r["method"] == method and all(r["params"].get(k) == v for k, v in params.items()) \
                and "searched" not in r["params"]:
            return r
    raise AssertionError(f"no row {method} {params}")


def test_structure(table):
    assert table["scenario"] == "table-2.1"
    assert len(table["rows"]) == 8 and table["notes"]
    for r in table["rows"]:
        assert set(r) >= {"method", "params", "tf", "thesis_tf", "note"}
        assert r["tf"] is not None and r["tf"] > 0


def test_pgv_rows(table):
    assert _row(table, "PGV", delta=0.0)["tf"] == pytest.approx(T21["pgv", (("delta_per_step", 0.0),)], rel=0.01)
    r = _row(table, "PGV", delta=5.0)
    assert r["params"]["delta_thesis"] == 0.005
    assert r["tf"] == pytest.approx(T21["pgv", (("delta_per_step", 0.005),)], rel=0.01)


def test_wpv_readings(table):
    assert _row(table, "WPV", gamma=1.3, gamma_mode="matrix")["tf"] == pytest.approx(0.60, rel=0.03)
    assert _row(table, "WPV", gamma=1.3, gamma_mode="elementwise")["tf"] == pytest.approx(T21["wpv", (("gamma", 1.3),)],
                                                                                         rel=0.02)
    best = [r for r in table["rows"] if r["method"] == "WPV" and "searched" in r["params"]][0]
    assert best["tf"] <= _row(table, "WPV", gamma=1.3, gamma_mode="matrix")["tf"]


def test_acc_within_5_percent(table):
    r = _row(table, "ACC", gamma=0.8, gamma_mode="elementwise")
    assert r["tf"] <= 1.05 * r["thesis_tf"] and r["thesis_tf"] == thesis.TABLE_2_1["rows"][-1]["tf"]
    # as written (matrix power) ACC with γ = 0.8 is far slower: reported, not hidden
    assert _row(table, "ACC", gamma=0.8, gamma_mode="matrix")["tf"] > 0.5


def test_cli_json(capsys):
    code, out, err = run_main(capsys, "reproduce", "table-2.1", "--quick", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["scenario"] == "table-2.1" and [r["method"] for r in d["rows"]].count("ACC") == 3


def test_fig_2_11_quick(tmp_path):
    res = scenarios.get("fig-2.11").fn(full=False, out=tmp_path)
    assert {r["method"] for r in res["rows"]} == {"PGV", "WPV (matrix)", "WPV (elementwise)"}
    assert all((r["tf"] is None) == r["topp_failed"] for r in res["rows"])
    # each failure carries its cause (labkit.study.causes), a success none
    from labkit.study.causes import LABELS

    assert all((r["tf"] is None) == (r["cause"] in LABELS) and (r["tf"] is None or r["cause"] is None)
               for r in res["rows"])
    assert len(res["figures"]) == 3 and all(os.path.getsize(f) > 5000 for f in res["figures"])


# -- Tables 2.4-2.7 (UR10, LWR), quick variants ---------------------------------------------------
@pytest.fixture(scope="module")
def t25():
    return scenarios.get("table-2.5").fn(full=False, out=None)


@pytest.fixture(scope="module")
def t27():
    return scenarios.get("table-2.7").fn(full=False, out=None)


def test_tables_2_5_2_7_rows_and_orderings(t25, t27):
    from labkit.ch2.tasks import get

    for res, robot, tasks in ((t25, "ur10", ("line", "circle")), (t27, "lwr4", ("line", "ellipse"))):
        rows = [r for r in res["rows"] if r["method"] in ("PGV", "WPV", "ACC") and r["task"] in tasks]
        assert len(rows) == 5 * len(tasks)  # PGV + (WPV, ACC) x 2 readings per task
        for r in rows:
            assert r["thesis_tf"] == get(robot, r["task"]).thesis_tf[r["method"].lower()]
            assert (r["tf"] is None) == bool(r["note"].startswith(("InputError", "WeightError", "WorkspaceError",
                                                                   "InfeasibleError", "SingularityError")))
            if r["tf"] is not None:
                assert r["diff_%"] == pytest.approx(100 * (r["tf"] - r["thesis_tf"]) / r["thesis_tf"])
        # the thesis' ordering is ACC fastest everywhere
        for o in res["orderings"]:
            assert o["thesis"].startswith("ACC <")
            ours = [m for m in o["ours"].split(" < ") if m]
            tfs = {r["method"]: r["tf"] for r in rows if r["task"] == o["task"]
                   and r["reading"] in (o["reading"], "-")}
            assert ours == sorted((m for m, t in tfs.items() if t is not None), key=tfs.get)


def test_quick_table_2_5_runs_the_ur10_circle_acc_at_a_delta_s_that_works(t25):
    acc = [r for r in t25["rows"] if r["task"] == "circle" and r["method"] == "ACC"]
    assert len(acc) == 2 and all(r["tf"] is not None for r in acc), [r["note"] for r in acc]
    quick = [n for n in t25["notes"] if n.startswith("quick variant")]
    assert len(quick) == 1 and "ur10 circle: Δs = 0.002" in quick[0]


def test_tables_2_5_2_7_readings_agree_at_gamma_1(t25):
    # UR10 ACC uses γ = 1: Q.^1 = Q, so both readings give the same motion (run twice, not copied)
    acc = {r["reading"]: r["tf"] for r in t25["rows"] if r["task"] == "line" and r["method"] == "ACC"}
    assert acc["matrix"] is not None and acc["elementwise"] == pytest.approx(acc["matrix"], rel=1e-9)


def test_table_rows_flag_joint_range_violations(t27):
    acc = [r for r in t27["rows"] if r["task"] == "line" and r["method"] == "ACC" and r["reading"] == "matrix"][0]
    assert any(v["joint"] == 5 for v in acc["q_limit_violations"])
    assert "q outside the joint range (not imposed): " in acc["note"] and "joint 5 reaches" in acc["note"]
    for r in t27["rows"]:
        if r.get("tf") is not None:  # the text's percentages have no t_f of their own
            assert bool(r["q_limit_violations"]) == ("joint range" in r["note"])


def test_table_2_7_95_percent_variant(t27):
    """With q̇_max and τ_max both scaled by 0.95, a profile held by velocity bounds slows by
    1/0.95, one held by torque bounds by 1/√0.95: the ratio must lie between them."""
    r95 = [r for r in t27["rows"] if r["method"] == "ACC 95 %" and r["reading"] == "matrix"
           and r["task"] in ("line", "ellipse")]
    assert {r["thesis_tf"] for r in r95} == set(thesis.LWR_95["tf"].values())
    for r in r95:
        assert r["tf"] is not None
        assert 1 / 0.95 ** 0.5 - 1e-3 <= r["vs_100"] <= 1 / 0.95 + 1e-3


@pytest.mark.parametrize("name,robot,x0", [("table-2.4", "ur10", None), ("table-2.6", "lwr4", thesis.LWR_PATHS["line_x0"])])
def test_tables_2_4_2_6_three_q0(name, robot, x0):
    from labkit.ch2.tasks import get
    from labkit.model.robot import load

    res = scenarios.get(name).fn(full=False, out=None)
    r = load(robot)
    ref = np.array(x0 if x0 is not None else get(robot, "line").spec["p0"])
    own = [row for row in res["rows"] if row["task"] == "line"]
    assert [row["method"] for row in own] == ["ACC q0(a)", "ACC q0(b)", "ACC q0(c)"]
    fit = [row for row in res["rows"] if row["task"] == "line-fit" and "q0" in row]  # on the model as it is
    assert [row["method"] for row in fit] == ["ACC q0(a)", "ACC q0(b)", "ACC q0(c)"]
    for row in own + fit:
        assert row["f_q0_to_x0_mm"] == pytest.approx(1000 * np.linalg.norm(r.fk(np.array(row["q0"])) - ref), abs=1e-6)
        assert row["f_q0_to_x0_mm"] < 10.0  # the printed q0 are x0 up to their 2-decimal rounding
        assert row["tf"] is not None and row["tf"] > 0
    assert "ours:" in " ".join(res["notes"])
    assert [n for n in res["notes"] if n.startswith("quick variant: Δs = 0.005, TOPP grid 200")]


def test_notes_cite_files_that_exist(t25, t27):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    notes = " ".join(t25["notes"] + t27["notes"])
    assert "robot-data.md" not in notes  # not in the repository
    assert "labkit/model/urdfgen.py" in notes and (root / "labkit" / "model" / "urdfgen.py").exists()
    assert "docs/robots.md" in notes and "\n## Robots\n" in (root / "docs" / "robots.md").read_text()


def test_ordering_helper():
    from labkit.scenarios.ch2 import ordering

    rows = [{"method": "A", "tf": 3.0}, {"method": "B", "tf": 1.0}, {"method": "C", "tf": None},
            {"method": "D", "tf": 2.0}]
    assert ordering(rows) == "B < D < A"


def test_long_path_notes_flag_only_long_joint_paths():
    from labkit.scenarios.ch2 import long_path_notes

    rows = [{"task": "t", "method": "PGV", "reading": "-", "joint_path_length": 2.0, "max_qp": 1.0, "tf": 1.0},
            {"task": "t", "method": "ACC", "reading": "matrix", "joint_path_length": 4.5, "max_qp": 9.0, "tf": 3.0},
            {"task": "t", "method": "WPV", "reading": "matrix", "joint_path_length": 3.9, "max_qp": 2.0, "tf": 1.2}]
    notes = long_path_notes(rows)
    assert len(notes) == 1 and notes[0].startswith("t ACC (matrix): joint path 4.5 rad")


def test_table_2_1_status_for_the_report(table):
    """What `labkit reproduce all` says of Table 2.1 (labkit.report.compare): PGV and the
    entry-wise reading of (2.17), the thesis' settings, reproduce its t_f and are what is counted;
    the matrix reading as written and the searched γ are labkit's variants, shown and not counted.
    Counted alone, a matrix row would make the table differ."""
    from labkit.report import compare

    ps = compare.pairs(table)
    counted = [p for p in ps if p["counted"]]
    assert [p["label"].split()[0] for p in counted] == ["PGV", "PGV", "WPV", "ACC"]
    assert all(p["within"] for p in counted) and all("elementwise" in p["label"] for p in counted[2:])
    assert {p["counted"] for p in ps if "matrix" in p["label"]} == {False}
    v = compare.verdict(table)
    assert v["status"] == compare.REPRODUCED and "4 labkit variants beside them, not counted" in v["reason"]
    as_thesis = {**table, "rows": [{k: x for k, x in r.items() if k != "intent"} for r in table["rows"]]}
    worst = compare.verdict(as_thesis)
    assert worst["status"] == compare.DIFFERS and "matrix" in worst["headline"]["label"]


def test_reconstructed_setups_count_held_out_numbers_only(t25, t27):
    """The *-fit tasks (labkit.ch2.fitted) are the reconstructed setups: their calibration targets
    are marked ``fitted`` and reproduce the thesis' numbers they were fitted on (the fit's point),
    every other number of theirs is held out and decides; labkit's own placements are variants."""
    from labkit.ch2.tasks import get
    from labkit.report import compare

    for res, robot in ((t25, "ur10"), (t27, "lwr4")):
        fit = [r for r in res["rows"] if "task_name" in r]
        assert fit and all(r.get("intent") != "variant" for r in fit)
        assert {r["robot"] for r in fit} >= {robot}
        for r in fit:
            targets = get(r["robot"], r["task_name"]).thesis["fitted"]
            is_target = r["method"].lower() in targets and "reduction_%" not in r
            assert bool(r.get("fitted")) == is_target or "reduction_%" in r, r
        own = [r for r in res["rows"] if "task_name" not in r]
        assert own and all(r["intent"] == "variant" for r in own)
        v = compare.verdict(res)
        assert "held-out numbers" in v["reason"] and "calibrated on" in v["reason"]
        assert all(p["role"] == "calibration target" for p in v["calibration"])
    # the UR10 fits meet their targets (the point of a fit); the LWR line's does not: no placement
    # on our LWR makes WPV faster than PGV (its task says so)
    cal = {p["label"]: p["ratio"] for p in compare.verdict(t25)["calibration"]}
    assert cal and all(abs(r - 1) < 0.05 for r in cal.values()), cal
    assert "residual stays large" in get("lwr4", "line-fit").title


def test_the_quick_note_names_the_rows_not_comparable_with_the_full_run(table):
    """The γ-search rows of --quick run a 5× coarser γ grid: about 30 % off the full run, the note says which."""
    (note,) = [n for n in table["notes"] if n.startswith("quick variant:")]
    searched = [f"{r['method']} matrix (best on a grid)" for r in table["rows"] if "searched" in r["params"]]
    assert searched and f"the rows {', '.join(searched)} search the coarse γ grid" in note
    assert "not comparable with the full run's" in note
