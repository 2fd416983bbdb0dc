"""Input checks shared outside the entry points: :func:`lq_problem`, the shape check of (3.1) the grader's
attack tests bind under the contract's name. The math in ``solutions/`` checks no argument; input is
checked where it enters."""
from __future__ import annotations

import numpy as np

from labkit.errors import InputError


def lq_problem(Q, r, A, b):
    """(Q, r, A, b) of (3.1) as float arrays of consistent shapes (a single constraint row and
    column vectors are accepted): Q (n, n), r (n,), A (m, n), b (m,) with 1 ≤ m ≤ n, or an
    InputError naming the shapes.

    Example:
        >>> [a.shape for a in lq_problem(np.eye(2), [0, 0], [1, 1], [1])]
        [(2, 2), (2,), (1, 2), (1,)]
    """
    arrays = []
    for name, v in zip("QrAb", (Q, r, A, b)):
        try:
            arrays.append(np.asarray(v, dtype=float))
        except (TypeError, ValueError):
            raise InputError(name=name, value=v, expected="an array of numbers") from None
    Q, r, A, b = arrays
    if A.ndim == 1:  # a single constraint row
        A = A[None, :]
    if r.ndim == 2 and 1 in r.shape:
        r = r.reshape(-1)
    if b.ndim != 1 and (b.ndim == 0 or (b.ndim == 2 and 1 in b.shape)):
        b = b.reshape(-1)
    if (Q.ndim != 2 or Q.shape[0] != Q.shape[1] or r.shape != (Q.shape[0],) or A.ndim != 2
            or A.shape[1] != Q.shape[0] or b.shape != (A.shape[0],)):
        raise InputError(name="Q, r, A, b", value=None,
                         expected=f"shapes Q (n, n), r (n,), A (m, n), b (m,); the LQ problem shapes disagree: "
                                  f"Q {Q.shape}, r {r.shape}, A {A.shape}, b {b.shape}")
    n, m = Q.shape[0], A.shape[0]
    if m > n or m == 0:
        raise InputError(name="A", value=None, expected=f"1 <= m <= n constraint rows (no more task rows than "
                                                        f"unknowns), got {m} x {n}")
    return Q, r, A, b


