"""The task files in examples/ (the README's --task-file examples) plan to a valid trajectory."""
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.toml"))


def test_there_are_examples():
    assert len(EXAMPLES) >= 2


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_task_file_plans(path):
    out = subprocess.run([sys.executable, "-m", "labkit", "plan", "--task-file", str(path),
                          "--ds", "0.002", "--grid", "500", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    d = json.loads(out.stdout)
    assert math.isfinite(d["tf"]) and d["tf"] > 0
    assert d["max_tau_ratio"] <= 1.01 and d["max_qd_ratio"] <= 1.01
    assert d["final_task_error"] < 1e-3
