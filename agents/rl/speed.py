"""Training speed: SB3's default PPO against the shipped CPU settings (``rl_results.py speed``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .pipeline import GRID

__all__ = ["ppo_speed"]


def ppo_speed(
    envs: Sequence[str] = tuple(GRID),
    steps: int = 16384,
    hyperparams: str | Path | None = None,
) -> list[dict[str, Any]]:
    """Training steps/s of SB3's default PPO against the shipped CPU settings, same envs.

    Both on the shipped RL task of each robot (8 envs, VecNormalize, one torch
    thread), through its recommended allocator, for ``steps`` env steps (SB3's
    defaults: 2048 steps per env and rollout, minibatches of 64, 10 epochs: one
    rollout of 8 x 2048).  The ratio is what the CPU settings buy.
    """
    import time

    import torch
    from stable_baselines3 import PPO

    from allocenvs.envs import RECOMMENDED_ALLOCATORS

    from .config import RunConfig, load_hyperparams
    from .training import build_model, make_vec_env

    torch.set_num_threads(1)
    rows = []
    for env in envs:
        hp = load_hyperparams("ppo", env, hyperparams)
        alloc = RECOMMENDED_ALLOCATORS[env]
        line: dict[str, Any] = {"env_id": env, "allocator": alloc}
        for name in ("SB3 defaults", "shipped"):
            venv = make_vec_env(env, alloc, hp, seed=0)
            if name == "shipped":
                model = build_model(RunConfig(env, alloc, hyperparams=hp), venv, None)
            else:
                model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0)
            t0 = time.perf_counter()
            model.learn(steps)
            line[f"{name} steps/s"] = round(model.num_timesteps / (time.perf_counter() - t0))
            venv.close()
        line["ratio"] = round(line["shipped steps/s"] / line["SB3 defaults steps/s"], 2)
        rows.append(line)
    return rows
