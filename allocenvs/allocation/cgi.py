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

from ._base import (
    NO_EXTRAS,
    OPTIMAL,
    Allocator,
    FloatArray,
    positive_option,
    preference_option,
    weight_option,
)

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
        u = np.clip(self.u_pref, self.u_min, self.u_max)
        free = np.ones(self.m, dtype=bool)
        nu_r = nu_d.copy()
        passes = 0
        while free.any():
            passes += 1
            idx = np.flatnonzero(free)
            Bf = self.B[:, idx]
            winv = 1.0 / self.Wu[idx]
            up = self.u_pref[idx]
            uf = up + winv * (np.linalg.pinv(Bf * winv, rcond=self.rcond) @ (nu_r - Bf @ up))
            lo, hi = self.u_min[idx], self.u_max[idx]
            viol = (uf < lo) | (uf > hi)
            u[idx] = np.clip(uf, lo, hi)
            if not viol.any():
                break
            sat = idx[viol]
            nu_r = nu_r - self.B[:, sat] @ u[sat]
            free[sat] = False
        # the heuristic always finishes; whether it met the demand is the base class's call
        return u, OPTIMAL, passes, NO_EXTRAS
