"""The files of one sweep, written as its points finish: ``sweep-settings.json`` first (a resume must match
it), ``sweep-rows.jsonl`` and ``.csv`` (a row appended and flushed per point), ``sweep.json`` at the end;
an interrupt can at worst cut the last line, which a resume plans again. Every name is claimed first.

Example:
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> st = RowStore(d, {"axes": ["gamma=0:1:2"]}, ["gamma"])
    >>> st.add({"index": 0, "point": {"gamma": 0.0}, "status": "ok", "tf": 0.5})
    >>> sorted(RowStore(d, {"axes": ["gamma=0:1:2"]}, ["gamma"], resume=True).done)
    [0]
"""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Iterable

from labkit import outputs
from labkit.errors import InputError, Param
from labkit.study import causes
from labkit.study.explain import shares_text

SETTINGS = "sweep-settings.json"
ROWS = "sweep-rows.jsonl"
CSV = "sweep-rows.csv"
FINAL = "sweep.json"
#: the CSV columns after the index and the axes
CSV_COLUMNS = ("status", "tf", "cause", "cause_label", "s", "joint", "bound", "joint_path_length", "max_tau_ratio",
               "max_qd_ratio", "final_task_error", "beyond_range", "bounds", "message")


def to_json(obj) -> str:
    """A row (or any result) as JSON, non-finite numbers as null."""
    return json.dumps(outputs.jsonable(obj), allow_nan=False, ensure_ascii=False, default=str)


def _pretty(obj) -> str:
    return json.dumps(json.loads(to_json(obj)), indent=2, ensure_ascii=False) + "\n"


def csv_row(row: dict, axes: list) -> list:
    extra = {"cause_label": causes.LABELS.get(row["cause"], "") if row.get("cause") else "",
             "bounds": shares_text(row["bound_shares"]) if row.get("bound_shares") else ""}
    vals = [row.get("index"), *(row.get("point", {}).get(a) for a in axes), *(extra.get(c, row.get(c)) for c in CSV_COLUMNS)]
    return ["" if v is None else repr(v) if isinstance(v, float) else v for v in vals]


class RowStore:
    """A sweep's files in ``folder``: ``settings``, ``axes`` (CSV columns), ``resume`` (same settings), ``extra``."""

    def __init__(self, folder, settings: dict, axes: list, resume: bool = False, extra: Iterable = ()):
        self.folder = Path(folder)
        self.settings, self.axes = json.loads(to_json(settings)), list(axes)
        self.done: dict[int, dict] = {}
        if resume:
            self._reopen()
        else:
            try:
                for f in [self.folder / n for n in (SETTINGS, ROWS, CSV, FINAL)] + list(extra):
                    outputs.claim(f)
            except outputs.OverwriteError:
                if not (self.folder / SETTINGS).exists():
                    raise
                raise InputError((Param("out", str(self.folder)), " already holds a sweep: continue it with ",
                                  Param("resume", True), ", start it over with ", Param("force", True),
                                  ", or give another folder"), name="out", value=str(self.folder),
                                 expected="a folder without a sweep") from None
        # the files are started by the first finished row: a sweep refused or stopped before one
        # (a step not written yet fails every point alike) leaves nothing to resume, and no file
        self._started = resume

    def _start(self) -> None:  # each file kept on failure or interrupt (keep=True): what a resume reads
        for name, text in ((SETTINGS, _pretty(self.settings)), (ROWS, ""), (CSV, self._csv_text([]))):
            outputs.write_text(self.folder / name, text, keep=True)
        self._started = True

    def _csv_text(self, rows: list, header: bool = True) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerows(([["index", *self.axes, *CSV_COLUMNS]] if header else []) + [csv_row(r, self.axes) for r in rows])
        return buf.getvalue()

    def _reopen(self) -> None:
        f = self.folder / SETTINGS
        if not f.is_file():
            raise InputError((Param("out", str(self.folder)), f": nothing to resume (no {SETTINGS}); run the sweep "
                              "without ", Param("resume", True), " to start it"),
                             name="resume", value=str(self.folder), expected="a folder holding an interrupted sweep")
        try:
            old = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            raise InputError(f"{f}: cannot be read ({e}); start the sweep again with --force") from None
        if old != self.settings:
            diff = sorted(k for k in set(old) | set(self.settings) if old.get(k) != self.settings.get(k))
            raise InputError((Param("out", str(self.folder)), f" holds a sweep with other settings ({', '.join(diff)} "
                              "differ); resume it with the same options, or start this one in another folder "
                              "(or with ", Param("force", True), ")"),
                             name="resume", value=str(self.folder), expected="the settings of the sweep there")
        path = self.folder / ROWS
        for line in (path.read_text(encoding="utf-8") if path.exists() else "").splitlines():
            try:
                r = json.loads(line)
            except ValueError:  # an empty line, or one cut by the interrupt: planned again
                continue
            if isinstance(r, dict) and isinstance(r.get("index"), int):
                self.done[r["index"]] = r
        ordered = [self.done[i] for i in sorted(self.done)]
        with outputs.allow_overwrite(True):  # the files of the sweep being resumed
            outputs.write_text(path, "".join(to_json(r) + "\n" for r in ordered), keep=True)
            outputs.write_text(self.folder / CSV, self._csv_text(ordered), keep=True)

    def add(self, row: dict) -> None:
        """Append one finished row to the JSON lines and the CSV, and flush both to disk."""
        if not self._started:
            self._start()
        self.done[row["index"]] = row
        for name, text in ((ROWS, to_json(row) + "\n"), (CSV, self._csv_text([row], header=False))):
            with open(self.folder / name, "a", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())

    def finish(self, result: dict) -> Path:
        """Write ``sweep.json`` (the whole result) atomically; returns its path."""
        if not self._started:  # a sweep with nothing left to plan
            self._start()
        outputs.write_text(self.folder / FINAL, _pretty(result), keep=True)
        return self.folder / FINAL

    def files(self) -> list:
        return [self.folder / n for n in (SETTINGS, ROWS, CSV)]


def point_matches(row: dict, point: dict) -> bool:
    """Whether a stored row is the given point (a resumed sweep checks every row it keeps)."""
    return json.loads(to_json(row.get("point", {}))) == json.loads(to_json(point))
