"""Batch grading (docs/grading.md, "Batch grading and the gradebook"): each submission of a
folder in its own ``python -m labkit.grading.batch one`` process (what breaks there costs it
only), on local threads or a Dask cluster, into one results.json each and a CSV gradebook;
hidden inputs seeded from the batch seed and the submission's content (the challenge: one seed
for all, the rows ranked).
"""
from __future__ import annotations

import contextlib
import csv
import functools
import hashlib
import io
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

from labkit.errors import InputError
from labkit.grading.submission import _skipped, missing
from labkit.impl import STEPS, available

def submissions(folder) -> list:
    """(name, path) of every submission in ``folder``: its sub-folders and zip files, sorted."""
    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"--batch {root}: no such folder; give the folder holding one sub-folder or zip a submission")
    out = []
    for e in sorted(root.iterdir()):
        if _skipped(e.name) or e.is_symlink():
            continue
        if e.is_dir() or (e.is_file() and e.suffix.lower() == ".zip"):
            out.append((e.stem if e.is_file() else e.name, str(e)))
    if not out:
        raise InputError(f"--batch {root}: holds no sub-folders or zip files (one a submission)")
    names = [n for n, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"--batch {root}: {dup[0]} is both a folder and a zip; keep one")
    return out


def content_hash(path) -> str:
    """A hash of what the grader would read of a submission (its step folder's files)."""
    from labkit.grading.submission import NoSubmission, digest, read

    try:
        return digest(read(path))
    except (NoSubmission, InputError):
        return hashlib.sha256().hexdigest()


def submission_seed(batch_seed: str, path) -> str:
    return hashlib.sha256(f"{batch_seed}|{content_hash(path)}".encode()).hexdigest()[:16]


def grade_one(name: str, path: str, opts: dict) -> dict:
    """Grade one submission in a process of its own (called in a thread or on a Dask worker)."""
    argv = [sys.executable, "-m", "labkit.grading.batch", "one", json.dumps({"path": path, **opts})]
    t0 = time.monotonic()
    limit = float(opts.get("deadline", 300.0)) + 120.0
    try:
        p = subprocess.run(argv, stdin=subprocess.DEVNULL, capture_output=True, timeout=limit)
        out = json.loads(p.stdout.decode() or "null") if p.returncode == 0 else None
        err = p.stderr.decode(errors="replace")[-400:] if p.returncode else ""
        code = p.returncode
    except subprocess.TimeoutExpired:
        out, err, code = None, f"no answer within {limit:g} s", None
    except (ValueError, OSError) as e:
        out, err, code = None, str(e), None
    if out is None:
        out = _grader_error(name, path, opts, f"the grader itself failed on this submission (exit code {code}): "
                                              f"{err.strip().splitlines()[-1] if err.strip() else ''}")
    out["name"] = name
    out["seconds"] = round(time.monotonic() - t0, 2)
    return out


def _grader_error(name: str, path: str, opts: dict, message: str) -> dict:
    from labkit.grading import failed_report

    return {"name": name, "steps": _zeros(opts), "status": "grader error",
            "results": failed_report(path, message, challenge=opts.get("challenge"))}


def _zeros(opts: dict) -> dict:
    """The steps of the grading (``--step``), each 0: a submission that could not be graded."""
    from labkit.grading import select_steps

    return {s: [0, 0] for s in select_steps(opts.get("steps"))}


def _one(opts: dict) -> dict:
    """The body of ``python -m labkit.grading.batch one``."""
    from labkit import grading
    from labkit.grading.submission import NoSubmission

    path = opts.pop("path")
    try:
        rep = grading.grade(path, log=sys.stderr, **opts)
    except NoSubmission as e:
        return {"results": grading.failed_report(path, str(e), challenge=opts.get("challenge")), "steps": _zeros(opts),
                "status": f"no submission: {e}"}
    return {"results": rep.to_gradescope(), "steps": {k: list(v) for k, v in rep.step_scores().items()},
            "status": "graded", "problems": problems(rep)}


def problems(rep) -> str:
    """What kept checks from running, for the gradebook (a blank and a broken submission both
    score 0): each step not loaded and why, how many checks crashed or were killed (the grader's
    own record, not a message's wording); empty when every check ran."""
    absent = [step for step, why in rep.unloaded.items() if why == missing(step)]  # one entry for them all
    out = [f"there is no {', '.join(f'{step}.py' for step in absent)} in the submission"] if absent else []
    out += [f"{step}: {why}" for step, why in rep.unloaded.items() if step not in absent]
    for kind, says in (("crashed", "crashed the process"), ("killed", "killed at the time limit")):
        n = sum(r.problem == kind for r in rep.results)
        out += [f"{n} check{'s' * (n != 1)} {says}"] if n else []
    return "; ".join(out)


def run(folder, gradebook, results_dir=None, workers: int = 1, scheduler=None, seed: str = "",
        progress=None, force: bool = False, **opts) -> list:
    """Grade every submission of ``folder`` into ``gradebook`` (CSV) and a results.json each in
    ``results_dir`` (default ``<name>_results/`` beside it), every name claimed before the first
    grading. Returns the rows."""
    import secrets

    from labkit import budget, outputs

    workers = budget.workers(workers)
    subs = submissions(folder)
    gradebook = Path(gradebook)
    results_dir = Path(results_dir) if results_dir else gradebook.with_name(gradebook.stem + "_results")
    targets = {name: results_dir / f"{name}.json" for name, _ in subs}
    for names, named_by in (([gradebook], "--gradebook file"), (targets.values(), "--results-dir folder")):
        with outputs.allow_overwrite(force, named_by=named_by):
            for t in names:
                outputs.claim(t)
    if opts.get("inputs") == "hidden" or (opts.get("inputs") is None and available("solutions")):
        seed = seed or secrets.token_hex(8)
    # the challenge ranks a class: every submission on the same drawn paths (the batch's seed),
    # whose baseline runs are made here once, not in every submission's process
    if opts.get("challenge") and seed:
        opts = {**opts, "planned": _planned(opts, seed)}
    jobs = [(name, path, {**opts, **({"seed": seed if opts.get("challenge") else submission_seed(seed, path)}
                                     if seed else {})}) for name, path in subs]
    if scheduler:
        outs = _run_dask(jobs, scheduler, progress)
    else:
        with ThreadPoolExecutor(max_workers=int(workers)) as ex:
            outs = _gather(ex.submit, as_completed, jobs, progress, "the grading thread", catch=False)
    from labkit.grading import results as results_mod

    rows = []
    for out in outs:
        res = out["results"]
        with outputs.allow_overwrite(force):
            outputs.write_bytes(targets[out["name"]], results_mod.encode(res))
        steps = out.get("steps", {})
        # the challenge's columns: its leaderboard entry instead of the steps; a step not graded is blank
        cols = _board_columns(res) if opts.get("challenge") else {s: steps.get(s, [""])[0] for s in STEPS}
        why = "; ".join(x for x in (out.get("problems", ""), cols.pop("problems", "")) if x)
        rows.append({"submission": out["name"], **cols, "total": res["score"], "max_score": res["max_score"],
                     "seed": res.get("extra_data", {}).get("seed", ""), "status": out.get("status", ""),
                     "problems": why, "seconds": out.get("seconds", "")})
    if opts.get("challenge"):
        rows = rank(rows)
    buf = io.StringIO()
    # every row's columns, in the order they first appear (an ungraded challenge row has no t_f)
    w = csv.DictWriter(buf, fieldnames=list(dict.fromkeys(k for r in rows for k in r)), restval="")
    w.writeheader()
    w.writerows(rows)
    with outputs.allow_overwrite(force):
        outputs.write_text(gradebook, buf.getvalue())
    return rows


def _planned(opts: dict, seed: str):
    """The challenge's paths and baseline runs for the class seed (None: each submission's
    process draws them, and reports what keeps it from doing so)."""
    from labkit import grading
    from labkit.grading import challenge

    with contextlib.suppress(Exception):  # a bad file, no reference, no feasible path: said per submission
        cfg = challenge.load_config(None if opts["challenge"] is True else opts["challenge"])
        ref = grading.make_context("hidden", seed=seed, reference=opts.get("reference", "solutions")).ref
        return challenge.planned_data(cfg, f"hidden:{seed}", ref)
    return None


def _board_columns(res: dict) -> dict:
    """A challenge submission's leaderboard entry as gradebook columns: numbers, or empty where
    there is none (``problems``: why, a path's reason each)."""
    from labkit.grading.challenge import NO_TF

    board = {e["name"]: e["value"] for e in res.get("leaderboard") or []}

    def tf(name):
        v = board.get(name)
        return v if isinstance(v, (int, float)) and v != NO_TF else ""

    cols = {"challenge_score": board.get("Score", 0.0), "total_tf": tf("Total t_f [s]")}
    for k in range(1, len(board) - 1):
        cols[f"tf_path{k}"] = tf(f"t_f path {k} [s]")
    # the status, not the score: a challenge of 0 points a path (points_per_path = 0) scores a feasible one 0 too;
    # paths failed alike (an entry not graded: each path has the one reason) are named together, the reason once
    why: dict = {}
    for t in res.get("tests", []):
        if t.get("status") != "passed":
            why.setdefault(t.get("output", ""), []).append(t.get("name", ""))
    return {**cols, "problems": "; ".join(f"{', '.join(names)}: {out}" for out, names in why.items())}


def rank(rows: list) -> list:
    """The challenge's rows ranked by score, then the shorter total t_f (not a number last); equal
    entries share a rank."""
    def key(r):
        t = r.get("total_tf")
        return (-float(r.get("challenge_score") or 0.0), t if isinstance(t, (int, float)) else float("inf"))

    out, last, place = [], None, 0
    for i, r in enumerate(sorted(rows, key=lambda r: (key(r), r["submission"])), 1):
        if key(r) != last:
            last, place = key(r), i
        out.append({"rank": place, **r})
    return out


def _run_dask(jobs, scheduler, progress):
    try:
        from distributed import as_completed
    except ImportError:
        raise InputError("--scheduler needs Dask distributed: pip install 'labkit[cluster]'") from None
    from labkit.study.runner import connect  # one way to reach a scheduler: checked address, probe, one line

    own = isinstance(scheduler, str)
    client = connect(scheduler, 30.0) if own else scheduler
    try:  # connect() does not make it the default client, which the futures below look up
        with client.as_current() if own else contextlib.nullcontext():
            return _gather(functools.partial(client.submit, pure=False), as_completed, jobs, progress, "the Dask task")
    finally:
        if own:
            client.close()


def _gather(submit, completed, jobs, progress, task: str, catch: bool = True) -> list:
    """Every job's answer in job order, each given to ``progress`` as it comes (``completed``: an
    as_completed); with ``catch``, a ``task`` that failed (a Dask worker lost while grading) costs its
    submission only; without (threads: a failure there is labkit's bug), it stops the batch."""
    futs = {submit(grade_one, *j): i for i, j in enumerate(jobs)}
    outs: list = [None] * len(jobs)
    for f in completed(list(futs)):
        i = futs[f]
        try:
            outs[i] = f.result()
        except Exception as e:  # noqa: BLE001
            if not catch:
                raise
            outs[i] = _grader_error(*jobs[i], f"{task} failed: {e}")
        if progress:
            progress(outs[i])
    return outs


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "one":
        out = _one(json.loads(sys.argv[2]))
        sys.stdout.write(json.dumps(out) + "\n")
    else:
        sys.stderr.write("usage: python -m labkit.grading.batch one JSON\n")
        sys.exit(2)
