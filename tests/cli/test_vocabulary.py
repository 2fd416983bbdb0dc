"""One option name, one meaning (docs/commands.md): every option of every command, read from the
app itself (a new command or option is held without editing this file), has one help text; the
old names of renamed options refuse themselves with the new one; an unknown task says where it
exists; ``--help`` is grouped in panels and fits a screen at 80 columns."""
import collections
import re

import pytest

from conftest import run_main
from labkit.cli import vocabulary as V

#: options not yet in the vocabulary: each must still differ, so this list can only shrink (empty
#: since grade and release took the shared texts and release's --seed became --hidden-inputs)
NOT_YET: set = set()


def _commands():
    from labkit.cli import runner

    return runner.command().commands


def _options():
    """option -> [(command, help)] of every visible option of every command."""
    out = collections.defaultdict(list)
    for name, cmd in sorted(_commands().items()):
        for p in cmd.params:
            if p.param_type_name == "option" and not p.hidden and p.opts[0] != "--help":
                out[p.opts[0]].append((name, " ".join((p.help or "").split())))
    return out


def test_every_option_name_has_one_help_text_in_every_command():
    seen = set()
    for opt, uses in _options().items():
        held = [(c, h) for c, h in uses if (c, opt) not in NOT_YET]
        texts = {h for _, h in held}
        assert len(texts) <= 1, f"{opt} means different things: " + " | ".join(f"{c}: {h}" for c, h in held)
        if opt in V.SHARED:
            assert texts <= {V.SHARED[opt][0]}, f"{opt} does not take the vocabulary's help"
        for c, h in uses:
            if (c, opt) in NOT_YET:
                seen.add((c, opt))
                assert h != V.SHARED.get(opt, ("",))[0] and {h} != texts, \
                    f"{c} {opt} now says what the others say: take it off NOT_YET"
    assert seen == NOT_YET, f"gone from the app: {sorted(NOT_YET - seen)}"


def test_every_shared_option_is_shared_and_has_a_help_and_a_panel():
    counts = collections.Counter(opt for opt, uses in _options().items() for _ in uses)
    for opt, (text, panel) in V.SHARED.items():
        assert counts[opt] >= 2, f"{opt} is in the vocabulary but only {counts[opt]} command has it"
        assert text and panel in V.PANEL_ORDER


def test_a_shared_option_cannot_be_given_another_help():
    with pytest.raises(ValueError, match="one help text"):
        V.opt("--json", False, help="print it")


@pytest.mark.parametrize("argv,says", [
    (["plan", "--grid", "200"], "--grid is now --topp-grid"),
    (["execute", "--grid", "200"], "--grid is now --topp-grid"),
    (["tune", "--grid", "200"], "--grid is now --topp-grid"),
    (["compare", "--grid", "200"], "--grid is now --topp-grid"),
    (["sweep", "--grid", "gamma=0:1:3"], "--grid is now --axis"),
    (["plan", "--damping", "2"], "--damping is now --null-damping"),
    (["show", "planar3r", "--q", "0,0,0"], "--q is now --q0"),
])
def test_an_old_option_name_says_what_it_is_called_now(argv, says, capsys):
    code, _, err = run_main(capsys, *argv)
    assert code == 2
    assert says in err and len(err.strip().splitlines()) == 1, err


def test_an_old_task_file_key_and_an_option_of_another_method_say_the_new_name(tmp_path, capsys):
    f = tmp_path / "t.toml"
    f.write_text('robot = {name = "planar3r"}\npath = {type = "line", p0 = [0.0, 1.2], p1 = [0.75, 0.2]}\n'
                 '[method]\nname = "acc"\ndamping = 2.0\n')
    code, _, err = run_main(capsys, "plan", "--task-file", f)
    assert code == 2 and "damping is now null_damping" in err
    code, _, err = run_main(capsys, "plan", "--method", "acc", "--delta", "0.3", "--ds", "0.02", "--topp-grid", "100",
                            "--json")
    assert code == 0 and "--delta applies to PGV only" in err and "ACC's is --delta-qp0 now" in err


@pytest.mark.parametrize("argv,says", [
    (["plan", "--robot", "lwr4", "--task", "circle"],
     "lwr4 has no Ch. 2 task 'circle'; `labkit plan` has: line, ellipse, line-fit, ellipse-fit; `labkit track` has: line, "
     "circle, line-fit, circle-fit"),
    (["track", "--robot", "lwr4", "--task", "ellipse"],
     "lwr4 has no Ch. 3 task 'ellipse'; `labkit track` has: line, circle, line-fit, circle-fit; `labkit plan` has: "
     "line, ellipse, line-fit, ellipse-fit"),
    (["track", "--robot", "planar3r"], "planar3r has no Ch. 3 task; `labkit track` has tasks for planar3r-hs"),
    (["plan", "--robot", "planar3r-hs"], "`labkit track` has: short, long"),
])
def test_an_unknown_task_says_which_command_has_it(argv, says, capsys):
    code, _, err = run_main(capsys, *argv)
    assert code == 2
    assert "unknown" not in err and says in err, err


def test_hints_name_the_options_not_the_python_arguments(capsys):
    """A start off the path: every point of a sweep fails, and its rows say --shift-path and
    --auto-q0, not q0_policy='shift' and auto_q0=True (the workers' errors are Messages)."""
    import json

    _, out, _ = run_main(capsys, "sweep", "--method", "pgv", "--q0", "0.1,0.2,0.3", "--axis", "delta=0,1",
                         "--workers", "1", "--ds", "0.02", "--topp-grid", "100", "--json")
    rows = json.loads(out)["rows"]
    assert rows and all("--shift-path" in r["message"] and "q0_policy" not in r["message"] for r in rows)


def _help(command: str) -> list[str]:
    from typer.testing import CliRunner

    from labkit.cli.app import app

    return CliRunner().invoke(app, [command, "--help"], terminal_width=80).output.splitlines()


#: the commands with many options, and the most lines their --help may take at 80 columns
LONG = {"plan": 80, "execute": 95, "sweep": 90, "tune": 90, "track": 72, "compare": 65}


@pytest.mark.parametrize("command", sorted(LONG))
def test_help_is_grouped_in_panels_and_fits_at_80_columns(command):
    from rich.cells import cell_len

    lines = _help(command)
    assert len(lines) <= LONG[command], "\n".join(lines)
    assert max(cell_len(x) for x in lines) <= 80
    heads = [x[:-1] for x in lines if re.fullmatch(r"[A-Z][^ ].*:", x) and not x.startswith("Usage")]
    order = ["Arguments", *V.PANEL_ORDER, "Help"]
    assert len(heads) >= 4 and heads == sorted(heads, key=order.index), heads  # the panels, in order
    text = " ".join(lines)
    assert text.count("thesis value where it has one") <= 1  # said once, by the panel
    # one line an option where it fits: most options' help is one line beside the option
    opts = [i for i, x in enumerate(lines) if x.startswith("  --")]
    one = sum(1 for i in opts if i + 1 >= len(lines) or not lines[i + 1].startswith(" " * 6))
    assert one >= 0.75 * len(opts), f"{one} of {len(opts)} options on one line"


def test_a_panels_facts_do_not_read_as_an_option_row():
    """reproduce --help showed 'Run:' then '  --only with all only', a garbled option row."""
    lines = _help("reproduce")
    assert [x.split()[:2] for x in lines if x.startswith("  --only")] == [["--only", "TEXT"]]
    assert "with all, --only picks the scenarios" in " ".join(lines)
