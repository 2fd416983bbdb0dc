"""``labkit show --robot ROBOT``: a picture of the arm at a configuration (headless PyBullet), captioned (robot,
q), framed.

Example (shell):
    labkit show --robot lwr4 --out pics                  # home pose -> pics/lwr4.png (or labkit show lwr4)
    labkit show --robot planar3r --q0 0.3,pi/4,-0.5      # -> ./planar3r.png
    labkit show --robot lwr4 --camera 30,20,2.5 --size 800x600   # yaw, pitch [deg], distance [m]
    labkit show --robot-file examples/robots/planar4r.toml
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from labkit import outputs
from labkit.cli import choices as _choices
from labkit.cli import media
from labkit.cli import vocabulary as V
from labkit.cli.common import busy, console, parse_vector, print_json
from labkit.errors import InputError


def show(
    robot_arg: Optional[str] = typer.Argument(None, metavar="ROBOT", help="the same as --robot"),
    robot: Optional[str] = V.opt("--robot", None, autocompletion=_choices.robots),
    q0: Optional[str] = V.opt("--q0", None, panel=f"{V.TASK}: the arm at q0, default its home pose"),
    robot_file: Optional[Path] = V.opt("--robot-file", None),
    out: Path = V.opt("--out", Path(".")),
    force: bool = V.opt("--force", False),
    as_json: bool = V.opt("--json", False),
    size: Optional[str] = V.opt("--size", None, show_default="640x480"),
    width: Optional[int] = V.opt("--width", None, panel=V.MEDIA, help="picture width [px] (or --size)"),
    height: Optional[int] = V.opt("--height", None, panel=V.MEDIA, help="picture height [px] (or --size)"),
    camera: Optional[str] = V.opt("--camera", None),
    caption: bool = V.opt("--caption/--no-caption", True, panel=V.MEDIA, help="write robot, q0 and camera on it"),
    old_q: Optional[str] = V.renamed("--q", "--q0 (the configuration, as in every command)"),
):
    """Render the robot (--robot, or ROBOT as the argument) at a configuration and write OUT/<robot>.png."""
    from labkit.model.robotfile import robot_from_options
    from labkit.sim import render
    from labkit.sim.plant import PyBulletPlant

    if robot_arg is not None and robot is not None and robot_arg != robot:
        raise InputError(f"two robots given, {robot_arg} and --robot {robot}: give one")
    robot = robot or robot_arg  # --robot as in every command; `labkit show lwr4` as before
    if robot is None and robot_file is None:
        raise InputError("give --robot NAME (labkit robots lists them) or --robot-file FILE")
    rb = robot_from_options(robot, robot_file)
    if q0 is None:
        qv, what = rb.home, f"home pose ({rb.spec.home_note})"
    else:
        example = f"e.g. --q0 {','.join(f'{v:g}' for v in rb.home)} (the home pose)"
        try:
            qv = parse_vector(q0, "--q0")
            from labkit.ch2.start import Q_ABS_MAX

            if any(abs(v) > Q_ABS_MAX for v in qv):  # as plan and track: fk of a huge angle is noise
                raise InputError(name="q0", value=q0, expected=f"joint angles within ±{Q_ABS_MAX:g} rad")
        except InputError as e:
            raise InputError(f"{e}; {rb.name} expects {rb.dof} joint angles in rad "
                             f"({', '.join(rb.active_joint_names)}), {example}") from None
        try:
            qv = rb.check_q(qv, "--q0")
        except InputError as e:
            raise InputError(f"{e}; {example}") from None
        what = "--q0"
    if size is not None and (width is not None or height is not None):
        raise InputError("give either --size WIDTHxHEIGHT or --width/--height, not both")
    w, h = render.parse_size(size) if size is not None else render.check_size(width or 640, height or 480)
    cam = media.camera(camera)
    path = outputs.claim(outputs.folder(Path(out)) / f"{rb.name}.png")  # refused before the rendering
    with busy(f"rendering {rb.name}"), PyBulletPlant(rb) as plant:
        used = render.camera_for(plant, [qv], cam)
        img = render.render(plant, qv, width=w, height=h, camera=used)
    yaw, pitch, dist = render.camera_angles(used)
    if caption:
        from PIL import Image

        qtxt = ", ".join(f"{v:.3g}" for v in qv)
        img = render.draw_text(Image.fromarray(img), [f"{rb.name} at q = ({qtxt}) rad"], "top")
        img = render.draw_text(img, [f"camera yaw {yaw:.0f}°, pitch {pitch:.0f}°, distance {dist:.2f} m"],
                               "bottom")
    render.save_png(img, path)
    if as_json:
        print_json({"robot": rb.name, "file": str(path), "width": w, "height": h, "q": [float(v) for v in qv],
                    "q_source": what, "camera": {"yaw": yaw, "pitch": pitch, "distance": dist},
                    "caption": caption})
        return
    console.print(f"wrote {path} ({w}x{h}): {rb.name} at q = "
                  f"[{', '.join(f'{v:.4g}' for v in qv)}] rad, {what}; camera --camera "
                  f"{yaw:.0f},{pitch:.0f},{dist:.2f}", soft_wrap=True)  # a path or an option is never broken


def register(app):
    app.command("show")(show)
