"""A small bounded-variable primal simplex method, compiled.

Solves

    min_x  c^T x   s.t.  A x = b,   lo <= x <= hi

for the tiny dense LPs of control allocation (a few rows, a few dozen
columns), where HiGHS through scipy spends about a millisecond per call in
set-up.  It is the textbook revised simplex for bounded variables (Dantzig
1955; Chvátal 1983, ch. 8): nonbasic variables sit at a bound, the basic ones
are ``x_B = B^-1 (b - A_N x_N)``, the entering column is chosen by Dantzig's
rule (Bland's rule after a run of degenerate pivots, which rules out cycling),
and the ratio test includes the entering variable's own bound flip.  The
basis inverse is kept explicitly (it is at most a few dozen rows) and
refactorised from scratch every ``REFACTOR`` pivots.

``lp_with_artificials`` adds one artificial column per row and runs the two
phases; ``lp_from_basis`` starts from a feasible basis the caller supplies
(the l1 allocation problem has one: its slack columns).

Every variable needs at least one finite bound; the callers scale columns so
that the tolerances below are relative to O(1) data.
"""

from __future__ import annotations

import math

import numpy as np

from ..core.jit import njit_cached

REFACTOR = 16
DUAL_TOL = 1e-10
PIVOT_TOL = 1e-10
BLAND_AFTER = 20  # consecutive degenerate pivots before switching to Bland's rule

OPTIMAL = 0
ITERATION_LIMIT = 1
UNBOUNDED = 2
SINGULAR = 3
INFEASIBLE = 4


@njit_cached
def _invert(M: np.ndarray) -> tuple[np.ndarray, bool]:
    """Gauss-Jordan inverse with partial pivoting; ``ok`` is False if singular."""
    r = M.shape[0]
    A = M.copy()
    inv = np.eye(r)
    for k in range(r):
        piv = k
        best = abs(A[k, k])
        for i in range(k + 1, r):
            if abs(A[i, k]) > best:
                best = abs(A[i, k])
                piv = i
        if best < 1e-14:
            return inv, False
        if piv != k:
            for j in range(r):
                A[k, j], A[piv, j] = A[piv, j], A[k, j]
                inv[k, j], inv[piv, j] = inv[piv, j], inv[k, j]
        d = A[k, k]
        for j in range(r):
            A[k, j] /= d
            inv[k, j] /= d
        for i in range(r):
            if i != k:
                f = A[i, k]
                if f != 0.0:
                    for j in range(r):
                        A[i, j] -= f * A[k, j]
                        inv[i, j] -= f * inv[k, j]
    return inv, True


@njit_cached
def _refactor(
    A: np.ndarray, b: np.ndarray, x: np.ndarray, basis: np.ndarray, is_basic: np.ndarray
) -> tuple[np.ndarray, bool]:
    """Recompute ``B^-1`` and the basic values ``x_B`` from the nonbasic ones."""
    r, N = A.shape
    Bm = np.empty((r, r))
    for i in range(r):
        for k in range(r):
            Bm[i, k] = A[i, basis[k]]
    Binv, ok = _invert(Bm)
    if not ok:
        return Binv, False
    rhs = b.copy()
    for j in range(N):
        if not is_basic[j] and x[j] != 0.0:
            for i in range(r):
                rhs[i] -= A[i, j] * x[j]
    for k in range(r):
        s = 0.0
        for i in range(r):
            s += Binv[k, i] * rhs[i]
        x[basis[k]] = s
    return Binv, True


@njit_cached
def _refine(
    A: np.ndarray, b: np.ndarray, x: np.ndarray, basis: np.ndarray, Binv: np.ndarray
) -> None:
    """One step of iterative refinement of the basic values: ``x_B += B^-1 (b - A x)``.

    The explicit inverse is not backward stable; on an ill-conditioned basis
    (near-parallel actuators, cond ~1e11) the final ``x_B`` missed ``A x = b``
    by 1e-8 of the data, and one refinement step brings the residual back to
    rounding.
    """
    r, N = A.shape
    res = b.copy()
    for j in range(N):
        if x[j] != 0.0:
            for i in range(r):
                res[i] -= A[i, j] * x[j]
    for k in range(r):
        s = 0.0
        for i in range(r):
            s += Binv[k, i] * res[i]
        x[basis[k]] += s


@njit_cached
def _primal(
    A: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x: np.ndarray,
    basis: np.ndarray,
    is_basic: np.ndarray,
    at_upper: np.ndarray,
    max_iter: int,
) -> tuple[int, int]:
    """Primal simplex from a feasible basis; updates ``x``, ``basis`` in place.

    Returns ``(status, iterations)``.
    """
    r, N = A.shape
    Binv, ok = _refactor(A, b, x, basis, is_basic)
    if not ok:
        return SINGULAR, 0
    y = np.empty(r)
    alpha = np.empty(r)
    degenerate = 0
    since_refactor = 0
    cmax = 1.0
    for j in range(N):
        cmax = max(cmax, abs(c[j]))
    dual_tol = DUAL_TOL * cmax
    for it in range(max_iter):
        # duals y^T = c_B^T B^-1
        for i in range(r):
            s = 0.0
            for k in range(r):
                s += c[basis[k]] * Binv[k, i]
            y[i] = s
        # pricing
        q = -1
        best = 0.0
        bland = degenerate >= BLAND_AFTER
        for j in range(N):
            if is_basic[j] or lo[j] == hi[j]:
                continue
            d = c[j]
            for i in range(r):
                d -= y[i] * A[i, j]
            if at_upper[j]:
                score = d if d > dual_tol else 0.0
            else:
                score = -d if d < -dual_tol else 0.0
            if score > 0.0:
                if bland:
                    q = j
                    break
                if score > best:
                    best = score
                    q = j
        if q < 0:
            return OPTIMAL, it
        delta = -1.0 if at_upper[q] else 1.0
        for k in range(r):
            s = 0.0
            for i in range(r):
                s += Binv[k, i] * A[i, q]
            alpha[k] = s
        # ratio test: x_B(t) = x_B - t delta alpha
        t_best = hi[q] - lo[q]
        leave = -1
        leave_up = False
        piv_best = 0.0
        for k in range(r):
            g = delta * alpha[k]
            bk = basis[k]
            if g > PIVOT_TOL:
                t = (x[bk] - lo[bk]) / g
                up = False
            elif g < -PIVOT_TOL and hi[bk] < math.inf:
                t = (hi[bk] - x[bk]) / (-g)
                up = True
            else:
                continue
            t = max(t, 0.0)
            if t < t_best - 1e-12 or (t <= t_best + 1e-12 and leave >= 0 and abs(g) > piv_best):
                t_best = t
                leave = k
                leave_up = up
                piv_best = abs(g)
        if t_best == math.inf:
            return UNBOUNDED, it
        degenerate = degenerate + 1 if t_best <= 1e-12 else 0
        for k in range(r):
            x[basis[k]] -= t_best * delta * alpha[k]
        x[q] += delta * t_best
        if leave < 0:
            # bound flip of the entering variable
            at_upper[q] = not at_upper[q]
            x[q] = hi[q] if at_upper[q] else lo[q]
            continue
        p = basis[leave]
        is_basic[p] = False
        at_upper[p] = leave_up
        x[p] = hi[p] if leave_up else lo[p]
        basis[leave] = q
        is_basic[q] = True
        at_upper[q] = False
        since_refactor += 1
        if since_refactor >= REFACTOR:
            Binv, ok = _refactor(A, b, x, basis, is_basic)
            if not ok:
                return SINGULAR, it + 1
            since_refactor = 0
        else:
            piv = alpha[leave]
            for i in range(r):
                Binv[leave, i] /= piv
            for k in range(r):
                if k != leave:
                    f = alpha[k]
                    if f != 0.0:
                        for i in range(r):
                            Binv[k, i] -= f * Binv[leave, i]
    return ITERATION_LIMIT, max_iter


@njit_cached
def _start_point(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nonbasic start: each variable at its bound nearest zero."""
    N = lo.shape[0]
    x = np.empty(N)
    at_upper = np.zeros(N, dtype=np.bool_)
    for j in range(N):
        if lo[j] > -math.inf and (hi[j] == math.inf or abs(lo[j]) <= abs(hi[j])):
            x[j] = lo[j]
        else:
            x[j] = hi[j]
            at_upper[j] = True
    return x, at_upper


@njit_cached
def lp_from_basis(
    A: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    x: np.ndarray,
    basis: np.ndarray,
    at_upper: np.ndarray,
    max_iter: int,
) -> tuple[np.ndarray, int, int]:
    """Phase 2 only, from the basis ``basis`` with nonbasic values ``x``.

    The basic values are recomputed; the caller guarantees they are feasible.
    Returns ``(x, status, iterations)``.
    """
    N = A.shape[1]
    is_basic = np.zeros(N, dtype=np.bool_)
    for k in range(basis.shape[0]):
        is_basic[basis[k]] = True
    x = x.copy()
    basis = basis.copy()
    at_upper = at_upper.copy()
    status, it = _primal(A, b, c, lo, hi, x, basis, is_basic, at_upper, max_iter)
    if status == OPTIMAL:
        Binv, ok = _refactor(A, b, x, basis, is_basic)
        if ok:
            _refine(A, b, x, basis, Binv)
    return x, status, it


@njit_cached
def lp_with_artificials(
    A: np.ndarray, b: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray, max_iter: int
) -> tuple[np.ndarray, int, int]:
    """Two-phase bounded simplex; returns ``(x, status, iterations)``.

    Phase 1 minimises the sum of one artificial per row from the start where
    every structural variable is at its bound nearest zero.  ``status`` is
    ``INFEASIBLE`` when the artificials cannot be driven to zero.
    """
    r, N = A.shape
    xs, up = _start_point(lo, hi)
    res = b.copy()
    for j in range(N):
        if xs[j] != 0.0:
            for i in range(r):
                res[i] -= A[i, j] * xs[j]
    A1 = np.zeros((r, N + r))
    A1[:, :N] = A
    lo1 = np.zeros(N + r)
    hi1 = np.full(N + r, math.inf)
    lo1[:N] = lo
    hi1[:N] = hi
    c1 = np.zeros(N + r)
    x = np.zeros(N + r)
    x[:N] = xs
    at_upper = np.zeros(N + r, dtype=np.bool_)
    at_upper[:N] = up
    basis = np.empty(r, dtype=np.int64)
    is_basic = np.zeros(N + r, dtype=np.bool_)
    scale = 1.0
    for i in range(r):
        A1[i, N + i] = 1.0 if res[i] >= 0.0 else -1.0
        c1[N + i] = 1.0
        basis[i] = N + i
        is_basic[N + i] = True
        scale = max(scale, abs(b[i]))
    status, it1 = _primal(A1, b, c1, lo1, hi1, x, basis, is_basic, at_upper, max_iter)
    if status != OPTIMAL:
        return x[:N].copy(), status, it1
    infeas = 0.0
    for i in range(r):
        infeas += x[N + i]
    if infeas > 1e-9 * scale:
        return x[:N].copy(), INFEASIBLE, it1
    # phase 2: artificials fixed at zero (basic ones at zero may stay, degenerate)
    c2 = np.zeros(N + r)
    c2[:N] = c
    for i in range(r):
        hi1[N + i] = 0.0
        if not is_basic[N + i]:
            x[N + i] = 0.0
            at_upper[N + i] = False
    status, it2 = _primal(A1, b, c2, lo1, hi1, x, basis, is_basic, at_upper, max_iter - it1)
    if status == OPTIMAL:
        Binv, ok = _refactor(A1, b, x, basis, is_basic)
        if ok:
            _refine(A1, b, x, basis, Binv)
    return x[:N].copy(), status, it1 + it2
