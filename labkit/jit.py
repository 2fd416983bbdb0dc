"""Compiling the reference as written: numba's ``njit`` applied to the solutions' own functions.

:func:`as_written` hands every function of the given modules to numba unchanged (the same code
object), in a copy of its module's namespace where the other given modules' functions are their
compiled versions; the modules themselves stay plain Python for students, grader and readable path.
The disk cache has one folder per set of modules (by name and file) and digest of every source
involved (the modules, this file, numba's version): numba alone checks only a function's own file,
so a caller of an edited function elsewhere would keep the old equations. Older digests of the same
modules are removed. Without numba, or with its JIT disabled, :data:`AVAILABLE` is False and
:data:`WHY_NOT` says why; the callers then run the readable path.

Two things differ from numba's defaults, because a robot's math is many operations on 2- to
7-element arrays where numba's fixed costs dominate:

* ``a @ b`` of float64 operands no larger than :data:`SMALL` is a plain loop instead of a BLAS call
  (about 100 ns a call on 3 x 3, five times the loop); the result differs in the last bits only;
* reference counts are plain increments instead of lock-prefixed atomics (30 % of a compiled ACC
  right-hand side on a 2-core VM; :func:`_plain_refcounts`), exact because the compiled functions
  hold the GIL (they are not ``nogil``).

Example:
    >>> import types
    >>> mod = types.ModuleType("toy")
    >>> exec("import numpy as np\\ndef norm2(v):\\n    return v @ v\\n"
    ...      "def twice(v):\\n    return 2.0 * norm2(v)\\n", mod.__dict__)
    >>> fast = as_written(mod, cache=False)["toy"]  # a module without a file: nothing to cache
    >>> import numpy as np
    >>> float(fast.twice(np.array([3.0, 4.0]))), mod.twice is not fast.twice
    (50.0, True)
"""
from __future__ import annotations

import hashlib
import shutil
import types
from pathlib import Path

from labkit.cachedir import cache_root  # here too: where the compiled code is kept

try:
    import numba as _numba
except Exception as exc:  # pragma: no cover - numba is a dependency; this is the escape hatch
    _numba = None
    WHY_NOT: str | None = f"numba cannot be imported ({type(exc).__name__}: {exc})"
else:
    # NUMBA_DISABLE_JIT=1 makes @njit return the plain function: the "compiled" path would run
    # as slow Python, so the readable path is the better one then
    WHY_NOT = "numba's JIT is disabled (NUMBA_DISABLE_JIT)" if _numba.config.DISABLE_JIT else None

AVAILABLE = _numba is not None and WHY_NOT is None
#: ``@`` of float64 arrays whose every dimension is at most this runs as a loop when compiled
SMALL = 32
_MATMUL_INSTALLED = False


def digest(modules) -> str:
    """sha256 of the sources of ``modules``, of this file and of numba's version."""
    h = hashlib.sha256(str(getattr(_numba, "__version__", "")).encode())
    for src in sorted({getattr(m, "__file__", None) or m.__name__ for m in modules} | {__file__}):
        h.update(src.encode())
        try:
            h.update(Path(src).read_bytes())
        except OSError:
            h.update(b"?")
    return h.hexdigest()[:20]


def _cache_class(folder: Path, stamp: str):
    """numba's function cache, kept in ``folder`` and fresh while ``stamp`` is the same."""
    from numba.core import caching

    class Locator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._path = str(folder / self.get_suitable_cache_subpath(py_file))

        def get_cache_path(self):
            return self._path

        def get_source_stamp(self):
            return stamp  # every source's digest, not the mtime of the function's own file

        @classmethod
        def from_function(cls, py_func, py_file):
            return cls(py_func, py_file)

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes = [Locator]

    class Cache(caching.FunctionCache):
        _impl_class = Impl

    return Cache


def _prune(folder: Path, keep: str) -> None:
    """Remove the caches of the same modules built from other sources (other digests)."""
    try:
        for d in folder.iterdir():
            if d.is_dir() and d.name != keep:
                shutil.rmtree(d, ignore_errors=True)
    except OSError:
        pass


def _install_small_matmul() -> None:
    """Register, once per process, numba's implementation of ``@`` for small float64 operands
    (see the module docstring); larger ones, and every other type, take numba's own (BLAS)."""
    global _MATMUL_INSTALLED
    if _MATMUL_INSTALLED:
        return
    import operator

    import numpy as np
    from numba import types as nt
    from numba.extending import overload

    small = SMALL

    @overload(operator.matmul, target="cpu")  # tried before numba's generic one
    def _matmul(a, b):
        if not all(isinstance(x, nt.Array) and x.dtype == nt.float64 and x.ndim in (1, 2) for x in (a, b)):
            return None
        if (a.ndim, b.ndim) == (1, 1):
            def vv(a, b):
                if a.shape[0] != b.shape[0]:
                    raise ValueError("matmul: mismatch in its core dimension")
                s = 0.0
                for k in range(a.shape[0]):
                    s += a[k] * b[k]
                return s
            return vv
        if (a.ndim, b.ndim) == (2, 1):
            def mv(a, b):
                m, K = a.shape
                if K != b.shape[0]:
                    raise ValueError("matmul: mismatch in its core dimension")
                if max(m, K) > small:
                    return np.dot(a, b)
                out = np.empty(m)
                for i in range(m):
                    s = 0.0
                    for k in range(K):
                        s += a[i, k] * b[k]
                    out[i] = s
                return out
            return mv
        if (a.ndim, b.ndim) == (1, 2):
            def vm(a, b):
                K, n = b.shape
                if K != a.shape[0]:
                    raise ValueError("matmul: mismatch in its core dimension")
                if max(n, K) > small:
                    return np.dot(a, b)
                out = np.zeros(n)
                for k in range(K):
                    for j in range(n):
                        out[j] += a[k] * b[k, j]
                return out
            return vm

        def mm(a, b):
            m, K = a.shape
            n = b.shape[1]
            if K != b.shape[0]:
                raise ValueError("matmul: mismatch in its core dimension")
            if max(m, n, K) > small:
                return np.dot(a, b)
            out = np.zeros((m, n))
            for i in range(m):
                for k in range(K):
                    for j in range(n):
                        out[i, j] += a[i, k] * b[k, j]
            return out
        return mm

    _MATMUL_INSTALLED = True


def _plain_refcounts() -> None:
    """Make numba's runtime count references with plain loads and stores, if it is not built yet in this
    process (else the atomic counts stay, only slower). numba's own ``nrtdynmod._disable_atomicity``
    returns the old count where the new one is expected, so it frees nothing."""
    try:  # numba's internals: where they are not as in the pinned numba, the atomic counts stay
        from numba.core.runtime import nrt, nrtdynmod

        if nrt.rtsys._init or getattr(nrtdynmod, "_labkit_plain", False) or not (
                hasattr(nrtdynmod, "_define_atomic_inc_dec") and hasattr(nrtdynmod, "_word_type")):
            return
    except (ImportError, AttributeError):
        return
    from llvmlite import ir

    def inc_dec(module, op, ordering):
        word = nrtdynmod._word_type
        fn = ir.Function(module, ir.FunctionType(word, [word.as_pointer()]), name=f"nrt_atomic_{op}")
        b = ir.IRBuilder(fn.append_basic_block())
        new = getattr(b, op)(b.load(fn.args[0]), ir.Constant(word, 1))
        b.store(new, fn.args[0])
        b.ret(new)  # the new count, as the atomic version returns
        return fn

    nrtdynmod._define_atomic_inc_dec = inc_dec
    nrtdynmod._labkit_plain = True


def _at_level(compile_, level: int):
    """``compile_`` (a dispatcher's) with LLVM's optimisation passes at ``level`` instead of
    numba's (``NUMBA_OPT``, 3); the callees it compiles with it get the same level."""
    def compile_at(sig):
        from numba.core import config

        old = config.OPT
        config.OPT = config._OptLevel(level)
        try:
            return compile_(sig)
        finally:
            config.OPT = old

    return compile_at


def as_written(*modules, cache: bool = True, opt: int | None = None) -> dict[str, types.SimpleNamespace]:
    """Every function of ``modules`` compiled as written, by module short name:
    ``as_written(ex01, ex03)["ex03_wpv"].q_gamma``, compiled (or loaded) at first call; ``opt``: LLVM's
    optimisation level (None: numba's). RuntimeError when :data:`AVAILABLE` is False."""
    if not AVAILABLE:
        raise RuntimeError(WHY_NOT)
    _install_small_matmul()
    _plain_refcounts()
    stamp = digest(modules)
    Cache = None
    if cache:
        # a folder per set of modules and their files (two installs sharing the cache keep theirs apart),
        # in it one per digest of their sources
        key = hashlib.sha1(" ".join(sorted(f"{m.__name__}={getattr(m, '__file__', None)}" for m in modules))
                           .encode()).hexdigest()[:12]
        folder = cache_root() / key / stamp
        try:
            folder.mkdir(parents=True, exist_ok=True)
            _prune(folder.parent, stamp)
            Cache = _cache_class(folder, stamp)
        except OSError:  # a read-only place: compile in memory only
            Cache = None
    names = {m.__name__ for m in modules}
    spaces = {m.__name__: dict(vars(m)) for m in modules}
    compiled: dict = {}  # the original function -> its dispatcher
    for m in modules:
        ns = spaces[m.__name__]
        for name, f in list(ns.items()):
            if isinstance(f, types.FunctionType) and f.__module__ == m.__name__:
                g = types.FunctionType(f.__code__, ns, f.__name__, f.__defaults__, f.__closure__)
                g.__kwdefaults__, g.__doc__, g.__qualname__ = f.__kwdefaults__, f.__doc__, f.__qualname__
                d = _numba.njit(g)  # holding the GIL: see _plain_refcounts
                if Cache is not None:
                    d._cache = Cache(d.py_func)
                if opt is not None:
                    d.compile = _at_level(d.compile, opt)
                compiled[f] = d
    for ns in spaces.values():  # names imported from a sibling module point at its compiled version
        for name, v in list(ns.items()):
            if isinstance(v, types.FunctionType) and v in compiled:
                ns[name] = compiled[v]
    out = {}
    for modname in names:
        short = modname.rsplit(".", 1)[-1]
        out[short] = types.SimpleNamespace(**{k: v for k, v in spaces[modname].items()
                                             if isinstance(v, _numba.core.registry.CPUDispatcher)})
    return out
