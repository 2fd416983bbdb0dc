"""Rollout over the study's settings (A.7, labkit/ch3/rollout.py; issue 23): the cost-improvement
property on the model plant, against the base policies run alone; the CLI; bad input."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import run_main
from labkit.ch3 import tasks as TT
from labkit.ch3.loop import simulate
from labkit.ch3.metrics import norms
from labkit.ch3.rollout import base_settings
from labkit.errors import InputError
from labkit.study import preview as P


def _alone(robot, task, s, **kw):
    return simulate(robot, s.on(task), s.method, plant="model", compiled=True, **kw)


def _rollout(robot, task, params=None, **kw):
    t = dataclasses.replace(task, method={**task.method, "rollout": dict(params or {})})
    return simulate(robot, t, "rollout", plant="model", compiled=True, **kw)


def test_never_worse_than_the_best_base_policy_on_the_long_line():
    task = TT.get("planar3r-hs", "long")
    base = {s.label: _alone("planar3r-hs", task, s) for s in base_settings("planar3r-hs", task)}
    peaks = {k: float(norms(r.tau).max()) for k, r in base.items() if r.ok}
    run = _rollout("planar3r-hs", task, {"interval": 0.25})  # Δ = 0.5 s (the default) stays with A-MBPD here
    assert run.ok
    info = run.params["rollout"]
    costs = [d["cost"][-1] for d in info["decisions"]]
    # t = 0: the best base policy, its predicted peak the one it has run alone (the same motion, bit for bit)
    assert costs[0] == min(peaks.values()) and info["decisions"][0]["policy"] == min(peaks, key=peaks.get)
    assert all(b <= a for a, b in zip(costs, costs[1:]))  # non-increasing from decision to decision
    peak = float(norms(run.tau).max())
    assert peak == pytest.approx(costs[-1], rel=1e-12)  # on the model plant the run is the prediction
    # here it switches (A-MBPD, then MBP T = 0.5 from t = 0.75 s) and beats every base policy strictly
    assert len({d["policy"] for d in info["decisions"]}) > 1
    assert peak < min(peaks.values())
    # the window in effect the study's figure draws: the followed setting's T, or one of A-MBPD's own
    from labkit.ch3.methods import AMBPD
    from labkit.figures.adaptive import rollout_windows

    t, T = rollout_windows(run, task)
    switch = next(d["t"] for d in info["decisions"] if d["policy"] == "MBP T=0.5")
    after, before = t >= switch - 1e-12, t < switch - 1e-12
    assert after.any() and before.any() and np.all(T[after] == 0.5)
    candidates = AMBPD.make_params({}).resolved(task.ts).windows()
    assert np.all(np.isin(T[before], candidates)) and len(set(T[before])) > 1  # A-MBPD switches too


def test_study_row_is_never_worse_than_any_setting_of_its_line():
    rows = P.run_study(robots=("planar3r-hs", "lwr4"), lines={"planar3r-hs": 2, "lwr4": 1}, seed=1, rollout=True)
    by = {}
    for r in rows:
        by.setdefault((r["robot"], r["line"]), {})[r["method"] if r["method"] == P.ROLLOUT else r["setting"]] = r
    for key, line in by.items():
        ro = line.pop(P.ROLLOUT)
        stable = [r["peak_tau"] for r in line.values() if r["stable"]]
        assert ro["stable"] == bool(stable), key
        if stable:
            assert ro["peak_tau"] <= min(stable) * (1 + 1e-12), key
    t = {r["setting"]: r for r in P.table(rows) if r["robot"] == "planar3r-hs"}
    assert t["Rollout"]["peak_over_best_max"] <= 1 + 1e-12 and not t["Rollout"]["best_fixed"]
    # the study hands the rollout its base runs as the first decision's motions: the same run without them
    task = P.random_tasks("planar3r-hs", 1, 1)[0]
    alone = _rollout("planar3r-hs", task)
    assert float(norms(alone.tau).max()) == next(r for r in rows if r["method"] == P.ROLLOUT)["peak_tau"]


def test_each_sample_is_the_chosen_settings_lq_problem():
    run = _rollout("planar3r-hs", TT.get("planar3r-hs", "long"), {"interval": 0.1}, tf=0.3, check_qp=True)
    assert run.ok and run.qp_gap is not None and run.qp_gap <= 1e-6


def test_track_runs_it(capsys):
    rc, out, _ = run_main(capsys, "track", "--method", "rollout", "--robot", "planar3r-hs", "--task", "long",
                          "--plant", "model", "--tf", "0.3", "--json")
    assert rc == 0, out
    assert '"method": "rollout"' in out and '"decisions"' in out


def test_bad_input_is_refused_by_name(capsys):
    task = TT.get("planar3r-hs", "long")
    for params, name in (({"interval": 0}, "interval"), ({"late": 2}, "late"), ({"late": 0.5}, "late")):
        with pytest.raises(InputError) as e:
            _rollout("planar3r-hs", task, params, tf=0.01)
        assert e.value.name == name
    rc, _, err = run_main(capsys, "track", "--method", "rollout", "--impl", "exercises", "--plant", "model",
                          "--tf", "0.01")
    assert rc == 2 and "Traceback" not in err and "--method rollout" in err


def test_base_policies_are_the_study_settings():
    task = TT.get("planar3r-hs", "long")
    assert [s.label for s in base_settings("planar3r-hs", task)] == [s.label for s in P.settings("planar3r-hs")]
    assert P.settings("planar3r-hs", rollout=True)[-1].method == P.ROLLOUT
    assert np.isclose(base_settings("planar3r-hs", task)[-1].params["damping"], 10.0)


def test_study_command_with_the_rollout_row(capsys, tmp_path):
    """... and with --out, the study's figure draws the rollout beside A-MBPD on the long line (the
    figure had no test before): one study run for the row and the figure."""
    import json

    from PIL import Image

    rc, out, err = run_main(capsys, "study-preview", "--robot", "lwr4", "--lines", "1", "--rollout", "--json",
                            "--out", tmp_path / "figs")
    assert rc == 0, err
    assert rc == 0 and '"setting": "Rollout"' in out
    fig = json.loads(out)["figure"]
    assert fig.endswith("adaptive_window.png")
    with Image.open(fig) as im:
        assert im.size[0] > 400 and im.size[1] > 400
    rc, _, err = run_main(capsys, "study-preview", "--robot", "lwr4", "--lines", "1", "--rollout", "--impl",
                          "exercises")
    assert rc == 2 and "--rollout" in err and "Traceback" not in err
