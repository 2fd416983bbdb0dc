"""A-MBPD (ex10, beyond the thesis): the record runs through the loop like every Ch. 3 method,
the compiled step equals the readable one, the chosen problem equals OSQP's at every step, one
window is MBPD with that window, one family of (A.6) is the windows alone with its weight and
damping, bad settings are refused by name, and the study of issue 23
(labkit study-preview) runs on a few lines, reproducibly."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import run_main
from labkit import impl
from labkit.ch3.loop import simulate
from labkit.errors import InputError
from labkit.study import preview as P

REF = impl.load("solutions").ex10_adaptive


def test_compiled_step_equals_the_readable_one():
    for robot, task in (("planar3r-hs", "long"), ("lwr4", "line")):
        a = simulate(robot, task, "ambpd", plant="model", tf=0.3, compiled=True)
        b = simulate(robot, task, "ambpd", plant="model", tf=0.3, compiled=False)
        assert "compiled_us" in a.timings and "compiled_us" not in b.timings
        assert np.max(np.abs(a.tau - b.tau)) <= 1e-8 * max(1.0, np.max(np.abs(b.tau)))


def test_closed_form_equals_osqp_at_every_step():
    for robot, task in (("planar3r-hs", "long"), ("ur10", "half-circle")):
        run = simulate(robot, task, "ambpd", plant="model", tf=0.1, check_qp=True)
        assert run.qp_gap is not None and run.qp_gap <= 1e-6  # the tolerance of the other methods


def test_one_window_is_mbp_with_that_window_and_mbpd_with_the_self_motion_dampings():
    from labkit.ch3.methods import method
    from labkit.model.robot import load

    # undamped, one window, one family: the loop runs MBP at that window (A.5 vanishes with D = 0; the
    # MTN-like family of (A.6) would scale ω_k+1)
    st_a = dict(t_min=0.05, t_max=0.05, count=1, damping=0.0, damping_next=0.0, families=1)
    a = _run_with("planar3r-hs", "long", st_a, tf=0.4)
    b = simulate("planar3r-hs", "long", "mbp", plant="model", preview=0.05, tf=0.4)
    assert method("ambpd").traits["windows"]
    assert np.max(np.abs(a.tau - b.tau)) <= 1e-9 * np.max(np.abs(b.tau))
    # damped, one window: ex09's MBPD problem with D̃ = D M P M⁻¹ at both instants (A.5')
    sol = impl.load("solutions")
    r = load("lwr4")
    rng = np.random.default_rng(3)
    dyn = r.dynamics(r.home + rng.normal(scale=0.3, size=r.dof), rng.normal(size=r.dof))
    W = np.array([0.03])
    plus, xk, xk1 = REF.preview_set(r, dyn, W), rng.normal(size=r.m), rng.normal(size=(1, r.m))
    Dk, Dk1 = 5.0 * np.eye(r.dof), 1.0 * np.eye(r.dof)
    got = REF.adaptive_problem(dyn, plus, xk, xk1, W, Dk, Dk1)
    p0 = tuple(p[0] for p in plus)
    want = sol.ex09_mbpd.mbpd_problem(dyn, p0, xk, xk1[0], 0.03, REF.self_motion_damping(Dk, dyn.M, dyn.J),
                                      REF.self_motion_damping(Dk1, p0[0], p0[3]))
    for g, w in zip(got[:4], want):
        assert np.allclose(g, w, rtol=1e-12, atol=1e-12)


def test_self_motion_damping_damps_the_null_space_velocity_only():
    from labkit.model.robot import load

    rng = np.random.default_rng(11)
    for name in ("planar3r-hs", "ur10", "lwr4"):
        r = load(name)
        q, qd = r.home + rng.normal(scale=0.4, size=r.dof), rng.normal(size=r.dof)
        M, J = r.M(q), r.J(q)
        D = np.diag(rng.uniform(0.5, 10.0, r.dof))
        Dt = REF.self_motion_damping(D, M, J)
        P = np.eye(r.dof) - np.linalg.pinv(J) @ J  # an independent projector (SVD pseudoinverse)
        assert np.allclose(Dt @ M @ qd, D @ M @ P @ qd, atol=1e-9 * np.linalg.norm(D @ M @ qd))
        assert np.allclose(Dt @ M @ J.T, 0.0, atol=1e-9 * np.linalg.norm(D @ M))  # a task-space velocity: no target


def _run_with(robot, task, params, tf):
    """A-MBPD with its own parameters (the track CLI sets preview/damping/weights only): through a
    task whose [method] table holds them, as a task file would."""
    import dataclasses

    from labkit.ch3 import tasks as TT

    t = TT.get(robot, task)
    t = dataclasses.replace(t, method={**t.method, "ambpd": params})
    return simulate(robot, t, "ambpd", plant="model", tf=tf)


def test_the_long_3r_line_is_stable_with_a_low_peak():
    run = simulate("planar3r-hs", "long", "ambpd", plant="model")
    assert run.ok and run.status == "ok"
    from labkit.ch3.metrics import norms, peak_ratio

    assert peak_ratio(run.t, run.tau) < P.LATE  # no late torque growth (MTN's is above 5, research.LATE_PEAK)
    # the self-motion damping (A.5) keeps the peak below MBPD's (118 Nm) and MBP's (74 Nm) on this line, and
    # the final ‖q̇‖ (0.31 rad/s) well below MBP's 1.8 rad/s, but not at rest as MBPD is (docs/results.md)
    mbpd = simulate("planar3r-hs", "long", "mbpd", plant="model")
    assert norms(run.tau).max() < 0.6 * norms(mbpd.tau).max()
    assert norms(run.qd)[-1] < 0.5


def test_track_runs_it(capsys):
    rc, out, _ = run_main(capsys, "track", "--method", "ambpd", "--robot", "planar3r-hs", "--task", "long", "--json")
    assert rc == 0, out
    assert '"method": "ambpd"' in out and '"completed": true' in out


@pytest.mark.parametrize("params, name", [({"t_min": 1e-4}, "t_min"), ({"t_min": 0.2, "t_max": 0.1}, "t_max"),
                                          ({"count": 2.5}, "count"), ({"count": 0}, "count"), ({"eta": -1}, "eta"),
                                          ({"families": 4}, "families"), ({"families": 1.5}, "families")])
def test_bad_settings_are_refused_by_name(params, name):
    with pytest.raises(InputError) as e:
        _run_with("planar3r-hs", "long", params, tf=0.01)
    assert e.value.name == name


def test_the_rule_picks_the_least_torque_among_the_admitted():
    """(A.4): among the candidates, every family (A.6) at every window, whose self-motion energy one
    step ahead does not grow (E_j ≤ η E_k, or below v₀) the least torque now; with none admitted,
    the least E_j. Measured here independently of window_measures."""
    from labkit.ch3.methods import FAMILIES
    from labkit.model.robot import load

    r = load("planar3r-hs")
    rng = np.random.default_rng(5)
    lq, mbpd = impl.load("solutions").ex05_lq.lq_solve, impl.load("solutions").ex09_mbpd.mbpd_problem
    seen, families_seen = set(), set()
    W = np.array([0.001, 0.01, 0.05, 0.2, 0.5])
    for F in (np.array(FAMILIES[:1]), np.array(FAMILIES)):
        for _ in range(12):
            dyn = r.dynamics(rng.uniform(-np.pi, np.pi, 3), rng.normal(scale=1.0, size=3))
            plus, xk, xk1 = REF.preview_set(r, dyn, W), rng.normal(size=2), rng.normal(size=(5, 2))
            D = 2.0 * np.eye(3)
            Q, rr, A, b, T = REF.adaptive_problem(dyn, plus, xk, xk1, W, D, D, families=F)
            P = np.eye(3) - np.linalg.pinv(dyn.J) @ dyn.J
            E_k = (P @ dyn.qd) @ dyn.M @ (P @ dyn.qd)
            t, E, ok, problems = [], [], [], []
            Dk = REF.self_motion_damping(D, dyn.M, dyn.J)
            for lam, mu in F:
                for j, Tj in enumerate(W):
                    pj = tuple(p[j] for p in plus)
                    Dk1 = REF.self_motion_damping(D, pj[0], pj[3])
                    problems.append(mbpd(dyn, pj, xk, xk1[j], Tj, mu * Dk, mu * Dk1, 1.0, lam))
                    qdd = lq(*problems[-1])[:3]
                    v = P @ (dyn.qd + W[0] * qdd)
                    t.append(np.linalg.norm(dyn.M @ qdd + dyn.n))
                    E.append(v @ dyn.M @ v)
                    ok.append(E[-1] <= E_k or np.linalg.norm(v) <= 0.05)
            admitted = [c for c in range(len(t)) if ok[c]]
            want = min(admitted, key=lambda c: t[c]) if admitted else int(np.argmin(E))
            assert T == W[want % len(W)]
            assert np.allclose(Q, problems[want][0], rtol=1e-12, atol=0.0) and np.allclose(rr, problems[want][1])
            seen.add(bool(admitted))
            families_seen.add(want // len(W))
    assert seen == {True, False}  # both branches of (A.4) were exercised
    assert len(families_seen) > 1  # and (A.6) chose other families than the full damping


def test_one_family_is_the_windows_alone_with_its_weight_and_damping():
    """(A.6): the family (λ, μ) alone is A-MBPD without (A.6) at ω_k+1 → λ ω_k+1, D → μ D."""
    from labkit.model.robot import load

    r = load("lwr4")
    rng = np.random.default_rng(8)
    W = np.array([0.001, 0.02, 0.3])
    for lam, mu in ((1.0, 1.0), (0.3, 0.25), (0.1, 0.0)):
        dyn = r.dynamics(r.home + rng.normal(scale=0.3, size=r.dof), rng.normal(size=r.dof))
        plus, xk, xk1 = REF.preview_set(r, dyn, W), rng.normal(size=r.m), rng.normal(size=(3, r.m))
        Dk, Dk1 = 5.0 * np.eye(r.dof), 1.0 * np.eye(r.dof)
        got = REF.adaptive_problem(dyn, plus, xk, xk1, W, Dk, Dk1, families=np.array([[lam, mu]]))
        want = REF.adaptive_problem(dyn, plus, xk, xk1, W, mu * Dk, mu * Dk1, 1.0, lam)
        assert got[4] == want[4]
        for g, w in zip(got[:4], want[:4]):
            assert np.allclose(g, w, rtol=1e-10, atol=1e-12 * np.max(np.abs(w)))


def test_study_quick_is_reproducible_and_reports_every_setting():
    a = P.run_study(robots=("planar3r-hs",), lines={"planar3r-hs": 2}, seed=1)
    b = P.run_study(robots=("planar3r-hs",), lines={"planar3r-hs": 2}, seed=1)
    assert [r["peak_tau"] for r in a] == [r["peak_tau"] for r in b]
    rows = P.table(a)
    assert {r["setting"] for r in rows} == {s.label for s in P.settings("planar3r-hs")}
    assert sum(r["best_fixed"] for r in rows) == 1
    amb = next(r for r in rows if r["method"] == P.ADAPTIVE)
    assert {"unstable_where_fixed_stable", "peak_over_best_median", "much_worse_lines"} <= set(amb)
    other = P.random_tasks("planar3r-hs", 2, 2)
    assert other[0].q0 != P.random_tasks("planar3r-hs", 2, 1)[0].q0


def test_study_lines_do_not_depend_on_which_steps_are_built(monkeypatch):
    # a UR10 / LWR line starts where MTND settles (research.settle_start): with the readable step
    # where the compiled one was not built yet, the start moved in its last bits and the borderline
    # settings' late shares with it, from one run of the command to the next
    from labkit import jit
    from labkit.ch3 import compiled as C

    if not jit.AVAILABLE:
        pytest.skip(jit.WHY_NOT)
    monkeypatch.setattr(C, "ready", lambda method: True)  # as where every step is built (or cached)
    built = P.random_tasks("lwr4", 1, 0)[0].q0
    monkeypatch.setattr(C, "ready", lambda method: False)  # as on a machine where nothing is built yet
    assert P.random_tasks("lwr4", 1, 0)[0].q0 == built  # bitwise


def test_study_table_compares_against_each_line_best_and_the_best_setting():
    import math

    def run(line, setting, method, peak, late=False):
        return {"robot": "r", "line": line, "setting": setting, "method": method, "stable": math.isfinite(peak),
                "late": late or not math.isfinite(peak), "peak_tau": peak, "final_qd": 0.0, "max_error": 0.0}
    # A is the best setting (never late); B is best on line 1; the adaptive run is 2x A there
    rows = [run(0, "A", "mbp", 10.0), run(0, "B", "mbpd", 40.0, late=True), run(0, "ad", P.ADAPTIVE, 12.0),
            run(1, "A", "mbp", 10.0), run(1, "B", "mbpd", 5.0, late=True), run(1, "ad", P.ADAPTIVE, 20.0),
            run(2, "A", "mbp", math.inf), run(2, "B", "mbpd", 8.0), run(2, "ad", P.ADAPTIVE, 8.0)]
    t = {r["setting"]: r for r in P.table(rows)}
    assert t["A"]["best_fixed"] and not t["B"]["best_fixed"]
    ad = t["ad"]
    assert (ad["peak_over_best_max"], ad["much_worse_lines"]) == (4.0, 1)  # 20 / 5 on line 1
    assert (ad["peak_over_setting_max"], ad["much_worse_lines_setting"]) == (2.0, 1)  # 20 / 10; line 2 has no A
    assert ad["peak_over_setting_median"] == 1.6 and t["A"]["peak_over_setting_max"] == 1.0


def test_study_command(capsys):
    rc, out, _ = run_main(capsys, "study-preview", "--robot", "planar3r-hs", "--lines", "1", "--json")
    assert rc == 0 and '"table"' in out
    rc, _, err = run_main(capsys, "study-preview", "--robot", "nope")
    assert rc == 2 and "expected one of planar3r-hs, ur10, lwr4" in err and "Traceback" not in err


def test_study_counts_only_numerical_failures_as_unstable(monkeypatch):
    """run_one counted every LabkitError as an unstable run: in a handout the missing reference's
    LoadError made each setting 100 % unstable with exit 0. A singular task matrix or a divergence
    is the setting's; a step not written, a reference not installed, a bad input are raised."""
    import labkit.ch3.loop as loop
    from labkit.errors import DivergenceError, SingularityError

    robot, task = "planar3r-hs", P.random_tasks("planar3r-hs", 1, 0)[0]
    setting = P.settings(robot)[0]
    for err in (SingularityError(what="A", t=0.0), DivergenceError(t=0.0, cause="‖q̇‖")):
        monkeypatch.setattr(loop, "simulate", lambda *a, err=err, **k: (_ for _ in ()).throw(err))
        row = P.run_one(robot, task, setting)
        assert (row["stable"], row["why"]) == (False, type(err).__name__)
    for err in (impl.NoReferenceError(), impl.NotImplementedYet(name="impl", value="exercises", todo="ex06: x"),
                InputError(name="preview", value=-1.0, expected="T ≥ T_s")):
        monkeypatch.setattr(loop, "simulate", lambda *a, err=err, **k: (_ for _ in ()).throw(err))
        with pytest.raises(type(err)):
            P.run_one(robot, task, setting)
