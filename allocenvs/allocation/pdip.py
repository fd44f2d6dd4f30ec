"""Primal-dual interior-point allocation (Petersen & Bodson 2006; eq. 2.49-2.55).

Solves the same box-constrained QP as :mod:`~allocenvs.allocation.wls`,

    min_u ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2
    s.t.  u_min <= u <= u_max

with ``Wu`` diagonal.  The dissertation's form (eq. 2.49-2.55) has unit weights;
the weights enter here by the change of variables ``u' = Wu u``,
``B' = Wv B Wu^-1``, ``nu_d' = Wv nu_d``, which keeps the box a box.  Then, as in
the dissertation, ``x = u' - u_min'``, ``x_max = u_max' - u_min'``,
``nu_0 = nu_d' - B' u_min'``, ``x_0 = u_pref' - u_min'`` and, with ``h = 1/gamma``,

    min_x  (B' x - nu_0)^T (B' x - nu_0) + h (x - x_0)^T (x - x_0)
    s.t.   x + w = x_max,  x >= 0,  w >= 0.

Corrections (I-12, I-13, I-14): the weight gamma multiplies the *error* term
(eq. 2.51 puts it on the control term, against eq. 2.26, Table 4.1 and the ROV
results), complementarity reads ``W lambda - mu 1 = 0`` (eq. 2.54), and the
duality measure sums over the m actuators.

Each iteration takes one Newton step on the perturbed KKT conditions
``x s = mu``, ``w z = mu`` with the centring rule ``mu = min(0.1, 100 g) g`` of the
duality measure ``g = (x^T s + w^T z) / (2m)``, and a step of 0.9995 of the
largest one that keeps ``(x, w, s, z)`` positive.  The start is the centre of
the box with duals that satisfy stationarity exactly (Petersen & Bodson).
Internally ``x`` is scaled by ``x_max`` (``y = x / x_max`` in [0, 1]) and the
stopping rule ``2 m g <= tol min(f(y) + 1e-6 f_ref, g_scale)`` is relative twice
over: to the cost (with the reference cost ``f_ref = ||nu_0||^2 + sum h x_max^2
(1 + y_0^2)`` for problems whose optimum is 0) and to the gradient scale
``g_scale`` (the largest entry of the QP's linear and quadratic terms), which
bounds the error in ``y`` by about ``tol`` when a far-out demand makes the cost
a huge constant.  So it does not depend on the actuators' or the demand's units
(a change of units that keeps the problem, ``gamma`` and ``Wu`` included, keeps
the answer).  What it cannot resolve is a control term below ~1e-9 of the error
term's curvature (``gamma ||Wv B||^2`` against ``||Wu||^2`` in box units, e.g.
gamma = 1e6 with ``B`` times the span ~1e3): the error is minimised, but the
split among redundant actuators is then only approximate, and the normal
equations' conditioning stops a tighter ``tol`` from helping.  Measured
against BVLS with ``kappa = gamma max_j ||Wv B_j||^2 / min_j Wu_j^2`` (the error
term's curvature over the control term's): the error term is within 1e-8 of
the attainable range for ``kappa <= 1e16``; the whole answer (the split among
redundant actuators too) within ~1e-7 of the span for ``kappa <= 1e8``, 4e-3 at
1e12, and unreliable beyond 1e16.  The stopping rule is relative to the
problem's largest terms, so an actuator whose weighted range
``Wu_j (u_max_j - u_min_j)`` is below ~1e-4 of the largest one's is resolved
only roughly.  Past the measured range (``kappa`` above 1e16, on 68 of 45000
calls of the soak's problems) the Newton matrix ``2 Bs^T Bs + diag(...)`` can
be singular to rounding; its Cholesky factorisation then meets a pivot <= 0,
and the call ends with status ``"failed"``, the safe command
``clip(0, u_min, u_max)`` and 0 iterations.  There is no warm start: every
call starts at the centre, so the answer never depends on the history.
Actuators with collapsed bounds
(``u_min = u_max``) are removed from the problem and held at their bound.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..core.jit import njit_cached
from ..core.linalg import cholesky_solve
from ._base import Allocator
from ._options import count_option, positive_option, preference_option, weight_option
from ._qp_common import qp_attain_rtol
from ._result import FAILED, MAX_ITER, NO_EXTRAS, OPTIMAL, FloatArray

__all__ = ["PDIP", "pdip_box_qp"]


@njit_cached
def _max_step(v: np.ndarray, dv: np.ndarray, alpha: float) -> float:
    for i in range(v.shape[0]):
        if dv[i] < 0.0:
            alpha = min(alpha, -v[i] / dv[i])
    return alpha


@njit_cached
def pdip_box_qp(
    Bs: np.ndarray, nu0: np.ndarray, hd2: np.ndarray, x0: np.ndarray, tol: float, max_iter: int
) -> tuple[np.ndarray, int, bool]:
    """Interior point for ``min ||Bs y - nu0||^2 + sum hd2 (y - x0)^2``, ``0 <= y <= 1``.

    ``Bs`` is the effectiveness in box-normalised variables and ``hd2`` the
    diagonal control weight in the same variables.  Returns ``(y, iterations,
    converged)``.
    """
    n, m = Bs.shape
    BtB = np.zeros((m, m))
    for i in range(m):
        for j in range(i, m):
            s = 0.0
            for k in range(n):
                s += Bs[k, i] * Bs[k, j]
            BtB[i, j] = s
            BtB[j, i] = s
    c = np.empty(m)
    for i in range(m):
        s = 0.0
        for k in range(n):
            s += Bs[k, i] * nu0[k]
        c[i] = -2.0 * (s + hd2[i] * x0[i])
    x = np.full(m, 0.5)
    w = np.full(m, 0.5)
    s_ = np.ones(m)
    z = np.ones(m)
    for i in range(m):
        e = c[i] + 2.0 * hd2[i] * x[i]
        for j in range(m):
            e += 2.0 * BtB[i, j] * x[j]
        if e > 0.0:
            s_[i] = 1.1 * e
            z[i] = 0.1 * e
        elif e < 0.0:
            z[i] = -1.1 * e
            s_[i] = -0.1 * e
    gap = 0.0
    for i in range(m):
        gap += x[i] * s_[i] + w[i] * z[i]
    gap /= 2.0 * m
    mu = 0.1 * gap
    # reference cost scale: the demand's size plus the control term's size, so
    # that the stopping rule is relative even when the optimal cost is zero
    ref = 0.0
    for k in range(n):
        ref += nu0[k] * nu0[k]
    for i in range(m):
        ref += hd2[i] * (1.0 + x0[i] * x0[i])
    ref *= 1e-6
    # gradient scale: cost change per unit of the box-normalised y; a gap below
    # tol times this bounds the error in y by about tol, whatever the cost's size
    # (when the demand is far out of reach the cost is dominated by a constant)
    grad = 0.0
    for i in range(m):
        grad = max(grad, abs(c[i]), 2.0 * hd2[i])
        for j in range(m):
            grad = max(grad, 2.0 * abs(BtB[i, j]))
    K = np.empty((m, m))
    rhs = np.empty(m)
    ds = np.empty(m)
    dw = np.empty(m)
    dz = np.empty(m)
    for it in range(1, max_iter + 1):
        # cost at the current iterate, for the scale-free stopping rule
        f = 0.0
        for k in range(n):
            r = -nu0[k]
            for i in range(m):
                r += Bs[k, i] * x[i]
            f += r * r
        for i in range(m):
            f += hd2[i] * (x[i] - x0[i]) ** 2
        if it > 1 and 2.0 * m * gap <= tol * min(f + ref, grad):
            return x, it - 1, True
        for i in range(m):
            rxs = x[i] * s_[i] - mu
            rwz = w[i] * z[i] - mu
            rhs[i] = rwz / w[i] - rxs / x[i]
            for j in range(m):
                K[i, j] = 2.0 * BtB[i, j]
            K[i, i] += 2.0 * hd2[i] + s_[i] / x[i] + z[i] / w[i]
        dx = cholesky_solve(K, rhs)
        for i in range(m):
            rxs = x[i] * s_[i] - mu
            rwz = w[i] * z[i] - mu
            ds[i] = -(s_[i] / x[i]) * dx[i] - rxs / x[i]
            dw[i] = -dx[i]
            dz[i] = -(z[i] / w[i]) * dw[i] - rwz / w[i]
        alpha = 1.0
        alpha = _max_step(x, dx, alpha)
        alpha = _max_step(w, dw, alpha)
        alpha = _max_step(s_, ds, alpha)
        alpha = _max_step(z, dz, alpha)
        alpha *= 0.9995
        for i in range(m):
            x[i] += alpha * dx[i]
            w[i] += alpha * dw[i]
            s_[i] += alpha * ds[i]
            z[i] += alpha * dz[i]
        gap = 0.0
        for i in range(m):
            gap += x[i] * s_[i] + w[i] * z[i]
        gap /= 2.0 * m
        mu = min(0.1, 100.0 * gap) * gap
    return x, max_iter, False


class PDIP(Allocator):
    """Primal-dual interior-point allocation; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; bounds must be finite.
    gamma : float
        Weight of the virtual-control error (QCAT ``ip_alloc`` default ``1e4``).
    Wv : array_like, optional
        Virtual-control weight, ``(n,)`` or ``(n, n)``; default identity.
    Wu : array_like, optional
        Diagonal actuator weight, ``(m,)``; default ones.
    u_pref : array_like, optional
        Preferred control; default zero.
    tol : float
        Stop when the duality gap ``2 m g`` is below ``tol`` times the cost
        (plus ``1e-6`` of a reference cost, for problems whose optimum is 0).
    max_iter : int
        Iteration limit (QCAT ``imax`` = 100).
    """

    name: ClassVar[str] = "pdip"
    gamma = positive_option(1e4, "Weight of the virtual-control error (QCAT: 1e4).")
    Wv = weight_option("n", "Virtual-control weight, (n,) or (n, n).")
    Wu = weight_option("m", "Diagonal actuator weight, (m,).", diagonal=True)
    u_pref = preference_option()
    tol = positive_option(1e-9, "Relative duality-gap tolerance.")
    max_iter = count_option(100, "Iteration limit (QCAT imax = 100).")
    # the stopping rule bounds the error in the box-normalised u by about sqrt(tol)
    attain_rtol: ClassVar[float] = 1e-7

    def _setup(self) -> None:
        free = self.u_max > self.u_min
        self._free = np.flatnonzero(free)
        self._fixed = np.flatnonzero(~free)
        span = (self.u_max - self.u_min)[self._free]
        # u = u_min + span * y on the free actuators; weights folded in (see docstring)
        self._span = span
        self._Bs = np.ascontiguousarray(self.Wv @ self.B[:, self._free] * span)
        self._hd2 = (self.Wu[self._free] * span) ** 2 / self.gamma
        self._y0 = (self.u_pref - self.u_min)[self._free] / span
        self._nu_fixed = self.B @ self.u_min  # contribution of every actuator at u_min

    def _attain_rtol(self) -> float:
        return qp_attain_rtol(self, np.diag(self.Wu), self.attain_rtol)

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        u = self.u_min.copy()
        if self._free.size == 0:
            return u, OPTIMAL, 0, NO_EXTRAS
        nu0 = self.Wv @ (nu_d - self._nu_fixed)
        try:
            y, it, ok = pdip_box_qp(self._Bs, nu0, self._hd2, self._y0, self.tol, self.max_iter)
        except np.linalg.LinAlgError:  # the Newton matrix is singular to rounding
            return self._fallback(), FAILED, 0, NO_EXTRAS
        u[self._free] += self._span * y
        return u, (OPTIMAL if ok else MAX_ITER), it, NO_EXTRAS
