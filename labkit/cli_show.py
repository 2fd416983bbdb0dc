"""CLI commands (registered on the labkit app by labkit.cli)."""


def register(app):
    pass
