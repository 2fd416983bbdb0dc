"""Entry point of the grader's child process: ``python -P -m labkit.grading.child IMPL [FOLDER]``
(FOLDER: where the parent found the package ``IMPL`` = solutions / exercises).

Kept apart from :mod:`labkit.grading.worker` so that running it as ``__main__`` does not
import the worker module twice.
"""
import sys

from labkit.grading.worker import serve

if __name__ == "__main__":
    serve(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)
