"""Static load allocation among N cooperating agents (Bais et al. 2015; eq. 3.116-3.121).

Distributes a desired object wrench ``h_c`` (the demand ``nu_d``, size ``n``,
usually 6) into per-agent wrenches ``h = [h_1; ...; h_N]`` (the command ``u``,
size ``N n``) through the grasp matrix ``G`` (the effectiveness ``B``):

    min_h  sum_i (1/beta_i) ||h_i||^2   s.t.  G h = h_c,

with shares ``beta_i > 0``, ``sum beta_i = 1``.  The solution is the weighted
pseudo-inverse

    h = W^-1 G^T (G W^-1 G^T)^-1 h_c,    W^-1 = blkdiag(beta_1 I, ..., beta_N I),

which equals the dissertation's closed form (eq. 3.119, implemented separately
as :func:`load_sharing_closed_form`): with the virtual-centre offset
``Delta = sum beta_i r_i`` (I-49: -0.02 m for shares 0.6/0.4, not the
printed 0.2), ``S_i = Delta^ - r_i^`` and ``K = (I + M_Delta)^-1``,

    h_i = beta_i [[I - S_i K Delta^, S_i K], [-K Delta^, K]] h_c.

Table 4.1 writes the cost as ``h^T G(beta) h`` (I-46); the weighted-norm
form above is what eq. 3.119 minimises.  ``G h = h_c`` holds for every demand,
so the loads always sum to the demand; shares are not exact force fractions
when ``Delta != 0`` because the agents' torques absorb the moment
``Delta x f`` (eq. 3.121, :func:`internal_moment`).  The internal wrench of any
``h`` is its projection onto ``ker G`` (eq. 3.93-3.94, :func:`internal_wrench`).

Bounds: as in the dissertation SLA ignores actuator limits; a command outside
``[u_min, u_max]`` (e.g. a payload rating) is clipped and the status is
``"saturated"``.  For load sharing that respects bounds, use a QP allocator
with ``Wu`` built from the shares (see :func:`share_weights`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..core import checks
from ..core.spatial import grasp_matrix, skew
from ._base import Allocator
from ._finish import affine
from ._options import Option
from ._result import NO_EXTRAS, OPTIMAL, FloatArray
from .pseudo_inverse import _pinv_weighted

__all__ = [
    "SLA",
    "grasp_matrix",
    "internal_moment",
    "internal_wrench",
    "load_sharing_closed_form",
    "share_weights",
    "virtual_centre_offset",
]


def _check_shares(shares: ArrayLike, count: int) -> FloatArray:
    beta = checks.real_array("shares", shares)
    if beta.shape != (count,):
        raise ValueError(f"shares has shape {beta.shape}, expected ({count},), one per agent")
    if not np.all(np.isfinite(beta)) or np.any(beta <= 0):
        raise ValueError(f"shares must be finite and positive, got {beta}")
    if abs(beta.sum() - 1.0) > 1e-9:
        raise ValueError(f"shares must sum to 1, got {beta} (sum {beta.sum():.12g})")
    return beta


def share_weights(shares: ArrayLike, agent_dim: int = 6) -> FloatArray:
    """Actuator weight ``Wu`` (diagonal) whose weighted norm is ``sum ||h_i||^2 / beta_i``."""
    beta = np.asarray(shares, dtype=np.float64)
    return np.repeat(1.0 / np.sqrt(beta), agent_dim)


def virtual_centre_offset(r: ArrayLike, shares: ArrayLike) -> FloatArray:
    """``Delta = sum beta_i r_i`` (eq. 3.117)."""
    r = np.asarray(r, dtype=np.float64)
    beta = _check_shares(shares, r.shape[0])
    return beta @ r


def load_sharing_closed_form(h_c: ArrayLike, r: ArrayLike, shares: ArrayLike) -> FloatArray:
    """Per-agent wrenches by the dissertation's closed form, eq. (3.119); shape ``(N, 6)``.

    Kept separate from :class:`SLA` (which uses the weighted pseudo-inverse) so
    that each checks the other.
    """
    r = np.asarray(r, dtype=np.float64)
    beta = _check_shares(shares, r.shape[0])
    h_c = np.asarray(h_c, dtype=np.float64)
    delta = beta @ r
    D = skew(delta)
    I_t = sum(b * skew(ri) @ skew(ri).T for b, ri in zip(beta, r, strict=True))
    M_delta = I_t - D.T @ D
    K = np.linalg.inv(np.eye(3) + M_delta)
    out = np.empty((r.shape[0], 6))
    for i, (b, ri) in enumerate(zip(beta, r, strict=True)):
        S = D - skew(ri)
        top = np.hstack([np.eye(3) - S @ K @ D, S @ K])
        bottom = np.hstack([-K @ D, K])
        out[i] = b * np.vstack([top, bottom]) @ h_c
    return out


def internal_wrench(G: ArrayLike, h: ArrayLike) -> FloatArray:
    """The internal part of ``h``: ``(I - G^+ G) h``, its projection onto ``ker G`` (eq. 3.94)."""
    G = np.asarray(G, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    return h - np.linalg.pinv(G) @ (G @ h)


def internal_moment(r: ArrayLike, shares: ArrayLike, f_d: ArrayLike) -> FloatArray:
    """``Delta x f_d`` (eq. 3.121): the moment left if agent i carried only ``beta_i f_d``."""
    return np.cross(virtual_centre_offset(r, shares), np.asarray(f_d, dtype=np.float64))


def _check_agent_dim(alloc: Any, name: str, value: Any) -> int:
    k = alloc.n if value is None else checks.count(name, value)
    if alloc.m % k:
        raise ValueError(
            f"sla shares the load among agents of agent_dim columns each (one block of B's "
            f"columns per agent): B has {alloc.m} columns, not a multiple of agent_dim = {k}"
        )
    return k


def _check_share_option(alloc: Any, _name: str, value: Any) -> FloatArray:
    count = alloc.m // alloc.agent_dim
    return np.full(count, 1.0 / count) if value is None else _check_shares(value, count)


class SLA(Allocator):
    """Static load allocation; see the module docstring.

    Parameters
    ----------
    B : array_like, shape (n, N n)
        Grasp matrix ``G`` (see :func:`grasp_matrix`).
    u_min, u_max
        Per-agent wrench bounds (infinite allowed); the answer is clipped.
    shares : sequence of float, optional
        ``beta_i`` per agent, positive, summing to 1; default equal shares.
    agent_dim : int, optional
        Size of one agent's wrench; default ``n`` (6 for spatial wrenches).
    """

    name: ClassVar[str] = "sla"
    requires_finite_bounds: ClassVar[bool] = False
    # agent_dim first: the number of shares depends on it
    agent_dim = Option(None, _check_agent_dim, "Size of one agent's wrench; default n.", "int")
    shares = Option(
        None, _check_share_option, "Shares beta_i, positive, summing to 1.", "ArrayLike"
    )

    def _setup(self) -> None:
        # the weighted pseudo-inverse W^-1 G^T (G W^-1 G^T)^-1 with W^-1 = blkdiag(beta_i I)
        self._Wu_inv = np.diag(1.0 / share_weights(self.shares, self.agent_dim))
        self._on_update(True, False)

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        if B_changed:
            self.P = _pinv_weighted(self.B, self._Wu_inv, 1e-10)
            self._zero_offset = np.zeros(self.m)

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        return affine(self.P, nu_d, self._zero_offset), OPTIMAL, 0, NO_EXTRAS

    def internal_wrench(self, h: ArrayLike) -> FloatArray:
        """Internal part of the agents' wrenches ``h`` for the current ``B``."""
        return internal_wrench(self.B, h)
