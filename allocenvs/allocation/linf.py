"""l-infinity load-balancing allocation (Bodson & Frost 2011; the dissertation's ch. 5 future work).

Spreads the effort evenly over the actuators: among the commands with the
smallest l1 virtual-control error it returns one that minimises the largest
weighted deviation from the preferred control,

    stage 1:  E* = min_u  sum_i Wv_i |(B u - nu_d)_i|           s.t. u_min <= u <= u_max
    stage 2:       min_{u,t}  t
                   s.t.  -t <= Wu_j (u_j - u_pref_j) <= t,   j = 1..m,
                         sum_i Wv_i |(B u - nu_d)_i| <= E* (1 + 1e-14) + 1e-12 sum_i Wv_i span_i,
                         u_min <= u <= u_max.

For an attainable demand ``E* = 0`` and stage 2 is Bodson & Frost's
``min ||u||_inf s.t. B u = nu_d`` (``span_i`` is the attainable range of axis
``i``, so the budget's slack is rounding only, of the range and of ``E*``; for
demands near the demand limit, ``1e9`` times the range, the simplex's rounding in
stage 2 can still give up ~1e-4 of ``E*``): the peak actuator effort is as small as it
can be, which is what load balancing between redundant actuators asks for
(for example, to share heat or wear).  Both stages are linear programs solved
by the bounded simplex method of :mod:`allocenvs.allocation._simplex`
(stage 2 with ``|e| = e+ + e-`` and slack columns for the inequalities).
Actuators with collapsed bounds are held: they are constants in both stages
and the peak is balanced over the free actuators only.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from . import _simplex
from ._base import Allocator
from ._lp_common import column_scale, status_name
from ._options import count_option, preference_option, weight_option
from ._result import NO_EXTRAS, OPTIMAL, FloatArray
from .simplex import Simplex

__all__ = ["LInf"]


class LInf(Allocator):
    """l-infinity load balancing after l1 error minimisation; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; bounds must be finite.
    Wv : array_like, optional
        Positive per-axis weights of the l1 error; default ones.
    Wu : array_like, optional
        Positive per-actuator weights of the peak effort; default ones.
    u_pref : array_like, optional
        Preferred control the peak deviation is measured from; default zero.
    max_iter : int
        Simplex iteration limit per stage.
    """

    name: ClassVar[str] = "linf"
    Wv = weight_option("n", "Positive per-axis weights of the l1 error.", diagonal=True)
    Wu = weight_option("m", "Positive per-actuator weights of the peak effort.", diagonal=True)
    u_pref = preference_option("Preferred control the peak deviation is measured from.")
    max_iter = count_option(1000, "Simplex iteration limit per stage.")

    def _setup(self) -> None:
        n = self.n
        self._stage1 = Simplex(self.B, self.u_min, self.u_max, Wv=self.Wv, max_iter=self.max_iter)
        # the free actuators and stage 1's scales (held actuators are constants)
        free, self._rho = self._stage1._free, self._stage1._rho
        self._free, self._nu_fix = free, self._stage1._nu_fix
        m = free.size
        s = self._s = column_scale(self.u_min[free], self.u_max[free])
        # columns: x (m) | e+ (n) | e- (n) | t | s+ (m) | s- (m) | s_E
        N = m + 2 * n + 1 + 2 * m + 1
        r = n + 2 * m + 1
        A = np.zeros((r, N))
        ie, it, isp, ism, isE = m, m + 2 * n, m + 2 * n + 1, m + 2 * n + 1 + m, N - 1
        # stage 1's row scale (rows of B S by their largest entry), with e' = e / rho,
        # so the l1 budget weighs Wv rho
        A[:n, :m] = self.B[:, free] * s / self._rho[:, None]
        A[:n, ie : ie + n] = np.eye(n)
        A[:n, ie + n : ie + 2 * n] = -np.eye(n)
        # peak rows in units of the largest weighted span, so that t is O(1) too
        ws = self.Wu[free] * s
        self._tscale = float(np.max(ws)) if m else 1.0
        ws = ws / self._tscale
        A[n : n + m, :m] = np.diag(ws)
        A[n : n + m, it] = -1.0
        A[n : n + m, isp : isp + m] = np.eye(m)
        A[n + m : n + 2 * m, :m] = -np.diag(ws)
        A[n + m : n + 2 * m, it] = -1.0
        A[n + m : n + 2 * m, ism : ism + m] = np.eye(m)
        wr = self.Wv * self._rho
        self._wmax = float(np.max(wr))  # the budget row is divided by it too
        A[-1, ie : ie + n] = wr / self._wmax
        A[-1, ie + n : ie + 2 * n] = wr / self._wmax
        A[-1, isE] = 1.0
        self._A = A
        self._lo = np.zeros(N)
        self._hi = np.full(N, np.inf)
        self._lo[:m] = self.u_min[free] / s
        self._hi[:m] = self.u_max[free] / s
        self._c = np.zeros(N)
        self._c[it] = 1.0
        # the l1 budget's rounding slack: 1e-12 of the attainable range in the
        # budget's own (row-scaled) units, sum_i Wv_i rho_i / wmax * (span of row i)
        span_rows = np.abs(A[:n, :m]) @ (self._hi[:m] - self._lo[:m])
        self._slack = 1e-12 * float((wr / self._wmax) @ span_rows) + 1e-300
        wup = self.Wu[free] * self.u_pref[free] / self._tscale
        self._b = np.concatenate([np.zeros(n), wup, -wup, [0.0]])

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        first = self._stage1.solve(nu_d)
        m = self._free.size
        if first.status not in ("optimal", "saturated") or m == 0:
            return first.u, OPTIMAL if m == 0 else first.status, first.iterations, NO_EXTRAS
        b = self._b.copy()
        b[: self.n] = (nu_d - self._nu_fix) / self._rho
        # stage 1's l1 error in the budget's units; slack for rounding only, relative
        # to the attainable range, not to e_star (a far-out demand has a huge e_star,
        # and a slack relative to it would let stage 2 trade away l1 optimality)
        wr = self._A[-1, m : m + self.n]
        x1 = first.u[self._free] / self._s
        e_star = float(wr @ np.abs(b[: self.n] - self._A[: self.n, :m] @ x1))
        b[-1] = e_star * (1.0 + 1e-14) + self._slack
        x, code, it = _simplex.lp_with_artificials(
            self._A, b, self._c, self._lo, self._hi, self.max_iter
        )
        if code != _simplex.OPTIMAL:
            # stage 1's answer is feasible and l1-optimal: a safe fallback
            return first.u, status_name(code), first.iterations + it, NO_EXTRAS
        u = self.u_min.copy()
        u[self._free] = x[:m] * self._s
        return u, OPTIMAL, first.iterations + it, NO_EXTRAS
