"""Pictures of a robot rendered headless by PyBullet's tiny renderer (no display, no GPU): a
:class:`~labkit.sim.plant.PyBulletPlant`'s world plus a visual-only floor (1-2-5 m grid, x/y axes) and the
robot's render hints; overlays drawn where the camera sees them (hidden parts lighter, by the depth buffer).

Example:
    >>> from labkit.sim.plant import PyBulletPlant
    >>> from labkit.sim import render as R
    >>> with PyBulletPlant("planar3r") as pl:
    ...     img = R.render(pl, [0.3, 0.5, 0.2], width=64, height=48)
    >>> img.shape, img.dtype.name
    ((48, 64, 3), 'uint8')
"""
from __future__ import annotations

import contextlib
import functools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from labkit import literals, outputs
from labkit.errors import InputError
from labkit.sim._bullet import p

FOV = 40.0  #: field of view of every camera [degrees, vertical]
MIN_SIZE, MAX_SIZE = 16, 4096  #: size limits of a picture [px per side]
PATH_RGB, TRACE_RGB, TEXT_RGB = (40, 40, 40), (214, 39, 40), (20, 20, 20)  #: the overlays' colours


def check_size(width, height) -> tuple[int, int]:
    """Whole numbers of pixels in [16, 4096], or an InputError saying so."""
    try:
        w, h = int(width), int(height)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"image size must be whole numbers of pixels, got {width}x{height}") from None
    if not (MIN_SIZE <= w <= MAX_SIZE and MIN_SIZE <= h <= MAX_SIZE):
        raise InputError(f"image size {w}x{h} out of range: give {MIN_SIZE}..{MAX_SIZE} pixels per side")
    return w, h


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480"`` -> (640, 480) (``labkit show --size``).

    Example:
        >>> parse_size("320x240")
        (320, 240)
    """
    parts = str(text).lower().replace("×", "x").split("x")
    if len(parts) != 2 or not all(s.strip().isdigit() and literals.why_not(s, integer=True) is None for s in parts):
        raise InputError(f"--size {text!r}: give WIDTHxHEIGHT in pixels, e.g. 640x480")
    return check_size(literals.whole(parts[0]), literals.whole(parts[1]))


def base_radius(robot) -> float:  # the visual radius of the arm's base [m]: floor offset, camera margin
    return float(robot.spec.render.get("base_radius", 0.05))


def floor_z(robot) -> float:
    """The floor's height [m]: the robot's hint (the LWR's flange), else just under the base (its frame at the foot)."""
    z = robot.spec.render.get("floor_z")
    return float(z) if z is not None else -3.0 * base_radius(robot)


def joint_points(plant) -> np.ndarray:
    """World positions of the base, every joint origin and the task link, at the plant's q."""
    pts = [np.zeros(3)] + [np.array(p.getLinkState(plant.body, j, physicsClientId=plant.cid)[4])
                           for j in plant.movable + [plant.task_link]]
    return np.array(pts)


def reach(plant) -> float:
    """Sum of the distances between consecutive joint origins: a bound on the arm's reach."""
    if getattr(plant, "_reach", None) is None:
        pts = joint_points(plant)
        plant._reach = float(sum(np.linalg.norm(b - a) for a, b in zip(pts[:-1], pts[1:])))
    return plant._reach


@contextlib.contextmanager
def _posed(plant):
    """Within this block the joints may be moved for a picture; they are put back at its end."""
    saved = p.getJointStates(plant.body, plant.joints, physicsClientId=plant.cid)
    plant._last = None  # the plant's cached state is stale while the joints are moved
    try:
        yield
    finally:
        for j, st in zip(plant.joints, saved):
            p.resetJointState(plant.body, j, st[0], st[1], physicsClientId=plant.cid)


def _set_q(plant, q):  # the arm posed at q, at rest; the plant
    for j, qj in zip(plant.joints, q):
        p.resetJointState(plant.body, j, float(qj), 0.0, physicsClientId=plant.cid)
    return plant


def add_floor(plant) -> None:
    """The floor, the world axes and the robot's pedestal (visual only), once per plant."""
    if plant._decor:
        return
    cid, robot = plant.cid, plant.robot

    def decor(position, shape, **visual) -> int:  # a body of the scenery, seen but not simulated
        vs = p.createVisualShape(shape, physicsClientId=cid, **visual)
        plant._decor.append(p.createMultiBody(0, -1, vs, basePosition=position, physicsClientId=cid))
        return plant._decor[-1]

    R = reach(plant)
    half = 1.2 * R
    z0 = floor_z(robot)
    tex = _grid_texture(half, _nice_step(half / 3))
    body = decor([0, 0, z0], p.GEOM_MESH, rgbaColor=[1, 1, 1, 1], indices=[0, 1, 2, 0, 2, 3],
                 vertices=[[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]],
                 uvs=[[0, 0], [1, 0], [1, 1], [0, 1]], normals=[[0, 0, 1]] * 4)
    p.changeVisualShape(body, -1, textureUniqueId=tex(cid), physicsClientId=cid)
    L, w = 0.2 * R, 0.006 * R
    for pos, he, rgba in (([L / 2, 0, 0], [L / 2, w, w], [0.85, 0.1, 0.1, 1]),
                          ([0, L / 2, 0], [w, L / 2, w], [0.1, 0.65, 0.1, 1])):
        decor([pos[0], pos[1], z0 + w], p.GEOM_BOX, halfExtents=he, rgbaColor=rgba)
    ped = robot.spec.render.get("pedestal")
    if ped:
        top = float(ped["top"])
        decor([0, 0, (top + z0) / 2], p.GEOM_CYLINDER, radius=float(ped["radius"]), length=top - z0,
              rgbaColor=[0.55, 0.55, 0.58, 1])


def _grid_texture(half: float, step: float):
    """A floor texture, grid lines every ``step`` m on a (2·half)² m square; a loader ``cid -> texture id`` (files)."""
    from PIL import Image

    px = 1024
    img = np.full((px, px, 3), 238, np.uint8)
    k = int(half // step)
    for i in range(-k, k + 1):
        u = int(round((half + i * step) / (2 * half) * (px - 1)))
        w = 3 if i == 0 else 1
        img[max(u - w, 0):u + w + 1, :] = 175
        img[:, max(u - w, 0):u + w + 1] = 175

    def load_into(cid) -> int:
        with outputs.scratch_image(Image.fromarray(img)) as path:
            return p.loadTexture(str(path), physicsClientId=cid)

    return load_into


def _nice_step(x: float) -> float:
    """The 1-2-5 number nearest below x (grid spacing that reads as metres).

    Example:
        >>> _nice_step(0.7), _nice_step(3.9)
        (0.5, 2)
    """
    e = 10 ** math.floor(math.log10(x))
    return next((m * e for m in (5, 2, 1) if m * e <= x), e)


def fit_camera(plant, qs=None) -> dict:
    """A camera fitting the arm at ``qs`` (default: now): planar arms from above, spatial a 3/4 view (25° up, 60° aside
    from the reach, all in frame); ``{"eye", "target", "up", "fov"}`` (metres; fov in degrees, vertical)."""
    if qs is None:
        pts = joint_points(plant)
    else:
        with _posed(plant):
            pts = np.vstack([joint_points(_set_q(plant, plant.robot.check_q(q))) for q in qs])
    robot = plant.robot
    if robot.m == 2:
        lo, hi = pts[:, :2].min(0), pts[:, :2].max(0)
        c = (lo + hi) / 2
        half = max((hi - lo).max() / 2, 0.2 * reach(plant)) + 4 * base_radius(robot)
        d = 1.25 * half / math.tan(math.radians(FOV / 2))
        return {"eye": [c[0], c[1], d], "target": [c[0], c[1], 0.0], "up": [0.0, 1.0, 0.0], "fov": FOV}
    pts = np.vstack([pts, [[0.0, 0.0, floor_z(robot)]]])
    c = (pts.min(0) + pts.max(0)) / 2
    rad = max(float(np.max(np.linalg.norm(pts - c, axis=1))), 0.3 * reach(plant))
    xy = pts[1:, :2].mean(0)
    az = math.atan2(xy[1], xy[0]) if np.linalg.norm(xy) > 1e-3 else 0.0
    az -= math.radians(60.0)
    el = math.radians(25.0)
    d = 1.3 * rad / math.sin(math.radians(FOV / 2))
    eye = c + d * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return {"eye": eye.tolist(), "target": c.tolist(), "up": [0.0, 0.0, 1.0], "fov": FOV}


#: the farthest camera [m] (an arm of 1-2 m is a few pixels at 100 m)
MAX_CAMERA_DISTANCE = 100.0


def orbit_camera(target, yaw: float, pitch: float, distance: float, fov: float = FOV) -> dict:
    """The camera ``distance`` [m] from ``target`` at azimuth ``yaw`` (degrees about z from +x) and elevation ``pitch``
    (degrees up; 90 looks straight down, the screen's up pointing away from the eye's azimuth).

    Example:
        >>> cam = orbit_camera([0, 0, 0], yaw=0, pitch=0, distance=2)
        >>> [round(v, 6) + 0.0 for v in cam["eye"]], cam["up"]
        ([2.0, 0.0, 0.0], [0.0, 0.0, 1.0])
    """
    vals = {"yaw": yaw, "pitch": pitch, "distance": distance}
    for k, v in vals.items():
        if not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(f"camera {k} must be a finite number, got {v!r}")
    if not 0 < distance <= MAX_CAMERA_DISTANCE:  # farther, the arm is under a pixel and the depth buffer breaks
        raise InputError(f"camera distance must be in (0, {MAX_CAMERA_DISTANCE:g}] m, got {distance:g}")
    if not -90.0 <= pitch <= 90.0:
        raise InputError(f"camera pitch must be in [-90, 90] degrees, got {pitch:g}")
    t = np.asarray(target, float)
    a, e = math.radians(yaw), math.radians(pitch)
    eye = t + distance * np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)])
    # looking straight down (or up): z cannot be the screen's up
    up = [-math.cos(a), -math.sin(a), 0.0] if abs(pitch) > 89.0 else [0.0, 0.0, 1.0]
    return {"eye": eye.tolist(), "target": t.tolist(), "up": up, "fov": float(fov)}


def camera_angles(cam: dict) -> tuple[float, float, float]:
    """(yaw, pitch, distance) of a camera dict, the inverse of :func:`orbit_camera` (for captions
    and for ``--camera`` to start from the fitted view).

    Example:
        >>> [round(v, 6) for v in camera_angles(orbit_camera([1, 2, 3], 30, 20, 1.5))]
        [30.0, 20.0, 1.5]
    """
    d = np.asarray(cam["eye"], float) - np.asarray(cam["target"], float)
    r = float(np.linalg.norm(d))
    pitch = math.degrees(math.asin(max(-1.0, min(1.0, d[2] / r)))) if r > 0 else 0.0
    if math.hypot(d[0], d[1]) < 1e-9 * max(r, 1e-300):  # straight above: the up vector has the azimuth
        d = -np.asarray(cam.get("up", [0, 1, 0]), float)
    return math.degrees(math.atan2(d[1], d[0])), pitch, r


def parse_camera(text: str) -> tuple[float, float, Optional[float]]:
    """``"yaw,pitch[,distance]"`` in degrees, degrees, metres (``--camera``); a missing distance
    keeps the fitted one.

    Example:
        >>> parse_camera("45, 30, 2.5"), parse_camera("0,90")
        ((45.0, 30.0, 2.5), (0.0, 90.0, None))
    """
    try:  # labkit's one number syntax, as every option's
        vals = [literals.number(s) for s in str(text).split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise InputError(f"--camera {text!r}: give yaw,pitch[,distance] (degrees, degrees, metres), "
                         f"e.g. --camera 45,30,2.5")
    yaw, pitch, dist = vals[0], vals[1], (vals[2] if len(vals) == 3 else None)
    orbit_camera([0, 0, 0], yaw, pitch, 1.0 if dist is None else dist)  # the same range checks
    return yaw, pitch, dist


def camera_for(plant, qs=None, camera=None) -> dict:
    """``camera`` with eye and target; ``yaw``/``pitch``/``distance`` orbit the fitted target; others override it."""
    camera = dict(camera or {})
    if {"eye", "target"} <= set(camera):
        return camera
    cam = fit_camera(plant, qs)
    orbit = {k: camera.pop(k) for k in ("yaw", "pitch", "distance") if k in camera}
    if orbit:
        yaw, pitch, dist = camera_angles(cam)
        cam = orbit_camera(cam["target"], orbit.get("yaw", yaw), orbit.get("pitch", pitch),
                           orbit.get("distance") or dist, cam["fov"])
    cam.update(camera)
    return cam


def _matrices(plant, cam: dict, width: int, height: int):
    eye = np.asarray(cam["eye"], float)
    target = np.asarray(cam["target"], float)
    up = np.asarray(cam.get("up", [0.0, 0.0, 1.0]), float)
    fov = float(cam.get("fov", FOV))
    dist = float(np.linalg.norm(eye - target))
    if not (np.all(np.isfinite(eye)) and np.all(np.isfinite(target)) and dist > 1e-6 and 1 <= fov <= 170):
        raise InputError(f"camera needs a finite eye != target and fov in [1, 170] degrees, got {cam}")
    view = p.computeViewMatrix(eye.tolist(), target.tolist(), up.tolist(), physicsClientId=plant.cid)
    proj = p.computeProjectionMatrixFOV(fov, width / height, 0.02 * dist, 10.0 * dist,
                                        physicsClientId=plant.cid)
    return view, proj


@dataclass
class Frame:
    """One rendered picture and what is needed to draw in its scene."""

    rgb: np.ndarray  # (h, w, 3) uint8
    depth: np.ndarray  # (h, w) float, PyBullet's depth buffer in [0, 1]
    view: tuple
    proj: tuple

    def project(self, points) -> tuple[np.ndarray, np.ndarray]:
        return project(points, self.view, self.proj, self.rgb.shape[1], self.rgb.shape[0], self.depth)


def render(plant, q=None, width: int = 640, height: int = 480, camera: Optional[dict] = None,
           shadow: Optional[bool] = None, frame: bool = False):
    """An RGB uint8 image (height, width, 3) of the arm at q (default: now), the state left unchanged;
    ``camera``: :func:`camera_for`; ``shadow``: default on for spatial arms; ``frame=True``: a :class:`Frame`."""
    width, height = check_size(width, height)
    if plant._want_floor:
        add_floor(plant)
    shadow = plant.robot.m == 3 if shadow is None else shadow
    with _posed(plant):
        if q is not None:
            _set_q(plant, plant.robot.check_q(q))
        cam = camera_for(plant, None, camera)  # fits the pose now set
        view, proj = _matrices(plant, cam, width, height)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                               shadow=int(bool(shadow)), lightDirection=[1.0, 1.5, 3.0],
                               flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=plant.cid)
    rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
    rgb = np.ascontiguousarray(rgba[:, :, :3])
    if not frame:
        return rgb
    depth = np.reshape(np.asarray(img[3], dtype=float), (height, width))
    return Frame(rgb, depth, view, proj)


def strobe(plant, qs: Sequence, width: int = 640, height: int = 480,
           camera: Optional[dict] = None) -> np.ndarray:
    """Stroboscopic picture: the pixel-wise minimum of the frames at ``qs`` (on white, darker is where a pose was)."""
    qs = [plant.robot.check_q(q, f"qs[{i}]") for i, q in enumerate(qs)]
    if not qs:
        raise InputError("strobe needs at least one configuration")
    cam = camera_for(plant, qs, camera)  # one camera for every frame
    # a running minimum: one frame held at a time (a frame can be tens of MB)
    return functools.reduce(np.minimum, (render(plant, q, width, height, cam, shadow=False) for q in qs))


def project(points, view, proj, width: int, height: int, depth=None):
    """Pixel coordinates (k, 2) of world points (k, 3) through a camera's view and projection matrices (PyBullet's,
    column-major), and whether each is visible: in front, inside the picture, not behind the depth buffer.

    Example:
        >>> import pybullet as pb
        >>> V = pb.computeViewMatrix([0, 0, 2], [0, 0, 0], [0, 1, 0])
        >>> P = pb.computeProjectionMatrixFOV(40, 1.0, 0.1, 10)
        >>> uv, vis = project([[0, 0, 0]], V, P, 100, 100)
        >>> uv.round(1).tolist(), vis.tolist()
        ([[50.0, 50.0]], [True])
    """
    X = np.atleast_2d(np.asarray(points, float))
    V = np.asarray(view, float).reshape(4, 4).T
    P = np.asarray(proj, float).reshape(4, 4).T
    hom = np.hstack([X, np.ones((X.shape[0], 1))]) @ (P @ V).T
    w = hom[:, 3]
    front = w > 1e-9
    ndc = hom[:, :3] / np.where(front, w, 1.0)[:, None]
    u = (ndc[:, 0] + 1.0) / 2.0 * width
    v = (1.0 - ndc[:, 1]) / 2.0 * height
    inside = front & (u >= 0) & (u < width) & (v >= 0) & (v < height) & (np.abs(ndc[:, 2]) <= 1)
    visible = inside.copy()
    if depth is not None and np.any(inside):
        iu = np.clip(u[inside].astype(int), 0, width - 1)
        iv = np.clip(v[inside].astype(int), 0, height - 1)
        z = (ndc[inside, 2] + 1.0) / 2.0  # the depth buffer's convention
        # a small tolerance: a point on a surface must not hide behind that same surface
        visible[inside] = z <= depth[iv, iu] + 2e-4
    return np.column_stack([u, v]), visible


def _font(size: int):
    """DejaVu Sans, which matplotlib ships: it has the Greek letters and dots of τ_max, q̇."""
    from matplotlib import font_manager
    from PIL import ImageFont

    return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size)


def _blend(rgb, amount: float):  # faded towards white: the hidden parts of a curve
    return tuple(int(round(c + (255 - c) * amount)) for c in rgb)


def draw_curve(img, frame: Frame, points, rgb, width_px: int = 2):
    """Draw the polyline through world ``points`` into ``img`` as ``frame``'s camera sees it, faded where hidden."""
    from PIL import ImageDraw

    pts = np.atleast_2d(np.asarray(points, float))
    if pts.shape[0] < 2:
        return
    uv, vis = frame.project(pts)
    d = ImageDraw.Draw(img)
    faded = _blend(rgb, 0.65)
    for k in range(pts.shape[0] - 1):
        if not (np.isfinite(uv[k]).all() and np.isfinite(uv[k + 1]).all()):
            continue
        seen = vis[k] and vis[k + 1]
        d.line([tuple(uv[k]), tuple(uv[k + 1])], fill=rgb if seen else faded,
               width=width_px if seen else max(1, width_px - 1))


def draw_marker(img, frame: Frame, point, rgb):
    from PIL import ImageDraw

    uv, vis = frame.project([point])
    (u, v), = uv
    if np.isfinite(uv).all():
        ImageDraw.Draw(img).ellipse([u - 4, v - 4, u + 4, v + 4], fill=rgb if vis[0] else _blend(rgb, 0.6))


def draw_text(img, lines: Sequence[str], corner: str = "top", size: Optional[int] = None):
    """Lines of text on a translucent white band at the top or bottom of the picture, wrapped to its width."""
    from PIL import Image, ImageDraw

    lines = [s for s in lines if s]
    if not lines:
        return img
    W, H = img.size
    size = size or max(10, min(18, H // 26))
    font = _font(size)
    d = ImageDraw.Draw(img)
    wrapped = []
    for line in lines:
        words, cur = line.split(), ""
        for w in words:
            trial = f"{cur} {w}".strip()
            if d.textlength(trial, font=font) <= W - 12 or not cur:
                cur = trial
            else:
                wrapped.append(cur)
                cur = w
        wrapped.append(cur)
    lh = int(size * 1.3)
    band = lh * len(wrapped) + 8
    y0 = 0 if corner == "top" else H - band
    overlay = Image.new("RGBA", img.size, (255, 255, 255, 0))
    ImageDraw.Draw(overlay).rectangle([0, y0, W, y0 + band], fill=(255, 255, 255, 190))
    out = Image.alpha_composite(img.convert("RGBA"), overlay).convert("RGB")
    d = ImageDraw.Draw(out)
    for i, line in enumerate(wrapped):
        d.text((6, y0 + 4 + i * lh), line, fill=TEXT_RGB, font=font)
    return out


@dataclass
class Animation:
    """A run's frames: ``times[k]`` simulated, ``durations_ms[k]`` shown (the last held: a looping GIF pauses there)."""

    frames: list
    times: np.ndarray
    fps: float
    speed: float
    durations_ms: list = field(default_factory=list)
    caption: str = ""


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Simulated times of an animation's frames: t_k = k / fps for k = 0 … ⌈duration·fps⌉, the
    last one clamped to the end, so the count is ⌈duration·fps⌉ + 1 and the end pose is shown.

    Example:
        >>> frame_times(0.1, 25).round(3).tolist()
        [0.0, 0.04, 0.08, 0.1]
    """
    if not (math.isfinite(duration) and duration >= 0):
        raise InputError(f"an animation needs a finite duration ≥ 0 s, got {duration}")
    if not (math.isfinite(fps) and 1 <= fps <= 1000):
        raise InputError(f"--fps {fps:g}: give 1..1000 frames per simulated second")
    n = int(math.ceil(duration * fps - 1e-9))
    if n + 1 > MAX_FRAMES:
        raise InputError(f"{n + 1} frames at --fps {fps:g} for {duration:.3g} s: more than "
                         f"{MAX_FRAMES}; lower --fps to at most {MAX_FRAMES / max(duration, 1e-9):.3g}")
    return np.minimum(np.arange(n + 1) / fps, duration)


MAX_FRAMES = 1000  #: the most frames one animation may have (a 40 s run at 25 fps)
END_HOLD_MS = 1000  #: how long a player holds the last frame [ms]


def playback_note(speed: float) -> str:
    """What a frame's clock adds when the animation does not play at real time.

    Example:
        >>> playback_note(1.0), playback_note(0.2768), playback_note(2)
        ('', ' (slowed to 0.28× real time)', ' (sped up to 2× real time)')
    """
    if abs(speed - 1) < 1e-9:
        return ""
    return f" ({'slowed' if speed < 1 else 'sped up'} to {speed:.2g}× real time)"


def animate(plant, t, q, *, path_xyz=None, caption: str = "", fps: float = 25.0,
            speed: Optional[float] = None, width: int = 480, height: int = 360,
            camera: Optional[dict] = None, trace: bool = True) -> Animation:
    """Frames of ``q`` (rows at ``t``) at ``fps`` per simulated s: arm, path ``path_xyz`` (2-D: z = 0), trace, time,
    ``caption``, one camera; ``speed``: playback (0.25: 4× slower; default real time, a short run lasting 2 s)."""
    from PIL import Image

    t = np.asarray(t, float).reshape(-1)
    q = np.atleast_2d(np.asarray(q, float))
    if t.size < 1 or q.shape[0] != t.size or np.any(np.diff(t) < 0):  # a public function: its own check
        raise InputError(f"animate: t must be non-decreasing with one row of q per time "
                         f"(got {t.size} times, {q.shape[0]} rows)")
    robot = plant.robot
    T = float(t[-1] - t[0])
    times = frame_times(T, fps)
    if speed is None:
        speed = 1.0 if T >= 2.0 else max(T, 1e-3) / 2.0  # --speed was checked by the command
    qs = resample(t, q, times)
    poses = qs[np.linspace(0, len(qs) - 1, min(len(qs), 9)).round().astype(int)]
    cam = camera_for(plant, poses, camera)
    path = None if path_xyz is None else _as_xyz(path_xyz)
    # the task point at every sample of the run, drawn up to each frame's time
    trace_pts = np.array([robot.task_point(qk) for qk in q]) if trace else None
    speed_note = playback_note(speed)
    frames = []
    for k, (tk, qk) in enumerate(zip(times, qs)):
        fr = render(plant, qk, width, height, cam, frame=True)
        img = Image.fromarray(fr.rgb)
        if path is not None:
            draw_curve(img, fr, path, PATH_RGB, width_px=2)
        if trace_pts is not None:
            upto = np.searchsorted(t - t[0], tk, side="right")
            pts = np.vstack([trace_pts[:max(upto, 1)], robot.task_point(qk)])
            draw_curve(img, fr, pts, TRACE_RGB, width_px=3)
            draw_marker(img, fr, pts[-1], TRACE_RGB)
        img = draw_text(img, [caption], "top")
        img = draw_text(img, [f"t = {tk:.3f} s of {T:.3f} s{speed_note}"], "bottom")
        frames.append(np.asarray(img))
    per = 1000.0 / (fps * speed)
    durations = [max(20, int(round(per)))] * len(frames)
    durations[-1] = max(durations[-1], END_HOLD_MS)
    return Animation(frames=frames, times=times, fps=float(fps), speed=float(speed),
                     durations_ms=durations, caption=caption)


def resample(t, q, ts) -> np.ndarray:
    """The rows of ``q`` (at the times ``t``) interpolated linearly at the times ``ts`` from t[0]."""
    q = np.atleast_2d(np.asarray(q, float))
    return np.array([[np.interp(tk, t - t[0], q[:, j]) for j in range(q.shape[1])] for tk in ts])


def _as_xyz(points) -> np.ndarray:
    pts = np.atleast_2d(np.asarray(points, float))
    if pts.shape[1] == 2:
        pts = np.hstack([pts, np.zeros((pts.shape[0], 1))])
    if pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
        raise InputError(f"path points must be finite (k, 2) or (k, 3) arrays, got shape {pts.shape}")
    return pts


def _as_image(img):
    from PIL import Image

    a = np.asarray(img)
    if a.ndim != 3 or a.shape[2] not in (3, 4) or a.dtype != np.uint8:
        raise InputError(f"an image must be a (height, width, 3) uint8 array, got {a.shape} {a.dtype}")
    return Image.fromarray(np.ascontiguousarray(a[:, :, :3]))


def save_png(img, path) -> Path:
    """Write an RGB uint8 array as PNG through labkit.outputs (atomic, no overwrite without --force); the path."""
    return outputs.save_image(_as_image(img), path, format="PNG")


def save_gif(frames, path, duration_ms=40, loop: int = 0) -> Path:
    """Write frames (RGB uint8) as an animated GIF; ``duration_ms`` per frame (one number, or one per frame)."""
    frames = [_as_image(f) for f in frames]
    if not frames:
        raise InputError("save_gif needs at least one frame")
    dur = [int(d) for d in duration_ms] if isinstance(duration_ms, (list, tuple)) else int(duration_ms)
    return outputs.save_image(frames[0], path, format="GIF", save_all=True, append_images=frames[1:],
                              duration=dur, loop=int(loop), optimize=False)


def mp4_available() -> bool:
    """Whether an MP4 encoder is installed (imageio-ffmpeg, ``pip install labkit[video]``)."""
    try:  # imported, not only found: a broken install is refused before the run, not after it
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        return False
    return True


def save_mp4(frames, path, fps: float) -> Path:
    """Frames as H.264 MP4 at ``fps`` (imageio-ffmpeg; padded to even sizes, which yuv420p needs)."""
    if not mp4_available():
        raise InputError("--mp4 needs an MP4 encoder: pip install 'labkit[video]' (imageio-ffmpeg), "
                         "or use --gif")
    import imageio_ffmpeg

    frames = [np.asarray(_as_image(f)) for f in frames]
    if not frames:
        raise InputError("save_mp4 needs at least one frame")
    h, w = frames[0].shape[:2]
    H, W = h + h % 2, w + w % 2
    with outputs.writing(path) as tmp:  # ffmpeg writes a temporary file; renamed when complete
        writer = imageio_ffmpeg.write_frames(str(tmp), (W, H), fps=float(fps), codec="libx264",
                                             pix_fmt_in="rgb24", pix_fmt_out="yuv420p", quality=7,
                                             macro_block_size=1, ffmpeg_log_level="error")
        writer.send(None)
        try:
            for f in frames:
                if f.shape[:2] != (H, W):
                    f = np.pad(f, ((0, H - f.shape[0]), (0, W - f.shape[1]), (0, 0)), constant_values=255)
                writer.send(np.ascontiguousarray(f))
        finally:
            writer.close()
    return Path(path)


def write_animation(anim: Animation, stem, gif: bool = False, mp4: bool = False) -> list[Path]:
    """The animation as ``stem.gif`` and/or ``stem.mp4`` (claimed through labkit.outputs: kept unless --force)."""
    stem = Path(stem)
    # appended, not with_suffix: a stem may carry a parameter value with a dot ('..._gamma0.5_...')
    out = []
    if gif:
        out.append(save_gif(anim.frames, outputs.claim(stem.with_name(stem.name + ".gif")), anim.durations_ms))
    if mp4:
        out.append(save_mp4(anim.frames, outputs.claim(stem.with_name(stem.name + ".mp4")), anim.fps * anim.speed))
    return out
