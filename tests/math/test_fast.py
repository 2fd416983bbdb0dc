"""labkit.ch2.fast: the compiled joint path against independent computations.

* what is compiled is the solutions' own code (labkit.jit.as_written), and ``@`` of small
  operands equals numpy's;
* the chain's model terms against Pinocchio (f, J, M, ∂M/∂q, ∂J/∂q, J̇, J̇q̇) on every robot;
* every right-hand side (PGV, WPV, ACC; both readings of (2.17)) against the readable solution
  at random states, refusing exactly where the solution refuses;
* whole joint paths against the readable integrator to fast.TOLERANCE on planar3r, UR10 and LWR;
* the fallbacks: a path that leaves the workspace, a disagreeing scheme, an uncompilable robot.
"""
import doctest
import types

import numpy as np
import pinocchio as pin
import pytest

from labkit import impl
from labkit.ch2 import fast
from labkit.ch2 import joint_path as JP
from labkit.ch2 import tasks as T
from labkit.ch2.fast import chain as C
from labkit.ch2.fast import rk4
from labkit import methods
from labkit.ch2.plan import TRACKING_TOL
from labkit.errors import SingularityError, WeightError, WorkspaceError
from labkit.model.robot import load
from labkit.paths import Line

pytestmark = pytest.mark.skipif(not fast.available(), reason="numba is not installed")

SOL = impl.load("solutions")
TOL = fast.TOLERANCE
#: (robot, task) pairs whose paths the methods can follow from the task's q0
CASES = [("planar3r", "line"), ("ur10", "line"), ("ur10", "circle"), ("lwr4", "line"),
         ("lwr4", "ellipse")]
VARIANTS = [("pgv", "matrix"), ("wpv", "matrix"), ("wpv", "elementwise"), ("acc", "matrix"),
            ("acc", "elementwise")]


def _setup(robot, task, method, mode):
    r = load(robot)
    tk = T.get(robot, task)
    path = tk.path()
    base = dict(tk.params.get(method, {}))
    if method != "pgv":
        base["gamma_mode"] = mode
    m = methods.get(method)
    p = m.make_params(base)
    return r, tk, path, p, m.build(SOL, r, path, p).rhs, fast.scheme(r, path, method, p)


def _rel(a, b):
    return float(np.abs(np.asarray(a) - np.asarray(b)).max()) / max(1.0, float(np.abs(b).max()))


# -- what is compiled --------------------------------------------------------------------------------
def test_the_compiled_functions_are_the_solutions_own_code():
    """No method formula is written a second time: every compiled function of ex01-ex04 runs the
    solution's own code object; the RK4 loop calls those compiled versions."""
    from labkit.solutions import ex01_pinv, ex02_pgv, ex03_wpv, ex04_acc

    F = fast.compiled()
    for mod in (ex01_pinv, ex02_pgv, ex03_wpv, ex04_acc):
        short = mod.__name__.rsplit(".", 1)[-1]
        names = [k for k, v in vars(mod).items() if isinstance(v, types.FunctionType) and v.__module__ == mod.__name__]
        assert names
        for name in names:
            assert getattr(F, short).__dict__[name].py_func.__code__ is getattr(mod, name).__code__, name
    loop_ns = F.rk4.second_order.py_func.__globals__
    assert loop_ns["acc"] is F.ex04_acc.acc and loop_ns["model_terms"] is F.chain.model_terms
    assert F.ex04_acc.acc.py_func.__globals__["weighted_pinv_and_grad_k1"] is F.ex04_acc.weighted_pinv_and_grad_k1


def test_small_matmul_equals_numpy():
    from labkit import jit

    mod = types.ModuleType("toy_mm")
    exec("def f(a, b):\n    return a @ b\n", mod.__dict__)
    f = jit.as_written(mod, cache=False)["toy_mm"].f
    rng = np.random.default_rng(0)
    for sa, sb in [((3, 3), (3, 3)), ((3,), (3, 3)), ((3, 3), (3,)), ((4,), (4,)), ((2, 5), (5, 7)),
                   ((40, 40), (40, 3)), ((0, 3), (3, 2)), ((3, 0), (0, 2))]:
        a, b = rng.normal(size=sa), rng.normal(size=sb)
        for A in ((a, a.T) if sa[0] == sa[-1] and a.ndim == 2 else (a,)):  # C and F layouts
            got, ref = f(A, b), A @ b
            assert np.shape(got) == np.shape(ref)
            np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-13)
    with pytest.raises(ValueError, match="mismatch"):
        f(np.ones((2, 3)), np.ones((2, 3)))


def test_plain_reference_counts_free_every_array():
    """labkit.jit counts numba's references with plain increments: every array the compiled code
    allocates is freed (numba's runtime statistics, in a fresh process where the switch applies)."""
    import os
    import subprocess
    import sys

    code = ("import numpy as np, types\nfrom labkit import jit\nfrom numba.core.runtime import nrt, nrtdynmod\n"
            "m = types.ModuleType('toy_rc')\n"
            "exec('import numpy as np\\ndef f(a):\\n    b = a @ a.T + 1.0\\n    return (b * 2.0).sum()\\n', m.__dict__)\n"
            "f = jit.as_written(m, cache=False)['toy_rc'].f\n"
            "a = np.ones((3, 3))\n"
            "for _ in range(10000):\n    f(a)\n"
            "s = nrt.rtsys.get_allocation_stats()\n"
            "print(nrtdynmod._labkit_plain, s.alloc - s.free, s.mi_alloc - s.mi_free, s.alloc)\n")
    env = {**os.environ, "NUMBA_NRT_STATS": "1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    plain, live, live_mi, allocs = out.stdout.split()
    assert plain == "True" and live == "0" and live_mi == "0" and int(allocs) >= 20000


def test_as_written_recompiles_a_caller_when_a_callee_module_changes(tmp_path):
    """A cached caller in one module keeps no stale equations of an edited callee in another."""
    import subprocess
    import sys

    pkg = tmp_path / "toypkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def g(x):\n    return 2.0 * x\n")
    (pkg / "b.py").write_text("from toypkg.a import g\n\ndef f(x):\n    return g(x) + 1.0\n")
    code = ("import toypkg.a as a, toypkg.b as b\nfrom labkit import jit\n"
            "print(jit.as_written(a, b)['b'].f(1.0))\n")
    env = {**__import__("os").environ, "PYTHONPATH": str(tmp_path), "LABKIT_CACHE_DIR": str(tmp_path / "cache"),
           "PYTHONDONTWRITEBYTECODE": "1"}  # a stale .pyc of a.py would hide the edit

    def run():
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        return float(out.stdout.split()[-1])

    assert run() == 3.0 and run() == 3.0  # compiled, then loaded from the cache
    (pkg / "a.py").write_text("def g(x):\n    return 3.0 * x\n")
    assert run() == 4.0
    assert len(list(next((tmp_path / "cache").iterdir()).iterdir())) == 1  # the older digest was removed


# -- the model terms ------------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["planar3r", "planar3r-hs", "ur10", "lwr4", "lwr4-rotor"])
def test_chain_terms_equal_pinocchio(name):
    r = load(name)
    ch = C.chain_of(r)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, r.dof)
        u = rng.uniform(-2.0, 2.0, r.dof)
        t = C.terms(ch, q)
        M = r.M(q)
        scale = float(np.abs(M).max())
        assert np.abs(t.x - r.fk(q)).max() < 1e-14
        assert np.abs(t.J - r.J(q)).max() < 1e-14
        assert np.abs(t.M - M).max() < 1e-13 * scale
        assert np.abs(t.dM - r.dM_dq(q)).max() < 1e-13 * scale
        assert np.abs(t.dJ - r.dJ_dq(q)).max() < 1e-14
        Jd = np.einsum("r,rkj->kj", u, t.dJ)  # J̇(q, u) = Σ_r u_r ∂J/∂q_r
        assert np.abs(Jd - r.Jdot(q, u)).max() < 1e-13
        assert np.abs(Jd @ u - r.h(q, u)).max() < 1e-12  # J'q' of (2.26)



@pytest.mark.parametrize("name", ["planar3r-hs", "ur10", "lwr4", "lwr4-rotor"])
def test_chain_dynamics_terms_equal_robot_dynamics(name):
    """What the compiled Ch. 3 step takes from the chain, against Pinocchio's ``robot.dynamics``:
    S by the Christoffel symbols of ∂M/∂q (1.34)-(1.35), g from the composite masses."""
    r = load(name)
    ch, grav = C.chain_of(r), np.array(r.model.gravity.linear)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q, qd = rng.uniform(-np.pi, np.pi, r.dof), rng.uniform(-3.0, 3.0, r.dof)
        ours = fast.compiled().chain.dynamics_terms(ch, grav, q, qd)
        theirs = r.dynamics(q, qd)
        for field, v in zip(("x", "xd", "J", "h", "M", "S", "g", "n"), ours):
            ref = getattr(theirs, field)
            assert np.abs(v - ref).max() <= 1e-13 * max(1.0, float(np.abs(ref).max())), (name, field)

def test_chain_refuses_what_it_does_not_model():
    md = pin.Model()
    j1 = md.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j1")
    md.appendBodyToJoint(j1, pin.Inertia.Random(), pin.SE3.Identity())
    j2 = md.addJoint(j1, pin.JointModelPX(), pin.SE3.Identity(), "j2")  # prismatic
    md.appendBodyToJoint(j2, pin.Inertia.Random(), pin.SE3.Identity())
    fid = md.addFrame(pin.Frame("tip", j2, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    fake = types.SimpleNamespace(model=md, frame_id=fid, name="slider", tau_max=np.ones(2), m=2)
    assert "JointModelPX" in C.why_not(fake)
    assert "not a chain" in fast.why_not(fake, "acc", {})
    assert fast.scheme(fake, Line((0, 0), (1, 0)), "pgv", {"delta": 0.0}) is None
    with pytest.raises(ValueError, match="JointModelPX"):
        C.chain_of(fake)


def test_why_not_names_the_method_and_the_missing_parameters():
    r = load("planar3r")
    assert fast.why_not(r, "acc", {"gamma": 1.0, "gamma_mode": "matrix", "delta2": 0.1,
                                   "delta1_max": 100.0, "null_damping": 0.5, "kp": 400.0,
                                   "kd": 40.0}) is None
    assert "mtn" in fast.why_not(r, "mtn", {})
    assert "kd" in fast.why_not(r, "acc", {"gamma": 1.0})
    assert "gamma_mode" in fast.why_not(r, "wpv", {"gamma": 1.0, "gamma_mode": "cubic"})
    assert fast.scheme(r, Line((0, 1.2), (0.75, 0.2)), "wpv", {"gamma": 1.0}) is None


# -- one right-hand side ----------------------------------------------------------------------------
@pytest.mark.parametrize("robot,task", CASES)
def test_rhs_equals_the_readable_solution_and_refuses_where_it_refuses(robot, task):
    rng = np.random.default_rng(11)
    for method, mode in VARIANTS:
        r, tk, path, p, f, sch = _setup(robot, task, method, mode)
        assert sch is not None and sch.order == (2 if method == "acc" else 1)
        both_ok = 0
        for _ in range(8):
            s = float(rng.uniform(0.0, 1.0))
            q = np.asarray(tk.q0) + rng.normal(0.0, 0.3, r.dof)
            qp = rng.normal(0.0, 1.0, r.dof)
            args = (s, q) if method != "acc" else (s, q, qp)
            try:
                ref = np.asarray(f(*args), float)
            except Exception:
                ref = None
            try:
                got = sch.rhs(*args)
            except Exception:  # noqa: BLE001 - the solution's own error, compiled
                got = None
            assert (ref is None) == (got is None), (method, mode, s, q)
            if ref is not None:
                both_ok += 1
                assert _rel(got, ref) < TOL, (method, mode)
        print(f"{robot} {task} {method} {mode}: {both_ok}/8 states valid for both")


def test_rhs_refuses_a_gamma_whose_power_leaves_the_float_range():
    r, tk, path, p, f, sch = _setup("planar3r", "line", "wpv", "matrix")
    big = fast.scheme(r, path, "wpv", {"gamma": 500.0, "gamma_mode": "matrix"})
    with pytest.raises(WeightError, match="γ too large") as compiled:  # raised in compiled code
        big.rhs(0.0, np.asarray(tk.q0))
    with pytest.raises(WeightError, match="γ too large") as readable:
        wpv = methods.get("wpv")
        wpv.build(SOL, r, path, wpv.make_params({"gamma": 500.0})).rhs(0.0, np.asarray(tk.q0))
    assert str(compiled.value) == str(readable.value) and compiled.value.name == "gamma"


# -- whole joint paths --------------------------------------------------------------------------------
def _both(robot, task, method, mode, ds):
    r, tk, path, p, f, sch = _setup(robot, task, method, mode)
    q0 = np.asarray(tk.q0, float)
    out = []
    for comp in (None, sch):
        try:
            if method == "acc":
                xp0 = path.xp(0.0)
                qp0 = SOL.ex04_acc.initial_pseudo_velocity(r, q0, xp0, xp0 / np.linalg.norm(xp0),
                                                           p.gamma, p.delta_qp0, mode=p.gamma_mode)
                jp = JP.integrate_second_order(f, q0, qp0, ds, path=path, robot=r,
                                               task_tol=TRACKING_TOL, compiled=comp)
            else:
                jp = JP.integrate_first_order(f, q0, ds, path=path, robot=r,
                                              task_tol=TRACKING_TOL, compiled=comp)
            out.append(jp)
        except Exception as e:  # noqa: BLE001 - compared below: the same error both ways
            out.append(e)
    return out


@pytest.mark.parametrize("robot,task", CASES)
def test_joint_paths_equal_the_readable_integrator(robot, task):
    """Δs = 0.01 (the same code runs at any Δs; the thesis' 0.001 is checked below). On the
    UR10 circle ACC leaves the path at this Δs: the compiled path must fail alike."""
    compiled = 0
    for method, mode in VARIANTS:
        a, b = _both(robot, task, method, mode, 0.01)
        if isinstance(a, Exception):
            # a reading the solution refuses on this path: the compiled path refuses it alike
            assert type(b) is type(a) and str(b) == str(a)
            continue
        assert b.info["compiled"] is True and b.info["compiled_note"] is None
        assert a.info["compiled"] is False
        compiled += 1
        assert np.abs(b.q - a.q).max() < TOL
        assert _rel(b.qp, a.qp) < TOL
        assert _rel(b.qpp, a.qpp) < TOL
        assert b.info["max_task_error"] == pytest.approx(a.info["max_task_error"], abs=1e-12)
        assert b.info["evaluations"] == a.info["evaluations"]
        assert b.length == pytest.approx(a.length, rel=1e-12)
    assert compiled >= 2


@pytest.mark.parametrize("robot,task,mode", [("planar3r", "line", "matrix"),
                                             ("planar3r", "line", "elementwise"),
                                             ("ur10", "circle", "matrix")])
def test_acc_at_the_thesis_step_equals_the_readable_path(robot, task, mode):
    a, b = _both(robot, task, "acc", mode, 0.001)
    assert b.info["compiled"] is True
    assert np.abs(b.q - a.q).max() < TOL
    assert _rel(b.qp, a.qp) < TOL and _rel(b.qpp, a.qpp) < TOL


def test_where_acc_amplifies_rounding_the_paths_agree_to_its_conditioning():
    """ACC on the UR10 circle at Δs = 0.002 spins the wrist through several turns, and its self-motion
    amplifies rounding: the readable path itself moves by more than 1e-10 when q0 moves by
    1e-13 (one rounding of a right-hand side). There the compiled path differs from the readable
    one by less than the readable one differs from itself under that perturbation."""
    r, tk, path, p, f, sch = _setup("ur10", "circle", "acc", "matrix")
    q0 = np.asarray(tk.q0, float)
    xp0 = path.xp(0.0)
    qp0 = SOL.ex04_acc.initial_pseudo_velocity(r, q0, xp0, xp0 / np.linalg.norm(xp0), p.gamma,
                                               p.delta_qp0, mode=p.gamma_mode)

    def path_from(q, comp=None):
        return JP.integrate_second_order(f, q, qp0, 0.002, path=path, robot=r,
                                         task_tol=TRACKING_TOL, compiled=comp).q

    ref = path_from(q0)
    own = float(np.abs(path_from(q0 + 1e-13) - ref).max())
    diff = float(np.abs(path_from(q0, sch) - ref).max())
    print(f"\nUR10 circle ACC, Δs = 0.002: compiled vs readable {diff:.2e} rad; readable vs "
          f"itself with q0 + 1e-13: {own:.2e} rad")
    assert own > TOL  # the conditioning this test is about
    assert diff < own


def test_a_path_leaving_the_workspace_raises_the_readable_error():
    r = load("planar3r")
    q0 = np.array([0.3, 1.2, 0.8])
    x0 = r.fk(q0)
    path = Line(x0, x0 + 1.2 * x0 / np.linalg.norm(x0))  # out past the 1.5 m reach
    wpv = methods.get("wpv")
    p = wpv.make_params({"gamma": 1.0})
    f = wpv.build(SOL, r, path, p).rhs
    sch = fast.scheme(r, path, "wpv", p)
    run = sch.run(JP.grid(0.01), q0, xs=path.x(JP.grid(0.01)), limit=TRACKING_TOL)
    assert run.status == rk4.WORKSPACE and run.k == 29  # stopped at the sample the readable loop stops at
    errs = []
    for comp in (None, sch):
        with pytest.raises(Exception) as ei:
            JP.integrate_first_order(f, q0, 0.01, path=path, robot=r, task_tol=TRACKING_TOL,
                                     compiled=comp)
        errs.append(ei.value)
    assert type(errs[0]) is type(errs[1]) and str(errs[0]) == str(errs[1])
    assert isinstance(errs[0], WorkspaceError) and "s = 0.2900" in str(errs[0])


def test_a_scheme_that_disagrees_hands_the_path_to_the_readable_integrator():
    r, tk, path, p, f, sch = _setup("planar3r", "line", "wpv", "matrix")
    sch.par = sch.par._replace(gamma=sch.par.gamma + 0.01)  # the compiled q' differs from the readable one
    jp = JP.integrate_first_order(f, np.asarray(tk.q0), 0.01, path=path, robot=r,
                                  task_tol=TRACKING_TOL, compiled=sch)
    assert jp.info["compiled"] is False
    assert "differs from the readable one" in jp.info["compiled_note"]
    ref = JP.integrate_first_order(f, np.asarray(tk.q0), 0.01, path=path, robot=r,
                                   task_tol=TRACKING_TOL)
    np.testing.assert_array_equal(jp.q, ref.q)


def test_a_state_the_solution_refuses_stops_the_loop_where_it_happened():
    r, tk, path, p, f, sch = _setup("planar3r", "line", "pgv", "matrix")
    s = JP.grid(0.01)
    run = sch.run(s, np.zeros(3))  # stretched out: the solution raises at once
    assert not run.ok and run.status == fast.STOPPED and run.k == 0 and "SingularityError" in run.reason
    with pytest.raises(SingularityError, match="lost row rank"):
        sch.rhs(0.0, np.zeros(3))


def test_a_start_the_solution_refuses_is_refused_in_its_words():
    r, tk, path, p, f, sch = _setup("planar3r", "line", "pgv", "matrix")
    q_sing = np.zeros(3)  # stretched out: J has lost rank
    errs = []
    for comp in (None, sch):
        with pytest.raises(Exception) as ei:
            JP.integrate_first_order(f, q_sing, 0.01, compiled=comp)
        errs.append(ei.value)
    assert type(errs[0]) is type(errs[1]) and str(errs[0]) == str(errs[1])


# -- bench rows ---------------------------------------------------------------------------------------
def test_bench_rows_carry_ratio_goal_and_verdict(monkeypatch):
    from labkit import bench
    from labkit.bench import fast as FB

    rows = FB.acc_rhs_vs_all_terms(quick=True)
    monkeypatch.setattr(FB, "PATH_CASES", (("planar3r", "line", 1.0),))
    rows += FB.acc_path_vs_topp(quick=True)
    assert len(rows) == 4
    for row in rows:
        assert row["verdict"] in ("met", "not met")
        assert row["ratio"] == pytest.approx(row["seconds"] / row["baseline_s"], rel=1e-2, abs=1e-3)
        assert row["goal"].startswith("≤ ")
        assert "FELL BACK" not in row["note"]
    assert bench.ratio_row("x", None, 1.0, 2.0)["verdict"] == "not measured"
    assert bench.ratio_row("x", 3.0, 1.0, 2.0)["verdict"] == "not met"


def test_docstring_examples():
    import labkit.bench as B

    for mod in (fast, C, B):
        res = doctest.testmod(mod)
        assert res.failed == 0 and res.attempted > 0


# -- plan -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("robot,task,method", [("planar3r", "line", "acc"), ("planar3r", "line", "wpv"),
                                               ("lwr4", "line", "pgv")])
def test_plan_runs_the_compiled_path_and_equals_the_readable_plan(robot, task, method):
    from labkit.ch2.plan import plan

    a = plan(robot, task=task, method=method, ds=0.01, grid=100, fast=False)
    b = plan(robot, task=task, method=method, ds=0.01, grid=100, fast=True)
    c = plan(robot, task=task, method=method, ds=0.01, grid=100)  # built by now: compiled too
    assert a.summary()["compiled_joint_path"] is False
    assert b.summary()["compiled_joint_path"] is True and c.summary()["compiled_joint_path"] is True
    assert np.abs(b.jpath.q - a.jpath.q).max() < TOL
    assert b.tf == pytest.approx(a.tf, rel=1e-9) and c.tf == b.tf
    assert not any("compiled" in n for n in b.notes)
    assert a.timing["compiled_load"] == 0.0 and c.timing["compiled_load"] == 0.0  # loaded by b
    assert b.timing["compiled_load"] >= 0.0


def test_load_readies_the_loop_that_run_then_uses():
    """Scheme.load() gives the loop the argument types run() passes: in a fresh process, run
    after load adds no second compiled version (it would be a second load, inside the timing)."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from labkit.ch2 import fast, tasks\n"
        "from labkit.ch2.joint_path import grid\n"
        "from labkit import methods\n"
        "from labkit.model.robot import load\n"
        "r = load('planar3r'); tk = tasks.get('planar3r', 'line'); path = tk.path()\n"
        "rk4 = fast.compiled().rk4\n"
        "for name, d in (('wpv', rk4.first_order), ('acc', rk4.second_order)):\n"
        "    p = methods.get(name).make_params(tk.params[name])\n"
        "    sch = fast.scheme(r, path, name, p)\n"
        "    assert sch.load() >= 0.0 and len(d.overloads) == 1 and sch.load() == 0.0\n"
        "    s = grid(0.05); q0 = np.asarray(tk.q0, float)\n"
        "    run = sch.run(s, q0, np.zeros(3) if sch.order == 2 else None, xs=path.x(s), limit=1.0)\n"
        "    assert len(d.overloads) == 1, d.overloads.keys()\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]


def test_only_the_reference_solution_has_a_compiled_copy():
    r, tk, path, p, f, sch = _setup("planar3r", "line", "acc", "matrix")
    for kw, words in (({"impl": "exercises"}, "runs as written"), ({"fast": False}, "fast=False")):
        s, why = fast.for_plan(r, path, "acc", p, **kw)
        assert s is None and words in why
    s, why = fast.for_plan(r, path, "acc", p, fast=True)
    assert s is not None and why is None and fast.ready("acc") and fast.ready("pgv")


def test_a_renamed_copy_of_a_method_runs_its_compiled_kernel():
    import dataclasses

    rec = dataclasses.replace(methods.get("pgv"), name="toy2", label="TOY2")
    assert fast.kernel_of(rec) == "pgv" and fast.kernel_of("WPV") == "wpv"
    other = dataclasses.replace(methods.get("pgv"), name="toy3", build=lambda *a: None)
    assert fast.kernel_of(other) is None and fast.kernel_of("mtn") is None
    r, tk, path, p, f, sch = _setup("planar3r", "line", "pgv", "matrix")
    s, why = fast.for_plan(r, path, other, p)
    assert s is None and "toy3" in why


def test_bench_prints_ratio_rows_with_goal_and_verdict(monkeypatch, capsys):
    """`labkit bench` prints ratio rows as one line each (ratio, goal, verdict), notes below."""
    from labkit import bench
    from labkit.cli import main

    rows = [bench.ratio_row("toy path: compiled / TOPP", 0.03, 0.05, 1.0, note="readable 2 s"),
            bench.ratio_row("toy rhs: compiled / computeAllTerms", 0.3, 0.01, 10.0),
            bench.ratio_row("toy sweep: 2 workers / 1", None, 1.0, 0.6)]
    monkeypatch.setattr(bench, "all_benches", lambda: {"toy": lambda quick: rows})
    rc = main(["bench", "--only", "toy"])
    assert rc in (0, None)
    lines = capsys.readouterr().out.splitlines()
    head = next(ln for ln in lines if "verdict" in ln)
    assert "goal" in head and "ratio" in head and "baseline [s]" in head

    def line_of(name):
        return " ".join(next(ln for ln in lines if name in ln).split())

    assert "0.6" in line_of("toy path") and "≤ 1×" in line_of("toy path") and line_of("toy path").endswith("met │")
    assert "30" in line_of("toy rhs") and "not met" in line_of("toy rhs")
    assert "not measured" in line_of("toy sweep")
    assert any(ln.startswith("• toy path: compiled / TOPP: readable 2 s") for ln in lines)


def test_with_numbas_jit_disabled_plan_runs_the_readable_path():
    """NUMBA_DISABLE_JIT=1 turns @njit into plain Python (no overloads, no cache): labkit then
    says the compiled scheme is not available and plans with the readable solution, the same t_f."""
    import json
    import os

    from conftest import labkit_inprocess, labkit_subprocess  # the latter's environment is USER_ENV, not ours

    args = ("plan", "--robot", "planar3r", "--task", "line", "--method", "acc", "--ds", "0.01", "--topp-grid", "100",
            "--json")
    off = labkit_subprocess(*args, env={"NUMBA_DISABLE_JIT": "1"})
    assert off.returncode == 0, off.stderr
    on = labkit_inprocess(*args)  # the compiled path as this process has it: no interpreter to start for it
    assert on.returncode == 0, on.stderr
    assert abs(json.loads(off.stdout)["tf"] - json.loads(on.stdout)["tf"]) < 1e-9
    code = ("import labkit.ch2.fast as F, labkit.jit as J; "
            "print(F.available(), F.ready(), J.WHY_NOT)")
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env={**env, "NUMBA_DISABLE_JIT": "1"})
    assert p.returncode == 0 and p.stdout.split()[:2] == ["False", "False"] and "NUMBA_DISABLE_JIT" in p.stdout, p
