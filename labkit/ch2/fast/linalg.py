"""Small dense linear algebra for the compiled schemes (n ≤ 7 joints, m ≤ 3 task rows).

At these sizes a call into BLAS/LAPACK costs more than the arithmetic, so products are plain
loops, and the symmetric eigendecomposition is the cyclic Jacobi method (it keeps the small
eigenvalues of an ill-conditioned Q of (2.16) to high relative accuracy, and needs no LAPACK
workspace queries). Solves of a symmetric positive definite system use Cholesky.
"""
from __future__ import annotations

import math

import numpy as np

from labkit.ch2.fast.jit import njit

#: Jacobi skips (and zeroes) an off-diagonal entry below this fraction of the geometric mean of
#: its diagonal entries, |a_pq| ≤ EPS·sqrt(|a_pp a_qq|) (Demmel and Veselić's test, which keeps
#: small eigenvalues to relative accuracy): the unit roundoff
JACOBI_EPS = 2.0 ** -53
JACOBI_SWEEPS = 60


@njit
def mm(A, B, out):
    """out = A B."""
    n, k = A.shape
    p = B.shape[1]
    for i in range(n):
        for j in range(p):
            v = 0.0
            for l in range(k):
                v += A[i, l] * B[l, j]
            out[i, j] = v


@njit
def mtm(A, B, out):
    """out = Aᵀ B."""
    k, n = A.shape
    p = B.shape[1]
    for i in range(n):
        for j in range(p):
            v = 0.0
            for l in range(k):
                v += A[l, i] * B[l, j]
            out[i, j] = v


@njit
def mmt(A, B, out):
    """out = A Bᵀ."""
    n, k = A.shape
    p = B.shape[0]
    for i in range(n):
        for j in range(p):
            v = 0.0
            for l in range(k):
                v += A[i, l] * B[j, l]
            out[i, j] = v


@njit
def mv(A, x, out):
    """out = A x."""
    n, k = A.shape
    for i in range(n):
        v = 0.0
        for l in range(k):
            v += A[i, l] * x[l]
        out[i] = v


@njit
def mtv(A, x, out):
    """out = Aᵀ x."""
    k, n = A.shape
    for i in range(n):
        v = 0.0
        for l in range(k):
            v += A[l, i] * x[l]
        out[i] = v


@njit
def dot(a, b):
    v = 0.0
    for i in range(a.shape[0]):
        v += a[i] * b[i]
    return v


@njit
def jacobi_eigh(A, lam, V):
    """Eigen-decomposition A = V diag(lam) Vᵀ of a symmetric matrix (cyclic Jacobi, lower
    triangle read), eigenvalues ascending. Returns the number of sweeps used (JACOBI_SWEEPS + 1:
    not converged)."""
    n = A.shape[0]
    B = np.empty((n, n))
    for i in range(n):
        for j in range(i + 1):
            B[i, j] = A[i, j]
            B[j, i] = A[i, j]
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    sweeps = 0
    for sweep in range(JACOBI_SWEEPS):
        off = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = B[p, q]
                if apq == 0.0:
                    continue
                app, aqq = B[p, p], B[q, q]
                if abs(apq) <= JACOBI_EPS * math.sqrt(abs(app * aqq)):
                    B[p, q] = 0.0
                    B[q, p] = 0.0
                    continue
                off = True
                # the rotation that zeroes B[p, q]: t = tan θ, the smaller root of t² + 2τt − 1 = 0
                tau = (aqq - app) / (2.0 * apq)
                if tau >= 0.0:
                    t = 1.0 / (tau + math.sqrt(1.0 + tau * tau))
                else:
                    t = -1.0 / (-tau + math.sqrt(1.0 + tau * tau))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = t * c
                for k in range(n):
                    bkp, bkq = B[k, p], B[k, q]
                    B[k, p] = c * bkp - s * bkq
                    B[k, q] = s * bkp + c * bkq
                for k in range(n):
                    bpk, bqk = B[p, k], B[q, k]
                    B[p, k] = c * bpk - s * bqk
                    B[q, k] = s * bpk + c * bqk
                B[p, q] = 0.0
                B[q, p] = 0.0
                for k in range(n):
                    vkp, vkq = V[k, p], V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
        sweeps = sweep + 1
        if not off:
            break
    else:
        sweeps = JACOBI_SWEEPS + 1
    for i in range(n):
        lam[i] = B[i, i]
    # ascending order (insertion sort of the few eigenpairs)
    for i in range(1, n):
        j = i
        while j > 0 and lam[j - 1] > lam[j]:
            lam[j - 1], lam[j] = lam[j], lam[j - 1]
            for k in range(n):
                V[k, j - 1], V[k, j] = V[k, j], V[k, j - 1]
            j -= 1
    return sweeps


@njit
def cholesky(A, L):
    """A = L Lᵀ (lower triangle of A read); False if A is not positive definite."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            return False
        L[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v / L[j, j]
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit
def lu_solve(A, B, X):
    """X = A⁻¹ B by Gaussian elimination with partial pivoting (A n x n, B n x p); False if a
    pivot is exactly zero (A singular), as LAPACK's gesv reports it."""
    n = A.shape[0]
    p = B.shape[1]
    U = A.copy()
    for i in range(n):
        for j in range(p):
            X[i, j] = B[i, j]
    for k in range(n):
        piv = k
        big = abs(U[k, k])
        for i in range(k + 1, n):
            if abs(U[i, k]) > big:
                big = abs(U[i, k])
                piv = i
        if big == 0.0:
            return False
        if piv != k:
            for j in range(n):
                U[k, j], U[piv, j] = U[piv, j], U[k, j]
            for j in range(p):
                X[k, j], X[piv, j] = X[piv, j], X[k, j]
        for i in range(k + 1, n):
            f = U[i, k] / U[k, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    U[i, j] -= f * U[k, j]
                for j in range(p):
                    X[i, j] -= f * X[k, j]
    for k in range(n - 1, -1, -1):
        for j in range(p):
            v = X[k, j]
            for l in range(k + 1, n):
                v -= U[k, l] * X[l, j]
            X[k, j] = v / U[k, k]
    return True
