"""The typed schema of labkit's input files (task and robot files): :func:`read_toml` reads one (each
way a file cannot be read is its own line), and one checker per kind of value converts a value as
TOML gave it or raises an InputError naming where it sits (``t.toml: [method] gamma``); strict where
Python is lenient: ``true``, ``"0.5"``, a 20-digit integer and ``[1, 2]`` are not numbers.

Example:
    >>> Number(lo=0).check(0.5, "t.toml: [method] gamma")
    0.5
    >>> try:
    ...     Number(lo=0).check(True, "t.toml: [method] gamma")
    ... except InputError as e:
    ...     print(e)
    t.toml: [method] gamma = true: expected a number ≥ 0, not true/false
    >>> Vector(length=2).check([0, 1.5], "t.toml: [path] p0")
    [0.0, 1.5]
"""
from __future__ import annotations

import errno
import math
import os
import stat
import tomllib
import unicodedata
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from labkit import budget
from labkit.errors import InputError

#: integers beyond this cannot all be held by a float exactly (2^53)
EXACT_INT = 2 ** 53


_TYPE_NAMES = ((bool, "true/false"), (int, "an integer"), (float, "a number"), (str, "a string"),
               (list, "an array"), (dict, "a table"))


def type_name(v) -> str:
    """What a TOML value is, in the file's words: 'a string', 'an array', 'true/false', 'a date'."""
    return next((name for t, name in _TYPE_NAMES if isinstance(v, t)), f"a {type(v).__name__}")


def _shown(v):
    """A value as the message shows it: short (a 2 MB string or a deep array is cut)."""
    if isinstance(v, bool):
        return "true" if v else "false"  # as TOML writes it
    if isinstance(v, int) and abs(v) > EXACT_INT:
        return str(v)  # every digit (a float would round it)
    if isinstance(v, str):
        return repr(v if len(v) <= 60 else v[:57] + "...")
    if isinstance(v, (list, dict)):
        text = repr(v) if _depth(v) < 5 else ("[[[...]]]" if isinstance(v, list) else "{...}")
        return text if len(text) <= 60 else text[:57] + "..."
    return v


def _depth(v, limit: int = 6) -> int:
    d = 0
    while isinstance(v, (list, dict)) and d < limit:
        d += 1
        v = next(iter(v.values() if isinstance(v, dict) else v), None)
    return d


def _bad(where: str, v, expected: str) -> InputError:
    return InputError(name=where, value=_shown(v), expected=expected)


# -- reading a file ---------------------------------------------------------------------------------------
def read_toml(path, what: str = "task file", option: str = "--task-file", max_bytes: Optional[int] = None) -> dict:
    """The TOML file ``path`` (a ``what`` given by ``option``) as a dict, or one line saying why not."""
    max_bytes = int(budget.FILE_BYTES * budget.scale()) if max_bytes is None else max_bytes
    p = Path(path)
    shown = f"{option} {p}" if option else str(p)
    if str(path).strip() == "":
        raise InputError(f"{option} '': give the path of a {what}")
    if control_character(str(path)):  # os.stat raises ValueError on a NUL; a newline would split the line
        raise InputError(f"{shown}: the path holds a NUL or control character (a newline, a tab, ...); give the "
                         f"{what}'s path without it", name=option, value=str(path), expected="a path")
    try:
        st = os.stat(p)
    except OSError as e:
        link = f" (a symbolic link to {os.readlink(p)}, which does not exist)" if os.path.islink(p) else ""
        why = {errno.ELOOP: f"a loop of symbolic links; give the {what} itself",
               errno.ENOENT: f"no such file{link}; give the path of a {what}",
               errno.ENAMETOOLONG: "the name is too long"}.get(e.errno or 0, f"cannot read it ({e.strerror or e})")
        raise InputError(f"{shown}: {why}") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{shown}: is a folder; give a {what} (TOML) in it")
    if not stat.S_ISREG(st.st_mode):
        kind = {stat.S_IFIFO: "a FIFO (named pipe): reading it would wait for a writer", stat.S_IFCHR: "a device",
                stat.S_IFBLK: "a device", stat.S_IFSOCK: "a socket"}.get(stat.S_IFMT(st.st_mode), "not a regular file")
        raise InputError(f"{shown}: is {kind}, not a file; give a {what} (TOML)")
    if st.st_size > max_bytes:
        raise InputError(f"{shown}: {st.st_size} bytes, more than a {what} needs (at most {max_bytes}); give the "
                         f"{what} itself")
    try:
        with open(p, "rb") as f:
            raw = f.read(max_bytes + 1)
    except OSError as e:
        raise InputError(f"{shown}: cannot read it ({e.strerror or e})") from None
    if len(raw) > max_bytes:  # a file that grows, or a /proc file that lies about its size
        raise InputError(f"{shown}: more than {max_bytes} bytes; give the {what} itself")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputError(f"{shown}: is UTF-16 text; save it as UTF-8")
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]  # the byte-order mark some editors write
    if b"\x00" in raw:
        raise InputError(f"{shown}: is a binary file, not TOML text; give a {what}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise InputError(f"{shown}: is not UTF-8 text (byte {raw[e.start]:#04x} on line {line}); save it as "
                         f"UTF-8") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InputError(f"{shown}: not valid TOML: {e}") from None
    except RecursionError:
        raise InputError(f"{shown}: arrays or tables nested too deeply for a {what}") from None


# -- values -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Number:
    """The one range check of a number (task and robot files, method parameters, (2.29)'s options): finite,
    in [lo, hi] (``positive``, ``hi_open``: that end excluded); ``unit`` and ``why`` are said in the message."""

    lo: float = -math.inf
    hi: float = math.inf
    positive: bool = False
    unit: str = ""
    what: str = "a number"
    hi_open: bool = False
    why: str = ""

    def describe(self, finite: bool = False) -> str:
        lo, hi = f"{'>' if self.positive else '≥'} {self.lo:g}", f"{'<' if self.hi_open else '≤'} {self.hi:g}"
        if math.isfinite(self.lo) and math.isfinite(self.hi):
            lo, hi = f"in {'(' if self.positive else '['}{self.lo:g},", f"{self.hi:g}{')' if self.hi_open else ']'}"
        rng = " ".join(x for x, end in ((lo, self.lo), (hi, self.hi)) if math.isfinite(end))
        note = "; ".join(x for x in (self.why, "finite" if finite else "") if x)
        return f"{self.what}{' ' + rng if rng else ''}" + (f" [{self.unit}]" if self.unit else "") + (
            f" ({note})" if note else "")

    def check(self, v, where: str) -> float:
        """``v`` as a float: ``true``, ``"0.5"``, ``[1]`` and an integer a float cannot hold exactly are refused."""
        d = self.describe()
        if isinstance(v, bool):
            raise _bad(where, v, f"{d}, not true/false")
        if isinstance(v, int) and abs(v) > EXACT_INT:
            raise _bad(where, v, f"{d}; an integer of {len(str(abs(v)))} digits is more than a number can hold exactly")
        try:
            x = None if isinstance(v, (str, bytes, list, tuple, dict)) else float(v)
        except (TypeError, ValueError, OverflowError):
            x = None
        if x is None:
            raise _bad(where, v, f"{d}, not {type_name(v)}" + (" (write it without quotes)"
                                                               if isinstance(v, str) and numeric(v) else ""))
        if not math.isfinite(x):
            raise _bad(where, x, self.describe(finite=True))
        if x < self.lo or x > self.hi or (self.positive and x == self.lo) or (self.hi_open and x == self.hi):
            raise _bad(where, x, d)
        return x


def numeric(s: str) -> bool:
    """Whether Python reads ``s`` as a number (a quoted number in a file, a cell formatted as one)."""
    try:
        float(s)
        return True
    except ValueError:
        return False


@dataclass(frozen=True)
class Integer:
    """A whole number in [lo, hi] (2.0 is refused: TOML writes 2)."""

    lo: int = -EXACT_INT
    hi: int = EXACT_INT
    what: str = "a whole number"

    def check(self, v, where: str) -> int:
        d = f"{self.what} in [{self.lo}, {self.hi}]"
        if isinstance(v, bool) or not isinstance(v, int):
            raise _bad(where, v, f"{d}, not {type_name(v)}")
        if not self.lo <= v <= self.hi:
            raise _bad(where, v, d)
        return v


@dataclass(frozen=True)
class Flag:
    """true or false."""

    def check(self, v, where: str) -> bool:
        if not isinstance(v, bool):
            raise _bad(where, v, f"true or false, not {type_name(v)}" + (" (write it without quotes)" if
                                                                         v in ("true", "false") else ""))
        return v


@dataclass(frozen=True)
class Text:
    """A non-empty string of at most ``max_len`` characters; with ``path``, no NUL or control character."""

    max_len: int = 200
    what: str = "a string in quotes"
    path: bool = False

    def check(self, v, where: str) -> str:
        if not isinstance(v, str):
            raise _bad(where, v, f"{self.what}, not {type_name(v)}")
        if not v.strip():
            raise _bad(where, v, f"{self.what}, not empty")
        if len(v) > self.max_len:
            raise _bad(where, v, f"{self.what} of at most {self.max_len} characters")
        if self.path and control_character(v):
            raise _bad(where, v, f"{self.what} without NUL or control characters (a newline, a tab, ...)")
        return v.strip()


def is_control(ch: str) -> bool:
    """Whether ``ch`` is a control character or a line or paragraph separator: what would split a line
    that shows it (a surrogate, a byte of a non-UTF-8 file name, is not one)."""
    return unicodedata.category(ch) in ("Cc", "Zl", "Zp")


def control_character(text: str) -> bool:
    """Whether ``text`` holds a character :func:`is_control` names."""
    return any(is_control(ch) for ch in str(text))


@dataclass(frozen=True)
class Choice:
    """One of ``choices`` (a string; matched without regard to case, returned as listed)."""

    choices: tuple

    def check(self, v, where: str) -> str:
        listed = ", ".join(f'"{c}"' for c in self.choices)
        if not isinstance(v, str):
            raise _bad(where, v, f"one of {listed}, not {type_name(v)}")
        for c in self.choices:
            if v.strip().lower() == str(c).lower():
                return c
        raise _bad(where, v, f"one of {listed}")


@dataclass(frozen=True)
class Vector:
    """An array of numbers (each checked by ``of``) of ``length`` entries (or one of ``lengths``) when given."""

    length: Optional[int] = None
    lengths: tuple = ()
    of: Number = Number()
    what: str = ""

    def describe(self) -> str:
        n = (f"{self.length} " if self.length is not None else
             " or ".join(str(k) for k in self.lengths) + " " if self.lengths else "")
        return self.what or f"an array of {n}numbers" + (f" ({self.of.describe()} each)"
                                                         if self.of != Number() else "")

    def check(self, v, where: str) -> list:
        d = self.describe()
        if not isinstance(v, list):
            raise _bad(where, v, f"{d}, not {type_name(v)}")
        if (self.length is not None and len(v) != self.length) or (self.lengths and len(v) not in self.lengths):
            raise _bad(where, v, f"{d}, not {len(v)} entr{'y' if len(v) == 1 else 'ies'}")
        out = []
        for i, x in enumerate(v):
            if isinstance(x, (list, dict)):
                raise _bad(where, v, f"{d}: entry {i + 1} is {type_name(x)}")
            out.append(self.of.check(x, f"{where}[{i + 1}]"))
        return out


@dataclass(frozen=True)
class Points:
    """``min_points`` to ``max_points`` points, each a :class:`Vector` of ``dims`` coordinates, all of one length."""

    min_points: int = 2
    max_points: int = 10_000
    dims: tuple = (2, 3)

    def check(self, v, where: str) -> list:
        d = f"an array of {self.min_points} to {self.max_points} points, each [x, y] or [x, y, z]"
        if not isinstance(v, list):
            raise _bad(where, v, f"{d}, not {type_name(v)}")
        if not self.min_points <= len(v) <= self.max_points:
            raise _bad(where, f"{len(v)} points", d)
        pts = [Vector(lengths=self.dims).check(p, f"{where}[{i + 1}]") for i, p in enumerate(v)]
        if len({len(p) for p in pts}) > 1:
            raise _bad(where, v, f"{d}, all of one dimension")
        return pts
