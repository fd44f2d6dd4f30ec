"""The RL task of an allocenvs id and the vectorised env SB3 and RL Zoo train on.

One env stack, built the same way by :func:`make_vec_env` (``scripts/train.py``,
the evaluation) and by RL Zoo (``python -m rl_zoo3.train ... -conf
agents/rl/hyperparams/ppo.yml``), innermost first:

1. ``gym.make("allocenvs:<id>", allocator=...)``: the robot with the allocator
   in its step (the action is the demand ``nu_d``), or the raw plant
   (``allocator=None``, :data:`RAW`: the action is the actuator command ``u``);
2. :class:`EpisodeMetrics`: the dissertation's scores of the episode (VCE, DE,
   tracking RMSE, saturation rate, divergence; :mod:`allocenvs.agents.metrics`, the
   reproduction runner's sampling) added to the info of its last step;
3. SB3's ``Monitor`` (episode return and length; the scores as
   ``info_keywords``, so they land in ``monitor.csv`` and ``info["episode"]``);
4. ``RescaleAction`` to ``[-1, 1]``: SB3's Gaussian policies see a normalised
   box, the actuator box for the raw plant and the demand box otherwise;
5. (vectorised) ``DummyVecEnv`` and, if the hyperparameters say so,
   ``VecNormalize``.

Where the robot and the allocator have a native vector env
(:func:`allocenvs.envs.vector.native_support`), :func:`make_vec_env` puts one
:class:`~allocenvs.agents.rl.vec.NativeVecEnv` in place of steps 1-5 but the
``VecNormalize``: the same observations, rewards, infos, scores and Monitor
files, all robots stepped in one compiled call (``vectorized="dummy"`` keeps this
stack; RL Zoo always builds this one).

Steps 2 and 4 are :func:`rl_task`, which the hyperparameter files name as
the ``env_wrapper`` (RL Zoo's key), with the task's settings as its keyword
arguments: training on the ``"random"`` tasks (D-11) and, for the 1 kHz
robots, a coarser control period with the same physics step.  RL Zoo gives
``--env-kwargs`` in place of a file's ``env_kwargs``, so the task's settings
sit in the wrapper, where ``--env-kwargs allocator:"'dca'"`` leaves them be.
A constructor argument cannot change on a made env, so :func:`rl_task`
remakes the robot beneath the ``Monitor`` when a setting differs; any
keyword given to ``gym.make`` itself (``--env-kwargs``) wins over the wrapper's.
"""

from __future__ import annotations

import inspect
import warnings
from collections.abc import Callable, Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import RescaleAction

from ..episode import (
    ALLOCATOR_CHOICES,
    RAW,
    SCORE_COLUMNS,
    EpisodeScorer,
    allocator_kwarg,
    check_env_id,
    robot_env,
)

__all__ = [
    "ALLOCATOR_CHOICES",
    "EPISODE_METRICS",
    "RAW",
    "BodyFrameErrors",
    "EpisodeMetrics",
    "allocator_kwarg",
    "check_env_id",
    "rl_demand_box",
    "rl_task",
    "robot_env",
]

#: the numeric scores :class:`EpisodeMetrics` adds to the last info of an episode, which
#: ``Monitor`` writes and the callbacks log (the runner's columns, in their order, without
#: ``return`` and ``steps``, which ``Monitor`` keeps as ``r`` and ``l``, and without the
#: text ``termination`` and the bookkeeping ``sim_s`` and ``samples``)
EPISODE_METRICS: tuple[str, ...] = tuple(
    c for c in SCORE_COLUMNS if c not in ("return", "termination", "steps", "sim_s", "samples")
)


class EpisodeMetrics(gym.Wrapper[Any, Any, Any, Any]):
    """Adds the episode's scores to the info of its last step (SB3's ``Monitor`` reads them).

    The scores of :class:`allocenvs.agents.episode.EpisodeScorer`, the one runner's, so
    SB3's ``evaluate_policy``, the training logs and :func:`allocenvs.agents.episode.run_episode`
    give the same numbers: every column of :data:`allocenvs.agents.episode.SCORE_COLUMNS`
    but ``return`` (the ``Monitor``'s ``r``), of which :data:`EPISODE_METRICS`
    are the numeric ones the callbacks log.  Put it inside SB3's ``Monitor``,
    which reads ``info_keywords`` only at the end of an episode.
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self._base = robot_env(env)
        self._scorer = EpisodeScorer(self._base)

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        out = self.env.reset(**kwargs)
        self._scorer = EpisodeScorer(self._base)
        return out

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._scorer.add(float(reward))
        if terminated or truncated:
            row = self._scorer.score().row()
            del row["return"]
            if not row["termination"]:  # the key means the env ended the episode (RobotEnv)
                del row["termination"]
            info.update(row)
        return obs, reward, terminated, truncated, info


class BodyFrameErrors(gym.ObservationWrapper[Any, Any, Any]):
    """ROV observation plus ``[cos psi, sin psi, J(psi)^T e_xy, J(psi)^T e_xy_dot]`` (8 -> 30).

    The ROV's action is a body-frame wrench while its errors are observed in
    the inertial frame (:data:`allocenvs.envs.rov.OBS_INDEX`), so a policy must
    rotate them by the heading, and the random tasks span every heading (D-11);
    the wrapped ``psi`` also jumps at +-pi.  The classical PD does this
    rotation itself (``J(psi)^T``); this gives a policy the same terms.
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        from allocenvs.envs.rov import OBS_INDEX, ROVEnv

        if not isinstance(env.unwrapped, ROVEnv):
            raise TypeError(f"BodyFrameErrors is for the ROV, got {type(env.unwrapped).__name__}")
        self._psi = OBS_INDEX["eta"].start + 2
        self._e = OBS_INDEX["error"].start
        self._ed = OBS_INDEX["error_rate"].start
        n = int(np.prod(env.observation_space.shape or ()))
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n + 6,), np.float32)

    def observation(self, observation: Any) -> Any:
        o = np.asarray(observation, dtype=np.float64)
        c, s = np.cos(o[self._psi]), np.sin(o[self._psi])
        ex, ey = o[self._e], o[self._e + 1]
        vx, vy = o[self._ed], o[self._ed + 1]
        extra = [c, s, c * ex + s * ey, -s * ex + c * ey, c * vx + s * vy, -s * vx + c * vy]
        return np.concatenate([o, extra]).astype(np.float32)


#: the RL task's demand box where the robot's preset leaves the demand unbounded (the
#: ``"thesis"`` preset, D-03): the ``"default"`` preset's, the attainable box widened
#: ``demand_margin`` (2) times about its centre
RL_DEMAND_BOUNDS = "attainable"


def rl_demand_box(env_id: str, make_kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """``make_kwargs`` (``gym.make``'s, ``allocator`` included) with a finite demand box.

    The RL task's action must lie in a finite box (``RescaleAction`` to
    ``[-1, 1]``, SB3's Gaussian policies).  The ``"thesis"`` preset leaves the
    demand unbounded (D-03), so where the preset decides (no ``demand_bounds``
    given, or ``"preset"``) and its box is unbounded, the RL task takes the
    ``"default"`` preset's box instead, ``demand_bounds="attainable"``: the box of
    the attainable set widened ``demand_margin`` (2 unless given) about its
    centre, of this preset's plant, with a ``UserWarning`` saying so.  The rest
    of the preset (plant, allocator options, termination) stays; the classical
    reproduction (:mod:`allocenvs.agents.reproduce`) keeps the unbounded demand.
    An explicit ``demand_bounds=None`` is a ``ValueError``.  The raw plant
    (``allocator`` None) is bounded by its actuators and is left as it is.
    """
    out = dict(make_kwargs)
    if out.get("allocator") is None:
        return out
    from allocenvs.envs import env_class

    cls = env_class(check_env_id(env_id))
    bounds = out.get("demand_bounds", "preset")
    if bounds is None:
        raise ValueError(
            "demand_bounds=None leaves the demand (the action) unbounded, and the RL task "
            "needs a finite action box (RescaleAction to [-1, 1], SB3's policies): give "
            f"demand_bounds {RL_DEMAND_BOUNDS!r} (the attainable box widened demand_margin "
            "times) or (low, high)"
        )
    if isinstance(bounds, str) and bounds == "preset":
        preset = out.get("preset", inspect.signature(cls).parameters["preset"].default)
        spec = cls.PRESETS.get(preset)
        if spec is not None and spec.demand_bounds is None:
            margin = out.get("demand_margin", 2.0)
            warnings.warn(
                f"preset {preset!r} of {cls.__name__} leaves the demand unbounded (D-03), "
                "which RescaleAction and SB3's policies cannot take: the RL task uses the "
                f"'default' preset's action box, demand_bounds={RL_DEMAND_BOUNDS!r} with "
                f"demand_margin={margin!r} (the box of the attainable set {{B u}} widened "
                f"{margin}x about its centre); give demand_bounds to choose another",
                UserWarning,
                stacklevel=3,
            )
            out["demand_bounds"] = RL_DEMAND_BOUNDS
    return out


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(np.all(a == b)) and type(a) is type(b)
    except (TypeError, ValueError):
        return a is b


def _monitor_below(env: gym.Env[Any, Any]) -> Any:
    from stable_baselines3.common.monitor import Monitor

    return env if isinstance(env, Monitor) else None


def rl_task(
    env: gym.Env[Any, Any],
    trajectory: int | str = "random",
    rescale: bool = True,
    **env_kwargs: Any,
) -> gym.Env[Any, Any]:
    """RL Zoo ``env_wrapper``: turn a made allocenvs env into its RL task (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        What ``gym.make`` returned, optionally inside SB3's ``Monitor`` (as RL Zoo
        and ``make_vec_env`` hand it over).
    trajectory : int or str
        The task, ``"random"`` to train (D-11); a keyword of ``gym.make`` wins.
    rescale : bool
        Rescale the action space to ``[-1, 1]`` (``RescaleAction``).
    **env_kwargs
        Constructor arguments of the robot (``control_dt``, ``physics_dt``, ...),
        used where ``gym.make`` was not given them.

    Returns
    -------
    gymnasium.Env
        ``RescaleAction(Monitor(EpisodeMetrics(robot)))``, the ``Monitor`` being
        the one passed in (if any), so its log file keeps working.  The action
        box is finite on either preset (:func:`rl_demand_box`: the ``"thesis"``
        preset's unbounded demand becomes the ``"default"`` preset's box).
    """
    if "allocator" in env_kwargs:
        raise TypeError(
            "rl_task takes no allocator: give it to gym.make (RL Zoo: --env-kwargs "
            "allocator:\"'wls'\"), so that one setting names the allocator"
        )
    monitor = _monitor_below(env)
    inner = monitor.env if monitor is not None else env
    base = robot_env(inner)
    if isinstance(inner, EpisodeMetrics):
        raise ValueError("rl_task was applied twice to the same env")
    spec = base.spec
    if spec is None:
        raise ValueError("rl_task needs an env made by gym.make (env.unwrapped.spec is None)")
    made_with = {k: v for k, v in spec.kwargs.items() if k != "env_cls"}
    wanted = rl_demand_box(spec.id, {"trajectory": trajectory, **env_kwargs, **made_with})
    if any(k not in made_with or not _same(made_with[k], v) for k, v in wanted.items()):
        inner.close()
        inner = gym.make(spec.id, **wanted)
    wrapped: gym.Env[Any, Any] = EpisodeMetrics(inner)
    if monitor is not None:
        monitor.env = wrapped  # remade beneath the Monitor: its file and counters stay
        wrapped = monitor
    space = wrapped.action_space
    if isinstance(space, gym.spaces.Box) and not (
        np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    ):
        raise ValueError(
            f"the RL task needs a finite action box, got {spec.id} with low {space.low} and "
            f"high {space.high}: give demand_bounds {RL_DEMAND_BOUNDS!r} or finite (low, high)"
        )
    if rescale:
        n = int(np.prod(wrapped.action_space.shape or ()))
        ones = np.ones(n, dtype=np.float32)
        wrapped = RescaleAction(wrapped, -ones, ones)
    return wrapped


def env_factory(env_id: str, **kwargs: Any) -> Callable[[], gym.Env[Any, Any]]:
    """A picklable-enough maker for SB3's ``make_vec_env``: ``gym.make(env_id, **kwargs)``."""
    spec_id = f"allocenvs:{check_env_id(env_id)}"

    def make() -> gym.Env[Any, Any]:
        return gym.make(spec_id, **kwargs)

    return make


def task_kwargs(hyperparams: Mapping[str, Any]) -> dict[str, Any]:
    """The keyword arguments of the :func:`rl_task` entry of ``env_wrapper`` ({} if none)."""
    wrappers = hyperparams.get("env_wrapper")
    if wrappers is None:
        return {}
    for entry in wrappers if isinstance(wrappers, list) else [wrappers]:
        name, kwargs = next(iter(entry.items())) if isinstance(entry, Mapping) else (entry, {})
        if isinstance(name, str) and name.rsplit(".", 1)[-1] == "rl_task":
            return dict(kwargs or {})
    return {}
