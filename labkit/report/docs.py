"""docs/results.md generated from labkit's own runs, so its numbers cannot drift from the code. In its text,
``docs/src/results.md``, every number is ``{{SOURCE/KEY/.../KEY*FACTOR:FORMAT}}``: ``SOURCE`` a command of
:data:`SOURCES` whose ``--json`` is read; a ``KEY`` a dict key, list index or ``key=value`` (the first
element with that value; ``k=v&k2=v2``: both); ``*FACTOR`` scales; ``:FORMAT`` a format spec; missing: "—".
``python -m labkit.report.docs`` runs every source full and quick, writes ``docs/src/results-numbers.json``
and the page (``--render``: only the page); tests/docs/test_results_doc.py checks both.

Example:
    >>> vals = {"table-9.1/rows/method=PGV/tf": 0.60853}
    >>> render("PGV: {{table-9.1/rows/method=PGV/tf:.4f}} s", vals)
    'PGV: 0.6085 s'
    >>> lookup({"rows": [{"method": "ACC", "tf": 0.39}, {"method": "PGV", "tf": 0.61}]}, "rows/method=PGV/tf")
    0.61
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Optional

from labkit import outputs
from labkit.errors import InputError
from labkit.report.compare import is_number

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "docs" / "src" / "results.md"
VALUES = ROOT / "docs" / "src" / "results-numbers.json"
PAGE = ROOT / "docs" / "results.md"

#: a placeholder: {{path*factor:format}}
PLACEHOLDER = re.compile(r"\{\{\s*([^}*:]+?)\s*(?:\*\s*([0-9.eE+-]+))?\s*(?::\s*([^}]*?))?\s*\}\}")

_LWR_LINE_95 = ["--robot", "lwr4", "--task", "line", "--method", "acc", "--tau-scale", "0.95", "--qd-scale", "0.95"]
#: the quick variant of an execute or sweep source: the quick grids of labkit demo --quick
_QUICK = ["--ds", "0.005", "--topp-grid", "200"]
#: k(q) of (1.15) in the null space: the sweeps of the joint-range weight (docs/results.md, Table 2.8's section)
_RANGE_SWEEPS = {
    **{f"range-lwr-line-{m}": [*_LWR_LINE_95[:5], m, *_LWR_LINE_95[6:]] for m in ("acc", "pgv", "wpv")},
    "range-lwr-arc": ["--task-file", "examples/ch2_lwr4_arc.toml"],
    "range-lwr-ellipse": ["--task-file", "examples/ch2_lwr4_ellipse.toml"],
    "range-ur10-line": ["--robot", "ur10", "--task", "line", "--method", "acc"],
}
# played past the joint ranges (the plan leaves q5's), as the thesis' figures are compared; the page says so
_EXECUTE = {f"execute-{c}-{m}": ["execute", *_LWR_LINE_95, "--joint-limits", "report", "--controller", c, "--mismatch", m,
                                 "--json"] for c in ("computed-torque", "pd") for m in ("none", "default")}
_SWEEPS = {n: ["sweep", *a, "--axis", "joint_range=0:4000:5", "--workers", "1", "--json"] for n, a in _RANGE_SWEEPS.items()}

#: source name -> (labkit arguments of the full run, of its quick variant); both print JSON
SOURCES: dict[str, tuple[list[str], list[str]]] = {
    **{n: (["reproduce", n, "--json"], ["reproduce", n, "--quick", "--json"])
       for n in ("table-2.1", "table-2.3", "table-2.4", "table-2.5", "table-2.6", "table-2.7", "table-2.8", "fig-2.16",
                 "fig-2.17", "fig-2.20", "fig-3.3", "fig-3.2", "fig-3.4", "table-3.1", "table-3.2", "table-3.3")},
    **{n: (a, a + _QUICK) for n, a in {**_EXECUTE, **_SWEEPS}.items()},
}


def placeholders(text: str) -> list[tuple[str, float, str]]:
    """Every (path, factor, format) the text quotes, in order."""
    return [(m.group(1), float(m.group(2) or 1.0), (m.group(3) or "").strip()) for m in PLACEHOLDER.finditer(text)]


def lookup(data, path: str):
    """The value at ``path`` (keys, list indices, ``key=value`` selectors joined by '/')."""
    cur = data
    for seg in [s for s in path.split("/") if s]:
        if isinstance(cur, list):
            if re.fullmatch(r"-?\d+", seg):
                cur = cur[int(seg)]
                continue
            want = [c.partition("=")[::2] for c in seg.split("&")]
            hits = [x for x in cur if isinstance(x, dict) and all(str(x.get(k)) == v for k, v in want)]
            if not hits:
                raise KeyError(f"{path}: no element with {seg}")
            cur = hits[0]
        elif isinstance(cur, dict):
            if seg not in cur:
                raise KeyError(f"{path}: no key {seg!r}")
            cur = cur[seg]
        else:
            raise KeyError(f"{path}: {seg!r} reaches into a {type(cur).__name__}")
    return cur


def fmt(value, factor: float = 1.0, spec: str = "") -> str:
    """A placeholder's text."""
    if value is None or (is_number(value) and not math.isfinite(value)):
        return "—"
    v = (value * factor if factor != 1.0 else value) if is_number(value) else str(value)
    return format(v, spec) if spec else str(v)


def render(template: str, values: dict) -> str:
    """The template with every placeholder replaced by its value in ``values`` (path -> value)."""
    def one(m):
        path = m.group(1)
        if path not in values:
            raise KeyError(f"{path}: not in the values (regenerate: python -m labkit.report.docs)")
        return fmt(values[path], float(m.group(2) or 1.0), (m.group(3) or "").strip())

    return PLACEHOLDER.sub(one, template)


def header() -> str:
    return ("<!-- generated by `python -m labkit.report.docs` from docs/src/results.md and the runs' numbers in "
            "docs/src/results-numbers.json: edit docs/src/results.md, then regenerate -->\n")


def tolerance(value: float, factor: float, spec: str) -> float:
    """Half a unit of the last digit ``spec`` prints of ``value * factor``, in ``value``'s units: what it hides."""
    m = re.search(r"\.(\d+)([fFeEgG%])?$", spec)
    shown = abs(value * factor)
    if m is None:
        half = 5e-4 * shown  # no precision given: four significant digits
    else:
        p, kind = int(m.group(1)), (m.group(2) or "g").lower()
        if kind == "f":
            half = 0.5 * 10.0 ** -p
        elif kind == "%":
            half = 0.5 * 10.0 ** -p / 100.0
        elif kind == "e":
            half = 0.5 * 10.0 ** -p * 10.0 ** math.floor(math.log10(shown)) if shown > 0 else 0.0
        else:  # g: p significant digits
            half = 0.5 * 10.0 ** (math.floor(math.log10(shown)) - p + 1) if shown > 0 else 0.0
    return half / abs(factor)


def stale(committed, fresh, factor: float = 1.0, spec: str = "") -> bool:
    """Whether ``fresh`` differs from ``committed`` beyond the printed precision (numbers) or at all (text)."""
    if is_number(committed) and is_number(fresh):
        return abs(fresh - committed) > tolerance(committed, factor, spec)
    return committed != fresh


def values_of(outputs: dict, paths) -> dict:
    """path -> value for every placeholder path, read from the sources' JSON (source -> data)."""
    vals = {}
    for path in paths:
        source, _, rest = path.partition("/")
        if source not in outputs:
            raise KeyError(f"{path}: {source!r} is not a source of labkit.report.docs.SOURCES")
        vals[path] = lookup(outputs[source], rest)
    return vals


def run_source(args: list[str]):
    """Run ``labkit ARGS`` (a command that prints JSON) in a child process and parse its output."""
    r = subprocess.run([sys.executable, "-m", "labkit", *args], capture_output=True, text=True,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    if r.returncode not in (0, 1) or not r.stdout.strip():
        raise RuntimeError(f"labkit {' '.join(args)}: exit {r.returncode}: {r.stderr.strip()[-400:]}")
    return json.loads(r.stdout)


def _sources_used(paths) -> list[str]:
    return sorted({p.partition("/")[0] for p in paths}, key=list(SOURCES).index)


def _from_run(folder: Optional[Path], src: str):
    """A scenario's result from a ``labkit reproduce all --out FOLDER`` run (None: not there)."""
    f = None if folder is None else Path(folder) / f"{src}.json"
    return json.loads(f.read_text()).get("result") if f is not None and f.is_file() else None


def generate(full_run: Optional[Path] = None, quick_run: Optional[Path] = None, only=None) -> dict:
    """Run every source the template quotes (full and quick) and return the values file's content; scenarios in
    ``full_run`` / ``quick_run`` (``reproduce all --out`` folders) are read from there; ``only``: run just those."""
    template = TEMPLATE.read_text()
    paths = sorted({p for p, _, _ in placeholders(template)})
    unknown = [p for p in paths if p.partition("/")[0] not in SOURCES]
    if unknown:
        raise InputError(f"docs/src/results.md quotes sources labkit.report.docs does not know: {unknown}")
    out = {"about": "numbers docs/results.md quotes, path by path (labkit.report.docs)", "sources": {},
           "full": {}, "quick": {}}
    if only:
        bad = sorted(set(only) - set(_sources_used(paths)))
        if bad:
            raise InputError(f"--only {', '.join(bad)}: not a source the page quotes ({', '.join(_sources_used(paths))})")
        kept = json.loads(VALUES.read_text())
        for kind in ("sources", "full", "quick"):
            out[kind] = {k: v for k, v in kept.get(kind, {}).items() if k.partition("/")[0] not in only
                         and (kind == "sources" or k in paths)}
    for i, src in enumerate(_sources_used(paths)):
        if only and src not in only:
            continue
        full_args, quick_args = SOURCES[src]
        out["sources"][src] = {"full": "labkit " + " ".join(full_args), "quick": "labkit " + " ".join(quick_args)}
        mine = [p for p in paths if p.partition("/")[0] == src]
        for kind, args in (("quick", quick_args), ("full", full_args)):
            t0 = time.perf_counter()
            data = _from_run(full_run if kind == "full" else quick_run, src)
            if data is None:
                print(f"[{i + 1}] labkit {' '.join(args)}", file=sys.stderr, flush=True)
                data = run_source(args)
            out[kind].update(values_of({src: data}, mine))
            print(f"    {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    return out


def write(values: dict) -> list[Path]:
    """Write the values file and the page (the generator's purpose is to replace them)."""
    with outputs.allow_overwrite(True):
        return [outputs.write_text(VALUES, json.dumps(values, indent=1, sort_keys=True) + "\n"),
                outputs.write_text(PAGE, header() + render(TEMPLATE.read_text(), values["full"]))]


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m labkit.report.docs", description=__doc__.split("\n\n")[0])
    ap.add_argument("--render", action="store_true", help="rewrite docs/results.md from docs/src/results-numbers.json "
                                                          "without running anything")
    ap.add_argument("--from-run", type=Path, help="read the scenarios' full results from this folder of "
                                                 "labkit reproduce all --out (the rest is run)")
    ap.add_argument("--from-quick-run", type=Path, help="the same for the quick results (reproduce all --quick --out)")
    ap.add_argument("--only", nargs="+", metavar="SOURCE", help="run only these sources (labkit.report.docs.SOURCES) "
                                                                "and keep the committed values of the others")
    a = ap.parse_args(argv)
    if a.render:
        values = json.loads(VALUES.read_text())
    else:
        t0 = time.perf_counter()
        try:
            values = generate(a.from_run, a.from_quick_run, only=a.only)
        except InputError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        print(f"all sources ran in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    for p in write(values):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
