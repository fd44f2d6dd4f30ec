"""Per-step measures of one run beyond the episode's scores: oscillation, the arms' forces,
the Roomba's waypoints.

:class:`StepMeasures` is an ``on_step`` hook (:data:`allocenvs.agents.episode.OnStep`)
that sees every control step of a run (not the decimated log of
:class:`~allocenvs.agents.runs.RunLog`) and gives the columns of
:data:`MEASURE_COLUMNS` for ``results.csv`` (NaN where a column does not apply to
the robot) and, for the arms, per-step series for the figures.

The definitions (the samples are the control steps from ``start`` on, the
score's window: the env's ``METRIC_START`` or the run's ``metric_start``):

``u_tv_rate``
    total variation of the applied command per second,
    ``sum_k sum_i abs(u_k,i - u_k-1,i) / reach_i`` over the samples divided by
    their span in s, ``reach_i = max(abs(u_min_i), abs(u_max_i))`` (1/s; every
    robot; :func:`tv_rate`).
``u_tv_rate_late``
    the same over the second half of the samples' span only (the start-up
    transient left out: the steady part of the run).
``waypoints_reached``, ``waypoints_total``
    the waypoints the Roomba passed within ``epsilon`` in the run (the env's
    count, U-02), and how many its list has.
``share_1_mean``
    mean of UR5_1's vertical force share ``f_1,z / (f_1,z + f_2,z)`` of the
    measured contact forces on the box.
``share_1_cmd_mean``
    the same share of the commanded wrenches ``u = h`` (what the allocator asked).
``fz_1_max``, ``fz_2_max``
    the largest vertical force each end effector exerts on the box, N.
``internal_force_max``, ``internal_force_mean``
    the largest ``abs(h_I,x)`` and the mean of ``h_I,x`` (signed: positive
    squeezes the box), the internal force of eq. 3.94 (end effector 1's part of
    ``(I - G^+ G) h_f``), N.
``torque_max_1``, ``torque_max_2``
    the largest ``abs(tau_j)`` over each arm's six joints, N m, sampled at the
    control steps.

The arms' force columns count from :data:`ARM_SETTLE` on (or the window's start
if later): the run starts 10.4 cm off the reference (I-47) and its transient,
about 0.75 s, is the "initial instants" Fig. 4.33 sets aside; it would be every
peak otherwise.  A run shorter than twice that (a quick run) counts from the
window's start.

On the arms the sum ``f_1,z + f_2,z`` is the vertical force the grasps exert on
the box, ``m (a_z + g)`` by Newton's law (the box's only other force is its
weight); at rest it is the weight, 68.7 N, and a share is that load's part.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from allocenvs.envs import RobotEnv
from allocenvs.envs.coop_manipulators import CoopManipulatorsEnv
from allocenvs.envs.diffdrive import DiffDriveEnv

__all__ = ["ARM_SERIES", "MEASURE_COLUMNS", "StepMeasures", "tv_rate"]

#: the columns :meth:`StepMeasures.row` gives, in ``results.csv``'s order
MEASURE_COLUMNS: tuple[str, ...] = (
    "u_tv_rate",
    "u_tv_rate_late",
    "waypoints_reached",
    "waypoints_total",
    "share_1_mean",
    "share_1_cmd_mean",
    "fz_1_max",
    "fz_2_max",
    "internal_force_max",
    "internal_force_mean",
    "torque_max_1",
    "torque_max_2",
)
#: the arms' per-step series :meth:`StepMeasures.arrays` gives (for the figures)
ARM_SERIES: tuple[str, ...] = ("arm_t", "arm_fz", "arm_fz_cmd", "arm_internal", "arm_torque_max")
#: s: the arms' force columns start here (module docstring); the series start at the window
ARM_SETTLE = 1.0


def tv_rate(u: np.ndarray, reach: np.ndarray, dt: float) -> float:
    """Total variation per second of a command sequence, each actuator in units of its reach.

    Parameters
    ----------
    u : array_like, shape (K, m)
        The commands of ``K >= 2`` consecutive steps.
    reach : array_like, shape (m,)
        Positive per-actuator normalisation (``max(|u_min|, |u_max|)``).
    dt : float
        Step length, s (> 0).

    Returns
    -------
    float
        ``sum_k sum_i |u[k, i] - u[k-1, i]| / reach[i] / ((K - 1) dt)``.
    """
    a = np.asarray(u, dtype=np.float64)
    r = np.asarray(reach, dtype=np.float64)
    if a.ndim != 2 or a.shape[0] < 2:
        raise ValueError(f"u must have shape (K >= 2, m), got {a.shape}")
    if r.shape != (a.shape[1],) or not np.all(r > 0):
        raise ValueError(f"reach must be {a.shape[1]} positive numbers, got {r.tolist()}")
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt!r}")
    return float(np.sum(np.abs(np.diff(a, axis=0)) / r) / ((a.shape[0] - 1) * dt))


def _share_mean(fz: np.ndarray) -> float:
    """Mean of ``fz[:, 0] / fz.sum(axis=1)`` over the rows whose sum is not zero (NaN if none)."""
    total = fz.sum(axis=1)
    ok = np.abs(total) > 1e-9
    return float(np.mean(fz[ok, 0] / total[ok])) if ok.any() else math.nan


class StepMeasures:
    """The ``on_step`` hook of :data:`MEASURE_COLUMNS` (module docstring) for ``robot``."""

    def __init__(self, robot: RobotEnv, metric_start: float | None = None) -> None:
        self.robot = robot
        self.start = robot.METRIC_START if metric_start is None else float(metric_start)
        lo, hi = robot.actuator_limits
        reach = np.maximum(np.abs(lo), np.abs(hi))
        self._reach = np.where(reach > 0, reach, 1.0)
        self._dt = robot.control_dt
        self._prev: np.ndarray | None = None
        self._tv: list[float] = []  # per step from the second sample on
        self._arms = isinstance(robot, CoopManipulatorsEnv)
        long_run = float(getattr(robot, "duration", 0.0)) >= 2 * ARM_SETTLE
        self._settle = max(self.start, ARM_SETTLE) if long_run else self.start
        self._t: list[float] = []
        self._fz: list[np.ndarray] = []
        self._fz_cmd: list[np.ndarray] = []
        self._internal: list[float] = []
        self._torque: list[np.ndarray] = []

    def __call__(self, k: int, robot: RobotEnv) -> None:
        t = k * self._dt
        if t < self.start - 1e-9:
            return
        u = robot.last_step.u
        if self._prev is not None:
            self._tv.append(float(np.sum(np.abs(u - self._prev) / self._reach)))
        self._prev = np.array(u, dtype=np.float64)
        if self._arms:
            info = robot.current_info()
            self._t.append(t)
            self._fz.append(np.array(info["contact_wrenches"])[:, 2].copy())
            self._fz_cmd.append(np.array([u[2], u[8]], dtype=np.float64))
            self._internal.append(float(info["internal_wrench"][0]))
            self._torque.append(np.abs(np.asarray(info["joint_torques"])).max(axis=1))

    def row(self) -> dict[str, Any]:
        """The columns of :data:`MEASURE_COLUMNS` (NaN where they do not apply)."""
        out: dict[str, Any] = dict.fromkeys(MEASURE_COLUMNS, math.nan)
        n = len(self._tv)
        if n:
            out["u_tv_rate"] = sum(self._tv) / (n * self._dt)
            late = self._tv[n // 2 :]
            out["u_tv_rate_late"] = sum(late) / (len(late) * self._dt)
        if isinstance(self.robot, DiffDriveEnv):
            out["waypoints_reached"] = int(self.robot.reached)
            out["waypoints_total"] = len(self.robot.waypoints)
        keep = np.array(self._t) >= self._settle - 1e-9
        if keep.any():
            fz = np.array(self._fz)[keep]
            out["share_1_mean"] = _share_mean(fz)
            out["share_1_cmd_mean"] = _share_mean(np.array(self._fz_cmd)[keep])
            out["fz_1_max"], out["fz_2_max"] = (float(x) for x in fz.max(axis=0))
            h = np.array(self._internal)[keep]
            out["internal_force_max"] = float(np.abs(h).max())
            out["internal_force_mean"] = float(h.mean())
            out["torque_max_1"], out["torque_max_2"] = (
                float(x) for x in np.array(self._torque)[keep].max(axis=0)
            )
        return out

    def arrays(self) -> dict[str, np.ndarray]:
        """The arms' per-step series (:data:`ARM_SERIES`; empty for the other robots)."""
        if not self._t:
            return {}
        return {
            "arm_t": np.array(self._t),
            "arm_fz": np.array(self._fz),
            "arm_fz_cmd": np.array(self._fz_cmd),
            "arm_internal": np.array(self._internal),
            "arm_torque_max": np.array(self._torque),
        }
