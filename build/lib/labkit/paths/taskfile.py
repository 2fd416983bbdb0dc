"""The TOML task file: a path, optionally the robot and q0, the method and its parameters, the
limits. One reader (:func:`load_task_file`) and one writer (:func:`dump_task_file`).

Task file format (TOML; only ``[path]`` is required)::

    # my_task.toml
    [robot]                 # optional: name = a registry name; q0 = start configuration
    name = "planar3r"
    q0 = [0.7853981634, 0.7853981634, 0.7853981634]

    [path]                  # required: a path spec, see from_spec
    type = "line"
    p0 = [0.0, 1.2]
    p1 = [0.75, 0.2]

    [method]                # optional: name and the method's parameters (passed on as given)
    name = "acc"
    gamma = 0.8
    delta2 = 0.1

    [limits]                # optional: tau_scale, qd_scale (fractions in (0, 1]), velocity_limits (bool)
    tau_scale = 0.95
    qd_scale = 0.95
    velocity_limits = true

The ``[path]`` keys of each path type are listed in :mod:`labkit.paths.geometry`.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

from labkit.errors import InputError
from labkit.paths.geometry import CartesianPath, _num, from_spec

__all__ = ["load_task_file", "dump_task_file"]


_TASK_TABLES = ("robot", "path", "method", "limits")
_LIMIT_KEYS = {"tau_scale": "fraction in (0, 1]", "qd_scale": "fraction in (0, 1]", "velocity_limits": "true/false"}


def _check_task(data: dict, where: str) -> dict:
    extra = sorted(set(data) - set(_TASK_TABLES))
    if extra:
        raise InputError(f"{where}: unknown table(s) {', '.join(extra)}; allowed: "
                         f"[{'], ['.join(_TASK_TABLES)}]")
    for t in _TASK_TABLES:
        if t in data and not isinstance(data[t], dict):
            raise InputError(f"{where}: {t} must be a table [{t}], got {data[t]!r}")
    if "path" not in data:
        raise InputError(f"{where}: the task file needs a [path] table (e.g. type = \"line\", "
                         f"p0 = [0.0, 1.2], p1 = [0.75, 0.2])")
    path = from_spec(data["path"])
    out = {"path": path, "path_spec": dict(data["path"]), "robot": {}, "method": {}, "limits": {}}
    rob = dict(data.get("robot", {}))
    if rob:
        if not isinstance(rob.get("name"), str):
            raise InputError(f"{where}: [robot] needs name = \"<registry name>\" "
                             f"(planar3r, planar3r-hs, ur10, lwr4)")
        from labkit.model.robot import spec as robot_spec  # no model is built: the registry knows m

        m = robot_spec(rob["name"]).m
        if m != path.m:
            raise InputError(f"{where}: robot {rob['name']!r} has a {m}-D task but the path has "
                             f"{path.m} coordinates")
        extra = sorted(set(rob) - {"name", "q0"})
        if extra:
            raise InputError(f"{where}: [robot] unknown key(s) {', '.join(extra)}; "
                             f"allowed: name, q0")
        if "q0" in rob:
            try:
                q0 = np.asarray(rob["q0"], float)
            except (TypeError, ValueError):
                raise InputError(f"{where}: [robot] q0 must be a list of numbers") from None
            if q0.ndim != 1 or not np.all(np.isfinite(q0)):
                raise InputError(f"{where}: [robot] q0 must be a list of finite numbers")
    out["robot"] = rob
    meth = dict(data.get("method", {}))
    if meth and not isinstance(meth.get("name"), str):
        raise InputError(f"{where}: [method] needs name = \"<method>\" "
                         f"(e.g. \"acc\", \"wpv\", \"pgv\")")
    out["method"] = meth
    lim = dict(data.get("limits", {}))
    for key, val in lim.items():
        if key not in _LIMIT_KEYS:
            raise InputError(f"{where}: [limits] unknown key {key!r}; allowed: "
                             + ", ".join(f"{k} ({v})" for k, v in _LIMIT_KEYS.items()))
        if key == "velocity_limits":
            if not isinstance(val, bool):
                raise InputError(f"{where}: [limits] velocity_limits must be true or false")
        else:
            _num(val, key, f"{where} [limits]", positive=True)  # > 1 is refused by labkit.ch2.plan
    out["limits"] = lim
    return out


def load_task_file(path) -> dict:
    """Read a TOML task file (format in the module docstring).

    Returns ``{"path": CartesianPath, "path_spec": dict, "robot": dict, "method": dict,
    "limits": dict}`` (empty dicts for absent tables). Malformed files raise InputError.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"task file {str(p)!r} does not exist")
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"task file {str(p)!r} is not valid TOML: {e}") from None
    except UnicodeDecodeError:
        raise InputError(f"task file {str(p)!r} is not UTF-8 text") from None
    return _check_task(data, f"task file {p.name}")


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise InputError(f"cannot write {v!r} ({type(v).__name__}) to a task file")


def dump_task_file(path, path_spec, robot=None, method=None, limits=None) -> Path:
    """Write a task file that :func:`load_task_file` reads back (flat tables only)."""
    if isinstance(path_spec, CartesianPath):
        path_spec = path_spec.to_spec()
    data = {"robot": robot or {}, "path": path_spec, "method": method or {}, "limits": limits or {}}
    _check_task({k: v for k, v in data.items() if v or k == "path"}, "task")
    lines = []
    for table in _TASK_TABLES:
        if not data[table]:
            continue
        lines.append(f"[{table}]")
        lines += [f"{k} = {_toml_value(v)}" for k, v in data[table].items()]
        lines.append("")
    p = Path(path)
    p.write_text("\n".join(lines), encoding="utf-8")
    return p
