"""The TOML task file, one typed schema for both chapters: a path, optionally robot and q0, the method
and its parameters, and per chapter the limits (``labkit plan``) or the timing law and controller
(``labkit track``). One reader (:func:`load_task_file`), one writer (:func:`dump_task_file`); every
key in ``docs/task-file.md`` (a test checks it lists :data:`KEYS`), examples in ``examples/``.

Example:
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "t.toml"
    >>> _ = f.write_text('[path]\\ntype = "line"\\np0 = [0, 0]\\np1 = [0.3, 0.4]\\n[timing]\\nlaw = "bang-bang"\\nt_f = 1.0\\n')
    >>> t = load_task_file(f)
    >>> t.path.length, t.timing, t.chapters()
    (0.5, {'law': 'bang-bang', 't_f': 1.0}, [3])
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from labkit import methods, outputs, schema
from labkit.errors import InputError, UnknownNameError
from labkit.paths.geometry import CartesianPath, from_spec

__all__ = ["TaskFile", "Key", "KEYS", "TABLES", "load_task_file", "dump_task_file"]


@dataclass(frozen=True)
class Key:
    """One key of a task file: table, type, unit, default and meaning (``docs/task-file.md`` is written from these)."""

    table: str
    name: str
    kind: str  #: "string", "number", "positive", "fraction", "boolean", "vector", "choice"
    unit: str = ""
    default: str = ""  #: what applies when the key is absent, in words
    help: str = ""
    choices: tuple = ()


#: the tables, in file order: (chapter that reads it, or None for both; what it holds)
TABLES = {
    "robot": (None, "the robot and its start configuration"),
    "path": (None, "the Cartesian path x(s) (required)"),
    "method": (None, "the method's name and parameters; [method.NAME] sub-tables (Ch. 3) hold one method's values"),
    "limits": (2, "the fraction of the robot's limits TOPP imposes"),
    "timing": (3, "the rest-to-rest timing law along the path (3.30)-(3.33)"),
    "controller": (3, "the sample time and the task PD gains of (3.12)"),
}

#: every key of the fixed tables ([path]: labkit.paths.geometry; [method]: the method records)
KEYS = [
    Key("robot", "name", "string", default="plan: planar3r; track: planar3r-hs (or --robot)",
        help="a robot registry name (labkit robots)"),
    Key("robot", "file", "string", default="— (or --robot-file)",
        help="your own robot: a robot file (TOML, docs/robots.md), relative to the task file; instead of name"),
    Key("robot", "q0", "vector", "rad", default="the robot's home configuration (or --q0)",
        help="start configuration, one value per active joint; f(q0) must be within 5 cm of x(0)"),
    Key("method", "name", "string", default="plan: acc; track: mbpd (or --method)",
        help="the method; its parameters are the other keys of [method]"),
    # (0, 1] is checked by labkit.ch2.plan, which names the file's key or the option
    Key("limits", "tau_scale", "positive", default="1", help="fraction of τ_max TOPP imposes, in [0.001, 1]"),
    Key("limits", "qd_scale", "positive", default="1", help="fraction of q̇_max TOPP imposes, in [0.001, 1]"),
    Key("limits", "velocity_limits", "boolean", default="true (a named task: its setting)",
        help="impose |q̇| ≤ q̇_max (2.7) as well as the torque bounds"),
    Key("timing", "law", "choice", default="required by track", help="the speed profile along the path",
        choices=("trapezoid", "bang-bang")),
    Key("timing", "v_max", "positive", "m/s", default="—", help="peak speed of a trapezoid (3.31)"),
    Key("timing", "a_max", "positive", "m/s²", default="—", help="acceleration of both ramps (3.31)"),
    Key("timing", "t_f", "positive", "s", default="—",
        help="motion time (3.32): with v_max or a_max for a trapezoid, alone for bang-bang"),
    Key("controller", "ts", "positive", "s", default="0.01 (the thesis' LWR value)",
        help="sample time T_s of the control loop"),
    Key("controller", "kp", "positive", "1/s²", default="300 (the thesis' LWR value)", help="K_p = kp·I of (3.12)"),
    Key("controller", "kd", "positive", "1/s", default="50 (the thesis' LWR value)", help="K_d = kd·I of (3.12)"),
]
_BY_TABLE = {t: {k.name: k for k in KEYS if k.table == t} for t in TABLES}


@dataclass
class TaskFile:
    """A task file as read: the path (built and as data), each table a checked dict; ``t["path"]`` is ``t.path``."""

    source: str  #: the file name as given (messages name keys as ``source: [table] key``)
    path: CartesianPath
    path_spec: dict
    robot: dict = field(default_factory=dict)
    method: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    controller: dict = field(default_factory=dict)

    def __getitem__(self, key: str):
        return getattr(self, key)

    def key(self, table: str, name: str = "") -> str:
        """How messages name a value of the file: ``'t.toml: [method] damping'``."""
        return f"{self.source}: [{table}]" + (f" {name}" if name else "")

    @property
    def stem(self) -> str:
        return Path(self.source).stem

    def chapters(self) -> list[int]:
        """The chapters its chapter-specific tables belong to ([limits]: 2; [timing], [controller]: 3)."""
        return sorted({ch for t, (ch, _) in TABLES.items() if ch is not None and getattr(self, t)})

    def ignored_by(self, chapter: int) -> list[str]:
        """The tables present that a command of ``chapter`` does not read."""
        return [t for t, (ch, _) in TABLES.items() if ch not in (None, chapter) and getattr(self, t)]


def _bad(where: str, table: str, key: str, value, expected: str):
    return InputError(name=f"{where}: [{table}] {key}", value=value, expected=expected)


def _checker(k: Key):
    """The :mod:`labkit.schema` checker of key ``k``'s kind."""
    unit = k.unit
    return {
        "string": lambda: schema.Text(),
        "boolean": lambda: schema.Flag(),
        "choice": lambda: schema.Choice(k.choices),
        "vector": lambda: schema.Vector(of=schema.Number(-1e3, 1e3, unit=unit), what="an array of numbers"
                                        + (f" [{unit}]" if unit else "") + " (each within ±1000)"),
        "number": lambda: schema.Number(unit=unit, what="a finite number"),
        "positive": lambda: schema.Number(0.0, positive=True, unit=unit),
        "fraction": lambda: schema.Number(0.0, 1.0, positive=True, what="a fraction of the nominal limit"),
    }[k.kind]()


def _check_value(where: str, k: Key, v):
    """``v`` of key ``k`` by the typed schema (true, "0.5", 20 digits, [1, 2] are no number), else InputError."""
    out = _checker(k).check(v, f"{where}: [{k.table}] {k.name}")
    if k.kind == "vector" and not out:
        raise _bad(where, k.table, k.name, v, "a non-empty array of numbers")
    return out


def _check_table(where: str, table: str, data: dict) -> dict:
    keys = _BY_TABLE[table]
    extra = sorted(set(data) - set(keys))
    if extra:
        raise _bad(where, table, extra[0], data[extra[0]],
                   "a key of [" + table + "]; allowed: " + ", ".join(
                       f"{k.name} ({k.help})" if table == "limits" else k.name for k in keys.values()))
    return {name: _check_value(where, keys[name], v) for name, v in data.items()}


def _method_value(where: str, table: str, key: str, v):
    """A method parameter as given (its record checks the range): a string, true/false, or a float-sized number."""
    if isinstance(v, (bool, str)):
        return v
    if isinstance(v, (int, float)):
        return schema.Number().check(v, f"{where}: [{table}] {key}")
    raise _bad(where, table, key, schema._shown(v), f"a finite number, a string or true/false, not "
                                                    f"{schema.type_name(v)}")


def _check_method(where: str, data: dict) -> dict:
    """[method]: an optional ``name``, parameters, [method.NAME] sub-tables (the running command checks which)."""
    if "name" in data and not isinstance(data["name"], str):
        from labkit.methods import names  # the records (loaded on this error path only)

        raise _bad(where, "method", "name", data["name"],
                   'name = "<method>" in quotes (Ch. 2: ' + ", ".join(f'"{n}"' for n in names(2))
                   + '; Ch. 3: ' + ", ".join(f'"{n}"' for n in names(3)) + ")")
    out: dict = {}
    for key, v in data.items():
        if key == "name":
            try:
                out[key] = methods.get(v).name  # any chapter's; the command says if it is not one of its own
            except UnknownNameError as e:
                raise InputError(f"{where}: [method] name: {e}") from None
        elif isinstance(v, dict):
            out[key] = {k: _method_value(where, f"method.{key}", k, x) for k, x in v.items()}
        else:
            out[key] = _method_value(where, "method", key, v)
    return out


def _check_task(data: dict, where: str) -> TaskFile:
    extra = sorted(set(data) - set(TABLES))
    if extra:
        raise InputError(name=f"{where}: [{extra[0]}]", value=None,
                         expected="one of the tables [" + "], [".join(TABLES) + "] (unknown: "
                         + ", ".join(extra) + "; allowed: the tables of docs/task-file.md)")
    for t in TABLES:
        if t in data and not isinstance(data[t], dict):
            raise InputError(name=f"{where}: {t}", value=data[t], expected=f"a table [{t}]")
    if "path" not in data:
        raise InputError(name=f"{where}: [path]", value=None,
                         expected='a [path] table (e.g. type = "line", p0 = [0.0, 1.2], p1 = [0.75, 0.2])')
    try:
        path = from_spec(data["path"])
    except InputError as e:
        raise InputError(f"{where}: [path] {e}") from None
    robot = _check_table(where, "robot", dict(data.get("robot", {})))
    if robot and "name" not in robot and "file" not in robot:
        raise InputError(f'{where}: [robot] needs name = "<registry name>" (planar3r, planar3r-hs, ur10, lwr4) '
                         f'or file = "<robot file>.toml"', name=f"{where}: [robot] name", value=None,
                         expected="a robot registry name")
    if "name" in robot and "file" in robot:
        raise InputError(name=f"{where}: [robot] file", value=robot["file"],
                         expected="either [robot] name (a registered robot) or file (your own), not both")
    if "file" in robot:  # read by the command (labkit.model.robotfile.robot_for_task); a path from here
        if not robot["file"].strip():
            raise _bad(where, "robot", "file", robot["file"], "the path of a robot file (TOML)")
        robot["file"] = str(Path(where).expanduser().parent / Path(robot["file"]).expanduser())
    if "name" in robot:
        from labkit.model.robot import spec as robot_spec  # no model is built: the registry knows m

        try:
            m = robot_spec(robot["name"]).m
        except UnknownNameError as e:
            raise InputError(f"{where}: [robot] name: {e}") from None
        if m != path.m:
            raise InputError(name=f"{where}: [robot] name", value=robot["name"],
                             expected=f"a robot whose task has the path's {path.m} coordinates "
                                      f"({robot['name']!r} has a {m}-D task)")
    return TaskFile(source=where, path=path, path_spec=dict(data["path"]), robot=robot,
                    method=_check_method(where, dict(data.get("method", {}))),
                    **{t: _check_table(where, t, dict(data.get(t, {}))) for t in ("limits", "timing", "controller")})


def load_task_file(path) -> TaskFile:
    """Read and check a TOML task file (docs/task-file.md): the fixed tables' keys here (type, range,
    unknown keys), a method's parameters by the command that runs it. InputError names file, table, key."""
    p = Path(path)
    data = schema.read_toml(p, "task file", "--task-file")  # missing, folder, FIFO, device, loop, BOM, size
    return _check_task(data, str(path))


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise InputError(name="value", value=v, expected="a number, string, boolean or list for a task file")


def dump_task_file(path, path_spec, robot=None, method=None, limits=None, timing=None,
                   controller=None) -> Path:
    """Write a task file :func:`load_task_file` reads back (dict values of ``method``: ``[method.NAME]``)."""
    if isinstance(path_spec, CartesianPath):
        path_spec = path_spec.to_spec()
    data = {"robot": robot or {}, "path": path_spec, "method": method or {}, "limits": limits or {},
            "timing": timing or {}, "controller": controller or {}}
    _check_task({k: v for k, v in data.items() if v or k == "path"}, "task")
    lines = []
    for table in TABLES:  # a table's own values, then its sub-tables [table.NAME]
        flat = {k: v for k, v in data[table].items() if not isinstance(v, dict)}
        sections = ([(table, flat)] if flat else []) + [(f"{table}.{k}", v) for k, v in data[table].items()
                                                        if isinstance(v, dict)]
        for head, values in sections:
            lines += [f"[{head}]", *(f"{k} = {toml_value(v)}" for k, v in values.items()), ""]
    return outputs.write_text(path, "\n".join(lines))

