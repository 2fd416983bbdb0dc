"""Bench items of ``labkit execute`` (see labkit.bench): the LWR line with ACC at 95 % limits,
planning apart from playback, and playback's real-time factor: the trajectory's duration over the
playback's wall time, both of the same run (so the ratio is against the motion itself, not a
number from another machine). Also the cost of the animation and of the HTML replay."""
from __future__ import annotations

import time

from labkit.bench import bench_item, best_alternating, best_of


def _plan(quick: bool):
    from labkit.ch2.plan import plan

    st = {"ds": 0.002, "grid": 400} if quick else {"ds": 0.001, "grid": 1000}
    t, pr = best_of(lambda: plan("lwr4", task="line", method="acc", tau_scale=0.95, qd_scale=0.95, **st))
    return pr, t, st


@bench_item("execute lwr4 line")
def execute_lwr4(quick: bool) -> list[dict]:
    from labkit.ch2.execute import SUBSTEPS, execute

    pr, t_plan, st = _plan(quick)
    rows = [{"name": f"execute lwr4 line ACC 95 %: planning (Δs = {st['ds']:g}, grid {st['grid']})",
             "seconds": t_plan, "note": f"joint path {pr.timing['joint_path']:.3f} s + TOPP {pr.timing['topp']:.3f} s; "
                                        f"t_f = {pr.tf:.4f} s"}]
    runs = best_alternating((("computed-torque", "none"), ("pd", "default")),
                            lambda k: execute(pr, controller=k[0], mismatch=k[1]), 1 if quick else 3,
                            lambda ex: ex.wall)
    for (controller, mismatch), best in runs.items():
        steps = len(best.t) - 1
        rows.append({"name": f"execute lwr4 line ACC 95 %: playback, {controller}, mismatch {mismatch}",
                     "seconds": best.wall,
                     "note": f"real-time factor {best.real_time_factor:.2f} (= t_f {best.t[-1]:.3f} s simulated / "
                             f"{best.wall:.3f} s wall); {steps} control steps at 1 ms, {SUBSTEPS} physics steps "
                             f"each; {1e6 * best.wall / steps:.0f} µs per control step"})
    return rows


@bench_item("animate lwr4 line")
def animate_lwr4(quick: bool) -> list[dict]:
    import tempfile
    from pathlib import Path

    from labkit.ch2.execute import execute
    from labkit.sim import render, replay
    from labkit.sim.plant import PyBulletPlant

    pr, _, _ = _plan(True)
    ex = execute(pr)
    t0 = time.perf_counter()
    with PyBulletPlant(pr.robot) as pl:
        anim = render.animate(pl, ex.t, ex.q, path_xyz=[pr.robot.task_point(q) for q in ex.ref.q[::10]],
                              caption="bench", fps=25.0, width=480, height=360)
    t_frames = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        t_gif = best_of(lambda: render.save_gif(anim.frames, Path(d) / "a.gif", anim.durations_ms))[0]
        t_html = best_of(lambda: replay.write_html(Path(d) / "a.html", pr.robot, ex.t, ex.q,
                                                   ref_q=ex.ref.q[: len(ex.t)]))[0]
    n = len(anim.frames)
    return [
        {"name": "animate lwr4 line: frames (480x360, 25 per simulated second)", "seconds": t_frames,
         "note": f"{n} frames, {1000 * t_frames / n:.0f} ms each (tiny renderer, overlays)"},
        {"name": "animate lwr4 line: GIF", "seconds": t_gif, "note": f"{n} frames"},
        {"name": "animate lwr4 line: HTML replay", "seconds": t_html,
         "note": f"{replay.RATE:g} samples per simulated second, three.js inlined"},
    ]
