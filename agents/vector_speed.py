"""Steps per second of the native vector env against Gymnasium's ``SyncVectorEnv``, same run.

Both step ``N`` robots of one id with one allocator, from the same seeds, with
demands from the same batched feedback: a robot's resting demand (the
quadrotor's hover thrust, the ROV's zero wrench), a PD on the attitude for the
quadrotor (so that it stays up, as a trained policy keeps it) and seeded noise
of 5 % of the action space's half range, so the allocator meets the mix of free
and saturated demands a policy gives.  Episodes end and autoreset in both as
they come.  Timed: ``env.step`` only (not the feedback), after a warm-up; the
ratio is native over sync.
"""

from __future__ import annotations

import time
from typing import Any

import gymnasium as gym
import numpy as np

from allocenvs.envs import env_class

__all__ = ["VECTOR_CASES", "VECTOR_COLUMNS", "vector_speed"]

#: (id, allocator, control_dt) rows of the benchmark (the issue's targets)
VECTOR_CASES: tuple[tuple[str, str | None, float], ...] = (
    ("Quadrotor-Alloc-v0", "wls", 1e-3),
    ("Quadrotor-Alloc-v0", "wls", 0.02),
    ("ROV-Alloc-v0", "wls", 1e-3),
    ("ROV-Alloc-v0", "wls", 0.02),
    ("DiffDrive-Alloc-v0", "wls", 0.1),
)
#: the columns of a row and their headings
VECTOR_COLUMNS: dict[str, str] = {
    "env_id": "vector env",
    "allocator": "allocator",
    "control_dt": "control_dt (s)",
    "N": "N",
    "native steps/s": "native robot-steps/s",
    "sync steps/s": "SyncVectorEnv robot-steps/s",
    "native / sync": "native / sync",
}


def _feedback(env: Any) -> Any:
    """``demand(obs, noise)``: the batched feedback of the module docstring."""
    space = env.single_action_space
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    robot = env.unwrapped.robots[0] if hasattr(env.unwrapped, "robots") else env.envs[0].unwrapped
    half = np.where(np.isfinite(high - low), 0.5 * (high - low), 1.0)
    rest = np.zeros(low.shape)
    quad = type(robot).__name__ == "QuadrotorEnv"
    if quad:
        from allocenvs.plants.quadrotor import hover_command

        rest = robot.effectiveness_matrix() @ hover_command(robot.params)

    def demand(obs: np.ndarray, noise: np.ndarray) -> np.ndarray:
        nu = rest + 0.05 * half * noise
        if quad:  # attitude PD: phi, theta, psi at 3:6, body rates at 9:12
            nu = nu + np.concatenate(
                [np.zeros((obs.shape[0], 1)), -1.0 * obs[:, 3:6] - 0.1 * obs[:, 9:12]], axis=1
            )
        return np.clip(nu, low, high).astype(np.float32)

    return demand


def _rate(env: Any, steps: int, seed: int) -> float:
    obs, _ = env.reset(seed=seed)
    demand = _feedback(env)
    rng = np.random.default_rng(seed)
    noise = rng.standard_normal((256, *env.action_space.shape))
    spent = 0.0
    for t in range(steps + 20):
        a = demand(obs, noise[t % 256])
        t0 = time.perf_counter()
        obs = env.step(a)[0]
        if t >= 20:
            spent += time.perf_counter() - t0
    return steps * env.num_envs / spent


def vector_speed(
    env_id: str, allocator: str | None, control_dt: float, n_envs: int, steps: int, seed: int = 0
) -> dict[str, Any]:
    """One row: robot-steps/s of the native vector env and of ``SyncVectorEnv``, and the ratio.

    ``steps`` vector steps of the native env; the sync env is timed over as many robot
    steps divided by 8 (it is an order of magnitude slower), at least 20 vector steps.
    """
    env_class(env_id)  # a clear error for an unknown id
    kw: dict[str, Any] = {"allocator": allocator, "control_dt": control_dt}
    spec = f"allocenvs:{env_id}"
    native = gym.make_vec(spec, num_envs=n_envs, vectorization_mode="vector_entry_point", **kw)
    sync = gym.make_vec(spec, num_envs=n_envs, vectorization_mode="sync", **kw)
    try:
        r_sync = _rate(sync, max(20, steps // 8), seed)
        r_native = _rate(native, steps, seed)
    finally:
        native.close()
        sync.close()
    return {
        "env_id": env_id,
        "allocator": allocator or "raw",
        "control_dt": control_dt,
        "N": n_envs,
        "native steps/s": round(r_native),
        "sync steps/s": round(r_sync),
        "native / sync": round(r_native / r_sync, 1),
    }
