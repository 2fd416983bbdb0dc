"""What a command shows while it works and how it prints what it wrote: every command that can
run for more than a few seconds shows progress on a terminal (and nothing when stderr is piped),
and no line of its output breaks a path, at 80 columns."""
import io
import json

import pytest
from rich.console import Console

from conftest import columns, labkit_inprocess, run_main

FAST = ["--ds", "0.02", "--topp-grid", "100"]

#: the commands that can run for long, each in a quick form, and a word its progress shows
LONG = {
    "plan": (["plan", *FAST], "planning"),
    "execute": (["execute", *FAST, "--plant", "model"], "executing"),
    "track": (["track", "--task", "short", "--plant", "model", "--tf", "0.05", "--method", "mtn"], "MTN"),
    "sweep": (["sweep", "--method", "pgv", "--axis", "delta=0,1", "--workers", "1", *FAST], "sweep PGV"),
    "tune": (["tune", "--method", "pgv", "--budget", "3", "--workers", "1", *FAST], "tune PGV"),
    "compare": (["compare", "--task", "1", "--quick", "--methods", "pgv"], "collocation"),
    "compare --tune": (["compare", "--task", "1", "--quick", "--methods", "pgv", "--tune", "--budget", "2",
                        "--workers", "1"], "tuning"),
    "bench": (["bench", "--quick", "--only", "pgv topp"], "bench"),
}


@pytest.mark.parametrize("name", sorted(LONG))
def test_a_long_command_shows_progress_on_a_terminal(name, capsys, monkeypatch):
    from labkit.cli import common

    argv, word = LONG[name]
    screen = io.StringIO()
    monkeypatch.setattr(common, "err_console", Console(file=screen, force_terminal=True, width=80))
    code, _, _ = run_main(capsys, *argv)
    assert code == 0
    assert word in screen.getvalue(), screen.getvalue()[-400:]


@pytest.mark.parametrize("name", ["tune", "compare"])
def test_piped_stderr_gets_no_progress(name, capsys):
    argv, word = LONG[name]
    code, out, err = run_main(capsys, *argv, "--json")
    assert code == 0 and json.loads(out) and word not in err


def _lines_keep_paths(text: str, paths) -> None:
    for p in paths:
        assert any(str(p) in line for line in text.splitlines()), f"{p} is broken across lines:\n{text}"


@pytest.mark.parametrize("argv", [
    ["plan", *FAST, "--figures", "phase"],
    ["execute", *FAST, "--plant", "model", "--figures", "joints"],
    ["track", "--task", "short", "--plant", "model", "--tf", "0.05", "--method", "mtn"],
    ["tune", "--method", "pgv", "--budget", "3", "--workers", "1", *FAST],
])
def test_no_line_of_the_output_breaks_a_path_at_80_columns(argv, tmp_path):
    """A folder name long enough that every path it holds is wider than 80 columns: each file the
    command wrote is named whole on one line of its output."""
    out = tmp_path / ("a-folder-with-a-long-name-so-that-no-path-fits-in-eighty-columns-" * 2).rstrip("-")
    with columns(80):  # as COLUMNS=80 gives the console script; main() in this process, no interpreter each
        r = labkit_inprocess(*argv, "--out", str(out))
    assert r.returncode == 0, r.stderr
    written = sorted(p for p in out.rglob("*") if p.is_file())
    assert written
    _lines_keep_paths(r.stdout, written)
