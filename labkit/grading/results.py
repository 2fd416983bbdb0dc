"""Gradescope's ``results.json``, written so that it is always there and always whole.

The path is checked before grading (absent, a regular file that may be replaced, or a folder
labkit wrote whole, with ``--force``), and through :func:`labkit.outputs.reserve` it is claimed
and a temporary file beside it is filled with a placeholder of the largest size a report can
take, so a disk that fills up during grading cannot stop the report being written. At the end
the report overwrites the placeholder in place and is renamed over the path: no reader ever
sees half a file, a FIFO put at the path meanwhile is replaced instead of opened, a folder of
the user's put there meanwhile is never removed (one line says so), and nothing is written
while any process of the graded code is alive (the caller writes only after the child's whole
process tree is gone).
"""
from __future__ import annotations

import json
import os
import stat
from pathlib import Path

from labkit.errors import InputError

#: the largest report: every output is cut to fit (55 checks, twice, at most a few kB each)
RESERVE = 1 * 2**20
#: one test's output at most
MAX_OUTPUT = 4000


def check_path(path, force: bool = False) -> Path:
    """``path`` if a results file may be written there; InputError otherwise. A folder at the
    path is refused, unless it is one labkit wrote whole (it holds labkit.outputs.FOLDER_MARK)
    and ``force`` lets it be replaced: a folder of the user's is never removed."""
    from labkit import outputs

    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise outputs.os_error(p, e, "use") from None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            if not os.path.isfile(p / outputs.FOLDER_MARK):
                raise InputError(f"--results {p} is a folder labkit did not write: it is never replaced, even with "
                                 f"--force; give a file name, e.g. --results {p / 'results.json'}")
            if not force:
                raise InputError(f"--results {p} is a folder labkit wrote: pass --force to replace it with the "
                                 f"results file, or give another file name")
        elif not stat.S_ISREG(st.st_mode):
            raise InputError(f"--results {p} exists and is not a regular file (a link, a FIFO, a device); "
                             f"give another file name")
        elif not force:
            raise InputError(f"{p} already exists: not overwritten. Pass --force to replace it, --results OTHER.json "
                             f"to write elsewhere, or --no-results")
    if not p.parent.is_dir():
        raise InputError(f"--results {p}: folder {p.parent} does not exist")
    return p


def fit(report: dict) -> dict:
    """The report with every test output cut to MAX_OUTPUT characters."""
    for t in report.get("tests", []):
        out = t.get("output", "")
        if len(out) > MAX_OUTPUT:
            t["output"] = out[:MAX_OUTPUT - 40] + " … (cut: the message was longer)"
    return report


class ResultsFile:
    """A results path claimed before grading, its room reserved (labkit.outputs.reserve):
    :meth:`commit` writes the report, :meth:`abort` gives the claim up. The placeholder says the
    grading did not finish."""

    def __init__(self, path, force: bool = False, placeholder: dict | None = None):
        from labkit import outputs

        self.path = check_path(path, force)
        body = json.dumps(placeholder or {"score": 0, "output": "labkit grade did not finish", "tests": []})
        with outputs.allow_overwrite(True):  # check_path applied --force; the claim takes the name's lock, so a
            self._file = outputs.reserve(self.path, body.encode(), RESERVE, keep=True)  # second grade is refused

    @property
    def tmp(self) -> Path:
        return self._file.tmp

    def commit(self, report: dict) -> Path:
        data = (json.dumps(fit(report), indent=2) + "\n").encode()
        if len(data) > RESERVE:
            for t in report.get("tests", []):
                t["output"] = t.get("output", "")[:200]
            data = (json.dumps(report) + "\n").encode()
        from labkit import outputs

        with outputs.allow_overwrite(True):  # a folder labkit wrote, checked with --force
            return self._file.commit(data)

    def abort(self) -> None:
        self._file.abort()


def write(report: dict, path, force: bool = False) -> Path:
    """Claim ``path`` and write ``report`` there at once."""
    return ResultsFile(path, force).commit(report)
