"""The allocation QP solved by OSQP (Stellato et al. 2020), warm-started.

Solves the same problem as :mod:`~allocenvs.allocation.wls`,

    min_u ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2
    s.t.  u_min <= u <= u_max

in OSQP's form ``min 1/2 u^T P u + q^T u  s.t.  l <= I u <= u_bound`` with

    P = 2 (Wu^T Wu + gamma B^T Wv^T Wv B),
    q = -2 (Wu^T Wu u_pref + gamma B^T Wv^T Wv nu_d).

The workspace is set up once; each call updates ``q`` only and solves from the
previous primal-dual pair (OSQP's warm start).  ``update(B=...)`` refreshes the
values of ``P`` in place (its sparsity pattern is the full upper triangle, so
no new factorisation structure is needed) and ``update(u_min=..., u_max=...)``
the bounds.

OSQP is an ADMM method: its answer is accurate to ``eps_abs``/``eps_rel``
(about 1e-6 relative in cost at the defaults), not exact like
:class:`~allocenvs.allocation.wls.WLS`.  Solution polishing, which would make
it exact when the active set is identified, is off by default because OSQP
1.x prints a line to stdout on every polished solve with no active bound,
whatever ``verbose`` says (osqp/osqp issue #785); ``polish=True`` turns it on.
Any OSQP status other than solved is reported as ``"max_iter"``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import ArrayLike

from ._base import (
    MAX_ITER,
    OPTIMAL,
    Allocator,
    FloatArray,
    positive_int,
    positive_scalar,
    preferred_control,
    weight_matrix,
)

__all__ = ["OSQPAllocator"]

_SOLVED = ("solved", "solved inaccurate")


def _upper_pattern(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Row indices and column pointers of a dense upper triangle in CSC order."""
    rows = np.concatenate([np.arange(j + 1) for j in range(m)])
    indptr = np.concatenate([[0], np.cumsum(np.arange(1, m + 1))])
    return rows, indptr


class OSQPAllocator(Allocator):
    """The allocation QP solved by OSQP; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; infinite bounds are allowed.
    gamma, Wv, Wu, u_pref
        As for :class:`~allocenvs.allocation.wls.WLS` (default ``gamma = 1e6``).
    eps_abs, eps_rel : float
        OSQP's convergence tolerances.
    max_iter : int
        OSQP's ADMM iteration limit.
    polish : bool
        Polish the ADMM answer to the exact active-set solution (off by
        default; see the module docstring).
    warm_start : bool
        Warm-start each solve from the previous primal-dual pair.
    settings : dict, optional
        Further OSQP settings, passed through (see OSQP's documentation).
    """

    name: ClassVar[str] = "osqp"
    requires_finite_bounds: ClassVar[bool] = False

    def __init__(
        self,
        B: ArrayLike,
        u_min: ArrayLike,
        u_max: ArrayLike,
        *,
        gamma: float = 1e6,
        Wv: ArrayLike | None = None,
        Wu: ArrayLike | None = None,
        u_pref: ArrayLike | None = None,
        eps_abs: float = 1e-7,
        eps_rel: float = 1e-7,
        max_iter: int = 4000,
        polish: bool = False,
        warm_start: bool = True,
        settings: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(B, u_min, u_max)
        self.gamma = positive_scalar("gamma", gamma)
        self.Wv = weight_matrix("Wv", Wv, self.n)
        self.Wu = weight_matrix("Wu", Wu, self.m)
        self.u_pref = preferred_control(u_pref, self.m)
        self.warm_start = bool(warm_start)
        self._settings: dict[str, Any] = {
            "eps_abs": positive_scalar("eps_abs", eps_abs),
            "eps_rel": positive_scalar("eps_rel", eps_rel),
            "max_iter": positive_int("max_iter", max_iter),
            "polishing": bool(polish),
            "warm_starting": self.warm_start,
            "verbose": False,
        }
        if settings:
            self._settings.update(settings)
        self._options = {
            "gamma": gamma, "Wv": Wv, "Wu": Wu, "u_pref": u_pref, "eps_abs": eps_abs,
            "eps_rel": eps_rel, "max_iter": max_iter, "polish": polish,
            "warm_start": warm_start, "settings": settings,
        }  # fmt: skip
        self._rows, self._indptr = _upper_pattern(self.m)
        self._setup()

    # P and the linear map nu_d -> q
    def _quadratic(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        WvB = self.Wv @ self.B
        WuTWu = self.Wu.T @ self.Wu
        P = 2.0 * (WuTWu + self.gamma * WvB.T @ WvB)
        Q = -2.0 * self.gamma * WvB.T @ self.Wv  # q = Q nu_d + q0
        q0 = -2.0 * WuTWu @ self.u_pref
        return P, Q, q0

    def _p_values(self, P: np.ndarray) -> np.ndarray:
        cols = np.repeat(np.arange(self.m), np.diff(self._indptr))
        return np.ascontiguousarray(P[self._rows, cols])

    def _setup(self) -> None:
        P, self._Q, self._q0 = self._quadratic()
        P_csc = sp.csc_matrix((self._p_values(P), self._rows, self._indptr), shape=(self.m, self.m))
        A = sp.identity(self.m, format="csc")
        self._solver = osqp.OSQP()
        self._solver.setup(
            P_csc, self._q0.copy(), A, self.u_min.copy(), self.u_max.copy(), **self._settings
        )

    def reset(self) -> None:
        self._setup()

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        if B_changed:
            P, self._Q, self._q0 = self._quadratic()
            self._solver.update(Px=self._p_values(P))
        if bounds_changed:
            self._solver.update(l=self.u_min.copy(), u=self.u_max.copy())

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:
        self._solver.update(q=self._Q @ nu_d + self._q0)
        res = self._solver.solve(raise_error=False)
        info = res.info
        status = OPTIMAL if info.status in _SOLVED else MAX_ITER
        x = res.x
        if x is None or not np.all(np.isfinite(x)):
            return np.full(self.m, np.nan), status, int(info.iter)
        return np.asarray(x, dtype=np.float64), status, int(info.iter)
