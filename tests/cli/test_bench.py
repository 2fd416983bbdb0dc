"""labkit bench: every goal has a verdict computed from the numbers of its own row, goals stated
as wall times become ratios to the machine unit, and the ACC plan is timed as `labkit plan` runs
it. Nothing here asserts a speed: the verdicts are checked against the row's own numbers."""
from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import labkit_subprocess, run_main

from labkit import bench


def _expected_verdict(row: dict) -> str:
    """The verdict a row's own numbers give: ratio against goal_ratio, ≥ or ≤ as its goal says."""
    if row["ratio"] is None:
        return "not measured"
    at_least = row["goal"].startswith("≥")
    ok = row["ratio"] >= row["goal_ratio"] if at_least else row["ratio"] <= row["goal_ratio"]
    return "met" if ok else "not met"


def test_unit_row_turns_a_wall_time_goal_into_machine_units():
    goal_units = 0.3 / bench.REFERENCE_UNIT_S
    slow = bench.unit_row("plan", 0.2, 1e-6, 0.3)  # 200,000 units
    fast = bench.unit_row("plan", 0.2, 4e-6, 0.3)  # the same wall time on a machine 4× slower: 50,000
    assert slow["goal_ratio"] == pytest.approx(goal_units) and fast["goal_ratio"] == pytest.approx(goal_units)
    assert slow["ratio"] == pytest.approx(200_000) and fast["ratio"] == pytest.approx(50_000)
    assert (slow["verdict"], fast["verdict"]) == ("not met", "met")
    # the note keeps the wall time, the absolute goal and what it is on this machine
    assert "0.2 s wall" in fast["note"] and "goal 0.3 s on the reference machine" in fast["note"]
    assert f"{goal_units * 4e-6:.3g} s on this one" in fast["note"]
    assert bench.unit_row("plan", None, 1e-6, 0.3)["verdict"] == "not measured"
    assert bench.ratio_row("qp", 5.0, 1.0, 10.0, at_least=True)["verdict"] == "not met"
    assert bench.ratio_row("qp", 12.0, 1.0, 10.0, at_least=True)["goal"] == "≥ 10×"


def test_machine_unit_is_the_median_group_per_call(monkeypatch):
    """A fake clock: every group of calls takes 50 µs except a few interrupted ones (1 s): the
    unit is 50 µs / calls, untouched by the interruptions."""
    ticks = iter(range(10**6))
    spans = {}

    def clock():
        k = next(ticks)
        group, end = divmod(k, 2)
        return group * 10.0 + (spans.get(group, 5e-5) if end else 0.0)

    spans.update({3: 1.0, 17: 1.0, 40: 1.0})
    monkeypatch.setattr(bench, "_clock", clock)
    assert bench.machine_unit(groups=60, calls=10) == pytest.approx(5e-6)


def test_run_records_each_control_step():
    from labkit.ch3.loop import simulate

    run = simulate("planar3r-hs", "long", "mtn", plant="model", tf=0.05)
    assert run.step_seconds.shape == (50,) and np.all(run.step_seconds > 0)
    assert float(np.sum(run.step_seconds)) <= run.wall


def test_acc_plan_is_timed_as_labkit_plan_runs_it(monkeypatch):
    """The total row is labkit plan's (compiled joint path when the kernels are built), the
    readable path beside it; the verdict is the row's own ratio against its goal."""
    from labkit.bench import ch2 as B
    from labkit.ch2 import fast

    calls = []
    real = B._plans

    def spy(method, quick):
        out = real(method, quick)
        calls.append(out)
        return out

    monkeypatch.setattr(B, "_plans", spy)
    rows = bench.all_benches()["acc+topp planar3r"](True)
    (b,) = calls
    assert b["plan"]["compiled"] is fast.ready("acc") and b["readable"]["compiled"] is False
    # the same plan either way: t_f to the compiled path's tolerance
    assert b["plan"]["tf"] == pytest.approx(b["readable"]["tf"], rel=1e-9)
    names = [r["name"] for r in rows]
    assert any("joint path as labkit plan runs it" in n for n in names)
    assert any("joint path, readable solutions/" in n for n in names)
    total = rows[-1]
    assert "total as labkit plan runs it" in total["name"]
    assert total["seconds"] == pytest.approx(b["plan"]["total"]) and total["baseline_s"] == b["plan"]["unit"]
    assert total["goal_ratio"] == pytest.approx(0.3 / bench.REFERENCE_UNIT_S)
    assert total["verdict"] == _expected_verdict(total)
    assert f"readable joint path + TOPP {b['readable']['total']:.3f} s" in total["note"]


def test_cli_bench_json_gives_every_goal_its_verdict():
    """End to end: `labkit bench --json`; each row with a goal carries the verdict of its own ratio."""
    r = labkit_subprocess("bench", "--quick", "--only", "ch3-realtime", "--json", timeout=900)
    assert r.returncode == 0, r.stderr
    rows = json.loads(r.stdout)
    assert len(rows) == 2
    for row in rows:
        assert row["goal"] and row["verdict"] in ("met", "not met"), row
        assert row["verdict"] == _expected_verdict(row)
        assert row["ratio"] == pytest.approx(row["seconds"] / row["baseline_s"], rel=1e-3)
        assert "real-time factor" in row["note"]


def test_cli_bench_prints_counts_of_the_unit_in_full(monkeypatch, capsys):
    # 250,000 units against a goal under 100,000; 25 units against one over 25
    assert 0.3 / bench.REFERENCE_UNIT_S < 100_000 and 1e-4 / bench.REFERENCE_UNIT_S > 25
    rows = [bench.unit_row("toy plan: total", 0.5, 2e-6, 0.3), bench.unit_row("toy step", 5e-5, 2e-6, 1e-4)]
    monkeypatch.setattr(bench, "all_benches", lambda: {"toy": lambda quick: rows})
    code, out, _ = run_main(capsys, "bench", "--only", "toy")
    assert code == 0
    plan_line = " ".join(next(ln for ln in out.splitlines() if "toy plan" in ln).split())
    goal = f"{0.3 / bench.REFERENCE_UNIT_S:,.0f}"
    assert "250,000" in plan_line and f"≤ {goal} ×" in plan_line and "not met" in plan_line
    step_line = " ".join(next(ln for ln in out.splitlines() if "toy step" in ln).split())
    assert " 25 " in step_line and step_line.endswith("met │") and "not met" not in step_line


def test_controller_goal_is_the_median_pair_so_a_slow_spell_moves_one_pair(monkeypatch):
    """A fake clock: the closed-form step takes 20 µs, OSQP 600 µs (30×); a slow spell makes one closed-form
    repeat 3× slower and another OSQP repeat 3× slower. The median of the pairs' ratios is still 30× and its
    pair's times the undisturbed ones, where the spell moves the pair's own ratio (10× and 90×)."""
    from labkit.bench import ch3 as B

    now = [0.0]
    slow = {}  # (repeat, kind) -> factor

    def clock():
        return now[0]

    def timer(kind, rep, cost):
        def once(k):
            t0 = B._clock()
            now[0] += cost * slow.get((rep, kind), 1.0)
            return 0.0, B._clock() - t0, 0.0
        return once

    monkeypatch.setattr(B, "_clock", clock)
    slow.update({(1, "cf"): 3.0, (3, "qp"): 3.0})
    pairs = [B.paired(timer("cf", i, 20e-6), timer("qp", i, 600e-6), 50) for i in range(5)]
    ratios = sorted(float(np.sum(b) / np.sum(a)) for a, b in pairs)
    assert ratios == pytest.approx([10.0, 30.0, 30.0, 30.0, 90.0])
    cf, qp, ratio = B.median_pair(pairs)
    assert ratio == pytest.approx(30.0) and cf.sum() == pytest.approx(20.0) and qp.sum() == pytest.approx(600.0)
    # each timer's warm-up states run untimed, before its own repeat
    calls = []
    B.paired(lambda k: calls.append(("a", k)) or (0.0, 1.0, 0.0), lambda k: calls.append(("b", k)) or (0.0, 1.0, 0.0),
             4, warmup=2)
    assert calls == [(x, k) for x in "ab" for k in (0, 1, 0, 1, 2, 3)]
