"""One option name, one meaning: the help and panel of every option more than one command has, said once
(``opt("--json", False)``); a command's own facts go in its panel titles and docstring
(tests/cli/test_vocabulary.py). A renamed option stays hidden and refuses itself with the new name
(:func:`renamed`).

Example:
    >>> o = opt("--json", False)
    >>> o.help, o.rich_help_panel
    ('print JSON instead of the table', 'Output')
"""
from __future__ import annotations

import re

import typer
import typer.core
from typer._click.formatting import wrap_text

from labkit.errors import InputError

#: the panels of ``--help``, in the order a command lists them (typer's ``rich_help_panel``,
#: drawn as sections by :class:`labkit.cli.help.PanelCommand`)
TASK, METHOD, START, LIMITS, RUN, STUDY, WHERE, OUTPUT, MEDIA = (
    "Task", "Method", "Start on the path", "Limits and samples", "Run", "Study", "Where it runs", "Output",
    "Pictures and animation")
PANEL_ORDER = (TASK, METHOD, START, LIMITS, RUN, STUDY, WHERE, OUTPUT, MEDIA)

#: option -> (help, panel); the help fits one line beside its option at 80 columns where it can
SHARED: dict[str, tuple[str, str]] = {
    # the task
    "--robot": ("a robot labkit knows (labkit robots lists them)", TASK),
    "--robot-file": ("your own robot, a TOML file (docs/robots.md)", TASK),
    "--task": ("a named task of this panel's list; 'list' prints them", TASK),
    "--task-file": ("a TOML task file (docs/task-file.md) instead of --task", TASK),
    "--q0": ("start configuration [rad]: v1,v2,... (pi allowed)", TASK),
    "--shift-path": ("translate the path so that x(0) = f(q0)", TASK),
    # the method
    "--method": ("the method, one of this panel's list", METHOD),
    "--impl": ("solutions | exercises | PATH to your step files", METHOD),
    "--kp": ("task PD gain Kp = kp·I of (2.28) or (3.12)", METHOD),
    "--kd": ("task PD gain Kd = kd·I of (2.28) or (3.12)", METHOD),
    # limits and samples
    "--tau-scale": ("fraction of τ_max to use (experiments: 0.95)", LIMITS),
    "--qd-scale": ("fraction of q̇_max to use (experiments: 0.95)", LIMITS),
    "--ds": ("sample Δs of the joint path", LIMITS),
    "--topp-grid": ("TOPP grid points along the path", LIMITS),
    "--plant": ("pybullet | model (Euler) | zoh (RK4, τ held) | kinematic (q̈)", RUN),
    # studies
    "--budget": ("plans each method's tuning may make (labkit tune)", STUDY),
    "--workers": ("worker processes here (default: the usable cores)", WHERE),
    "--scheduler": ("a Dask scheduler tcp://HOST:PORT (labkit[cluster])", WHERE),
    "--scheduler-timeout": ("seconds to wait for the scheduler", WHERE),
    "--quick": ("coarse settings: quicker, less exact (what the tests run)", RUN),
    "--only": ("only the items in whose name each word of this begins a word", RUN),
    # the class challenge (labkit grade, labkit release)
    "--challenge": ("the class challenge (challenge.py) instead of the steps", RUN),
    "--challenge-file": ("the challenge's TOML (default: labkit's own)", RUN),
    # output
    "--json": ("print JSON instead of the table", OUTPUT),
    "--out": ("folder for the files (figures, JSON) of the run", OUTPUT),
    "--force": ("overwrite what an earlier run wrote", OUTPUT),
    "--seed": ("seed of the random draws: the same seed draws the same again", RUN),
    "--deadline": ("seconds the grading of one submission may take", RUN),
    "--step": ("only these steps, e.g. ex04_acc, ex04 or 4 (comma-separated)", RUN),
    "--figures": ("which figures --out writes, a comma list", OUTPUT),
    "--size": ("picture size WIDTHxHEIGHT in pixels", MEDIA),
    "--camera": ("yaw,pitch[,distance] in °, °, m (default: fitted)", MEDIA),
}


def opt(name: str, default, *more_decls: str, help: str | None = None, panel: str | None = None, **kw):
    """``typer.Option`` with ``name``'s shared help and panel (a command's own gives both)."""
    shared = SHARED.get(name)
    if shared is not None and help is not None:
        raise ValueError(f"{name} has one help text, labkit.cli.vocabulary's")
    text, where = shared if shared is not None else (help or "", panel)
    return typer.Option(default, name, *more_decls, help=text, rich_help_panel=panel or where, **kw)


def renamed(old: str, now: str):
    """A hidden option ``old`` that refuses itself in one line naming what it is called now."""
    def refuse(ctx, param, value):
        if value is not None and not getattr(ctx, "resilient_parsing", False):
            raise InputError(f"{old} is now {now}")
        return value

    return typer.Option(None, old, hidden=True, callback=refuse, expose_value=False, is_eager=False)


class PanelCommand(typer.core.TyperCommand):
    """``--help`` in plain click sections, one per panel (:data:`PANEL_ORDER`, then the command's own): it wraps
    to the terminal, where rich's boxed panels leave help a third; a title may carry facts after a colon."""

    #: the first column's width: most option names and metavars fit, their help starts beside them
    COLUMN = 19
    #: typer's metavars, shorter (the help beside them gets the width)
    METAVARS = {"<float>": "X", "<int>": "N", "<str>": "TEXT", "<path>": "PATH", "<list[str]>": "TEXT", "<int range>": "N",
                "<float range>": "X"}

    def format_options(self, ctx, formatter):
        groups: dict = {}
        details: dict = {}  # panel -> the command's own facts of it (a title's text after ": ")
        for p in self.get_params(ctx):
            rec = p.get_help_record(ctx)
            if rec is None:
                continue
            name, text = rec
            for long, short in self.METAVARS.items():
                name = name.replace(long, short)
            # typer's "  [default: (X)]" (it brackets a str default) as "(default X)": shorter, one line
            text = re.sub(r"\s*\[default: \(?(.*?)\)?\]$", r" (default \1)", text)
            title = "Arguments" if p.param_type_name == "argument" else (
                getattr(p, "rich_help_panel", None) or ("Help" if p.name == "help" else OUTPUT))
            head, _, detail = title.partition(": ")
            groups.setdefault(head, []).append((name, text))
            if detail:
                details.setdefault(head, detail)

        def rank(head):
            order = ("Arguments",) + PANEL_ORDER + ("Help",)
            return order.index(head) if head in order else len(order) - 1

        # one column width for every panel, so the help texts line up down the page
        first = max([len(n) for rows in groups.values() for n, _ in rows if len(n) <= self.COLUMN] or [self.COLUMN])
        for head in sorted(groups, key=rank):
            detail = details.get(head)
            with formatter.section(head):
                pad = " " * formatter.current_indent
                if detail:  # the command's own facts of this panel, wrapped under its heading
                    formatter.write(wrap_text(detail, formatter.width - len(pad), initial_indent=pad,
                                              subsequent_indent=pad) + "\n")
                for name, text in groups[head]:
                    lead = pad + name
                    if text and len(name) <= first:
                        lead = lead.ljust(len(pad) + first + 2)
                    elif text:
                        lead += "\n" + " " * (len(pad) + first + 2)
                    body = wrap_text(text, max(formatter.width - len(pad) - first - 2, 20))
                    formatter.write(lead + body.replace("\n", "\n" + " " * (len(pad) + first + 2)) + "\n")
