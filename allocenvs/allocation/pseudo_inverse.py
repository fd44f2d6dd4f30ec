"""Unmanaged saturation: the (weighted) pseudo-inverse, then clipping (eq. 2.6, 2.14-2.16).

Solves the unconstrained problem

    min_u ||Wu (u - u_pref)||^2   s.t.  B u = nu_d

in closed form,

    u = u_pref + Wu^-1 (B Wu^-1)^+ (nu_d - B u_pref),

and then saturates, ``u <- sat(u)``.  With ``Wu = I`` and ``u_pref = 0`` this is
the Moore-Penrose solution ``B^T (B B^T)^-1 nu_d`` of eq. (2.16), and for square
invertible ``B`` it is ``B^-1 nu_d`` (eq. 2.5-2.7).  Eq. (2.15) writes the same
solution with the quadratic weight ``W = Wu^T Wu`` and the offset ``o_f = -u_pref``.
A rank-deficient ``B`` gets the least-squares solution of smallest weighted norm
(singular values below ``rcond`` times the largest are dropped).

Nothing manages the saturation: when the answer leaves the box the clipped
command changes both the magnitude and the direction of ``B u``, and the status
is ``"saturated"`` whenever the clipped command misses the demand.  This is
the dissertation's baseline ``none``; it is registered as ``pinv`` (so that it
cannot be mistaken for an env's ``allocator=None``, the raw plant), with
``none`` kept as an alias.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ._base import Allocator
from ._checks import weight_matrix
from ._finish import affine
from ._options import positive_option, preference_option, weight_option
from ._result import NO_EXTRAS, OPTIMAL, FloatArray

__all__ = ["PseudoInverse", "weighted_pseudo_inverse"]


def weighted_pseudo_inverse(
    B: ArrayLike, Wu: ArrayLike | None = None, rcond: float = 1e-10
) -> FloatArray:
    """``Wu^-1 (B Wu^-1)^+``: the map from a demand to the least-``||Wu u||`` solution."""
    B = np.asarray(B, dtype=np.float64)
    return _pinv_weighted(B, np.linalg.inv(weight_matrix("Wu", Wu, B.shape[1])), rcond)


def _pinv_weighted(B: FloatArray, Wu_inv: np.ndarray, rcond: float) -> FloatArray:
    return np.asarray(Wu_inv @ np.linalg.pinv(B @ Wu_inv, rcond=rcond), dtype=np.float64)


class PseudoInverse(Allocator):
    """``u = sat(u_pref + B_W^+ (nu_d - B u_pref))``; see the module docstring.

    Registered as ``"pinv"``; ``"none"`` (the dissertation's name for
    unmanaged saturation) is an alias of it.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; infinite bounds are allowed.
    Wu : array_like, optional
        Actuator weight (vector = diagonal, or nonsingular matrix); default identity.
    u_pref : array_like, optional
        Preferred control; default zero.
    rcond : float
        Relative cut-off for small singular values of ``B Wu^-1``.
    """

    name: ClassVar[str] = "pinv"
    Wu = weight_option("m", "Actuator weight (vector = diagonal, or nonsingular matrix).")
    u_pref = preference_option()
    rcond = positive_option(1e-10, "Relative cut-off for small singular values.")
    requires_finite_bounds: ClassVar[bool] = False

    def _setup(self) -> None:
        self._Wu_inv = np.linalg.inv(self.Wu)  # Wu is checked once, not on every update(B=...)
        self._factor()

    def _factor(self) -> None:
        self.P = _pinv_weighted(self.B, self._Wu_inv, self.rcond)
        self._offset = self.u_pref - self.P @ (self.B @ self.u_pref)

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        if B_changed:
            self._factor()

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        return affine(self.P, nu_d, self._offset), OPTIMAL, 0, NO_EXTRAS
