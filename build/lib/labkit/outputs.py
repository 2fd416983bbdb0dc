"""Where labkit writes files: never over an existing one unless the user said ``--force``.

Every figure or data file labkit writes goes through :func:`claim`, which refuses an existing
path unless writing is wrapped in :func:`allow_overwrite` (what ``--force`` sets).

Example:
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "a.png"
    >>> _ = p.write_text("x")
    >>> try:
    ...     claim(p)
    ... except OverwriteError as e:
    ...     print("refused")
    refused
    >>> with allow_overwrite(True):
    ...     claim(p) == p
    True
"""
from __future__ import annotations

import contextlib
from pathlib import Path

from labkit.errors import InputError

_allow = False


class OverwriteError(InputError):
    """An output file exists and the user did not ask to overwrite it."""


@contextlib.contextmanager
def allow_overwrite(flag: bool = True):
    """Within this block, existing output files may be replaced (``--force``)."""
    global _allow
    old, _allow = _allow, bool(flag)
    try:
        yield
    finally:
        _allow = old


def claim(path) -> Path:
    """``path`` if labkit may write it: its folder is made, an existing file is refused unless
    overwriting is allowed."""
    path = Path(path)
    if path.exists() and not _allow:
        raise OverwriteError(f"{path} exists: rerun with --force to overwrite it, or give another --out folder")
    if path.exists() and path.is_dir():
        raise InputError(f"{path} is a folder, not a file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create the folder for {path}: {e.strerror or e}") from None
    return path
