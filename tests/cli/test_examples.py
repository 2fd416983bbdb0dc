"""The task files in examples/ (the README's --task-file examples; docs/task-file.md): one per
path type for each chapter, each run by the command of its chapter ([timing] makes a file a
``labkit track`` one), and the 3R long line from a file gives the registered task's numbers."""
import json
import math
from pathlib import Path

import pytest

from conftest import run_main
from labkit.paths import load_task_file

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.toml"))
PATH_TYPES = ("line", "arc", "circle", "ellipse", "spline")


def _chapter(path) -> int:
    return 3 if 3 in load_task_file(path).chapters() else 2


def _run(capsys, *args):
    """``labkit ARGS --json`` in this process (a worker's imports and compiled paths loaded once,
    not once a run): exit 0, no traceback, its JSON."""
    code, out, err = run_main(capsys, *args)
    assert code == 0, err
    assert "Traceback" not in err
    return json.loads(out)


def test_every_path_type_has_an_example_for_each_chapter():
    have = {(_chapter(p), load_task_file(p).path_spec["type"]) for p in EXAMPLES}
    assert {(c, t) for c in (2, 3) for t in PATH_TYPES} <= have, have
    for p in EXAMPLES:  # the name says the chapter, so a reader finds them
        assert p.name.startswith(f"ch{_chapter(p)}_"), p.name


@pytest.mark.parametrize("path", [p for p in EXAMPLES if _chapter(p) == 2], ids=lambda p: p.name)
def test_example_task_file_plans(path, capsys):
    d = _run(capsys, "plan", "--task-file", str(path), "--ds", "0.002", "--topp-grid", "500", "--json")
    assert math.isfinite(d["tf"]) and d["tf"] > 0
    assert d["max_tau_ratio"] <= 1.01 and d["max_qd_ratio"] <= 1.01
    # the methods keep an initial offset of f(q0) from x(0) (the thesis' 3R line: 7.1 mm), no more
    assert d["final_task_error"] < d["initial_task_error"] + 1e-3


@pytest.mark.parametrize("path", [p for p in EXAMPLES if _chapter(p) == 3], ids=lambda p: p.name)
def test_example_task_file_tracks(path, capsys):
    rows = _run(capsys, "track", "--task-file", str(path), "--method", "all", "--plant", "model", "--tf", "0.3",
                "--json")
    assert [r["method"] for r in rows] == ["mtn", "mtnd", "mbp", "mbpd"]
    for r in rows:
        assert r["completed"] and r["task"] == path.stem
        assert r["start_offset"] < 1e-9  # the file's q0 is on its path
        assert r["max_task_error"] < 2e-3 and r["t_end"] == pytest.approx(0.3)


def test_the_3r_long_line_from_a_file_gives_the_registered_numbers(capsys):
    f = next(p for p in EXAMPLES if p.name == "ch3_planar3r_long_line.toml")
    from_file = _run(capsys, "track", "--task-file", str(f), "--method", "all", "--plant", "model", "--json")
    registered = _run(capsys, "track", "--robot", "planar3r-hs", "--task", "long", "--method", "all", "--plant",
                      "model", "--json")
    keys = ("mean_tau_norm", "peak_tau_norm", "peak_ratio_2nd_1st_half", "final_qd_norm", "max_task_error",
            "oscillation", "tau_limit_ratio", "t_end")
    for a, b in zip(from_file, registered):
        assert a["method"] == b["method"] and a["params"] == b["params"]
        for k in keys:  # the same data, so the same run: equal to round-off
            assert a[k] == pytest.approx(b[k], rel=1e-9, abs=1e-12), (a["method"], k)
