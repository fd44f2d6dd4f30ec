"""Actuator faults: a stuck or dead actuator, or a loss of effectiveness, from a given time.

Given at reset, for any env and any allocator::

    env.reset(options={"faults": [
        {"actuator": 1, "time": 5.0, "u_min": 0.0, "u_max": 0.0},   # dead from t = 5 s
        {"actuator": 2, "time": 0.0, "effectiveness": 0.5},          # half its thrust
    ], "faults_known": True})

A fault is active from its ``time`` (s after reset) to the end of the episode.
Its ``u_min``/``u_max`` replace the actuator's limits in the plant (equal
values: stuck at that command; a dead thruster or rotor is stuck at 0); they
must lie within the nominal limits.  ``effectiveness`` scales what the
actuator delivers, i.e. its column of ``B``: the plant receives
``effectiveness * u`` (for the quadrotor, ``Omega^2`` is scaled, so thrust and
drag torque scale together).  Several faults on one actuator combine (the
narrowest limits, the product of the scales).

With ``faults_known=True`` (default) the allocator is told when a fault
starts, through ``update(B=B diag(effectiveness), u_min=..., u_max=...)``, as
a fault-tolerant flight stack with fault detection would be; with ``False`` it
keeps allocating for the healthy plant, which measures what not knowing costs.
``info["faults"]`` lists the faults active at each step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Fault", "FaultSchedule"]

FloatArray = NDArray[np.float64]

_KEYS = ("actuator", "time", "u_min", "u_max", "effectiveness")


@dataclass(frozen=True)
class Fault:
    """One actuator fault (module docstring)."""

    actuator: int
    time: float = 0.0
    u_min: float | None = None
    u_max: float | None = None
    effectiveness: float = 1.0

    def as_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in _KEYS}


def _number(what: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{what} must be a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return out


class FaultSchedule:
    """The faults of one episode, checked against the actuators' nominal limits."""

    def __init__(self, faults: Sequence[Fault], known: bool) -> None:
        self.faults = tuple(sorted(faults, key=lambda f: f.time))
        self.known = bool(known)
        self.scaled = any(f.effectiveness != 1.0 for f in self.faults)
        self._applied_upto = -1  # index of the last fault already applied
        self.known_gain: FloatArray = np.ones(0)
        self.known_scaled = False

    @classmethod
    def empty(cls) -> FaultSchedule:
        return cls((), True)

    @classmethod
    def parse(
        cls, spec: Any, u_min: FloatArray, u_max: FloatArray, known: Any = True
    ) -> FaultSchedule:
        """Faults from the reset option (a list of dicts or :class:`Fault`), checked.

        Every fault is checked here, against the nominal limits ``u_min``,
        ``u_max``, so that a bad one is an error at reset, never mid-episode.
        """
        n_actuators = u_min.shape[0]
        if not isinstance(known, bool | np.bool_):
            raise TypeError(f"faults_known must be True or False, got {known!r}")
        if spec is None:
            return cls((), bool(known))
        if isinstance(spec, dict | Fault):
            spec = [spec]
        if not isinstance(spec, list | tuple):
            raise TypeError(f"faults must be a list of fault dicts, got {type(spec).__name__}")
        out = []
        for i, item in enumerate(spec):
            where = f"faults[{i}]"
            if isinstance(item, Fault):
                item = item.as_dict()
            if not isinstance(item, dict):
                raise TypeError(f"{where} must be a dict with keys {list(_KEYS)}, got {item!r}")
            unknown = sorted(set(item) - set(_KEYS))
            if unknown:
                raise TypeError(f"{where} has unknown keys {unknown}; it takes {list(_KEYS)}")
            if "actuator" not in item:
                raise ValueError(f"{where} needs an 'actuator' index")
            j = item["actuator"]
            if (
                isinstance(j, bool)
                or not isinstance(j, int | np.integer)
                or not (0 <= j < n_actuators)
            ):
                raise ValueError(
                    f"{where}['actuator'] must be an index in [0, {n_actuators}), got {j!r}"
                )
            t = _number(f"{where}['time']", item.get("time", 0.0))
            if t < 0:
                raise ValueError(f"{where}['time'] must be >= 0 s, got {t}")
            lo = item.get("u_min")
            hi = item.get("u_max")
            lo = None if lo is None else _number(f"{where}['u_min']", lo)
            hi = None if hi is None else _number(f"{where}['u_max']", hi)
            eff = _number(f"{where}['effectiveness']", item.get("effectiveness", 1.0))
            if not 0.0 <= eff <= 1.0:
                raise ValueError(f"{where}['effectiveness'] must be in [0, 1], got {eff}")
            if lo is not None and hi is not None and lo > hi:
                raise ValueError(f"{where} has u_min {lo} > u_max {hi}")
            for name, value in (("u_min", lo), ("u_max", hi)):
                if value is not None and not (u_min[j] <= value <= u_max[j]):
                    raise ValueError(
                        f"{where}['{name}'] = {value} is outside actuator {j}'s nominal "
                        f"limits [{u_min[j]:g}, {u_max[j]:g}]"
                    )
            out.append(Fault(int(j), t, lo, hi, eff))
        schedule = cls(out, bool(known))
        schedule.limits(math.inf, u_min, u_max)  # all faults together must leave a command
        return schedule

    def __bool__(self) -> bool:
        return bool(self.faults)

    def pending(self, t: float) -> bool:
        """A fault starts at or before ``t`` that has not been applied yet."""
        nxt = self._applied_upto + 1
        return nxt < len(self.faults) and self.faults[nxt].time <= t + 1e-12

    def mark_applied(self, t: float) -> None:
        while self.pending(t):
            self._applied_upto += 1

    def limits(
        self, t: float, u_min: FloatArray, u_max: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Plant limits and effectiveness at time ``t``; checks the limits against the nominal."""
        lo, hi, gain = u_min.copy(), u_max.copy(), np.ones(u_min.shape[0])
        for f in self.faults:
            if f.time > t + 1e-12:
                break
            j = f.actuator
            if f.u_min is not None:
                lo[j] = max(lo[j], f.u_min)
            if f.u_max is not None:
                hi[j] = min(hi[j], f.u_max)
            if lo[j] > hi[j]:
                raise ValueError(
                    f"faults on actuator {j} leave no command: u_min {lo[j]} > u_max {hi[j]}"
                )
            gain[j] *= f.effectiveness
        return lo, hi, gain

    def apply(
        self, t: float, u_min: FloatArray, u_max: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """:meth:`limits` at ``t``, remembered as applied (and as known to the allocator)."""
        lo, hi, gain = self.limits(t, u_min, u_max)
        self.mark_applied(t)
        if self.known:
            self.known_gain = gain.copy()
            self.known_scaled = bool(np.any(gain != 1.0))
        return lo, hi, gain

    def active(self, t: float) -> list[dict[str, Any]]:
        """The faults active at ``t``, as dicts (for ``info["faults"]``)."""
        return [f.as_dict() for f in self.faults if f.time <= t + 1e-12]
