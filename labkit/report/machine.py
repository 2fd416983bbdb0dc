"""What a run ran on: labkit's and its dependencies' versions, the CPU, the cores, the OS."""
from __future__ import annotations

import os
import platform
import resource
import sys
from importlib import metadata

#: the packages whose versions decide the numbers
PACKAGES = ("numpy", "scipy", "pin", "pybullet", "toppra", "osqp", "numba", "matplotlib", "typer", "rich")


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def describe(cpu_time_s=None) -> dict:
    """Versions, CPU model, usable cores, OS and Python (and the run's CPU time when given), a flat dict."""
    from labkit import __version__

    versions = {"labkit": __version__, "python": platform.python_version()}
    for p in PACKAGES:
        try:
            versions[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            versions[p] = "not installed"
    return {"versions": versions, "cpu": _cpu_model(), "cores": len(os.sched_getaffinity(0)),
            "os": f"{platform.system()} {platform.release()} ({platform.machine()})",
            "python_executable": sys.executable, **({} if cpu_time_s is None else {"cpu_time_s": cpu_time_s})}


def cpu_seconds() -> float:
    """CPU time of this process and its waited-for children (the sandboxes): labkit's own share of the wall time."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime
