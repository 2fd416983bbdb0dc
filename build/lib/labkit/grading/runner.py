"""The parent side: one child process that runs student code, with a time limit the parent enforces.

A check's calls go to the child as one batch. If the batch does not come back within the
time limit the child is killed (and a new one started for the next check); if the child dies
(segfault, ``os._exit``) the batch is reported as a crash. Either way only that check fails.

Everything the child writes is the student's to choose, so the parent reads it as plain data
(:mod:`labkit.grading.wire`, never a pickle) and accepts a frame only if it is well formed,
answers the request in flight (the random nonce sent with it) and holds one outcome per call.
Anything else kills the child and fails the check in flight, with a message saying so.

What this does not promise: student code shares the child's interpreter, so a determined student
can find the pipe and the nonce in memory and answer the request in flight themselves. Such a
frame can only claim plain values or exception names for this check's own calls, which the
student's functions could have returned or raised anyway; it is judged against references only
the parent holds, it cannot run code here, and a frame sent for one request never passes for
the answer to another.
"""
from __future__ import annotations

import os
import pickle
import queue
import secrets
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from dataclasses import dataclass

from labkit.grading import wire
from labkit.grading import worker

#: time the child may take to start (imports of numpy, pinocchio, labkit) — not a student's time
START_TIMEOUT = 60.0


@dataclass
class Outcome:
    """What one call of student code gave: a value, or the exception it raised."""

    ok: bool
    value: object = None
    error: str = ""  # exception type name
    message: str = ""
    where: str = ""  # file:line of the student's code
    types: tuple = ()  # "module.qualname" of the exception class and its bases (worker._type_names)


class BatchFailure(Exception):
    """The whole batch failed: timeout (killed), a crashed child, or an answer the parent refused."""


#: why a frame is refused, for the message of the check in flight
_REFUSED = ("the grading process sent an answer the grader cannot accept ({why}); did your code "
            "write to file descriptors it did not open? The process was stopped and this check scores 0")


class Worker:
    """A lazily (re)started child ``python -P -m labkit.grading.child IMPL [FOLDER]``; a reader thread turns
    its frames into a queue so the parent can wait with a time limit and kill on expiry."""

    def __init__(self, impl_name: str, folder=None):
        self.impl_name = impl_name
        self.folder = folder  # where the parent resolved "solutions"/"exercises" (None for a path)
        self.proc = None
        self.answers = None
        self.stopped = None  # tells the reader of the current child to give up
        self.starts = 0
        self.broken = ""  # set when the child cannot start at all: later checks fail at once

    def _start(self):
        if self.broken:
            raise BatchFailure(self.broken)
        try:
            self._spawn()
        except BatchFailure as e:
            self.broken = str(e)
            raise

    def _spawn(self):
        env = dict(os.environ, MPLBACKEND="Agg", PYTHONUNBUFFERED="1")
        # the child must import the same labkit as this process, wherever it was started from
        root = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        # -P: the cwd is not put on sys.path, so a student's ./exercises cannot shadow the package
        # the parent resolved; the child binds the impl name to self.folder explicitly anyway
        argv = [sys.executable, "-P", "-m", "labkit.grading.child", self.impl_name]
        if self.folder is not None:
            argv.append(str(self.folder))
        # its own session (process group): close() kills what student code started too, so no
        # leftover process can outlive the grading and touch results.json after it is written
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
                                     start_new_session=True)
        self.starts += 1
        # bounded: a child flooding frames blocks on its pipe instead of filling the parent's memory
        self.answers = queue.Queue(maxsize=4)
        self.stopped = threading.Event()
        threading.Thread(target=_reader, args=(self.proc.stdout, self.answers, self.stopped), daemon=True).start()
        nonce = secrets.token_hex(16)
        try:
            worker.send_request(self.proc.stdin, ("hello", nonce))
        except (OSError, ValueError):
            pass  # the child is already gone: the wait below reports how it died
        msg = self._wait(START_TIMEOUT)
        if msg is None:
            self.close()
            raise BatchFailure(f"the grading process did not start within {START_TIMEOUT:g} s")
        if msg is _EOF:
            code = self._exit_code()
            raise BatchFailure(f"the grading process died while starting (exit code {code})")
        if isinstance(msg, _Refused) or msg.get("nonce") != nonce or msg.get("kind") not in ("ready", "fatal"):
            self.close()
            why = msg.why if isinstance(msg, _Refused) else "not the answer to the grader's hello"
            raise BatchFailure(_REFUSED.format(why=why))
        if msg["kind"] == "fatal":
            self.close()
            try:
                why = wire.text(msg.get("message"))
            except wire.WireError:
                why = "(no message)"
            raise BatchFailure(f"could not load the implementation: {why}")

    def _wait(self, timeout):
        try:
            return self.answers.get(timeout=timeout)
        except queue.Empty:
            return None

    def _exit_code(self):
        try:
            code = self.proc.wait(5)
        except subprocess.TimeoutExpired:
            code = None
        self.close()
        return code

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def run(self, calls, timeout: float) -> list[Outcome]:
        """Run ``calls`` [(path, args, kwargs)] in the child; raise BatchFailure on timeout/crash
        or on an answer that is not a well-formed reply to this very batch."""
        if self.alive() and not self.answers.empty():
            # frames nobody asked for (the previous check's student code wrote them): a fresh
            # child, so they cannot pass for this check's answer
            self.close()
        if not self.alive():
            self.close()
            self._start()
        nonce = secrets.token_hex(16)
        try:
            worker.send_request(self.proc.stdin, ("calls", nonce, [pickle.dumps(c) for c in calls]))
        except (OSError, ValueError):
            self.close()
            raise BatchFailure("the grading process died before the check started") from None
        t0 = time.monotonic()
        msg = self._wait(timeout)
        if msg is None:
            self.close()
            raise BatchFailure(f"no answer within {timeout:g} s (killed): an endless loop or a very slow "
                               f"computation?")
        if msg is _EOF:
            code = self._exit_code()
            raise BatchFailure(f"your code crashed the Python process (exit code {code}) after "
                               f"{time.monotonic() - t0:.1f} s")
        try:
            if isinstance(msg, _Refused):
                raise wire.WireError(msg.why)
            return parse_answer(msg, nonce, len(calls))
        except wire.WireError as e:
            self.close()
            raise BatchFailure(_REFUSED.format(why=e)) from None

    def close(self):
        """Kill the child (if still running) and reap it."""
        if self.stopped is not None:
            self.stopped.set()
        if self.proc is not None:
            p, self.proc = self.proc, None
            try:
                os.killpg(p.pid, signal.SIGKILL)  # the child and every process left in its group
            except OSError:
                pass
            if p.poll() is None:
                p.kill()
            try:
                p.wait(5)
            except subprocess.TimeoutExpired:
                pass
            for f in (p.stdin, p.stdout):
                try:
                    f.close()
                except OSError:
                    pass

    def stop(self):
        """Polite end of the grading session."""
        if self.alive():
            try:
                worker.send_request(self.proc.stdin, ("stop",))
                self.proc.wait(2)
            except (OSError, ValueError, subprocess.TimeoutExpired):
                pass
        self.close()


def parse_answer(msg: dict, nonce: str, n_calls: int) -> list[Outcome]:
    """The outcomes of a "done" frame, checked field by field; WireError unless it answers the
    request ``nonce`` with exactly ``n_calls`` well-formed outcomes. A value that is not plain
    data costs only its own call (an UnsupportedResult outcome), not the batch."""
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
    if item[0] == worker.OK and len(item) == 2:
        try:
            return Outcome(True, wire.decode_value(item[1]))
        except wire.WireError as e:
            return Outcome(False, error=wire.UNSUPPORTED,
                           message=f"your function returned something the grader cannot read ({e}); return numpy "
                                   f"arrays / floats (or tuples / lists of them)")
    if item[0] == worker.ERR and len(item) == 5:
        _, error, message, where, types = item
        if type(types) is not list or len(types) > 64:
            raise wire.WireError("the exception's type names are not a list")
        return Outcome(False, error=wire.text(error, 200), message=wire.text(message), where=wire.text(where, 300),
                       types=tuple(wire.text(t, 401) for t in types))
    raise wire.WireError("an outcome is neither [ok, value] nor [err, type, message, where, types]")


_EOF = object()


class _Refused:
    """The reader met bytes that are not a frame: the reason, for the check in flight."""

    def __init__(self, why: str):
        self.why = why


def _reader(stream, answers: queue.Queue, stopped: threading.Event) -> None:
    """Forward every frame of the child to the queue: a JSON object, _Refused (then stop: after
    garbage the framing is lost) or _EOF when the child's stdout closes."""
    while not stopped.is_set():
        try:
            item = wire.read_frame(stream)
        except wire.WireError as e:
            item = _Refused(str(e))
        except Exception:  # noqa: BLE001 — EOF or a closed pipe end the child
            item = _EOF
        while not stopped.is_set():
            try:
                answers.put(item, timeout=0.5)
                break
            except queue.Full:
                continue
        if not isinstance(item, dict):
            return
