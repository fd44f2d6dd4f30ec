"""Cascaded generalised inverse, or redistributed pseudo-inverse (Bordignon 1996).

A heuristic for the bounded problem that needs only pseudo-inverses:

    F = all actuators;  nu_r = nu_d
    repeat:
        u_F = u_pref_F + (B_F)_W^+ (nu_r - B_F u_pref_F)     (weighted pseudo-inverse on F)
        if u_F is inside its bounds: stop
        clip the violating actuators to their bounds, remove them from F,
        and subtract their contribution from nu_r
    until F is empty

Each pass redistributes the demand that the saturated actuators could not
deliver over the ones that are still free.  It meets more demands than plain
clipping (``none``) and costs at most m pseudo-inverses, but it is not an
optimiser: some attainable demands are missed (Bordignon's thesis shows the
subset it covers), and the direction is not preserved.  ``Wu`` and ``u_pref``
mean what they mean for :mod:`~allocenvs.allocation.pseudo_inverse`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..core.jit import njit_cached
from ._base import Allocator
from ._options import positive_option, preference_option, weight_option
from ._result import NO_EXTRAS, OPTIMAL, FloatArray

__all__ = ["CGI"]


class CGI(Allocator):
    """Redistributed (cascaded) pseudo-inverse; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; infinite bounds are allowed.
    Wu : array_like, optional
        Positive diagonal actuator weights; default ones.
    u_pref : array_like, optional
        Preferred control; default zero.
    rcond : float
        Relative cut-off for small singular values.
    """

    name: ClassVar[str] = "cgi"
    Wu = weight_option("m", "Positive diagonal actuator weights.", diagonal=True)
    u_pref = preference_option()
    rcond = positive_option(1e-10, "Relative cut-off for small singular values.")
    requires_finite_bounds: ClassVar[bool] = False

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        u, passes = cgi_passes(self.B, 1.0 / self.Wu, self.u_pref, self.u_min, self.u_max,
                               nu_d, self.rcond)  # fmt: skip
        # the heuristic always finishes; whether it met the demand is the base class's call
        return u, OPTIMAL, passes, NO_EXTRAS


@njit_cached
def cgi_passes(
    B: np.ndarray,
    winv: np.ndarray,
    u_pref: np.ndarray,
    u_min: np.ndarray,
    u_max: np.ndarray,
    nu_d: np.ndarray,
    rcond: float,
) -> tuple[np.ndarray, int]:
    """The passes of the module docstring, compiled: ``(u, passes)``."""
    n, m = B.shape
    u = np.empty(m)
    for j in range(m):
        u[j] = min(max(u_pref[j], u_min[j]), u_max[j])
    free = np.ones(m, dtype=np.bool_)
    nu_r = nu_d.copy()
    passes = 0
    while True:
        idx = np.flatnonzero(free)
        k = idx.shape[0]
        if k == 0:
            break
        passes += 1
        Bw = np.empty((n, k))
        rhs = nu_r.copy()
        for c in range(k):
            j = idx[c]
            for i in range(n):
                Bw[i, c] = B[i, j] * winv[j]
                rhs[i] -= B[i, j] * u_pref[j]
        step = np.linalg.pinv(Bw, rcond) @ rhs
        violated = False
        for c in range(k):
            j = idx[c]
            v = u_pref[j] + winv[j] * step[c]
            if v < u_min[j] or v > u_max[j]:
                violated = True
                free[j] = False
            u[j] = min(max(v, u_min[j]), u_max[j])
        if not violated:
            break
        nu_r = nu_d.copy()  # what the actuators taken out of the loop still owe
        for j in range(m):
            if not free[j]:
                for i in range(n):
                    nu_r[i] -= B[i, j] * u[j]
    return u, passes
