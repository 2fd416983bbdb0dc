"""``labkit track --task-file``: the Ch. 3 tables of the task file ([timing], [controller],
[method] with per-method tables), a far start refused as ``plan`` refuses it, and every mistake
in a file named by its key (exit 2, one line, no traceback)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import run_main
from labkit.ch3 import tasks as TT
from labkit.model.robot import load
from labkit.paths import dump_task_file, load_task_file

LWR_Q0 = list(TT.Q0_LWR)


def run_cli(capsys, *args):
    """(exit code, stdout, stderr with its whitespace runs as single spaces: messages wrap at the terminal)."""
    code, out, err = run_main(capsys, *args)
    return code, out, " ".join(err.split())


def lwr_line_file(tmp_path, name="t.toml", **tables):
    """The registered LWR line written as a task file, with tables replaced by ``tables`` (written
    as given, so a test can write a wrong file: dump_task_file would refuse it)."""
    tk = TT.get("lwr4", "line")
    data = {"robot": {"name": "lwr4", "q0": LWR_Q0}, "path": dict(tk.spec), "timing": dict(tk.timing),
            "controller": dict(tk.controller), "method": {"name": "mbpd", **tk.method}}
    data.update(tables)

    def toml(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(toml(x) for x in v) + "]"
        return repr(float(v))

    lines = []
    for table, values in data.items():
        lines.append(f"[{table}]")
        lines += [f"{k} = {toml(v)}" for k, v in values.items() if not isinstance(v, dict)]
        for sub, vals in ((k, v) for k, v in values.items() if isinstance(v, dict)):
            lines += [f"[{table}.{sub}]"] + [f"{k} = {toml(x)}" for k, x in vals.items()]
    f = tmp_path / name
    f.write_text("\n".join(lines) + "\n")
    return f


def test_dump_task_file_writes_what_load_reads(tmp_path):
    tk = TT.get("ur10", "half-circle")
    f = dump_task_file(tmp_path / "u.toml", tk.spec, robot={"name": "ur10", "q0": list(tk.q0)}, timing=tk.timing,
                       controller=tk.controller, method={"name": "mbp", **tk.method})
    t = load_task_file(f)
    assert t.timing == tk.timing and t.controller == tk.controller and t.method["mtnd"] == {"damping": 10.0}
    assert TT.from_task_file(t, load("ur10")).method == tk.method


def test_a_file_with_the_registered_data_gives_the_registered_run(capsys, tmp_path):
    f = lwr_line_file(tmp_path)
    assert load_task_file(f).chapters() == [3]
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.5", "--json")
    assert code == 0, err
    a = json.loads(out)
    code, out, err = run_cli(capsys, "track", "--robot", "lwr4", "--task", "line", "--method", "mbpd",
                             "--plant", "model", "--tf", "0.5", "--json")
    b = json.loads(out)
    assert a["task"] == "t" and a["method"] == "mbpd" and a["params"] == b["params"]
    assert a["mean_tau_norm"] == pytest.approx(b["mean_tau_norm"], rel=1e-12)


def test_per_method_tables_and_defaults(capsys, tmp_path):
    # [method] damping = 2 for every damped method, [method.mtnd] damping = 7 for MTND only;
    # no [controller]: T_s = 0.01, Kp = 300, Kd = 50; no preview: T = T_s
    f = lwr_line_file(tmp_path, controller={}, method={"damping": 2.0, "mtnd": {"damping": 7.0}})
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.05",
                             "--method", "all", "--json")
    assert code == 0, err
    p = {r["method"]: r["params"] for r in json.loads(out)}
    assert p["mtnd"]["D"] == [7.0] * 6 and p["mbpd"]["D"] == p["mbpd"]["D_next"] == [2.0] * 6
    assert p["mbp"]["preview"] == p["mbpd"]["preview"] == 0.01
    assert p["mtn"]["ts"] == 0.01 and p["mtn"]["Kp"] == [300.0] * 3 and p["mtn"]["Kd"] == [50.0] * 3
    # an option overrides the file, for every method that has the parameter
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.05",
                             "--method", "all", "--damping", "3", "--json")
    p = {r["method"]: r["params"] for r in json.loads(out)}
    assert p["mtnd"]["D"] == p["mbpd"]["D"] == [3.0] * 6


@pytest.mark.parametrize("timing, tf", [
    ({"law": "trapezoid", "v_max": 0.2, "a_max": 0.2}, 3.5),
    ({"law": "trapezoid", "v_max": 0.2, "t_f": 3.5}, 3.5),
    ({"law": "trapezoid", "a_max": 0.2, "t_f": 3.5}, 3.5),
    ({"law": "bang-bang", "t_f": 4.0}, 4.0),
    ({"law": "bang-bang", "a_max": 0.125}, 4.0),  # t_f = 2√(l/a) = 2√(0.5/0.125)
])
def test_the_timing_law_from_two_of_its_numbers(capsys, tmp_path, timing, tf):
    f = lwr_line_file(tmp_path, timing=timing)
    tk = TT.from_task_file(load_task_file(f), load("lwr4"))
    assert tk.tf == pytest.approx(tf, rel=1e-12)
    # the law ends at the path's end at rest: σ(t_f) = l, σ̇(t_f) = 0
    x, xd, _ = tk.desired([tk.tf])
    assert np.allclose(x[0], tk.path().x(1.0), atol=1e-12) and np.allclose(xd[0], 0.0, atol=1e-12)


def test_a_far_start_is_refused_as_plan_refuses_it(capsys, tmp_path):
    far = list(np.array(LWR_Q0) + [0.3, 0, 0, 0, 0, 0])
    f = lwr_line_file(tmp_path, robot={"name": "lwr4", "q0": far})
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.05")
    assert code == 2 and out == "" and "Traceback" not in err
    assert f"{f}: [robot] q0: f(q0) = " in err and "from the path start x(0)" in err
    assert "use --shift-path (translate the path to start at f(q0)), or give a q0 whose f(q0) is on x(0)" in err
    # --shift-path moves the path onto f(q0): it runs, from its own start
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.05",
                             "--shift-path", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["start_offset"] < 1e-12 and d["params"]["q0"] == pytest.approx(far)
    # the same for --q0 on a registered task (issue 9: ran with a 2.3 m task error before)
    code, out, err = run_cli(capsys, "track", "--robot", "lwr4", "--task", "line", "--q0",
                             ",".join(str(v) for v in far), "--tf", "0.05")
    assert code == 2 and "--q0: f(q0) = " in err and "--shift-path" in err


@pytest.mark.parametrize("tables, words", [
    ({"timing": {}}, "t.toml: [timing]: expected a [timing] table for labkit track"),
    ({"timing": {"law": "bang-bang", "v_max": 0.2}}, "t.toml: [timing] v_max = 0.2: expected no v_max for a bang-bang law"),
    ({"timing": {"law": "trapezoid", "v_max": 0.2}}, "exactly two of v_max, a_max, t_f"),
    ({"timing": {"law": "trapezoid", "v_max": 0.2, "t_f": 1.0}}, "t.toml: [timing] t_f = 1: expected a motion time in (2.5, 5] s"),
    ({"timing": {"law": "trapezoid", "a_max": 0.2, "t_f": 1.0}}, "expected a motion time ≥ 3.16228 s"),
    ({"timing": {"law": "linear", "a_max": 0.2}}, 't.toml: [timing] law = \'linear\': expected one of "trapezoid", "bang-bang"'),
    ({"timing": {"law": "trapezoid", "v_max": -1, "a_max": 1}}, "t.toml: [timing] v_max = -1: expected a number > 0 [m/s]"),
    ({"controller": {"ts": 0.0}}, "t.toml: [controller] ts = 0: expected a number > 0 [s]"),
    ({"controller": {"gain": 1.0}}, "t.toml: [controller] gain = 1: expected a key of [controller]; allowed: ts, kp, kd"),
    ({"method": {"name": "mbpd", "damping": -1.0}}, "t.toml: [method] damping = -1: expected a number ≥ 0"),
    ({"method": {"name": "mbpd", "gamma": 1.0}}, "t.toml: [method] gamma = 1: expected a parameter of a Ch. 3 method"),
    ({"method": {"name": "mbpd", "mtnd": {"preview": 0.1}}}, "t.toml: [method.mtnd] preview"),
    ({"method": {"name": "mbpd", "mpc": {"damping": 1.0}}}, "t.toml: [method.mpc]"),
    ({"method": {"name": "acc"}}, "[method] name = acc: expected one of mtn, mtnd, mbp, mbpd"),
    ({"method": {"name": "mbpd", "preview": 0.001}}, "t.toml: [method] preview = 0.001: expected a preview T ≥ the sample time T_s = 0.01 s"),
    ({"method": {"name": "mbp", "mbp": {"preview": 0.002}}}, "t.toml: [method.mbp] preview = 0.002: expected a preview T ≥ the sample time"),
    ({"method": {"name": 3}}, 't.toml: [method] name = 3: expected name = "<method>" in quotes (Ch. 2: "pgv", "wpv", "acc"; Ch. 3: "mtn", "mtnd", "mbp", "mbpd", "ambpd", "rollout")'),
])
def test_mistakes_in_a_file_are_named_by_their_key(capsys, tmp_path, tables, words):
    f = lwr_line_file(tmp_path, **tables)
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.05")
    assert code == 2 and out == "" and "Traceback" not in err
    assert words.replace("t.toml", str(f)) in err, err


def test_other_file_mistakes(capsys, tmp_path):
    f = lwr_line_file(tmp_path)
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--task", "line")
    assert code == 2 and "either --task or --task-file" in err
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--robot", "planar3r-hs")
    assert code == 2 and "path's 3 coordinates" in err
    code, out, err = run_cli(capsys, "track", "--task-file", str(tmp_path))
    assert code == 2 and "is a folder" in err
    code, out, err = run_cli(capsys, "track", "--task-file", str(tmp_path / "none.toml"))
    assert code == 2 and "no such file" in err
    for cmd in (["track"], ["plan"], ["sweep", "--axis", "delta=0:1:2"]):  # a file given to --task
        code, out, err = run_cli(capsys, *cmd, "--task", str(f))
        assert code == 2 and err.strip().endswith("a task file goes in --task-file, not in --task"), err


def test_tables_of_the_other_chapter_are_ignored_with_a_warning(capsys, tmp_path):
    f = lwr_line_file(tmp_path, limits={"tau_scale": 0.95})
    code, out, err = run_cli(capsys, "track", "--task-file", str(f), "--plant", "model", "--tf", "0.05", "--json")
    assert code == 0 and json.loads(out)["method"] == "mbpd"
    assert f"warning: {f}: [limits] is read by labkit plan (Ch. 2), not by track; ignored" in err


def test_options_a_method_does_not_have_are_warned_about(capsys):
    code, out, err = run_cli(capsys, "track", "--robot", "lwr4", "--task", "line", "--method", "mtn", "--preview",
                             "0.05", "--damping", "2", "--plant", "model", "--tf", "0.05", "--json")
    assert code == 0
    assert "warning: --preview applies to MBP and MBPD only; ignored with --method mtn" in err
    assert "warning: --damping applies to MTND and MBPD and A-MBPD only; ignored with --method mtn" in err
    code, out, err = run_cli(capsys, "track", "--robot", "lwr4", "--task", "line", "--method", "all", "--preview",
                             "0.05", "--plant", "model", "--tf", "0.05", "--json")
    assert code == 0 and "warning" not in err
