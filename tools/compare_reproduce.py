#!/usr/bin/env python3
"""Every number survives: rerun ``labkit reproduce NAME --quick --json`` for every scenario and
compare it with a saved run (e.g. from the commit before a restructure).

    python tools/compare_reproduce.py --saved /work/before-json [--only table-2.1,fig-2.11]
                                      [--chapter 2] [--rtol 1e-6] [--labkit .venv/bin/labkit] [--json]

The saved folder holds ``NAME.quick.json`` per scenario (and optionally ``status.txt``: one
``NAME EXIT_CODE`` per line, and ``list.json``). For each scenario the two JSON documents are
walked side by side:

* numbers must agree to ``--rtol`` (relative; 1e-12 absolute near zero); ``None`` against a
  number, a missing key, a list of another length or a bool that flips is a difference;
* a text field that differs is compared by the numbers it contains (same count, each within
  ``--rtol``): if they agree it is *reworded* (listed, not a failure: messages may now name
  options or files differently), otherwise it is a difference;
* keys the new run adds are listed as *added* (new information is not a failure).

Exit code 0 when no scenario has a difference, 1 otherwise, 2 on bad usage.
"""
from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

#: a number in a text, not a digit inside a name (labkit.ch2.plan, ex04_acc, table-2.1's "2.1" counts)
NUMBER = re.compile(r"(?<![A-Za-z_\d.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


class Report:
    def __init__(self, rtol: float):
        self.rtol = rtol
        self.compared = 0
        self.differences: list[str] = []
        self.reworded: list[tuple[str, str, str]] = []
        self.added: list[str] = []

    def close(self, a: float, b: float) -> bool:
        if math.isnan(a) or math.isnan(b):
            return math.isnan(a) and math.isnan(b)
        return abs(a - b) <= self.rtol * max(abs(a), abs(b)) or abs(a - b) <= 1e-12

    def text(self, where: str, old: str, new: str) -> None:
        if old == new:
            return
        a, b = NUMBER.findall(old), NUMBER.findall(new)
        self.compared += len(a)
        if len(a) == len(b) and all(self.close(float(x), float(y)) for x, y in zip(a, b)):
            self.reworded.append((where, old, new))
        else:
            self.differences.append(f"{where}: text with other numbers\n      before: {old}\n      after:  {new}")

    def walk(self, where: str, old, new) -> None:
        if isinstance(old, bool) or isinstance(new, bool):
            if old is not new:
                self.differences.append(f"{where}: {old!r} -> {new!r}")
            return
        if isinstance(old, (int, float)) and isinstance(new, (int, float)):
            self.compared += 1
            if not self.close(float(old), float(new)):
                rel = abs(old - new) / max(abs(old), abs(new), 1e-300)
                self.differences.append(f"{where}: {old!r} -> {new!r} (relative {rel:.2e})")
            return
        if isinstance(old, str) and isinstance(new, str):
            self.text(where, old, new)
            return
        if isinstance(old, dict) and isinstance(new, dict):
            for k in old:
                if k not in new:
                    self.differences.append(f"{where}.{k}: missing in the new run (was {_short(old[k])})")
                else:
                    self.walk(f"{where}.{k}", old[k], new[k])
            self.added += [f"{where}.{k}" for k in new if k not in old]
            return
        if isinstance(old, list) and isinstance(new, list):
            if len(old) != len(new):
                self.differences.append(f"{where}: {len(old)} entries -> {len(new)}")
            for i, (a, b) in enumerate(zip(old, new)):
                self.walk(f"{where}[{i}]", a, b)
            return
        if old != new:
            self.differences.append(f"{where}: {_short(old)} -> {_short(new)}")


def _short(v, n: int = 80) -> str:
    s = json.dumps(v, ensure_ascii=False)
    return s if len(s) <= n else s[: n - 1] + "…"


def _saved_status(saved: Path) -> dict:
    f = saved / "status.txt"
    if not f.exists():
        return {}
    out = {}
    for line in f.read_text().splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].lstrip("-").isdigit():
            out[parts[0]] = int(parts[1])
    return out


def _names(saved: Path, labkit: str) -> list[str]:
    status = _saved_status(saved)
    if status:
        return list(status)
    return sorted(p.name[: -len(".quick.json")] for p in saved.glob("*.quick.json"))


def _new_scenarios(labkit: str, saved: set, chapter) -> list[str]:
    """Scenarios ``labkit reproduce list`` has now that the saved run does not."""
    p = subprocess.run([labkit, "reproduce", "list", "--json"], capture_output=True, text=True)
    try:
        now = [d["name"] for d in json.loads(p.stdout)]
    except (json.JSONDecodeError, KeyError, TypeError):
        return []
    if chapter is not None:
        now = [n for n in now if re.match(rf"^(table|fig)-{chapter}\.", n)]
    return [n for n in now if n not in saved]


def run(name: str, labkit: str) -> tuple[int, object, str, float]:
    t0 = time.monotonic()
    p = subprocess.run([labkit, "reproduce", name, "--quick", "--json"], capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    try:
        doc = json.loads(p.stdout) if p.stdout.strip() else None
    except json.JSONDecodeError:
        doc = None
    return p.returncode, doc, p.stderr, elapsed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--saved", type=Path, required=True, help="folder of NAME.quick.json from the earlier run")
    ap.add_argument("--only", default="", help="comma list of scenarios (default: every saved one)")
    ap.add_argument("--chapter", type=int, default=None, help="only scenarios of this chapter (table-2.x, fig-2.x)")
    ap.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance on numbers (default 1e-6)")
    ap.add_argument("--labkit", default=str(Path(sys.executable).with_name("labkit")), help="the labkit command")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    a = ap.parse_args(argv)
    if not a.saved.is_dir():
        print(f"--saved {a.saved}: no such folder", file=sys.stderr)
        return 2
    names = [n.strip() for n in a.only.split(",") if n.strip()] or _names(a.saved, a.labkit)
    if a.chapter is not None:
        names = [n for n in names if re.match(rf"^(table|fig)-{a.chapter}\.", n)]
    status = _saved_status(a.saved)
    results, bad = [], 0
    for name in names:
        f = a.saved / f"{name}.quick.json"
        if not f.exists():
            print(f"{name}: no saved run {f}", file=sys.stderr)
            return 2
        old = json.loads(f.read_text())
        code, new, err, elapsed = run(name, a.labkit)
        rep = Report(a.rtol)
        if code != status.get(name, 0):
            rep.differences.append(f"exit code {status.get(name, 0)} -> {code}: {err.strip()[-300:]}")
        if new is None:
            rep.differences.append(f"no JSON from the new run: {err.strip()[-300:]}")
        else:
            rep.walk(name, old, new)
        bad += bool(rep.differences)
        results.append({"scenario": name, "seconds": round(elapsed, 1), "numbers_compared": rep.compared,
                        "differences": rep.differences,
                        "reworded": [{"field": w, "before": o, "after": n} for w, o, n in rep.reworded],
                        "added": rep.added})
        if not a.json:
            verdict = "DIFFERENT" if rep.differences else "same numbers"
            print(f"{name}: {verdict} ({rep.compared} numbers compared, {len(rep.reworded)} text fields reworded, "
                  f"{len(rep.added)} fields added; {elapsed:.0f} s)", flush=True)
            for d in rep.differences:
                print(f"  difference {d}")
            for w, o, n in rep.reworded:
                print(f"  reworded {w}\n      before: {o}\n      after:  {n}")
            for w in rep.added:
                print(f"  added {w}")
    new = _new_scenarios(a.labkit, set(_names(a.saved, a.labkit)), a.chapter)
    if a.json:
        print(json.dumps({"results": results, "new_without_saved_run": new}, indent=2, ensure_ascii=False))
    else:
        print(f"{len(names) - bad} of {len(names)} scenarios print every number they printed before"
              f" (relative {a.rtol:g})")
        if new:
            print(f"new since the saved run (nothing to compare): {', '.join(new)}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
