"""Work budgets: every option that sets an amount of work is checked before the work starts, its cost
estimated from the value and a value over the budget refused with the estimate and the largest (or
smallest) value accepted. Budgets are counts, not seconds, so a refusal does not depend on the
machine; the thesis' settings sit far inside them. ``LABKIT_BUDGET`` (a factor ≥ 1) raises them all.

Example:
    >>> check_count("ds", 0.001, 1 / 0.001, JOINT_PATH_SAMPLES, "joint-path samples",
    ...             largest=lambda n: 1 / n, kind="min")
    >>> try:
    ...     check_count("ds", 1e-7, 1e7, JOINT_PATH_SAMPLES, "joint-path samples", largest=lambda n: 1 / n,
    ...                 kind="min", what="a sample of s")
    ... except InputError as e:
    ...     print(str(e).split(" (")[0])
    ds = 1e-07: expected a sample of s ≥ 1e-05: 1e-07 asks for 1e+07 joint-path samples, more than the budget of 1e+05
"""
from __future__ import annotations

import math
import os
from typing import Callable, Optional

from labkit.errors import InputError

#: joint-path samples 1/Δs of one plan (RK4 steps along s ∈ [0, 1])
JOINT_PATH_SAMPLES = 1e5
#: TOPP grid points of one plan (also after its refinement)
TOPP_GRID = 1e5
#: time steps of (2.29) at 1 ms (``--q0-tmax`` seconds → 1000 steps a second)
AUTO_Q0_STEPS = 1e6
#: control steps t_f / T_s of all the Ch. 3 runs of one command (each stores its signals)
CONTROL_STEPS = 1e6
#: runs of one preview sweep (``track --sweep``: the previews and the reference run)
SWEEP_RUNS = 100
#: plans of one search or sweep: a sweep's points (the product of its axes), a tuning run's
#: ``--budget`` (``tune``; ``compare --tune`` and ``reproduce --tuned``: per method)
PLANS = 1e4
#: local worker processes of one command (``--workers``: sweep, tune, compare, grade --batch); each
#: is a labkit process of its own
LOCAL_WORKERS = 32
#: collocation intervals N of one minimum-time NLP (``compare --intervals``)
COLLOCATION_INTERVALS = 2000
#: bytes of a task or robot file
FILE_BYTES = 1 << 20
#: bytes of a URDF a robot file names
URDF_BYTES = 1 << 26
#: points of a spline path
SPLINE_POINTS = 1e4


def scale() -> float:
    """``LABKIT_BUDGET`` (default 1; values below 1 or not numbers are ignored)."""
    try:
        k = float(os.environ.get("LABKIT_BUDGET", "1"))
    except ValueError:
        return 1.0
    return k if math.isfinite(k) and k >= 1 else 1.0


def _g(x: float) -> str:
    if isinstance(x, int) and not isinstance(x, bool) and abs(x) < 10 ** 7:
        return str(x)  # a count as the user wrote it (32 workers, not 3.2e+01)
    return f"{x:.3g}"


def check_count(name: str, value, cost: float, budget: float, unit: str,
                largest: Optional[Callable[[float], float]] = None, kind: str = "max", what: str = "a value",
                note: str = "") -> None:
    """Refuse ``value`` of ``name`` when its ``cost`` (in ``unit``; inf or NaN: beyond counting) is over
    ``budget`` × :func:`scale`, saying the estimate and ``largest(budget)`` (the smallest for ``kind="min"``)."""
    limit = budget * scale()
    if cost == cost and cost <= limit:  # NaN and inf fail
        return
    bound = "" if largest is None else f" {'≥' if kind == 'min' else '≤'} {_g(largest(limit))}"
    shown = _g(value) if isinstance(value, (int, float)) else value
    asks = (f"{shown} is beyond any budget of {unit}" if not math.isfinite(cost) else
            f"{shown} asks for {_g(cost)} {unit}, more than the budget of {_g(limit)}")
    raise InputError(name=name, value=value,
                     expected=f"{what}{bound}: {asks}{note} (LABKIT_BUDGET=10 multiplies every budget by 10)")


def workers(n) -> int:
    """``--workers``: a whole number ≥ 1 of local worker processes, within :data:`LOCAL_WORKERS`."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(name="workers", value=n, expected="a whole number ≥ 1 of local worker processes")
    check_count("workers", n, n, LOCAL_WORKERS, "worker processes", largest=lambda k: int(k),
                what="a whole number of local worker processes")
    return int(n)
