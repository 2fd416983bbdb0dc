"""Gradescope's ``results.json``, always there and always whole: claimed before grading with its
room taken (:func:`labkit.outputs.reserve`), written over the placeholder at the end, once the
graded code's whole process tree is gone.
"""
from __future__ import annotations

import json
from pathlib import Path

from labkit.errors import InputError

#: the largest report: every check twice (practice feedback and hidden), each output cut to MAX_OUTPUT
RESERVE = 1 * 2**20
#: one test's output at most
MAX_OUTPUT = 4000


def _cut(text: str, limit: int = MAX_OUTPUT) -> str:
    return text if len(text) <= limit else text[:limit - 40] + " … (cut: the message was longer)"


def fit(report: dict) -> dict:
    """The report with every test output and every line of the top-level output cut to MAX_OUTPUT."""
    for t in report.get("tests", []):
        if "output" in t:
            t["output"] = _cut(t["output"])
    if isinstance(report.get("output"), str):
        report["output"] = "\n".join(_cut(line) for line in report["output"].split("\n"))
    return report


def encode(report: dict) -> bytes:
    """results.json's bytes within RESERVE: :func:`fit`, and if still too large outputs of 200 characters."""
    data = (json.dumps(fit(report), indent=2) + "\n").encode()
    if len(data) > RESERVE:
        for t in report.get("tests", []):
            t["output"] = _cut(t.get("output", ""), 200)
        data = (json.dumps(report) + "\n").encode()
    return data


def written_by_labkit(path) -> bool:
    """Whether ``path`` is a results.json of labkit's grader (which the default ``./results.json``
    may replace; anything else there is the user's)."""
    from labkit import outputs

    data = outputs.read_regular(path, RESERVE)
    try:
        d = json.loads(data) if data is not None else None
    except (ValueError, RecursionError):
        return False
    return isinstance(d, dict) and isinstance(d.get("extra_data"), dict) and "labkit" in d["extra_data"]


class ResultsFile:
    """A results path claimed before grading, its room reserved; the placeholder says the grading
    did not finish until :meth:`commit`."""

    def __init__(self, path, force: bool = False, placeholder: dict | None = None):
        from labkit import outputs

        body = json.dumps(placeholder or {"score": 0, "output": "labkit grade did not finish", "tests": []})
        try:  # the claim takes the name's lock: a second grade into it is refused
            with outputs.allow_overwrite(force, named_by="--results file"):
                self._file = outputs.reserve(path, body.encode(), RESERVE, keep=True)
        except outputs.OverwriteError:
            raise InputError(f"{path} exists: pass --force to replace it, --results OTHER.json to write elsewhere, "
                             f"or --no-results") from None
        self.path = self._file.path

    def commit(self, report: dict) -> Path:
        return self._file.commit(encode(report))

    def abort(self) -> None:
        self._file.abort()


def write(report: dict, path, force: bool = False) -> Path:
    return ResultsFile(path, force).commit(report)
