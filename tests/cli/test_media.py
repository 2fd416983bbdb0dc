"""The arm seen moving: --gif / --mp4 / --html on plan and execute, the animation's frames, the
camera and overlays of labkit.sim.render, and the executed-plan scenarios (quick variants). A test
about the files a command writes runs it in this process (conftest.labkit_inprocess); one about its refusals
(exit 2, stderr) runs the console script (:func:`run`)."""
import json
import math

import numpy as np
import pytest
from PIL import Image, ImageSequence

import _browser
from conftest import labkit_inprocess as inproc, labkit_subprocess, labkit_wide, quick_result
from labkit.errors import InputError
from labkit.model.robot import load
from labkit.sim import render
from labkit.sim.plant import PyBulletPlant

QUICK = ["--robot", "planar3r", "--task", "line", "--method", "pgv", "--ds", "0.005", "--topp-grid", "200"]


def run(*args, timeout=600, **kw):
    return labkit_subprocess(*args, timeout=timeout, **kw)


def _frames(path):
    im = Image.open(path)
    return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)], im


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    """One quick execute run with --gif and --html: (its JSON, the folder)."""
    out = tmp_path_factory.mktemp("executed")
    r = inproc("execute", *QUICK, "--out", str(out), "--gif", "--html", "--fps", "20", "--json", "--figures", "path")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout), out


def test_execute_gif_frames_move_and_count_matches_duration(executed):
    d, tmp_path = executed
    gif = tmp_path / "planar3r_line_pgv_delta5_executed.gif"
    assert str(gif) in d["figures"]
    frames, im = _frames(gif)
    duration = d["t_end"]
    assert len(frames) == math.ceil(duration * 20 - 1e-9) + 1
    # the arm moves: consecutive frames differ, and the first and last differ a lot
    diffs = [np.mean(np.abs(a.astype(int) - b.astype(int))) for a, b in zip(frames, frames[1:])]
    assert min(diffs) > 0
    assert np.mean(np.abs(frames[0].astype(int) - frames[-1].astype(int))) > np.mean(diffs)
    assert frames[0].shape == (360, 480, 3)


def test_execute_html_carries_the_runs_numbers_with_units(executed):
    import re

    d, out = executed
    text = (out / "planar3r_line_pgv_delta5_executed.html").read_text()
    data = json.loads(re.search(r'<script[^>]*id="labkit-data"[^>]*>(.*?)</script>', text, re.S).group(1))
    info = data["info"]
    assert info["t_f [s]"] == pytest.approx(d["tf"]) and info["mean error [mm]"] == pytest.approx(1000 * d["mean_error"])
    assert info["clipped at τ_max [% of samples]"] == pytest.approx(100 * d["clipped_fraction"])
    assert data["caption"].startswith("PGV on planar3r 'line' (1·τ_max) executed: computed-torque")


@pytest.mark.skipif(_browser.CHROMIUM is None, reason=_browser.SKIP_REASON)
def test_execute_html_replay_opens_in_headless_chromium(executed, tmp_path):
    """The replay `execute --html` wrote, opened as a student would: it draws every frame of the
    run (the page's own ready mark) and logs no console error or uncaught exception."""
    from labkit.sim import replay

    d, out = executed
    page = out / "planar3r_line_pgv_delta5_executed.html"
    assert str(page) in d["figures"]
    seen = _browser.inspect_page(page.as_uri(), tmp_path / "profile", tmp_path / "replay.png", width=1000,
                                 height=700, ready="document.body.dataset.labkitReady")
    assert seen["errors"] == [], seen["errors"]
    frames = min(replay.MAX_SAMPLES, math.ceil(d["t_end"] * replay.RATE) + 1)  # as labkit.sim.replay.record
    assert seen["ready"] == f"frames:{frames}", seen["ready"]
    assert Image.open(tmp_path / "replay.png").size == (1000, 700)


def test_plan_gif_and_html(tmp_path):
    r = inproc("plan", *QUICK, "--out", str(tmp_path), "--figures", "phase", "--gif", "--html", "--size", "320x240")
    assert r.returncode == 0, r.stderr
    gif, html = tmp_path / "planar3r_line_pgv_delta5_planned.gif", tmp_path / "planar3r_line_pgv_delta5_planned.html"
    frames, _ = _frames(gif)
    assert frames[0].shape == (240, 320, 3) and len(frames) > 3
    text = html.read_text()
    assert 'id="labkit-data"' in text and "http://" not in text.split("<script")[0]
    import re

    data = json.loads(re.search(r'<script[^>]*id="labkit-data"[^>]*>(.*?)</script>', text, re.S).group(1))
    # plain letters, not mathtext; Table 2.1's line bounds torques only, so no q̇ share is claimed
    assert data["caption"].startswith("PGV δ = 5 on planar3r 'line' (planned): t_f = ")
    assert data["caption"].endswith("s, 1·τ_max") and "$" not in data["caption"]


@pytest.mark.skipif(not render.mp4_available(), reason="imageio-ffmpeg is not installed (pip install 'labkit[video]')")
def test_execute_mp4(tmp_path):
    r = inproc("execute", *QUICK, "--out", str(tmp_path), "--mp4", "--fps", "10", "--figures", "path")
    assert r.returncode == 0, r.stderr
    mp4 = tmp_path / "planar3r_line_pgv_delta5_executed.mp4"
    head = mp4.read_bytes()[:64]
    assert b"ftyp" in head and mp4.stat().st_size > 2000


def test_media_options_are_checked_before_the_run(tmp_path):
    for args, words in ((["--gif"], "--out"), (["--out", str(tmp_path), "--gif", "--size", "10x10"], "out of range"),
                        (["--out", str(tmp_path), "--gif", "--camera", "a,b"], "yaw,pitch"),
                        (["--out", str(tmp_path), "--gif", "--fps", "0"], "--fps"),
                        (["--out", str(tmp_path), "--gif", "--speed", "1000"], "--speed"),
                        # an animation's option without an animation was ignored (--fps nan ran): refused
                        (["--fps", "nan"], "--fps shapes the animation: add --gif or --mp4"),
                        (["--out", str(tmp_path), "--html", "--size", "1x1", "--camera", "x"],
                         "--size, --camera shape the animation: add --gif or --mp4, or drop them")):
        # the first as the console script (the process's exit code and stderr), the others through the
        # same main() in this process, as wide as the script's terminal (conftest.labkit_wide)
        r = (run if args == ["--gif"] else labkit_wide)("plan", *QUICK, *args)
        assert r.returncode == 2 and words in r.stderr, (args, r.stderr)


def test_frame_times_and_camera_helpers():
    t = render.frame_times(0.5, 25)
    assert len(t) == 14 and t[0] == 0 and t[-1] == 0.5 and np.all(np.diff(t) > 0)
    assert len(render.frame_times(0.48, 25)) == 13
    with pytest.raises(InputError, match="--fps"):
        render.frame_times(1.0, 0.5)
    cam = render.orbit_camera([1, 0, 0], yaw=90, pitch=0, distance=2)
    assert np.allclose(cam["eye"], [1, 2, 0], atol=1e-12)
    assert np.allclose(render.camera_angles(cam), (90, 0, 2))
    top = render.orbit_camera([0, 0, 0], yaw=-90, pitch=90, distance=3)
    assert np.allclose(top["up"], [0, 1, 0], atol=1e-12)
    assert np.allclose(render.camera_angles(top)[:2], (-90, 90))


def test_projection_puts_the_task_point_on_the_rendered_arm():
    """A world point projected with the camera's own matrices lands where the renderer drew it: the
    flange sphere of the LWR (dark pixels around the projected task point), and the depth test
    sees it in front (visible)."""
    r = load("lwr4")
    with PyBulletPlant(r) as pl:
        fr = render.render(pl, r.home, 320, 240, frame=True)
        cam = render.fit_camera(pl, [r.home])
    eye, target = np.asarray(cam["eye"]), np.asarray(cam["target"])
    x = r.task_point(r.home)
    towards = (eye - x) / np.linalg.norm(eye - x)
    uv, vis = fr.project([x, x + 0.06 * towards])  # the flange sphere's centre, and a point in front of it
    u, v = int(uv[0, 0]), int(uv[0, 1])
    patch = fr.rgb[v - 2:v + 3, u - 2:u + 3].astype(int)
    assert patch.mean() < 120  # the flange sphere is dark grey; the floor is light
    assert not vis[0] and vis[1]  # the centre is inside the sphere (hidden), the point before it is seen
    _, vis2 = fr.project([eye + (eye - target)])  # behind the camera
    assert not vis2[0]


def test_show_camera_and_size(tmp_path):
    r = inproc("show", "lwr4", "--out", str(tmp_path), "--camera", "30,20,2.5", "--size", "400x300")
    assert r.returncode == 0, r.stderr
    img = Image.open(tmp_path / "lwr4.png")
    assert img.size == (400, 300)
    assert "--camera 30,20,2.50" in r.stdout
    bad = run("show", "lwr4", "--out", str(tmp_path / "b"), "--camera", "30,100")
    assert bad.returncode == 2 and "pitch" in bad.stderr


def test_table_2_8_quick_has_seven_rows(reproduce_quick):
    d = quick_result(reproduce_quick, "table-2.8")  # the suite's one reproduce all --quick
    fit = [row for row in d["rows"] if row.get("task") == "line-fit on lwr4-rotor"]
    rows = [row for row in d["rows"] if row not in fit]
    # the reconstructed line (Tables 2.6/2.7): calibrated on Table 2.7's three line t_f, shown, never
    # counted; Table 2.8's t_f column held out on it, planned only
    assert [row["method"] for row in fit if "fitted" in row] == ["PGV", "WPV", "ACC"]
    held = [row for row in fit if "fitted" not in row]
    assert [row["tau_percent"] for row in held] == [35, 45, 55, 65, 75, 85, 95]
    assert all("mean_error" not in row for row in held)
    assert [row["tf"] for row in held] == sorted((row["tf"] for row in held), reverse=True)
    assert any("held out there" in n for n in d["notes"])
    assert [row["tau_percent"] for row in rows] == [35, 45, 55, 65, 75, 85, 95]
    for row in rows:
        assert {"tau_percent", "tf", "mean_error", "thesis_tf", "thesis_mean_error"} <= set(row)
        assert row["mean_error"] > 0
    tfs = [row["tf"] for row in rows]
    assert all(b <= a + 1e-9 for a, b in zip(tfs, tfs[1:]))  # a looser torque bound never slows TOPP
    assert [row["thesis_tf"] for row in rows] == [0.556, 0.530, 0.518, 0.510, 0.505, 0.501, 0.496]
    assert any("not from a real robot" in n for n in d["notes"])
    # labkit's own lwr4 t_f stand beside the reconstructed line's, not counted; the executed errors count
    from labkit.report import compare

    assert all(row["beside"] == ["tf"] for row in rows)
    roles = {(p["label"].split()[-1], p["role"]) for p in compare.pairs(d)}
    assert roles == {("tf", "calibration target"), ("tf", "held out"), ("tf", "variant"), ("mean_error", "compared")}


def test_track_gif_and_html(tmp_path):
    r = inproc("track", "--robot", "planar3r-hs", "--task", "short", "--method", "mbpd", "--plant", "model",
            "--tf", "0.3", "--out", str(tmp_path), "--gif", "--html", "--fps", "20", "--size", "320x240")
    assert r.returncode == 0, r.stderr
    frames, _ = _frames(tmp_path / "planar3r-hs_short_mbpd_tracked.gif")
    assert len(frames) == math.ceil(0.3 * 20 - 1e-9) + 1 and frames[0].shape == (240, 320, 3)
    assert np.mean(np.abs(frames[0].astype(int) - frames[-1].astype(int))) > 0
    assert (tmp_path / "planar3r-hs_short_mbpd_tracked.html").is_file()


def test_a_stopped_execution_says_so_in_its_caption(tmp_path):
    """The frames end where the run stopped (a joint reached its range): the caption drawn on them
    says so, not only the error up to there."""
    import re

    p = inproc("execute", "--robot", "lwr4", "--task", "line", "--tau-scale", "0.95", "--qd-scale", "0.95",
            "--out", str(tmp_path), "--html")
    assert p.returncode == 1 and "stopped at t =" in p.stderr
    page = next(tmp_path.glob("*_executed.html"))
    data = json.loads(re.search(r'<script[^>]*id="labkit-data"[^>]*>(.*?)</script>', page.read_text(), re.S).group(1))
    assert re.search(r"; stopped at t = [\d.]+ s: joint 5 reached its range", data["caption"]), data["caption"]
    assert "metrics on" not in data["caption"]
