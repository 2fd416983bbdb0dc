"""``report.html``: one self-contained page of a run (images as data URIs; no script, font or style from anywhere)."""
from __future__ import annotations

import base64
import datetime as _dt
import math
import os
import re
from html import escape
from pathlib import Path

from labkit import outputs
from labkit.report import compare

_MIME = {".png": "image/png", ".gif": "image/gif"}  # what labkit draws

_STYLE = """
body{font-family:'DejaVu Sans',Helvetica,Arial,sans-serif;margin:0 auto;max-width:1100px;padding:1em 2em;color:#222}
h1{font-size:1.6em;margin-bottom:.2em} h2{margin-top:2em;border-bottom:1px solid #ccc}
h3{margin-top:1.6em} table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
td,th{border:1px solid #ddd;padding:.2em .5em;text-align:left;vertical-align:top}
td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap} th{background:#f4f4f4}
.s{font-weight:bold;white-space:nowrap} .reproduced{color:#1a7f37} .differs{color:#b35900}
.not-comparable{color:#555} .ran{color:#1a5fb4} .failed{color:#c62828} .meta{color:#555;font-size:.9em}
.figs{display:grid;grid-template-columns:repeat(auto-fill,minmax(460px,1fr));gap:1em;align-items:start}
figure{margin:0} figure.wide{grid-column:1/-1}
figure img{width:100%;height:auto;border:1px solid #eee} figure.small img{width:auto;max-width:100%}
figcaption{font-size:.8em;color:#555;overflow-wrap:anywhere}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.85em} ul.notes li{margin:.3em 0}
nav a{margin-right:.6em}
"""


def fmt(v) -> str:
    """A cell: floats to 4 significant digits, missing values as a dash, dicts as k=v."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "—" if not math.isfinite(v) else f"{v:.4g}"
    if isinstance(v, dict):
        return ", ".join(f"{k}={fmt(x)}" for k, x in v.items())
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(fmt(x) for x in v) + "]" if all(not isinstance(x, (dict, list)) for x in v) else f"{len(v)} items"
    return str(v)


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def _status(s: str) -> str:
    return f'<span class="s {_slug(s)}">{escape(s)}</span>'


def _num(v) -> str:
    return f'<td class="n">{escape(fmt(v))}</td>'


def _table(rows: list[dict], cols: list[str]) -> str:
    head = "".join(f"<th>{escape(c)}</th>" for c in cols)
    body = "".join("<tr>" + "".join(_num(v) if compare.is_number(v) else f"<td>{escape(fmt(v))}</td>"
                                    for v in map(r.get, cols)) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _pairs_table(pairs: list[dict]) -> str:
    rows = ["<tr><th>row</th><th>ours</th><th>thesis</th><th>ours / thesis</th><th>within "
            f"{compare.TOLERANCE:.0%}</th></tr>"]
    for p in pairs:
        # a calibration target matches by construction: say so rather than 'yes'
        within = "calibration target" if p.get("role") == compare.CALIBRATION else "yes" if p["within"] else "no"
        rows.append(f"<tr><td>{escape(p['label'])}</td>{_num(p['ours'])}{_num(p['thesis'])}{_num(p['ratio'])}"
                    f"<td>{within}</td></tr>")
    return "<table>" + "".join(rows) + "</table>"


def _shape(f: Path) -> str:
    """'wide' for a row of panels (full width), 'small' below a grid cell (an animation, not blown up), or ''."""
    try:
        from PIL import Image

        with Image.open(f) as im:
            w, h = im.size
    except Exception:  # noqa: BLE001 - an image PIL cannot read is still shown, in a plain cell
        return ""
    return "wide" if w > 2.2 * h else "small" if w < 500 else ""


def _figures(paths, root: Path | None) -> str:
    out, missing = [], []
    for f in paths:
        f = Path(f)
        if not f.is_file():
            missing.append(f"<p class='failed'>figure missing: {escape(str(f))}</p>")
            continue
        name = f.name if root is None else os.path.relpath(f, root)
        cls = _shape(f)
        uri = f"data:{_MIME.get(f.suffix.lower(), 'application/octet-stream')};base64," + \
            base64.b64encode(f.read_bytes()).decode("ascii")
        out.append(f'<figure{f" class={cls!r}" if cls else ""}><img src="{uri}" alt="{escape(f.stem)}">'
                   f"<figcaption>{escape(name)}</figcaption></figure>")
    return "".join(missing) + (f"<div class='figs'>{''.join(out)}</div>" if out else "")


def _chapter(e: dict) -> str:
    """A scenario's section: its own ``chapter``, else the one its name's number says (fig-3.3: Chapter 3)."""
    if e.get("chapter"):
        return e["chapter"]
    m = re.search(r"(\d+)\.\d+", e["name"])
    return f"Chapter {m.group(1)}" if m else "Other"


def section(e: dict, root: Path | None = None) -> str:
    """One scenario (or demo step) as an HTML section."""
    res = e.get("result") or {}
    parts = [f'<h3 id="{_slug(e["name"])}">{escape(e["name"])}: {escape(e.get("title", ""))}</h3>',
             f"<p>{_status(e['status'])}: {escape(e.get('reason') or '')}. "
             f"<span class='meta'>{e.get('seconds', 0):.1f} s</span></p>"]
    if e.get("command"):
        parts.append(f"<pre>$ {escape(e['command'])}</pre>")
    if e.get("error"):
        parts.append(f"<pre class='failed'>{escape(e['error'])}</pre>")
        if e.get("traceback"):
            parts.append(f"<details><summary>traceback</summary><pre>{escape(e['traceback'])}</pre></details>")
    if e.get("pairs"):
        parts.append("<p><b>Ours beside the thesis'</b></p>" + _pairs_table(e["pairs"]))
    rows = res.get("rows") or []
    if rows:
        cols = res.get("columns") or list(rows[0])
        tab = _table(rows, cols)
        parts.append(tab if len(rows) <= 12 else
                     f"<details><summary>all {len(rows)} rows</summary>{tab}</details>")
    if e.get("text"):
        parts.append(f"<pre>{escape(e['text'])}</pre>")
    notes = res.get("notes") or []
    if notes:
        head = "Notes" if e.get("status") == "ran" else "What differs and why"  # a demo step beside no thesis number
        parts.append(f"<p><b>{head}</b></p><ul class='notes'>"
                     + "".join(f"<li>{escape(str(n))}</li>" for n in notes) + "</ul>")
    parts.append(_figures(e.get("figures") or [], root))
    return "<section>" + "".join(parts) + "</section>"


def write_report(path: Path, entries: list[dict], *, title: str, wall_time: float, machine: dict,
                 command: str, intro: str = "") -> Path:
    """Write the page to ``path`` (atomically) and return it."""
    path = outputs.claim(path)
    root = path.parent
    summary = ["<tr><th>scenario</th><th>compared</th><th>ours</th><th>thesis</th><th>ratio</th>"
               "<th>status</th><th>reason</th><th>time [s]</th></tr>"]
    for e in entries:
        h = e.get("headline") or {}
        summary.append(f"<tr><td><a href='#{_slug(e['name'])}'>{escape(e['name'])}</a></td>"
                       f"<td>{escape(h.get('label', '—'))}</td>{_num(h.get('ours'))}{_num(h.get('thesis'))}"
                       f"{_num(h.get('ratio'))}<td>{_status(e['status'])}</td><td>{escape(e.get('reason') or '')}</td>"
                       f"{_num(round(e.get('seconds', 0.0), 1))}</tr>")
    chapters: dict = {}
    for e in entries:
        chapters.setdefault(_chapter(e), []).append(e)
    body = [f"<h1>{escape(title)}</h1>",
            f"<p class='meta'>{escape(command)} · {_dt.datetime.now().astimezone():%Y-%m-%d %H:%M %Z} · "
            f"wall time {wall_time:.1f} s · " + escape(compare.summary_line(entries)) + "</p>"]
    if intro:
        body.append(f"<p>{escape(intro)}</p>")
    body.append("<nav>" + "".join(f"<a href='#{_slug(c)}'>{escape(c)}</a>" for c in chapters)
                + "<a href='#machine'>Versions and machine</a></nav>")
    body.append("<h2 id='summary'>Summary</h2><p>A number is <i>reproduced</i> when ours is within "
                f"{compare.TOLERANCE:.0%} of the thesis'; the row shown is the first (all reproduced) or "
                "the one farthest from the thesis.</p><table>" + "".join(summary) + "</table>")
    for c, es in chapters.items():
        body.append(f"<h2 id='{_slug(c)}'>{escape(c)}</h2>" + "".join(section(e, root) for e in es))
    v = machine.get("versions", {})
    body.append("<h2 id='machine'>Versions and machine</h2>"
                f"<p>{escape(str(machine.get('cpu')))}, {machine.get('cores')} usable cores, "
                f"{escape(str(machine.get('os')))}; wall time of the whole run {wall_time:.1f} s"
                + (f", CPU time of labkit's process {machine['cpu_time_s']:.1f} s (the difference is "
                   "time the machine gave to other work)" if machine.get("cpu_time_s") is not None else "")
                + ".</p>"
                + _table([v], list(v)))
    page = ("<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
            f"<title>{escape(title)}</title><style>{_STYLE}</style></head><body>"
            + "".join(body) + "</body></html>\n")
    return outputs.write_text(path, page)  # claimed, atomic, undone if the run fails
