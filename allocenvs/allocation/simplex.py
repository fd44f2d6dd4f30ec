"""l1 error minimisation by linear programming, simplex method (eq. 2.27/2.28).

Solves

    min_u  sum_i Wv_i |(B u - nu_d)_i|
    s.t.   u_min <= u <= u_max

as the linear program (Oppenheimer et al. 2006, corrected as I-08: the
error slack has the size n of the virtual control, not m)

    min_{u, e+, e-}  Wv^T (e+ + e-)
    s.t.  B u + e+ - e- = nu_d,   u_min <= u <= u_max,   e+, e- >= 0,

which is eq. (2.28) with ``w = e+ + e-``.  It has a feasible basis from the
start (the error slacks), so a single phase of the bounded-variable primal
simplex method (:mod:`allocenvs.allocation._simplex`) solves it.  Actuators are
scaled by ``max(|u_min|, |u_max|)`` inside and the rows of ``B`` by their
largest entry after that, so the pivot tolerances do not depend on the units
of either (``u = Omega^2`` of a quadrotor ranges up to 5e4); actuators with
collapsed bounds are constants on the right-hand side, not LP variables.

There is no secondary objective (the dissertation: it "does not satisfy any
secondary control objective"): when ``nu_d`` is attainable every ``u`` with
``B u = nu_d`` is optimal and the method returns the vertex it reaches.  Each
call starts from the same basis, so the answer depends on ``nu_d`` only, never
on the history.

``lp_method`` picks the solver of that same LP: ``"bounded"`` (the default, the
method above) or one of scipy's HiGHS methods (``"highs-ds"``, dual simplex,
the family of MATLAB's default ``linprog``; ``"highs-ipm"``, interior point
with crossover; ``"highs"``, HiGHS' choice), for when the optimum is a face
and the vertex returned depends on the solver (U-14).  HiGHS costs about 1 ms a
call, 10-100x the default.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from . import _simplex
from ._base import Allocator
from ._lp_common import column_scale, row_scale, split_fixed, status_name
from ._options import Option, count_option, weight_option
from ._result import FAILED, MAX_ITER, NO_EXTRAS, OPTIMAL, FloatArray

__all__ = ["LP_METHODS", "Simplex"]

#: the solvers of the l1 LP (module docstring)
LP_METHODS = ("bounded", "highs-ds", "highs-ipm", "highs")


def _lp_method(_a: Any, name: str, v: Any) -> str:
    if v not in LP_METHODS:
        raise ValueError(f"{name} must be one of {', '.join(LP_METHODS)}, got {v!r}")
    return str(v)


class Simplex(Allocator):
    """l1 virtual-control-error minimisation; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; bounds must be finite.
    Wv : array_like, optional
        Positive per-axis weights of the l1 error, ``(n,)``; default ones.
    max_iter : int
        Simplex iteration limit.
    lp_method : str
        The LP's solver: ``"bounded"`` (default), ``"highs-ds"``, ``"highs-ipm"``
        or ``"highs"`` (scipy's HiGHS; module docstring).
    """

    name: ClassVar[str] = "simplex"
    Wv = weight_option("n", "Positive per-axis weights of the l1 error.", diagonal=True)
    max_iter = count_option(500, "Simplex iteration limit.")
    lp_method: Option[str] = Option(
        "bounded", _lp_method, "The LP's solver: bounded (ours) or a scipy HiGHS method.", "str"
    )

    def _setup(self) -> None:
        self._free, self._nu_fix = split_fixed(self.B, self.u_min, self.u_max)
        n, m = self.n, self._free.size
        lo, hi = self.u_min[self._free], self.u_max[self._free]
        self._s = column_scale(lo, hi)
        BS = self.B[:, self._free] * self._s
        # rows scaled too: e' = e / rho, so the l1 cost weight becomes Wv rho
        # (normalised; neither scaling changes the minimiser)
        self._rho = row_scale(BS)
        eye = np.eye(n)
        self._A = np.ascontiguousarray(np.hstack([BS / self._rho[:, None], eye, -eye]))
        self._lo = np.concatenate([lo / self._s, np.zeros(2 * n)])
        self._hi = np.concatenate([hi / self._s, np.full(2 * n, np.inf)])
        w = self.Wv * self._rho
        w = w / np.max(w)
        self._c = np.concatenate([np.zeros(m), w, w])
        x0, up = _simplex._start_point(self._lo, self._hi)
        self._x0, self._up0 = x0, up
        self._nu0 = self._A[:, :m] @ x0[:m]

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        n, m = self.n, self._free.size
        u = self.u_min.copy()
        if m == 0:  # every actuator held: nothing to choose
            return u, OPTIMAL, 0, NO_EXTRAS
        b = (nu_d - self._nu_fix) / self._rho
        if self.lp_method != "bounded":
            return self._solve_highs(u, b)
        res = b - self._nu0
        basis = np.where(res >= 0.0, m + np.arange(n), m + n + np.arange(n))
        x, code, it = _simplex.lp_from_basis(
            self._A, b, self._c, self._lo, self._hi, self._x0, basis, self._up0, self.max_iter
        )
        u[self._free] = x[:m] * self._s
        return u, status_name(code), it, NO_EXTRAS

    def _solve_highs(
        self, u: FloatArray, b: FloatArray
    ) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        """The same scaled LP by scipy's ``linprog`` with HiGHS (``lp_method``)."""
        from scipy.optimize import linprog

        m = self._free.size
        res = linprog(self._c, A_eq=self._A, b_eq=b, bounds=np.column_stack([self._lo, self._hi]),
                      method=self.lp_method, options={"maxiter": self.max_iter})  # fmt: skip
        if res.status == 0:
            x = np.clip(res.x[:m], self._lo[:m], self._hi[:m])
            u[self._free] = x * self._s
            return u, OPTIMAL, int(res.nit), NO_EXTRAS
        # no answer: the start point of the bounded method (inside the box)
        u[self._free] = self._x0[:m] * self._s
        return u, MAX_ITER if res.status == 1 else FAILED, int(res.nit), NO_EXTRAS
