"""The ``labkit`` command line, assembled from one module a command (``register(app)``). Every command runs
through :mod:`labkit.cli.runner` (a labkit error: one line, exit 2; an interrupt: exit 130, the run's files
removed; never a traceback), writes only through :mod:`labkit.outputs` and shares :mod:`labkit.cli.common`."""
from __future__ import annotations

import os

os.environ["MPLBACKEND"] = "Agg"  # labkit never opens a window (and MPLBACKEND=weird fails at import)

import typer  # noqa: E402
import typer.core  # noqa: E402

from labkit.cli import (bench, compare, demo, execute, grade, plan, release, reproduce, robots,  # noqa: E402
                        show, sweep, track, tune)
from labkit.cli import study_preview  # noqa: E402  (beyond the thesis: issue 23)
from labkit.cli.runner import LabkitTyper  # noqa: E402

class _Ordered(typer.core.TyperGroup):
    def list_commands(self, ctx):
        return list(self.commands)  # as registered below, not alphabetical


# plain click help (rich_markup_mode=None): wraps to the terminal, readable at 80 columns, where
# rich's boxed layout gives the help text a third of the width
app = LabkitTyper(cls=_Ordered, add_completion=True, no_args_is_help=True, pretty_exceptions_enable=False,
                  rich_markup_mode=None)


def _version(value: bool) -> None:
    if value:
        from labkit import __version__

        typer.echo(f"labkit {__version__}")
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print labkit's version and exit")) -> None:
    """labkit: optimal redundancy control of robot manipulators (Al Khudir's thesis), headless in
    PyBullet with Pinocchio dynamics."""


# the order ``labkit --help`` lists them in: look, plan, run, reproduce, learn, measure; execute,
# sweep and tune reuse plan's options, so they come after it
for _m in (robots, show, plan, execute, track, sweep, tune, compare, reproduce, demo, grade, bench, release):
    _m.register(app)
study_preview.register(app)
