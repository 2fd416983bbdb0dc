"""docs/results.md cannot drift from the code: the page is exactly what its template renders with
the committed numbers (docs/src/results-numbers.json), and those numbers are current, because the suite
recomputes their quick variants (``labkit reproduce all --quick --json``, the one run of every
scenario end to end, and the quick ``labkit execute`` sources) and finds each within the precision
the page prints. The same run checks that every scenario ends with a status and none fails."""
import json

import pytest

from conftest import run_main
from labkit.report import docs as D

TEMPLATE = D.TEMPLATE.read_text()
VALUES = json.loads(D.VALUES.read_text())
QUOTED = D.placeholders(TEMPLATE)


def test_the_page_is_its_template_rendered_with_the_committed_numbers():
    assert len(QUOTED) >= 100  # the page's tables and the numbers of its prose
    assert D.PAGE.read_text() == D.header() + D.render(TEMPLATE, VALUES["full"]), \
        "docs/results.md was edited by hand or not regenerated: edit docs/src/results.md and run " \
        "python -m labkit.report.docs --render (after a code change: python -m labkit.report.docs)"
    paths = {p for p, _, _ in QUOTED}
    assert paths <= set(VALUES["full"]) and paths <= set(VALUES["quick"])
    assert all(p.partition("/")[0] in D.SOURCES for p in paths)


def test_placeholders_lookup_and_the_printed_precision():
    data = {"rows": [{"method": "PGV", "task": "line", "tf": 0.60853}, {"method": "PGV", "task": "arc", "tf": 1.5},
                     {"method": "ACC", "task": "arc", "tf": None, "status": "ok"}]}
    assert D.lookup(data, "rows/method=PGV&task=arc/tf") == 1.5 and D.lookup(data, "rows/0/tf") == 0.60853
    with pytest.raises(KeyError):
        D.lookup(data, "rows/method=WPV/tf")
    vals = {"s/rows/0/tf": 0.60853, "s/rows/2/tf": None, "s/e": 0.0070204, "s/st": "ok"}
    text = "{{s/rows/0/tf:.4f}} s, {{ s/rows/2/tf:.3f }}, {{s/e*1000:.2f}} mm, {{s/st}}"
    assert D.render(text, vals) == "0.6085 s, —, 7.02 mm, ok"
    assert [p for p, _, _ in D.placeholders(text)] == ["s/rows/0/tf", "s/rows/2/tf", "s/e", "s/st"]
    # a change the printed digits hide is not stale, one they show is
    assert not D.stale(0.60853, 0.60857, 1.0, ".4f") and D.stale(0.60853, 0.60863, 1.0, ".4f")
    assert not D.stale(0.0070204, 0.0070240, 1000.0, ".2f") and D.stale(0.0070204, 0.0070304, 1000.0, ".2f")
    assert not D.stale(14452.0, 14452.4, 1.0, ".0f") and D.stale(14452.0, 14453.0, 1.0, ".0f")
    assert not D.stale(0.563, 0.5634, 1.0, ".3g") and D.stale(0.563, 0.5641, 1.0, ".3g")
    assert D.stale("ok", "warning: x") and D.stale(None, 0.5) and not D.stale(None, None)


def test_reproduce_all_quick_gives_every_scenario_a_status(reproduce_quick, capsys):
    r, out = reproduce_quick  # the suite's one run (tests/conftest.py)
    summary = json.loads(r.stdout)
    names = [row["scenario"] for row in summary["scenarios"]]
    code, listed, _ = run_main(capsys, "reproduce", "list", "--json")  # the registry's list, in this process
    assert code == 0 and names == [s["name"] for s in json.loads(listed)]
    failed = {row["scenario"]: row["reason"] for row in summary["scenarios"] if row["status"] == "failed"}
    assert not failed and r.returncode == 0, (failed, r.stderr[-2000:])
    assert {row["status"] for row in summary["scenarios"]} <= {"reproduced", "differs", "not comparable"}
    assert all(row["reason"] for row in summary["scenarios"])
    assert summary["wall_time_s"] > 0 and (out / "report.html").is_file()
    assert summary == json.loads((out / "summary.json").read_text())


def _run_here(capsys, args: list[str]):
    """What :func:`labkit.report.docs.run_source` gives for ``labkit ARGS`` (exit 0 or 1 with its
    JSON), run in this process: ten sources, one interpreter and one load of the compiled paths."""
    code, out, err = run_main(capsys, *args)
    assert code in (0, 1) and out.strip(), f"labkit {' '.join(args)}: exit {code}: {err.strip()[-400:]}"
    return json.loads(out)


def _quick_outputs(out, capsys) -> dict:
    """source -> its quick JSON: the scenarios from the reproduce-all run, the rest run here."""
    got = {}
    for src in sorted({p.partition("/")[0] for p, _, _ in QUOTED}):
        f = out / f"{src}.json"
        got[src] = json.loads(f.read_text())["result"] if f.is_file() else _run_here(capsys, D.SOURCES[src][1])
    return got


def test_the_numbers_the_page_quotes_are_current(reproduce_quick, capsys):
    _, out = reproduce_quick
    got = _quick_outputs(out, capsys)
    stale = []
    for path, factor, spec in QUOTED:
        src, _, rest = path.partition("/")
        fresh = D.lookup(got[src], rest)
        if D.stale(VALUES["quick"][path], fresh, factor, spec):
            stale.append(f"{path}: committed quick value {VALUES['quick'][path]!r}, now {fresh!r}")
    assert not stale, ("the code's numbers moved: regenerate the page with python -m labkit.report.docs\n"
                       + "\n".join(stale))
