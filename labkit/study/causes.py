"""Why a point of a sweep has no t_f, read from the error's type and fields (never its text). Fig. 2.11 says
only that outside its range "the trajectory cannot be re-parameterized in time"; labkit tells ``topp``
(InfeasibleError), ``q_gamma`` (Q_γ of (2.17) no valid weight), ``workspace`` (off x(s)), ``singular``,
``diverged``, ``refused`` (another refused input) and ``error`` (a labkit bug).

Example:
    >>> from labkit.errors import InfeasibleError, InputError, WorkspaceError
    >>> classify(InfeasibleError(s=0.4, joint=2, bound="torque"))
    'topp'
    >>> classify(WorkspaceError(s=0.7, singular=True)), classify(WorkspaceError(s=0.7, error=0.002))
    ('singular', 'workspace')
    >>> classify(InputError(name="gamma", value=0.3, expected="a γ for which sign(Q)|Q|^γ is positive definite"))
    'q_gamma'
    >>> LABELS["q_gamma"]
    'Q_γ not positive definite'
"""
from __future__ import annotations

from labkit.errors import (DivergenceError, InfeasibleError, InputError, LabkitError, SingularityError,
                           WorkspaceError)

#: every cause: its short label, and its colour and marker in the sweep figures, in the order
#: figures and tables list them
_CAUSES = {"topp": ("TOPP infeasible", "#d62728", "x"), "q_gamma": ("Q_γ not positive definite", "#9467bd", "s"),
           "workspace": ("path left the workspace", "#ff7f0e", "^"), "singular": ("singular", "#8c564b", "v"),
           "diverged": ("joint path diverged", "#e377c2", "D"), "refused": ("refused", "#7f7f7f", "o"),
           "error": ("unexpected error", "#000000", "*")}
LABELS = {k: v[0] for k, v in _CAUSES.items()}
STYLE = {k: v[1:] for k, v in _CAUSES.items()}
#: the parameters whose refusal by a method step means Q_γ is no weight (labkit.solutions.ex03_wpv)
Q_GAMMA_PARAMS = ("gamma",)


def of_the_run(e: BaseException) -> bool:
    """Whether ``e`` is the study's input, not a point's result: an unwritten step fails every point: stop at once."""
    from labkit.impl import NotImplementedYet

    return isinstance(e, NotImplementedYet)


def classify(e: BaseException) -> str:
    """The cause code (a key of :data:`LABELS`) of a failed plan."""
    if isinstance(e, WorkspaceError):
        return "singular" if e.singular else "workspace"
    if isinstance(e, InputError):
        return "q_gamma" if getattr(e, "name", None) in Q_GAMMA_PARAMS else "refused"
    kinds = ((InfeasibleError, "topp"), (SingularityError, "singular"), (DivergenceError, "diverged"),
             (LabkitError, "refused"))
    return next((code for kind, code in kinds if isinstance(e, kind)), "error")


def where(e: BaseException) -> dict:
    """Where along the path it failed and what bound, from the error's fields (empty when it does not say)."""
    return {k: float(v) if k == "s" else v for k in ("s", "joint", "bound") if (v := getattr(e, k, None)) is not None}


def counts(rows) -> dict:
    """How many of ``rows`` (:func:`labkit.study.problem.evaluate`'s) failed, per cause, in :data:`LABELS` order."""
    failed = [r["cause"] for r in rows if r["status"] != "ok"]
    return {k: failed.count(k) for k in LABELS if k in failed}


def fastest(rows):
    """The row with the smallest t_f (the lowest index on a tie), None when none has one."""
    return min((r for r in rows if r["tf"] is not None), key=lambda r: (r["tf"], r["index"]), default=None)
