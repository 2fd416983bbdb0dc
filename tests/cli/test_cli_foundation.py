"""The foundation commands as a user runs them: `labkit robots` and `labkit show`, as subprocesses of
the installed console script (so the exit codes and the absence of tracebacks are the real ones)."""
import json
import math

import numpy as np
import pytest
from PIL import Image

from conftest import labkit_subprocess as run

PI = math.pi

# the thesis' limits of the active joints (Tables A.1, B.1, Sec. 2.4), written out here
THESIS = {
    "planar3r": dict(n=3, m=2, tau=[20] * 3, qd=[10] * 3, q=None, frozen={}),
    "ur10": dict(n=5, m=3, tau=[330, 330, 150, 56, 56], qd=[2.10, 2.10, 3.14, 3.14, 3.14],
                 q=[2 * PI] * 5, frozen={"joint6": 0.0}),
    "lwr4": dict(n=6, m=3, tau=[176, 176, 100, 100, 100, 38], qd=[1.92, 1.92, 2.23, 2.23, 3.56, 3.21],
                 q=[2.97, 2.09, 2.97, 2.09, 2.97, 2.09], frozen={"joint7": 0.0}),
}


def test_robots_json_has_the_four_robots_with_thesis_limits():
    r = run("robots", "--json")
    assert r.returncode == 0, r.stderr
    rows = {d["name"]: d for d in json.loads(r.stdout)}
    assert list(rows) == ["planar3r", "planar3r-hs", "ur10", "lwr4", "lwr4-rotor"]
    for d in rows.values():
        assert {"name", "n", "m", "tau_max", "qd_max", "q_min", "q_max", "frozen"} <= set(d)
        assert len(d["tau_max"]) == len(d["qd_max"]) == len(d["q_min"]) == len(d["q_max"]) == d["n"]
    for name, t in THESIS.items():
        d = rows[name]
        assert (d["n"], d["m"], d["frozen"]) == (t["n"], t["m"], t["frozen"])
        assert np.allclose(d["tau_max"], t["tau"], rtol=0, atol=1e-12)
        assert np.allclose(d["qd_max"], t["qd"], rtol=0, atol=1e-12)
        if t["q"] is None:
            assert d["q_min"] == [None] * 3 and d["q_max"] == [None] * 3  # no position limits
        else:
            assert np.allclose(d["q_max"], t["q"], atol=1e-9) and np.allclose(d["q_min"], -np.array(t["q"]), atol=1e-9)
    assert rows["planar3r-hs"]["n"] == 3 and rows["planar3r-hs"]["limits_note"]


def test_robots_table():
    r = run("robots")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    for s in ("planar3r", "planar3r-hs", "ur10", "lwr4", "330", "176", "3.56", "joint6 = 0", "joint7 = 0",
              "Gaz et al. 2014", "Gaz et al. 2018", "not public"):
        assert s in out, s


def test_show_writes_a_png_and_will_not_overwrite(tmp_path):
    r = run("show", "lwr4", "--out", "tmp", "--width", "320", "--height", "240", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    png = tmp_path / "tmp" / "lwr4.png"
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.shape == (240, 320, 3) and img.min() < 80 and len(np.unique(img.reshape(-1, 3), axis=0)) > 20
    assert "lwr4.png" in r.stdout
    before = png.read_bytes()
    r = run("show", "lwr4", "--out", "tmp", "--q0", "0,0.5,0,-1,0,0.5", cwd=tmp_path)
    assert r.returncode == 2 and "--force" in r.stderr and png.read_bytes() == before
    r = run("show", "lwr4", "--out", "tmp", "--q0", "0,0.5,0,-1,0,0.5", "--force", "--width", "320",
            "--height", "240", cwd=tmp_path)
    assert r.returncode == 0 and png.read_bytes() != before


def test_show_json_says_what_it_wrote(tmp_path):
    import json

    r = run("show", "--robot", "planar3r", "--q0", "0.3,pi/4,-0.5", "--size", "64x48", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)  # stdout is the JSON only
    assert d["robot"] == "planar3r" and (d["width"], d["height"]) == (64, 48)
    assert np.allclose(d["q"], [0.3, np.pi / 4, -0.5]) and (tmp_path / d["file"]).is_file()
    with Image.open(tmp_path / d["file"]) as im:
        assert im.size == (64, 48)


def test_show_default_folder_is_the_current_one(tmp_path):
    r = run("show", "planar3r", "--q0", "0.3,pi/4,-0.5", "--width", "64", "--height", "48", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "planar3r.png").is_file()


def test_show_unknown_robot_lists_the_names(tmp_path):
    r = run("show", "kuka", cwd=tmp_path)
    assert r.returncode == 2
    for n in ("planar3r", "planar3r-hs", "ur10", "lwr4"):
        assert n in r.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("q,needle", [("1,2", "5 entries"), ("1,2,3,nan,4", "5 joint angles"),
                                      ("1,2,3,inf,4", "5 joint angles"), ("1,2,3,4,five", "5 joint angles")])
def test_show_bad_configuration_says_what_was_expected(tmp_path, q, needle):
    r = run("show", "ur10", "--q0", q, cwd=tmp_path)
    assert r.returncode == 2
    msg = " ".join(r.stderr.split())  # rich wraps long lines
    assert needle in msg and "--q0" in msg, msg
    assert not list(tmp_path.iterdir())


def test_show_in_process_via_main(tmp_path, capsys):
    from labkit.cli import main

    with pytest.raises(SystemExit) as e:
        main(["show", "ur10", "--q0", "0,0", "--out", str(tmp_path)])
    assert e.value.code == 2
    assert "5 entries" in " ".join(capsys.readouterr().err.split())


def test_show_takes_the_robot_as_every_command_does_and_refuses_two(tmp_path):
    """`labkit show --robot planar3r` (every command's option); the positional `labkit show planar3r` stays."""
    r = run("show", "planar3r", "--robot", "lwr4", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.strip() == "error: two robots given, planar3r and --robot lwr4: give one"
    r = run("show", cwd=tmp_path)
    assert r.returncode == 2 and "give --robot NAME" in r.stderr
