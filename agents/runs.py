"""One classical-controller run, described by a picklable :class:`RunSpec`, scored and logged.

:func:`run` is what the reproduction grid sends to each worker
(:mod:`agents.executor`): it builds the env and its controller from the spec,
drives the episode through the env's own step (``step_without_info``, the
same transition as ``step``), scores it with
:class:`~agents.metrics.MetricAccumulator` and, if asked, keeps a decimated
log for the figures and the checks: per logged step the demand ``nu_d``, the
command ``u`` the plant applied, its limits then (faults included), the
plant's ``B`` then (``nu = B u``), ``vce``, ``de``, the position and the
reference.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from allocenvs.envs import RobotEnv

from .classical import controller_for
from .metrics import MetricAccumulator

__all__ = ["LOG_INTERVAL", "RunResult", "RunSpec", "robot_name", "run"]

#: seconds between logged samples, per robot (the figures' resolution)
LOG_INTERVAL = {
    "DiffDrive-Alloc-v0": 0.1,
    "ROV-Alloc-v0": 0.05,
    "Quadrotor-Alloc-v0": 0.01,
    "CoopManipulators-Alloc-v0": 0.01,
}
#: how many entries of info["state"] are the position drawn in the path figures
_POSITION = {
    "DiffDrive-Alloc-v0": 2,
    "ROV-Alloc-v0": 2,
    "Quadrotor-Alloc-v0": 3,
    "CoopManipulators-Alloc-v0": 3,
}


def robot_name(env_id: str) -> str:
    """``"ROV"`` for ``"ROV-Alloc-v0"``."""
    return env_id.split("-Alloc-")[0]


def _freeze(value: Any) -> Any:
    if isinstance(value, Mapping):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


@dataclass(frozen=True)
class RunSpec:
    """Everything one run needs (hashable, picklable).

    ``env_kwargs``, ``gains`` and ``faults`` are given as dicts or lists and
    stored frozen; :meth:`kwargs` and friends give them back.
    """

    env_id: str
    preset: str
    allocator: str | None
    trajectory: int | str
    scenario: str = "grid"
    duration: float | None = None
    env_kwargs: Any = ()
    gains: Any = ()
    faults: Any = ()
    faults_known: bool = True
    metric_start: float | None = None
    seed: int = 0
    log: bool = True

    def __post_init__(self) -> None:
        for name in ("env_kwargs", "gains", "faults"):
            object.__setattr__(self, name, _freeze(getattr(self, name)))

    def env_options(self) -> dict[str, Any]:
        kw = {k: v for k, v in self.env_kwargs}
        if self.duration is not None:
            kw["duration"] = self.duration
        return kw

    def gain_overrides(self) -> dict[str, Any]:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.gains}

    def fault_list(self) -> list[dict[str, Any]]:
        return [dict(f) for f in self.faults]

    @property
    def label(self) -> str:
        """A file-name-safe name of the run."""
        parts = [robot_name(self.env_id), self.preset, self.allocator or "raw",
                 f"t{self.trajectory}", self.scenario]  # fmt: skip
        return "_".join(str(p) for p in parts)


@dataclass
class RunResult:
    """The scores of one run (a row of ``results.csv``) and its log (arrays)."""

    row: dict[str, Any]
    log: dict[str, np.ndarray] = field(default_factory=dict)


def run(spec: RunSpec) -> RunResult:
    """Run ``spec`` to the end of its episode (diverged runs finish, unless the env ends them)."""
    t_wall = time.perf_counter()
    env = gym.make(f"allocenvs:{spec.env_id}", allocator=spec.allocator, preset=spec.preset,
                   trajectory=spec.trajectory, **spec.env_options())  # fmt: skip
    base = env.unwrapped
    assert isinstance(base, RobotEnv)
    ctrl = controller_for(env, **spec.gain_overrides())
    acc = MetricAccumulator.for_env(env)
    if spec.metric_start is not None:
        acc = MetricAccumulator(base.control_dt, spec.metric_start, base.METRIC_INTERVAL)
    options: dict[str, Any] = {"trajectory": spec.trajectory}
    if spec.faults:
        options.update(faults=spec.fault_list(), faults_known=spec.faults_known)
    obs, info = base.reset(seed=spec.seed, options=options)
    ctrl.reset()
    log_every = max(1, round(LOG_INTERVAL[spec.env_id] / base.control_dt))
    n_pos = _POSITION[spec.env_id]
    rec: dict[str, list[Any]] = {k: [] for k in ("t", "nu_d", "nu", "u", "u_min", "u_max", "B",
                                                   "vce", "de", "position", "reference",
                                                   "tracking_error")}  # fmt: skip
    effort_max, effort_sum = 0.0, 0.0
    reach = np.maximum(np.abs(base.actuator_limits[0]), np.abs(base.actuator_limits[1]))
    reach = np.where(reach > 0, reach, 1.0)
    diverged, k, steps = False, 0, 0
    terminated = truncated = False
    while not (terminated or truncated):
        action = ctrl.act_single(obs)
        obs, _, terminated, truncated = base.step_without_info(action)
        r = base.last_step
        if acc.is_sample(k):
            acc.add(r.vce, r.de, r.tracking_error, bool(r.saturated.any()))
            effort = float(np.max(np.abs(r.u) / reach))
            effort_max = max(effort_max, effort)
            effort_sum += effort
        if k % log_every == 0:
            diverged = diverged or base.diverged()  # (lost is checked at the log's rate)
        if spec.log and k % log_every == 0:
            info = base.current_info()
            if "impedance_deviation" in info:  # the arms: each end effector's lift (Fig. 4.31)
                rec.setdefault("lift", []).append(info["impedance_deviation"][:, 2].copy())
            lo, hi = base.plant_limits
            rec["t"].append(k * base.control_dt)  # when the demand was made
            for key, value in (("nu_d", r.nu_d), ("nu", r.nu), ("u", r.u), ("u_min", lo),
                               ("u_max", hi), ("B", r.B),
                               ("vce", r.vce), ("de", r.de),
                               ("position", info["state"][:n_pos]),
                               ("reference", info["reference"][:n_pos]),
                               ("tracking_error", r.tracking_error)):  # fmt: skip
                rec[key].append(np.array(value, dtype=np.float64))
        k += 1
        steps += 1
    diverged = diverged or base.diverged() or r.termination is not None
    scores = acc.result()
    n = max(1, int(scores["samples"]))
    row: dict[str, Any] = {
        "robot": robot_name(spec.env_id),
        "preset": spec.preset,
        "allocator": spec.allocator or "raw",
        "trajectory": spec.trajectory,
        "scenario": spec.scenario,
        **{k: scores[k] for k in ("vce_max", "vce_mean", "de_max", "de_mean", "tracking_rmse")},
        "diverged": bool(diverged),
        "saturation_rate": scores["saturation_rate"],
        "effort_max": effort_max,
        "effort_mean": effort_sum / n,
        "final_error": float(r.tracking_error),
        "steps": steps,
        "sim_s": steps * base.control_dt,
        "samples": scores["samples"],
        "faults": "; ".join(f"{dict(f)}" for f in spec.faults),
        "faults_known": spec.faults_known if spec.faults else "",
        "gains": ", ".join(f"{k}={v}" for k, v in spec.gains),
        "termination": r.termination or "",
        "lift_1_mean": math.nan,
        "lift_2_mean": math.nan,
        "wall_s": time.perf_counter() - t_wall,
    }
    env.close()
    if rec.get("lift"):
        lift = np.array(rec["lift"])
        row["lift_1_mean"], row["lift_2_mean"] = (float(x) for x in lift.mean(axis=0))
    row["wall_s"] = time.perf_counter() - t_wall
    log = {k: np.array(v) for k, v in rec.items() if v} if spec.log else {}
    if log:
        log["t"] = log["t"].astype(np.float64)
    return RunResult(row=row, log=log)
