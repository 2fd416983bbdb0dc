"""How labkit reads a number a user typed: one syntax for every option and every value inside one.
Python's readers disagree (``float("1_000")`` is 1000, ``float("５")`` is 5), so here a number is
ASCII: an optional sign, digits with an optional point and exponent, or ``nan`` / ``inf`` (which the
options' ranges refuse), blanks around it dropped; a whole number is digits with an optional sign.

Example:
    >>> number(" 0.5 "), number("1e-3"), whole("+31")
    (0.5, 0.001, 31)
    >>> for text in ("1_000", "0x10", "1e", "５"):
    ...     try:
    ...         number(text)
    ...     except ValueError as e:
    ...         print(e)
    '1_000' is not a number: write it without _ separators (1000)
    '0x10' is not a number: write it in decimal digits
    '1e' is not a number: the exponent has no digits (1e3, 1e-3)
    '５' is not a number: write it in ASCII digits 0-9
"""
from __future__ import annotations

import re
import unicodedata

#: a decimal number as labkit reads it (after the blanks around it are dropped)
DECIMAL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z", re.ASCII)
#: a whole number
WHOLE = re.compile(r"[+-]?\d+\Z", re.ASCII)
_SPECIAL = ("nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity")


def hint(text: str, integer: bool = False) -> str | None:
    """What is wrong with ``text`` as a (whole) number: None when labkit reads it, "" when it is plainly
    not one (``abc``), else the reason ("write it in ASCII digits 0-9")."""
    s = str(text).strip()
    if (WHOLE if integer else DECIMAL).match(s) or (not integer and s.lower() in _SPECIAL):
        return None
    if any(not ch.isascii() and unicodedata.category(ch) == "Nd" for ch in s):
        return "write it in ASCII digits 0-9"
    if "_" in s and (WHOLE if integer else DECIMAL).match(s.replace("_", "")):
        return f"write it without _ separators ({s.replace('_', '')})"
    if re.match(r"[+-]?0[xXoObB]", s):
        return "write it in decimal digits"
    if re.match(r"[+-]?(?:\d+\.?\d*|\.\d+)[eE][+-]?\Z", s, re.ASCII):
        return "the exponent has no digits (1e3, 1e-3)"
    return ""


def why_not(text: str, integer: bool = False) -> str | None:
    """Why ``text`` is not a number (a whole one with ``integer``) as labkit reads it, or None."""
    h = hint(text, integer)
    if h is None:
        return None
    shown = repr(str(text).strip() or str(text))
    if not str(text).strip():
        return f"{shown} is empty: give a {'whole ' if integer else ''}number"
    if integer and not h and DECIMAL.match(str(text).strip()):
        return f"{shown} is not a whole number (such as 1000)"
    return f"{shown} is not a {'whole ' if integer else ''}number" + (f": {h}" if h else "")


def number(text, integer: bool = False):
    """``text`` as a float (an int with ``integer``); ValueError saying why it is not one otherwise."""
    why = why_not(text, integer)
    if why is not None:
        raise ValueError(why)
    return (int if integer else float)(str(text).strip())


def whole(text) -> int:
    return number(text, integer=True)
