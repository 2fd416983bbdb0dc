"""The sandbox graded code runs in: the child process side of the grader, kept apart from
:mod:`labkit.grading` so that nothing the checks hold (their inputs, the reference values, the
grader's independent copies of the math) can be imported by the code being graded.

* :mod:`labkit.sandbox.launch` — how the child is started and isolated (namespaces, user,
  limits, environment); the parent builds a plan, the launcher applies it;
* :mod:`labkit.sandbox.child` — the child's loop: load the submission's step files, run calls;
* :mod:`labkit.sandbox.wire` — the plain-data frames the child answers with;
* :mod:`labkit.sandbox.keys` — the kernel keyrings: a fresh session keyring, the sandbox user's
  own keyrings locked.
"""
