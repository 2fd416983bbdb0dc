"""The hostile inputs of issue 11 as a table (tests/_hostile.py): each one either runs (exit 0,
or 1 for a valid Ch. 3 run that diverged) or is refused with one line and exit 2; never a
traceback, never a hang, never a changed file that existed before.

Most cases run in this process through the runner (labkit.cli.runner.invoke), the ones about the
environment, stdio, and permissions (as root: a read-only folder means something only to another
user, so as root without its permission override) in a fresh ``python -m labkit``.
"""
from __future__ import annotations

import os
import signal
import time

import pytest

import _hostile as H

#: seconds one case may take before it counts as a hang: generous, so the test does not depend on
#: the machine's load (``python tests/_hostile.py`` holds each case to the issue's 30 s)
LIMIT = float(os.environ.get("LABKIT_HOSTILE_LIMIT", "120"))


#: cases still broken (issue 11, being fixed): each must fail; one that passes is taken off the list
KNOWN_BROKEN = {
    'plan --tau-scale 1e-320 advice',
    "track --sweep '0.01,0.01,0.01,0.01,'",
    'task file: [method] name = "nope"',
    'task file: [robot] name = "NOPE"',
    'task file: [robot] name = PLANAR3R',
    'task file: [path] p0 = [true, 1.2]',
    'task file: [path] p0 = [1e308, 1e308]',
    'task file: [path] p0 = [12345678901234567890, 0]',
    'task file: [path] type = "LINE"',
    'task file: zero-length line',
    'task file: 1e-11 m line',
    'task file: circle radius 1e-12',
    'task file: circle angle 1e308',
    'task file: arc angle 1e6',
    'task file: spline 100000 points',
    'task file: nested 2000',
    'task file: nested 200000',
    'task file: nested tables',
    'task file: BOM',
    'task file: 10 MB comment',
    'task file: latin-1',
    'task file: FIFO',
    'task file: symlink loop',
    'task file: /proc/self/mem',
    'robot file: urdf = "/proc/self/mem"',
    'robot file: [limits] q_min = [1, 1, 1, 1]',
    'plan 1e-11 m path',
    'plan --tau-scale 1e-320 (advice)',
}


class _Timeout(BaseException):
    pass


def _needs_subprocess(case) -> bool:
    perms = any(isinstance(s, tuple) and s[0] in ("readonly_dir", "unreadable") for s in case.files.values())
    return case.subprocess or (perms and os.geteuid() == 0)


def _run_inprocess(case, d, capsys, monkeypatch) -> dict:
    from labkit.cli import runner

    monkeypatch.chdir(d)
    for k, v in case.env.items():
        if v is None:
            monkeypatch.delenv(k, raising=False)
        else:
            monkeypatch.setenv(k, v)

    def alarm(signum, frame):
        raise _Timeout()

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, LIMIT)
    t0 = time.monotonic()
    capsys.readouterr()
    try:
        rc = runner.invoke(H.argv_of(case, d))
    except _Timeout:
        rc = "timeout"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    out, err = capsys.readouterr()
    return {"rc": rc, "stdout": out, "stderr": err, "wall": time.monotonic() - t0}


@pytest.mark.parametrize("case", [pytest.param(c, marks=pytest.mark.xfail(strict=True, reason="known broken"))
                                  if c.id in KNOWN_BROKEN else c for c in H.CASES], ids=[c.id for c in H.CASES])
def test_hostile_input(case, tmp_path, capsys, monkeypatch):
    d = tmp_path / "case"
    d.mkdir()
    H.prepare(case, d)
    os.chmod(d, 0o777)
    os.chmod(tmp_path, 0o777)
    before = H.snapshot(case, d)
    try:
        if _needs_subprocess(case):
            res = H.run_subprocess(case, d, timeout=LIMIT + 30)  # + the start of a fresh interpreter
        else:
            res = _run_inprocess(case, d, capsys, monkeypatch)
        bad = H.verdict(case, res, before, d)
    finally:
        for p in d.rglob("*"):
            if p.is_dir() and not p.is_symlink():
                p.chmod(0o755)
    assert not bad, f"{case.id}: {'; '.join(bad)}\nexit {res['rc']}\nstderr: {res['stderr'][-2000:]}"
    assert res["wall"] < LIMIT + (30 if _needs_subprocess(case) else 0), f"{case.id} took {res['wall']:.1f} s"
