"""A CLI that feels finished, as a user at an 80-column terminal sees it: ``labkit --help`` and
``labkit plan --help`` fit and keep every option whole, every command has ``--json``, and
``COLUMNS=80 labkit reproduce table-2.1`` prints every number of its JSON rows uncut."""
import math
import re

import pytest

from conftest import columns, labkit_inprocess, labkit_subprocess, labkit_wide, quick_result, run_main

NARROW = {"COLUMNS": "80"}


def _commands() -> list[str]:
    text = labkit_subprocess("--help").stdout
    block = text.split("Commands:", 1)[1]
    return re.findall(r"^  ([a-z][\w-]*)\s", block, re.M)


def test_the_command_list_is_the_full_set_in_a_sensible_order():
    cmds = _commands()
    assert cmds[:3] == ["robots", "show", "plan"] and "reproduce" in cmds and "demo" in cmds
    assert len(cmds) == len(set(cmds)) >= 12


@pytest.mark.parametrize("args", [[], ["plan"], ["reproduce"], ["track"]])
def test_help_is_readable_at_80_columns(args):
    narrow = labkit_subprocess(*args, "--help", env=NARROW)
    wide = labkit_wide(*args, "--help")  # the wide help (its options) from main() here, as COLUMNS=200 gives it
    assert narrow.returncode == 0
    lines = narrow.stdout.splitlines()
    assert max(len(ln) for ln in lines) <= 80, [ln for ln in lines if len(ln) > 80]
    # every option the wide help lists is there whole at 80 columns (none broken over two lines)
    options = set(re.findall(r"(?<![\w-])--[a-z][\w-]*", wide.stdout))
    assert options and options == set(re.findall(r"(?<![\w-])--[a-z][\w-]*", narrow.stdout))
    assert "<bool>" not in narrow.stdout
    # a one-line summary per command, never cut inside an abbreviation like "Fig."
    assert not re.search(r"\b(Fig|Eq|Sec|Ch)\.\s*$", narrow.stdout, re.M)


def test_every_command_that_computes_has_json(capsys):
    # each command's help in this process (the list above is the console script's): the help is
    # the same text, without an interpreter started and labkit imported again per command
    lacking = [c for c in _commands() if "--json" not in run_main(capsys, c, "--help")[1]]
    assert not lacking, f"commands without --json: {lacking}"


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?![\w.])", text)]


def test_reproduce_table_2_1_at_80_columns_cuts_no_number(reproduce_quick):
    with columns(80):  # as COLUMNS=80 gives the console script (conftest.columns); main() in this process
        table = labkit_inprocess("reproduce", "table-2.1", "--quick")
    assert table.returncode == 0, table.stderr
    lines = table.stdout.splitlines()
    assert max(len(ln) for ln in lines) <= 80, [ln for ln in lines if len(ln) > 80]
    printed = _numbers(table.stdout)
    rows = quick_result(reproduce_quick, "table-2.1")["rows"]  # the suite's one reproduce all --quick --json
    missing = []
    for i, r in enumerate(rows):
        for c in ("tf", "thesis_tf", "diff_%"):
            v = r.get(c)
            if v is None:
                continue
            # printed to 4 significant digits: some number of the table within half a unit of the 4th
            if not any(math.isclose(v, p, rel_tol=5.1e-4) for p in printed):
                missing.append((i, c, v))
    assert not missing, f"numbers of the JSON not in the 80-column table: {missing}\n{table.stdout}"
