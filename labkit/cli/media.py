"""What ``--gif``, ``--mp4`` and ``--html`` write for ``plan``, ``track`` and ``execute`` into ``--out``: the
run animated (:func:`labkit.sim.render.animate`) and a 3-D replay (:mod:`labkit.sim.replay`); the options
are declared once (:data:`OPTIONS`) and added to each command's signature."""
from __future__ import annotations

import inspect
from pathlib import Path
from typing import Optional

from labkit import outputs
from labkit.cli.common import options, set_signature
from labkit.cli.vocabulary import MEDIA, opt
from labkit.errors import InputError

#: name -> (default typer.Option, annotation) of the media options every run command takes
OPTIONS = {
    "gif": (opt("--gif", False, panel=MEDIA, help="an animated GIF of the run (PyBullet, headless)"), bool),
    "mp4": (opt("--mp4", False, panel=MEDIA, help="the animation as MP4 too (pip install 'labkit[video]')"), bool),
    "html": (opt("--html", False, panel=MEDIA, help="a 3-D replay to orbit and scrub in a browser (one file)"),
             bool),
    "fps": (opt("--fps", 25.0, panel=MEDIA, help="animation frames per simulated second"), float),
    "speed": (opt("--speed", None, panel=MEDIA, help="playback speed, 1 = real time (default: 2 s long)"),
              Optional[float]),
    "size": (opt("--size", "480x360"), str),
    "camera": (opt("--camera", None), Optional[str]),
}


def with_options(fn, extra: dict = OPTIONS):
    """``fn`` with the media options appended to its signature (read by typer), received as keyword arguments."""
    sig = inspect.signature(fn, eval_str=True)
    return set_signature(fn, options([p for p in sig.parameters.values() if p.kind is not p.VAR_KEYWORD], extra))


def check(opts: dict, folder: Optional[Path]) -> dict:
    """Refuse bad media options before any work (one line each); returns the parsed settings."""
    from labkit.sim import render

    asked = [f"--{k}" for k in ("gif", "mp4", "html") if opts.get(k)]
    # the animation's options do nothing without an animation: refused, not ignored
    unused = [f"--{k}" for k in ("fps", "speed", "size", "camera") if not (opts.get("gif") or opts.get("mp4"))
              and opts.get(k, OPTIONS[k][0].default) != OPTIONS[k][0].default]
    if unused:
        raise InputError(f"{', '.join(unused)} shape{'s' * (len(unused) == 1)} the animation: add --gif or --mp4, "
                         f"or drop {'it' if len(unused) == 1 else 'them'}")
    if not asked:
        return {}
    if folder is None:
        raise InputError(f"{' and '.join(asked)} write into a folder: give --out FOLDER")
    if opts.get("mp4") and not render.mp4_available():
        raise InputError("--mp4 needs an MP4 encoder: pip install 'labkit[video]' (imageio-ffmpeg), or use --gif")
    w, h = render.parse_size(opts.get("size") or "480x360")
    fps = 25.0 if opts.get("fps") is None else float(opts["fps"])
    render.frame_times(0.0, fps)  # the range check of --fps
    speed = opts.get("speed")
    if speed is not None and not (0.01 <= speed <= 100):
        raise InputError(f"--speed {speed:g}: give a playback speed in [0.01, 100] (1 = real time)")
    return {"gif": bool(opts.get("gif")), "mp4": bool(opts.get("mp4")), "html": bool(opts.get("html")),
            "width": w, "height": h, "fps": fps, "speed": speed, "camera": camera(opts.get("camera") or None)}


def camera(text: Optional[str]) -> Optional[dict]:
    """``--camera yaw,pitch[,distance]`` as the renderer's camera (None: the fitted one)."""
    if text is None:
        return None
    from labkit.sim import render

    yaw, pitch, dist = render.parse_camera(text)
    return {"yaw": yaw, "pitch": pitch, **({"distance": dist} if dist is not None else {})}


def paths(settings: dict, folder: Path, stem: str) -> list[Path]:
    """The files the media options will write (claimed before the run, like figures)."""
    return [Path(folder) / f"{stem}.{k}" for k in ("gif", "mp4", "html") if settings.get(k)]


def write(settings: dict, robot, t, q, folder: Path, stem: str, caption: str, path_xyz=None,
          ref_q=None, extra: Optional[dict] = None) -> list[Path]:
    """Write what ``settings`` asks for; ``ref_q``: a ghost in the HTML replay; ``extra``: a table of numbers there."""
    if not settings:
        return []
    from labkit.figures.labels import plain
    from labkit.sim import render
    from labkit.sim.plant import PyBulletPlant

    caption = plain(caption)  # titles are matplotlib's mathtext; a frame or a web page shows letters

    files = []
    if settings["gif"] or settings["mp4"]:
        with PyBulletPlant(robot) as pl:
            anim = render.animate(pl, t, q, path_xyz=path_xyz, caption=caption, fps=settings["fps"],
                                  speed=settings["speed"], width=settings["width"], height=settings["height"],
                                  camera=settings["camera"])
        files += render.write_animation(anim, Path(folder) / stem, gif=settings["gif"], mp4=settings["mp4"])
    if settings["html"]:
        from labkit.sim import replay

        f = outputs.claim(Path(folder) / f"{stem}.html")
        files.append(replay.write_html(f, robot, t, q, path_xyz=path_xyz, caption=caption, ref_q=ref_q,
                                       info=extra or {}))
    return files
