"""The one place where labkit's errors become what a user of the command line reads.

Core code raises errors with fields (:mod:`labkit.errors`) and names parameters by their Python
names (``ds``, ``q0_tmax``, ``gamma_mode``), in a message either as the ``name`` field of an
InputError or as a :class:`labkit.errors.Param` reference. This module alone knows the
``--options``: it turns a parameter name (and value) into the option that sets it, and an error
into one line of text. A value that came from a task file is named by its file and key (the
command passes ``names``, e.g. ``{"delta": "t.toml: [method] delta"}``).

Example:
    >>> from labkit.errors import InputError, Param
    >>> option_for("q0_tmax"), option_for("tf")
    ('--q0-tmax', '--tf')
    >>> user_message(InputError(name="ds", value=0.5, expected="a number in (0, 0.1]"))
    '--ds = 0.5: expected a number in (0, 0.1]'
    >>> option_text("q0_policy", "shift"), option_text("gamma_mode", "matrix"), option_text("auto_q0", True)
    ('--shift-path', '--gamma-mode matrix', '--auto-q0')
    >>> e = InputError(("at ", Param("ds", 0.005), " the error grows"), hint=("lower ", Param("ds")))
    >>> user_message(e), str(e)
    ('at --ds 0.005 the error grows; lower --ds', 'at ds=0.005 the error grows; lower ds')
    >>> user_message(InputError(name="delta", value=-3.0, expected="a number ≥ 0"),
    ...              names={"delta": "t.toml: [method] delta"})
    't.toml: [method] delta = -3: expected a number ≥ 0'
"""
from __future__ import annotations

from typing import Optional

from labkit.errors import LabkitError, Message, _fmt

#: Python parameter names whose option is not simply ``--`` + the name with dashes
OPTIONS: dict[str, str] = {
    "path": "--task-file",  # plan(path=...) is what a task file's [path] gives
    "grid": "--topp-grid",  # plan(grid=...): TOPP's grid points (a sweep's axes are --axis)
    # Ch. 3 (labkit track): the weights (w_k, w_k+1) of (3.14) are given together, as --weights
    "wk": "--weights (w_k)", "wk1": "--weights (w_k+1)",
}

#: (parameter, value) pairs that one flag sets (a parameter set True is its own flag)
VALUE_OPTIONS: dict[tuple, str] = {
    ("q0_policy", "shift"): "--shift-path",
    ("q0_policy", "project"): "--auto-q0",
    ("velocity_limits", False): "--no-velocity-limits",
}


def _is_key(name: str) -> bool:
    """A task file's key ('t.toml: [method] delta') or an option already: kept as written."""
    return not name or ":" in name or name.startswith("-") or " " in name


def option_for(name: str) -> str:
    """The command-line option that sets the parameter ``name`` (a task file's key, written as
    ``file: [table] key``, is returned unchanged)."""
    if _is_key(name):
        return name
    return OPTIONS.get(name, "--" + name.replace("_", "-"))


def option_text(name: str, *value) -> str:
    """How the command line sets ``name`` (to ``value``): ``--ds``, ``--ds 0.005``,
    ``--shift-path``; a task file's key reads ``t.toml: [method] delta = 0.5``."""
    if not value:
        return option_for(name)
    v = value[0]
    if _is_key(name):
        return f"{name} = {v if isinstance(v, str) else _fmt(v)}"
    try:
        flag = VALUE_OPTIONS.get((name, v))
    except TypeError:  # an unhashable value (a vector)
        flag = None
    if flag:
        return flag
    if v is True:
        return option_for(name)
    return f"{option_for(name)} {v if isinstance(v, str) else _fmt(v)}"


def namer(names: Optional[dict] = None):
    """The namer (see labkit.errors.Param) of the command line: a parameter by its option, or by
    the task-file key ``names`` gives for it."""
    names = names or {}
    return lambda name, *value: option_text(names.get(name, name), *value)


def user_message(e: LabkitError, names: Optional[dict] = None) -> str:
    """The error as one line for the terminal, with every parameter named as the user set it:
    by its option, or by its task-file key where ``names`` says so."""
    return e.render(namer(names))


def render_messages(obj, names: Optional[dict] = None):
    """``obj`` (a result: dicts, lists, strings) with every :class:`labkit.errors.Message` in it
    said with the command line's options (what ``labkit reproduce`` prints)."""
    if isinstance(obj, Message):
        return obj.render(namer(names))
    if isinstance(obj, dict):
        return {k: render_messages(v, names) for k, v in obj.items()}
    if isinstance(obj, list):
        return [render_messages(v, names) for v in obj]
    return obj

