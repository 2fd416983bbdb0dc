"""Run scenarios one after the other: each result written as JSON beside its figures, a failing
scenario reported with its error while the rest go on.

Example (no scenario computed: a registry of one that fails):
    >>> import tempfile, pathlib
    >>> from labkit.scenarios import Scenario
    >>> def broken(full, out):
    ...     raise ValueError("no such path")
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> [e] = run_all({"x": Scenario("x", "a broken one", broken)}, full=False, out=out)
    >>> e["status"], e["reason"]
    ('failed', 'ValueError: no such path')
"""
from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Callable, Optional

from labkit import outputs
from labkit.errors import LabkitError
from labkit.report import compare


class Progress:
    """What a run tells whoever watches it (the CLI draws bars on a terminal, lines when piped)."""

    def scenario_start(self, i: int, n: int, name: str, title: str) -> None: ...

    def scenario_end(self, i: int, n: int, entry: dict) -> None: ...

    def steps_start(self, label: str, total: int) -> None: ...

    def step(self) -> None: ...

    def steps_end(self) -> None: ...


def write_json(path: Path, obj) -> Path:
    """``obj`` as indented JSON at ``path``, atomically (numpy and non-finite made JSON: labkit.outputs.jsonable)."""
    return outputs.write_json(path, outputs.jsonable(obj))


def outputs_of(names, out: Path) -> list[Path]:
    """The files a run into ``out`` writes besides the figures (claimed before any work)."""
    return [out / f"{n}.json" for n in names]


def run_one(sc, full: bool, out: Optional[Path], render: Callable = lambda r: r) -> dict:
    """One scenario: its result, status and wall time; an exception becomes a failed entry."""
    fig_dir = None if out is None else out / sc.name
    t0 = time.perf_counter()
    entry = {"name": sc.name, "title": sc.title, "result": None, "error": None}
    try:
        res = render(sc.fn(full=full, out=fig_dir))
        entry["result"] = outputs.jsonable(res)
    except Exception as e:  # noqa: BLE001 - one scenario's bug must not stop the others
        entry["error"] = f"{type(e).__name__}: {e}"
        if not isinstance(e, LabkitError):  # a labkit error says it all; a bug's traceback is kept
            entry["traceback"] = traceback.format_exc(limit=8)
    entry["seconds"] = time.perf_counter() - t0
    entry.update(compare.verdict(entry["result"] or {}, entry["error"]))
    entry["pairs"] = compare.pairs(entry["result"]) if entry["result"] else []
    entry["figures"] = list((entry["result"] or {}).get("figures", []))
    if fig_dir is not None and fig_dir.is_dir() and not any(fig_dir.iterdir()):
        fig_dir.rmdir()
    if out is not None:
        entry["json"] = str(write_json(out / f"{sc.name}.json", {k: v for k, v in entry.items()
                                                                    if k != "traceback"}))
    return entry


def run_all(scenarios: dict, full: bool, out: Optional[Path], progress: Optional[Progress] = None,
            render: Callable = lambda r: r) -> list[dict]:
    """Every scenario (name -> Scenario) in order, with progress over them and (:func:`labkit.scenarios.steps`) in."""
    from labkit import scenarios as S

    progress = progress or Progress()
    entries = []
    items = list(scenarios.values())
    for i, sc in enumerate(items):
        progress.scenario_start(i, len(items), sc.name, sc.title)
        with S.reporting(progress):
            entry = run_one(sc, full, out, render)
        entries.append(entry)
        progress.scenario_end(i, len(items), entry)
    return entries


def summary_rows(entries: list[dict]) -> list[dict]:
    """One row per scenario: the headline pair, its ratio, the status (the reason goes apart)."""
    return [{"scenario": e["name"], "compared": h["label"] if h else "—",
             "ours": h["ours"] if h else None, "thesis": h["thesis"] if h else None,
             "ratio": h["ratio"] if h else None, "status": e["status"],
             "seconds": e["seconds"], "reason": e["reason"]} for e in entries for h in [e.get("headline")]]
