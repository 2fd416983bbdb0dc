"""The plants of ``--plant`` against independent computations: the zero-order hold against
scipy's DOP853 on the same held torques and against itself with half the sub-step; the
kinematic plant reproduces the commanded q̈ exactly; the Euler plants are the approximation the
zero-order hold corrects."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from conftest import run_main as run_cli
from labkit.errors import InputError
from labkit.model.robot import load
from labkit.sim import PLANTS
from labkit.sim.plant import (PLANT_CLASSES, KinematicPlant, Mismatch, ModelPlant, ZOHPlant, make_plant)


def _torques(r, n, seed=0, scale=0.3):
    """Gravity at home plus a random torque per sample (a held torque that moves the arm)."""
    rng = np.random.default_rng(seed)
    g = r.g(r.home)
    lim = np.asarray(r.tau_max if r.tau_max is not None else np.full(r.dof, 20.0), float)
    return [g + scale * lim * rng.uniform(-1, 1, r.dof) for _ in range(n)]


def _run(pl, taus, q0):
    pl.reset(q0)
    out = [np.concatenate(pl.state())]
    for tau in taus:
        pl.step(tau)
        out.append(np.concatenate(pl.state()))
    return np.array(out)


def _exact(r, taus, q0, dt, friction=0.0):
    """The same held torques, each sample integrated by scipy's DOP853 at tight tolerances."""
    n = r.dof
    x = np.concatenate([q0, np.zeros(n)])
    out = [x]
    for tau in taus:
        def f(_, y, tau=tau):
            q, v = y[:n], y[n:]
            return np.concatenate([v, np.linalg.solve(r.M(q), tau - friction * v - r.n(q, v))])
        x = solve_ivp(f, (0.0, dt), x, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        out.append(x)
    return np.array(out)


def test_every_plant_name_has_its_class_and_a_description():
    assert set(PLANTS) == set(PLANT_CLASSES) and all(PLANTS.values())
    for kind in PLANTS:
        with make_plant("planar3r", kind, dt=1e-3) as pl:
            assert pl.kind == kind


@pytest.mark.parametrize("name,dt", [("planar3r-hs", 1e-3), ("ur10", 1e-2)])
def test_zoh_matches_scipy_on_held_torques(name, dt):
    r = load(name)
    taus = _torques(r, 20)
    zoh = _run(ZOHPlant(r, dt=dt), taus, r.home)
    ref = _exact(r, taus, r.home, dt)
    euler = _run(ModelPlant(r, dt=dt), taus, r.home)
    err_zoh, err_euler = np.max(np.abs(zoh - ref)), np.max(np.abs(euler - ref))
    print(f"{name}: zoh {err_zoh:.1e}, one Euler step {err_euler:.1e}")
    assert err_zoh < 1e-7
    assert err_euler > 100 * err_zoh  # the Euler step is the approximation the hold corrects


def test_zoh_friction_is_continuous():
    r = load("planar3r-hs")
    taus = _torques(r, 10, seed=1)
    zoh = _run(ZOHPlant(r, dt=1e-3, mismatch=Mismatch(friction=0.5)), taus, r.home)
    assert np.max(np.abs(zoh - _exact(r, taus, r.home, 1e-3, friction=0.5))) < 1e-9


def test_zoh_converges_at_fourth_order_when_the_substep_halves():
    r = load("lwr4")
    taus = _torques(r, 10, seed=2)
    fine = _run(ZOHPlant(r, dt=1e-2, substeps=64), taus, r.home)
    e = [np.max(np.abs(_run(ZOHPlant(r, dt=1e-2, substeps=k), taus, r.home) - fine)) for k in (2, 4)]
    assert e[1] < e[0] / 8  # RK4: 16× for each halving, asymptotically


def test_kinematic_plant_reproduces_the_commanded_acceleration():
    r = load("ur10")
    rng = np.random.default_rng(3)
    pl = KinematicPlant(r, dt=1e-2)
    pl.reset(r.home)
    for _ in range(5):
        q0, v0 = pl.state()
        a = rng.normal(size=r.dof)
        pl.step(r.M(q0) @ a + r.n(q0, v0), qdd=a)
        q1, v1 = pl.state()
        np.testing.assert_allclose((v1 - v0) / pl.dt, a, rtol=0, atol=1e-12)
        np.testing.assert_allclose(q1, q0 + pl.dt * v0 + 0.5 * pl.dt ** 2 * a, rtol=0, atol=1e-14)
    # given only the torque, the acceleration it commands on the model: M⁻¹(τ − n)
    q0, v0 = pl.state()
    tau = r.g(q0) + 5.0
    pl.step(tau)
    np.testing.assert_allclose((pl.state()[1] - v0) / pl.dt, np.linalg.solve(r.M(q0), tau - r.n(q0, v0)),
                               atol=1e-9)


def test_kinematic_closed_loop_follows_the_controllers_qdd():
    from labkit.ch3.loop import simulate

    run = simulate("planar3r-hs", "short", "mtn", plant="kinematic", tf=0.05)
    np.testing.assert_allclose(np.diff(run.qd, axis=0) / 1e-3, run.qdd[:-1], atol=1e-9)


def test_kinematic_plant_refuses_a_payload_and_friction():
    with pytest.raises(InputError, match="no dynamics"):
        KinematicPlant("lwr4", mismatch=Mismatch(payload=0.5))
    with pytest.raises(InputError, match="qdd must be 3"):
        pl = KinematicPlant("planar3r")
        pl.reset([0, 0, 0])
        pl.step([0, 0, 0], qdd=[1.0, 2.0])


@pytest.mark.parametrize("kind", ["zoh", "kinematic"])
def test_track_takes_the_new_plants(capsys, kind):
    import json

    code, out, err = run_cli(capsys, "track", "--robot", "planar3r-hs", "--task", "short", "--plant", kind,
                             "--tf", "0.05", "--method", "mtn", "--json")
    assert code == 0, err
    assert json.loads(out)["params"]["plant"] == kind


def test_track_help_names_every_plant_and_the_thesis_plants(capsys):
    code, out, _ = run_cli(capsys, "track", "--help")
    text = " ".join(out.split())
    assert code == 0 and all(k in text for k in PLANTS) and "V-REP's static mode" in text


def test_execute_on_the_kinematic_plant_refuses_a_mismatch_in_one_line(capsys):
    code, out, err = run_cli(capsys, "execute", "--robot", "planar3r", "--task", "line", "--plant", "kinematic",
                             "--mismatch", "default", "--json")
    assert code == 2 and "Traceback" not in err and "no dynamics" in err
    assert len(err.strip().splitlines()) == 1


def test_the_pybullet_plant_refuses_a_robot_with_a_rotor_inertia_it_cannot_carry(capsys):
    """lwr4-rotor's reflected rotor inertia is in its model only: PyBullet would simulate the arm without it."""
    with pytest.raises(InputError, match="zoh or model"):
        make_plant("lwr4-rotor", "pybullet")
    with make_plant("lwr4-rotor", "zoh") as pl:
        assert pl.robot.name == "lwr4-rotor"
    code, _, err = run_cli(capsys, "execute", "--robot", "lwr4-rotor", "--task", "line-fit", "--ds", "0.01",
                           "--topp-grid", "100")
    assert code == 2 and err.strip().splitlines() == [err.strip()] and "--plant" in err


def test_plan_sets_table_2_8s_t_f_beside_ours_under_its_downrated_bounds(capsys):
    import json

    code, out, err = run_cli(capsys, "plan", "--robot", "lwr4-rotor", "--task", "line-fit", "--method", "acc",
                             "--tau-scale", "0.35", "--qd-scale", "0.95", "--json")
    assert code == 0, err
    th = json.loads(out)["thesis"]
    assert th["tf"] == 0.556 and th["source"] == "Table 2.8"
