"""The native vector env against N single envs (Gymnasium's SyncVectorEnv over gym.make).

The reference is independent of the batched kernel: every single env steps
through its own ``RobotEnv.step`` and Gymnasium batches the results.  Equal
means: the same keys and ``_key`` masks, and every masked value within 1e-12.
"""

from __future__ import annotations

import subprocess
import sys
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import allocenvs  # noqa: F401  (registers the ids)
from allocenvs.envs.vector import NATIVE_ALLOCATORS, AllocVectorEnv, native_support

NATIVE_IDS = ("Quadrotor-Alloc-v0", "ROV-Alloc-v0", "DiffDrive-Alloc-v0")
N = 3


class _Options(gym.Wrapper[Any, Any, Any, Any]):
    """Give every reset of a single env the reset options the vector env gives its robot."""

    def __init__(self, env: gym.Env[Any, Any], options: dict[str, Any]) -> None:
        super().__init__(env)
        self._options = options

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        return self.env.reset(seed=seed, options={**self._options, **(options or {})})


def _pair(
    env_id: str,
    mode: AutoresetMode,
    reset_options: list[dict[str, Any]] | None = None,
    n: int = N,
    **kwargs: Any,
) -> tuple[Any, SyncVectorEnv]:
    vec = gym.make_vec(
        f"allocenvs:{env_id}", num_envs=n, vectorization_mode="vector_entry_point",
        autoreset_mode=mode, reset_options=reset_options, **kwargs,
    )  # fmt: skip
    opts = reset_options or [{} for _ in range(n)]

    def maker(i: int) -> Any:
        return lambda: _Options(gym.make(f"allocenvs:{env_id}", **kwargs), opts[i])

    ref = SyncVectorEnv([maker(i) for i in range(n)], autoreset_mode=mode)
    return vec, ref


def assert_same(a: Any, b: Any, where: str = "") -> None:
    """Same structure, masks and (masked) values, floats within 1e-12."""
    if isinstance(a, dict):
        assert isinstance(b, dict), where
        keys_a = {k for k in a if not k.startswith("_")}
        keys_b = {k for k in b if not k.startswith("_")}
        assert keys_a == keys_b, f"{where}: keys differ: {sorted(keys_a ^ keys_b)}"
        for key in keys_a:
            mask_a, mask_b = a[f"_{key}"], b[f"_{key}"]
            np.testing.assert_array_equal(mask_a, mask_b, err_msg=f"{where}{key} mask")
            va, vb = a[key], b[key]
            if isinstance(va, dict):
                assert_same(va, vb, f"{where}{key}.")
                continue
            for i in np.flatnonzero(mask_a):
                x, y = va[i], vb[i]
                if x is None or isinstance(x, str | list | dict):
                    assert x == y, f"{where}{key}[{i}]: {x!r} != {y!r}"
                else:
                    np.testing.assert_allclose(
                        np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64),
                        rtol=1e-12, atol=1e-12, err_msg=f"{where}{key}[{i}]",
                    )  # fmt: skip
                    assert np.asarray(x).dtype == np.asarray(y).dtype, f"{where}{key} dtype"
    else:
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and a.shape == b.shape, where
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=where)


def _actions(space: gym.spaces.Box, rng: np.random.Generator, n: int) -> np.ndarray:
    """Demands across the action space, a share beyond what the actuators reach; where the
    space is unbounded (the thesis preset), normal draws with now and then a huge one."""
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    if np.all(np.isfinite(low)) and np.all(np.isfinite(high)):
        a = rng.uniform(low, high, (n, *space.shape))
    else:
        a = rng.normal(0.0, 5.0, (n, *space.shape))
        a[rng.uniform(size=a.shape) < 0.05] *= 1e12  # the demand policy's scaled path
    return a.astype(np.float32)


def _run(vec: Any, ref: Any, steps: int, seed: int = 7) -> int:
    """Step both with the same actions; returns how many episode ends were crossed."""
    (obs_v, info_v), (obs_r, info_r) = vec.reset(seed=seed), ref.reset(seed=seed)
    assert_same(obs_v, obs_r, "reset obs")
    assert_same(info_v, info_r, "reset info ")
    rng = np.random.default_rng(seed)
    ends = 0
    for t in range(steps):
        a = _actions(vec.single_action_space, rng, vec.num_envs)
        out_v, out_r = vec.step(a), ref.step(a)
        for name, x, y in zip(("obs", "reward", "terminated", "truncated"), out_v, out_r,
                              strict=False):  # fmt: skip
            assert_same(x, y, f"step {t} {name}")
        assert_same(out_v[4], out_r[4], f"step {t} info ")
        ends += int(np.sum(out_v[2] | out_v[3]))
    return ends


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize("allocator", NATIVE_ALLOCATORS)
@pytest.mark.parametrize("env_id", NATIVE_IDS)
def test_vector_env_equals_single_envs(env_id: str, allocator: str | None, mode: Any) -> None:
    # 40 steps an episode: truncations and (random demands) divergences; the Roomba at its
    # 0.1 s with two physics sub-steps, reaching waypoints with a generous epsilon
    extra = {"physics_dt": 0.05, "epsilon": 1.0} if env_id.startswith("DiffDrive") else {}
    dt = 0.1 if extra else 1e-3
    vec, ref = _pair(env_id, mode, allocator=allocator, duration=40 * dt, **extra)
    assert isinstance(vec, AllocVectorEnv)
    assert vec.metadata["autoreset_mode"] == mode
    assert _run(vec, ref, 100) >= N  # several resets inside the run


@pytest.mark.parametrize("allocator", NATIVE_ALLOCATORS)
@pytest.mark.parametrize("env_id", NATIVE_IDS)
def test_vector_env_equals_single_envs_rl_task(env_id: str, allocator: str | None) -> None:
    # the RL settings: random tasks (seeded per robot), a coarse control period
    vec, ref = _pair(env_id, AutoresetMode.SAME_STEP, allocator=allocator, control_dt=0.02,
                     duration=0.5, trajectory="random")  # fmt: skip
    assert _run(vec, ref, 60, seed=11) >= N


@pytest.mark.parametrize("env_id", NATIVE_IDS)
def test_vector_env_equals_single_envs_thesis_preset(env_id: str) -> None:
    # unbounded demands, some beyond the demand limit (solved scaled down)
    dt = 0.1 if env_id.startswith("DiffDrive") else 1e-3
    vec, ref = _pair(env_id, AutoresetMode.NEXT_STEP, allocator="wls", preset="thesis",
                     duration=30 * dt)  # fmt: skip
    _run(vec, ref, 70)


@pytest.mark.parametrize("env_id", NATIVE_IDS)
def test_fault_in_one_robot_mid_batch(env_id: str) -> None:
    faults: list[dict[str, Any]] = [
        {},
        {"faults": [{"actuator": 1, "time": 0.01, "u_min": 0.0, "u_max": 0.0}]},
        {"faults": [{"actuator": 0, "time": 0.02, "effectiveness": 0.5}], "faults_known": False},
        {"faults": [{"actuator": 2, "time": 0.015, "effectiveness": 0.3}]},
    ]
    if env_id.startswith("DiffDrive"):  # two wheels; faults at 1-2 s of 0.1 s steps
        faults = [{}, *[{**f, "faults": [{**f["faults"][0], "actuator": j % 2,
                                          "time": 10 * f["faults"][0]["time"] * 10}]}
                        for j, f in enumerate(faults[1:])]]  # fmt: skip
    kw = (
        {"duration": 5.0, "terminate_at_goal": True}
        if env_id.startswith("DiffDrive")
        else {"duration": 0.05}
    )
    vec, ref = _pair(env_id, AutoresetMode.NEXT_STEP, reset_options=faults, n=4,
                     allocator="wls", **kw)  # fmt: skip
    _run(vec, ref, 120)
    # robot 0 has no fault: it matches a run of its own
    solo, _ = _pair(env_id, AutoresetMode.NEXT_STEP, n=1, allocator="wls", **kw)
    vec.reset(seed=3)
    solo.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = _actions(vec.single_action_space, rng, 4)
        o4, *_, info4 = vec.step(a)
        o1, *_, info1 = solo.step(a[:1])
        np.testing.assert_array_equal(o4[0], o1[0])
        assert "faults" in info4 and not info4["_faults"][0] and info4["_faults"][1]
        assert "faults" not in info1


@pytest.mark.parametrize("allocator", NATIVE_ALLOCATORS)
def test_nan_action_names_the_env_and_moves_nothing(allocator: str | None) -> None:
    vec, ref = _pair("Quadrotor-Alloc-v0", AutoresetMode.NEXT_STEP, allocator=allocator)
    vec.reset(seed=0)
    ref.reset(seed=0)
    rng = np.random.default_rng(1)
    a = _actions(vec.single_action_space, rng, N)
    bad = a.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"actions\[2\] \(env 2\)"):
        vec.step(bad)
    if allocator is None:
        bad[2, 1] = np.inf  # the raw plant's command must be finite
        with pytest.raises(ValueError, match=r"actions\[2\].*finite"):
            vec.step(bad)
    # nothing moved: the next step equals the reference's first
    out_v, out_r = vec.step(a), ref.step(a)
    assert_same(out_v[0], out_r[0], "obs after the refused step")
    assert_same(out_v[4], out_r[4], "info after the refused step ")


def test_reset_mask_resets_only_the_masked() -> None:
    vec, ref = _pair("ROV-Alloc-v0", AutoresetMode.NEXT_STEP, allocator="pinv")
    vec.reset(seed=4)
    ref.reset(seed=4)
    rng = np.random.default_rng(2)
    for _ in range(5):
        a = _actions(vec.single_action_space, rng, N)
        vec.step(a)
        ref.step(a)
    mask = np.array([False, True, False])
    out_v = vec.reset(seed=[None, 9, None], options={"reset_mask": mask})
    out_r = ref.reset(seed=[None, 9, None], options={"reset_mask": mask.copy()})
    assert_same(out_v[1], out_r[1], "masked reset info ")
    np.testing.assert_array_equal(out_v[0][1], out_r[0][1])
    a = _actions(vec.single_action_space, rng, N)
    assert_same(vec.step(a)[4], ref.step(a)[4], "after a masked reset ")


_DIGEST = """
import hashlib, numpy as np, gymnasium as gym, allocenvs
v = gym.make_vec("allocenvs:Quadrotor-Alloc-v0", num_envs=4,
                 vectorization_mode="vector_entry_point", allocator="wls",
                 control_dt=0.02, duration=0.3, trajectory="random")
h = hashlib.sha256()
o, _ = v.reset(seed=5)
h.update(o.tobytes())
rng = np.random.default_rng(0)
sp = v.single_action_space
for _ in range(40):
    o, r, te, tr, info = v.step(rng.uniform(sp.low, sp.high, (4, 4)).astype(np.float32))
    for x in (o, r, te, tr, info["u"], info["vce"]):
        h.update(np.ascontiguousarray(x).tobytes())
print(h.hexdigest())
"""


def test_same_seed_same_run_across_processes() -> None:
    digests = {
        subprocess.run([sys.executable, "-c", _DIGEST], check=True, capture_output=True,
                       text=True).stdout.strip()
        for _ in range(2)
    }  # fmt: skip
    assert len(digests) == 1 and len(next(iter(digests))) == 64
    # and a different seed gives a different run (the digest is not of constants)
    other = _DIGEST.replace("seed=5", "seed=6")
    out = subprocess.run([sys.executable, "-c", other], check=True, capture_output=True,
                         text=True).stdout.strip()  # fmt: skip
    assert out not in digests


def test_render_draws_robot_zero() -> None:
    vec, ref = _pair("ROV-Alloc-v0", AutoresetMode.NEXT_STEP, n=2, allocator="wls",
                     render_mode="rgb_array")  # fmt: skip
    vec.reset(seed=0)
    ref.reset(seed=0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        a = _actions(vec.single_action_space, rng, 2)
        vec.step(a)
        ref.step(a)
    frame = vec.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3
    np.testing.assert_array_equal(frame, ref.envs[0].render())


def test_support_and_fallback() -> None:
    assert native_support("Quadrotor-Alloc-v0", "wls")
    assert native_support("ROV-Alloc-v0", None)
    assert native_support("ROV-Alloc-v0", "none")  # pinv's alias
    assert not native_support("ROV-Alloc-v0", "osqp")
    assert not native_support("CoopManipulators-Alloc-v0", "sla")
    # where there is no kernel, make_vec still works: Gymnasium's SyncVectorEnv
    for env_id, alloc in [("ROV-Alloc-v0", "osqp"), ("CoopManipulators-Alloc-v0", "sla"),
                          ("DiffDrive-Alloc-v0", "dca")]:  # fmt: skip
        env = gym.make_vec(f"allocenvs:{env_id}", num_envs=2, allocator=alloc)
        assert isinstance(env, SyncVectorEnv)
        env.close()
    # the id's own allocator when none is named
    vec = gym.make_vec("allocenvs:Quadrotor-Alloc-v0", num_envs=2)
    assert isinstance(vec, AllocVectorEnv)
    assert type(vec.robots[0].allocator).__name__ == "WLS"


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="no batched kernel"):
        AllocVectorEnv("ROV-Alloc-v0", 2, allocator="osqp")
    with pytest.raises(ValueError, match="num_envs"):
        AllocVectorEnv("ROV-Alloc-v0", 0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        AllocVectorEnv("ROV-Alloc-v0", 2, autoreset_mode="Disabled")
    with pytest.raises(ValueError, match="autoreset_mode"):
        AllocVectorEnv("ROV-Alloc-v0", 2, autoreset_mode="sometimes")
    with pytest.raises(ValueError, match="reset_options"):
        AllocVectorEnv("ROV-Alloc-v0", 2, reset_options=[{}])
    with pytest.raises(ValueError, match="render_mode"):
        AllocVectorEnv("ROV-Alloc-v0", 2, render_mode="rgb_array_list")
    with pytest.raises(TypeError, match="reset_options"):
        gym.make_vec("allocenvs:ROV-Alloc-v0", num_envs=2, allocator="osqp", reset_options={})
    vec = AllocVectorEnv("ROV-Alloc-v0", 2)
    with pytest.raises(gym.error.ResetNeeded):
        vec.step(np.zeros((2, 3), np.float32))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions has shape \(3, 3\), expected \(2, 3\)"):
        vec.step(np.zeros((3, 3), np.float32))
    with pytest.raises(TypeError, match="reset_mask"):
        vec.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ValueError, match="seed"):
        vec.reset(seed=[1, 2, 3])
    with pytest.raises(TypeError, match="unknown reset options"):
        vec.reset(options={"trajectori": 1})


def test_call_and_attributes() -> None:
    vec = AllocVectorEnv("Quadrotor-Alloc-v0", 2, allocator="wls", duration=0.05)
    vec.reset(seed=0)
    for _ in range(10):
        vec.step(np.tile(vec.single_action_space.high * 0.1, (2, 1)))
    times = vec.call("time")
    assert times == pytest.approx((0.01, 0.01))
    assert vec.get_attr("preset") == ("default", "default")
    vec.set_attr("divergence_distance", 1e-6)  # the kernel reads it: the next step diverges
    assert vec.robots[1].divergence_distance == 1e-6
    assert vec.step(np.zeros((2, 4), np.float32))[2].all()
    with pytest.raises(ValueError, match="one value for every robot"):
        vec.set_attr("divergence_distance", [1.0, 2.0])
    assert vec.step_diverged.shape == (2,)
    vec.close()
