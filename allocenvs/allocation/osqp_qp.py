"""The allocation QP solved by OSQP (Stellato et al. 2020), warm-started.

Solves the same problem as :mod:`~allocenvs.allocation.wls`,

    min_u ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2
    s.t.  u_min <= u <= u_max

in OSQP's form ``min 1/2 x^T P x + q^T x  s.t.  l <= A x <= u`` with the
actuators scaled by their range, ``u = S y`` (``S = diag(max(|u_min|, |u_max|))``
at set-up), and the error lifted into its own variable, ``x = [y; e]``,
``e = Wv (B u - nu_d)``:

    P = blkdiag(2 S Wu^T Wu S, 2 gamma I),   q = [-2 S Wu^T Wu u_pref; 0],
    A = [[Wv B S, -I], [I, 0]],   l = [Wv nu_d; S^-1 u_min],   u = [Wv nu_d; S^-1 u_max].

The scaling is a change of variables, not of the problem; it cuts the ADMM
iterations on the quadrotor (``u = Omega^2`` up to 5e4, ``Wu = 1/u_max``) from
about 4700 to about 180.
Lifting keeps ``P`` block diagonal, so the stiffness that ``gamma`` brings
(``gamma = 1e6`` against unit control weights) lands on a diagonal that
OSQP's scaling equilibrates; the condensed form ``P = 2 (Wu^T Wu + gamma
B^T Wv^T Wv B)`` stalled ADMM at its iteration limit on such problems in our
tests.  The workspace is set up once; each call updates the equality bounds
only and solves from the previous primal-dual pair (OSQP's warm start);
``update(B=...)`` refreshes the values of ``A`` in place (its sparsity pattern
holds the whole ``Wv B`` block, zeros included) and
``update(u_min=..., u_max=...)`` the box.

OSQP is an ADMM method: its answer is accurate to ``eps_abs``/``eps_rel``
(about 2e-8 relative in cost at the defaults, which are tighter than OSQP's
own 1e-3 because allocations are compared with each other), not exact like
:class:`~allocenvs.allocation.wls.WLS`, and in directions where the cost is
nearly flat two answers of the same cost may differ.  Solution polishing,
which would make it exact when the active set is identified, is off by
default because OSQP 1.x prints a line to stdout on every polished solve with
no active bound, whatever ``verbose`` says (osqp/osqp issue #785);
``polish=True`` turns it on.  An iteration or time limit is reported as
``"max_iter"`` (with the last iterate, clipped to the box); OSQP's
infeasibility detection is set to 1e-12 because the problem is always
feasible, and any other status gives the safe fallback with ``"failed"``.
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
#: statuses whose x is still an ADMM iterate (usable, clipped to the box)
_ITERATE = ("maximum iterations reached", "run time limit reached")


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
        eps_abs: float = 1e-8,
        eps_rel: float = 1e-8,
        max_iter: int = 20000,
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
            # The QP is always feasible and strictly convex, so any infeasibility
            # certificate is spurious; at OSQP's default 1e-4 one appeared on badly
            # scaled problems (B times the span ~1e4) and its x was garbage.
            "eps_prim_inf": 1e-12,
            "eps_dual_inf": 1e-12,
        }
        if settings:
            self._settings.update(settings)
        self._options = {
            "gamma": gamma, "Wv": Wv, "Wu": Wu, "u_pref": u_pref, "eps_abs": eps_abs,
            "eps_rel": eps_rel, "max_iter": max_iter, "polish": polish,
            "warm_start": warm_start, "settings": settings,
        }  # fmt: skip
        self._setup()

    def _a_values(self) -> np.ndarray:
        return np.ascontiguousarray((self.Wv @ self.B * self._s)[self._a_rows, self._a_cols])

    def _setup(self) -> None:
        n, m = self.n, self.m
        # actuators scaled by their range at set-up, u = s x (see the module docstring)
        s = np.maximum(np.abs(self.u_min), np.abs(self.u_max))
        self._s = np.where(np.isfinite(s) & (s > 0), s, 1.0)
        WuS = self.Wu * self._s
        with np.errstate(over="ignore", invalid="ignore"):  # checked just below
            H = 2.0 * WuS.T @ WuS
            q = -2.0 * WuS.T @ self.Wu @ self.u_pref
        if not (np.isfinite(H).all() and np.isfinite(q).all()):
            raise ValueError(
                "OSQP could not set up the problem: Wu scaled by the actuator range "
                f"(max |u_min|, |u_max| = {float(np.max(s)):.3g}) overflows; "
                "check that the magnitudes of u_min, u_max and Wu are within floating-point reason"
            )
        P = sp.triu(sp.block_diag([H, 2.0 * self.gamma * sp.identity(n)]), format="csc")
        self._q = np.concatenate([q, np.zeros(n)])
        # pattern of A: the whole Wv B block (zeros included, so update(B=...) can fill
        # any entry), then -I for e and I for the box rows
        rows = [np.repeat(np.arange(n), m), np.arange(n), n + np.arange(m)]
        cols = [np.tile(np.arange(m), n), m + np.arange(n), np.arange(m)]
        self._a_rows, self._a_cols = rows[0], cols[0]
        data = np.concatenate([self._a_values(), -np.ones(n), np.ones(m)])
        A = sp.coo_matrix(
            (data, (np.concatenate(rows), np.concatenate(cols))), shape=(n + m, m + n)
        ).tocsc()
        # CSC order of the Wv B entries inside A.data, for in-place value updates
        order = sp.coo_matrix(
            (np.arange(1, data.size + 1, dtype=float),
             (np.concatenate(rows), np.concatenate(cols))), shape=(n + m, m + n),
        ).tocsc()  # fmt: skip
        self._a_perm = np.argsort(order.data.astype(np.int64) - 1)
        self._a_data = A.data.copy()
        self._l = np.concatenate([np.zeros(n), self.u_min / self._s])
        self._u = np.concatenate([np.zeros(n), self.u_max / self._s])
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P, self._q, A, self._l, self._u, **self._settings)
        except Exception as exc:  # OSQP raises its own exception types for bad data
            raise ValueError(
                f"OSQP could not set up the problem from B, u_min and u_max ({exc}); "
                "check that their magnitudes are within floating-point reason"
            ) from exc

    def reset(self) -> None:
        self._setup()

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        if B_changed:
            # positions (in CSC data order) of the first n*m triplets, the Wv B block
            self._a_data[self._a_perm[: self.n * self.m]] = self._a_values()
            self._solver.update(Ax=self._a_data)
        if bounds_changed:
            self._l[self.n :] = self.u_min / self._s
            self._u[self.n :] = self.u_max / self._s
            self._solver.update(l=self._l, u=self._u)

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:
        r = self.Wv @ nu_d
        self._l[: self.n] = r
        self._u[: self.n] = r
        self._solver.update(l=self._l, u=self._u)
        res = self._solver.solve(raise_error=False)
        info = res.info
        status = OPTIMAL if info.status in _SOLVED else MAX_ITER
        x = res.x
        if x is None or not (status == OPTIMAL or info.status in _ITERATE):
            # no iterate, or a certificate instead of one: the base class falls back
            # safely (status "failed") and resets the warm start
            return np.full(self.m, np.nan), status, int(info.iter)
        # non-finite entries are caught by the base class, which falls back safely
        return x[: self.m] * self._s, status, int(info.iter)
