"""Where the points of a sweep or tuning run are planned: here, on local cores (ProcessPoolExecutor) or on a
Dask cluster (``cluster`` extra). A point is :func:`labkit.study.problem.evaluate` of a pickled Problem, so
a row is the same anywhere; rows come back as they finish. Local workers fork after the first point ran here
(model, implementation, kernels loaded once), ignore Ctrl-C and die with their parent.

Example:
    >>> from labkit.study.problem import Problem
    >>> p = Problem(robot="planar3r", method="wpv", task="line", ds=0.02, grid=50)
    >>> with Pool(workers=1) as pool:
    ...     rows = sorted(pool.run(p, [(0, {"gamma": 0.0}), (1, {"gamma": 1.0})]), key=lambda r: r["index"])
    >>> [r["status"] for r in rows], pool.where
    (['ok', 'ok'], 'this process')
"""
from __future__ import annotations

import contextlib

import multiprocessing
import os
import signal
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Iterator, Optional

from labkit import budget
from labkit.errors import InputError, Param
from labkit.study.problem import Problem, evaluate

#: seconds to wait for a Dask scheduler to answer before saying it does not
DEFAULT_TIMEOUT = 10.0


def default_workers() -> int:
    """The local cores this process may use."""
    return len(os.sched_getaffinity(0))


def _quiet_worker(parent: Optional[int] = None) -> None:
    """Ignore Ctrl-C (the parent stops workers) and die with the parent: orphans would wait on the queue for ever."""
    import ctypes

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    if parent is not None and os.getppid() != parent:  # the parent died before the prctl
        os._exit(1)


def where_text(where: str) -> str:
    """'in this process' or 'on 2 local worker processes' (a Pool's ``where`` in a sentence).

    Example:
        >>> where_text("this process"), where_text("2 local worker processes")
        ('in this process', 'on 2 local worker processes')
    """
    return f"in {where}" if where == "this process" else f"on {where}"


@contextlib.contextmanager
def borrowed(pool: "Optional[Pool]", **kwargs) -> Iterator["Pool"]:
    """``pool`` if given (the caller closes it), else a new Pool closed on the way out (aborted on error)."""
    if pool is not None:
        yield pool
        return
    with Pool(**kwargs) as own:
        yield own


class Pool:
    """Points here (``workers=1``), on ``workers`` local processes (default: usable cores) or on the Dask cluster at
    ``scheduler`` (InputError if silent for ``timeout`` s); a context manager; :meth:`run` yields rows."""

    def __init__(self, workers: Optional[int] = None, scheduler: Optional[str] = None,
                 timeout: float = DEFAULT_TIMEOUT):
        if scheduler is not None and workers is not None:
            raise InputError(("give either ", Param("workers"), " (local cores) or ", Param("scheduler"),
                              " (a Dask cluster), not both"), name="workers", value=workers,
                             expected="no --workers with --scheduler")
        self.scheduler = scheduler
        self.workers = 1 if scheduler else default_workers() if workers is None else budget.workers(workers)
        if not (isinstance(timeout, (int, float)) and 0 < timeout < float("inf")):
            raise InputError(name="scheduler_timeout", value=timeout, expected="a number of seconds > 0")
        self.timeout = float(timeout)
        self._executor, self._client = None, None if scheduler is None else connect(scheduler, self.timeout)
        if self._client is not None:
            self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))

    @property
    def where(self) -> str:
        """Where the points run, as a noun ('this process', '2 local worker processes'); see :func:`where_text`."""
        if self._client is not None:
            return f"the Dask cluster at {self.scheduler} ({self.workers} worker{'s' * (self.workers != 1)})"
        return "this process" if self.workers == 1 else f"{self.workers} local worker processes"

    def __enter__(self) -> "Pool":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(abort=exc_type is not None)

    def close(self, abort: bool = False) -> None:
        """Stop the workers (at once with ``abort``: on an interrupt or an error)."""
        if self._executor is not None:
            if abort:
                # ProcessPoolExecutor.shutdown waits for running points; an interrupted sweep must
                # not, so its worker processes are ended here (the executor keeps them in _processes)
                for proc in list((getattr(self._executor, "_processes", None) or {}).values()):
                    proc.terminate()
            self._executor.shutdown(wait=not abort, cancel_futures=True)
            self._executor = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def run(self, problem: Problem, items: list) -> Iterator[dict]:
        """The rows of ``items`` (a list of (index, point)), each as soon as it is planned."""
        items = list(items)
        if not items:
            return
        if self._client is not None:
            yield from self._run_dask(problem, items)
        elif self.workers == 1:
            for index, point in items:
                yield evaluate(problem, point, index)
        else:
            yield from self._run_local(problem, items)

    def _run_local(self, problem, items):
        if self._executor is None:
            first, items = items[0], items[1:]
            yield evaluate(problem, first[1], first[0])  # loads what the forked workers inherit
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else None)
            self._executor = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_quiet_worker,
                                                 initargs=(os.getpid(),))
        pending = {self._executor.submit(evaluate, problem, point, index) for index, point in items}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                yield f.result()

    def _run_dask(self, problem, items):
        from distributed import as_completed

        futures = [self._client.submit(evaluate, problem, point, index, pure=False) for index, point in items]
        try:
            for f in as_completed(futures, loop=self._client.loop):  # no default client: set_as_default=False
                yield f.result()
        finally:
            self._client.cancel([f for f in futures if not f.done()])


def _no_answer(address: str, timeout: float) -> InputError:
    return InputError((f"no Dask scheduler answered at {address} within {timeout:g} s: start one (dask "
                       "scheduler), check ", Param("scheduler"), ", or run on the local cores (",
                       Param("workers"), ")"),
                      name="scheduler", value=address, expected="the address of a running Dask scheduler")


def connect(address: str, timeout: float):
    """A Dask client of the scheduler at ``address``, or an InputError saying it did not answer."""
    import logging
    import socket
    from urllib.parse import urlsplit

    try:
        from distributed import Client
    except ImportError:
        raise InputError((Param("scheduler", address), " needs Dask's distributed scheduler, which is not "
                          "installed: pip install 'labkit[cluster]'"), name="scheduler", value=address,
                         expected="dask[distributed] installed") from None
    low = str(address).lower()
    if low.startswith("inproc://"):
        # a scheduler in this very process (a LocalCluster without processes): it is there or not
        from distributed.comm import inproc

        try:
            there = inproc.global_manager.get_listener_for(str(address)[len("inproc://"):]) is not None
        except ValueError:
            there = False
        if not there:
            raise _no_answer(address, timeout)
    else:
        # a plain TCP connection first: a Client that cannot connect (or of another kind of
        # address) leaves an object whose clean-up prints a traceback at exit, a refused socket does not
        try:
            u = urlsplit(str(address))
            host, port = u.hostname, u.port
        except ValueError:
            host, port = None, None
        if not low.startswith(("tcp://", "tls://")) or not host or port is None:
            raise InputError((Param("scheduler", address), ": expected a scheduler address tcp://HOST:PORT (or "
                              "tls://HOST:PORT)"), name="scheduler", value=address, expected="tcp://HOST:PORT")
        try:
            socket.create_connection((host, port), timeout=timeout).close()
        except OSError:
            raise _no_answer(address, timeout) from None
    quiet = [logging.getLogger(n) for n in ("distributed", "distributed.client", "distributed.comm")]
    levels = [lg.level for lg in quiet]
    for lg in quiet:  # a scheduler that does not answer is reported below, in one line
        lg.setLevel(logging.CRITICAL)
    try:
        return Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError):
        raise _no_answer(address, timeout) from None
    finally:
        for lg, lv in zip(quiet, levels):
            lg.setLevel(lv)
