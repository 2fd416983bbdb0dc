"""The one place where labkit's errors become what a user of the command line reads.

Core code raises errors with fields (:mod:`labkit.errors`) and names parameters by their Python
names (``ds``, ``q0_tmax``, ``gamma_mode``). This module alone knows the ``--options``: it turns
a parameter name into the option that sets it, and an error into one line of text.

Example:
    >>> from labkit.errors import InputError
    >>> option_for("q0_tmax"), option_for("tf")
    ('--q0-tmax', '--tf')
    >>> user_message(InputError(name="ds", value=0.5, expected="a number in (0, 0.1]"))
    '--ds = 0.5: expected a number in (0, 0.1]'
"""
from __future__ import annotations

from labkit.errors import LabkitError

#: Python parameter names whose option is not simply ``--`` + the name with dashes
OPTIONS: dict[str, str] = {}


def option_for(name: str) -> str:
    """The command-line option that sets the parameter ``name`` (a task file's key, written as
    ``file: [table] key``, is returned unchanged)."""
    if not name or ":" in name or name.startswith("-") or " " in name:
        return name
    return OPTIONS.get(name, "--" + name.replace("_", "-"))


def user_message(e: LabkitError) -> str:
    """The error as one line for the terminal: a field-built message names the option instead
    of the Python parameter; a hand-written message is kept as written."""
    name = getattr(e, "name", None)
    if isinstance(name, str) and getattr(e, "expected", None) is not None and e.args:
        built = e.describe() + (f"; {e.hint}" if e.hint else "")
        if str(e) == built:  # the message came from the fields: say it in option names
            shown = type(e).__new__(type(e))
            for k in e.FIELDS:
                setattr(shown, k, getattr(e, k))
            shown.name = option_for(name)
            return shown.describe() + (f"; {e.hint}" if e.hint else "")
    return str(e)
