"""One evaluation for classical controllers and trained policies, on the same task.

A :class:`~allocenvs.agents.episode.Task` is the one description of what is scored: the
env id, the allocator in the action path, the trajectory and the robot's
constructor arguments (e.g. the control period).  Each agent builds its own env
for the task:

* :class:`ClassicalAgent`: the physical env (``gym.make``, physical demand
  space and observations) with the dissertation's controller built for it by
  :func:`allocenvs.agents.classical.controller_for`, which refuses the raw plant, a
  rescaled action space and normalised observations;
* :class:`PolicyAgent`: the env the policy was trained on (its zoo entry's
  wrappers: ``RescaleAction``; its frozen ``VecNormalize`` statistics), with
  the task's trajectory and constructor arguments.

Both are run and scored by the one runner, :func:`allocenvs.agents.episode.run_episode`
(the reproduction's numbers, :func:`allocenvs.agents.runs.run`): the policy acts on its
env stack, a policy trained under ``VecNormalize`` through
:class:`NormalizedPolicy` (its frozen statistics applied to each observation),
and the return is the sum of the env's own reward, never a normalised one.
SB3's ``evaluate_policy`` over ``Monitor(EpisodeMetrics(env))`` gives the same
scores (:class:`~allocenvs.agents.rl.envs.EpisodeMetrics` keeps the runner's
:class:`~allocenvs.agents.episode.EpisodeScorer`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym

from ..episode import SCORE_COLUMNS, Task, robot_env, run_episode
from .config import RunConfig, algo_class
from .envs import check_env_id, task_kwargs

__all__ = [
    "EVAL_COLUMNS",
    "ClassicalAgent",
    "NormalizedPolicy",
    "PolicyAgent",
    "Task",
    "episode_means_table",
    "evaluate",
    "load_agent",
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


@dataclass
class ClassicalAgent:
    """The dissertation's controller of the task's robot (``gains`` override its gains)."""

    gains: Mapping[str, Any] = field(default_factory=dict)
    name: str = "classical"

    def make_env(self, task: Task, seed: int) -> tuple[gym.Env[Any, Any], Any]:
        """``(env, controller)``: the physical env of ``task`` and its controller.

        ``seed`` is not used (the controller is deterministic; the runner seeds
        the env's reset).
        """
        from ..classical import controller_for

        env = task.make_env()
        return env, controller_for(env, **self.gains)  # refuses the raw plant


@dataclass
class NormalizedPolicy:
    """A policy trained under ``VecNormalize``, acting on one env's raw observations.

    ``predict`` applies the frozen statistics of ``vec_normalize``
    (``normalize_obs``) and asks ``model``; the same numbers SB3's
    ``VecNormalize`` would hand the model in a vectorised evaluation.
    """

    model: Any
    vec_normalize: Any

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, Any]:
        obs = self.vec_normalize.normalize_obs(observation)
        return self.model.predict(obs, state, episode_start, deterministic)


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
        kw = {**kw, **self.config.env_kwargs}
        preset = str(kw.pop("preset", "default"))
        return Task(self.config.env_id, self.config.allocator, trajectory, kw, preset)

    def make_env(self, task: Task, seed: int) -> tuple[gym.Env[Any, Any], Any]:
        """``(env, policy)``: the policy's training env stack on ``task``, and the policy.

        The env is the stack one env of the training's vectorised env has
        (``rl_task``'s wrappers); a ``VecNormalize`` above it becomes the
        policy's :class:`NormalizedPolicy`.  ``seed`` seeds the stack's spaces
        as in training (the runner seeds the reset).
        """
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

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
        if task.preset != "default":
            kwargs["preset"] = task.preset
        venv = make_vec_env(
            task.env_id,
            task.allocator,
            self.config.hyperparams,
            n_envs=1,
            seed=seed,
            env_kwargs=kwargs,
            stats_path=norm,
            vectorized="dummy",  # the runner steps one gym env; same episodes as the native
        )
        policy: Any = self.model
        if isinstance(venv, VecNormalize):
            policy, venv = NormalizedPolicy(self.model, venv), venv.venv
        if not isinstance(venv, DummyVecEnv):
            raise ValueError(
                f"the policy {self.path} was trained under {type(venv).__name__}, which the "
                "evaluation does not apply (VecNormalize is the vectorised wrapper it knows)"
            )
        return venv.envs[0], policy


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

    The rows start with :data:`EVAL_COLUMNS`, then the rest of
    :data:`allocenvs.agents.episode.SCORE_COLUMNS` (``de_max``, ``effort_mean``, ...), then
    ``episode``, ``seed``, ``env_id``, ``control_dt`` and ``model``.  The first
    episode's reset is seeded with ``seed``, the next ones go on from its RNG
    (as a vectorised env's automatic resets do).
    """
    if type(episodes) is not int or episodes < 1:
        raise ValueError(f"episodes must be a positive integer, got {episodes!r}")
    env, policy = agent.make_env(task, seed)
    control_dt = robot_env(env).control_dt
    model = str(agent.path) if isinstance(agent, PolicyAgent) else ""
    rows = []
    try:
        for k in range(episodes):
            score = run_episode(policy, env, seed=seed if k == 0 else None,
                                options=task.reset_options())  # fmt: skip
            s = score.row()
            row: dict[str, Any] = {"agent": agent.name, "allocator": task.allocator,
                                   "trajectory": task.trajectory}  # fmt: skip
            row.update({key: s[key] for key in EVAL_COLUMNS[3:]})
            row.update({key: s[key] for key in SCORE_COLUMNS if key not in row})
            row.update(episode=k, seed=seed, env_id=task.env_id, control_dt=control_dt,
                       model=model)  # fmt: skip
            rows.append(row)
    finally:
        env.close()
    return rows


def episode_means_table(rows: list[dict[str, Any]]) -> str:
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
