"""The RL task on the native vector env: an SB3 ``VecEnv`` over :class:`AllocVectorEnv`.

:func:`~allocenvs.agents.rl.training.make_vec_env` builds, per env, the stack of
:mod:`allocenvs.agents.rl.envs` (``gym.make`` -> :class:`~allocenvs.agents.rl.envs.EpisodeMetrics`
-> SB3's ``Monitor`` -> ``RescaleAction`` (-> :class:`~allocenvs.agents.rl.envs.BodyFrameErrors`))
inside a ``DummyVecEnv``.  Where :func:`allocenvs.envs.vector.native_support` holds
(the quadrotor and the ROV with the raw plant, ``pinv``/``none`` or ``wls``),
:class:`NativeVecEnv` gives SB3 the same thing from one
:class:`~allocenvs.envs.vector.AllocVectorEnv` (``"SameStep"`` autoreset), all
robots stepped in one compiled call:

* the actions mapped from ``[-1, 1]`` to the env's box by Gymnasium's own
  ``rescale_box`` (the function ``RescaleAction`` applies), on the whole batch;
* the observations (and ``terminal_observation``) through
  :class:`~allocenvs.agents.rl.envs.BodyFrameErrors`' formula, batched, where the
  entry names it;
* rewards (float32, as ``DummyVecEnv`` keeps them), dones, and per env the
  robot's ``info``, ``"TimeLimit.truncated"`` and, at an episode's end,
  ``"terminal_observation"``, the scores :class:`~allocenvs.agents.episode.EpisodeScorer`
  gives (the same sampling: :class:`~allocenvs.agents.metrics.MetricAccumulator`'s
  ``first`` and ``every``, the effort against the actuator reach, diverged at
  any step or ended by the env) and ``"episode"`` as ``Monitor`` writes it
  (``r`` rounded to 6 digits, ``l``, ``t``, the ``info_keywords``), the rows going
  to the same ``<rank>.monitor.csv`` files through SB3's ``ResultsWriter``.

The scores are kept as arrays over the envs and updated each step by one
compiled loop (the scalar code's operations, in its order); per env Python
work happens only where an episode ends (its score row, its ``Monitor`` row).
A step's per-env ``info`` is a ``dict`` that reads a key from the batched
``info`` when it is asked for (SB3 and the callbacks read three) and fills in
every key when the whole dict is looked at (iterated, compared, copied).  With the
same seed (env ``i`` reset with ``seed + i``, SB3's ``VecEnv.seed``) the two
stacks give the same episodes: ``tests/test_rl_vec.py`` holds observations,
rewards, dones and infos to the ``DummyVecEnv`` stack's within 1e-12.
"""

from __future__ import annotations

import importlib
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers.utils import rescale_box
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)

from allocenvs.core.jit import njit_cached
from allocenvs.envs.vector import AllocVectorEnv, native_support

from ..episode import SCORE_COLUMNS, check_env_id
from ..metrics import MetricAccumulator, held_rmse
from .envs import BodyFrameErrors, EpisodeMetrics, rl_demand_box, rl_task

__all__ = ["NativePlan", "NativeVecEnv", "native_plan", "shared_batch"]

#: the score columns an episode's last info gets (:class:`EpisodeMetrics`: all but ``return``)
_ROW_COLUMNS = tuple(c for c in SCORE_COLUMNS if c != "return")
#: ``Monitor`` keywords the adapter takes (``allow_early_resets``: resets are always allowed)
_MONITOR_KEYS = frozenset({"info_keywords", "override_existing", "allow_early_resets"})


@dataclass(frozen=True)
class NativePlan:
    """What :class:`NativeVecEnv` builds for an entry: the robot's constructor arguments
    (the ``gym.make`` keywords over :func:`rl_task`'s, as :func:`rl_task` merges them),
    the action rescaling, the observation transform and the ``Monitor`` settings."""

    env_id: str
    make_kwargs: dict[str, Any]
    rescale: bool = True
    body_frame: bool = False
    info_keywords: tuple[str, ...] = ()
    override_existing: bool = True


def _resolve(name: str) -> Any:
    module, _, attr = name.rpartition(".")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError, ValueError):
        return None


def _wrapper_entries(hyperparams: Mapping[str, Any]) -> list[tuple[Any, dict[str, Any]]]:
    wrappers = hyperparams.get("env_wrapper")
    if wrappers is None:
        return []
    out = []
    for entry in wrappers if isinstance(wrappers, list) else [wrappers]:
        name, kwargs = next(iter(entry.items())) if isinstance(entry, Mapping) else (entry, {})
        out.append((_resolve(name) if isinstance(name, str) else name, dict(kwargs or {})))
    return out


def native_plan(
    env_id: str,
    allocator: str | None,
    hyperparams: Mapping[str, Any],
    make_kwargs: Mapping[str, Any],
    monitor_kwargs: Mapping[str, Any],
) -> NativePlan | str:
    """The :class:`NativePlan` of an entry, or why it has none (a sentence).

    ``allocator`` is the ``gym.make`` keyword (None: the raw plant), ``make_kwargs`` the
    other ``gym.make`` keywords, ``monitor_kwargs`` the entry's ``Monitor`` arguments.
    The entry's ``env_wrapper`` must be :func:`rl_task`, optionally followed by
    :class:`BodyFrameErrors`: the stack the adapter reproduces.
    """
    env_id = check_env_id(env_id)
    if not native_support(env_id, allocator):
        return f"{env_id} with allocator {allocator!r} has no native vector env"
    entries = _wrapper_entries(hyperparams)
    if not entries or entries[0][0] is not rl_task:
        return "the entry's env_wrapper does not start with allocenvs.agents.rl.envs.rl_task"
    rest = entries[1:]
    body = False
    if rest and rest[0][0] is BodyFrameErrors and not rest[0][1]:
        body, rest = True, rest[1:]
    if rest:
        return f"the entry's env_wrapper has wrappers the adapter lacks: {rest}"
    if body and env_id != "ROV-Alloc-v0":
        return "BodyFrameErrors is for the ROV"
    bad = sorted(set(monitor_kwargs) - _MONITOR_KEYS)
    if bad:
        return f"monitor_kwargs the adapter lacks: {bad}"
    task = entries[0][1]
    if "allocator" in task:
        return "rl_task takes no allocator"
    trajectory = task.pop("trajectory", "random")
    rescale = bool(task.pop("rescale", True))
    # rl_task: the gym.make keywords win over the wrapper's
    kwargs = {"trajectory": trajectory, **task, **make_kwargs, "allocator": allocator}
    kwargs = rl_demand_box(env_id, kwargs)  # a finite box on the thesis preset too
    return NativePlan(
        env_id,
        kwargs,
        rescale=rescale,
        body_frame=body,
        info_keywords=tuple(monitor_kwargs.get("info_keywords", ())),
        override_existing=bool(monitor_kwargs.get("override_existing", True)),
    )


def _body_frame(obs: np.ndarray, psi: int, e: int, ed: int) -> np.ndarray:
    """:meth:`BodyFrameErrors.observation` of every row (the same float64 arithmetic)."""
    N, n = obs.shape
    out = np.empty((N, n + 6))
    o = out[:, :n]
    o[:] = obs
    c, s = np.cos(o[:, psi]), np.sin(o[:, psi])
    ex, ey = o[:, e], o[:, e + 1]
    vx, vy = o[:, ed], o[:, ed + 1]
    out[:, n] = c
    out[:, n + 1] = s
    out[:, n + 2] = c * ex + s * ey
    out[:, n + 3] = -s * ex + c * ey
    out[:, n + 4] = c * vx + s * vy
    out[:, n + 5] = -s * vx + c * vy
    return out.astype(np.float32)


def _rows(
    info: Mapping[str, Any], n: int, skip: frozenset[str] = frozenset()
) -> list[dict[str, Any]]:
    """The ``n`` envs' ``info`` dicts out of a vector env's batched one (the ``_key`` masks):
    what ``DummyVecEnv`` gets from each env, the values as rows of the batch."""
    keys: list[str] = []
    cols: list[Any] = []
    partial: list[tuple[str, Any, np.ndarray]] = []
    full: dict[int, bool] = {}
    for key, value in info.items():
        if key[0] == "_" or key in skip:
            continue
        if isinstance(value, dict):
            keys.append(key)
            cols.append(_rows(value, n))
            continue
        mask = info[f"_{key}"]
        every = full.get(id(mask))
        if every is None:
            every = full[id(mask)] = bool(mask.all())
        if every:
            keys.append(key)
            cols.append(list(value))
        else:
            partial.append((key, value, mask))
    out = (
        [dict(zip(keys, vals, strict=True)) for vals in zip(*cols, strict=True)]
        if keys
        else [{} for _ in range(n)]
    )
    for key, value, mask in partial:
        for i in np.flatnonzero(mask).tolist():
            out[i][key] = value[i]
    return out


@njit_cached
def _score_kernel(
    k: np.ndarray,
    first: np.ndarray,
    every: np.ndarray,
    vce: np.ndarray,
    de: np.ndarray,
    err: np.ndarray,
    sat: np.ndarray,
    u: np.ndarray,
    reach: np.ndarray,
    lost_now: np.ndarray,
    reward: np.ndarray,
    rewards: np.ndarray,
    n: np.ndarray,
    n_sat: np.ndarray,
    vce_max: np.ndarray,
    de_max: np.ndarray,
    vce_sum: np.ndarray,
    de_sum: np.ndarray,
    err2_sum: np.ndarray,
    effort_max: np.ndarray,
    effort_sum: np.ndarray,
    lost: np.ndarray,
) -> None:
    """:meth:`EpisodeScorer.add` of every env, in place: the same float operations in the
    same order (``MetricAccumulator.add``; ``max`` as Python's: the new value only where
    it is greater; the effort as ``np.max``, NaN if any term is)."""
    N, m = u.shape
    for i in range(N):
        ki = k[i]
        rewards[i, ki] = reward[i]
        if ki >= first[i] and ki % every[i] == 0:
            n[i] += 1
            if vce[i] > vce_max[i]:
                vce_max[i] = vce[i]
            if de[i] > de_max[i]:
                de_max[i] = de[i]
            vce_sum[i] += vce[i]
            de_sum[i] += de[i]
            err2_sum[i] += err[i] * err[i]
            for j in range(m):
                if sat[i, j]:
                    n_sat[i] += 1
                    break
            effort = abs(u[i, 0]) / reach[i, 0]
            for j in range(1, m):
                v = abs(u[i, j]) / reach[i, j]
                if v > effort or v != v:
                    effort = v
                if effort != effort:
                    break
            if effort > effort_max[i]:
                effort_max[i] = effort
            effort_sum[i] += effort
        lost[i] = lost[i] or lost_now[i]
        k[i] = ki + 1


class _EnvInfo(dict[str, Any]):
    """One env's ``info`` of a step, its robot keys read from the batched ``info`` on demand.

    A plain ``dict`` to its readers: one key (``info["vce"]``, ``info.get("episode")``,
    ``"vce" in info``) is looked up in the batch (and kept); anything that sees the
    whole dict (iterating, ``len``, ``==``, copying, pickling, ``repr``) first fills in
    every key, as ``DummyVecEnv``'s env would have given them.  Saves building ``N`` dicts
    of every key each step when SB3 and the callbacks read three of them.
    """

    __slots__ = ("_batch", "_i")

    def __init__(self, batch: Mapping[str, Any], i: int) -> None:
        super().__init__()
        self._batch: Mapping[str, Any] | None = batch
        self._i = i

    def _lookup(self, key: str) -> tuple[bool, Any]:
        b = self._batch
        if b is None or key in _SAME_STEP or not isinstance(key, str) or key[:1] == "_":
            return False, None
        value = b.get(key)
        if value is None:
            return False, None
        if isinstance(value, dict):
            return True, _row(value, self._i)
        if not b[f"_{key}"][self._i]:
            return False, None
        return True, value[self._i]

    def _fill(self) -> None:
        b = self._batch
        if b is not None:
            self._batch = None
            for key, value in _row(b, self._i, _SAME_STEP).items():
                if not dict.__contains__(self, key):
                    dict.__setitem__(self, key, value)

    def __missing__(self, key: str) -> Any:
        found, value = self._lookup(key)
        if not found:
            raise KeyError(key)
        dict.__setitem__(self, key, value)
        return value

    def get(self, key: str, default: Any = None) -> Any:
        if dict.__contains__(self, key):
            return dict.__getitem__(self, key)
        found, value = self._lookup(key)
        if not found:
            return default
        dict.__setitem__(self, key, value)
        return value

    def __contains__(self, key: object) -> bool:
        if dict.__contains__(self, key):
            return True
        if not isinstance(key, str):
            return False
        found, value = self._lookup(key)
        if found:  # kept: ``if key in info: info[key]`` looks it up once
            dict.__setitem__(self, key, value)
        return found

    def __delitem__(self, key: str) -> None:
        self._fill()
        dict.__delitem__(self, key)

    def __iter__(self) -> Any:
        self._fill()
        return dict.__iter__(self)

    def __len__(self) -> int:
        self._fill()
        return dict.__len__(self)

    def __eq__(self, other: object) -> bool:
        self._fill()
        if isinstance(other, _EnvInfo):
            other._fill()
        return dict.__eq__(self, other)

    __hash__ = None

    def __repr__(self) -> str:
        self._fill()
        return dict.__repr__(self)

    def keys(self) -> Any:
        self._fill()
        return dict.keys(self)

    def values(self) -> Any:
        self._fill()
        return dict.values(self)

    def items(self) -> Any:
        self._fill()
        return dict.items(self)

    def copy(self) -> dict[str, Any]:
        self._fill()
        return dict(dict.items(self))

    def pop(self, key: str, *default: Any) -> Any:
        self._fill()
        return dict.pop(self, key, *default)

    def popitem(self) -> tuple[str, Any]:
        self._fill()
        return dict.popitem(self)

    def setdefault(self, key: str, default: Any = None) -> Any:
        if key not in self:
            dict.__setitem__(self, key, default)
        return self[key]

    def __reduce_ex__(self, protocol: Any) -> Any:  # copy, deepcopy, pickle: a plain dict
        return (dict, (self.copy(),))

    def __or__(self, other: Any) -> Any:
        return self.copy() | other

    def __ior__(self, other: Any) -> Any:
        self.update(other)
        return self


def shared_batch(infos: Sequence[Any]) -> Mapping[str, Any] | None:
    """The batched ``info`` a step's per-env ``infos`` read from, if they all read from one
    (a :class:`NativeVecEnv` step in which no episode ended); None otherwise.  A reader of
    every env's key (a callback) can then take it as one array, in env order."""
    batch = None
    for info in infos:
        if type(info) is not _EnvInfo:
            return None
        b = info._batch
        if b is None or (batch is not None and b is not batch):
            return None
        batch = b
    return batch


def _row(info: Mapping[str, Any], i: int, skip: frozenset[str] = frozenset()) -> dict[str, Any]:
    """Env ``i``'s ``info`` out of a vector env's batched one (the ``_key`` masks)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key[0] == "_" or key in skip:
            continue
        if isinstance(value, dict):
            out[key] = _row(value, i)
        elif info[f"_{key}"][i]:
            out[key] = value[i]
    return out


_SAME_STEP = frozenset({"final_obs", "final_info"})


class NativeVecEnv(VecEnv):
    """SB3 ``VecEnv`` of ``n_envs`` robots on one :class:`AllocVectorEnv` (module docstring).

    Parameters
    ----------
    plan : NativePlan
        What to build (:func:`native_plan`).
    n_envs : int
        Number of envs.
    monitor_dir : path, optional
        Where ``<rank>.monitor.csv`` go, as SB3's ``make_vec_env`` names them; None:
        not written (``info["episode"]`` is still given).
    """

    def __init__(
        self, plan: NativePlan, n_envs: int, monitor_dir: str | Path | None = None
    ) -> None:
        self.plan = plan
        #: the Gymnasium vector env beneath (not ``venv``: that names a ``VecEnvWrapper``'s)
        self.vector_env = AllocVectorEnv(
            f"allocenvs:{plan.env_id}", n_envs, autoreset_mode="SameStep", **plan.make_kwargs
        )
        venv = self.vector_env
        robots = venv.robots
        box = venv.single_action_space
        assert isinstance(box, gym.spaces.Box)
        self._to_env: Callable[[np.ndarray], np.ndarray] | None = None
        action_space = box
        if plan.rescale:
            ones = np.ones(box.shape, dtype=np.float32)
            action_space, _, self._to_env = rescale_box(box, -ones, ones)
        obs_space = venv.single_observation_space
        if plan.body_frame:
            from allocenvs.envs.rov import OBS_INDEX

            self._psi = OBS_INDEX["eta"].start + 2
            self._e = OBS_INDEX["error"].start
            self._ed = OBS_INDEX["error_rate"].start
            n = int(np.prod(obs_space.shape or ()))
            obs_space = gym.spaces.Box(-np.inf, np.inf, (n + 6,), np.float32)
        super().__init__(n_envs, obs_space, action_space)
        self.metadata = dict(venv.metadata)
        # the scores' sampling, per robot (the accumulator's own rule)
        accs = [MetricAccumulator(r.control_dt, r.METRIC_START, r.METRIC_INTERVAL) for r in robots]
        self._first = np.array([a.first for a in accs], dtype=np.int64)
        self._every = np.array([a.every for a in accs], dtype=np.int64)
        self._dt = np.array([r.control_dt for r in robots])
        self._accs = accs  # their samples_between / held_rmse: a lost episode's held error
        self._horizon = np.array([r.horizon_steps for r in robots], dtype=np.int64)
        self._last_error = np.zeros(n_envs)
        reach = np.array([np.maximum(np.abs(lo), np.abs(hi)) for lo, hi in
                          (r.actuator_limits for r in robots)])  # fmt: skip
        self._reach = np.where(reach > 0, reach, 1.0)
        self._rewards = np.zeros((n_envs, 1024))
        self._clear(np.ones(n_envs, dtype=np.bool_))
        # Monitor: its clock and files
        self._t_start = [time.time()] * n_envs
        self._writers: list[Any] = []
        if monitor_dir is not None:
            from stable_baselines3.common.monitor import ResultsWriter

            Path(monitor_dir).mkdir(parents=True, exist_ok=True)
            spec_id = str(gym.spec(plan.env_id).id)
            self._writers = [
                ResultsWriter(
                    str(Path(monitor_dir) / str(i)),
                    header={"t_start": self._t_start[i], "env_id": spec_id},
                    extra_keys=plan.info_keywords,
                    override_existing=plan.override_existing,
                )
                for i in range(n_envs)
            ]
        self._actions: np.ndarray | None = None

    # ---------------------------------------------------------------- scores
    def _clear(self, rows: np.ndarray) -> None:
        """Start the episode of ``rows``: every running score back to its start."""
        if not hasattr(self, "_k"):
            N = self.num_envs
            self._k = np.zeros(N, dtype=np.int64)
            self._n = np.zeros(N, dtype=np.int64)
            self._sat = np.zeros(N, dtype=np.int64)
            self._vce_max, self._de_max = np.full(N, -math.inf), np.full(N, -math.inf)
            self._vce_sum, self._de_sum, self._err2_sum = np.zeros(N), np.zeros(N), np.zeros(N)
            self._effort_max, self._effort_sum = np.zeros(N), np.zeros(N)
            self._lost = np.zeros(N, dtype=np.bool_)
        for a in (self._k, self._n, self._sat, self._vce_sum, self._de_sum, self._err2_sum,
                  self._effort_max, self._effort_sum):  # fmt: skip
            a[rows] = 0
        self._vce_max[rows] = -math.inf
        self._de_max[rows] = -math.inf
        self._lost[rows] = False
        self._last_error[rows] = 0.0

    def _score_step(self, reward: np.ndarray, step: Mapping[str, np.ndarray]) -> None:
        """:meth:`EpisodeScorer.add` of every env, on the step's arrays (one compiled loop)."""
        if self._k.max() >= self._rewards.shape[1]:
            self._rewards = np.concatenate([self._rewards, np.zeros_like(self._rewards)], axis=1)
        f64 = np.float64
        err = np.asarray(step["tracking_error"], dtype=f64)
        finite = np.isfinite(err)
        self._last_error[finite] = err[finite]
        _score_kernel(
            self._k, self._first, self._every,
            np.ascontiguousarray(step["vce"], dtype=f64),
            np.ascontiguousarray(step["de"], dtype=f64),
            np.ascontiguousarray(step["tracking_error"], dtype=f64),
            np.ascontiguousarray(step["saturated"], dtype=np.bool_),
            np.ascontiguousarray(step["u"], dtype=f64), self._reach,
            self.vector_env.step_diverged, np.ascontiguousarray(reward, dtype=f64), self._rewards,
            self._n, self._sat, self._vce_max, self._de_max, self._vce_sum, self._de_sum,
            self._err2_sum, self._effort_max, self._effort_sum, self._lost,
        )  # fmt: skip

    def _score_row(self, i: int, termination: str | None, final_error: float) -> dict[str, Any]:
        """:meth:`EpisodeScorer.score` of env ``i``'s episode, as :class:`EpisodeMetrics`
        adds it (no ``return``; ``termination`` only when the env ended the episode)."""
        n = int(self._n[i])
        if n == 0:
            nan = math.nan
            vce_max = vce_mean = de_max = de_mean = rmse = sat = nan
        else:
            vce_max, de_max = float(self._vce_max[i]), float(self._de_max[i])
            vce_mean, de_mean = float(self._vce_sum[i]) / n, float(self._de_sum[i]) / n
            rmse = math.sqrt(float(self._err2_sum[i]) / n)
            sat = int(self._sat[i]) / n
        k = int(self._k[i])
        if termination is not None:  # ended before its horizon: EpisodeScorer's held error
            held = self._accs[i].samples_between(k, int(self._horizon[i]))
            rmse = held_rmse(float(self._err2_sum[i]), n, held, float(self._last_error[i]))
        values = {
            "tracking_rmse": rmse,
            "vce_mean": vce_mean,
            "vce_max": vce_max,
            "de_mean": de_mean,
            "de_max": de_max,
            "saturation_rate": sat,
            "effort_mean": float(self._effort_sum[i]) / max(1, n),
            "effort_max": float(self._effort_max[i]),
            "diverged": bool(self._lost[i] or termination is not None),
            "success": not bool(self._lost[i] or termination is not None),
            "termination": termination or "",
            "final_error": float(final_error),
            "steps": k,
            "sim_s": k * float(self._dt[i]),
            "samples": n,
        }
        row = {c: values[c] for c in _ROW_COLUMNS}
        if not row["termination"]:
            del row["termination"]
        return row

    # ------------------------------------------------------------ SB3 API
    def _obs(self, obs: np.ndarray) -> np.ndarray:
        if self.plan.body_frame:
            return _body_frame(obs, self._psi, self._e, self._ed)
        return np.array(obs, dtype=np.float32)

    def reset(self) -> VecEnvObs:
        """Reset every env, with the seeds of :meth:`seed` and the options of
        :meth:`set_options` (used once, as ``DummyVecEnv`` does)."""
        N = self.num_envs
        seeds = self._seeds
        obs = None
        info: dict[str, Any] = {}
        groups: dict[str, list[int]] = {}
        for i, opt in enumerate(self._options):
            groups.setdefault(repr(sorted(opt.items())), []).append(i)
        rows_info: list[dict[str, Any]] = [{} for _ in range(N)]
        for idx in groups.values():
            mask = np.zeros(N, dtype=np.bool_)
            mask[idx] = True
            options: dict[str, Any] = dict(self._options[idx[0]])
            if len(groups) > 1:
                options["reset_mask"] = mask
            obs, info = self.vector_env.reset(seed=list(seeds), options=options)
            every_row = _rows(info, N)
            for i in idx:
                rows_info[i] = every_row[i]
        assert obs is not None
        self.reset_infos = rows_info
        self._clear(np.ones(N, dtype=np.bool_))
        self._reset_seeds()
        self._reset_options()
        return self._obs(obs)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        actions = self._actions
        assert actions is not None, "step_async first"
        self._actions = None
        a = np.asarray(actions)
        if self._to_env is not None:
            a = self._to_env(a)
        obs, reward, terminated, truncated, info = self.vector_env.step(a)
        done = terminated | truncated
        ended = np.flatnonzero(done).tolist()
        final = info.get("final_info") if ended else None
        if final is None:
            step = info
        else:
            step = {}
            for key in ("vce", "de", "tracking_error", "u", "saturated"):
                d = done if info[key].ndim == 1 else done[:, None]
                step[key] = np.where(d, final[key], info[key])
        self._score_step(reward, step)
        infos: list[dict[str, Any]] = [_EnvInfo(info, i) for i in range(self.num_envs)]
        limit = (truncated & ~terminated).tolist()
        for i in range(self.num_envs):
            infos[i]["TimeLimit.truncated"] = limit[i]
        if ended:
            assert final is not None
            final_obs = info["final_obs"]
            last = np.stack([final_obs[i] for i in ended])
            terminal = self._obs(last)
            term = final.get("termination")
            term_mask = final.get("_termination")
            for j, i in enumerate(ended):
                row_info = _row(final, i)
                row_info["TimeLimit.truncated"] = limit[i]
                why = term[i] if term is not None and term_mask[i] else None
                row_info.update(self._score_row(i, why, final["tracking_error"][i]))
                row_info["episode"] = self._episode(i, row_info)
                row_info["terminal_observation"] = terminal[j]
                infos[i] = row_info
            self._clear(done)
        return self._obs(obs), reward.astype(np.float32), done, infos

    def _episode(self, i: int, info: Mapping[str, Any]) -> dict[str, Any]:
        """``Monitor``'s ``info["episode"]`` of env ``i``'s episode (and its csv row)."""
        k = int(self._k[i])
        ep_rew = sum(self._rewards[i, :k].tolist())
        ep = {"r": round(ep_rew, 6), "l": k, "t": round(time.time() - self._t_start[i], 6)}
        for key in self.plan.info_keywords:
            ep[key] = info[key]
        if self._writers:
            self._writers[i].write_row(ep)
        return ep

    def close(self) -> None:
        self.vector_env.close()
        for w in self._writers:
            w.close()
        self._writers = []

    # ------------------------------------------------------ the envs beneath
    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, int | np.integer):
            return [int(indices)]
        return [int(i) for i in indices]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``attr_name`` of each env (its robot's, brought up to date; the spaces are the
        adapter's, as the outermost wrapper of the ``DummyVecEnv`` stack gives them)."""
        idx = self._indices(indices)
        if attr_name == "render_mode":
            return [self.vector_env.render_mode for _ in idx]
        if attr_name in ("action_space", "observation_space"):
            return [getattr(self, attr_name) for _ in idx]
        values = self.vector_env.get_attr(attr_name)
        return [values[i] for i in idx]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set ``attr_name`` on each env's ``gym.make`` env (not read back into the batch)."""
        for i in self._indices(indices):
            self.vector_env.envs[i].set_wrapper_attr(attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **kwargs: Any
    ) -> list[Any]:
        """Call ``method_name`` on every env (``AllocVectorEnv.call``: all envs or none)."""
        idx = self._indices(indices)
        if idx != list(range(self.num_envs)):
            raise NotImplementedError(
                "env_method on some envs only: AllocVectorEnv.call reaches every robot"
            )
        return list(self.vector_env.call(method_name, *method_args, **kwargs))

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """True for the wrappers the adapter stands in for (``Monitor``, :class:`EpisodeMetrics`,
        ``RescaleAction``, :class:`BodyFrameErrors`) and those of the ``gym.make`` envs."""
        from gymnasium.wrappers import RescaleAction
        from stable_baselines3.common.env_util import is_wrapped
        from stable_baselines3.common.monitor import Monitor

        emulated: list[type[Any]] = [Monitor, EpisodeMetrics]
        if self.plan.rescale:
            emulated.append(RescaleAction)
        if self.plan.body_frame:
            emulated.append(BodyFrameErrors)
        inside = any(issubclass(w, wrapper_class) for w in emulated)
        return [inside or is_wrapped(self.vector_env.envs[i], wrapper_class)
                for i in self._indices(indices)]  # fmt: skip

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Robot 0's frame (the native vector env draws robot 0 only)."""
        return [self.vector_env.render()]
