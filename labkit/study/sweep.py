"""``labkit sweep``: t_f at every point of a grid of method parameters and limit fractions (Fig. 2.11, Sec.
2.4's tuning "on a discretized grid"), failures by cause (:mod:`labkit.study.causes`), run where
:class:`labkit.study.runner.Pool` says; with a folder each row is on disk as it finishes
(:mod:`labkit.study.store`), so ``resume=True`` plans only the rest.

Example:
    >>> from labkit import methods
    >>> from labkit.study.axes import parse_axis
    >>> from labkit.study.problem import Problem
    >>> p = Problem(robot="planar3r", method="wpv", task="line", ds=0.02, grid=50)
    >>> res = sweep(p, [parse_axis("gamma=0:1:3", methods.get("wpv"))], workers=1)
    >>> [r["status"] for r in res.rows], res.summary()["best"]["point"]
    (['ok', 'ok', 'ok'], {'gamma': 0.0})
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

from labkit import outputs
from labkit.errors import InputError, Param
from labkit.study import causes
from labkit.study.axes import check_axes, points
from labkit.study.problem import Problem, check_point
from labkit.study.runner import DEFAULT_TIMEOUT, Pool, borrowed
from labkit.study.store import RowStore, point_matches


@dataclass
class SweepResult:
    """A finished sweep: problem, axes, rows by index, where they ran, rows a resume kept, wall time [s], files."""

    problem: Problem
    axes: list
    rows: list
    where: str
    resumed: int = 0
    seconds: float = 0.0
    files: list = field(default_factory=list)
    figures: list = field(default_factory=list)

    def summary(self) -> dict:
        """Counts per status and cause, the best point, and where it leaves a joint range, the best within (or None)."""
        def brief(row):
            return None if row is None else {k: row[k] for k in ("index", "point", "tf")}

        best = causes.fastest(self.rows)
        out = {"points": len(self.rows), "ok": sum(r["status"] == "ok" for r in self.rows),
               "failed": causes.counts(self.rows), "best": brief(best)}
        if best is not None and (best.get("beyond_range") or 0.0) > 0.0:
            out["best"]["beyond_range"] = best["beyond_range"]
            out["best_within_ranges"] = brief(causes.fastest([r for r in self.rows if r.get("beyond_range") == 0.0]))
        return out

    def to_dict(self) -> dict:
        return {"settings": settings_of(self.problem, self.axes), "summary": self.summary(), "rows": self.rows,
                "where": self.where, "resumed": self.resumed, "seconds": self.seconds,
                "files": [str(f) for f in self.files], "figures": [str(f) for f in self.figures]}


def beyond_text(row: dict) -> str:
    """The best point against the joint ranges: '' within them (or none finite), else by how much it goes beyond."""
    return f" (beyond a joint range by {row['beyond_range']:.3f} rad)" if "beyond_range" in row else ""


def settings_of(problem: Problem, axes: list) -> dict:
    """What a sweep is, as plain data (what a resumed sweep must match)."""
    return {"problem": problem.describe(),
            "axes": [{"name": a.name, "text": a.text, "values": list(a.values)} for a in axes]}


def sweep(problem: Problem, axes: list, *, workers: Optional[int] = None, scheduler: Optional[str] = None,
          timeout: float = DEFAULT_TIMEOUT, out=None, resume: bool = False, figures: bool = True,
          progress: Optional[Callable] = None, pool: Optional[Pool] = None) -> SweepResult:
    """Plan ``problem`` at every point of ``axes`` (where: ``workers``, ``scheduler``, ``timeout``, ``pool``); ``out``:
    rows and figure (``resume`` needs it); ``progress(done, total, row)``; an interrupt propagates, rows kept."""
    check_axes(axes)
    problem.check()
    pts = points(axes)
    check_point(problem, pts[0])
    items = list(enumerate(pts))
    if resume and out is None:
        raise InputError((Param("resume", True), " needs the folder of the interrupted sweep: give ", Param("out", "DIR")),
                         name="resume", value=True, expected="--out DIR")
    fig = (Path(out) / ("sweep_tf_" + "_".join(a.name for a in axes[:2]) + ".png")
           if (out is not None and figures) else None)
    store = RowStore(out, settings_of(problem, axes), [a.name for a in axes], resume=resume,
                     extra=[fig] if fig is not None else []) if out is not None else None
    done = {i: r for i, r in (store.done.items() if store is not None else ())
            if 0 <= i < len(items) and point_matches(r, items[i][1])}
    todo = [it for it in items if it[0] not in done]
    total = len(items)
    if progress is not None and done:
        progress(len(done), total, None)
    t0 = time.perf_counter()
    with borrowed(pool, workers=workers, scheduler=scheduler, timeout=timeout) as pool:
        for row in pool.run(problem, todo):
            done[row["index"]] = row
            if store is not None:
                store.add(row)
            if progress is not None:
                progress(len(done), total, row)
        where = pool.where
    res = SweepResult(problem=problem, axes=list(axes), rows=[done[i] for i in sorted(done)], where=where,
                      resumed=total - len(todo), seconds=time.perf_counter() - t0)
    if store is not None:
        res.files = store.files()
        # a resumed sweep writes its own table and figure again (claimed when it started)
        with outputs.allow_overwrite(True) if resume else contextlib.nullcontext():
            if fig is not None:
                from labkit.figures.sweep import save_sweep_figure

                res.figures = [save_sweep_figure(res, fig)]
            res.files.append(store.finish(res.to_dict()))
    return res
