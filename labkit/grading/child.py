"""Entry point of the grader's child process: ``python -m labkit.grading.child IMPL``.

Kept apart from :mod:`labkit.grading.worker` so that running it as ``__main__`` does not
import the worker module twice.
"""
import sys

from labkit.grading.worker import serve

if __name__ == "__main__":
    serve(sys.argv[1])
