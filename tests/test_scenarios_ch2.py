"""reproduce table-2.1 (quick) and fig-2.11: structure, and the Table 2.1 numbers the issue
measured independently (PGV δ = 0 → 0.6085 s, PGV δ = 0.005 per sample → 0.5535 s, WPV γ = 1.3:
≈ 0.60 s with the matrix power, ≈ 0.435 s with Q.^γ) plus ACC within 5 % of 0.3840 s."""
import json
import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest

from labkit import cli, scenarios


@pytest.fixture(scope="module")
def table(tmp_path_factory):
    return scenarios.get("table-2.1").fn(full=False, out=None)


def _row(table, method, **params):
    for r in table["rows"]:
        if r["method"] == method and all(r["params"].get(k) == v for k, v in params.items()) \
                and "searched" not in r["params"]:
            return r
    raise AssertionError(f"no row {method} {params}")


def test_structure(table):
    assert table["scenario"] == "table-2.1"
    assert len(table["rows"]) == 8 and table["notes"]
    for r in table["rows"]:
        assert set(r) >= {"method", "params", "tf", "thesis_tf", "note"}
        assert r["tf"] is not None and r["tf"] > 0


def test_pgv_rows(table):
    assert _row(table, "PGV", delta=0.0)["tf"] == pytest.approx(0.6085, rel=0.01)
    r = _row(table, "PGV", delta=5.0)
    assert r["params"]["delta_thesis"] == 0.005
    assert r["tf"] == pytest.approx(0.5535, rel=0.01)


def test_wpv_readings(table):
    assert _row(table, "WPV", gamma=1.3, gamma_mode="matrix")["tf"] == pytest.approx(0.60, rel=0.03)
    assert _row(table, "WPV", gamma=1.3, gamma_mode="elementwise")["tf"] == pytest.approx(0.435, rel=0.02)
    best = [r for r in table["rows"] if r["method"] == "WPV" and "searched" in r["params"]][0]
    assert best["tf"] <= _row(table, "WPV", gamma=1.3, gamma_mode="matrix")["tf"]


def test_acc_within_5_percent(table):
    r = _row(table, "ACC", gamma=0.8, gamma_mode="elementwise")
    assert r["tf"] <= 1.05 * 0.3840
    # as written (matrix power) ACC with γ = 0.8 is far slower: reported, not hidden
    assert _row(table, "ACC", gamma=0.8, gamma_mode="matrix")["tf"] > 0.5


def test_cli_json(capsys):
    try:
        cli.main(["reproduce", "table-2.1", "--quick", "--json"])
    except SystemExit as e:
        assert e.code in (0, None)
    d = json.loads(capsys.readouterr().out)
    assert d["scenario"] == "table-2.1" and [r["method"] for r in d["rows"]].count("ACC") == 3


def test_fig_2_11_quick(tmp_path):
    res = scenarios.get("fig-2.11").fn(full=False, out=tmp_path)
    assert {r["method"] for r in res["rows"]} == {"PGV", "WPV (matrix)", "WPV (elementwise)"}
    assert all((r["tf"] is None) == r["topp_failed"] for r in res["rows"])
    assert len(res["figures"]) == 3 and all(os.path.getsize(f) > 5000 for f in res["figures"])
