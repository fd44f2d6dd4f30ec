"""l-infinity load-balancing allocation (Bodson & Frost 2011; the dissertation's ch. 5 future work).

Spreads the effort evenly over the actuators: among the commands with the
smallest l1 virtual-control error it returns one that minimises the largest
weighted deviation from the preferred control,

    stage 1:  E* = min_u  sum_i Wv_i |(B u - nu_d)_i|           s.t. u_min <= u <= u_max
    stage 2:       min_{u,t}  t
                   s.t.  -t <= Wu_j (u_j - u_pref_j) <= t,   j = 1..m,
                         sum_i Wv_i |(B u - nu_d)_i| <= E* + 1e-12 sum_i Wv_i span_i,
                         u_min <= u <= u_max.

For an attainable demand ``E* = 0`` and stage 2 is Bodson & Frost's
``min ||u||_inf s.t. B u = nu_d`` (``span_i`` is the attainable range of axis
``i``, so the budget's slack is rounding only): the peak actuator effort is as small as it
can be, which is what load balancing between redundant actuators asks for
(for example, to share heat or wear).  Both stages are linear programs solved
by the bounded simplex method of :mod:`allocenvs.allocation._simplex`
(stage 2 with ``|e| = e+ + e-`` and slack columns for the inequalities).
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from . import _simplex
from ._base import OPTIMAL, Allocator, FloatArray, positive_int, preferred_control, weight_vector
from ._lp_common import column_scale, status_name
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

    def __init__(
        self,
        B: ArrayLike,
        u_min: ArrayLike,
        u_max: ArrayLike,
        *,
        Wv: ArrayLike | None = None,
        Wu: ArrayLike | None = None,
        u_pref: ArrayLike | None = None,
        max_iter: int = 1000,
    ) -> None:
        super().__init__(B, u_min, u_max)
        self.Wv = weight_vector("Wv", Wv, self.n)
        self.Wu = weight_vector("Wu", Wu, self.m)
        self.u_pref = preferred_control(u_pref, self.m)
        self.max_iter = positive_int("max_iter", max_iter)
        self._options = {"Wv": Wv, "Wu": Wu, "u_pref": u_pref, "max_iter": max_iter}
        self._prepare()

    def _prepare(self) -> None:
        n, m = self.n, self.m
        self._stage1 = Simplex(self.B, self.u_min, self.u_max, Wv=self.Wv, max_iter=self.max_iter)
        s = column_scale(self.u_min, self.u_max)
        self._s = s
        # columns: x (m) | e+ (n) | e- (n) | t | s+ (m) | s- (m) | s_E
        N = m + 2 * n + 1 + 2 * m + 1
        r = n + 2 * m + 1
        A = np.zeros((r, N))
        ie, it, isp, ism, isE = m, m + 2 * n, m + 2 * n + 1, m + 2 * n + 1 + m, N - 1
        # stage 1's row scale (rows of B S by their largest entry), with e' = e / rho,
        # so the l1 budget weighs Wv rho
        rho = self._rho = self._stage1._rho
        A[:n, :m] = self.B * s / rho[:, None]
        A[:n, ie : ie + n] = np.eye(n)
        A[:n, ie + n : ie + 2 * n] = -np.eye(n)
        ws = self.Wu * s
        A[n : n + m, :m] = np.diag(ws)
        A[n : n + m, it] = -1.0
        A[n : n + m, isp : isp + m] = np.eye(m)
        A[n + m : n + 2 * m, :m] = -np.diag(ws)
        A[n + m : n + 2 * m, it] = -1.0
        A[n + m : n + 2 * m, ism : ism + m] = np.eye(m)
        wr = self.Wv * rho
        self._wmax = float(np.max(wr))  # the budget row is divided by it too
        A[-1, ie : ie + n] = wr / self._wmax
        A[-1, ie + n : ie + 2 * n] = wr / self._wmax
        A[-1, isE] = 1.0
        self._A = A
        self._lo = np.zeros(N)
        self._hi = np.full(N, np.inf)
        self._lo[:m] = self.u_min / s
        self._hi[:m] = self.u_max / s
        self._c = np.zeros(N)
        self._c[it] = 1.0
        self._span = float(self.Wv @ (np.abs(self.B) @ (self.u_max - self.u_min))) + 1e-300
        wup = self.Wu * self.u_pref
        self._b = np.concatenate([np.zeros(n), wup, -wup, [0.0]])

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        self._prepare()

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:
        first = self._stage1(nu_d)
        if first.status != OPTIMAL:
            return first.u, first.status, first.iterations
        e_star = float(self.Wv @ np.abs(nu_d - first.nu))
        b = self._b.copy()
        b[: self.n] = nu_d / self._rho
        # slack for rounding only: relative to the attainable range, not to e_star
        # (a far-out demand has a huge e_star, and a slack relative to it would let
        # stage 2 trade away l1 optimality)
        b[-1] = (e_star * (1.0 + 1e-14) + 1e-12 * self._span) / self._wmax
        x, code, it = _simplex.lp_with_artificials(
            self._A, b, self._c, self._lo, self._hi, self.max_iter
        )
        if code != _simplex.OPTIMAL:
            # stage 1's answer is feasible and l1-optimal: a safe fallback
            return first.u, status_name(code), first.iterations + it
        return x[: self.m] * self._s, OPTIMAL, first.iterations + it
