"""``labkit release``: what an instructor hands out, built from the course repository.

    labkit release --student OUT             # the student handout: no solution code, practice data
    labkit release --autograder OUT.zip      # the Gradescope autograder: hidden inputs, isolation
    labkit release --autograder OUT.zip --challenge   # the class challenge's: its leaderboard
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from labkit.cli.common import console, given, print_json
from labkit.cli.vocabulary import opt, renamed
from labkit.errors import InputError


def register(app):
    @app.command()
    def release(
        ctx: typer.Context,
        student: Optional[Path] = typer.Option(None, "--student", help="write the student handout to this folder"),
        autograder: Optional[Path] = typer.Option(None, "--autograder", help="write the Gradescope autograder zip"),
        visibility: str = typer.Option("after_due_date", "--visibility",
                                       help="Gradescope visibility of the hidden-input checks: visible, "
                                            "after_due_date, after_published or hidden"),
        seed: str = typer.Option("submission", "--hidden-inputs", help="hidden inputs per submission: 'submission' "
                                 "(from its content and a secret salt: regrades agree) or 'clock' (fresh each run)"),
        deadline: float = opt("--deadline", 300.0),
        practice_feedback: bool = typer.Option(True, "--practice-feedback/--no-practice-feedback",
                                               help="also show the practice checks (0 points, visible)"),
        step: Optional[str] = opt("--step", None),
        challenge: bool = opt("--challenge", False),
        challenge_file: Optional[Path] = opt("--challenge-file", None),
        force: bool = opt("--force", False),
        as_json: bool = opt("--json", False),
        _old_seed: Optional[str] = renamed("--seed", "--hidden-inputs (submission | clock)"),
    ):
        """Build the student handout (--student OUT) and / or the Gradescope autograder (--autograder OUT.zip).

        With --challenge the autograder is the class challenge's (challenge.py on its drawn paths,
        --challenge-file copied into the bundle), which posts each submission's leaderboard entry.
        """
        if student is None and autograder is None:
            raise InputError("give --student OUT (the handout folder) and / or --autograder OUT.zip")
        if autograder is None:
            unused = [o for n, o in (("visibility", "--visibility"), ("seed", "--hidden-inputs"),
                                     ("deadline", "--deadline"), ("practice_feedback", "--practice-feedback"),
                                     ("step", "--step"))
                      if given(ctx, n)]
            if unused:
                raise InputError(f"{', '.join(unused)} {'go' if len(unused) > 1 else 'goes'} with --autograder OUT.zip "
                                 f"(the student handout has no hidden inputs)")
        if not 0 < deadline <= 86400:
            raise InputError(f"--deadline must be in (0, 86400] seconds, got {deadline:g}")
        try:
            from labkit.grading import release as rel
        except ImportError:
            raise InputError("labkit release runs in the course repository (this labkit has no solutions: a "
                             "student handout cannot build releases)") from None
        if (challenge or challenge_file is not None) and autograder is None:
            raise InputError("--challenge goes with --autograder OUT.zip (the handout always carries the challenge's "
                             "practice paths)")
        if challenge_file is not None and not challenge:
            raise InputError("--challenge-file goes with --challenge")
        if challenge and step is not None:
            raise InputError("--step goes with the steps' autograder, not --challenge (the challenge is one file)")
        if challenge:
            from labkit.grading import challenge as challenge_mod

            challenge_mod.load_config(challenge_file)  # a bad file: one line, before anything is written
        rel.claim_outputs(student, autograder, force=force, visibility=visibility, seed=seed)
        out = {}
        if student is not None:
            out["student"] = rel.student(student, force=force)
        if autograder is not None:
            out["autograder"] = rel.autograder(autograder, force=force, visibility=visibility, seed=seed,
                                               deadline=deadline, practice_feedback=practice_feedback, steps=step,
                                               challenge=(str(challenge_file) if challenge_file else True) if challenge
                                               else None)
        if as_json:
            print_json(out)
            return
        if "student" in out:
            s = out["student"]
            console.print(f"student handout: {s['out']} ({s['files']} files, practice data for "
                          f"{s['practice_checks']} checks); students run: make setup in it (its README says so)")
        if "autograder" in out:
            a = out["autograder"]
            what = "the class challenge, with its leaderboard" if a.get("challenge") else \
                f"hidden-input checks {a['visibility']}" + (f" of {', '.join(a['steps'])}" if a.get("steps") else "")
            console.print(f"Gradescope autograder: {a['out']} ({what}, seeds from "
                          f"{a['seed']}); upload it as the assignment's autograder")
