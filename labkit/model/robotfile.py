"""Your own robot: a TOML robot file (docs/robots.md) naming a URDF, the task frame, frozen joints and
limits, usable wherever a robot name is (``--robot-file``, or ``[robot] file`` in a task file). Keys,
all optional but ``urdf``: ``name`` (default the file's stem), ``urdf`` (relative to the file),
``task_dim`` (2: x, y; 3: x, y, z, the default), ``home`` (rad, default zeros), ``description``,
``[task_frame]`` link (default "flange") and offset [m], ``[frozen]`` joint = rad, ``[limits]``
tau_max, qd_max, q_min, q_max ("urdf", the default, or one value per active joint; q_min, q_max also
"none"), ``[render]`` base_radius, floor_z [m] (pictures only).

Checked at load time, each failure one :class:`~labkit.errors.InputError` line: every key by the
typed schema of :mod:`labkit.schema`; the URDF exists and parses; inertias are physically valid
(PyBullet silently zeroes those that break the triangle inequality) and every moving link has an
``<inertial>`` (PyBullet gives it 1 kg, Pinocchio 0); task link and frozen joints exist; limits are
positive; Pinocchio and PyBullet agree on M and g at seeded random configurations.

Example:
    >>> from labkit.model.robotfile import load_robot_file, EXAMPLES
    >>> r = load_robot_file(EXAMPLES / "planar4r.toml")
    >>> r.name, r.dof, r.m
    ('planar4r', 4, 2)
"""
from __future__ import annotations

import math
import threading
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Optional

import numpy as np

from labkit import budget, schema
from labkit.errors import InputError

#: the example robot files shipped in the repository (``examples/robots``)
EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "robots"
#: Pinocchio and PyBullet must agree on M(q) and g(q) to this relative tolerance
AGREE_TOL = 1e-8
#: how many seeded random configurations the agreement is checked at
AGREE_SAMPLES = 5
_KEYS = {"name", "urdf", "task_dim", "home", "description", "task_frame", "frozen", "limits", "render"}
#: the keys of [limits] and their units
_LIMIT_KEYS = {"tau_max": "N·m", "qd_max": "rad/s", "q_min": "rad", "q_max": "rad"}

_CACHE: dict = {}


def robot_from_options(name: Optional[str], robot_file) -> Optional[object]:
    """The Robot that ``--robot NAME`` / ``--robot-file FILE`` choose (None when neither is given)."""
    from labkit.model import robot as R

    if robot_file is not None and name is not None:
        raise InputError("give either --robot or --robot-file, not both")
    if robot_file is not None:
        return load_robot_file(robot_file)
    return None if name is None else R.load(name)  # load resolves an alias as spec does


def robot_for_task(name: Optional[str], robot_file, task_file=None, default: str = "planar3r"):
    """The Robot of ``--robot`` or ``--robot-file`` (not both), else the task file's [robot], else ``default``."""
    from labkit.model import robot as R

    rob = robot_from_options(name, robot_file)
    if rob is not None:
        return rob
    given = task_file.robot if task_file is not None else {}
    if "file" in given:
        return load_robot_file(given["file"], given_as=task_file.key("robot", "file") + " =")
    return R.load(given.get("name") or default)


def load_robot_file(path, given_as: str = "--robot-file") -> "object":
    """The checked Robot of a robot file, cached per file, mtime and thread; ``given_as``: how messages name it."""
    path = Path(path).expanduser()
    where = f"{given_as} {path}"
    data = schema.read_toml(path, "robot file", given_as)  # missing, folder, FIFO, loop, BOM, ...
    # per thread, as labkit.model.robot.load: each thread needs its own Pinocchio Data
    key = (str(path.resolve()), path.stat().st_mtime_ns, threading.get_ident())
    if key in _CACHE:
        return _CACHE[key]
    robot = _build(path.resolve(), data, where)
    _CACHE[key] = robot
    return robot


def _build(path: Path, data: dict, where: str):
    from labkit.model.robot import Robot, RobotSpec

    unknown = sorted(set(data) - _KEYS)
    if unknown:
        raise InputError(f"{where}: unknown key{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}; "
                         f"allowed: {', '.join(sorted(_KEYS))}")
    if "urdf" not in data:
        raise InputError(f"{where}: needs urdf = \"FILE.urdf\" (a path relative to the robot file)")
    rel = schema.Text(max_len=4096, what='a path in quotes, urdf = "FILE.urdf"',
                      path=True).check(data["urdf"], f"{where}: urdf")
    urdf = (path.parent / rel).resolve()
    if not urdf.is_file():
        raise InputError(f"{where}: urdf = {data['urdf']!r}: no such file ({urdf}); give the URDF's path "
                         f"relative to the robot file")
    try:  # a regular file that cannot be read as one (/proc/self/mem) or is far too large for a URDF
        with open(urdf, "rb") as f:
            head = f.read(budget.URDF_BYTES + 1)
    except OSError as e:
        raise InputError(f"{where}: urdf = {data['urdf']!r}: cannot read it ({e.strerror or e})") from None
    if len(head) > budget.URDF_BYTES:
        raise InputError(f"{where}: urdf = {data['urdf']!r}: more than {budget.URDF_BYTES} bytes; give the URDF")
    name = schema.Text().check(data.get("name", path.stem), f"{where}: name")
    if "description" in data:
        schema.Text(max_len=1000).check(data["description"], f"{where}: description")
    m = schema.Integer(2, 3, what="2 (the task point's x, y) or 3 (x, y, z), a whole number").check(
        data.get("task_dim", 3), f"{where}: task_dim")
    tf = _table(data, "task_frame", {"link", "offset"}, where, "link = \"NAME\" and offset = [x, y, z] (m)")
    link = schema.Text().check(tf.get("link", "flange"), f"{where}: [task_frame] link")
    offset = _vector(tf.get("offset", [0.0, 0.0, 0.0]), 3, f"{where}: [task_frame] offset", unit="m")
    frozen = _table(data, "frozen", None, where, "joint = value [rad]")
    frozen = {str(k): schema.Number(-_MAX_ABS, _MAX_ABS, unit="rad").check(v, f"{where}: [frozen] {k}")
              for k, v in frozen.items()}
    render = _table(data, "render", {"base_radius", "floor_z"}, where, "base_radius and floor_z (m)")
    render = {k: (schema.Number(0.0, 10.0, positive=True, unit="m") if k == "base_radius" else
                  schema.Number(-100.0, 100.0, unit="m")).check(v, f"{where}: [render] {k}")
              for k, v in render.items()}

    info = _urdf_info(urdf, where)
    _check_inertias(info, where)
    if link not in info["links"]:
        raise InputError(f"{where}: [task_frame] link = {link!r} is not a link of {urdf.name} (links: "
                         f"{', '.join(info['links'])})")
    movable = info["movable"]
    for jn in frozen:
        if jn not in info["joints"]:
            raise InputError(f"{where}: [frozen] {jn}: {urdf.name} has no joint {jn!r} (joints: "
                             f"{', '.join(info['joints']) or 'none'})")
        if jn not in movable:
            raise InputError(f"{where}: [frozen] {jn}: a {info['joints'][jn]} joint does not move; freeze a "
                             f"revolute or prismatic joint ({', '.join(movable)})")
    cont = [j for j in movable if info["joints"][j] == "continuous"]
    if cont:
        raise InputError(f"{where}: joint{'s' if len(cont) > 1 else ''} {', '.join(cont)} of {urdf.name} "
                         f"{'are' if len(cont) > 1 else 'is'} continuous (Pinocchio gives it two coordinates, "
                         f"PyBullet one); make {'them' if len(cont) > 1 else 'it'} revolute with limits")
    active = [j for j in movable if j not in frozen]
    n = len(active)
    if n < m:
        raise InputError(f"{where}: {n} active joint{'s' if n != 1 else ''} cannot move a {m}-D task point")
    home = _vector(data.get("home", [0.0] * n), n, f"{where}: home (one angle per active joint: "
                                                     f"{', '.join(active)})", unit="rad")
    limits = _limits(data.get("limits", {}), n, where)
    spec = RobotSpec(
        name=name, urdf=str(urdf), m=m, frozen=frozen, home=tuple(home),
        home_note=f"home of {path.name}" if "home" in data else "zeros (the robot file gives no home)",
        thesis=f"your robot: {path}", sources=str(data.get("description", f"URDF {urdf}")),
        task_frame=link, task_offset=tuple(offset), limits=limits, render=render, source_file=str(path))
    try:
        robot = Robot(spec)
    except InputError:
        raise
    except Exception as e:  # Pinocchio's own URDF errors: one line
        raise InputError(f"{where}: Pinocchio cannot build {urdf.name}: {str(e).splitlines()[0] if str(e) else e}") from None
    lo, hi = np.asarray(robot.q_min, float), np.asarray(robot.q_max, float)
    out_of = np.flatnonzero((np.asarray(home) < lo - 1e-12) | (np.asarray(home) > hi + 1e-12))
    if out_of.size:  # the pose every command starts from would violate the limits
        j = int(out_of[0])
        raise InputError(f"{where}: home = {np.asarray(home).tolist()}: joint {j + 1} ({active[j]}) is outside its "
                         f"limits [{lo[j]:g}, {hi[j]:g}] rad; give a home within [limits] q_min / q_max")
    for k in ("tau_max", "qd_max"):
        v = getattr(robot, k)
        if not np.all(np.isfinite(v) & (v > 0)):
            raise InputError(f"{where}: {k} = {v.tolist()} from the URDF's <limit> is not positive everywhere; "
                             f"give [limits] {k} = [...] (one value per active joint)")
    if m == 2:
        _check_planar(robot, where)
    check_agreement(robot, where)
    return robot


#: the largest magnitude of a robot file's angles, offsets and limits (fk of a huge angle overflows)
_MAX_ABS = 1e3


def _vector(v, n, what, unit: str = "", positive: bool = False) -> np.ndarray:
    of = schema.Number(0.0 if positive else -_MAX_ABS, _MAX_ABS if not positive else 1e6, positive=positive,
                       unit=unit)
    return np.array(schema.Vector(length=n, of=of).check(v, what))


def _table(data: dict, name: str, keys, where: str, takes: str) -> dict:
    """The table ``[name]`` of the file (empty when absent); unknown keys are refused."""
    t = data.get(name, {})
    if not isinstance(t, dict):
        raise InputError(name=f"{where}: {name}", value=schema.type_name(t), expected=f"a table [{name}] of {takes}")
    extra = sorted(set(t) - set(keys)) if keys is not None else []
    if extra:
        raise InputError(name=f"{where}: [{name}] {extra[0]}", value=None,
                         expected=f"a key of [{name}], which takes {takes}")
    return t


def _limits(lim, n, where) -> dict:
    lim = _table({"limits": lim}, "limits", _LIMIT_KEYS, where, f"{', '.join(_LIMIT_KEYS)}, each \"urdf\" or {n} "
                                                               f"numbers")
    out = {}
    for k, v in lim.items():
        if v == "urdf":
            continue
        if v == "none" and k in ("q_min", "q_max"):
            out[k] = np.full(n, -np.inf if k == "q_min" else np.inf)
            continue
        if isinstance(v, str):
            words = '"urdf", "none"' if k in ("q_min", "q_max") else '"urdf"'
            raise InputError(name=f"{where}: [limits] {k}", value=v, expected=f"{words} or {n} numbers")
        out[k] = _vector(v, n, f"{where}: [limits] {k}", unit=_LIMIT_KEYS[k], positive=k in ("tau_max", "qd_max"))
    if "q_min" in out and "q_max" in out and np.any(out["q_min"] > out["q_max"]):
        raise InputError(f"{where}: [limits] q_min > q_max for some joint")
    return out


def _urdf_info(urdf: Path, where: str) -> dict:
    """Links, joints (name -> type), moving joints in file order, and every link's inertial."""
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as e:
        raise InputError(f"{where}: {urdf.name} is not valid XML ({e})") from None
    if root.tag != "robot":
        raise InputError(f"{where}: {urdf.name} is not a URDF (its root element is <{root.tag}>, not <robot>)")
    links = {el.get("name"): el.find("inertial") for el in root.findall("link")}
    joints = {el.get("name"): el.get("type") for el in root.findall("joint")}
    children = {c.get("link") for el in root.findall("joint") if (c := el.find("child")) is not None}
    movable = [j for j, t in joints.items() if t in ("revolute", "prismatic", "continuous")]
    return {"links": list(links), "inertials": links, "joints": joints, "movable": movable,
            "children": children}


def inertia_problem(ixx, iyy, izz, ixy, ixz, iyz, tol: float = 1e-12) -> Optional[str]:
    """Why an inertia tensor is not physically valid (None if it is): principal moments must be
    ≥ 0 and each at most the sum of the other two.

    Example:
        >>> inertia_problem(1, 1, 1, 0, 0, 0) is None, inertia_problem(1, 1, 3, 0, 0, 0)
        (True, 'principal moments [1, 1, 3] break the triangle inequality (3 > 1 + 1)')
    """
    T = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], float)
    if not np.all(np.isfinite(T)):
        return "it has non-finite entries"
    w = np.linalg.eigvalsh(T)
    scale = max(float(np.max(np.abs(w))), 1e-300)
    shown = "[" + ", ".join(f"{v:.4g}" for v in w) + "]"
    if w[0] < -tol * scale:
        return f"principal moments {shown} are not all ≥ 0 (not positive semi-definite)"
    if w[2] > w[0] + w[1] + tol * scale:
        return f"principal moments {shown} break the triangle inequality ({w[2]:.4g} > {w[0]:.4g} + {w[1]:.4g})"
    return None


def _check_inertias(info: dict, where: str) -> None:
    for name, el in info["inertials"].items():
        if el is None:
            if name in info["children"]:
                raise InputError(f"{where}: link {name!r} has no <inertial>: PyBullet gives such a link 1 kg "
                                 f"and Pinocchio 0 kg; add <inertial> with <mass value=\"0\"/> (a massless "
                                 f"link) or its real mass")
            continue
        mass_el, I_el = el.find("mass"), el.find("inertia")
        try:
            mass = float(mass_el.get("value")) if mass_el is not None else 0.0
            I = [float(I_el.get(k, 0.0)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")] if I_el is not None else [0.0] * 6
        except (TypeError, ValueError):
            raise InputError(f"{where}: link {name!r}: <mass>/<inertia> values must be numbers") from None
        if not (math.isfinite(mass) and mass >= 0):
            raise InputError(f"{where}: link {name!r} has mass {mass:g}: a mass must be ≥ 0")
        why = inertia_problem(*I)
        if why:
            raise InputError(f"{where}: link {name!r}: its inertia is not physically valid: {why}; PyBullet "
                             f"would silently zero it (labkit.model.urdfgen.clip_inertia projects a tensor "
                             f"onto a valid one)")


def _check_planar(robot, where: str) -> None:
    """task_dim = 2 needs the task point to move in the x-y plane only."""
    import pinocchio as pin

    rng = np.random.default_rng(0)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, robot.dof)
        Jf = pin.computeFrameJacobian(robot.model, robot.data, q, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
        if np.max(np.abs(Jf[2])) > 1e-9 * max(np.max(np.abs(Jf[:2])), 1e-12):
            raise InputError(f"{where}: task_dim = 2, but the task point moves along z (∂z/∂q = "
                             f"{np.round(Jf[2], 4).tolist()}); give task_dim = 3, or an arm whose joint axes "
                             f"are along z")


def check_agreement(robot, where: str = "") -> float:
    """Pinocchio's and PyBullet's M(q) and g(q) at :data:`AGREE_SAMPLES` seeded random q (within
    the joint ranges where there are any); returns the worst relative difference, or an InputError."""
    from labkit.sim._bullet import p as pb
    from labkit.sim.plant import PyBulletPlant

    where = where or robot.name
    try:
        plant = PyBulletPlant(robot, floor=False)
    except pb.error as e:
        raise InputError(f"{where}: PyBullet cannot load {robot.urdf_path.name} ({e}; a mesh file it names "
                         f"may be missing)") from None
    rng = np.random.default_rng(7)
    lo = np.where(np.isfinite(robot.q_min), robot.q_min, -np.pi)
    hi = np.where(np.isfinite(robot.q_max), robot.q_max, np.pi)
    worst = 0.0
    with plant:
        for _ in range(AGREE_SAMPLES):
            q = rng.uniform(lo, hi)
            M1, M2 = robot.M(q), plant.mass_matrix(q)
            g1, g2 = robot.g(q), plant.inverse_dynamics(q, np.zeros(robot.dof), np.zeros(robot.dof))
            dM = float(np.max(np.abs(M1 - M2)) / max(np.max(np.abs(M1)), 1e-300))
            dg = float(np.max(np.abs(g1 - g2)) / max(np.max(np.abs(g1)), np.max(np.abs(M1)) * 9.81, 1e-300))
            worst = max(worst, dM, dg)
            if dM > AGREE_TOL or dg > AGREE_TOL:
                raise InputError(
                    f"{where}: Pinocchio and PyBullet disagree on {robot.urdf_path.name} at q = "
                    f"{np.round(q, 3).tolist()}: mass matrix {dM:.2g}, gravity torque {dg:.2g} relative "
                    f"(more than {AGREE_TOL:g}); check for links without <inertial>, mesh-based inertia, "
                    f"or joints PyBullet and Pinocchio read differently")
    return worst
