"""Hyperparameters in RL Zoo's format, and the run description saved beside every model.

The files ``agents/rl/hyperparams/<algo>.yml`` are RL Zoo hyperparameter files:
one entry per env id (RL Zoo 2.x reads the entry of the id it trains, or a
``default`` entry when the id has none; it does not merge the two, so the
shared settings are a YAML anchor merged into each entry).  The keys are the
zoo's: the algorithm's constructor arguments plus ``n_timesteps``, ``policy``,
``n_envs``, ``normalize``, ``env_wrapper``, ``vec_env_wrapper``,
``monitor_kwargs``, ``callback``, ``env_kwargs`` and, for TD3/SAC,
``noise_type``/``noise_std``.  :func:`load_hyperparams` reads an entry the
way the zoo does, and :func:`model_kwargs` turns it into constructor
arguments the way the zoo's ``ExperimentManager`` does (schedules such as
``lin_3e-4``, ``policy_kwargs`` given as a string, action noise), so
``scripts/train.py`` and ``python -m rl_zoo3.train -conf <file>`` train the
same model on the same env.

:class:`RunConfig` is everything one training run needs, written to
``DIR/config.yaml`` beside ``DIR/model.zip``: ``scripts/train.py --config
DIR/config.yaml`` runs it again.
"""

from __future__ import annotations

import copy
import platform
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from .envs import allocator_kwarg, check_env_id

__all__ = [
    "ALGOS",
    "HYPERPARAMS_DIR",
    "ZOO_KEYS",
    "RunConfig",
    "algo_class",
    "hyperparams_file",
    "load_hyperparams",
    "model_kwargs",
    "normalize_kwargs",
    "parse_env_kwargs",
    "run_length",
    "timesteps_notes",
    "versions",
]

#: algorithms with a hyperparameter file here
ALGOS: tuple[str, ...] = ("ppo", "sac", "td3")
#: where the hyperparameter files live (package data)
HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: keys of a zoo entry that configure the run, not the algorithm's constructor
ZOO_KEYS: tuple[str, ...] = (
    "n_timesteps",
    "n_envs",
    "normalize",
    "env_wrapper",
    "vec_env_wrapper",
    "monitor_kwargs",
    "callback",
    "env_kwargs",
    "noise_type",
    "noise_std",
)
#: keys RL Zoo reads that this project does not support (images, frame stacks)
_UNSUPPORTED = ("frame_stack",)
_SCHEDULES = ("learning_rate", "clip_range", "clip_range_vf")


def _check_algo(algo: str) -> str:
    if algo not in ALGOS:
        raise ValueError(f"algo must be one of {', '.join(ALGOS)}, got {algo!r}")
    return algo


def algo_class(algo: str) -> Any:
    """The SB3 class of ``algo`` (``"ppo"`` -> ``PPO``)."""
    from stable_baselines3 import PPO, SAC, TD3

    return {"ppo": PPO, "sac": SAC, "td3": TD3}[_check_algo(algo)]


def hyperparams_file(algo: str) -> Path:
    """The shipped hyperparameter file of ``algo``."""
    return HYPERPARAMS_DIR / f"{_check_algo(algo)}.yml"


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The entry for ``env_id`` of a zoo hyperparameter file (``path``, or the shipped one).

    As RL Zoo 2.x reads it: the id's own entry, else ``default``, else a
    ValueError.  Returns a deep copy, with anchors already merged by YAML.
    """
    env_id = check_env_id(env_id)
    file = Path(path) if path is not None else hyperparams_file(algo)
    if not file.is_file():
        raise FileNotFoundError(f"hyperparams file {str(file)!r} does not exist")
    with open(file) as fh:
        table = yaml.safe_load(fh)
    if not isinstance(table, Mapping):
        raise ValueError(f"{file} must map env ids to hyperparameters, got {type(table).__name__}")
    entry = table.get(env_id, table.get("default"))
    if entry is None:
        ids = sorted(k for k in table if not str(k).startswith("_"))
        raise ValueError(f"{file} has no entry for {env_id!r} and no 'default'; it has {ids}")
    bad = [k for k in _UNSUPPORTED if k in entry]
    if bad:
        raise ValueError(f"{file}: {env_id}: {', '.join(bad)} is not supported here")
    return copy.deepcopy(dict(entry))


def _schedule(key: str, value: Any) -> Any:
    if isinstance(value, str):
        kind, _, initial = value.partition("_")
        if kind != "lin" or not initial:
            raise ValueError(f"{key} must be a number or 'lin_<initial value>', got {value!r}")
        from rl_zoo3.utils import linear_schedule

        return linear_schedule(float(initial))
    if isinstance(value, int | float):
        return float(value)
    raise ValueError(f"{key} must be a number or 'lin_<initial value>', got {value!r}")


def _evaluated(key: str, value: Any) -> Any:
    """``policy_kwargs: "dict(net_arch=[64, 64])"`` as RL Zoo evaluates it."""
    if not isinstance(value, str):
        return value
    import torch

    try:
        return eval(value, {"dict": dict, "nn": torch.nn, "th": torch})
    except Exception as exc:
        raise ValueError(f"{key} could not be evaluated: {value!r} ({exc})") from None


def model_kwargs(algo: str, hyperparams: Mapping[str, Any], n_actions: int) -> dict[str, Any]:
    """Constructor arguments of the algorithm from a zoo entry (ZOO_KEYS removed)."""
    kwargs = {k: v for k, v in hyperparams.items() if k not in ZOO_KEYS}
    kwargs.setdefault("policy", "MlpPolicy")
    for key in _SCHEDULES:
        if key in kwargs and not (isinstance(kwargs[key], int | float) and kwargs[key] < 0):
            kwargs[key] = _schedule(key, kwargs[key])
    for key in ("policy_kwargs", "replay_buffer_kwargs"):
        if key in kwargs:
            kwargs[key] = _evaluated(key, kwargs[key])
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    noise = hyperparams.get("noise_type")
    if noise is not None:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        std = float(hyperparams.get("noise_std", 0.1)) * np.ones(n_actions)
        if noise == "normal":
            kwargs["action_noise"] = NormalActionNoise(np.zeros(n_actions), std)
        elif noise == "ornstein-uhlenbeck":
            kwargs["action_noise"] = OrnsteinUhlenbeckActionNoise(np.zeros(n_actions), std)
        else:
            raise ValueError(f"noise_type must be 'normal' or 'ornstein-uhlenbeck', got {noise!r}")
    _check_algo(algo)
    return kwargs


def normalize_kwargs(hyperparams: Mapping[str, Any]) -> dict[str, Any] | None:
    """VecNormalize's arguments from ``normalize`` (RL Zoo's forms), None when off."""
    value = hyperparams.get("normalize", False)
    if value is False or value is None:
        return None
    if value is True:
        out: dict[str, Any] = {}
    elif isinstance(value, Mapping):
        out = dict(value)
    elif isinstance(value, str):
        parsed = _evaluated("normalize", value)
        if not isinstance(parsed, Mapping):
            raise ValueError(f"normalize must be a bool or a dict, got {value!r}")
        out = dict(parsed)
    else:
        raise ValueError(f"normalize must be a bool or a dict, got {value!r}")
    if "gamma" in hyperparams:  # as the zoo: the return is normalised with the algorithm's gamma
        out["gamma"] = hyperparams["gamma"]
    return out


def versions() -> dict[str, str]:
    """The versions that produced a run (written to its config)."""
    import gymnasium
    import stable_baselines3
    import torch

    import allocenvs

    return {
        "python": platform.python_version(),
        "allocenvs": allocenvs.__version__,
        "stable_baselines3": str(stable_baselines3.__version__),
        "gymnasium": str(gymnasium.__version__),
        "torch": str(torch.__version__),
    }


@dataclass
class RunConfig:
    """One training run: what ``DIR/config.yaml`` holds (picklable, for the executor).

    ``hyperparams`` is the zoo entry the run used, verbatim; ``env_kwargs`` are
    extra ``gym.make`` arguments (beside ``allocator``, which ``allocator``
    names: ``"raw"`` for the raw plant).  ``n_timesteps`` None: the entry's.
    """

    env_id: str
    allocator: str
    algo: str = "ppo"
    seed: int = 0
    n_timesteps: int | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    hyperparams_file: str = ""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    device: str = "cpu"

    def __post_init__(self) -> None:
        self.env_id = check_env_id(self.env_id)
        allocator_kwarg(self.allocator)
        _check_algo(self.algo)
        if type(self.seed) is not int or self.seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {self.seed!r}")
        if self.n_timesteps is not None and (
            type(self.n_timesteps) is not int or self.n_timesteps < 1
        ):
            raise ValueError(f"timesteps must be a positive integer, got {self.n_timesteps!r}")
        if "allocator" in self.env_kwargs:
            raise TypeError("env_kwargs must not name the allocator: set RunConfig.allocator")
        if not self.hyperparams:
            src = self.hyperparams_file or None
            self.hyperparams = load_hyperparams(self.algo, self.env_id, src)
            self.hyperparams_file = str(src or hyperparams_file(self.algo))

    @property
    def timesteps(self) -> int:
        """The run's length in env steps (``n_timesteps`` or the entry's)."""
        if self.n_timesteps is not None:
            return self.n_timesteps
        if "n_timesteps" not in self.hyperparams:
            raise ValueError(f"no timesteps given and {self.hyperparams_file} has no n_timesteps")
        return int(float(self.hyperparams["n_timesteps"]))

    @property
    def label(self) -> str:
        """``Quadrotor_wls_ppo_s0``: the run's folder name in a sweep."""
        return f"{self.env_id.split('-Alloc-')[0]}_{self.allocator}_{self.algo}_s{self.seed}"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def save(self, path: Path, extra: Mapping[str, Any] | None = None) -> None:
        """Write the config as YAML, with ``extra`` sections (versions, code revision, results)
        after it; atomically (a killed run leaves the old file or none)."""
        from ..tabular import atomic_write_text

        data = {**self.to_dict(), **dict(extra or {})}
        atomic_write_text(path, yaml.safe_dump(data, sort_keys=False))

    @classmethod
    def load(cls, path: str | Path) -> RunConfig:
        """Read a ``config.yaml`` written by :meth:`save` (its extra sections are ignored)."""
        file = Path(path)
        if not file.is_file():
            raise FileNotFoundError(f"config {str(file)!r} does not exist")
        data = yaml.safe_load(file.read_text())
        if not isinstance(data, Mapping) or "env_id" not in data:
            raise ValueError(f"{file} is not a run config (no env_id)")
        names = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in data.items() if k in names})


def _sb3_default(algo: str, name: str) -> Any:
    """The default of the SB3 constructor argument ``name`` of ``algo``."""
    import inspect

    return inspect.signature(algo_class(algo).__init__).parameters[name].default


def run_length(algo: str, hyperparams: Mapping[str, Any], asked: int) -> tuple[int | None, str]:
    """The env steps SB3's ``learn(asked)`` runs, and how it gets there (a phrase).

    SB3 collects whole rounds until ``num_timesteps >= asked``: PPO rollouts of
    ``n_steps x n_envs`` steps, SAC and TD3 ``train_freq x n_envs`` steps, so a
    run is ``asked`` rounded up to a whole number of rounds.  The entry's
    ``n_envs`` (default 1), ``n_steps`` and ``train_freq`` (SB3's defaults where
    it has none).  None where a round has no fixed length (``train_freq`` in
    episodes).

    Parameters
    ----------
    algo : str
        One of :data:`ALGOS`.
    hyperparams : mapping
        The zoo entry.
    asked : int
        ``total_timesteps`` of ``learn``.

    Returns
    -------
    (int or None, str)
        The steps run and the round, e.g.
        ``(4096, "rollouts of n_steps 512 x n_envs 8 = 4096 steps")``.
    """
    if type(asked) is not int or asked < 1:
        raise ValueError(f"asked must be a positive integer, got {asked!r}")
    n_envs = int(hyperparams.get("n_envs", 1))
    if _check_algo(algo) == "ppo":
        n_steps = int(hyperparams.get("n_steps", _sb3_default(algo, "n_steps")))
        per = n_steps * n_envs
        what = f"rollouts of n_steps {n_steps} x n_envs {n_envs} = {per} steps"
    else:
        freq = hyperparams.get("train_freq", _sb3_default(algo, "train_freq"))
        if isinstance(freq, list | tuple):
            if len(freq) != 2 or str(freq[1]) != "step":
                return None, f"train_freq {list(freq)} (a round of episodes has no fixed length)"
            freq = freq[0]
        per = int(freq) * n_envs
        what = f"rounds of train_freq {int(freq)} x n_envs {n_envs} = {per} steps"
    return -(-asked // per) * per, what


def timesteps_notes(algo: str, hyperparams: Mapping[str, Any], asked: int) -> list[str]:
    """What a user should know of a run of ``asked`` steps before it starts (sentences).

    That SB3 runs more steps than asked (:func:`run_length`), and, for SAC and
    TD3, that a run no longer than ``learning_starts`` takes no gradient step
    (SB3 trains once ``num_timesteps > learning_starts``; before, the actions
    are uniform random): the policy saved is its initialisation.
    """
    run, what = run_length(algo, hyperparams, asked)
    notes = []
    if run is not None and run != asked:
        notes.append(
            f"{asked} timesteps asked, {run} run: {algo.upper()} collects whole {what} "
            "(SB3 rounds a run up to whole rounds)"
        )
    if algo in ("sac", "td3"):
        starts = int(hyperparams.get("learning_starts", _sb3_default(algo, "learning_starts")))
        steps = asked if run is None else run
        if steps <= starts:
            notes.append(
                f"warning: {algo.upper()} trains nothing in this run: it takes no gradient "
                f"step until learning_starts {starts} env steps, and the run is {steps} "
                f"steps; give more timesteps than {starts} or a smaller learning_starts "
                "(the policy saved is its random initialisation)"
            )
    return notes


def parse_env_kwargs(items: list[str] | None, option: str = "--env-kwargs") -> dict[str, Any]:
    """RL Zoo's ``key:value`` pairs (``control_dt:0.01 allocator:"'wls'"``) as a dict.

    Values are Python literals (``ast.literal_eval``); anything else is kept
    as a string, so ``trajectory:random`` works as ``trajectory:"'random'"``.
    """
    import ast

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, text = item.partition(":")
        if not sep or not key.isidentifier():
            raise ValueError(f"{option} takes key:value pairs, got {item!r}")
        try:
            out[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            out[key] = text
    return out
