"""The compiler of the fast path: numba's ``njit`` with an on-disk cache, or, where numba cannot
be imported, a decorator that leaves the function as plain Python (then :data:`AVAILABLE` is
False and labkit.ch2.fast offers no scheme, saying why).

numba invalidates a cached function when its own source file changes, not when a function it
calls in another file does; so this module keeps a digest of all the package's sources beside
the cache and drops the package's cached kernels when any source changed (a stale kernel would
compute the old equations).
"""
from __future__ import annotations

import hashlib
from pathlib import Path

try:
    import numba as _numba
except Exception as exc:  # pragma: no cover - numba is a dependency; this is the escape hatch
    _numba = None
    WHY_NOT = f"numba cannot be imported ({type(exc).__name__}: {exc})"
else:
    # NUMBA_DISABLE_JIT=1 makes @njit return the plain function: no overloads, no cache, and the
    # "compiled" loop would run as slow Python; the readable solution is the better path then
    WHY_NOT = "numba's JIT is disabled (NUMBA_DISABLE_JIT)" if _numba.config.DISABLE_JIT else None

AVAILABLE = _numba is not None and WHY_NOT is None

HERE = Path(__file__).resolve().parent
STAMP = "labkit-fast-sources.sha256"


def sources_digest() -> str:
    """sha256 of the package's sources that hold compiled functions (``@njit``) and of this
    module, in name order: an edit of the Python wrappers (``__init__``) keeps the kernels."""
    h = hashlib.sha256()
    for f in sorted(HERE.glob("*.py")):
        text = f.read_bytes()
        if f.name == "jit.py" or b"@njit" in text:
            h.update(f.name.encode())
            h.update(text)
    return h.hexdigest()


def drop_stale_cache(cache: Path | None = None) -> bool:
    """Remove the package's numba cache files when the sources differ from those they were built
    from (by :data:`STAMP`); True if it removed any. A cache elsewhere (NUMBA_CACHE_DIR) or a
    read-only folder is left alone: numba then recompiles what changed in its own file only."""
    if _numba is None or getattr(_numba.config, "CACHE_DIR", ""):
        return False
    cache = cache or HERE / "__pycache__"
    try:
        digest = sources_digest()
        stamp = cache / STAMP
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        removed = False
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink()
            removed = True
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest + "\n")
        return removed
    except OSError:
        return False


drop_stale_cache()


def njit(fn=None, **kw):
    """``numba.njit(cache=True, …)``; the identity where numba is missing."""
    if _numba is None:
        return fn if fn is not None else (lambda f: f)
    opts = {"cache": True, "nogil": True, **kw}
    if fn is None:
        return _numba.njit(**opts)
    return _numba.njit(**opts)(fn)
