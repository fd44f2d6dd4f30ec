"""Sequential desaturation with axis priorities, in the manner of PX4's multirotor allocation.

A flight-stack heuristic: allocate everything with the pseudo-inverse, and when
that saturates, give up the least important axes first.  With priority groups
``g_1`` (most important) ... ``g_K`` and ``P`` the pseudo-inverse (the
weighted one of :mod:`~allocenvs.allocation.pseudo_inverse`),

    u = P nu_d                                   (every axis)
    for k = K, K-1, ..., 2 while u saturates:    (least important first)
        d = P[:, g_k] nu_d[g_k]                  (that group's share of u)
        u = u + c d,   c in [-1, 0] the desaturation gain
    if u still saturates and shift_axes is given:
        d = P[:, shift_axes] 1                   (e.g. collective thrust)
        u = u + c d,   c unrestricted            (shift the operating point)

The desaturation gain along ``d`` is that of PX4's
``ControlAllocationSequentialDesaturation``: the gains that bring the most
violated actuators below and above back to their bounds are added (so that a
vector that cannot fix both sides balances them), the step is applied, and a
second half-gain step cleans up what the first left.  Shifting along the
thrust direction is PX4's "airmode": attitude torques are kept at the price of
collective thrust.  Whatever saturation is left is clipped (status
``"saturated"``).  The method is a heuristic: it keeps the axes in the order
given, not an optimum of any cost.

For a quadrotor with ``nu = [T, tau_phi, tau_theta, tau_psi]``,
``priorities=[[1, 2], [0], [3]]`` keeps roll and pitch, then thrust, and gives
up yaw first, as PX4 does, and ``shift_axes=[0]`` is airmode.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

from ._base import Allocator
from ._options import Option, positive_option, preference_option, weight_option
from ._result import NO_EXTRAS, OPTIMAL, FloatArray
from .pseudo_inverse import weighted_pseudo_inverse

__all__ = ["SequentialDesaturation", "desaturation_gain"]


def desaturation_gain(u: FloatArray, d: FloatArray, u_min: FloatArray, u_max: FloatArray) -> float:
    """Gain ``c`` such that ``u + c d`` un-saturates the most violated actuators (PX4's rule)."""
    k_min = 0.0
    k_max = 0.0
    for ui, di, lo, hi in zip(u, d, u_min, u_max, strict=True):
        if abs(di) < 1e-12:
            continue
        if ui < lo:
            k = (lo - ui) / di
            k_min, k_max = min(k_min, k), max(k_max, k)
        if ui > hi:
            k = (hi - ui) / di
            k_min, k_max = min(k_min, k), max(k_max, k)
    return k_min + k_max


def _desaturate(
    u: FloatArray, d: FloatArray, lo: FloatArray, hi: FloatArray, c_lo: float, c_hi: float
) -> FloatArray:
    c = min(max(desaturation_gain(u, d, lo, hi), c_lo), c_hi)
    u = u + c * d
    c2 = min(max(0.5 * desaturation_gain(u, d, lo, hi), c_lo - c), c_hi - c)
    return u + c2 * d


def _axes(name: str, axes: Any, n: int) -> list[int]:
    if isinstance(axes, (str, bytes, Mapping)) or not isinstance(axes, (Sequence, np.ndarray)):
        raise TypeError(f"{name} must be a sequence of axis indices, got {type(axes).__name__}")
    out = []
    for a in axes:
        if isinstance(a, (bool, np.bool_)) or not isinstance(a, (int, np.integer)):
            raise TypeError(f"{name} must hold integer axis indices, got {a!r}")
        if not 0 <= int(a) < n:
            raise ValueError(f"{name} contains axis {int(a)}, expected 0 <= axis < n = {n}")
        out.append(int(a))
    if len(set(out)) != len(out):
        raise ValueError(f"{name} repeats an axis: {out}")
    return out


def _check_priorities(alloc: Any, _name: str, priorities: Any) -> list[list[int]]:
    n = alloc.n
    if priorities is None:
        return [list(range(n))]
    if isinstance(priorities, (str, bytes, Mapping)) or not isinstance(priorities, Sequence):
        raise TypeError(
            f"priorities must be a sequence of axis groups, got {type(priorities).__name__}"
        )
    groups = [_axes("priorities", g, n) for g in priorities]
    flat = [a for g in groups for a in g]
    _axes("priorities", flat, n)
    rest = [a for a in range(n) if a not in flat]
    return [g for g in groups if g] + ([rest] if rest else [])


class SequentialDesaturation(Allocator):
    """Pseudo-inverse with sequential, prioritised desaturation; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`.
    priorities : sequence of sequences of int, optional
        Axis groups, most important first; every axis appears at most once,
        axes left out form a last group.  Default: one group (pure clipping,
        unless ``shift_axes`` is given).
    shift_axes : sequence of int, optional
        Axes along whose pseudo-inverse direction the command may be shifted
        freely (PX4 airmode: ``[0]``, the collective thrust).
    Wu, u_pref : array_like, optional
        As for :class:`~allocenvs.allocation.pseudo_inverse.PseudoInverse`.
    rcond : float
        As for :class:`~allocenvs.allocation.pseudo_inverse.PseudoInverse`.
    """

    name: ClassVar[str] = "sequential"
    priorities = Option(None, _check_priorities, "Axis groups, most important first.",
                        "Sequence[Sequence[int]] | None")  # fmt: skip
    shift_axes = Option(None, lambda a, name, v: _axes(name, [] if v is None else v, a.n),
                        "Axes the command may be shifted along (airmode).",
                        "Sequence[int] | None")  # fmt: skip
    Wu = weight_option("m", "Actuator weight of the pseudo-inverse.")
    u_pref = preference_option()
    rcond = positive_option(1e-10, "Relative cut-off for small singular values.")
    requires_finite_bounds: ClassVar[bool] = False

    def _setup(self) -> None:
        self.P = weighted_pseudo_inverse(self.B, self.Wu, self.rcond)
        self._offset = self.u_pref - self.P @ (self.B @ self.u_pref)

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        if B_changed:
            self._setup()

    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        lo, hi = self.u_min, self.u_max
        u = self.P @ nu_d + self._offset
        steps = 0
        for group in reversed(self.priorities[1:]):
            if np.all((u >= lo) & (u <= hi)):
                break
            u = _desaturate(u, self.P[:, group] @ nu_d[group], lo, hi, -1.0, 0.0)
            steps += 1
        if self.shift_axes and not np.all((u >= lo) & (u <= hi)):
            d = self.P[:, self.shift_axes].sum(axis=1)
            u = _desaturate(u, d, lo, hi, -np.inf, np.inf)
            steps += 1
        return u, OPTIMAL, steps, NO_EXTRAS
