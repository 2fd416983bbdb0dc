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

import math

import numpy as np

from labkit.errors import InputError, Param
from labkit.validate import choice as _choice, number as _number, square as _square, vector as _vector

from .ex01_pinv import RCOND, weighted_pinv

MODES = ("matrix", "elementwise")  # do not modify
#: relative asymmetry ‖Q − Qᵀ‖ / ‖Q‖ tolerated (rounding) before Q is refused as not symmetric
SYM_TOL = 1e-9  # do not modify


def _gamma_mode(gamma, mode):
    """γ ≥ 0 of (2.17) and one of the two readings of it."""
    g = _number(gamma, "gamma", why="the exponent of (2.17)")
    _choice(mode, "mode", MODES, why="the matrix power as in (2.17), or MATLAB's entry-wise Q.^gamma")
    return g


#: λ^γ must stay inside this range: J Q_γ⁻¹ Jᵀ and its 2 x 2 determinant multiply such numbers,
#: which must neither overflow nor underflow (sqrt of the float range, with margin)
POW_RANGE = (1e-150, 1e150)


def _power_error(lmin: float, lmax: float, g: float):
    """None if Q_γ with eigenvalues in [lmin^γ, lmax^γ] is a usable weight, else the InputError
    to raise: λ^γ under/overflows, or Q_γ is numerically singular in the sense of ex01
    (λ_min^γ ≤ RCOND λ_max^γ). Python floats: an overflow raises here instead of warning."""
    try:
        lo, hi = lmin**g, lmax**g
    except OverflowError:
        lo, hi = lmin**g if lmin < 1.0 else math.inf, math.inf
    if lo > RCOND * hi and POW_RANGE[0] < lo and hi < POW_RANGE[1]:
        return None
    ratio = (lmin / lmax) ** g  # ≤ 1: cannot overflow
    return InputError(("γ too large: Q_γ is numerically singular (λ_min^γ/λ_max^γ = ", f"{ratio:.3g}, with "
                       f"λ_min^γ = {lo:.3g}, λ_max^γ = {hi:.3g} for ", Param("gamma", g), "; the eigenvalues of "
                       f"Q span [{lmin:.3g}, {lmax:.3g}])"),
                      hint=("lower ", Param("gamma"), " (the thesis uses γ ≤ 1.3)"),
                      name="gamma", value=g, expected="a smaller γ")


def torque_weight(M, tau_max) -> np.ndarray:
    """Torque-normalised inertia weight Q = (L⁻¹M)ᵀ L⁻¹M, L = diag(τ_max) (2.16), n x n.

    Example:
        >>> import numpy as np
        >>> torque_weight(np.diag([2.0, 1.0]), [2.0, 4.0]).tolist()
        [[1.0, 0.0], [0.0, 0.0625]]
    """
    M = _square(M, "M")
    tau_max = _vector(tau_max, M.shape[0], "tau_max")
    if not tau_max.min() > 0.0:
        raise InputError(name="tau_max", value=tau_max, expected="positive torque bounds (L = diag(tau_max) "
                                                                  "of (2.16))")
    A = M / tau_max[:, None]  # L⁻¹M without forming L⁻¹
    return A.T @ A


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
    Q = _square(Q, "Q")
    g = _gamma_mode(gamma, mode)
    scale = float(np.abs(Q).max())
    if float(np.abs(Q - Q.T).max()) > SYM_TOL * max(scale, 1e-300):
        raise InputError("Q must be symmetric (2.16 gives (L⁻¹M)ᵀL⁻¹M); got a non-symmetric matrix",
                         name="Q", expected="a symmetric matrix")
    Q = 0.5 * (Q + Q.T)
    n = Q.shape[0]
    if mode == "matrix":
        lam, V = np.linalg.eigh(Q)
        if not lam[0] > 0.0:
            raise InputError(f"Q must be symmetric positive definite for ln Q in (2.17); its smallest "
                             f"eigenvalue is {lam[0]:.3g} (is M singular or a tau_max infinite?)",
                             name="Q", expected="a symmetric positive definite matrix")
        if g == 0.0:
            return np.eye(n)  # exp(0 · ln Q) = I exactly, not V Vᵀ up to rounding
        err = _power_error(float(lam[0]), float(lam[-1]), g)
        if err is not None:
            raise err
        return (V * lam**g) @ V.T
    elementwise = Param("mode", "elementwise")
    if g == 0.0:
        raise InputError((elementwise, " with ", Param("gamma", 0.0), " gives Q.^0, the matrix of signs of Q "
                          "(all ones for Q > 0), which is singular and no weight"),
                         hint=("use ", Param("mode", "matrix"), " (", Param("gamma", 0.0), " is then the identity, "
                               "the plain pseudoinverse)"), name="gamma", value=g, expected="γ > 0")
    with np.errstate(over="ignore", under="ignore"):  # the range test below reports both
        Qg = np.sign(Q) * np.abs(Q) ** g
    if not math.isfinite(Qg.sum()):
        raise InputError((f"γ too large: |Q_ij|^{g:g} (", elementwise, f") overflows (largest "
                          f"|Q_ij| = {scale:.3g})"), hint=("lower ", Param("gamma"), " or use ", Param("mode", "matrix")),
                         name="gamma", value=g, expected="a smaller γ")
    try:
        C = np.linalg.cholesky(Qg)
    except np.linalg.LinAlgError:
        raise InputError((f"sign(Q)|Q|^{g:g} (", elementwise, ") is not positive definite, so it "
                          "cannot be the weight W of (1.3)"),
                         hint=("use ", Param("mode", "matrix"), " or another ", Param("gamma")),
                         name="gamma", value=g, expected="a γ for which sign(Q)|Q|^γ is positive definite"
                         ) from None
    # The Cholesky pivots C_ii² lie in [λ_min, λ_max] and so do the diagonal entries, so
    # min C_ii² ≤ RCOND · max Qg_ii proves Q_γ numerically singular (as ex01 counts it), at the
    # price of a few list operations instead of an eigendecomposition
    piv, dia = min(C.diagonal().tolist()) ** 2, max(Qg.diagonal().tolist())
    if not (piv > RCOND * dia and POW_RANGE[0] < piv and dia < POW_RANGE[1]):
        raise InputError((f"sign(Q)|Q|^{g:g} (", elementwise, ") is numerically singular (smallest "
                          f"Cholesky pivot / largest diagonal entry = {piv / dia:.3g})"),
                         hint=("use a ", Param("gamma"), " closer to 1 or ", Param("mode", "matrix")),
                         name="gamma", value=g, expected="a γ closer to 1")
    return Qg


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
    q = _vector(q, robot.dof, "q")
    xp = _vector(xp, robot.m, "x' (path derivative)")
    W = q_gamma(torque_weight(robot.M(q), robot.tau_max), gamma, mode)
    return weighted_pinv(robot.J(q), W) @ xp
