"""The child side of the grader: runs student functions on inputs, returns their outputs.

The parent (:mod:`labkit.grading.runner`) starts :func:`serve` in a fresh interpreter
(``python -P -m labkit.grading.child IMPL [FOLDER]``), sends over stdin batches of calls
``(function path, args, kwargs)`` and reads back one outcome per call. The child never sees a
reference value or a score: it only runs code and reports what came back, as plain data
(:mod:`labkit.grading.wire`) the parent checks field by field and never unpickles. A student's
``print`` goes to stderr so that ``--json`` on stdout stays parseable.
"""
from __future__ import annotations

import os
import pickle
import sys
import struct
import traceback

from labkit.grading import wire

# outcome tags sent back to the parent
OK, ERR = "ok", "err"


def _text(get, limit: int = 500) -> str:
    """``get()`` as a plain str, whatever a student's class does (a ``__str__`` that raises, a
    ``__module__`` that is not a string): the frame must hold nothing but plain data."""
    try:
        s = get()
        s = str.__str__(s) if isinstance(s, str) else str.__str__(str(s))
    except BaseException:  # noqa: BLE001 — student code may raise anything, even SystemExit
        s = "?"
    return s[:limit]


def _student_frame(tb) -> str:
    """The last traceback line that is not labkit/numpy internals: where the student's code broke."""
    frames = traceback.extract_tb(tb)
    keep = [f for f in frames if "labkit/grading" not in f.filename.replace("\\", "/")]
    if not keep:
        return ""
    f = keep[-1]
    return f"{os.path.basename(f.filename)}:{f.lineno} ({f.name})"


def _resolve(impl, path: str):
    step, _, func = path.partition(".")
    module = getattr(impl, step)
    try:
        return getattr(module, func)
    except AttributeError:
        raise AttributeError(f"{step}.py has no function {func!r}") from None


def _type_names(e: BaseException) -> list:
    """"module.qualname" of the exception's class and all its bases: the parent judges an
    expected error by these names (an exception object is never sent, and a student's own
    class called SingularityError must not pass for labkit.errors.SingularityError)."""
    try:
        mro = list(type(e).__mro__)[:64]
    except BaseException:  # noqa: BLE001
        return []
    return [_text(lambda c=c: c.__module__, 200) + "." + _text(lambda c=c: c.__qualname__, 200) for c in mro]


def _error_item(e: BaseException) -> list:
    where = _text(lambda: _student_frame(e.__traceback__), 300)
    return [ERR, _text(lambda: type(e).__name__, 200), _text(lambda: e), where, _type_names(e)]


def run_call(impl, path: str, args, kwargs) -> list:
    """One call -> ``[OK, value]`` or ``[ERR, exception type, message, where, type names]``, all
    plain data (:mod:`labkit.grading.wire`): a returned object that is not numbers, strings or
    containers of them becomes an ERR naming its type, never something the parent must unpickle."""
    try:
        value = _resolve(impl, path)(*args, **kwargs)
    except BaseException as e:  # noqa: BLE001 — student code may raise anything, even SystemExit
        return _error_item(e)
    try:
        return [OK, wire.encode_checked(value)]
    except wire.Unsupported as e:
        return [ERR, wire.UNSUPPORTED, _text(lambda: e), "", []]
    except BaseException as e:  # noqa: BLE001 — e.g. a list subclass whose __iter__ raises
        kind = _text(lambda: f"{type(value).__module__}.{type(value).__qualname__}", 200)
        return [ERR, wire.UNSUPPORTED, f"your function returned an object of type {kind} that cannot be sent "
                f"back ({_text(lambda: type(e).__name__, 100)}); return numpy arrays / floats (or tuples / lists "
                f"of them)", "", []]


def send_request(stream, obj) -> None:
    """Parent -> child: a length-prefixed pickle (the child trusts its parent; never the reverse)."""
    data = pickle.dumps(obj)
    stream.write(struct.pack("<Q", len(data)) + data)
    stream.flush()


def read_request(stream):
    head = stream.read(8)
    if len(head) < 8:
        raise EOFError
    (size,) = struct.unpack("<Q", head)
    data = stream.read(size)
    if len(data) < size:
        raise EOFError
    return pickle.loads(data)


def _watch_parent() -> None:
    """Exit when the parent is gone (killed grader): a hung student loop must not outlive it."""
    import threading
    import time

    parent = os.getppid()

    def watch():
        while True:
            time.sleep(1.0)
            if os.getppid() != parent:
                os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def bind_package(name: str, folder: str) -> None:
    """Make ``import name`` give the package in ``folder``, whatever sys.path holds: the folder
    the parent's ``labkit.impl.load(name)`` resolved, so parent and child grade the same code."""
    import importlib.util
    from pathlib import Path

    init = Path(folder) / "__init__.py"
    spec = importlib.util.spec_from_file_location(name, init, submodule_search_locations=[str(folder)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    if init.exists():
        spec.loader.exec_module(mod)


def serve(impl_name: str, folder=None) -> None:
    """Child main loop: requests (pickles) on stdin, answers (:mod:`labkit.grading.wire` JSON
    frames) on the original stdout. The parent's ("hello", nonce) comes first; every answer
    carries the nonce of the request it answers, so the parent refuses any frame it did not ask
    for. Answer ("calls", nonce, [...]) batches until stdin closes or ("stop",) arrives.
    ``folder``: where ``impl_name`` (solutions or exercises) lives, as the parent resolved it."""
    # the protocol keeps the original stdout; fd 1 (print, C-level writes) goes to stderr so
    # that nothing a student prints can corrupt the answers or the parent's --json output
    proto_out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    # likewise a student's input() must not eat the parent's requests: fd 0 becomes /dev/null
    proto_in = os.fdopen(os.dup(0), "rb")
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    _watch_parent()
    try:
        hello = read_request(proto_in)
    except (EOFError, OSError):
        return
    nonce = hello[1]
    os.environ.setdefault("MPLBACKEND", "Agg")
    import warnings

    warnings.simplefilter("ignore")  # a NaN or a bad shape is reported by the check itself
    import numpy  # noqa: F401  — warm the heavy imports before the first timed call
    import labkit.model.robot  # noqa: F401
    from labkit import impl as impl_mod

    if impl_name != "solutions":
        # the reference is installed beside labkit: graded code must not simply import it
        # (and the checkout's top-level folder, when the child runs from a source tree)
        sys.modules[impl_mod.PACKAGES["solutions"]] = None
        sys.modules["solutions"] = None
    try:
        if folder is not None:
            bind_package(impl_mod.PACKAGES.get(impl_name, impl_name), folder)
        impl = impl_mod.load(impl_name)
    except BaseException as e:  # noqa: BLE001
        wire.write_frame(proto_out, {"kind": "fatal", "nonce": nonce,
                                     "message": _text(lambda: f"{type(e).__name__}: {e}")})
        return
    wire.write_frame(proto_out, {"kind": "ready", "nonce": nonce})
    while True:
        try:
            msg = read_request(proto_in)
        except (EOFError, OSError):
            return
        if msg[0] == "stop":
            return
        _, nonce, calls = msg
        out = []
        for blob in calls:
            # each call unpickles its own copy: a function that mutates its inputs cannot change
            # the inputs of the next call (the parent judges against unmodified inputs)
            path, args, kwargs = pickle.loads(blob)
            out.append(run_call(impl, path, args, kwargs))
        wire.write_frame(proto_out, {"kind": "done", "nonce": nonce, "out": out})
