"""The second-order reference model of the dissertation (eq. 3.41-3.43), the one implementation.

Each degree of freedom filters its reference ``r = chi_r(t)`` through

    H(s) = k1 k2 / (s^2 + (k1 + k2) s + k1 k2)          (poles -k1, -k2)

in the observable canonical realisation ``x = [x1, x2]``:

    x1' = -(k1 + k2) x1 + x2,        x2' = -k1 k2 x1 + k1 k2 r,
    chi_d = x1,   chi_d' = x1',   chi_d'' = -(k1 + k2) chi_d' + k1 k2 (r - x1).

Discretisation (docs/departures.md, U-08): the outputs are read at the start
of a step with the current ``r``; the state then advances by the exact
zero-order-hold transition over ``dt`` (the matrix exponential, computed once
per distinct ``(k1, k2, dt)`` and cached: a reset to the same task, or DoFs that
share their poles, reuse it).
The state starts at rest at ``chi(0)``: ``x1 = chi(0)``,
``x2 = (k1 + k2) chi(0)``, so ``chi_d(0) = chi(0)`` and ``chi_d'(0) = 0``.

Two ways to use it, one arithmetic: :class:`ReferenceModel` steps the filters
with an input known only as it comes (a controller's own attitude commands),
:class:`ReferenceTable` computes the outputs for a reference known in advance
(an env's task), so that an env step reads one row; it computes them lazily,
in chunks as the episode reaches them (a reset computes the first 16 rows
only), with rows bit-identical to those of a table computed in one go.

The module also holds the harmonic task of the two-arm env: :func:`harmonic`,
``centre + amp cos(omega t + phase)`` per axis with its derivatives, and the
dissertation's trajectories of eq. (4.16) (:data:`OMEGA_N`,
:func:`thesis_trajectory`, :func:`trajectory_416`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm

from ..core.checks import positive
from ..core.jit import njit_cached

FloatArray = NDArray[np.float64]

__all__ = [
    "OMEGA_N",
    "ReferenceModel",
    "ReferenceTable",
    "harmonic",
    "thesis_trajectory",
    "trajectory_416",
    "zoh_transition",
]


@lru_cache(maxsize=1024)
def _zoh_pair(k1: float, k2: float, dt: float) -> tuple[FloatArray, FloatArray]:
    """``(Phi, Gam)`` of one DoF, ``expm`` of the augmented matrix (read-only, cached)."""
    s, p = k1 + k2, k1 * k2
    E = expm(np.array([[-s, 1.0, 0.0], [-p, 0.0, p], [0.0, 0.0, 0.0]]) * dt)
    phi, gam = E[:2, :2].copy(), E[:2, 2].copy()
    phi.flags.writeable = gam.flags.writeable = False
    return phi, gam


def zoh_transition(k1: FloatArray, k2: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact ZOH transition ``(Phi, Gam)``, shapes ``(d, 2, 2)`` and ``(d, 2)``, per DoF.

    ``scipy.linalg.expm`` of the augmented matrix ``[[A, b], [0, 0]] dt``, once per
    distinct ``(k1, k2, dt)``: the answers are cached (the last 1024), so an env
    that resets to the same task, or whose DoFs share their poles, computes it
    once; the numbers are those of the call itself, to the last bit.
    """
    d = k1.shape[0]
    phi = np.empty((d, 2, 2))
    gam = np.empty((d, 2))
    h = float(dt)
    for i in range(d):
        phi[i], gam[i] = _zoh_pair(float(k1[i]), float(k2[i]), h)
    return phi, gam


@njit_cached
def filter_outputs(
    x: np.ndarray, r: np.ndarray, ksum: np.ndarray, kprod: np.ndarray, out: np.ndarray
) -> None:
    """``out[:3d] = [chi_d, chi_d', chi_d'']`` for state ``x`` (d, 2) and input ``r`` (d,)."""
    d = x.shape[0]
    for i in range(d):
        x1 = x[i, 0]
        d1 = -ksum[i] * x1 + x[i, 1]
        out[i] = x1
        out[d + i] = d1
        out[2 * d + i] = -ksum[i] * d1 + kprod[i] * (r[i] - x1)


@njit_cached
def filter_advance(x: np.ndarray, phi: np.ndarray, gam: np.ndarray, r: np.ndarray) -> None:
    """``x <- Phi x + Gam r`` per DoF, in place (``r`` held over the step)."""
    for i in range(x.shape[0]):
        a, b = x[i, 0], x[i, 1]
        x[i, 0] = phi[i, 0, 0] * a + phi[i, 0, 1] * b + gam[i, 0] * r[i]
        x[i, 1] = phi[i, 1, 0] * a + phi[i, 1, 1] * b + gam[i, 1] * r[i]


@njit_cached
def filter_step(
    x: np.ndarray,
    r: np.ndarray,
    phi: np.ndarray,
    gam: np.ndarray,
    ksum: np.ndarray,
    kprod: np.ndarray,
    out: np.ndarray,
) -> None:
    """:func:`filter_outputs` then :func:`filter_advance` (one step), in one compiled call."""
    filter_outputs(x, r, ksum, kprod, out)
    filter_advance(x, phi, gam, r)


@njit_cached
def filter_sequence(
    phi: np.ndarray,
    gam: np.ndarray,
    ksum: np.ndarray,
    kprod: np.ndarray,
    r: np.ndarray,
    x: np.ndarray,
    out: np.ndarray,
) -> None:
    """Rows ``out[j] = outputs(r[j])`` then ``advance(r[j])``, for ``j`` over ``r`` (N, d)."""
    for j in range(r.shape[0]):
        filter_outputs(x, r[j], ksum, kprod, out[j])
        filter_advance(x, phi, gam, r[j])


def _poles(k1: ArrayLike, k2: ArrayLike) -> tuple[FloatArray, FloatArray]:
    k1a = np.atleast_1d(np.asarray(k1, dtype=np.float64))
    k2a = np.atleast_1d(np.asarray(k2, dtype=np.float64))
    k1a, k2a = np.broadcast_arrays(k1a, k2a)
    if np.any(k1a <= 0) or np.any(k2a <= 0) or not np.all(np.isfinite(k1a + k2a)):
        raise ValueError(f"k1 and k2 must be positive and finite, got {k1a} and {k2a}")
    return np.ascontiguousarray(k1a, dtype=np.float64), np.ascontiguousarray(k2a, np.float64)


class ReferenceModel:
    """Independent second-order filters for ``d`` degrees of freedom, stepped one input at a time.

    Parameters
    ----------
    k1, k2 : array_like, shape (d,) or scalar
        Pole magnitudes per degree of freedom (positive).
    dt : float
        Step of :meth:`advance`, s.
    """

    def __init__(self, k1: ArrayLike, k2: ArrayLike, dt: float) -> None:
        self.k1, self.k2 = _poles(k1, k2)
        self.dt = positive("dt", dt)
        self.size = self.k1.shape[0]
        self._ksum = self.k1 + self.k2
        self._kprod = self.k1 * self.k2
        self._phi, self._gam = zoh_transition(self.k1, self.k2, self.dt)
        self.x = np.zeros((self.size, 2))
        self._out = np.empty(3 * self.size)

    def reset(self, chi0: ArrayLike = 0.0) -> None:
        """Start at rest at ``chi0`` (scalar or one value per DoF)."""
        c = np.broadcast_to(np.asarray(chi0, dtype=np.float64), (self.size,))
        self.x = np.ascontiguousarray(np.stack([c, self._ksum * c], axis=1))

    def outputs(self, r: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(chi_d, chi_d', chi_d'')`` now, for the current reference ``r``."""
        rr = np.ascontiguousarray(np.broadcast_to(np.asarray(r, np.float64), (self.size,)))
        filter_outputs(self.x, rr, self._ksum, self._kprod, self._out)
        d = self.size
        return self._out[:d].copy(), self._out[d : 2 * d].copy(), self._out[2 * d :].copy()

    def step(self, r: FloatArray) -> FloatArray:
        """:meth:`outputs` then :meth:`advance` for a float64 ``r`` of shape ``(d,)``: the
        outputs ``[chi_d, chi_d', chi_d'']`` (3 d,) in a buffer the next call reuses."""
        filter_step(self.x, r, self._phi, self._gam, self._ksum, self._kprod, self._out)
        return self._out

    def advance(self, r: ArrayLike) -> None:
        """Advance one step ``dt`` with ``r`` held."""
        rr = np.ascontiguousarray(np.broadcast_to(np.asarray(r, np.float64), (self.size,)))
        filter_advance(self.x, self._phi, self._gam, rr)


class ReferenceTable:
    """The filtered reference of a task known in advance, one row per control step.

    Row ``k`` is ``[chi_d (d), chi_d' (d), chi_d'' (d)]`` at ``t = k dt``, exactly
    what :class:`ReferenceModel` gives when stepped with ``outputs(r(t_k))``
    then ``advance(r(t_k))`` from rest at ``chi0``.

    The rows are computed lazily, in chunks as the episode reaches them:
    building the table (an env's reset) computes the first ``chunk`` rows
    only, and a step that reads past the rows computed so far computes the
    next chunk, each twice the one before up to ``max_chunk`` rows (a reset
    stays cheap, and a long episode extends the table a few times only).  The
    filter is sequential, its state carrying over from one chunk to the next,
    and ``raw`` is evaluated elementwise in time, so the rows do not depend on
    the chunks: they are bit-identical to a table computed in one go.  Rows
    are read-only views of one buffer, sized for ``size_hint`` rows and
    doubled when a step reads past it.

    Parameters
    ----------
    raw : callable
        ``raw(t)`` for an array of times (N,) returns the references (N, d);
        row ``j`` must depend on ``t[j]`` alone (the rows then do not depend
        on how they are chunked).
    k1, k2 : array_like
        Poles per DoF.
    dt : float
        Control period, s.
    chi0 : array_like
        Initial filter output (at rest).
    chunk : int
        Rows of the first chunk (the reset's).
    max_chunk : int
        Rows of a chunk at most (at least ``chunk``).
    size_hint : int
        Rows the buffer holds before it must grow (an env gives its episode's
        ``n_steps + 1``); nothing is computed for them until they are read.
    """

    def __init__(
        self,
        raw: Callable[[FloatArray], FloatArray],
        k1: ArrayLike,
        k2: ArrayLike,
        dt: float,
        chi0: ArrayLike = 0.0,
        chunk: int = 16,
        max_chunk: int = 1024,
        size_hint: int = 0,
    ) -> None:
        model = ReferenceModel(k1, k2, dt)
        model.reset(chi0)
        self._model = model
        self._raw = raw
        self._chunk = max(1, int(chunk))  # the next chunk's rows
        self._max_chunk = max(self._chunk, int(max_chunk))
        self.size = model.size
        self._buf = np.empty((max(self._chunk, int(size_hint)), 3 * self.size))
        self._view = self._readonly(self._buf)
        self._n = 0  # rows computed so far
        self._extend()

    @staticmethod
    def _readonly(buf: FloatArray) -> FloatArray:
        view = buf.view()
        view.flags.writeable = False
        return view

    def _extend(self, rows: int = 0) -> None:
        """Compute the next chunk, of at least ``rows`` rows."""
        m = self._model
        n = max(self._chunk, rows)
        start, stop = self._n, self._n + n
        if stop > self._buf.shape[0]:  # past the hint: double the buffer
            buf = np.empty((max(stop, 2 * self._buf.shape[0]), 3 * self.size))
            buf[:start] = self._buf[:start]
            self._buf, self._view = buf, self._readonly(buf)
        t = (start + np.arange(n, dtype=np.float64)) * m.dt
        r = np.ascontiguousarray(self._raw(t), dtype=np.float64)
        filter_sequence(m._phi, m._gam, m._ksum, m._kprod, r, m.x, self._buf[start:stop])
        self._n = stop
        self._chunk = min(2 * self._chunk, self._max_chunk)

    def row(self, k: int) -> FloatArray:
        """Row ``k`` (a read-only view)."""
        while k >= self._n:
            self._extend()
        return self._view[k]

    def rows(self, n: int) -> FloatArray:
        """The first ``n`` rows (a read-only view; those not computed yet in one chunk)."""
        if n > self._n:
            self._extend(n - self._n)
        return self._view[:n]


# ---------------------------------------------------------------------------
# Harmonic trajectories: the object task of the two-arm env (eq. 4.16)
# ---------------------------------------------------------------------------

#: omega_n of trajectories 1, 2, 3 of eq. (4.16), rad/s
OMEGA_N = {1: 2.0 * math.pi / 5.0, 2: 2.0 * math.pi / 4.0, 3: 2.0 * math.pi / 3.0}


def harmonic(
    t: float, centre: FloatArray, amp: FloatArray, omega: FloatArray, phase: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``centre + amp cos(omega t + phase)`` per axis and its first two derivatives."""
    arg = omega * t + phase
    c, s = np.cos(arg), np.sin(arg)
    return centre + amp * c, -amp * omega * s, -amp * omega**2 * c


def thesis_trajectory(omega_n: float) -> dict[str, FloatArray]:
    """The keyword arguments of :func:`harmonic` for eq. (4.16) at ``omega_n``."""
    return {
        "centre": np.array([0.0, -0.1, 0.4]),
        "amp": np.array([0.0, 0.3, 0.2]),
        "omega": np.full(3, omega_n),
        "phase": np.array([0.0, math.pi / 6, math.pi / 8]),
    }


def trajectory_416(t: float, omega_n: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Desired object position, velocity, acceleration of eq. (4.16) at time ``t``.

    ``p_d = [0, 0.3 cos(w t + pi/6) - 0.1, 0.4 + 0.2 cos(w t + pi/8)]``, with its
    analytic derivatives; ``R_d = I`` and ``omega_d = 0`` (U-24).
    """
    return harmonic(t, **thesis_trajectory(omega_n))
