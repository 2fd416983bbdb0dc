"""The one import of pybullet: its C extension prints its build date on stderr at import, and
every labkit command would start with that line, so fd 2 points at /dev/null for the import only."""
from __future__ import annotations


def _import_pybullet_quietly():
    import os
    import sys

    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
    return pybullet


p = _import_pybullet_quietly()
