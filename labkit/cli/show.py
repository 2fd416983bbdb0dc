"""``labkit show ROBOT``: a picture of the arm at a configuration (headless PyBullet, tiny renderer).

Example (shell):
    labkit show lwr4 --out pics                 # home pose -> pics/lwr4.png
    labkit show planar3r --q 0.3,pi/4,-0.5      # -> ./planar3r.png
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from labkit.errors import InputError


def show(
    robot: str = typer.Argument(..., help="robot name (labkit robots lists them)"),
    q: Optional[str] = typer.Option(None, "--q", help="active joint angles [rad], comma-separated "
                                    "(pi allowed); default: the robot's documented home pose"),
    out: Path = typer.Option(Path("."), "--out", help="folder for <robot>.png"),
    width: int = typer.Option(640, "--width", help="image width [px]"),
    height: int = typer.Option(480, "--height", help="image height [px]"),
    force: bool = typer.Option(False, "--force", help="overwrite an existing picture"),
):
    """Render ROBOT at a configuration and write OUT/<robot>.png."""
    from labkit.model import robot as R
    from labkit.cli.app import console, out_dir, parse_vector
    from labkit.sim.plant import PyBulletPlant
    from labkit.sim.render import check_size as _check_size, save_png

    rb = R.load(R.spec(robot).name)  # UnknownNameError lists the known names
    if q is None:
        qv, what = rb.home, f"home pose ({rb.spec.home_note})"
    else:
        example = f"e.g. --q {','.join(f'{v:g}' for v in rb.home)} (the home pose)"
        try:
            qv = parse_vector(q, "--q")
        except InputError as e:
            raise InputError(f"{e}; {rb.name} expects {rb.dof} joint angles in rad "
                             f"({', '.join(rb.active_joint_names)}), {example}") from None
        try:
            qv = rb.check_q(qv, "--q")
        except InputError as e:
            raise InputError(f"{e}; {example}") from None
        what = "--q"
    _check_size(width, height)
    path = Path(out) / f"{rb.name}.png"
    if path.exists() and not force:
        raise InputError(f"{path} exists; pass --force to overwrite it or choose another --out folder")
    folder = out_dir(Path(out))
    with PyBulletPlant(rb) as plant:
        img = plant.render(qv, width=width, height=height)
    save_png(img, folder / f"{rb.name}.png")
    console.print(f"wrote {path} ({width}x{height}): {rb.name} at q = "
                  f"[{', '.join(f'{v:.4g}' for v in qv)}] rad, {what}")


def register(app):
    app.command("show")(show)
