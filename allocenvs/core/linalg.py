"""Small dense linear algebra, compiled: the allocators' inner loops.

The problems here are tiny (at most a few dozen rows), where a LAPACK call
through numpy costs more in overhead than the arithmetic.  These routines are
plain Householder least squares and Cholesky, written out so numba can inline
them into the solvers' loops.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit_cached


@njit_cached
def lstsq_columns(A: np.ndarray, d: np.ndarray, cols: np.ndarray, ncols: int) -> np.ndarray:
    """Least squares ``min ||A[:, cols[:ncols]] p - d||`` by Householder QR.

    Returns ``p`` of length ``ncols``.  A column whose remaining norm (after
    the reflections of the columns before it) is below ``1e-13`` times its own
    norm is treated as dependent on those and gets 0 (a minimum-effort answer
    instead of a blow-up).  The test is per column, so that columns of very
    different scales (``sqrt(gamma) B`` next to a unit weight) are not mistaken
    for dependent ones, as they would be by a threshold relative to the
    largest column (a unit column next to one of norm 1e13).
    """
    r = A.shape[0]
    M = np.empty((r, ncols))
    for k in range(ncols):
        c = cols[k]
        for i in range(r):
            M[i, k] = A[i, c]
    y = d.copy()
    own = np.empty(ncols)
    for k in range(ncols):
        s = 0.0
        for i in range(r):
            s += M[i, k] * M[i, k]
        own[k] = math.sqrt(s)
    # Householder QR with a row pointer: a dependent column is skipped without
    # using up a row, so the columns after it still see every remaining row.
    diag = np.zeros(ncols)
    prow = np.full(ncols, -1, dtype=np.int64)
    kr = 0
    for k in range(ncols):
        if kr >= r:
            break
        s = 0.0
        for i in range(kr, r):
            s += M[i, k] * M[i, k]
        norm = math.sqrt(s)
        if norm <= 1e-13 * own[k]:
            continue
        alpha = -norm if M[kr, k] >= 0 else norm
        # v = x - alpha e1, stored in M[kr:, k]
        M[kr, k] -= alpha
        vnorm2 = 0.0
        for i in range(kr, r):
            vnorm2 += M[i, k] * M[i, k]
        if vnorm2 > 0.0:
            for j in range(k + 1, ncols):
                t = 0.0
                for i in range(kr, r):
                    t += M[i, k] * M[i, j]
                t = 2.0 * t / vnorm2
                for i in range(kr, r):
                    M[i, j] -= t * M[i, k]
            t = 0.0
            for i in range(kr, r):
                t += M[i, k] * y[i]
            t = 2.0 * t / vnorm2
            for i in range(kr, r):
                y[i] -= t * M[i, k]
        diag[k] = alpha
        prow[k] = kr
        kr += 1
    p = np.zeros(ncols)
    for k in range(ncols - 1, -1, -1):
        i = prow[k]
        if i < 0:
            continue
        s = y[i]
        for j in range(k + 1, ncols):
            s -= M[i, j] * p[j]
        p[k] = s / diag[k]
    return p


@njit_cached
def cholesky_solve(H: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``H x = rhs`` for symmetric positive definite ``H`` (its lower triangle is read).

    A pivot that is zero or negative (``H`` not positive definite, or singular
    to rounding) raises ``numpy.linalg.LinAlgError``, as
    ``numpy.linalg.cholesky`` does.  A NaN pivot does not: NaN or inf in ``H``
    propagates into ``x``, so that a non-finite state in the plants' dynamics
    reaches their divergence checks instead of raising here.
    """
    m = H.shape[0]
    L = np.zeros((m, m))
    for j in range(m):
        s = H[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 0.0:
            raise np.linalg.LinAlgError("cholesky_solve: H is not positive definite")
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            t = H[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    x = rhs.copy()
    for i in range(m):
        s = x[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(m - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, m):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x
