"""The parent side of the grader's child: start it in the sandbox, send a check's calls as one
batch, read the answer within the check's time limit, stop it so nothing it started outlives it.
A hang, a crash or a refused answer fails that check only (a new child runs the next).

Everything the child writes is the student's to choose: the parent reads plain data
(:mod:`labkit.sandbox.wire`), at most what the request in flight can need, and takes a frame only
if it answers that request (its nonce) with one outcome per call; its writes to the child are
bounded by the same time limit.
"""
from __future__ import annotations

import contextlib
import codecs
import os
import pickle
import queue
import secrets
import select
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass

from labkit.sandbox import child as sandbox_child
from labkit.sandbox import launch, wire

#: time the child may take to start (imports of numpy, pinocchio, labkit): not a student's time
START_TIMEOUT = 60.0
#: what the child may print (stderr) per start before the rest is dropped
LOG_LIMIT = 64 * 2**10
#: opens every line the child printed in the log, so none can pass for the grader's
CHILD_MARK = "graded code| "


@dataclass
class Outcome:
    """What one call of student code gave: a value, or the exception it raised."""

    ok: bool
    value: object = None
    error: str = ""  # exception type name
    message: str = ""
    where: str = ""  # file:line of the student's code
    types: tuple = ()  # "module.qualname" of the exception class and its bases
    own: bool = False  # raised by a run of the student's own function under test


class BatchFailure(Exception):
    """The whole batch failed; ``kind`` (the grader's, whatever the message quotes): "killed" at
    the time limit, "crashed" or "refused" (an answer the parent refused)."""

    def __init__(self, message: str, kind: str = "refused"):
        super().__init__(message)
        self.kind = kind


_REFUSED = ("the grading process sent an answer the grader cannot accept ({why}); did your code "
            "write to file descriptors it did not open? The process was stopped and this check scores 0")


class Worker:
    """A lazily (re)started sandboxed child holding the submission ``files`` (name -> bytes); a
    reader thread queues its frames so the parent can wait with a time limit."""

    def __init__(self, files: dict, mode=None, hide=(), limits=None, log=None, warm=sandbox_child.WARM):
        self.files = dict(files)
        self.mode = mode or launch.probe()
        self.hide = list(hide)
        self.limits = limits or launch.Limits()
        self.log = log if log is not None else sys.stderr
        self.blocked: set = set()  # steps that did not load: the child refuses to import them
        self.warm = tuple(warm)  # the modules the child imports before the first call
        self.proc = None
        self.plan = None
        self.answers = None
        self.limit = [wire.SMALL_FRAME, wire.item_limit(1)]  # bytes, JSON values of the next frame
        self.stopped = None
        self.threads: list = []
        self.ns_id = None
        self.broken = ""  # why the child cannot start at all, once it could not

    def description(self) -> str:
        return launch.plan(tempfile.gettempdir(), self.mode, self.hide, self.limits).describe()

    def _spawn(self, timeout: float):
        stage = tempfile.mkdtemp(prefix="labkit-sandbox-")
        try:
            self.plan = launch.plan(stage, self.mode, self.hide, self.limits)
            self.proc = subprocess.Popen(self.plan.argv(), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=subprocess.PIPE, env={"PATH": "/usr/bin:/bin:/usr/sbin:/sbin",
                                                                      "LANG": "C.UTF-8"},
                                         start_new_session=True, close_fds=True,
                                         preexec_fn=_die_with_parent if self.mode != "plain" else None)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)  # close() removes it once a child runs in it
            raise
        # bounded: a child flooding frames blocks on its pipe instead of filling the parent's memory
        self.answers = queue.Queue(maxsize=4)
        self.stopped = threading.Event()
        self.limit[:] = [wire.SMALL_FRAME, wire.item_limit(1)]
        self.threads = [
            threading.Thread(target=_reader, args=(self.proc.stdout.fileno(), self.answers, self.stopped, self.limit),
                             daemon=True),
            threading.Thread(target=self._drain, args=(self.proc.stderr.fileno(), self.stopped), daemon=True),
        ]
        for t in self.threads:
            t.start()
        nonce = secrets.token_hex(16)
        t_end = time.monotonic() + min(timeout, START_TIMEOUT)
        # OSError: the child is already gone (the wait below reports how it died), or it did not read in time
        with contextlib.suppress(OSError, ValueError):
            setup = {"files": self.files, "blocked": sorted(self.blocked), "warm": list(self.warm)}
            self._send(("hello", nonce, setup), t_end - time.monotonic())
        msg = self._answer(self._wait(t_end - time.monotonic()), nonce, ("ready", "fatal"), {
            None: f"the grading process did not start within {min(timeout, START_TIMEOUT):g} s",
            "exit": "the grading process died while starting (exit code {code})",
            "refused": _REFUSED.format(why="{why}")}, "not the answer to the grader's hello")
        if msg["kind"] == "fatal":
            self.close()
            raise BatchFailure(f"the grading process could not start: {_message(msg)}")
        pid1 = self._pid1() if self.mode != "plain" else None
        with contextlib.suppress(OSError):  # the launcher gone already: nothing left to wait for
            self.ns_id = os.readlink(f"/proc/{pid1}/ns/pid") if pid1 is not None else None

    def _drain(self, fd: int, stopped: threading.Event) -> None:
        """Pass on what the child prints, up to LOG_LIMIT per start, as text a terminal never acts
        on, every line marked with CHILD_MARK ("labkit autograder: 75/75" cannot pass for the grader's)."""
        decode = codecs.getincrementaldecoder("utf-8")("replace").decode
        left, partial = LOG_LIMIT, ""
        for data in _chunks(fd, stopped):
            if left <= 0:
                continue
            *lines, partial = (partial + wire.printable(decode(data[:left]))).split("\n")
            left -= len(data)
            cut = left <= 0
            if cut:
                lines.append(partial)
                partial = ""
            self._log("".join(f"{CHILD_MARK}{ln}\n" for ln in lines) + (
                f"[labkit grade: the graded code printed more than {LOG_LIMIT // 1024} kB; the rest is not "
                f"shown]\n" if cut else ""))
        if partial:
            self._log(f"{CHILD_MARK}{partial}\n")

    def _log(self, text: str) -> None:
        with contextlib.suppress(OSError, ValueError):
            self.log.write(text)
            self.log.flush()

    def _answer(self, msg, nonce: str, kinds, said: dict, other: str = ""):
        """``msg`` when it answers the request ``nonce`` with a frame of one of ``kinds``; else the
        child is stopped and BatchFailure says why: ``said[None]`` (no answer in time), ``said["exit"]``
        (exited, ``{code}``), ``said["gone"]``, ``said["refused"]`` (``{why}``, ``other`` for a frame
        of another request or kind)."""
        if msg is _GONE:
            raise BatchFailure(said["gone"], "crashed")
        if msg is _EOF:
            code = self._exit_code()
            sig = _signal(code)
            if sig and "signal" in said:
                raise BatchFailure(said["signal"].format(code=code, signal=sig), "crashed")
            raise BatchFailure(said["exit"].format(code=f"{code}, {sig}" if sig else code), "crashed")
        if msg is None or isinstance(msg, wire.WireError) or msg.get("nonce") != nonce or msg.get("kind") not in kinds:
            self.close()
            if msg is None:
                raise BatchFailure(said[None], "killed")
            raise BatchFailure(said["refused"].format(why=str(msg) if isinstance(msg, wire.WireError) else other))
        return msg

    def _wait(self, timeout):
        with contextlib.suppress(queue.Empty):
            return self.answers.get(timeout=max(timeout, 0.0))
        return None

    def _exit_code(self):
        code = _wait(self.proc, 5)
        self.close()
        return code

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def _ensure(self, t_end: float):
        """A live child with no frame pending (frames nobody asked for must not pass for this
        request's answer); a (re)start may take what is left of the grading, at most START_TIMEOUT."""
        if not self.alive() or not self.answers.empty():
            self.close()
            if self.broken:  # the sandbox cannot start here: every later check fails at once, for that reason
                raise BatchFailure(self.broken)
            timeout = min(START_TIMEOUT, max(t_end - time.monotonic(), 0.0))
            try:
                self._spawn(timeout)
            except BatchFailure as e:
                if "did not start" not in str(e) or timeout >= START_TIMEOUT:  # not a start cut short by the deadline
                    self.broken = str(e)
                raise

    def _send(self, obj, timeout: float) -> None:
        """One request, written within ``timeout`` whatever the child does to its end of the pipe
        (shrink it with F_SETPIPE_SZ, forge an answer and stop reading: a plain write would block
        for ever). TimeoutError when the time is up, OSError when the child is gone."""
        data = pickle.dumps(obj)
        view = memoryview(struct.pack("<Q", len(data)) + data)
        fd = self.proc.stdin.fileno()
        os.set_blocking(fd, False)
        t_end = time.monotonic() + max(timeout, 0.0)
        while view:
            left = t_end - time.monotonic()
            if left <= 0:
                raise TimeoutError
            _, ready, _ = select.select([], [fd], [], min(left, 0.25))
            if ready:
                with contextlib.suppress(BlockingIOError):
                    view = view[os.write(fd, view):]

    def _request(self, kind: str, payload, limit: list, timeout: float, t_end: float, answer: str, said, other=""):
        """(nonce, answer) to one request: a frame of kind ``answer`` of at most ``limit`` bytes and
        values, within ``timeout`` and the grading's end ``t_end``; ``said(allowed, taken)``:
        :meth:`_answer`'s messages."""
        self._ensure(t_end)
        timeout = max(min(timeout, t_end - time.monotonic()), 0.0)
        nonce, t0 = secrets.token_hex(16), time.monotonic()
        self.limit[:] = limit
        try:
            self._send((kind, nonce, payload), timeout)
            msg = self._wait(t0 + timeout - time.monotonic())
        except TimeoutError:
            msg = None  # the child stopped reading its requests: as good as no answer
        except (OSError, ValueError):
            self.close()
            msg = _GONE
        return nonce, self._answer(msg, nonce, (answer,), said(timeout, time.monotonic() - t0), other)

    def load(self, step: str, timeout: float, t_end: float = float("inf")):
        """Import one step file in the child: (True, "") or (False, why). A hang or an exit at import
        kills the child; every later child refuses the step."""
        self._ensure(t_end)  # a child that does not start: BatchFailure, the step not refused for it
        try:
            _, msg = self._request("load", step, [wire.SMALL_FRAME, wire.item_limit(1)], timeout, t_end, "loaded",
                                   lambda left, _: {
                "gone": f"{step}.py stopped the grading process when imported",
                None: f"importing {step}.py did not finish within {left:.0f} s (killed): code at the top "
                      f"level of the file that loops or waits?",
                "exit": f"importing {step}.py ended the grading process (exit code {{code}}): sys.exit / os._exit "
                        f"at the top level of the file?",
                "signal": f"importing {step}.py ended the grading process by the signal {{signal}} (exit code "
                          f"{{code}}): code at the top level of the file crashed the interpreter (ctypes, a C "
                          f"extension) or killed it?",
                "refused": f"importing {step}.py made the grading process send something the grader cannot accept"})
            if msg.get("ok") is True:
                return True, ""
            why = _message(msg)
        except BatchFailure as e:
            why = str(e)
        self.blocked.add(step)
        return False, why

    def run(self, calls, timeout: float, t_end: float = float("inf")) -> list[Outcome]:
        """The outcomes of ``calls`` [(path, args, kwargs)] run in the child; BatchFailure on a
        timeout, a crash or an answer that is not a well-formed reply to this very batch."""
        nonce, msg = self._request("calls", [pickle.dumps(c) for c in calls],
                                   [wire.frame_limit(len(calls)), wire.item_limit(len(calls))], timeout, t_end, "done",
                                   lambda left, took: {
            "gone": "the grading process died before the check started",
            None: f"no answer within {left:.3g} s (killed): an endless loop or a very slow computation?",
            "exit": f"your code crashed the Python process (exit code {{code}}) after {took:.1f} s",
            "refused": _REFUSED.format(why="{why}")}, "not the answer to the request in flight")
        try:
            return parse_answer(msg, nonce, len(calls))
        except wire.WireError as e:
            self.close()
            raise BatchFailure(_REFUSED.format(why=e)) from None

    def _pid1(self):
        """The launcher (PID 1 of the child's PID namespace; unshare's child)."""
        if self.proc is None or self.mode == "plain":
            return None if self.proc is None else self.proc.pid
        return next((pid for pid, ppid in launch.parents().items() if ppid == self.proc.pid), None)

    def close(self):
        """Kill the child and everything it started; return once none of it is alive."""
        if self.proc is None:
            return
        pid1 = self._pid1()
        p, self.proc = self.proc, None
        # the launcher asked first (in plain mode it kills every descendant), then killed; in the
        # namespace modes its end kills every other process there
        if pid1 is None:
            _kill(os.killpg, p.pid)
        else:
            _kill(os.kill, pid1, signal.SIGTERM)
            if _wait(p, 15 if self.mode == "plain" else 3) is None:
                _kill(os.killpg, p.pid) if self.mode == "plain" else _kill(os.kill, pid1)
        if _wait(p, 15) is None:
            _kill(os.killpg, p.pid)
            p.wait()
        if self.ns_id is not None:
            _wait_namespace_empty(self.ns_id)
        self.ns_id = None
        if self.stopped is not None:
            self.stopped.set()
        for t in self.threads:
            t.join(2.0)
        for f in (p.stdin, p.stdout, p.stderr):
            with contextlib.suppress(OSError):
                f.close()
        if self.plan is not None:
            shutil.rmtree(self.plan.stage, ignore_errors=True)

    def stop(self):
        """Polite end of the grading session, then :meth:`close`."""
        if self.alive():
            with contextlib.suppress(OSError, ValueError):
                self._send(("stop",), 1.0)
                self.proc.stdin.close()
            _wait(self.proc, 2)
        self.close()


def _message(msg: dict) -> str:
    try:
        return wire.text(msg.get("message"))
    except wire.WireError:
        return "(no message)"


def _die_with_parent():  # runs in the forked process before exec: unshare dies with the grader
    with contextlib.suppress(Exception):
        launch.prctl(launch.PR_SET_PDEATHSIG, signal.SIGKILL)


def _wait(p, timeout: float):
    """``p``'s exit code, or None while it still runs after ``timeout`` s."""
    with contextlib.suppress(subprocess.TimeoutExpired):
        return p.wait(timeout)
    return None


def _signal(code) -> str:
    """The signal that ended a process of exit ``code`` ("SIGSEGV, segmentation fault"), else '':
    −N from Popen, 128 + N as the launcher's shell reports it."""
    n = 0 if code is None else -code if code < 0 else code - 128 if code > 128 else 0
    try:
        sig = signal.Signals(n)
    except ValueError:
        return ""
    return f"{sig.name}, {(signal.strsignal(sig) or '').lower()}".rstrip(", ")


def _kill(how, pid, sig=signal.SIGKILL):  # os.kill or os.killpg; a process already gone is fine
    with contextlib.suppress(OSError):
        how(pid, sig)


def _wait_namespace_empty(ns_id: str, timeout: float = 10.0) -> None:
    """Until no live process (not a zombie) is left in the PID namespace ``ns_id``."""
    def alive(d):  # in the namespace, and neither a zombie (Z) nor dead (X)
        with contextlib.suppress(OSError):
            return os.readlink(f"/proc/{d}/ns/pid") == ns_id and launch.proc_stat(d)[:1] not in ([], ["Z"], ["X"])
        return False

    t_end = time.monotonic() + timeout
    while any(alive(d) for d in os.listdir("/proc") if d.isdigit()) and time.monotonic() < t_end:
        time.sleep(0.01)


def parse_answer(msg: dict, nonce: str, n_calls: int) -> list[Outcome]:
    """The outcomes of a "done" frame answering ``nonce`` with exactly ``n_calls`` well-formed
    outcomes, else WireError; a value that is not plain data costs only its own call."""
    if msg.get("kind") != "done" or msg.get("nonce") != nonce:
        raise wire.WireError("not the answer to the request in flight")
    items = msg.get("out")
    if type(items) is not list or len(items) != n_calls:
        raise wire.WireError(f"expected {n_calls} outcomes, got "
                             f"{len(items) if type(items) is list else type(items).__name__}")
    return [_outcome(item) for item in items]


def _outcome(item) -> Outcome:
    if type(item) is not list or not item:
        raise wire.WireError("an outcome is not a list")
    if item[0] == sandbox_child.OK and len(item) == 2:
        try:
            return Outcome(True, wire.decode_value(item[1]))
        except wire.WireError as e:
            return Outcome(False, error=wire.UNSUPPORTED,
                           message=f"your function returned something the grader cannot read ({e}); return numpy "
                                   f"arrays / floats (or tuples / lists of them)")
    if item[0] == sandbox_child.ERR and len(item) == 6:
        _, error, message, where, types, own = item
        if type(types) is not list or len(types) > 64:
            raise wire.WireError("the exception's type names are not a list")
        if type(own) is not bool:
            raise wire.WireError("the exception's origin is not a bool")
        return Outcome(False, error=wire.text(error, 200), message=wire.text(message), where=wire.text(where, 300),
                       types=tuple(wire.text(t, 401) for t in types), own=own)
    raise wire.WireError("an outcome is neither [ok, value] nor [err, type, message, where, types, own]")


_EOF, _GONE = object(), object()


def _chunks(fd: int, stopped: threading.Event):
    """What the child writes on ``fd``, a chunk at a time, until it closes its end or ``stopped``
    is set (select lets the loop end while a process of the child still holds the pipe)."""
    while not stopped.is_set():
        try:
            r, _, _ = select.select([fd], [], [], 0.25)
            data = os.read(fd, 65536) if r else None
        except (OSError, ValueError):
            return
        if data == b"":
            return
        if data:
            yield data


def _reader(fd: int, answers: queue.Queue, stopped: threading.Event, limit: list) -> None:
    """Queue every frame the child writes on ``fd``: a JSON object, a WireError (bytes that are not
    a frame; then stop: the framing is lost) or _EOF."""
    buf = bytearray()

    def put(item) -> bool:
        while not stopped.is_set():
            with contextlib.suppress(queue.Full):
                answers.put(item, timeout=0.25)
                return True
        return False

    for chunk in _chunks(fd, stopped):
        buf += chunk
        while len(buf) >= 8:
            (size,) = struct.unpack("<Q", bytes(buf[:8]))
            if size > limit[0]:
                put(wire.WireError(f"a frame of {size} bytes announced (at most {limit[0]})"))
                return
            if len(buf) < 8 + size:
                break
            data, buf = bytes(buf[8:8 + size]), buf[8 + size:]
            try:
                item = wire.parse_frame(data, limit[1])
            except wire.WireError as e:
                put(e)
                return
            if not put(item):
                return
    put(wire.WireError("the stream ended inside a frame") if buf else _EOF)
