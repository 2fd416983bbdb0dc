"""Gradescope's ``results.json``, written so that it is always there and always whole.

The path is checked before grading (absent, or a regular file that may be replaced), and a
temporary file beside it is created then and filled with a placeholder of the largest size a
report can take, so a disk that fills up during grading cannot stop the report being written.
At the end the report overwrites the placeholder in place and is renamed over the path: no
reader ever sees half a file, a FIFO or folder put at the path meanwhile is replaced instead of
opened, and nothing is written while any process of the graded code is alive (the caller
writes only after the child's whole process tree is gone).
"""
from __future__ import annotations

import json
import os
import shutil
import stat
from pathlib import Path

from labkit.errors import InputError

#: the largest report: every output is cut to fit (55 checks, twice, at most a few kB each)
RESERVE = 1 * 2**20
#: one test's output at most
MAX_OUTPUT = 4000


def check_path(path, force: bool = False) -> Path:
    """``path`` if a results file may be written there; InputError otherwise."""
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    if st is not None:
        if stat.S_ISDIR(st.st_mode):
            raise InputError(f"--results {p} is a folder; give a file name, e.g. --results {p / 'results.json'}")
        if not stat.S_ISREG(st.st_mode):
            raise InputError(f"--results {p} exists and is not a regular file (a link, a FIFO, a device); "
                             f"give another file name")
        if not force:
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
    """A results path claimed before grading: :meth:`commit` writes the report, :meth:`abort`
    gives the claim up. The placeholder says the grading did not finish."""

    def __init__(self, path, force: bool = False, placeholder: dict | None = None):
        self.path = check_path(path, force)
        from labkit import outputs

        with outputs.allow_overwrite(True):  # check_path applied --force; this takes the name's lock, so a
            outputs.claim(self.path, keep=True)  # second grade into the same results file is refused
        self.tmp = self.path.parent / f".{self.path.name}.labkit-{os.getpid()}-{id(self):x}.tmp"
        flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
        try:
            self.fd = os.open(self.tmp, flags, 0o644)
        except OSError as e:
            raise InputError(f"--results {self.path}: cannot write in {self.path.parent} ({e.strerror})") from None
        body = json.dumps(placeholder or {"score": 0, "output": "labkit grade did not finish", "tests": []})
        try:
            data = body.encode() + b" " * max(0, RESERVE - len(body))
            os.write(self.fd, data)
            os.fsync(self.fd)
        except OSError as e:
            self.abort()
            raise InputError(f"--results {self.path}: cannot reserve {RESERVE >> 10} kB for the report "
                             f"({e.strerror}); free some disk space") from None

    def commit(self, report: dict) -> Path:
        data = (json.dumps(fit(report), indent=2) + "\n").encode()
        if len(data) > RESERVE:
            for t in report.get("tests", []):
                t["output"] = t.get("output", "")[:200]
            data = (json.dumps(report) + "\n").encode()
        os.pwrite(self.fd, data, 0)
        os.ftruncate(self.fd, len(data))
        os.fsync(self.fd)
        os.close(self.fd)
        self.fd = None
        try:
            st = os.lstat(self.path)
            if stat.S_ISDIR(st.st_mode):  # made during grading: the path was checked absent or a file
                shutil.rmtree(self.path)
        except FileNotFoundError:
            pass
        os.replace(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        if self.fd is not None:
            try:
                os.close(self.fd)
            except OSError:
                pass
            self.fd = None
        try:
            os.unlink(self.tmp)
        except OSError:
            pass


def write(report: dict, path, force: bool = False) -> Path:
    """Claim ``path`` and write ``report`` there at once."""
    return ResultsFile(path, force).commit(report)
