"""``python -m labkit``: the same entry point as the ``labkit`` command."""
from labkit.cli import main

if __name__ == "__main__":
    main()
