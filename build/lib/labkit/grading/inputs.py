"""Seeded inputs for the graded checks: states on the real robots away from singularities.

Every check draws from its own ``numpy.random.Generator`` seeded from its number, so checks
are reproducible and independent of which other checks run (``--step``).
"""
from __future__ import annotations

import zlib

import numpy as np

from labkit.model.robot import load

CH2_ROBOTS = ("planar3r", "ur10", "lwr4")
CH3_ROBOTS = ("planar3r-hs", "ur10", "lwr4")


def rng_for(number: str) -> np.random.Generator:
    """The generator of one check: the same inputs on every run and machine."""
    return np.random.default_rng(zlib.crc32(f"labkit-grade-{number}".encode()))


def robot(name: str):
    return load(name)


def config(rob, rng, spread: float = 0.35, min_sv: float = 0.08) -> np.ndarray:
    """A configuration near the robot's home pose whose Jacobian is well conditioned
    (smallest singular value >= ``min_sv``), so every pseudoinverse is far from a singularity."""
    for _ in range(200):
        q = rob.home + rng.uniform(-spread, spread, rob.dof)
        sv = np.linalg.svd(rob.J(q), compute_uv=False)
        if sv[-1] >= min_sv and sv[0] / sv[-1] < 60:
            return q
    raise RuntimeError(f"grader: no well-conditioned configuration found for {rob.name}")


def unit(rng, m: int) -> np.ndarray:
    v = rng.normal(size=m)
    return v / np.linalg.norm(v)


def spd(rng, n: int, cond: float = 20.0) -> np.ndarray:
    """A symmetric positive definite matrix with the given condition number."""
    Qm, _ = np.linalg.qr(rng.normal(size=(n, n)))
    w = np.geomspace(1.0, cond, n)
    rng.shuffle(w)
    return (Qm * w) @ Qm.T


def diag(rng, n: int, lo: float, hi: float) -> np.ndarray:
    return np.diag(rng.uniform(lo, hi, n))


def full_row_rank(rng, m: int, n: int) -> np.ndarray:
    for _ in range(100):
        A = rng.normal(size=(m, n))
        sv = np.linalg.svd(A, compute_uv=False)
        if sv[-1] > 0.2 * sv[0]:
            return A
    return A


def state(rob, rng, qd_scale: float = 0.6):
    """(q, q̇) with a well-conditioned Jacobian and moderate joint speeds."""
    q = config(rob, rng)
    qd = rng.uniform(-qd_scale, qd_scale, rob.dof)
    return q, qd


def pinv_w(J, W=None) -> np.ndarray:
    """J#_W = W⁻¹Jᵀ(J W⁻¹Jᵀ)⁻¹ (1.12), computed here by solves (independent of any implementation)."""
    n = J.shape[1]
    WiJt = J.T if W is None else np.linalg.solve(W, J.T)
    return WiJt @ np.linalg.solve(J @ WiJt, np.eye(J.shape[0]))


def null_basis_projector(J) -> np.ndarray:
    """The orthogonal projector onto null(J), from the SVD (I − J⁺J)."""
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


def spd_power(Q, gamma: float) -> np.ndarray:
    """Q^γ = exp(γ ln Q) (2.17) for symmetric positive definite Q, by eigen-decomposition.

    Example:
        >>> import numpy as np
        >>> Q = np.array([[4.0, 1.0], [1.0, 3.0]])
        >>> bool(np.allclose(spd_power(Q, 0.5) @ spd_power(Q, 0.5), Q))
        True
    """
    w, V = np.linalg.eigh((Q + Q.T) / 2)
    return (V * w**gamma) @ V.T
