"""The parent side: one child process that runs student code, with a time limit the parent enforces.

A check's calls go to the child as one batch. If the batch does not come back within the
time limit the child is killed (and a new one started for the next check); if the child dies
(segfault, ``os._exit``) the batch is reported as a crash. Either way only that check fails.
"""
from __future__ import annotations

import os
import pickle
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from dataclasses import dataclass

from . import worker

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
    """The whole batch failed: timeout (killed) or a crashed child."""


class Worker:
    """A lazily (re)started child ``python -P -m labkit.grading.child IMPL [FOLDER]``; a reader thread turns
    its answers into a queue so the parent can wait with a time limit and kill on expiry."""

    def __init__(self, impl_name: str, folder=None):
        self.impl_name = impl_name
        self.folder = folder  # where the parent resolved "solutions"/"exercises" (None for a path)
        self.proc = None
        self.answers = None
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
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        self.starts += 1
        self.answers = queue.Queue()
        threading.Thread(target=_reader, args=(self.proc.stdout, self.answers), daemon=True).start()
        msg = self._wait(START_TIMEOUT)
        if msg is None:
            self.close()
            raise BatchFailure(f"the grading process did not start within {START_TIMEOUT:g} s")
        if msg is _EOF:
            try:
                code = self.proc.wait(5)
            except subprocess.TimeoutExpired:
                code = None
            self.close()
            raise BatchFailure(f"the grading process died while starting (exit code {code})")
        if msg[0] != "ready":
            self.close()
            raise BatchFailure(f"could not load the implementation: {msg[1]}")

    def _wait(self, timeout):
        try:
            return self.answers.get(timeout=timeout)
        except queue.Empty:
            return None

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def run(self, calls, timeout: float) -> list[Outcome]:
        """Run ``calls`` [(path, args, kwargs)] in the child; raise BatchFailure on timeout/crash."""
        if not self.alive():
            self.close()
            self._start()
        try:
            worker._send(self.proc.stdin, ("calls", [pickle.dumps(c) for c in calls]))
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
            try:
                code = self.proc.wait(5)
            except subprocess.TimeoutExpired:
                code = None
            self.close()
            raise BatchFailure(f"your code crashed the Python process (exit code {code}) after "
                               f"{time.monotonic() - t0:.1f} s")
        out = []
        for item in msg[1]:
            if item[0] == worker.OK:
                try:
                    out.append(Outcome(True, pickle.loads(item[1])))
                except Exception as e:  # noqa: BLE001 — e.g. an object of a class only the child knows
                    out.append(Outcome(False, error="UnpicklableResult",
                                       message=f"the returned value cannot be read back ({e})"))
            else:
                out.append(Outcome(False, error=item[1], message=item[2], where=item[3], types=tuple(item[4])))
        return out

    def close(self):
        """Kill the child (if still running) and reap it."""
        if self.proc is not None:
            p, self.proc = self.proc, None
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
                worker._send(self.proc.stdin, ("stop",))
                self.proc.wait(2)
            except (OSError, ValueError, subprocess.TimeoutExpired):
                pass
        self.close()


_EOF = object()


def _reader(stream, answers: queue.Queue) -> None:
    """Forward every answer of the child to the queue; _EOF when the child's stdout closes."""
    while True:
        try:
            answers.put(worker._recv(stream))
        except Exception:  # noqa: BLE001 — EOF, a closed pipe or a corrupted frame all end the child
            answers.put(_EOF)
            return
