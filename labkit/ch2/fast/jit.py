"""The compiler of the fast path: numba's ``njit`` with an on-disk cache, or, where numba cannot
be imported, a decorator that leaves the function as plain Python (then :data:`AVAILABLE` is
False and labkit.ch2.fast offers no scheme, saying why)."""
from __future__ import annotations

try:
    import numba as _numba
except Exception as exc:  # pragma: no cover - numba is a dependency; this is the escape hatch
    _numba = None
    WHY_NOT = f"numba cannot be imported ({type(exc).__name__}: {exc})"
else:
    WHY_NOT = None

AVAILABLE = _numba is not None


def njit(fn=None, **kw):
    """``numba.njit(cache=True, …)``; the identity where numba is missing."""
    if _numba is None:
        return fn if fn is not None else (lambda f: f)
    opts = {"cache": True, "nogil": True, **kw}
    if fn is None:
        return _numba.njit(**opts)
    return _numba.njit(**opts)(fn)
