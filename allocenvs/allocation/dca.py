"""Direct control allocation in its linear-programming form (Durham 1993; Bodson 2002; I-07).

Finds the largest scale ``a`` of the demand that the actuators can produce,

    max_{a, u}  a
    s.t.  B u = a nu_d,   0 <= a <= a_max,   u_min <= u <= u_max,

and returns ``u / a`` when ``a > 1`` (the demand is attainable and met
exactly), otherwise ``u`` (the demand is scaled onto the boundary of the
attainable set, keeping its direction).  ``u / a`` stays in the box only if 0
does; when it does not (an actuator failed away from 0, or ``u_min > 0``) a
second LP bounds the scale to ``a <= 1`` instead, and if the attainable
scales all exceed 1 a third takes the smallest of them.  This replaces eq. (2.41), whose scale
``||nu_d|| / ||nu||`` is inverted (I-07), by the LP of QCAT's
``dir_alloc``; ``a_max = 1e4`` as there.

When no positive scale is attainable (for rotors with ``u_min = 0`` any demand
whose inverse has a negative component) the answer is ``u = 0`` as in the
dissertation (projected into the box if 0 lies outside it) with status
``"no_scale"``; its direction error is 1.  ``nu_d = 0`` gives ``u = 0``.

Actuators with collapsed bounds (failed, held at a value) are constants: the
LP is ``B_free u_free - a nu_d = -B_fixed u_fixed``, and a zero demand asks the
free actuators to cancel the held ones (``u = 0`` as before when nothing is
held away from 0).  The LP is solved by the two-phase bounded simplex method of
:mod:`allocenvs.allocation._simplex`, with actuators scaled by
``max(|u_min|, |u_max|)``, the rows of ``B`` by their largest entry after
that, and the demand by its norm.  For an overactuated
``B`` the ``u`` that achieves the optimal scale is not unique; the method
returns the vertex it reaches, deterministically (no secondary objective, as
in the dissertation).  The optimal scale of each call travels on its result,
``result.extras["scale"]`` (``a`` for the demand as given; ``nan`` when the LP
did not finish).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from . import _simplex
from ._base import Allocator
from ._finish import scaled_norm
from ._lp_common import column_scale, row_scale, split_fixed, status_name
from ._options import count_option, positive_option
from ._result import FAILED, NO_SCALE, OPTIMAL, FloatArray

__all__ = ["DCA"]

_ZERO = 1e-12


class DCA(Allocator):
    """Direct (direction-preserving) allocation; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; bounds must be finite.
    a_max : float
        Upper bound on the scale ``a`` (QCAT: ``1e4``).
    max_iter : int
        Simplex iteration limit (both phases).

    Extras
    ------
    scale : float
        The optimal scale ``a`` of the call (``B u = a nu_d`` before ``u / a``).
    """

    name: ClassVar[str] = "dca"
    a_max = positive_option(1e4, "Upper bound on the scale a (QCAT: 1e4).")
    # The scale LP carries the demand in its basis: on near-parallel actuators
    # (cond(B) ~ 1e10) its B u = a nu_d holds to ~2e-8 of the range, not to rounding.
    attain_rtol: ClassVar[float] = 1e-7
    max_iter = count_option(500, "Simplex iteration limit (both phases).")

    def _setup(self) -> None:
        self._free, self._nu_fix = split_fixed(self.B, self.u_min, self.u_max)
        m = self._free.size
        lo, hi = self.u_min[self._free], self.u_max[self._free]
        self._s = column_scale(lo, hi)
        self._A = np.zeros((self.n, m + 1))
        BS = self.B[:, self._free] * self._s
        self._rho = row_scale(BS)  # B u = a nu_d row by row over rho: same solutions
        self._A[:, :m] = BS / self._rho[:, None]
        self._lo = np.concatenate([lo / self._s, [0.0]])
        self._hi = np.concatenate([hi / self._s, [0.0]])
        self._c = np.zeros(m + 1)
        self._c[m] = -1.0
        # B_free u_free - a nu_d = -B_fixed u_fixed, row-scaled
        self._b = -self._nu_fix / self._rho
        # u / a stays feasible (and keeps B u = nu_d) only if 0 is in the free box and
        # the held actuators contribute nothing
        self._zero_in_box = bool(np.all(lo <= 0.0) and np.all(hi >= 0.0)) and not np.any(
            self._nu_fix
        )

    def _zero(self) -> FloatArray:
        return np.clip(np.zeros(self.m), self.u_min, self.u_max)

    def _full(self, x: FloatArray) -> FloatArray:
        u = self.u_min.copy()
        u[self._free] = x[: self._free.size] * self._s
        return u

    def _rescale_extras(self, extras: Mapping[str, Any], factor: float) -> Mapping[str, Any]:
        # solved at factor * nu_d: B u = a' factor nu_d, so the scale of nu_d is a' factor
        return {"scale": float(extras["scale"]) * factor}

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        m = self._free.size
        with np.errstate(over="ignore"):
            d = nu_d / self._rho  # in units of the attainable range (rows of B S)
        norm = scaled_norm(d)  # no overflow of the squares
        if not math.isfinite(norm):
            # rows of B whose scales differ by more than floating point spans (1e300):
            # the LP cannot be written down; the safe command, said so
            return self._zero(), FAILED, 0, {"scale": math.nan}
        A, hi = self._A, self._hi
        if norm < _ZERO:  # no direction to keep: the demand is zero on this scale
            if not np.any(self._nu_fix):
                return self._zero(), OPTIMAL, 0, {"scale": 1.0}
            # held actuators push: can the free ones cancel them (B u = 0)?
            A[:, m] = 0.0
            hi[m] = 0.0
            x, code, it = _simplex.lp_with_artificials(
                A, self._b, np.zeros(m + 1), self._lo, hi, self.max_iter
            )
            if code == _simplex.OPTIMAL:
                return self._full(x), OPTIMAL, it, {"scale": 1.0}
            return self._zero(), OPTIMAL, it, {"scale": 1.0}
        # column of the (row-scaled) demand, a' = a ||d||, so that a' is O(|B u|)
        # (the demand's column is scratch space, overwritten by every call)
        A[:, m] = -d / norm
        hi[m] = self.a_max * norm
        x, code, it = _simplex.lp_with_artificials(A, self._b, self._c, self._lo, hi, self.max_iter)
        status = status_name(code)
        a = float(x[m]) / norm
        if code == _simplex.INFEASIBLE or (status == OPTIMAL and a <= _ZERO):
            return self._zero(), NO_SCALE, it, {"scale": 0.0}
        if status != OPTIMAL:
            return self._zero(), status, it, {"scale": math.nan}
        u = self._full(x)
        if a > 1.0:
            if self._zero_in_box:
                u = u / a
            else:
                u, more = self._attain(A, norm)
                it += more
        return u, OPTIMAL, it, {"scale": a}

    def _attain(self, A: FloatArray, norm: float) -> tuple[FloatArray, int]:
        """``u`` with ``B u = a nu_d``, ``a`` as close to 1 as attainable (0 outside the box).

        Then ``u / a`` may leave the box, so the scale is bounded instead: first
        ``a <= 1`` (maximised: the demand itself, if attainable), and if that is
        infeasible (the attainable scales start above 1, e.g. an actuator stuck
        away from 0) the smallest attainable ``a``.  The direction is kept.
        """
        m = self._free.size
        hi, c = self._hi.copy(), self._c.copy()
        hi[m] = norm
        x, code, it = _simplex.lp_with_artificials(A, self._b, c, self._lo, hi, self.max_iter)
        if code == _simplex.INFEASIBLE:
            c[m] = 1.0
            hi[m] = self.a_max * norm
            x, code, more = _simplex.lp_with_artificials(A, self._b, c, self._lo, hi, self.max_iter)
            it += more
        if code != _simplex.OPTIMAL:  # cannot happen for a > 1 attainable; stay safe
            return self._zero(), it
        return self._full(x), it
