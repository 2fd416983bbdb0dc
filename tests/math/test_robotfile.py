"""Your own robot: the robot file is checked as it loads (one line and exit 2 for each broken
thing, in every command that takes one), and the example robot works in robots, plan, execute,
show and track (given by --robot-file or by a task file's [robot] file)."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import labkit_inprocess as inproc, labkit_subprocess as run
from conftest import labkit_wide, run_main
from labkit.errors import InputError
from labkit.model import urdfgen
from labkit.model.robotfile import EXAMPLES, inertia_problem, load_robot_file

EXAMPLE = EXAMPLES / "planar4r.toml"
TASK = EXAMPLES / "planar4r_line.toml"
TRACK = EXAMPLES / "planar4r_track.toml"  # Ch. 3; its [robot] file is EXAMPLE


def test_example_urdf_is_the_generators():
    import re

    num = re.compile(r"-?\d+(?:\.\d+)?(?:e-?\d+)?")
    committed = (EXAMPLES / "planar4r.urdf").read_text()
    fresh = urdfgen.build_urdf(urdfgen.EXAMPLE_ARMS["planar4r"])
    assert num.split(committed) == num.split(fresh), "run python -m labkit.model.urdfgen"
    a = np.array([float(v) for v in num.findall(committed)])
    b = np.array([float(v) for v in num.findall(fresh)])
    assert np.allclose(a, b, rtol=1e-12, atol=0)


def test_example_loads_with_its_numbers():
    r = load_robot_file(EXAMPLE)
    assert (r.name, r.dof, r.m) == ("planar4r", 4, 2)
    assert np.allclose(r.tau_max, 20.0) and np.allclose(r.qd_max, 10.0)
    assert np.all(np.isinf(r.q_min)) and np.all(np.isinf(r.q_max))
    # the tip of four 0.4 m links: an independent product of planar rotations
    q = np.array([0.3, -0.7, 1.1, 0.2])
    c = np.cumsum(q)
    assert np.allclose(r.fk(q), 0.4 * np.array([np.cos(c).sum(), np.sin(c).sum()]), atol=1e-12)
    # the uniform rods' M(q): M11 at q = 0 is Σ m (l_c² + I) + parallel axes = (1/3 + 7/3 + 19/3 + 37/3) m l²
    assert r.M(np.zeros(4))[0, 0] == pytest.approx((1 + 7 + 19 + 37) / 3 * 0.16, rel=1e-6)
    import pickle

    assert pickle.loads(pickle.dumps(r)).name == "planar4r"


def test_task_offset_moves_the_task_point(tmp_path):
    shutil.copy(EXAMPLES / "planar4r.urdf", tmp_path / "a.urdf")
    (tmp_path / "a.toml").write_text('urdf = "a.urdf"\ntask_dim = 2\n[task_frame]\nlink = "link4"\n'
                                     'offset = [0.2, 0.0, 0.0]\n')
    r = load_robot_file(tmp_path / "a.toml")
    q = np.array([0.3, -0.7, 1.1, 0.2])
    c = np.cumsum(q)
    # link4's frame is at joint 4; 0.2 m along its x is the middle of the last link
    expect = 0.4 * np.array([np.cos(c[:3]).sum(), np.sin(c[:3]).sum()]) + 0.2 * np.array([np.cos(c[3]), np.sin(c[3])])
    assert np.allclose(r.fk(q), expect, atol=1e-12)


def _broken(tmp_path, toml: str, urdf_edit=None) -> Path:
    text = (EXAMPLES / "planar4r.urdf").read_text()
    if urdf_edit:
        text = urdf_edit(text)
    (tmp_path / "arm.urdf").write_text(text)
    f = tmp_path / "arm.toml"
    f.write_text(toml)
    return f


BROKEN = {
    "urdf path": ('urdf = "missing.urdf"\n', None, "no such file"),
    "unknown link": ('urdf = "arm.urdf"\ntask_dim = 2\n[task_frame]\nlink = "tool0"\n', None,
                     "'tool0' is not a link"),
    "unknown frozen joint": ('urdf = "arm.urdf"\ntask_dim = 2\n[frozen]\njoint9 = 0.0\n', None,
                             "has no joint 'joint9'"),
    "invalid inertia": ('urdf = "arm.urdf"\ntask_dim = 2\n',
                        lambda t: t.replace('ixx="0.0002"', 'ixx="0.5"', 1), "not physically valid"),
    "no inertial": ('urdf = "arm.urdf"\ntask_dim = 2\n',
                    lambda t: t.replace('  <link name="flange">\n    <inertial><origin xyz="0 0 0"/><mass value="0"/>'
                                        '<inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>\n',
                                        '  <link name="flange">\n'), "has no <inertial>"),
    "bad toml": ('urdf = "arm.urdf\n', None, "not valid TOML"),
    "unknown key": ('urdf = "arm.urdf"\ntaskdim = 2\n', None, "unknown key taskdim"),
    "not planar": ('urdf = "arm.urdf"\ntask_dim = 2\n',
                   lambda t: t.replace('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', 2).replace(
                       '<axis xyz="1 0 0"/>', '<axis xyz="0 0 1"/>', 1), "moves along z"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_robot_files_get_one_line_and_exit_2(tmp_path, case):
    toml, edit, words = BROKEN[case]
    f = _broken(tmp_path, toml, edit)
    with pytest.raises(InputError, match=words.replace("(", r"\(").replace(")", r"\)")):
        load_robot_file(f)
    # the first case as the console script (the process's exit code and stderr), the others through the
    # same main() in this process, as wide as the script's terminal (conftest.labkit_wide)
    r = (run if case == sorted(BROKEN)[0] else labkit_wide)("robots", "--robot-file", str(f))
    assert r.returncode == 2 and words in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) <= 3


def test_disagreeing_plants_are_refused(tmp_path):
    """A model whose M(q) is 0.1 % off PyBullet's (a stand-in for a URDF the two read differently)
    is refused by the agreement check, which names the configuration and the size of the gap."""
    from labkit.model import robotfile

    r = load_robot_file(EXAMPLE)
    orig = r.M

    class Off:
        def __getattr__(self, k):
            return getattr(r, k)

        def M(self, q):
            return orig(q) * 1.001

    with pytest.raises(InputError, match="disagree on"):
        robotfile.check_agreement(Off(), "test")


def test_inertia_rule():
    assert inertia_problem(0.1, 0.1, 0.1, 0, 0, 0) is None
    assert "triangle" in inertia_problem(0.1, 0.1, 0.3, 0, 0, 0)
    assert "not all ≥ 0" in inertia_problem(0.1, 0.1, 0.1, 0.2, 0, 0)


def test_example_in_robots_plan_execute_show(tmp_path):
    r = inproc("robots", "--robot-file", str(EXAMPLE), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)[0]
    assert d["name"] == "planar4r" and d["n"] == 4
    r = inproc("plan", "--robot-file", str(EXAMPLE), "--task-file", str(TASK), "--json", "--ds", "0.002", "--topp-grid", "400")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)
    assert p["robot"] == "planar4r" and p["tf"] > 0 and p["max_tau_ratio"] <= 1.01  # of the imposed 0.95·τ_max
    r = inproc("execute", "--robot-file", str(EXAMPLE), "--task-file", str(TASK), "--json", "--ds", "0.002",
            "--topp-grid", "400")
    assert r.returncode == 0, r.stderr
    e = json.loads(r.stdout)
    assert e["robot"] == "planar4r" and e["tf"] == pytest.approx(p["tf"]) and e["mean_error"] < 1e-3
    r = inproc("show", "--robot-file", str(EXAMPLE), "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "planar4r.png").is_file()
    # the figures of a task file named after its robot do not repeat the robot's name
    r = inproc("plan", "--robot-file", str(EXAMPLE), "--task-file", str(TASK), "--ds", "0.002", "--topp-grid", "400",
            "--out", str(tmp_path / "plan"), "--figures", "phase")
    assert r.returncode == 0, r.stderr
    (fig,) = [f.name for f in (tmp_path / "plan").iterdir()]
    assert fig.startswith("planar4r_line_acc") and fig.endswith("_phase.png"), fig


def test_example_tracks_in_the_ch3_loop():
    """The Ch. 3 controllers on the example robot: MBPD along a short line from its home."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.tasks import TrackTask, get

    rob = load_robot_file(EXAMPLE)
    base = get("planar3r-hs", "short")
    x0 = rob.fk(rob.home)
    # a task is data: the path as a task file's [path], the timing law as its [timing]
    task = TrackTask(name="line", robot="planar4r", chapter=3, title="example",
                     spec={"type": "line", "p0": x0.tolist(), "p1": (x0 + np.array([0.2, -0.2])).tolist()},
                     q0=tuple(rob.home), timing={"law": "bang-bang", "a_max": 2.0},
                     controller=dict(base.controller), method=dict(base.method))
    run_ = simulate(rob, task, "mbpd", plant="pybullet", tf=0.2)
    assert run_.status in ("ok",) or run_.status.startswith("warning")
    assert np.max(np.linalg.norm(run_.x - run_.x_d, axis=1)) < 0.01


def test_a_robot_file_of_the_lwr_urdf_is_the_builtin_lwr(tmp_path):
    """The built-in LWR's URDF through a robot file (joint 7 frozen at 0, task frame the flange,
    the thesis' limits from the URDF): the same model as labkit's registered lwr4, and a task offset
    along the flange's z moves the task point along its z axis."""
    from labkit.model.data import URDF_DIR
    from labkit.model.robot import load

    (tmp_path / "lwr.toml").write_text(f'urdf = "{URDF_DIR / "lwr4.urdf"}"\nhome = [-1.12, 1.80, -0.55, 1.71, 2.43, 0.29]\n'
                                       '[frozen]\njoint7 = 0.0\n')
    mine, ref = load_robot_file(tmp_path / "lwr.toml"), load("lwr4")
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = rng.uniform(-2, 2, 6)
        assert np.allclose(mine.M(q), ref.M(q), atol=1e-12) and np.allclose(mine.fk(q), ref.fk(q), atol=1e-12)
    assert np.allclose(mine.tau_max, ref.tau_max) and np.allclose(mine.q_max, ref.q_max)
    (tmp_path / "lwr_tool.toml").write_text(f'urdf = "{URDF_DIR / "lwr4.urdf"}"\n[frozen]\njoint7 = 0.0\n'
                                            '[task_frame]\nlink = "flange"\noffset = [0.0, 0.0, 0.1]\n')
    tool = load_robot_file(tmp_path / "lwr_tool.toml")
    import pinocchio as pin

    q = np.array([0.3, -0.5, 0.2, 1.0, -0.4, 0.6])
    pin.framesForwardKinematics(ref.model, ref.data, q)
    R = ref.data.oMf[ref.frame_id].rotation
    assert np.allclose(tool.fk(q), ref.fk(q) + R @ [0.0, 0.0, 0.1], atol=1e-12)


# -- every command that takes a robot ------------------------------------------------------------
def _cli(capsys, *args):
    """(exit code, stdout, stderr with whitespace runs as single spaces: messages wrap at the terminal)."""
    code, out, err = run_main(capsys, *args)
    return code, out, " ".join(err.split())


def _uses(command: str, f, tmp_path) -> list:
    """``command`` run on robot file ``f`` (with a task of the example robot where it needs one)."""
    return {"robots": ["robots", "--robot-file", f],
            "show": ["show", "--robot-file", f, "--out", tmp_path / "show"],
            "plan": ["plan", "--robot-file", f, "--task-file", TASK, "--ds", "0.005", "--topp-grid", "200"],
            "execute": ["execute", "--robot-file", f, "--task-file", TASK, "--ds", "0.005", "--topp-grid", "200"],
            "track": ["track", "--robot-file", f, "--task-file", TRACK, "--tf", "0.05"]}[command]


COMMANDS = ("robots", "show", "plan", "execute", "track")


@pytest.mark.parametrize("case", ["urdf path", "unknown link", "unknown frozen joint", "invalid inertia"])
def test_a_broken_robot_file_is_one_line_and_exit_2_in_every_command(capsys, tmp_path, case):
    toml, edit, words = BROKEN[case]
    f = _broken(tmp_path, toml, edit)
    for command in COMMANDS:
        code, out, err = run_main(capsys, *_uses(command, f, tmp_path))
        assert code == 2 and out == "" and words in " ".join(err.split()), (command, err)
        assert len(err.strip().splitlines()) <= 3, (command, err)
    assert not (tmp_path / "show").exists() or not any((tmp_path / "show").iterdir())
    # the same robot file named by a task file: the message names the task file's key
    t = tmp_path / "t.toml"
    t.write_text(TRACK.read_text().replace('file = "planar4r.toml"', f'file = "{f.name}"'))
    code, out, err = _cli(capsys, "track", "--task-file", t, "--tf", "0.05")
    assert code == 2 and out == "" and f"{t}: [robot] file = {f}" in err and words in err, err


def _track_json(capsys, *args):
    code, out, err = run_main(capsys, "track", *args, "--json")
    assert code == 0, err
    return json.loads(out)


def test_example_tracks_from_its_task_file(capsys):
    """track on your own robot: the task file's [robot] file and --robot-file give the same run,
    which is the run of the Ch. 3 loop on a task built as data; the tip follows the line."""
    from labkit.ch3.loop import simulate
    from labkit.ch3.tasks import TrackTask

    a = _track_json(capsys, "--task-file", TRACK, "--method", "mbpd", "--tf", "0.5")
    b = _track_json(capsys, "--robot-file", EXAMPLE, "--task-file", TRACK, "--method", "mbpd", "--tf", "0.5")
    assert a["robot"] == b["robot"] == "planar4r" and a["task"] == "planar4r_track" and a["completed"]
    assert a["params"] == b["params"] and a["mean_tau_norm"] == pytest.approx(b["mean_tau_norm"], rel=1e-12)
    rob = load_robot_file(EXAMPLE)
    assert a["params"]["q0"] == pytest.approx(list(rob.home)) and a["start_offset"] < 1e-6
    task = TrackTask(name="line", robot="planar4r", chapter=3, title="example",
                     spec={"type": "line", "p0": [0.44898674, 1.37087698], "p1": [0.9, 0.5]}, q0=tuple(rob.home),
                     timing={"law": "bang-bang", "t_f": 2.0}, controller={"ts": 0.001, "kp": 10.0, "kd": 1.0},
                     method={"preview": 0.1, "damping": 10.0, "damping_next": 10.0})
    run_ = simulate(rob, task, "mbpd", plant="pybullet", tf=0.5)
    n = np.linalg.norm(run_.tau, axis=1)  # (1/t_f) ∫ ‖τ‖ dt by the trapezoid rule
    mean = float(np.sum((n[1:] + n[:-1]) / 2 * np.diff(run_.t)) / (run_.t[-1] - run_.t[0]))
    assert a["mean_tau_norm"] == pytest.approx(mean, rel=1e-9)
    assert a["max_task_error"] == pytest.approx(float(np.max(np.linalg.norm(run_.x - run_.x_d, axis=1))), rel=1e-9)
    assert a["max_task_error"] < 1e-3
    # every Ch. 3 method runs on it, the whole motion
    rows = _track_json(capsys, "--task-file", TRACK, "--method", "all", "--plant", "model")
    assert [r["method"] for r in rows] == ["mtn", "mtnd", "mbp", "mbpd"] and all(r["completed"] for r in rows)
    assert all(r["t_end"] == pytest.approx(2.0) for r in rows)


def test_track_robot_file_needs_a_task_file_and_not_robot(capsys):
    code, out, err = _cli(capsys, "track", "--robot-file", EXAMPLE, "--task", "long")
    assert code == 2 and "--task-file" in err and "built-in robots" in err
    code, out, err = _cli(capsys, "track", "--robot-file", EXAMPLE, "--robot", "lwr4", "--task-file", TRACK)
    assert code == 2 and "either --robot or --robot-file" in err
    # a 3-D path on the planar arm: the dimensions are checked against the robot file's
    code, out, err = _cli(capsys, "track", "--robot-file", EXAMPLE, "--task-file",
                          EXAMPLES.parent / "ch3_lwr4_circle.toml", "--tf", "0.05")
    assert code == 2 and "path's 3 coordinates" in err and "planar4r has 2" in err


def test_a_task_file_names_the_robot_file_for_plan(capsys, tmp_path):
    """[robot] file (relative to the task file) in a Ch. 2 file: the plan --robot-file makes."""
    shutil.copy(EXAMPLE, tmp_path / "mine.toml")
    shutil.copy(EXAMPLES / "planar4r.urdf", tmp_path / "planar4r.urdf")
    t = tmp_path / "line.toml"
    t.write_text('[robot]\nfile = "mine.toml"\n' + TASK.read_text())
    code, out, err = run_main(capsys, "plan", "--task-file", t, "--ds", "0.005", "--topp-grid", "200", "--json")
    assert code == 0, err
    a = json.loads(out)
    code, out, err = run_main(capsys, "plan", "--robot-file", EXAMPLE, "--task-file", TASK, "--ds", "0.005",
                              "--topp-grid", "200", "--json")
    b = json.loads(out)
    assert a["robot"] == b["robot"] == "planar4r"
    assert a["tf"] == pytest.approx(b["tf"], rel=1e-12) and a["q0"] == pytest.approx(b["q0"])
    # a sweep's workers read the robot from the file the task file names (not a registry name)
    from labkit.cli.plan import plan_request
    from labkit.study.problem import Problem

    kwargs, _ = plan_request(task_file=t, ds=0.005, topp_grid=200)
    problem = Problem.from_plan_kwargs(kwargs)
    assert Path(problem.robot_file) == (tmp_path / "mine.toml").resolve() and problem.load_robot().dof == 4
    for bad, words in (('[robot]\nfile = "mine.toml"\nname = "planar3r"\n', "not both"),
                       ('[robot]\nfile = "nope.toml"\n', "no such file")):
        t.write_text(bad + TASK.read_text())
        code, out, err = _cli(capsys, "plan", "--task-file", t)
        assert code == 2 and f"{t}: [robot] file" in err and words in err, err
