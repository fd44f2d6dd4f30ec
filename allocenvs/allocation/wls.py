"""Weighted least squares allocation, active-set method (Härkegård 2002; eq. 2.44-2.48).

Solves

    min_u ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2
    s.t.  u_min <= u <= u_max

written as the bounded least-squares problem

    min_u ||A u - b||^2,   A = [sqrt(gamma) Wv B ; Wu],   b = [sqrt(gamma) Wv nu_d ; Wu u_pref].

Corrections to the dissertation (eq. 2.44-2.47, I-09, I-10, I-11): the norms are
squared, the stacked matrix carries sqrt(gamma) (not gamma), the box reads
``C u >= U``, and there is no ``B p = 0`` constraint (that belongs to the
sequential/minimal least-squares variants).

The primal active-set method keeps a feasible iterate ``u`` and a working set
``W`` in {-1, 0, +1}^m (at ``u_min``, free, at ``u_max``).  Each iteration
solves the equality-constrained subproblem on the free actuators; a step that
leaves the box stops at the first bound it meets, which joins the working set;
an interior step is taken whole, and then the actuator whose multiplier
``lambda = W * (A^T (b - A u))`` is most negative leaves the working set.  When
all multipliers are non-negative the iterate is optimal (KKT).  Because the
problem is strictly convex (``Wu`` nonsingular) the optimum is unique, so the
warm start from the previous solution and working set (Härkegård; the
dissertation's "last optimal solution") changes only the iteration count.
Conditioning range.  With ``kappa = gamma max_j ||Wv B_j||^2 / min_j Wu_jj^2``
(the error term's curvature over the control term's, per actuator, in the
actuators' own units; the span cancels), measured against BVLS on random
problems (tests/test_allocation_wls.py):

* the error term is minimised to rounding at every ``kappa`` tested, up to
  1e24, columns of ``B`` 1e15 apart included (the subproblems' least squares,
  ``core.linalg.lstsq_columns``, tests each column's dependence against its
  own norm);
* the whole answer, the split of the load among redundant actuators included,
  equals BVLS's to ~1e-14 for ``kappa <= 1e12``; towards 1e16 the control term
  reaches the rounding of the error term (``1e-16`` of it), the multiplier test
  cannot see it, and the split may differ between a warm and a cold start
  (after a warm start from a far-out demand, the error term too, to ~3e-7 of
  the demand at ``kappa = 1e16``; docs/allocation.md).  Scale the actuators
  (``Wu = 1 / span``) or lower ``gamma`` to stay inside.

Termination is finite; ``max_iter`` bounds it, and on the limit the last
iterate (always feasible) is returned with status ``"max_iter"``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..core.jit import njit_cached
from ..core.linalg import lstsq_columns
from ._base import Allocator
from ._finish import matvec
from ._options import count_option, flag_option, positive_option, preference_option, weight_option
from ._qp_common import qp_attain_rtol
from ._result import MAX_ITER, NO_EXTRAS, OPTIMAL, FloatArray

__all__ = ["WLS", "wls_active_set"]


@njit_cached
def wls_active_set(
    A: np.ndarray,
    Wv_s: np.ndarray,
    b_tail: np.ndarray,
    nu_d: np.ndarray,
    u_min: np.ndarray,
    u_max: np.ndarray,
    u0: np.ndarray,
    W0: np.ndarray,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, int, bool]:
    """Active-set bounded least squares ``min ||A u - b||``, ``b = [Wv_s nu_d; b_tail]``.

    ``u0`` and ``W0`` are the starting point and working set; ``u0`` is
    projected onto the box and onto the bounds named by ``W0``.  Returns
    ``(u, W, iterations, converged)``.
    """
    r, m = A.shape
    n = nu_d.shape[0]
    b = np.empty(r)
    b[:n] = matvec(Wv_s, nu_d)
    for i in range(n, r):
        b[i] = b_tail[i - n]

    u = np.empty(m)
    W = np.empty(m, dtype=np.int64)
    for j in range(m):
        w = W0[j]
        if u_min[j] == u_max[j]:
            w = -1
        W[j] = w
        if w == -1:
            u[j] = u_min[j]
        elif w == 1:
            u[j] = u_max[j]
        else:
            u[j] = min(max(u0[j], u_min[j]), u_max[j])

    # d = b - A u, kept up to date with each step
    d = b.copy()
    for i in range(r):
        s = 0.0
        for j in range(m):
            s += A[i, j] * u[j]
        d[i] -= s

    # Scale of the multiplier test.  lambda_j = W_j A_j^T d carries the rounding
    # of d = b - A u, about eps (|b| + sum_k |A_k| |u_k|) per entry, times |A_j|:
    # the tolerance is 1e-12 of that, from the current iterate (so infinite
    # bounds do not make it infinite) and per column (so a large sqrt(gamma) Wv B
    # block does not swamp the Wu rows' multipliers of other actuators).
    acol = np.zeros(m)
    for j in range(m):
        for i in range(r):
            acol[j] = max(acol[j], abs(A[i, j]))
    bmax = 0.0
    for i in range(r):
        bmax = max(bmax, abs(b[i]))

    free = np.empty(m, dtype=np.int64)
    p = np.zeros(m)
    for it in range(1, max_iter + 1):
        nf = 0
        for j in range(m):
            if W[j] == 0:
                free[nf] = j
                nf += 1
        for j in range(m):
            p[j] = 0.0
        if nf > 0:
            pf = lstsq_columns(A, d, free, nf)
            for k in range(nf):
                p[free[k]] = pf[k]

        feasible = True
        for k in range(nf):
            j = free[k]
            v = u[j] + p[j]
            if v < u_min[j] or v > u_max[j]:
                feasible = False
                break

        if feasible:
            for j in range(m):
                u[j] += p[j]
            for i in range(r):
                s = 0.0
                for k in range(nf):
                    j = free[k]
                    s += A[i, j] * p[j]
                d[i] -= s
            # multipliers of the bounds in the working set
            scale = bmax
            for j in range(m):
                scale += acol[j] * abs(u[j])
            lam_min = 0.0
            i_min = -1
            for j in range(m):
                if W[j] == 0 or u_min[j] == u_max[j]:
                    continue
                g = 0.0
                for i in range(r):
                    g += A[i, j] * d[i]
                lam = W[j] * g
                if lam < -1e-12 * max(1e-300, acol[j] * scale) and lam < lam_min:
                    lam_min = lam
                    i_min = j
            if i_min < 0:
                return u, W, it, True
            W[i_min] = 0
        else:
            alpha = math.inf
            i_a = -1
            for k in range(nf):
                j = free[k]
                if p[j] < 0.0:
                    dist = (u_min[j] - u[j]) / p[j]
                elif p[j] > 0.0:
                    dist = (u_max[j] - u[j]) / p[j]
                else:
                    continue
                if dist < alpha:
                    alpha = dist
                    i_a = j
            alpha = max(alpha, 0.0)
            for k in range(nf):
                j = free[k]
                u[j] = min(max(u[j] + alpha * p[j], u_min[j]), u_max[j])
            if p[i_a] > 0.0:
                W[i_a] = 1
                u[i_a] = u_max[i_a]
            else:
                W[i_a] = -1
                u[i_a] = u_min[i_a]
            # the blocking actuator was snapped onto its bound: recompute d exactly
            for i in range(r):
                s = b[i]
                for j in range(m):
                    s -= A[i, j] * u[j]
                d[i] = s
    return u, W, max_iter, False


class WLS(Allocator):
    """Weighted least squares by the active-set method; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; infinite bounds are allowed.
    gamma : float
        Weight of the virtual-control error (QCAT default ``1e6``).
    Wv : array_like, optional
        Virtual-control weight, ``(n,)`` diagonal or ``(n, n)``; default identity.
    Wu : array_like, optional
        Actuator weight, ``(m,)`` diagonal or nonsingular ``(m, m)``; default identity.
    u_pref : array_like, optional
        Preferred control; default zero.
    max_iter : int
        Iteration limit (QCAT ``imax`` = 100).
    warm_start : bool
        Start each call from the previous solution and working set (default);
        otherwise from the box centre with an empty working set.
    """

    name: ClassVar[str] = "wls"
    gamma = positive_option(1e6, "Weight of the virtual-control error (QCAT: 1e6).")
    Wv = weight_option("n", "Virtual-control weight, (n,) diagonal or (n, n).")
    Wu = weight_option("m", "Actuator weight, (m,) diagonal or nonsingular (m, m).")
    u_pref = preference_option()
    max_iter = count_option(100, "Iteration limit (QCAT imax = 100).")
    warm_start = flag_option(True, "Start from the previous solution and working set.")
    requires_finite_bounds: ClassVar[bool] = False
    attain_rtol: ClassVar[float] = 1e-9

    def _setup(self) -> None:
        self._Wv_s = np.ascontiguousarray(np.sqrt(self.gamma) * self.Wv)
        self._b_tail = self.Wu @ self.u_pref
        self._stack()

    def _attain_rtol(self) -> float:
        return qp_attain_rtol(self, self.Wu, self.attain_rtol)

    def _stack(self) -> None:
        self._A = np.ascontiguousarray(np.vstack([self._Wv_s @ self.B, self.Wu]))

    def _cold_start(self) -> tuple[FloatArray, np.ndarray]:
        finite = np.isfinite(self.u_min) & np.isfinite(self.u_max)
        mid = 0.5 * (np.where(finite, self.u_min, 0.0) + np.where(finite, self.u_max, 0.0))
        u0 = np.where(finite, mid, np.clip(self.u_pref, self.u_min, self.u_max))
        return u0, np.zeros(self.m, dtype=np.int64)

    def reset(self) -> None:
        self._u, self._W = self._cold_start()

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        if B_changed:
            self._stack()
        if bounds_changed:
            # A bound that vanished to infinity cannot hold an actuator.
            W = self._W.copy()
            W[(W == -1) & ~np.isfinite(self.u_min)] = 0
            W[(W == 1) & ~np.isfinite(self.u_max)] = 0
            self._W = W
            if not np.all(np.isfinite(self._u)):
                self.reset()

    @property
    def working_set(self) -> np.ndarray:
        """The working set of the last solution: -1 at ``u_min``, 0 free, +1 at ``u_max``."""
        return self._W.copy()

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        u0, W0 = (self._u, self._W) if self.warm_start else self._cold_start()
        u, W, it, ok = wls_active_set(
            self._A, self._Wv_s, self._b_tail, nu_d, self.u_min, self.u_max, u0, W0,
            self.max_iter,
        )  # fmt: skip
        self._u, self._W = u.copy(), W  # u goes on the result too: keep our own copy
        return u, (OPTIMAL if ok else MAX_ITER), it, NO_EXTRAS
