"""One evaluation for classical controllers and trained policies, on the same task.

A :class:`Task` is the one description of what is scored: the env id, the
allocator in the action path, the trajectory and the robot's constructor
arguments (e.g. the control period).  Each agent builds its own env for the
task:

* :class:`ClassicalAgent`: the physical env (``gym.make``, physical demand
  space and observations) with the dissertation's controller built for it by
  :func:`agents.classical.controller_for`, which refuses the raw plant, a
  rescaled action space and normalised observations;
* :class:`PolicyAgent`: the env the policy was trained on (its zoo entry's
  wrappers: ``RescaleAction``; its frozen ``VecNormalize`` statistics), with
  the task's trajectory and constructor arguments.

Both are scored by SB3's ``evaluate_policy`` (our controllers have its
``predict``), the scores coming from :class:`~agents.rl.envs.EpisodeMetrics`,
the reproduction runner's numbers (:func:`agents.runs.run`), and the return
from ``Monitor`` (the env's own reward, never a normalised one).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from .config import RunConfig, algo_class
from .envs import EPISODE_METRICS, EpisodeMetrics, allocator_kwarg, check_env_id, task_kwargs

__all__ = [
    "EVAL_COLUMNS",
    "ClassicalAgent",
    "PolicyAgent",
    "Task",
    "evaluate",
    "load_agent",
    "summary_table",
]

#: the first columns of ``eval.csv``, in this order (more follow)
EVAL_COLUMNS: tuple[str, ...] = (
    "agent",
    "allocator",
    "trajectory",
    "return",
    "tracking_rmse",
    "vce_mean",
    "vce_max",
    "de_mean",
    "saturation_rate",
    "diverged",
)


@dataclass(frozen=True)
class Task:
    """What is scored: ``env_id`` through ``allocator`` on ``trajectory``.

    ``env_kwargs`` are the robot's constructor arguments (``control_dt``, ...;
    not ``allocator`` or ``trajectory``, which have their own fields).
    """

    env_id: str
    allocator: str
    trajectory: int | str = 1
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "env_id", check_env_id(self.env_id))
        allocator_kwarg(self.allocator)
        bad = sorted({"allocator", "trajectory"} & set(self.env_kwargs))
        if bad:
            raise TypeError(f"env_kwargs must not contain {bad}: Task has fields for them")
        object.__setattr__(self, "env_kwargs", dict(self.env_kwargs))


@dataclass
class ClassicalAgent:
    """The dissertation's controller of the task's robot (``gains`` override its gains)."""

    gains: Mapping[str, Any] = field(default_factory=dict)
    name: str = "classical"

    def make_env(self, task: Task, seed: int) -> tuple[Any, Any]:
        """``(vec_env, controller)``: the physical env of ``task`` and its controller."""
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv

        from ..classical import controller_for

        kwargs = {**task.env_kwargs, "trajectory": task.trajectory}
        env = gym.make(
            f"allocenvs:{task.env_id}", allocator=allocator_kwarg(task.allocator), **kwargs
        )
        controller = controller_for(env, **self.gains)  # refuses the raw plant
        venv = DummyVecEnv([lambda: Monitor(EpisodeMetrics(env), info_keywords=EPISODE_METRICS)])
        venv.seed(seed)
        controller_for(venv)  # and anything between the env and the controller
        return venv, controller


@dataclass
class PolicyAgent:
    """A trained SB3 model with the run config it was trained with.

    ``stats_path``: its ``VecNormalize`` statistics (None when it was trained
    without).  :func:`load_agent` reads a folder of ``scripts/train.py`` or of
    ``rl_zoo3.train``.
    """

    path: Path
    config: RunConfig
    model: Any
    stats_path: Path | None = None

    @property
    def name(self) -> str:
        return self.config.algo

    def default_task(self, trajectory: int | str = 1) -> Task:
        """The task this policy was trained on, with the thesis ``trajectory``."""
        kw = task_kwargs(self.config.hyperparams)
        kw.pop("trajectory", None)
        kw.pop("rescale", None)
        return Task(
            self.config.env_id, self.config.allocator, trajectory, {**kw, **self.config.env_kwargs}
        )

    def make_env(self, task: Task, seed: int) -> tuple[Any, Any]:
        """``(vec_env, model)``: the policy's training env stack on ``task``."""
        from .training import make_vec_env

        if task.env_id != self.config.env_id:
            raise ValueError(
                f"the policy {self.path} was trained on {self.config.env_id}, not {task.env_id}"
            )
        if (task.allocator == "raw") != (self.config.allocator == "raw"):
            raise ValueError(
                f"allocator {task.allocator!r} does not fit the policy {self.path}, trained "
                f"with allocator {self.config.allocator!r}: one acts on the actuators, the "
                "other on the virtual control"
            )
        norm = self.stats_path
        trained_normalised = self.config.hyperparams.get("normalize", False) not in (False, None)
        if trained_normalised and norm is None:
            raise FileNotFoundError(
                f"{self.path} was trained with VecNormalize but its vecnormalize.pkl is "
                "missing: its observations cannot be normalised as in training"
            )
        kwargs = {**task.env_kwargs, "trajectory": task.trajectory}
        venv = make_vec_env(
            task.env_id,
            task.allocator,
            self.config.hyperparams,
            n_envs=1,
            seed=seed,
            env_kwargs=kwargs,
            stats_path=norm,
        )
        return venv, self.model


Agent = ClassicalAgent | PolicyAgent


def load_agent(agent: str, device: str = "cpu") -> Agent:
    """``"classical"``, or a trained model: a ``model.zip`` of ``scripts/train.py`` (or its
    folder), or the ``<env id>.zip`` of an ``rl_zoo3.train`` run (its folder holds the
    config)."""
    if agent == "classical":
        return ClassicalAgent()
    path = Path(agent)
    if path.is_dir():
        path = path / "model.zip"
    if path.suffix != ".zip" or not path.is_file():
        raise FileNotFoundError(
            f"agent must be 'classical' or an existing model.zip (or its folder), got {agent!r}"
        )
    ours = path.parent / "config.yaml"
    zoo = path.parent / path.stem / "config.yml"
    if ours.is_file():
        config = RunConfig.load(ours)
        stats = path.parent / "vecnormalize.pkl"
    elif zoo.is_file():
        config = _zoo_config(path)
        stats = zoo.parent / "vecnormalize.pkl"
    else:
        raise FileNotFoundError(
            f"{ours} is missing: the policy's env (allocator, wrappers, control period) is read "
            "from the config.yaml that scripts/train.py writes beside model.zip (or from "
            "RL Zoo's <env id>/config.yml beside <env id>.zip)"
        )
    model = algo_class(config.algo).load(str(path), device=device)
    return PolicyAgent(path, config, model, stats if stats.is_file() else None)


def _zoo_config(path: Path) -> RunConfig:
    """The run config of an RL Zoo run (``<env id>/config.yml`` and ``args.yml``)."""
    import yaml

    from allocenvs.envs import RECOMMENDED_ALLOCATORS

    folder = path.parent / path.stem
    # the zoo writes an OrderedDict and an argparse namespace, which only its loader reads
    hyperparams = dict(yaml.load((folder / "config.yml").read_text(), Loader=yaml.UnsafeLoader))
    args = yaml.load((folder / "args.yml").read_text(), Loader=yaml.UnsafeLoader)
    args = dict(args) if isinstance(args, Mapping) else dict(vars(args))
    env_id = check_env_id(str(args.get("env", path.stem)))
    env_kwargs = dict(args.get("env_kwargs") or {})
    allocator = env_kwargs.pop("allocator", RECOMMENDED_ALLOCATORS[env_id])
    return RunConfig(
        env_id=env_id,
        allocator="raw" if allocator is None else str(allocator),
        algo=str(args.get("algo", "ppo")),
        seed=max(0, int(args.get("seed", 0))),
        hyperparams=hyperparams,
        hyperparams_file=str(folder / "config.yml"),
        env_kwargs=env_kwargs,
    )


def evaluate(agent: Agent, task: Task, episodes: int = 1, seed: int = 0) -> list[dict[str, Any]]:
    """Score ``agent`` on ``task`` for ``episodes`` episodes; one row per episode.

    The rows start with :data:`EVAL_COLUMNS`; then ``de_max``, ``final_error``,
    ``steps``, ``episode``, ``seed``, ``env_id``, ``control_dt`` and ``model``.
    """
    from stable_baselines3.common.evaluation import evaluate_policy

    if type(episodes) is not int or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    venv, predictor = agent.make_env(task, seed)
    control_dt = float(venv.get_attr("control_dt")[0])
    finals: list[dict[str, Any]] = []

    def collect(local: dict[str, Any], _: dict[str, Any]) -> None:
        info = local["info"]
        if local["done"] and "episode" in info:
            finals.append(info)

    evaluate_policy(predictor, venv, n_eval_episodes=episodes, deterministic=True, callback=collect)
    venv.close()
    model = str(agent.path) if isinstance(agent, PolicyAgent) else ""
    rows = []
    for k, info in enumerate(finals):
        ep = info["episode"]
        row: dict[str, Any] = {
            "agent": agent.name,
            "allocator": task.allocator,
            "trajectory": task.trajectory,
            "return": float(ep["r"]),
        }
        for key in EVAL_COLUMNS[4:]:
            row[key] = ep[key]
        row.update(
            de_max=ep["de_max"],
            final_error=ep["final_error"],
            steps=int(ep["l"]),
            episode=k,
            seed=seed,
            env_id=task.env_id,
            control_dt=control_dt,
            model=model,
        )
        rows.append(row)
    return rows


def summary_table(rows: list[dict[str, Any]]) -> str:
    """Markdown: per agent x allocator x trajectory, the mean (and spread) over the rows."""
    import numpy as np

    from ..tabular import format_cell, markdown_table

    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((str(r["agent"]), str(r["allocator"]), str(r["trajectory"])), []).append(
            r
        )
    out = []
    for (agent, alloc, traj), rs in groups.items():
        line: dict[str, Any] = {
            "agent": agent,
            "allocator": alloc,
            "trajectory": traj,
            "episodes": len(rs),
        }
        for key in EVAL_COLUMNS[3:]:
            vals = np.array([float(r[key]) for r in rs])
            if key == "diverged":
                line[key] = f"{int(vals.sum())}/{len(vals)}"
            elif len(vals) > 1 and np.ptp(vals) > 0:
                line[key] = f"{format_cell(float(vals.mean()))} ± {format_cell(float(vals.std()))}"
            else:
                line[key] = format_cell(float(vals.mean())) if math.isfinite(vals.mean()) else "—"
        out.append(line)
    cols = ["agent", "allocator", "trajectory", "episodes", *EVAL_COLUMNS[3:]]
    return markdown_table(out, cols)
