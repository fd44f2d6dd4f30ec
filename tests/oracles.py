"""Independent oracles for the allocation tests: HiGHS (``scipy.optimize.linprog``),
BVLS (``scipy.optimize.lsq_linear``) and numpy closed forms.

None of these calls the library: each states the problem an allocator solves
in the solver's own form, so that a test compares the library against another
implementation, never against its own earlier output.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog, lsq_linear

__all__ = [
    "bvls_qp",
    "cgi_reference",
    "highs_dca_scale",
    "highs_l1",
    "highs_linf",
    "l1_distance",
    "qp_cost",
    "stacked_qp",
    "weighted_pinv",
]


def _box(lo: np.ndarray, hi: np.ndarray) -> list[tuple[float | None, float | None]]:
    return [
        (None if not np.isfinite(a) else float(a), None if not np.isfinite(b) else float(b))
        for a, b in zip(lo, hi, strict=True)
    ]


def l1_distance(
    B: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    nu: np.ndarray,
    Wv: np.ndarray | None = None,
    method: str = "highs",
) -> float | None:
    """HiGHS: ``min_u sum_i Wv_i |B u - nu|_i`` over ``lo <= u <= hi`` (infinite bounds allowed).

    The (weighted) l1 distance from ``nu`` to the attainable set; ``None`` where
    HiGHS refuses the model (coefficients like 1e-124 are a "model error" to it).
    """
    n, m = B.shape
    w = np.ones(n) if Wv is None else np.asarray(Wv, dtype=float)
    res = linprog(
        np.r_[np.zeros(m), w],
        A_ub=np.block([[B, -np.eye(n)], [-B, -np.eye(n)]]),
        b_ub=np.r_[nu, -nu],
        bounds=[*_box(lo, hi), *[(0.0, None)] * n],
        method=method,
    )
    return float(res.fun) if res.status == 0 else None


def highs_l1(
    B: np.ndarray, lo: np.ndarray, hi: np.ndarray, nu: np.ndarray, Wv: np.ndarray | None = None
) -> float:
    """:func:`l1_distance` that must solve (dual simplex, as the LP methods are vertex methods)."""
    out = l1_distance(B, lo, hi, nu, Wv, method="highs-ds")
    assert out is not None, "HiGHS did not solve the l1 problem"
    return out


def highs_dca_scale(
    B: np.ndarray, lo: np.ndarray, hi: np.ndarray, nu_d: np.ndarray, a_max: float = 1e4
) -> float:
    """HiGHS: the largest ``a`` in ``[0, a_max]`` with ``B u = a nu_d``, ``u`` in the box."""
    n, m = B.shape
    res = linprog(
        np.r_[np.zeros(m), -1.0],
        A_eq=np.hstack([B, -np.asarray(nu_d, dtype=float)[:, None]]),
        b_eq=np.zeros(n),
        bounds=[*_box(lo, hi), (0.0, a_max)],
        method="highs-ds",
    )
    assert res.status == 0, res.message
    return float(res.x[-1])


def _stack(
    B: np.ndarray,
    nu_d: np.ndarray,
    gamma: float,
    Wv: np.ndarray | None,
    Wu: np.ndarray | None,
    u_pref: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    Wv_m = np.eye(n) if Wv is None else (np.diag(Wv) if np.ndim(Wv) == 1 else np.asarray(Wv))
    Wu_m = np.eye(m) if Wu is None else (np.diag(Wu) if np.ndim(Wu) == 1 else np.asarray(Wu))
    up = np.zeros(m) if u_pref is None else np.asarray(u_pref, dtype=float)
    g = np.sqrt(gamma)
    A = np.vstack([g * Wv_m @ B, Wu_m])
    b = np.concatenate([g * Wv_m @ nu_d, Wu_m @ up])
    return A, b


def stacked_qp(
    B: np.ndarray,
    nu_d: np.ndarray,
    gamma: float,
    Wv: np.ndarray | None = None,
    Wu: np.ndarray | None = None,
    u_pref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(A, b)`` with ``||A u - b||^2`` the QP methods' cost (see :func:`qp_cost`)."""
    return _stack(B, nu_d, gamma, Wv, Wu, u_pref)


def bvls_qp(
    B: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    nu_d: np.ndarray,
    gamma: float,
    Wv: np.ndarray | None = None,
    Wu: np.ndarray | None = None,
    u_pref: np.ndarray | None = None,
) -> np.ndarray:
    """BVLS: ``argmin ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2`` over the box."""
    A, b = _stack(B, nu_d, gamma, Wv, Wu, u_pref)
    return np.asarray(lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x)


def qp_cost(
    u: np.ndarray,
    B: np.ndarray,
    nu_d: np.ndarray,
    gamma: float,
    Wv: np.ndarray | None = None,
    Wu: np.ndarray | None = None,
    u_pref: np.ndarray | None = None,
) -> float:
    """The QP methods' cost ``||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2`` (numpy)."""
    A, b = _stack(B, nu_d, gamma, Wv, Wu, u_pref)
    return float(np.sum((A @ u - b) ** 2))


def weighted_pinv(
    B: np.ndarray, Wu: np.ndarray | None = None, rcond: float | None = None
) -> np.ndarray:
    """numpy: ``Wu^-1 pinv(B Wu^-1)``, the minimum-``||Wu u||`` right inverse of ``B``.

    ``rcond`` is numpy's cut-off of small singular values (numpy's default if None).
    """
    m = B.shape[1]
    Wu_m = np.eye(m) if Wu is None else (np.diag(Wu) if np.ndim(Wu) == 1 else np.asarray(Wu))
    Wi = np.linalg.inv(Wu_m)
    BW = B @ Wi
    return np.asarray(Wi @ (np.linalg.pinv(BW) if rcond is None else np.linalg.pinv(BW, rcond)))


def cgi_reference(
    B: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    nu_d: np.ndarray,
    Wu: np.ndarray | None = None,
    u_pref: np.ndarray | None = None,
) -> np.ndarray:
    """numpy: the redistributed pseudo-inverse as the ``cgi`` docstring states it.

    On the free set ``F``: ``u_F = u_pref_F + (B_F)_W^+ (nu_r - B_F u_pref_F)``; the
    actuators outside their bounds are clipped and leave ``F``, and ``nu_r`` is
    ``nu_d`` less what the clipped ones deliver; until ``u_F`` fits or ``F`` is empty.
    """
    m = B.shape[1]
    w = np.ones(m) if Wu is None else np.asarray(Wu, dtype=float)
    up = np.zeros(m) if u_pref is None else np.asarray(u_pref, dtype=float)
    u = np.clip(up, lo, hi)
    free = np.ones(m, dtype=bool)
    while free.any():
        F = np.flatnonzero(free)
        nu_r = nu_d - B[:, ~free] @ u[~free]
        u_F = up[F] + weighted_pinv(B[:, F], w[F], rcond=1e-10) @ (nu_r - B[:, F] @ up[F])
        out = (u_F < lo[F]) | (u_F > hi[F])
        u[F] = np.clip(u_F, lo[F], hi[F])
        if not out.any():
            break
        free[F[out]] = False
    return u


def highs_linf(
    B: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    nu_d: np.ndarray,
    Wv: np.ndarray | None = None,
    Wu: np.ndarray | None = None,
    u_pref: np.ndarray | None = None,
    slack: float = 0.0,
) -> tuple[float, float]:
    """HiGHS: the two stages of ``linf``'s module docstring, ``(E*, t*)``.

    ``E* = min sum_i Wv_i |B u - nu_d|_i`` over the box, then
    ``t* = min max_j Wu_j |u_j - u_pref_j|`` over the box and
    ``sum_i Wv_i |B u - nu_d|_i <= E* + slack``.
    """
    n, m = B.shape
    wv = np.ones(n) if Wv is None else np.asarray(Wv, dtype=float)
    wu = np.ones(m) if Wu is None else np.asarray(Wu, dtype=float)
    up = np.zeros(m) if u_pref is None else np.asarray(u_pref, dtype=float)
    e_star = highs_l1(B, lo, hi, nu_d, wv)
    # variables u (m), e (n) >= 0, t >= 0
    Z, I_n = np.zeros, np.eye(n)
    A_ub = np.block(
        [
            [B, -I_n, Z((n, 1))],
            [-B, -I_n, Z((n, 1))],
            [Z((1, m)), wv[None, :], Z((1, 1))],
            [np.diag(wu), Z((m, n)), -np.ones((m, 1))],
            [-np.diag(wu), Z((m, n)), -np.ones((m, 1))],
        ]
    )
    b_ub = np.r_[nu_d, -nu_d, e_star + slack, wu * up, -wu * up]
    res = linprog(
        np.r_[np.zeros(m + n), 1.0],
        A_ub=A_ub,
        b_ub=b_ub,
        bounds=[*_box(lo, hi), *[(0.0, None)] * (n + 1)],
        method="highs",
    )
    assert res.status == 0, res.message
    return e_star, float(res.fun)
