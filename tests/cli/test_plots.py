"""labkit.figures.ch2: every figure is written as a non-empty PNG of sensible size, the arm drawing
puts the task point where the robot's forward kinematics does, and bad input is refused."""
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from PIL import Image

from labkit.figures import ch2 as plots
from labkit.errors import InputError
from labkit.ch2.joint_path import JointPath
from labkit.model.robot import load
from labkit.ch2.topp import solve


@pytest.fixture(scope="module")
def planar_topp():
    r = load("planar3r")
    s = np.linspace(0, 1, 51)
    q = np.pi / 4 + np.outer(s, [0.8, -0.6, 0.5])
    jp = JointPath(s, q)
    return r, jp, solve(r, jp, grid=100, velocity_limits=True)


def _png_ok(path, min_w=300, min_h=200):
    assert path.exists() and path.stat().st_size > 5000
    with Image.open(path) as im:
        assert im.format == "PNG"
        w, h = im.size
        assert w >= min_w and h >= min_h
        # not a blank canvas: many distinct colours were drawn
        assert len(im.convert("RGB").getcolors(maxcolors=1 << 20)) > 20


def test_phase_plane_png(planar_topp, tmp_path):
    r, jp, res = planar_topp
    p = plots.save_phase_plane(res, tmp_path / "phase.png")
    _png_ok(p)


def test_phase_plane_draws_profile_and_both_mvcs(planar_topp):
    r, jp, res = planar_topp
    fig, ax = plt.subplots()
    plots.phase_plane(ax, res)
    labels = [ln.get_label() for ln in ax.get_lines()]
    plt.close(fig)
    assert any("MVC$_t$" in lab for lab in labels)
    assert any("MVC$_v$" in lab for lab in labels)
    assert any("t_f" in lab for lab in labels)


def test_normalized_png_vs_s_and_t(planar_topp, tmp_path):
    r, jp, res = planar_topp
    for against in ("s", "t"):
        _png_ok(plots.save_normalized(res, r, tmp_path / f"n_{against}.png", against=against))
    with pytest.raises(InputError):
        fig, (a, b) = plt.subplots(2)
        try:
            plots.normalized(a, b, res, r, against="x")
        finally:
            plt.close(fig)


def test_strobe_planar_and_spatial(planar_topp, tmp_path):
    r, jp, res = planar_topp
    _png_ok(plots.save_strobe(r, jp.q, tmp_path / "strobe.png", path_xyz=[r.fk(q) for q in jp.q]))
    u = load("ur10")
    qs = u.home + np.outer(np.linspace(0, 1, 20), [0.3, -0.2, 0.2, 0.1, 0.0])
    _png_ok(plots.save_strobe(u, qs, tmp_path / "strobe3d.png", path_xyz=[u.fk(q) for q in qs]))


def test_arm_polyline_ends_at_the_task_point():
    # the drawing's last point is the flange, independently computed by Robot.fk
    for name, q in (("planar3r", [0.3, 0.5, -0.4]), ("lwr4", [0.2, 0.4, -0.3, 1.0, 0.5, 0.2])):
        r = load(name)
        pts = plots.joint_points(r, q)
        assert np.allclose(pts[-1, : r.m], r.fk(q), atol=1e-12)
    # planar3r: the joints are 0.5 m apart (link length, Sec. 2.4)
    pts = plots.joint_points(load("planar3r"), [0.3, 0.5, -0.4])
    assert np.allclose(np.linalg.norm(np.diff(pts[1:, :2], axis=0), axis=1), 0.5)
    assert np.allclose(pts[1], 0.0)


def test_strobe_refuses_wrong_width():
    fig, ax = plt.subplots()
    try:
        with pytest.raises(InputError, match="3 columns"):
            plots.strobe(ax, load("planar3r"), np.zeros((4, 2)))
    finally:
        plt.close(fig)


def test_sweep_png_marks_failures(tmp_path):
    xs = np.linspace(0, 2, 9)
    tfs = [0.6, 0.55, 0.5, 0.52, None, None, 0.7, 0.8, None]
    p = plots.save_sweep(xs, tfs, tmp_path / "sweep.png", "γ", "Fig. 2.11 test")
    _png_ok(p)


def test_never_shows_a_window():
    assert plt.get_backend().lower() == "agg"


def test_phase_plane_mvc_v_is_drawn_above_the_profile(planar_topp):
    # on velocity-limited arcs ṡ* lies on MVC_v: MVC_v must be on top, in its own colour, dotted
    r, jp, _ = planar_topp
    res = solve(r, jp, grid=100, qd_scale=0.1)  # slow joints: the velocity bound binds
    fig, ax = plt.subplots()
    plots.phase_plane(ax, res)
    lines = {ln.get_label().split(" ")[0]: ln for ln in ax.get_lines()}
    plt.close(fig)
    v, prof, t = lines["MVC$_v$"], lines["optimal"], lines["MVC$_t$"]
    assert v.get_zorder() > prof.get_zorder() and v.get_zorder() > t.get_zorder()
    assert v.get_linestyle() == ":" and prof.get_linestyle() == "-"
    assert v.get_color() not in (prof.get_color(), t.get_color())
    assert prof.get_linewidth() < v.get_linewidth()
    # and the profile does ride MVC_v somewhere on this path (else the test shows nothing)
    assert np.any(np.isclose(res.sd[1:-1], res.mvc_v[1:-1], rtol=1e-6))


LONG = ("Normalized joint velocities and torques vs s, ACC on ur10 'line', Q_γ = exp(γ ln Q) "
        "(matrix, as in (2.17)), γ = 1 (cf. thesis Fig. 2.5/2.14)")


def test_normalized_long_title_wraps_and_legends_sit_outside_the_bounds(planar_topp, tmp_path):
    r, jp, res = planar_topp
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    plots.normalized(a1, a2, res, r, qd_scale=0.9, tau_scale=0.9, title=LONG)
    fig.canvas.draw()
    ren = fig.canvas.get_renderer()
    fig_box = fig.bbox
    title = a1.title.get_window_extent(ren)
    assert "\n" in a1.title.get_text() and a1.title.get_text().replace("\n", " ") == LONG
    assert title.x0 >= fig_box.x0 and title.x1 <= fig_box.x1  # it fits: the axes keep their width
    for ax in (a1, a2):
        leg = ax.get_legend().get_window_extent(ren)
        box = ax.get_window_extent(ren)
        assert leg.x0 >= box.x1  # right of the axes: it cannot hide the ±scale bound lines
    plt.close(fig)
    # the saved PNG is about as wide as the figure (a one-line title made it ~1.45x wider)
    p = plots.save_normalized(res, r, tmp_path / "n.png", title=LONG)
    with Image.open(p) as im:
        assert im.size[0] < 1.25 * 7.5 * 110


def test_wrap_title_keeps_the_words():
    t = plots.wrap_title(LONG, 4.0)
    assert t.replace("\n", " ") == LONG and max(len(l) for l in t.split("\n")) <= int(4.0 * 72 / (0.55 * 11))
    assert plots.wrap_title("short", 4.0) == "short"
    # the caller's own line breaks are kept, each line wrapped (the Ch. 3 figures' suptitles dropped them)
    from labkit.figures.ch3 import _wrap

    for wrap in (plots.wrap_title, _wrap):
        t = wrap(f"{LONG}\nsecond line", 4.0)
        assert t.endswith("\nsecond line") and t.replace("\n", " ") == f"{LONG} second line"
