"""What a reset does to the allocator, and that a reused env steps as a fresh one (issue 17).

A reset brings the allocator back to the nominal data and resets it, then tells
it the faults active at ``t = 0`` if they are known; an ``update`` to the data
the allocator already holds is skipped (it would change nothing and costs as
much as a few steps).  The counts below pin which updates are made; the
rollouts pin that skipping them changes nothing, bit for bit, for every
allocator of the id.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import allocenvs  # noqa: F401  (registers the ids)
from allocenvs.envs import allocators_for


class Counting:
    """An allocator proxy counting ``update`` and ``reset`` calls (the rest passes through)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.updates: list[dict[str, Any]] = []
        self.resets = 0

    def update(self, **data: Any) -> None:
        self.updates.append(data)
        self.inner.update(**data)

    def reset(self) -> None:
        self.resets += 1
        self.inner.reset()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def _counted(env_id: str, allocator: str = "wls") -> tuple[Any, Counting]:
    env = gym.make(f"allocenvs:{env_id}", allocator=allocator)
    base = env.unwrapped
    counting = Counting(base.allocator)
    base.allocator = counting
    return env, counting


LOE = [{"actuator": 0, "time": 0.0, "effectiveness": 0.5}]
LATER = [{"actuator": 0, "time": 0.5, "effectiveness": 0.5}]


@pytest.mark.parametrize("env_id", ["Quadrotor-Alloc-v0", "ROV-Alloc-v0", "DiffDrive-Alloc-v0"])
def test_the_updates_a_reset_makes(env_id: str) -> None:
    env, c = _counted(env_id)
    base = env.unwrapped

    def resets(**kwargs: Any) -> int:
        before = len(c.updates), c.resets
        env.reset(**kwargs)
        assert c.resets == before[1] + 1  # always one reset
        return len(c.updates) - before[0]

    assert resets(seed=0) == 0  # the allocator holds the nominal data: nothing to tell it
    assert resets() == 0
    assert resets(options={"faults": LATER}) == 0  # nothing is active at t = 0
    assert resets(options={"faults": LOE}) == 1  # the fault at t = 0, after the reset
    np.testing.assert_array_equal(c.B, base.effectiveness_matrix() * [0.5, *[1.0] * (c.m - 1)])
    assert resets() == 1  # back to the nominal B
    np.testing.assert_array_equal(c.B, base.effectiveness_matrix())
    assert resets(options={"faults": LOE, "faults_known": False}) == 0  # not told
    c.update(u_max=c.u_max * 0.5)  # a user's update does not outlive the episode
    assert resets() == 1
    np.testing.assert_array_equal(c.u_max, base.actuator_limits[1])


def test_a_time_varying_b_is_given_at_every_reset() -> None:
    env, c = _counted("CoopManipulators-Alloc-v0")
    env.reset(seed=0, options={"trajectory": "random"})
    assert not c.updates  # made at this start's G(R_c)
    for _ in range(20):  # the box turns: the allocator gets G(R_c) at every step
        env.step(0.5 * (env.action_space.low + env.action_space.high))
    assert len(c.updates) == 20
    env.reset(options={"trajectory": "random"})
    assert len(c.updates) == 21  # back to the start's G(R_c)
    np.testing.assert_array_equal(c.B, env.unwrapped.effectiveness_matrix())


def _rollout(env: Any, steps: int, seed: int, options: dict[str, Any] | None) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    obs, info = env.reset(seed=seed, options=options)
    out = [obs, info["u"]]
    for _ in range(steps):
        a = 0.5 * (lo + hi) + 0.2 * (hi - lo) * rng.uniform(-1.0, 1.0, lo.shape)
        obs, reward, terminated, truncated, info = env.step(a.astype(np.float32))
        out += [obs, np.array([reward]), info["u"], info["u_cmd"]]
        if terminated or truncated:
            break
    return out


CASES = [
    (env_id, alloc)
    for env_id in ("Quadrotor-Alloc-v0", "DiffDrive-Alloc-v0")
    for alloc in allocators_for(env_id)
]


@pytest.mark.parametrize(("env_id", "allocator"), CASES)
def test_a_reused_env_steps_as_a_fresh_one(env_id: str, allocator: str) -> None:
    """After episodes with faults (told or not, at t = 0 or later), a nominal episode and
    one with a fault at t = 0 give what a new env gives, to the last bit."""
    used = gym.make(f"allocenvs:{env_id}", allocator=allocator)
    low = float(used.unwrapped.actuator_limits[0][1])
    stuck = [{"actuator": 1, "time": 0.0, "u_min": low, "u_max": low}]  # stuck at its minimum
    for opts in (
        {"faults": LOE},
        {"faults": stuck + LATER},
        {"faults": LOE, "faults_known": False},
    ):
        _rollout(used, 40, 1, opts)
    for opts in (None, {"faults": LOE}, {"faults": stuck}, None):
        fresh = gym.make(f"allocenvs:{env_id}", allocator=allocator)
        expected = _rollout(fresh, 60, 2, opts)
        got = _rollout(used, 60, 2, opts)
        assert len(got) == len(expected)
        for g, e in zip(got, expected, strict=True):
            np.testing.assert_array_equal(g, e)
