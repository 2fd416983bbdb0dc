"""The reconstructed setups of the UR10 and LWR experiments (Sec. 2.4, Tables 2.4-2.7): ``*-fit``
variants of labkit's own tasks. :mod:`labkit.study.reconstruct` searched the unknown direction,
plane or centre to match declared targets (``FITS[...].targets``); each task is the best point,
with the targets in ``thesis["fitted"]`` and the search's command, residual and flatness in its note
and docs/results.md (a ``*-rotor`` robot also got a reflected rotor inertia). The rest is held out.

Example:
    >>> from labkit.ch2.tasks import get
    >>> t = get("ur10", "line-fit")
    >>> t.thesis["fitted"], t.q0 == get("ur10", "line").q0
    (['pgv', 'wpv'], True)
"""
from __future__ import annotations

from labkit import tasks as registry
from labkit import thesis
from labkit.ch2.tasks import CHAPTER, Ch2Task, _table

_CMD = "python -m labkit.study.reconstruct"

#: name -> (robot, base task, the search that found it, the calibration targets, path spec, the
#: fit's residual and flatness as the search printed them (docs/results.md))
SETUPS = {
    ("ur10", "line-fit"): dict(
        base="line", fit="ur10-line", fitted=["pgv", "wpv"],
        spec={"type": "line", "p0": [0.308413, 0.506057, 0.997375], "p1": [-0.439802, 0.494669, 0.946933]},
        what="direction fitted: azimuth −179.1°, elevation −3.9° (backwards along −x, nearly level)"),
    ("ur10", "circle-fit"): dict(
        base="circle", fit="ur10-circle", fitted=["pgv"],
        spec={"type": "circle", "center": [0.06628, 0.506057, 1.059598], "normal": [0.0, -1.0, 0.0],
              "start": [0.308413, 0.506057, 0.997375]},
        what="centre fitted: at α = 165.6° from x(0) in the xz-plane (behind and slightly above it), "
             "traversed about −y"),
    ("lwr4", "line-fit"): dict(
        base="line", fit="lwr4-line", fitted=["pgv", "wpv"],
        spec={"type": "line", "p0": [-0.4, 0.25, 0.3], "p1": [-0.212372, -0.367947, 0.436152]},
        what="direction fitted: azimuth −73.1°, elevation +11.9° (towards −y, slightly up); no "
             "direction makes WPV faster than PGV on our LWR, the fit's residual stays large"),
    ("lwr4", "ellipse-fit"): dict(
        base="ellipse", fit="lwr4-ellipse", fitted=["pgv", "wpv"],
        spec={"type": "ellipse", "center": [0.09894, 0.435889, 0.146573],
              "major_axis_dir": [0.505302, 0.820554, 0.267136], "a": 0.2, "b": 0.1,
              "normal": [0.85159, -0.524207, -0.000638]},
        what="plane and major axis fitted: a vertical plane (normal ≈ (0.85, −0.52, 0)), the "
             "major axis from the centre to x0 along (0.51, 0.82, 0.27); 0.2/0.1 read as semi-axes"),
    ("lwr4-rotor", "line-fit"): dict(
        base="line", fit="lwr4-line-rotor", fitted=["pgv", "wpv", "acc"],
        spec={"type": "line", "p0": [-0.4, 0.25, 0.3], "p1": [0.232187, 0.428872, 0.362808]},
        what="direction and rotor inertia fitted together: azimuth +15.8°, elevation +5.5° (along +x, "
             "slightly towards +y and up), 0.48 kg·m² on every joint (the robot lwr4-rotor)"),
    ("lwr4-rotor", "ellipse-fit"): dict(
        base="ellipse", fit="lwr4-ellipse-rotor", fitted=["pgv", "wpv"],
        spec={"type": "ellipse", "center": [0.044608, 0.651903, 0.314715],
              "major_axis_dir": [0.776958, -0.259516, -0.573574], "a": 0.2, "b": 0.1,
              "normal": [-0.624336, -0.200586, -0.754964]},
        what="plane and major axis fitted on lwr4-rotor (the line's rotor inertia): the major axis from the "
             "centre to x0 along (0.78, −0.26, −0.57), the plane tilted (normal (−0.62, −0.20, −0.75))"),
}


def _register(robot: str, name: str, d: dict) -> None:
    base = registry.get(robot.split("-")[0], d["base"], CHAPTER)  # labkit's own task
    table = thesis.TABLE_2_5 if robot.startswith("ur10") else thesis.TABLE_2_7
    params, tfs = _table(table, d["base"])
    targets = ", ".join(f"{m.upper()} t_f" for m in d["fitted"])
    registry.register(Ch2Task(
        name=name, robot=robot, chapter=CHAPTER,
        title=f"reconstructed {base.name} of {table['source']}: {d['what']}; q0 as {base.name}'s",
        note=f"calibrated on {targets} ({_CMD} {d['fit']}); every other printed number is held out. "
             f"labkit's own {base.name} stays the default",
        spec=dict(d["spec"]), q0=tuple(base.q0), params=params,
        thesis={"tf": tfs, "table": table["source"], "fitted": list(d["fitted"]), "fit": d["fit"],
                "base": d["base"]},
        source=base.source, auto_q0=base.auto_q0, auto_q0_params=dict(base.auto_q0_params),
    ))


for (_robot, _name), _d in SETUPS.items():
    _register(_robot, _name, _d)
