"""The distributions the graded checks draw their inputs from (states on the real robots away
from singularities, well-conditioned matrices), each check with its own generator
(:meth:`labkit.grading.core.Context.rng`): the practice seed's inputs are the same everywhere,
a hidden seed draws fresh ones, so stored answers for the practice inputs are worth nothing.
"""
from __future__ import annotations

import hashlib

import numpy as np

from labkit.model.robot import load

CH2_ROBOTS = ("planar3r", "ur10", "lwr4")
CH3_ROBOTS = ("planar3r-hs", "ur10", "lwr4")


robot = load  # a robot by its name


def seeded(*key) -> np.random.Generator:
    """The generator of ``key`` (its parts joined by "|"): the same on every run and machine."""
    return np.random.default_rng(int.from_bytes(hashlib.sha256("|".join(map(str, key)).encode()).digest()[:8], "little"))


def config(rob, rng, spread: float = 0.35, min_sv: float = 0.08, max_cond: float = 60.0) -> np.ndarray:
    """A configuration near the home pose whose Jacobian is well conditioned (σ_min >= ``min_sv``,
    condition number below ``max_cond``)."""
    for _ in range(200):
        q = rob.home + rng.uniform(-spread, spread, rob.dof)
        sv = np.linalg.svd(rob.J(q), compute_uv=False)
        if sv[-1] >= min_sv and sv[0] / sv[-1] < max_cond:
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


def positive_spd(rng, n: int) -> np.ndarray:
    """A symmetric positive definite matrix with positive entries (every reading of Q.^γ agrees)."""
    B = rng.uniform(0.2, 1.0, (n, n))
    return B @ B.T + np.diag(rng.uniform(0.5, 1.5, n))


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
    return q, rng.uniform(-qd_scale, qd_scale, rob.dof)


def stretched(rob, rng) -> np.ndarray:
    """A configuration where the arm is stretched straight (its Jacobian lost rank): the planar arms
    along a random direction, the LWR upright with its joints along the arm turned at random."""
    q = np.zeros(rob.dof)
    if rob.name.startswith("planar3r"):
        q[0] = rng.uniform(-np.pi, np.pi)
        if rng.uniform() < 0.5:
            q[1] = np.pi  # folded back on the first link: still collinear
    elif rob.name == "lwr4":
        q[[0, 2, 4]] = rng.uniform(-np.pi, np.pi, 3)
    else:
        raise ValueError(rob.name)
    return q
