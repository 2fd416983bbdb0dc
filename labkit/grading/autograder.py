"""What Gradescope's ``run_autograder`` runs: ``python -I -m labkit.grading.autograder --root ROOT``.

``ROOT/results/results.json`` is always written, also for an empty upload, a submission that
breaks everything or a grader that fails (0 and the reason): claimed before any student code
runs, written once none of it is alive. The bundle, the results and the submission are hidden
from graded code. The hidden inputs' seed (``extra_data.seed``) comes from the submission's
content and the bundle's salt (a regrade gives the same inputs) or the clock.
"""
from __future__ import annotations

import contextlib
import argparse
import json
import os
import resource
import secrets
import shutil
import stat
import sys
import time
from pathlib import Path


def seed_for(sub, config: dict) -> str:
    from labkit.grading.submission import digest

    if config.get("seed") == "clock" or not config.get("salt"):
        return secrets.token_hex(8)
    return digest(sub, config["salt"])[:16]


def _clear(path: Path) -> None:
    """The results path is this grader's own: anything there but a regular file (a FIFO that would
    block the write, a folder, a link) is removed before grading."""
    try:
        st = os.lstat(path)
    except OSError:
        return
    if stat.S_ISDIR(st.st_mode):
        shutil.rmtree(path, ignore_errors=True)
    elif not stat.S_ISREG(st.st_mode):
        with contextlib.suppress(OSError):
            os.unlink(path)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="labkit.grading.autograder")
    ap.add_argument("--root", default="/autograder")
    args = ap.parse_args(argv)
    root = Path(args.root)
    # everything this process needs is imported now, before any student code runs
    from labkit import grading
    from labkit.grading import batch, practice, results  # noqa: F401
    from labkit.grading.submission import NoSubmission, read

    t0 = time.monotonic()
    try:
        config = json.loads((root / "source" / "labkit-autograder.json").read_text())
    except (OSError, ValueError):
        config = {}
    out = root / "results" / "results.json"
    _clear(out)
    # a challenge bundle grades challenge.py on its paths (the TOML in the bundle) and posts the leaderboard
    challenge = str(root / "source" / config["challenge"]) if config.get("challenge") else None
    unfinished = grading.failed_report("submission", "the grader did not finish (killed?); ask the course staff "
                                                     "to regrade", challenge=challenge)
    try:
        # a results.json at once (0, "did not finish"), replaced by the report at the end: even a
        # grader killed from outside leaves Gradescope a results.json rather than an autograder failure
        results.write(unfinished, out, force=True)
        claim = results.ResultsFile(out, force=True, placeholder=unfinished)
    except Exception as e:  # noqa: BLE001 — no results.json can be written at all
        print(f"labkit autograder: cannot write {out}: {e}", file=sys.stderr)
        return 1
    try:
        try:
            sub = read(root / "submission")
        except NoSubmission as e:
            claim.commit(grading.failed_report("submission", str(e), challenge=challenge))
            return 0
        seed = seed_for(sub, config)
        rep = grading.grade(str(sub.folder), steps=config.get("steps"), inputs="hidden", seed=seed,
                            challenge=challenge,
                            deadline=float(config.get("deadline", 300.0)), timeout=float(config.get("timeout", 20.0)),
                            hide=[root / "source", root / "results", root / "submission"],
                            visibility=config.get("visibility") or "after_due_date",
                            practice_feedback=bool(config.get("practice_feedback")),
                            log=sys.stderr)
        data = rep.to_gradescope()
        data["execution_time"] = round(time.monotonic() - t0, 3)
        claim.commit(data)
    except BaseException as e:  # noqa: BLE001 — the grader broke: still a results.json, with the error
        try:
            claim.commit(grading.failed_report("submission", f"grader error ({type(e).__name__}: {e}); please tell the "
                                                             f"course staff", challenge=challenge))
        except Exception:  # noqa: BLE001
            claim.abort()
        if not isinstance(e, Exception):
            raise
        print(f"labkit autograder: {type(e).__name__}: {e}", file=sys.stderr)
        return 0
    # what is graded, as the staff can check it against the files Gradescope shows them
    for name, digest in rep.files.items():
        print(f"labkit autograder: graded {name}, sha256 {digest}", file=sys.stderr)
    print(f"labkit autograder: {data['score']}/{data['max_score']} ({rep.inputs_text()}) in "
          f"{data['execution_time']:.1f} s; grader peak memory {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB; {rep.isolation}",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
