"""Why a point of a sweep has no t_f, read from the error's type and fields (never its text).

Fig. 2.11 of the thesis only says that outside the range shown "the trajectory cannot be
re-parameterized in time"; in labkit the reasons differ and a sweep marks each by its own:

=============  ===============================================================================
``topp``       TOPP infeasible: no time parameterization of the joint path under the bounds
               (:class:`~labkit.errors.InfeasibleError`, with the s and joint where it fails)
``q_gamma``    Q_γ (2.17) is no valid weight: Q.^γ not positive definite, or λ^γ out of range
               (an :class:`~labkit.errors.InputError` on ``gamma`` raised by the method step)
``workspace``  the path left the workspace: the task point drifted off x(s)
               (:class:`~labkit.errors.WorkspaceError`, not singular)
``singular``   the joint path met a singular configuration (J lost rank)
``diverged``   the joint path diverged (:class:`~labkit.errors.DivergenceError`)
``refused``    another input the plan refused (e.g. a start too far from the path)
``error``      an error labkit did not raise on purpose (a bug: please report it)
=============  ===============================================================================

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

#: short labels, in the order figures and tables list them
LABELS = {
    "topp": "TOPP infeasible",
    "q_gamma": "Q_γ not positive definite",
    "workspace": "path left the workspace",
    "singular": "singular",
    "diverged": "joint path diverged",
    "refused": "refused",
    "error": "unexpected error",
}
#: one colour and marker per cause in the sweep figures
STYLE = {
    "topp": ("#d62728", "x"),
    "q_gamma": ("#9467bd", "s"),
    "workspace": ("#ff7f0e", "^"),
    "singular": ("#8c564b", "v"),
    "diverged": ("#e377c2", "D"),
    "refused": ("#7f7f7f", "o"),
    "error": ("#000000", "*"),
}
#: the parameters whose refusal by a method step means Q_γ is no weight (labkit.solutions.ex03_wpv)
Q_GAMMA_PARAMS = ("gamma",)


def classify(e: BaseException) -> str:
    """The cause code (a key of :data:`LABELS`) of a failed plan."""
    if isinstance(e, InfeasibleError):
        return "topp"
    if isinstance(e, WorkspaceError):
        return "singular" if e.singular else "workspace"
    if isinstance(e, SingularityError):
        return "singular"
    if isinstance(e, DivergenceError):
        return "diverged"
    if isinstance(e, InputError):
        return "q_gamma" if getattr(e, "name", None) in Q_GAMMA_PARAMS else "refused"
    if isinstance(e, LabkitError):
        return "refused"
    return "error"


def where(e: BaseException) -> dict:
    """Where along the path it failed and what bound, from the error's fields (empty when it
    does not say)."""
    out = {}
    for k in ("s", "joint", "bound"):
        v = getattr(e, k, None)
        if v is not None:
            out[k] = float(v) if k == "s" else v
    return out


__all__ = ["LABELS", "STYLE", "classify", "where"]
