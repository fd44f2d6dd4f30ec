"""The ROV's second metric window: VCE and DE over the steady laps of the circle (U-31).

The thesis' Tables 4.10-4.12 drop the first 9 samples (D-10: scores from
0.45 s on).  Whether they also leave out the start-up transient is not said;
the second window scores the same samples (every ``METRIC_INTERVAL``) from the
end of the first lap of the reference circle on, ``t >= 2 pi / |omega|``
(:attr:`allocenvs.envs.rov.ROVEnv.lap_period`, 15.71 s for trajectories 1-3).
The metrics are :class:`~allocenvs.agents.metrics.MetricAccumulator`'s, fed by
the runner's ``on_step`` hook.  The same hook gives the RMS of the ROV's heading
error ``psi_rmse`` (rad) over the scores' own samples (from ``METRIC_START``, or
the run's ``metric_start``): ``tracking_rmse`` is the position's alone, and
Figs. 4.14-4.16 compare the yaw.
"""

from __future__ import annotations

import math

from allocenvs.envs import RobotEnv

from .metrics import MetricAccumulator

__all__ = ["LAP_COLUMNS", "SteadyLaps"]

#: the columns of ``results.csv`` this window fills (NaN for robots without laps)
LAP_COLUMNS = ("vce_max_laps", "vce_mean_laps", "de_max_laps", "de_mean_laps", "psi_rmse")


class SteadyLaps:
    """``on_step`` hook: VCE/DE over the samples from the end of the first lap on.

    For an env with a ``lap_period`` (the ROV) the window opens at that time,
    read after the reset (a random task has its own); for any other env the
    columns are NaN.  ``start`` (s) replaces the lap period; ``metric_start``
    (s) replaces the env's ``METRIC_START`` for ``psi_rmse``.
    """

    def __init__(self, start: float | None = None, metric_start: float | None = None) -> None:
        for name, value in (("start", start), ("metric_start", metric_start)):
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite time >= 0 s or None, got {value!r}")
        self._start = start
        self._metric_start = metric_start
        self._acc: MetricAccumulator | None = None
        self._yaw: MetricAccumulator | None = None
        self._active = True

    def __call__(self, k: int, robot: RobotEnv) -> None:
        if not self._active:
            return
        if self._acc is None:
            start = self._start
            if start is None:
                period = getattr(robot, "lap_period", None)
                if period is None:
                    self._active = False
                    return
                start = float(period)
            self._acc = MetricAccumulator(robot.control_dt, start, robot.METRIC_INTERVAL)
            first = robot.METRIC_START if self._metric_start is None else self._metric_start
            self._yaw = MetricAccumulator(robot.control_dt, first, robot.METRIC_INTERVAL)
        if self._acc.is_sample(k):
            r = robot.last_step
            self._acc.add(r.vce, r.de, r.tracking_error, bool(r.saturated.any()))
        if self._yaw is not None and self._yaw.is_sample(k):
            # the heading error as the tracking error of a second accumulator: its RMS
            self._yaw.add(0.0, 0.0, float(robot.current_info()["psi_error"]), False)

    def columns(self) -> dict[str, float]:
        """:data:`LAP_COLUMNS` and their values (NaN where no sample fell in the window)."""
        if self._acc is None or self._yaw is None:
            return dict.fromkeys(LAP_COLUMNS, math.nan)
        s = self._acc.result()
        out = {f"{key}_laps": s[key] for key in ("vce_max", "vce_mean", "de_max", "de_mean")}
        out["psi_rmse"] = self._yaw.result()["tracking_rmse"]
        return out
