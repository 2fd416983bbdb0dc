"""ex03 — weighted pseudoinverse at the velocity level, WPV (thesis eqs. 2.15-2.17).

q' = J#_{Qγ} x' (2.15) with the torque-normalised inertia weight Q = (L⁻¹M)ᵀ L⁻¹M (2.16),
L = diag(τ_max), raised to the power γ ≥ 0: Q_γ = exp(γ ln Q) (2.17). γ = 0 gives the plain
pseudoinverse (2.11), γ = 1 the weight of Basile and Chiacchio; joints with a large
inertia-to-torque ratio are moved less.

Two readings of (2.17) are offered by ``mode``:
- ``"matrix"`` (default) is the thesis as written, the matrix power: for a symmetric positive
  definite Q = V diag(λ) Vᵀ it is V diag(λ^γ) Vᵀ (principal logarithm, then exponential).
- ``"elementwise"`` is MATLAB's ``Q.^γ``, the entry-by-entry power. An independent computation
  found that Table 2.1's WPV time for γ = 1.3 (0.4346 s) is reproduced only with this reading.

Hints: Q is symmetric positive definite, so ``np.linalg.eigh`` gives the matrix power without
``scipy.linalg.expm/logm``. Check that Q really is positive definite (all λ > 0) and raise an
InputError otherwise. For the elementwise power see the docstring of :func:`q_gamma` for
negative entries and γ = 0, and test that the result is positive definite before you use it as
a weight (``np.linalg.cholesky`` raises ``LinAlgError`` if it is not).
"""
from __future__ import annotations

import numpy as np  # noqa: F401

from labkit.errors import InputError  # noqa: F401

from .ex01_pinv import weighted_pinv  # noqa: F401

MODES = ("matrix", "elementwise")  # do not modify
#: relative asymmetry ‖Q − Qᵀ‖ / ‖Q‖ tolerated (rounding) before Q is refused as not symmetric
SYM_TOL = 1e-9  # do not modify


def torque_weight(M, tau_max) -> np.ndarray:
    """Torque-normalised inertia weight Q = (L⁻¹M)ᵀ L⁻¹M, L = diag(τ_max) (2.16), n x n.

    Example:
        >>> import numpy as np
        >>> torque_weight(np.diag([2.0, 1.0]), [2.0, 4.0]).tolist()
        [[1.0, 0.0], [0.0, 0.0625]]
    """
    raise NotImplementedError("ex03: implement torque_weight (eq. 2.16)")


def q_gamma(Q, gamma, mode="matrix") -> np.ndarray:
    """Q_γ = exp(γ ln Q) (2.17) for a symmetric positive definite Q, n x n.

    ``mode="matrix"``: the matrix power V diag(λ^γ) Vᵀ of Q = V diag(λ) Vᵀ, the thesis as
    written; γ = 0 gives I exactly, γ = 1 gives Q, and Q_γ Q_{1−γ} = Q. InputError if Q is not
    symmetric positive definite (ln Q does not exist).

    ``mode="elementwise"``: MATLAB's ``Q.^γ``, entry by entry. For a negative entry and a
    non-integer γ MATLAB would return a complex number, which is no weight at all; labkit
    uses the real, odd extension sign(Q_ij)|Q_ij|^γ instead (it equals Q.^γ wherever Q_ij ≥ 0 and
    keeps the matrix symmetric). The result is a valid weight only if it is positive definite;
    otherwise an InputError says so. In particular γ = 0 gives the sign pattern of Q (for Q > 0
    entry-wise the all-ones matrix), which is singular: elementwise γ = 0 is refused with an
    InputError that points to ``mode="matrix"`` (γ = 0 there is the identity, i.e. (2.11)).

    Example:
        >>> import numpy as np
        >>> Q = np.array([[4.0, 1.0], [1.0, 3.0]])
        >>> q_gamma(Q, 0.0).tolist()
        [[1.0, 0.0], [0.0, 1.0]]
        >>> bool(np.allclose(q_gamma(Q, 0.5) @ q_gamma(Q, 0.5), Q))
        True
        >>> q_gamma(Q, 0.5, mode="elementwise").round(4).tolist()
        [[2.0, 1.0], [1.0, 1.7321]]
    """
    raise NotImplementedError("ex03: implement q_gamma (eq. 2.17)")


def wpv_qp(robot, q, xp, gamma, mode="matrix") -> np.ndarray:
    """WPV pseudo-velocity q' = J#_{Qγ} x' (2.15) with Q of (2.16) and Q_γ of (2.17), shape (n,).

    Example:
        >>> import numpy as np
        >>> from labkit.model.robot import load
        >>> r = load("planar3r")
        >>> xp = np.array([0.75, -1.0])
        >>> qp = wpv_qp(r, [np.pi / 4] * 3, xp, 1.3)
        >>> bool(np.allclose(r.J([np.pi / 4] * 3) @ qp, xp))
        True
    """
    raise NotImplementedError("ex03: implement wpv_qp (eq. 2.15)")
