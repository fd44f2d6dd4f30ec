"""Every registered id, raw and with every allocator: checkers, determinism, the info contract."""

from __future__ import annotations

import importlib
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import allocenvs
from allocenvs.allocation import ALLOCATORS
from allocenvs.envs import ENV_IDS, AllocationWrapper, RobotEnv

ALLOC_KEYS = {"nu_d", "u", "nu", "vce", "de", "saturated", "alloc_status", "alloc_iterations"}


IDS = list(ENV_IDS)


def test_every_registered_id_has_its_env_class() -> None:
    for path, _ in ENV_IDS.values():
        module, name = path.split(":")
        assert issubclass(getattr(importlib.import_module(module), name), RobotEnv)


def _methods(env_id: str) -> list[str]:
    if env_id == "CoopManipulators-Alloc-v0":
        return sorted(ALLOCATORS)  # sla needs the grasp matrix: only here
    return [m for m in sorted(ALLOCATORS) if m != "sla"]


CASES = [(i, None) for i in IDS] + [(i, m) for i in IDS for m in _methods(i)]
CASE_IDS = [f"{i}-{m or 'raw'}" for i, m in CASES]


def make(env_id: str, allocator: str | None, **kw):
    return gym.make(f"allocenvs:{env_id}", allocator=allocator, **kw)


def test_import_registers_the_issue_ids() -> None:
    assert allocenvs.__version__
    for env_id in ("DiffDrive-Alloc-v0", "ROV-Alloc-v0", "Quadrotor-Alloc-v0",
                   "CoopManipulators-Alloc-v0"):  # fmt: skip
        assert env_id in gym.registry


def test_prefix_form_works_in_a_fresh_interpreter() -> None:
    """``gym.make("allocenvs:...")`` needs no prior import (what subprocess vector envs do)."""
    code = (
        "import gymnasium as gym; e = gym.make('allocenvs:DiffDrive-Alloc-v0', allocator='wls');"
        "o, _ = e.reset(seed=0); print(e.step(e.action_space.sample())[4]['alloc_status'])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() in {"optimal", "saturated"}


@pytest.mark.parametrize(("env_id", "allocator"), CASES, ids=CASE_IDS)
def test_gymnasium_env_checker(env_id: str, allocator: str | None) -> None:
    env = make(env_id, allocator)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gym_check_env(env.unwrapped if allocator is None else env, skip_render_check=True)


@pytest.mark.parametrize(("env_id", "allocator"), CASES, ids=CASE_IDS)
def test_sb3_env_checker(env_id: str, allocator: str | None) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id, allocator)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sb3_check_env(env, warn=False, skip_render_check=True)


@pytest.mark.parametrize(("env_id", "allocator"), CASES, ids=CASE_IDS)
def test_info_contract_limits_and_determinism(env_id: str, allocator: str | None) -> None:
    runs = []
    for _ in range(2):
        env = make(env_id, allocator)
        obs, info = env.reset(seed=123)
        base = env.unwrapped
        assert isinstance(base, RobotEnv)
        u_min, u_max = base.actuator_limits
        assert base.dt > 0 and base.effectiveness_matrix().shape[1] == u_min.shape[0]
        env.action_space.seed(7)
        trace = [obs]
        infos = []
        for _ in range(25):
            B = base.effectiveness_matrix().copy()  # the B the step allocates with
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            assert ALLOC_KEYS <= set(info), ALLOC_KEYS - set(info)
            assert "state" in info and "reference" in info and "reward_terms" in info
            u = info["u"]
            assert np.all(u >= u_min) and np.all(u <= u_max)
            np.testing.assert_allclose(info["nu"], B @ u, atol=1e-9)
            assert info["vce"] == pytest.approx(np.linalg.norm(info["nu_d"] - info["nu"]), abs=1e-9)
            assert np.isfinite(reward)
            assert reward == pytest.approx(sum(info["reward_terms"].values()))
            trace.append(obs)
            infos.append(np.concatenate([info["u"], info["nu_d"], [info["vce"], reward]]))
            if terminated or truncated:
                break
        runs.append((np.array(trace), np.array(infos)))
    assert runs[0][0].shape == runs[1][0].shape
    assert np.array_equal(runs[0][0], runs[1][0])  # bit-identical observations
    assert np.array_equal(runs[0][1], runs[1][1])  # and commands, demands, errors, rewards


@pytest.mark.parametrize("env_id", IDS)
def test_bad_actions_are_value_errors(env_id: str) -> None:
    for allocator in (None, "wls"):
        env = make(env_id, allocator)
        env.reset(seed=0)
        n = env.action_space.shape[0]
        with pytest.raises(ValueError, match="finite"):
            env.step(np.full(n, np.nan, dtype=np.float32))
        with pytest.raises(ValueError, match="finite"):
            env.step(np.full(n, np.inf, dtype=np.float32))
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(n + 1, dtype=np.float32))


@pytest.mark.parametrize("env_id", IDS)
def test_out_of_range_actions_are_saturated(env_id: str) -> None:
    env = make(env_id, None)
    env.reset(seed=0)
    u_min, u_max = env.unwrapped.actuator_limits
    big = np.where(np.arange(u_min.size) % 2 == 0, u_max + 1e3, u_min - 1e3)
    info = env.step(big)[4]
    np.testing.assert_allclose(info["u"], np.where(big > u_max, u_max, u_min))
    assert np.all(info["saturated"])
    wrapped = make(env_id, "wls")
    wrapped.reset(seed=0)
    high = wrapped.action_space.high.astype(np.float64)
    info = wrapped.step(high * 10 + 1.0)[4]
    np.testing.assert_allclose(info["nu_d"], high, rtol=1e-6)  # clipped to the action space


def test_wrapper_rejects_foreign_envs_and_unknown_presets() -> None:
    with pytest.raises(TypeError, match="RobotEnv"):
        AllocationWrapper(gym.make("CartPole-v1"), "wls")
    with pytest.raises(ValueError, match="allocator_preset"):
        make("DiffDrive-Alloc-v0", "wls", allocator_preset="nonsense")
    with pytest.raises(ValueError, match="unknown allocator"):
        make("DiffDrive-Alloc-v0", "wsl")
    with pytest.raises(TypeError, match="allocator_kwargs given without an allocator"):
        make("DiffDrive-Alloc-v0", None, allocator_kwargs={"gamma": 1.0})


def test_human_render_runs_headless() -> None:
    import matplotlib

    matplotlib.use("Agg")
    env = make("DiffDrive-Alloc-v0", "wls", render_mode="human")
    env.reset(seed=0)
    assert env.render() is None
    env.step(env.action_space.sample())
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_render(env_id: str) -> None:
    env = make(env_id, "wls", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0  # something was drawn
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_reset_options_and_effectiveness_are_guarded(env_id: str) -> None:
    env = make(env_id, None)
    with pytest.raises(TypeError, match="unknown reset options"):
        env.reset(seed=0, options={"trajectroy": 2})
    with pytest.raises(ValueError, match="trajectory"):
        env.reset(seed=0, options={"trajectory": True})
    with pytest.raises(ValueError, match="trajectory"):
        env.reset(seed=0, options={"trajectory": 7})
    env.reset(seed=0, options={"trajectory": 2})
    B = env.unwrapped.effectiveness_matrix()
    before = B.copy()
    try:  # read-only, or a copy: either way the env's B cannot be changed from outside
        B[0, 0] += 1.0
    except ValueError as exc:
        assert "read-only" in str(exc)
    np.testing.assert_array_equal(env.unwrapped.effectiveness_matrix(), before)


def test_raw_plant_rejects_allocator_only_options() -> None:
    for kw in ({"allocator_preset": "thesis"}, {"demand_bounds": None}, {"demand_margin": 3.0}):
        with pytest.raises(TypeError, match="without an allocator"):
            make("DiffDrive-Alloc-v0", None, **kw)


def test_ready_allocator_must_match_the_plant() -> None:
    from allocenvs.allocation import make_allocator

    base = make("ROV-Alloc-v0", None).unwrapped
    B, (lo, hi) = base.effectiveness_matrix(), base.actuator_limits
    good = make_allocator("wls", B, lo, hi)
    env = make("ROV-Alloc-v0", good)
    env.reset(seed=0)
    info = env.step(env.action_space.high)[4]
    np.testing.assert_allclose(info["nu"], B @ info["u"], atol=1e-9)
    with pytest.raises(ValueError, match="actuator_limits"):
        make("ROV-Alloc-v0", make_allocator("wls", B, 10 * lo, 10 * hi))
    with pytest.raises(ValueError, match="effectiveness_matrix"):
        make("ROV-Alloc-v0", make_allocator("wls", 2 * B, lo, hi))
    with pytest.raises(TypeError, match="ready allocator"):
        make("ROV-Alloc-v0", good, allocator_kwargs={"gamma": 1.0})


def test_render_follows_the_task_after_reset() -> None:
    env = make("DiffDrive-Alloc-v0", "wls", render_mode="rgb_array")
    env.reset(seed=0, options={"trajectory": 1})
    first = env.render()
    env.reset(seed=0, options={"trajectory": 3})
    second = env.render()
    assert "trajectory 3" in env.unwrapped._renderer.setup["title"]
    assert first.shape == second.shape and not np.array_equal(first, second)
    env.close()
