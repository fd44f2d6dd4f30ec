"""The data of :class:`~allocenvs.allocation.osqp_qp.OSQPAllocator`'s QP, in either form.

:mod:`~allocenvs.allocation.osqp_qp`'s module docstring writes the problem
and its two forms (condensed, ``m`` variables; lifted, ``m + n``) and the rule
that picks one; this module builds them from ``B``, the bounds and the
options: which actuators are variables and their scale
(:func:`scaled_variables`), the matrices and vectors of the chosen form
(:func:`qp_data`), and the rows of the box (:func:`bound_rows`).  The sparse
matrices keep their whole pattern, zeros included, so that an ``update(B=...)``
refills their values in place.  Nothing here talks to OSQP.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from ._result import FloatArray

__all__ = [
    "CONDENSED_ERROR_FACTOR",
    "QPData",
    "bound_rows",
    "condensed_error",
    "qp_data",
    "scaled_variables",
]

#: ``auto`` takes the condensed form when its predicted relative cost error is at
#: most this many times ``eps = max(eps_abs, eps_rel)`` (the lifted form's accuracy).
CONDENSED_ERROR_FACTOR = 100.0
_INFTY = 1e30  # OSQP_INFTY: OSQP treats larger bounds as infinite (and rejects l > u)


class QPData(NamedTuple):
    """One form's data, normalised (see :mod:`~allocenvs.allocation.osqp_qp`)."""

    form: str  #: ``"condensed"`` or ``"lifted"``
    P: sp.csc_matrix  #: the upper triangle of the cost's matrix
    q0: FloatArray  #: the linear term for a zero demand
    G: FloatArray  #: demand -> the rows that carry it (``q``, or the equality rows)
    A: sp.csc_matrix  #: the constraint matrix
    rows: int  #: equality rows ahead of the box (0 condensed, ``n`` lifted)
    base: FloatArray  #: the demand rows' offset from the held actuators
    held: FloatArray  #: the values of the held actuators
    rho: float  #: the lifted form's scale of the error variable
    c: float  #: the factor the cost is divided by


def scaled_variables(
    u_min: FloatArray, u_max: FloatArray
) -> tuple[np.ndarray, np.ndarray, FloatArray]:
    """``(free_set, free, s)``: the free actuators (mask, indices) and their range scale."""
    free_set = u_max > u_min
    free = np.flatnonzero(free_set)
    s = np.maximum(np.abs(u_min), np.abs(u_max))[free]
    return free_set, free, np.where(np.isfinite(s) & (s > 0), s, 1.0)


def condensed_error(P_condensed: FloatArray, H: FloatArray, eps: float) -> float:
    """Predicted relative cost error of the condensed form (see the module docstring)."""
    ev = np.linalg.eigvalsh(0.5 * (P_condensed + P_condensed.T))
    hv = np.linalg.eigvalsh(0.5 * (H + H.T))
    lo, top, hmin = float(ev[0]), float(ev[-1]), float(hv[0])
    if not (lo > 0.0 and hmin > 0.0):
        return np.inf
    return eps * eps * (top / lo) * (top / hmin)  # ratios first: no underflow


def qp_data(
    B: FloatArray,
    u_min: FloatArray,
    free_set: np.ndarray,
    free: np.ndarray,
    S: FloatArray,
    Wv: FloatArray,
    Wu: FloatArray,
    u_pref: FloatArray,
    gamma: float,
    eps: float,
    form: str,
) -> QPData:
    """The QP's data for ``B`` in ``form`` (``"auto"``: the form the rule picks).

    ``free_set``, ``free`` and ``S`` are :func:`scaled_variables`' answer;
    ``eps = max(eps_abs, eps_rel)``.  Data that overflow, or that are not
    finite once scaled, are a ``ValueError``.
    """
    n = B.shape[0]
    m = free.size
    fixed = ~free_set
    u_fix = u_min[fixed]
    with np.errstate(over="ignore", invalid="ignore"):  # checked just below
        WuS = Wu[:, free] * S
        H = 2.0 * WuS.T @ WuS
        # the control term's offset: Wu_fixed u_fixed - Wu u_pref
        off = Wu[:, fixed] @ u_fix - Wu @ u_pref
        q_u = 2.0 * WuS.T @ off
        M = Wv @ B[:, free] * S
        Pc = H + 2.0 * gamma * M.T @ M
        nu_fix = B[:, fixed] @ u_fix
    data = (H, q_u, Pc, nu_fix)
    if not all(np.isfinite(x).all() for x in data):
        raise ValueError(
            "OSQP could not set up the problem: the QP's data overflow (max |u_min|, "
            f"|u_max| = {float(np.max(S, initial=0.0)):.3g}, gamma = {gamma:g}); check "
            "that the magnitudes of B, u_min, u_max, Wu and gamma are within floating-point "
            "reason"
        )
    if form == "auto":
        err = condensed_error(Pc, H, eps) if m else 0.0
        form = "condensed" if err <= CONDENSED_ERROR_FACTOR * eps else "lifted"
    rho = float(np.max(np.abs(M), initial=0.0))
    rho = rho if rho > 0.0 else 1.0
    if form == "condensed":
        c = float(np.max(np.diag(Pc), initial=0.0))
        c = c if c > 0.0 else 1.0  # nothing but zeros (B and Wu S underflowed)
        P = _upper(Pc / c, 0)
        q0 = q_u / c
        G = np.ascontiguousarray(-2.0 * gamma * (M.T @ Wv) / c)
        A = sp.identity(m, format="csc")
        rows = 0
        # q = q0 + G (nu_d - nu_fix)
        base = q0 - G @ nu_fix
    else:
        ge = 2.0 * gamma * rho * rho
        c = float(np.max(np.diag(H), initial=0.0))  # the control term O(1)
        c = c if c > 0.0 else 1.0
        P = _upper(H / c, n, ge / c)
        q0 = np.concatenate([q_u, np.zeros(n)]) / c
        G = np.ascontiguousarray(Wv / rho)
        A = _lifted_A(M / rho)
        rows = n
        # equality rows: Wv (nu_d - nu_fix) / rho
        base = -G @ nu_fix
    if not (np.isfinite(P.data).all() and np.isfinite(A.data).all()):
        raise ValueError("OSQP could not set up the problem: its scaled data are not finite")
    return QPData(form, P, q0, G, A, rows, base, u_fix, rho, c)


def bound_rows(
    u_min: FloatArray, u_max: FloatArray, free: np.ndarray, S: FloatArray, rows: int
) -> tuple[FloatArray, FloatArray]:
    """``(l, u)``: ``rows`` zeros (the demand's rows, filled per call), then the scaled box."""
    lo = np.maximum(u_min[free] / S, -_INFTY)
    hi = np.minimum(u_max[free] / S, _INFTY)
    return np.concatenate([np.zeros(rows), lo]), np.concatenate([np.zeros(rows), hi])


def _upper(H: FloatArray, extra: int, diag: float = 0.0) -> sp.csc_matrix:
    """``triu(blkdiag(H, diag I_extra))`` with H's whole upper triangle as its pattern.

    Zeros are kept as entries, so that ``update(B=...)`` can refill the values
    in the same order whatever becomes nonzero.
    """
    m = H.shape[0]
    r_idx, c_idx = np.triu_indices(m)
    r = np.concatenate([r_idx, m + np.arange(extra)])
    k = np.concatenate([c_idx, m + np.arange(extra)])
    v = np.concatenate([H[r_idx, c_idx], np.full(extra, diag)])
    P = sp.csc_matrix((v, (r, k)), shape=(m + extra, m + extra))
    P.sort_indices()
    return P


def _lifted_A(Ms: FloatArray) -> sp.csc_matrix:
    """``[[Ms, -I], [I, 0]]`` with the whole ``Ms`` block, zeros included, as its pattern."""
    n, m = Ms.shape
    rows = np.concatenate([np.repeat(np.arange(n), m), np.arange(n), n + np.arange(m)])
    cols = np.concatenate([np.tile(np.arange(m), n), m + np.arange(n), np.arange(m)])
    vals = np.concatenate([Ms.ravel(), -np.ones(n), np.ones(m)])
    A = sp.csc_matrix((vals, (rows, cols)), shape=(n + m, m + n))
    A.sort_indices()
    return A
