"""The child side of the grader, sandboxed (:mod:`labkit.sandbox.launch`): loads a submission's
step files and runs its functions on the parent's inputs, answering with plain data
(:mod:`labkit.sandbox.wire`); it imports nothing of ``labkit.grading``.

Requests come on stdin as pickles (the child trusts its parent), answers go out as JSON frames
on the original stdout; ``print`` goes to stderr, ``input()`` reads /dev/null. Requests:
``("hello", nonce, setup)`` (write ``setup["files"]`` into ``submission/``; ``setup["blocked"]``:
steps refused at import; ``setup["warm"]``: the modules to import first, default :data:`WARM`),
``("load", nonce, step)``, ``("calls", nonce, [blob, ...])`` (each a pickled ``(path, args, kwargs)``;
an argument may be a :class:`Use`) and ``("stop",)``.
"""
from __future__ import annotations

import contextlib
import importlib
import importlib.abc
import importlib.machinery
import os
import pickle
import struct
import sys
import traceback
import types
import warnings

from labkit.sandbox import wire

# outcome tags sent back to the parent
OK, ERR = "ok", "err"
#: the package name a submission's step files are imported under (never ``solutions``)
PACKAGE = "labkit_submission"
#: the error name of a call whose input (an earlier call's answer) is missing
NO_INPUT = "MissingInput"
#: modules a submission must not import, whatever the file system shows: the grader, the
#: reference, and the compiled paths, which hand out the reference's functions (as ``py_func``)
BLOCKED_MODULES = ("labkit.grading", "labkit.solutions", "solutions", "labkit.sandbox.launch", "labkit.ch2.fast",
                   "labkit.ch3.compiled")

#: labkit's own loops around a submission's module, by the name the parent calls: (module,
#: function, step). The challenge's integrator runs here, under the deadline: it calls the
#: student's method thousands of times per path
DRIVERS = {"labkit:challenge": ("labkit.ch2.challenge", "joint_path", "challenge")}
#: what the child imports before its first timed call (the parent's imports, not the student's);
#: the hello's ``setup["warm"]`` may name others (the challenge: no scipy, its driver's modules)
WARM = ("numpy", "scipy.linalg", "labkit.errors", "labkit.model.robot", "labkit.validate")


class Use:
    """An argument that stands for what call ``index`` of the same batch returned (``item``: one
    entry of a returned tuple; ``star``: the returned tuple spread as the positional arguments).

    Example:
        >>> resolve_args((Use(0, item=1), 2.0), {}, [(10.0, 20.0)])
        ((20.0, 2.0), {})
    """

    def __init__(self, index: int, item=None, star: bool = False):
        self.index, self.item, self.star = int(index), item, bool(star)


class _Missing(Exception):
    pass


def _use_value(u: Use, outputs):
    if not 0 <= u.index < len(outputs) or outputs[u.index] is _FAILED:
        raise _Missing(u.index)
    v = outputs[u.index]
    if u.item is not None:
        try:
            v = v[u.item]
        except Exception:  # noqa: BLE001 — a student's odd return value
            raise _Missing(u.index) from None
    return v


def resolve_args(args, kwargs, outputs):
    out = []
    for a in args:
        v = _use_value(a, outputs) if isinstance(a, Use) else a
        if isinstance(a, Use) and a.star:
            if not isinstance(v, (tuple, list)):
                raise _Missing(a.index)
            out.extend(v)
        else:
            out.append(v)
    kw = {k: _use_value(v, outputs) if isinstance(v, Use) else v for k, v in kwargs.items()}
    return tuple(out), kw


_FAILED = object()


def _text(get, limit: int = 500) -> str:
    """``get()`` as a plain str whatever a student's class does (a ``__str__`` that raises, ...)."""
    try:
        s = get()
        s = str.__str__(s) if isinstance(s, str) else str.__str__(str(s))
    except BaseException:  # noqa: BLE001 — student code may raise anything, even SystemExit
        s = "?"
    return s[:limit]


class Submission(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """The step files of ``folder`` as ``labkit_submission.<step>``, each compiled from its UTF-8
    source (never byte code, a compiled module or another file: what is graded is what can be
    read); the folder's ``__init__.py`` never runs. Its own import finder: the step files and
    nothing else, the grader's packages and the broken steps refused."""

    def __init__(self, folder: str, blocked=(), steps=None):
        self.folder = os.path.realpath(folder)
        if steps is None:
            steps = [f[:-3] for f in os.listdir(self.folder) if f.endswith(".py") and f != "__init__.py"]
        self.steps, self.blocked = set(steps), set(blocked)
        pkg = types.ModuleType(PACKAGE)
        pkg.__path__ = []
        pkg.__spec__ = importlib.machinery.ModuleSpec(PACKAGE, None, is_package=True)
        sys.modules[PACKAGE] = pkg
        sys.meta_path.insert(0, self)

    def uninstall(self) -> None:
        """Undo the imports' set-up (outside the child, where the process goes on)."""
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        for name in [m for m in sys.modules if m == PACKAGE or m.startswith(PACKAGE + ".")]:
            del sys.modules[name]

    def is_student_file(self, filename: str) -> bool:
        try:
            return os.path.realpath(filename).startswith(self.folder + os.sep)
        except (TypeError, ValueError):
            return False

    def module(self, step: str):
        return importlib.import_module(f"{PACKAGE}.{step}")

    def resolve(self, path: str):
        if path in DRIVERS:  # labkit's own loop around a submission's module, run here in the sandbox
            module_name, func, step = DRIVERS[path]
            driver = getattr(importlib.import_module(module_name), func)
            module = self.module(step)
            return lambda *args, **kwargs: driver(module, *args, **kwargs)
        step, _, func = path.partition(".")
        module = self.module(step)
        try:
            return getattr(module, func)
        except AttributeError:
            raise AttributeError(f"{step}.py has no function {func!r}") from None

    def find_spec(self, fullname, path=None, target=None):
        if any(fullname == name or fullname.startswith(name + ".") for name in BLOCKED_MODULES):
            raise ModuleNotFoundError(f"No module named {fullname!r} (the grader's own code and the "
                                      f"reference solutions are not available to graded code)", name=fullname)
        pkg, _, step = fullname.partition(".")
        if pkg != PACKAGE or not step:
            return None
        if step in self.blocked:
            raise ImportError(f"{step}.py could not be loaded (see its own checks), so nothing that "
                              f"imports it can be graded", name=fullname)
        if step not in self.steps:
            raise ModuleNotFoundError(f"No module named {fullname!r} (only the step files are graded: keep your "
                                      f"helpers inside them)", name=fullname)
        spec = importlib.machinery.ModuleSpec(fullname, self, origin=os.path.join(self.folder, step + ".py"))
        spec.has_location = True
        return spec

    def exec_module(self, module):  # (create_module: the Loader's default, None: a plain module)
        path = module.__spec__.origin
        with open(path, "rb") as f:
            source = f.read().decode("utf-8-sig")  # a str: no coding line can change how it reads
        exec(compile(source, path, "exec", dont_inherit=True), module.__dict__)


def _student_frame(tb, sub: Submission) -> str:
    """Where the student's code broke: the innermost traceback line in the submission's files."""
    frames = [f for f in traceback.extract_tb(tb) if sub.is_student_file(f.filename)]
    if not frames:
        return ""
    f = frames[-1]
    return f"{os.path.basename(f.filename)}:{f.lineno} ({f.name})"


def _type_names(e: BaseException) -> list:
    """"module.qualname" of the exception's class and its bases, by which the parent judges it (a
    student's own SingularityError must not pass for labkit.errors.SingularityError)."""
    try:
        mro = list(type(e).__mro__)[:64]
    except BaseException:  # noqa: BLE001
        return []
    return [_text(lambda c=c: c.__module__, 200) + "." + _text(lambda c=c: c.__qualname__, 200) for c in mro]


def _raised_inside(e: BaseException, fn, sub: Submission) -> bool:
    """Did ``e`` come out of a run of ``fn``, a function of the submission's files (its frame on the
    traceback)? An error of the loader, of argument binding or of labkit's own function bound to
    the contract's name does not count."""
    code = getattr(fn, "__code__", None)
    if not isinstance(fn, types.FunctionType) or code is None or not sub.is_student_file(code.co_filename):
        return False
    tb = e.__traceback__
    while tb is not None and tb.tb_frame.f_code is not code:
        tb = tb.tb_next
    return tb is not None


def _error_item(e: BaseException, sub: Submission, own: bool) -> list:
    where = _text(lambda: _student_frame(e.__traceback__, sub), 300)
    return [ERR, _text(lambda: type(e).__name__, 200), _text(lambda: e), where, _type_names(e), bool(own)]


def run_call(sub: Submission, path: str, args, kwargs, outputs) -> tuple:
    """One call -> (value or _FAILED, ``[OK, tree]`` or ``[ERR, type, message, where, type names,
    own]``), plain data."""
    try:
        args, kwargs = resolve_args(args, kwargs, outputs)
    except _Missing as m:
        return _FAILED, [ERR, NO_INPUT, f"call {m.args[0] + 1} of this check gave no usable answer", "", [], False]
    try:
        fn = sub.resolve(path)
    except BaseException as e:  # noqa: BLE001 — a step that does not load, a missing function
        return _FAILED, _error_item(e, sub, own=False)
    try:
        value = fn(*args, **kwargs)
    except BaseException as e:  # noqa: BLE001 — student code may raise anything, even SystemExit
        return _FAILED, _error_item(e, sub, own=_raised_inside(e, fn, sub))
    try:
        return value, [OK, wire.encode_checked(value)]
    except wire.Unsupported as e:
        return _FAILED, [ERR, wire.UNSUPPORTED, _text(lambda e=e: e), "", [], False]
    except BaseException as e:  # noqa: BLE001 — a value whose encoding runs student code (__len__, ...)
        return _FAILED, [ERR, wire.UNSUPPORTED, _text(lambda e=e: f"the returned value could not be read ({e})"), "", [], False]


def read_request(stream):
    """The next request; ("stop",) once the parent's end of the pipe is closed."""
    try:
        (size,) = struct.unpack("<Q", stream.read(8))  # struct.error: fewer than 8 bytes, the pipe closed
        data = stream.read(size)
    except (OSError, struct.error):
        return ("stop",)
    return pickle.loads(data) if len(data) == size else ("stop",)


def _load_answer(sub: Submission, step: str) -> dict:
    try:
        sub.module(step)
        return {"ok": True}
    except BaseException as e:  # noqa: BLE001 — SyntaxError, SystemExit, anything at import
        if isinstance(e, SyntaxError):
            line = f" at line {e.lineno}" if e.lineno else ""
            bad = os.path.basename(e.filename) if e.filename else f"{step}.py"
            return {"ok": False, "error": type(e).__name__, "message": _text(lambda e=e: f"{bad} does not compile: {e.msg}{line}")}
        where = _text(lambda e=e: _student_frame(e.__traceback__, sub), 300)
        msg = _text(lambda e=e: f"{type(e).__name__}: {e}" + (f" at {where}" if where else ""))
        return {"ok": False, "error": _text(lambda e=e: type(e).__name__, 200), "message": msg}


def serve() -> None:
    """Child main loop (the module docstring)."""
    # the protocol keeps the original stdout and stdin: nothing a student prints can corrupt the
    # answers (fd 1 goes to stderr), input() cannot eat the requests (fd 0 is /dev/null)
    proto_out = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    proto_in = os.fdopen(os.dup(0), "rb")
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    hello = read_request(proto_in)
    if hello[0] != "hello":
        return
    _, nonce, setup = hello
    for name in BLOCKED_MODULES:
        sys.modules.setdefault(name, None)
    folder = os.path.join(os.getcwd(), "submission")
    try:
        os.makedirs(folder, exist_ok=True)
        for name, data in setup.get("files", {}).items():  # plain file names, from the parent
            with open(os.path.join(folder, os.path.basename(name)), "wb") as f:
                f.write(data)
        warnings.simplefilter("ignore")  # a NaN or a bad shape is reported by the check itself
        # warm the heavy imports before the first timed call (the parent's own, not the student's)
        for name in setup.get("warm", WARM):
            importlib.import_module(name)
        sub = Submission(folder, setup.get("blocked", ()), [name[:-3] for name in setup.get("files", {})])
    except BaseException as e:  # noqa: BLE001
        wire.write_frame(proto_out, {"kind": "fatal", "nonce": nonce,
                                     "message": _text(lambda e=e: f"{type(e).__name__}: {e}")})
        return
    wire.write_frame(proto_out, {"kind": "ready", "nonce": nonce})
    while True:
        msg = read_request(proto_in)
        if msg[0] == "stop":
            _exit()
        if msg[0] == "load":
            _, nonce, step = msg
            wire.write_frame(proto_out, {"kind": "loaded", "nonce": nonce, **_load_answer(sub, step)})
            continue
        _, nonce, calls = msg
        out, values = [], []
        for blob in calls:
            # each call unpickles its own copy: a function that mutates its inputs cannot change
            # the inputs of the next call (the parent judges against unmodified inputs)
            value, item = run_call(sub, *pickle.loads(blob), values)
            values.append(value)
            out.append(item)
        wire.write_frame(proto_out, {"kind": "done", "nonce": nonce, "out": out})


def _exit() -> None:
    """The end of a session: what was printed flushed, then out at once, without the interpreter's
    teardown (scipy's, pinocchio's and the submission's modules freed, atexit handlers run: up to
    half a second a grading, for nothing the parent reads)."""
    for f in (sys.stdout, sys.stderr, sys.__stderr__):
        with contextlib.suppress(BaseException):
            f.flush()
    os._exit(0)


if __name__ == "__main__":
    serve()
