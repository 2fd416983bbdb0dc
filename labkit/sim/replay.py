"""An interactive 3-D replay of a run: one self-contained HTML file a browser opens offline. :func:`write_html`
records each visual shape's world pose at every sample (PyBullet) and writes a page with three.js (0.160.1,
vendored in ``labkit/sim/static``, checked against :data:`VENDORED`), OrbitControls, the data and a small
viewer (orbit, zoom, time slider, play; the planned arm as a ghost, path, trace, floor). Nothing is fetched;
meshes are drawn as spheres.

Example:
    >>> import numpy as np, tempfile, pathlib
    >>> from labkit.model.robot import load
    >>> r = load("planar3r")
    >>> t = np.linspace(0, 1, 11); q = np.outer(t, [0.5, -0.3, 0.2]) + r.home
    >>> f = write_html(pathlib.Path(tempfile.mkdtemp()) / "run.html", r, t, q, caption="demo")
    >>> import re
    >>> html = f.read_text(); ("three.js" in html.lower(), re.search("(src|href) *= *.https?:", html) is not None)
    (True, False)
"""
from __future__ import annotations

import hashlib
import html as _html
import json
import math
import re
from pathlib import Path
from typing import Optional

import numpy as np

from labkit import outputs
from labkit.errors import InputError
from labkit.sim._bullet import p
from labkit.sim.plant import PyBulletPlant
from labkit.sim.render import _as_xyz, _set_q, floor_z, reach, resample

STATIC = Path(__file__).resolve().parent / "static"
THREE_VERSION = "0.160.1"
#: the vendored files and their sha256 (``npm pack three@0.160.1``: build/three.module.min.js,
#: examples/jsm/controls/OrbitControls.js, LICENSE)
VENDORED = {
    "three-0.160.1.module.min.js": "3e690ac7d180b0aadf0891bea39eec643e29e2d3e75c99b18689518665f69ba6",
    "OrbitControls-0.160.1.js": "7aa4372a5ec60b49988edde81014c7361740a57962d032003ca33301c1f4edd5",
    "LICENSE-three.txt": "852e0e8699169bf9f6fdc6bda3e682d078dcbc738b5d33e74df594721bff271d",
}
#: the most samples a replay records (a 40 s run at 25 per second)
MAX_SAMPLES = 1000
#: samples per simulated second the replay records by default
RATE = 50.0


def vendored(name: str) -> str:
    """A vendored file's text, its hash checked (a changed file is an error, not a silently different three.js)."""
    data = (STATIC / name).read_bytes()
    h = hashlib.sha256(data).hexdigest()
    if h != VENDORED[name]:
        raise InputError(f"labkit/sim/static/{name} is not three.js {THREE_VERSION} as vendored "
                         f"(sha256 {h[:12]}…); restore it (npm pack three@{THREE_VERSION})")
    return data.decode("utf-8")


def _visuals(plant) -> list[dict]:
    """The arm's visual shapes: link index, kind, size, colour and the shape's pose in its link's frame."""
    primitives = {p.GEOM_SPHERE: lambda d: {"kind": "sphere", "radius": float(d[0])},
                  p.GEOM_BOX: lambda d: {"kind": "box", "size": [float(x) for x in d]},
                  p.GEOM_CYLINDER: lambda d: {"kind": "cylinder", "length": float(d[0]), "radius": float(d[1])},
                  p.GEOM_CAPSULE: lambda d: {"kind": "capsule", "length": float(d[0]), "radius": float(d[1])}}
    mesh = {"kind": "sphere", "radius": 0.02, "rgba": [0.6, 0.6, 0.6, 1.0]}  # the replay carries primitives only
    return [{"link": int(link), "pos": list(pos), "quat": list(orn), "rgba": [float(c) for c in rgba],
             **(primitives[kind](dims) if kind in primitives else mesh)}
            for link, kind, dims, _mesh, pos, orn, rgba in (v[1:8] for v in p.getVisualShapeData(
                plant.body, physicsClientId=plant.cid))]


def _link_poses(plant, q) -> list[list[float]]:
    """World position + quaternion (x, y, z, w) of every link frame that carries a visual, at q."""
    _set_q(plant, q)
    plant._last = None
    poses = {-1: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]}
    n = p.getNumJoints(plant.body, physicsClientId=plant.cid)
    for ls, j in zip(p.getLinkStates(plant.body, list(range(n)), physicsClientId=plant.cid), range(n)):
        poses[j] = list(ls[4]) + list(ls[5])
    return poses


def record(robot, t, q, ref_q=None) -> dict:
    """The replay's data: visuals, per-sample link poses (and of the planned arm), times, trace."""
    t = np.asarray(t, float).reshape(-1)
    q = np.atleast_2d(np.asarray(q, float))
    if t.size < 1 or q.shape != (t.size, robot.dof) or np.any(np.diff(t) < 0) or not np.all(np.isfinite(q)):
        raise InputError(f"replay: t must be non-decreasing with one finite row of {robot.dof} joint values "
                         f"per time (got {t.size} times, q of shape {q.shape})")
    T = float(t[-1] - t[0])
    n = int(min(MAX_SAMPLES, max(2, math.ceil(T * RATE) + 1)))
    ts = np.linspace(0.0, T, n)

    qs = resample(t, q, ts)
    with PyBulletPlant(robot, floor=False) as pl:
        vis = _visuals(pl)
        links = sorted({v["link"] for v in vis})

        def poses(Q):
            return [[round(x, 6) for P in [_link_poses(pl, qk)] for k in links for x in P[k]] for qk in Q]

        frames = poses(qs)
        ghost = poses(resample(t, ref_q, ts)) if ref_q is not None else None
        R = reach(pl)
    trace = [[round(float(x), 6) for x in robot.task_point(qk)] for qk in qs]
    return {"visuals": vis, "links": links, "t": [round(float(x), 6) for x in ts], "frames": frames,
            "ghost": ghost, "trace": trace, "floor_z": floor_z(robot), "reach": R, "planar": robot.m == 2,
            "pedestal": robot.spec.render.get("pedestal"), "robot": robot.name, "dof": robot.dof}


def write_html(path, robot, t, q, *, path_xyz=None, caption: str = "", ref_q=None,
               info: Optional[dict] = None) -> Path:
    """The replay of ``q`` (rows at ``t``) to ``path``; ``path_xyz``: the path, ``ref_q``: a ghost arm."""
    data = record(robot, t, q, ref_q)
    data.update(path=None if path_xyz is None else [[round(float(x), 6) for x in pt] for pt in _as_xyz(path_xyz)],
                caption=caption, info={str(k): (float(v) if isinstance(v, (int, float, np.floating)) else str(v))
                                       for k, v in (info or {}).items()})
    return outputs.write_text(path, build_page(data))


def build_page(data: dict) -> str:
    """The page (``static/replay.html``) with three.js, OrbitControls and the data inlined (kept from </script>)."""
    three = vendored(f"three-{THREE_VERSION}.module.min.js")
    orbit = vendored(f"OrbitControls-{THREE_VERSION}.js")
    if "</script" in three.lower() or "</script" in orbit.lower():
        raise InputError("a vendored script contains '</script': it cannot be inlined")
    fill = {"title": _html.escape(data.get("caption") or f"labkit replay: {data['robot']}"), "three": three,
            "orbit": orbit, "version": THREE_VERSION,
            "data": json.dumps(data, separators=(",", ":")).replace("</", "<\\/")}
    return re.sub(r"@@(\w+)@@", lambda m: fill[m.group(1)], (STATIC / "replay.html").read_text(encoding="utf-8"))
