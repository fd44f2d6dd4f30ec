"""One classical-controller run, described by a picklable :class:`RunSpec`, scored and logged.

:func:`run` is what the reproduction grid sends to each worker
(:mod:`allocenvs.agents.executor`): it builds the env of the spec's
:class:`~allocenvs.agents.episode.Task` and its controller, runs the episode with
the one runner (:func:`allocenvs.agents.episode.run_episode`, the scores of
:class:`~allocenvs.agents.episode.Score`)
and, if asked, keeps through its ``on_step`` hook a decimated log for the
figures and the checks (:class:`RunLog`): per logged step the demand
``nu_d``, the command ``u`` the plant applied, its limits then (faults
included), the plant's ``B`` then (``nu = B u``), ``vce``, ``de``, the
position and the reference.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from allocenvs.envs import RobotEnv

from .classical import controller_for
from .episode import Task, run_episode
from .rotor_vce import RotorVCE
from .run_measures import StepMeasures
from .steady_laps import SteadyLaps

__all__ = ["LOG_INTERVAL", "RunLog", "RunResult", "RunSpec", "robot_name", "run"]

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


#: the score columns of a row, in ``results.csv``'s order (``termination``, ``return`` follow)
_SCORES = ("vce_max", "vce_mean", "de_max", "de_mean", "tracking_rmse", "diverged", "success",
           "saturation_rate", "effort_max", "effort_mean", "final_error", "steps", "sim_s",
           "samples")  # fmt: skip


def robot_name(env_id: str) -> str:
    """``"ROV"`` for ``"ROV-Alloc-v0"``."""
    return env_id.split("-Alloc-")[0]


def _freeze(value: Any) -> Any:
    if isinstance(value, Mapping):
        return tuple(sorted((k, _freeze(v)) for k, v in value.items()))
    if isinstance(value, list | tuple):
        return tuple(_freeze(v) for v in value)
    return value


def _thaw(value: Any) -> Any:
    """The inverse of :func:`_freeze`: pairs back to dicts, tuples back to lists."""
    if isinstance(value, tuple):
        if value and all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str)
                         for p in value):  # fmt: skip
            return {k: _thaw(v) for k, v in value}
        return [_thaw(v) for v in value]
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
        kw = {k: _thaw(v) for k, v in self.env_kwargs}
        if self.duration is not None:
            kw["duration"] = self.duration
        return kw

    def gain_overrides(self) -> dict[str, Any]:
        return {k: _thaw(v) for k, v in self.gains}

    def fault_list(self) -> list[dict[str, Any]]:
        return [_thaw(f) for f in self.faults]

    @property
    def task(self) -> Task:
        """The run's :class:`~allocenvs.agents.episode.Task` (env, allocator, trajectory,
        faults)."""
        return Task(self.env_id, self.allocator or "raw", self.trajectory, self.env_options(),
                    self.preset, self.fault_list(), self.faults_known)  # fmt: skip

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


class RunLog:
    """The reproduction's ``on_step`` hook: every ``every``-th step of a run, as arrays.

    Per logged step (the module docstring): ``t`` (when the demand was made),
    ``nu_d``, ``nu``, ``u``, ``u_min``, ``u_max``, ``B``, ``vce``, ``de``,
    ``position`` (the first ``n_position`` entries of ``info["state"]``),
    ``reference`` and ``tracking_error``; for the arms also ``lift``, each end
    effector's vertical deviation from its impedance reference (Fig. 4.31).
    """

    KEYS = ("t", "nu_d", "nu", "u", "u_min", "u_max", "B", "vce", "de", "position",
            "reference", "tracking_error")  # fmt: skip

    def __init__(self, every: int, n_position: int, keep: bool = True) -> None:
        self.every = every
        self.n_position = n_position
        self.keep = keep
        self.rec: dict[str, list[Any]] = {k: [] for k in self.KEYS}
        self.lift: list[np.ndarray] = []

    def __call__(self, k: int, robot: RobotEnv) -> None:
        if k % self.every:
            return
        info = robot.current_info()
        if "impedance_deviation" in info:
            self.lift.append(info["impedance_deviation"][:, 2].copy())
        if not self.keep:
            return
        r = robot.last_step
        lo, hi = robot.plant_limits
        n = self.n_position
        self.rec["t"].append(k * robot.control_dt)
        for key, value in (("nu_d", r.nu_d), ("nu", r.nu), ("u", r.u), ("u_min", lo),
                           ("u_max", hi), ("B", r.B), ("vce", r.vce), ("de", r.de),
                           ("position", info["state"][:n]), ("reference", info["reference"][:n]),
                           ("tracking_error", r.tracking_error)):  # fmt: skip
            self.rec[key].append(np.array(value, dtype=np.float64))

    def lift_means(self) -> tuple[float, float]:
        """The mean lift of each end effector over the logged steps (NaN without arms)."""
        if not self.lift:
            return math.nan, math.nan
        a, b = (float(x) for x in np.array(self.lift).mean(axis=0))
        return a, b

    def arrays(self) -> dict[str, np.ndarray]:
        """The log as arrays, ``lift`` among them for the arms (empty when not kept)."""
        if not self.keep:
            return {}
        out = {k: np.array(v, dtype=np.float64) for k, v in self.rec.items() if v}
        if self.lift:
            out["lift"] = np.array(self.lift)
        return out


def run(spec: RunSpec) -> RunResult:
    """Run ``spec`` to the end of its episode (diverged runs finish, unless the env ends them)."""
    t_wall = time.perf_counter()
    task = spec.task
    env = task.make_env()
    robot = env.unwrapped
    assert isinstance(robot, RobotEnv)
    ctrl = controller_for(env, **spec.gain_overrides())
    every = max(1, round(LOG_INTERVAL[spec.env_id] / robot.control_dt))
    log = RunLog(every, _POSITION[spec.env_id], keep=spec.log)
    # the measures beyond the scores (NaN where a robot has none): the ROV's steady laps
    # and heading error, the quadrotor's VCE on the realised thrust
    laps = SteadyLaps(metric_start=spec.metric_start)
    rotor = RotorVCE.for_robot(robot, spec.metric_start)
    measures = StepMeasures(robot, spec.metric_start)  # agents/run_measures.py
    hooks: list[Any] = [log, laps, measures] + ([rotor] if rotor is not None else [])

    def on_step(k: int, robot: RobotEnv) -> None:
        for hook in hooks:
            hook(k, robot)

    score = run_episode(ctrl, env, seed=spec.seed, options=task.reset_options(),
                        metric_start=spec.metric_start, on_step=on_step)  # fmt: skip
    env.close()
    s = score.row()
    lift_1, lift_2 = log.lift_means()
    row: dict[str, Any] = {
        "robot": robot_name(spec.env_id),
        "preset": spec.preset,
        "allocator": spec.allocator or "raw",
        "trajectory": spec.trajectory,
        "scenario": spec.scenario,
        **{k: s[k] for k in _SCORES},
        "faults": "; ".join(f"{dict(f)}" for f in spec.faults),
        "faults_known": spec.faults_known if spec.faults else "",
        "gains": ", ".join(f"{k}={v}" for k, v in spec.gains),
        "termination": s["termination"],
        "lost_s": score.lost_s,
        "lift_1_mean": lift_1,
        "lift_2_mean": lift_2,
        **dict(
            zip(
                ("vce_rotor_max", "vce_rotor_mean"),
                rotor.result() if rotor else (math.nan, math.nan),
                strict=True,
            )
        ),
        **measures.row(),
        "return": s["return"],
        **laps.columns(),
        "wall_s": time.perf_counter() - t_wall,
    }
    arrays = {**log.arrays(), **measures.arrays()} if spec.log else {}
    return RunResult(row, arrays)
