"""The class challenge (issue 22): a student's joint-path method in ``challenge.py``, run by the
grader on drawn paths, timed by TOPP, played on the PyBullet plant and ranked.

The baseline file scores 1 a path (its t_f is the baseline's, through the same pipeline); ``labkit
grade --challenge`` prints t_f per path and the total; the Gradescope autograder of a challenge
bundle ranks ACC (tuned, solutions/challenge.py) above the baseline and writes a valid
leaderboard; an infeasible method scores 0 on that path and says why in one line; a bad challenge
file is one line. The hostile submissions are in test_grading_attacks.py, the batch of 20 in
test_grading_batch.py."""
from __future__ import annotations

import contextlib
import json
import re
import types
import zipfile

import pytest

from _grading_support import ROOT, baseline_source, challenge_file, challenge_submission
from conftest import run_main
from labkit import grading
from labkit.grading import challenge as C

#: a method that leaves the joint ranges: the task's q' plus a strong null-space drift
DRIFT = '''import numpy as np

ORDER = 1


def joint_step(robot, s, q, qp, x, xp, xpp):
    J = robot.J(q)
    Jp = np.linalg.pinv(J)
    return Jp @ xp + 40.0 * (np.eye(robot.dof) - Jp @ J) @ np.ones(robot.dof)
'''


def _valid_leaderboard(board, n_paths):
    """Gradescope's leaderboard: a list of {name (str), value (a number: Gradescope sorts the
    column; an infeasible or ungraded t_f is challenge.NO_TF, last in ascending order), order}."""
    assert isinstance(board, list) and len(board) == 2 + n_paths
    for e in board:
        assert set(e) <= {"name", "value", "order"} and isinstance(e["name"], str)
        assert isinstance(e["value"], (int, float)) and not isinstance(e["value"], bool), e
        assert e.get("order", "desc") in ("asc", "desc")
    assert [e["name"] for e in board[:2]] == ["Score", "Total t_f [s]"]
    return {e["name"]: e["value"] for e in board}


def test_the_baseline_file_scores_the_baseline_on_every_path(tmp_path):
    """exercises/challenge.py as handed out is the baseline (PGV at δ = 0): every path feasible, each
    t_f the baseline's (the PGV record at δ = 0 through the same pipeline), score 1 a path."""
    cfg = challenge_file(tmp_path)
    sub = challenge_submission(tmp_path, "student", baseline_source())
    rep = grading.grade(str(sub), challenge=str(cfg), inputs="hidden", seed="baseline-test", keep_runs=True)
    assert [r.passed for r in rep.results] == [True, True] and rep.score == 2
    for case, base, run in rep.runs:
        assert run.feasible and run.tf == pytest.approx(base.tf, rel=1e-6), case.label
    board = _valid_leaderboard(rep.to_gradescope()["leaderboard"], 2)
    assert board["Score"] == pytest.approx(2.0, abs=1e-3)
    assert board["Total t_f [s]"] == pytest.approx(sum(b.tf for _, b, _ in rep.runs), abs=1e-3)


def test_a_batch_hands_every_submission_the_baselines_it_made_once(tmp_path, monkeypatch):
    """A batch draws the class seed's paths and baseline runs once (challenge.planned_data, in
    batch.run); a submission's grading takes them only when they are of its own challenge file
    and seed, and draws its own otherwise."""
    from dataclasses import asdict

    import numpy as np

    cfg = challenge_file(tmp_path, paths=1)
    config = C.load_config(cfg)
    case = C.draw(config, 0, np.random.default_rng(0))
    planned = {"config": config.digest, "base": "hidden:class",
               "cases": [{**asdict(case), "q0": list(case.q0), "baseline_tf": 1.0}]}
    drawn: list = []
    monkeypatch.setattr(C, "cases", lambda *a, **k: drawn.append(a[1]) or [(case, C.Run(True, 2.0))])
    sub = challenge_submission(tmp_path, "stub", "def joint_step(robot, s, q, qp, x, xp, xpp):\n    raise NotImplementedError\n")
    rep = grading.grade(str(sub), challenge=str(cfg), inputs="hidden", seed="class", planned=planned)
    assert drawn == [] and [r.check.title for r in rep.results] == [case.label]
    grading.grade(str(sub), challenge=str(cfg), inputs="hidden", seed="other", planned=planned)
    assert drawn == ["hidden:other"]  # another seed's paths are drawn again


def test_cli_prints_tf_per_practice_path_and_the_total(tmp_path, capsys, monkeypatch):
    """... and with --out, results.json goes there beside the figures, not into the current folder."""
    cfg = challenge_file(tmp_path)
    sub = challenge_submission(tmp_path, "student", baseline_source())
    monkeypatch.chdir(tmp_path)
    code, out, err = run_main(capsys, "grade", "--challenge", "--challenge-file", cfg, "--impl", sub, "--inputs",
                              "practice", "--out", tmp_path / "figs")
    assert code == 0, err
    lines = out.splitlines()
    assert sum(ln.startswith("path ") and "t_f = " in ln and "baseline" in ln for ln in lines) == 2
    # the plant's error beside the bound it is held to (a student read 73 mm on a 12 cm circle as a slip)
    assert " ".join(out.split()).count(" mm allowed)") == 2, out
    text = " ".join(out.split())
    assert "Total: t_f " in text and "over 2 paths; score 2.000" in text, out
    d = json.loads((tmp_path / "figs" / "results.json").read_text())
    _valid_leaderboard(d["leaderboard"], 2)
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["challenge_path1.png", "challenge_path2.png",
                                                                     "results.json"]
    assert not (tmp_path / "results.json").exists()
    # the practice paths are the same on every run: the same words, the same numbers
    code, out2, _ = run_main(capsys, "grade", "--challenge", "--challenge-file", cfg, "--impl", sub, "--inputs",
                             "practice", "--no-results")
    assert [ln for ln in out2.splitlines() if ln.startswith("path ")] == [ln for ln in lines if ln.startswith("path ")]


def test_an_infeasible_method_scores_0_on_the_path_with_the_reason(tmp_path):
    cfg = challenge_file(tmp_path)
    sub = challenge_submission(tmp_path, "drift", DRIFT)
    rep = grading.grade(str(sub), challenge=str(cfg), inputs="hidden", seed="drift")
    assert rep.score == 0 and all(not r.passed for r in rep.results)
    for r in rep.results:
        assert r.output.startswith("infeasible, scores 0: ") and "\n" not in r.output
        assert "leaves the joint ranges: joint" in r.output, r.output
    assert [e["value"] for e in rep.leaderboard[1:]] == [None] * 3  # no t_f: none in the report
    board = _valid_leaderboard(rep.to_gradescope()["leaderboard"], 2)
    assert board["Score"] == 0 and board["t_f path 1 [s]"] == board["Total t_f [s]"] == C.NO_TF


def test_a_path_error_over_the_bound_never_reads_as_the_bound():
    """"the task point is 1.0 mm from x(s) (at most 1 mm)" was a failure: a distance just over the
    bound is printed with the digits that show it is over."""
    from labkit.ch2.challenge import short
    from labkit.ch2.plan import TRACKING_TOL
    from labkit.errors import WorkspaceError

    for over in (1e-9, 4e-8, 3e-6, 2e-5, 0.04):
        text = short(WorkspaceError("x", s=0.5, error=TRACKING_TOL * (1 + over), singular=False))
        mm = float(re.search(r"is ([0-9.]+) mm from x\(s\)", text).group(1))
        assert mm > 1000 * TRACKING_TOL and "(at most 1 mm)" in text, text


def test_a_stub_a_missing_file_and_a_broken_contract_say_what_to_do(tmp_path):
    cfg = challenge_file(tmp_path, paths=1)
    cases = {
        "stub": "ORDER = 1\n\ndef joint_step(robot, s, q, qp, x, xp, xpp):\n    raise NotImplementedError('write it')\n",
        "order": "ORDER = 3\n\ndef joint_step(robot, s, q, qp, x, xp, xpp):\n    return q\n",
        "shape": "ORDER = 1\n\ndef joint_step(robot, s, q, qp, x, xp, xpp):\n    return q[:2]\n",
        "second": "ORDER = 2\n\ndef joint_step(robot, s, q, qp, x, xp, xpp):\n    return 0 * q\n",
        # labkit's own error is a sentence, said as it is; another exception keeps its type's name
        "labkit": "from labkit.errors import InputError\nORDER = 1\n\ndef joint_step(robot, s, q, qp, x, xp, xpp):"
                  "\n    raise InputError('delta must be positive')\n",
        "python": "ORDER = 1\n\ndef joint_step(robot, s, q, qp, x, xp, xpp):\n    raise ValueError('bad q')\n",
    }
    want = {"stub": "not implemented yet", "order": "set ORDER = 1", "shape": "shape (6,)",
            "second": "ORDER = 2 needs a function initial_velocity", "labkit": "your joint path: delta must be positive",
            "python": "your joint path: ValueError: bad q"}
    # the seed's path and its baseline run drawn once, as a batch hands them to each submission
    # (challenge.planned_data; the drawing itself: the tests above): seven gradings, one baseline run
    ref = grading.make_context("hidden", seed="s").ref
    planned = C.planned_data(C.load_config(cfg), "hidden:s", ref)
    for name, src in cases.items():
        sub = challenge_submission(tmp_path, name, src)
        (r,) = grading.grade(str(sub), challenge=str(cfg), inputs="hidden", seed="s", planned=planned).results
        assert not r.passed and want[name] in r.output, (name, r.output)
    only_steps = tmp_path / "only_steps"
    only_steps.mkdir()
    (only_steps / "ex01_pinv.py").write_text((ROOT / "solutions" / "ex01_pinv.py").read_text())
    (r,) = grading.grade(str(only_steps), challenge=str(cfg), inputs="hidden", seed="s", planned=planned).results
    assert "there is no challenge.py in the submission" in r.output


def test_a_challenge_bundle_carries_the_challenge_file(tmp_path, monkeypatch):
    """The bundle (labkit release --autograder --challenge) carries the challenge file and names it
    in its config; tests/grading/test_grading_autograder.py runs such a bundle as Gradescope does
    (ACC tuned above the baseline, the leaderboard valid and the grader's)."""
    from labkit.grading import release

    @contextlib.contextmanager
    def fake_wheel():  # the wheel's build is test_grading_autograder.py's; the bundle's layout is ours
        p = tmp_path / "labkit-0-py3-none-any.whl"
        p.write_bytes(b"")
        yield p

    monkeypatch.setattr(release, "built_wheel", fake_wheel)
    zpath = tmp_path / "challenge.zip"
    summary = release.autograder(zpath, challenge=True)
    assert summary["challenge"]
    with zipfile.ZipFile(zpath) as z:
        config = json.loads(z.read("labkit-autograder.json"))
        assert config["challenge"] == "challenge.toml"
        assert z.read("challenge.toml").decode() == C.DEFAULT_FILE.read_text()


def test_a_bad_challenge_file_is_one_line(tmp_path, capsys):
    good = challenge_file(tmp_path).read_text()
    bad = {"paths_per_run = 2": "paths_per_run = 0", 'robot = "lwr4"': 'robot = "lwr9"',
           'shape = "line"': 'shape = "spiral"', "ds = 0.004": 'ds = "fine"'}
    for old, new in bad.items():
        p = tmp_path / "bad.toml"
        p.write_text(good.replace(old, new, 1))
        code, out, err = run_main(capsys, "grade", "--challenge", "--challenge-file", p, "--no-results")
        assert code == 2 and "Traceback" not in err and "bad.toml" in err, (new, err)
    code, _, err = run_main(capsys, "grade", "--out", tmp_path / "x")
    assert code == 2 and "--out goes with --challenge" in " ".join(err.split())
    code, _, err = run_main(capsys, "grade", "--challenge", "--step", "ex01")
    assert code == 2 and "exclude each other" in err


def test_the_default_challenge_file_loads_and_draws_the_same_paths_for_the_same_seed():
    cfg = C.load_config()
    a = [C.draw(cfg, k, C._rng("hidden:x", k, 0)) for k in range(cfg.paths_per_run)]
    b = [C.draw(cfg, k, C._rng("hidden:x", k, 0)) for k in range(cfg.paths_per_run)]
    c = [C.draw(cfg, k, C._rng("hidden:y", k, 0)) for k in range(cfg.paths_per_run)]
    assert a == b and a != c
    assert {x.robot for x in a} == {f["robot"] for f in cfg.families}


def test_an_empty_upload_to_a_challenge_bundle_gets_0_a_path_and_a_leaderboard_entry(tmp_path):
    from labkit.grading import autograder

    root = tmp_path / "autograder"
    for d in ("source", "results", "submission"):
        (root / d).mkdir(parents=True)
    (root / "source" / "labkit-autograder.json").write_text(json.dumps({"challenge": "challenge.toml", "salt": "s"}))
    challenge_file(root / "source")
    assert autograder.main(["--root", str(root)]) == 0
    d = json.loads((root / "results" / "results.json").read_text())
    assert d["score"] == 0 and d["max_score"] == 2 and len(d["tests"]) == 2
    assert all("no step files" in t["output"] and "challenge.py" in t["output"] for t in d["tests"])
    board = _valid_leaderboard(d["leaderboard"], 2)
    assert board["Score"] == 0 and board["Total t_f [s]"] == C.NO_TF


#: a method that answers with what the child imported besides numpy and the robot model
IMPORTS = '''import sys

ORDER = 1


def joint_step(robot, s, q, qp, x, xp, xpp):
    heavy = sorted(m for m in sys.modules if m.split(".")[0] in ("toppra", "matplotlib", "numba")
                   or m.startswith(("scipy.integrate", "scipy.interpolate", "scipy.optimize")))
    raise RuntimeError("imported " + repr(heavy))
'''


def test_the_child_integrates_without_toppra_or_the_figures_and_sends_the_same_samples(tmp_path):
    """The child's driver imports numpy, the robot model and the integrator only (toppra alone took
    ~0.6 s a grading, importing matplotlib.pyplot), and its (s, q) are the JointPath's samples."""
    import numpy as np

    from labkit.ch2.challenge import ChallengeParams, joint_path, record
    from labkit.ch2.plan import joint_path_for
    from labkit.model.robot import load
    from labkit.paths.geometry import from_spec

    cfg = challenge_file(tmp_path, paths=1)
    sub = challenge_submission(tmp_path, "imports", IMPORTS)
    (r,) = grading.grade(str(sub), challenge=str(cfg), inputs="hidden", seed="imports").results
    assert r.output.endswith("your joint path: RuntimeError: imported [] at challenge.py:9 (joint_step)"), r.output
    module = types.ModuleType("challenge")
    exec(baseline_source(), module.__dict__)
    rob = load("lwr4")
    q0 = np.array([0.0, 0.6, 0.0, -1.3, 0.0, 0.6])
    x0 = rob.fk(q0)
    spec = {"type": "line", "p0": x0.tolist(), "p1": (x0 + [0.1, 0.05, 0.0]).tolist()}
    got = joint_path(module, rob, spec, q0, 0.004)
    jp = joint_path_for(types.SimpleNamespace(challenge=module), rob, from_spec(spec), q0, record(1),
                        ChallengeParams(), 0.004)
    assert np.array_equal(got["s"], jp.s) and np.array_equal(got["q"], jp.q)
