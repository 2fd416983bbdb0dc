"""The ``labkit`` command line (typer): the app lives in :mod:`labkit.cli.app`, one module a
command beside it; every command runs through :mod:`labkit.cli.runner`, whose :func:`main` is the
one entry point (it prepares stdio, encodings and matplotlib before the app is imported)."""


def main(argv=None) -> int:
    """``labkit`` and ``python -m labkit`` (:func:`labkit.cli.runner.main`)."""
    from labkit.cli.runner import main as run_main

    return run_main(argv)


__all__ = ["main"]
