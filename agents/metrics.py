"""The dissertation's scores of one run, computed the same way everywhere.

Per sample ``k`` (the ``k``-th demand, made at ``t_k = k control_dt``):
``VCE_k = ||nu_d,k - B u_k||`` (eq. 2.56) and ``DE_k`` (eq. 2.57, with the zero
cases of U-06).  A run's scores are the maximum and the mean over its samples
(U-07), the RMS of the tracking error, and the fraction of samples with an
actuator at a limit.  Which steps are samples is the env's: every
``METRIC_INTERVAL`` seconds (the ROV's 0.05 s logging interval, D-01; every
control step for the others) from ``METRIC_START`` on (the ROV drops its first
0.45 s, U-07 and D-10).
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["MetricAccumulator", "held_rmse"]


def held_rmse(err2_sum: float, samples: int, held_samples: int, error: float) -> float:
    """RMS of ``samples`` errors whose squares sum to ``err2_sum`` and ``held_samples`` more at
    ``error`` (NaN with no sample at all)."""
    n = samples + held_samples
    if n == 0:
        return math.nan
    return math.sqrt((err2_sum + held_samples * error * error) / n)


class MetricAccumulator:
    """Running max / mean / RMS over the samples of one run (constant memory).

    Parameters
    ----------
    control_dt : float
        The env's control period, s.
    start : float
        Samples count from this time on, s.
    interval : float or None
        Time between samples, s; None: every control step.
    """

    def __init__(self, control_dt: float, start: float = 0.0, interval: float | None = None):
        self.dt = float(control_dt)
        self.every = 1 if interval is None else max(1, round(interval / self.dt))
        self.first = math.ceil(start / self.dt - 1e-9)
        self.n = 0
        self.vce_max = self.de_max = -math.inf
        self.vce_sum = self.de_sum = self.err2_sum = 0.0
        self.saturated = 0

    @classmethod
    def for_env(cls, env: Any) -> MetricAccumulator:
        """The sampling of the env (its ``control_dt``, ``METRIC_START``, ``METRIC_INTERVAL``)."""
        base = env.unwrapped
        return cls(base.control_dt, base.METRIC_START, base.METRIC_INTERVAL)

    def is_sample(self, k: int) -> bool:
        """Whether the ``k``-th demand (0-based) is a sample."""
        return k >= self.first and k % self.every == 0

    def add(self, vce: float, de: float, tracking_error: float, saturated: bool) -> None:
        """One sample's numbers (call it only for the steps :meth:`is_sample` accepts)."""
        self.n += 1
        self.vce_max = max(self.vce_max, vce)
        self.de_max = max(self.de_max, de)
        self.vce_sum += vce
        self.de_sum += de
        self.err2_sum += tracking_error * tracking_error
        self.saturated += bool(saturated)

    def samples_between(self, start: int, stop: int) -> int:
        """How many of the demands ``start .. stop - 1`` are samples (:meth:`is_sample`)."""
        lo = max(start, self.first)
        if stop <= lo:
            return 0
        first = -(-lo // self.every) * self.every  # the first multiple of every from lo on
        return 0 if first >= stop else (stop - 1 - first) // self.every + 1

    def held_rmse(self, held_samples: int, error: float) -> float:
        """The RMS tracking error with ``held_samples`` more samples at ``error``: an episode
        lost before its horizon scored over the whole horizon, its last error held."""
        return held_rmse(self.err2_sum, self.n, held_samples, error)

    def result(self) -> dict[str, float]:
        """``vce_max, vce_mean, de_max, de_mean, tracking_rmse, saturation_rate`` (NaN if empty)."""
        if self.n == 0:
            nan = math.nan
            return {"vce_max": nan, "vce_mean": nan, "de_max": nan, "de_mean": nan,
                    "tracking_rmse": nan, "saturation_rate": nan, "samples": 0}  # fmt: skip
        n = self.n
        return {
            "vce_max": self.vce_max,
            "vce_mean": self.vce_sum / n,
            "de_max": self.de_max,
            "de_mean": self.de_sum / n,
            "tracking_rmse": math.sqrt(self.err2_sum / n),
            "saturation_rate": self.saturated / n,
            "samples": n,
        }
