"""The second-order reference model of the dissertation (eq. 3.41-3.43; SPEC §1.4).

Each degree of freedom filters its reference ``r = chi_r(t)`` through

    H(s) = k1 k2 / (s^2 + (k1 + k2) s + k1 k2)          (poles -k1, -k2)

in the observable canonical realisation ``x = [x1, x2]``:

    x1' = -(k1 + k2) x1 + x2,        x2' = -k1 k2 x1 + k1 k2 r,
    chi_d = x1,   chi_d' = x1',   chi_d'' = -(k1 + k2) chi_d' + k1 k2 (r - x1).

Discretisation (SPEC §1.4 [D]): the outputs are read at the start of a step
with the current ``r``; the state then advances by the exact zero-order-hold
transition over ``dt`` (matrix exponential, computed once).  The state starts
at ``x1 = chi(0)``, ``x2 = (k1 + k2) chi(0)``, so ``chi_d(0) = chi(0)`` and
``chi_d'(0) = 0``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

FloatArray = NDArray[np.float64]

__all__ = ["ReferenceModel"]


class ReferenceModel:
    """Independent second-order filters for ``k`` degrees of freedom.

    Parameters
    ----------
    k1, k2 : array_like, shape (k,) or scalar
        Pole magnitudes per degree of freedom (positive).
    dt : float
        Step of :meth:`advance`, s.
    """

    def __init__(self, k1: ArrayLike, k2: ArrayLike, dt: float) -> None:
        k1a = np.atleast_1d(np.asarray(k1, dtype=np.float64))
        k2a = np.atleast_1d(np.asarray(k2, dtype=np.float64))
        k1a, k2a = np.broadcast_arrays(k1a, k2a)
        if np.any(k1a <= 0) or np.any(k2a <= 0) or not np.all(np.isfinite(k1a + k2a)):
            raise ValueError(f"k1 and k2 must be positive and finite, got {k1a} and {k2a}")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number, got {dt!r}")
        self.k1, self.k2, self.dt = k1a.copy(), k2a.copy(), float(dt)
        self.size = k1a.shape[0]
        self._sum = k1a + k2a
        self._prod = k1a * k2a
        # exact ZOH discretisation per DoF: [x; r] augmented system
        self._Phi = np.empty((self.size, 2, 2))
        self._Gam = np.empty((self.size, 2))
        for i in range(self.size):
            A = np.array(
                [[-self._sum[i], 1.0, 0.0], [-self._prod[i], 0.0, self._prod[i]], [0, 0, 0]]
            )
            E = expm(A * self.dt)
            self._Phi[i] = E[:2, :2]
            self._Gam[i] = E[:2, 2]
        self.x = np.zeros((self.size, 2))

    def reset(self, chi0: ArrayLike = 0.0) -> None:
        """Start at rest at ``chi0`` (scalar or one value per DoF)."""
        c = np.broadcast_to(np.asarray(chi0, dtype=np.float64), (self.size,))
        self.x = np.stack([c, self._sum * c], axis=1)

    def outputs(self, r: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(chi_d, chi_d', chi_d'')`` now, for the current reference ``r``."""
        r = np.broadcast_to(np.asarray(r, dtype=np.float64), (self.size,))
        x1, x2 = self.x[:, 0], self.x[:, 1]
        d1 = -self._sum * x1 + x2
        d2 = -self._sum * d1 + self._prod * (r - x1)
        return x1.copy(), d1, d2

    def advance(self, r: ArrayLike) -> None:
        """Advance one step ``dt`` with ``r`` held."""
        r = np.broadcast_to(np.asarray(r, dtype=np.float64), (self.size,))
        self.x = np.einsum("kij,kj->ki", self._Phi, self.x) + self._Gam * r[:, None]
