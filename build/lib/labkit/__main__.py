"""``python -m labkit``: the same entry point as the ``labkit`` command."""
from labkit.cli.app import main

if __name__ == "__main__":
    main()
