"""The ``labkit`` command line (typer): the app and its one entry point :func:`main` live in
:mod:`labkit.cli.app`, one module a command beside it."""
from labkit.cli.app import main

__all__ = ["main"]
