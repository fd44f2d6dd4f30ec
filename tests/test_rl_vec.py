"""The SB3 adapter over the native vector env against the DummyVecEnv stack it replaces.

The reference is :func:`make_vec_env`'s ``vectorized="dummy"`` stack: per env
``gym.make`` -> ``EpisodeMetrics`` -> SB3's ``Monitor`` -> ``RescaleAction``
(-> ``BodyFrameErrors``), each stepping its own ``RobotEnv``.  Equal means:
the same observations, rewards and dones, and per env the same ``info`` keys
with every value within 1e-12 (``terminal_observation``, ``TimeLimit.truncated``,
the episode scores, ``episode`` but its wall-clock ``t``), over episodes that end
(a short ``duration``; the quadrotor's raw plant also crashes, ending episodes
by termination), and the same Monitor files.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

import allocenvs  # noqa: F401  (registers the ids)
from allocenvs.agents.rl.config import load_hyperparams
from allocenvs.agents.rl.envs import EPISODE_METRICS, BodyFrameErrors, EpisodeMetrics
from allocenvs.agents.rl.training import make_vec_env, monitor_kwargs
from allocenvs.agents.rl.vec import NativeVecEnv, native_plan

N = 3
SHORT = {"duration": 1.0}


def _pair(env_id: str, alloc: str, seed: int = 5, n: int = N, **kw: Any) -> tuple[Any, Any]:
    hp = load_hyperparams("ppo", env_id)
    args: dict[str, Any] = {"n_envs": n, "seed": seed, "normalize": False, "env_kwargs": SHORT}
    args.update(kw)
    ref = make_vec_env(env_id, alloc, hp, vectorized="dummy", **args)
    vec = make_vec_env(env_id, alloc, hp, vectorized="native", **args)
    assert isinstance(ref.unwrapped, DummyVecEnv) and isinstance(vec.unwrapped, NativeVecEnv)
    return ref, vec


def _close(x: Any, y: Any, where: str) -> None:
    if isinstance(x, dict):
        assert isinstance(y, dict) and set(x) == set(y), f"{where}: {set(x) ^ set(y)}"
        for key in x:
            _close(x[key], y[key], f"{where}.{key}")
    elif x is None or isinstance(x, str | bool):
        assert x == y and type(x) is type(y), f"{where}: {x!r} != {y!r}"
    else:
        np.testing.assert_allclose(
            np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64),
            rtol=1e-12, atol=1e-12, err_msg=where,
        )  # fmt: skip


def _same_step(ref_out: Any, vec_out: Any, t: int) -> list[dict[str, Any]]:
    """One step's outputs equal; the episodes that ended (the reference's infos)."""
    (o1, r1, d1, i1), (o2, r2, d2, i2) = ref_out, vec_out
    assert o1.dtype == o2.dtype and r1.dtype == r2.dtype and d1.dtype == d2.dtype
    np.testing.assert_allclose(o2, o1, rtol=1e-12, atol=1e-12, err_msg=f"obs, step {t}")
    np.testing.assert_array_equal(r2, r1, err_msg=f"rewards, step {t}")
    np.testing.assert_array_equal(d2, d1, err_msg=f"dones, step {t}")
    ended = []
    for e, (a, b) in enumerate(zip(i1, i2, strict=True)):
        assert set(a) == set(b), f"step {t} env {e}: {sorted(set(a) ^ set(b))}"
        for key in a:
            if key == "episode":
                ea, eb = dict(a[key]), dict(b[key])
                assert ea.pop("t") >= 0 and eb.pop("t") >= 0
                _close(ea, eb, f"step {t} env {e} episode")
            else:
                _close(a[key], b[key], f"step {t} env {e} {key}")
        assert "TimeLimit.truncated" in b
        if d1[e]:
            assert "terminal_observation" in b and "episode" in b
            ended.append(a)
    return ended


def _run(env_id: str, alloc: str, steps: int, scale: float = 1.0, seed: int = 5) -> list[Any]:
    ref, vec = _pair(env_id, alloc, seed)
    np.testing.assert_array_equal(vec.reset(), ref.reset())
    rng = np.random.default_rng(seed)
    n_act = ref.action_space.shape[0]
    ended: list[dict[str, Any]] = []
    for t in range(steps):
        action = np.clip(scale * rng.standard_normal((N, n_act)), -1, 1).astype(np.float32)
        ended += _same_step(ref.step(action), vec.step(action), t)
    ref.close()
    vec.close()
    return ended


@pytest.mark.parametrize(
    ("env_id", "alloc"),
    [
        ("Quadrotor-Alloc-v0", "wls"),
        ("ROV-Alloc-v0", "wls"),
        ("ROV-Alloc-v0", "raw"),
        ("Quadrotor-Alloc-v0", "none"),
        ("DiffDrive-Alloc-v0", "wls"),
    ],
)
def test_the_adapter_gives_the_dummy_stacks_episodes(env_id: str, alloc: str) -> None:
    # 1 s: 50 steps of 0.02 s (quadrotor), 20 of 0.05 s (ROV), 10 of 0.1 s (Roomba)
    steps = {"Quadrotor-Alloc-v0": 130, "ROV-Alloc-v0": 45, "DiffDrive-Alloc-v0": 25}[env_id]
    ended = _run(env_id, alloc, steps, scale=0.3)
    assert len(ended) >= 2 * N
    keywords = monitor_kwargs(load_hyperparams("ppo", env_id))["info_keywords"]
    for info in ended:  # every score of EpisodeMetrics in the info, the keywords in the episode
        assert set(EPISODE_METRICS) <= set(info) and set(keywords) <= set(info["episode"])


def test_terminations_and_truncations_both_match() -> None:
    """The raw quadrotor under random commands crashes: episodes end both ways."""
    ended = _run("Quadrotor-Alloc-v0", "raw", 160)
    truncated = [i["TimeLimit.truncated"] for i in ended]
    assert any(truncated) and not all(truncated)
    crashed = [i for i in ended if not i["TimeLimit.truncated"]]
    assert all(i["diverged"] and i["termination"] for i in crashed)


def test_monitor_files_and_vecnormalize_match(tmp_path: Path) -> None:
    env_id = "ROV-Alloc-v0"
    hp = load_hyperparams("ppo", env_id)
    ref, vec = (
        make_vec_env(
            env_id,
            "wls",
            hp,
            n_envs=2,
            seed=11,
            env_kwargs=SHORT,
            vectorized=how,
            monitor_dir=tmp_path / folder,
        )
        for how, folder in (("dummy", "old"), ("native", "new"))
    )
    assert isinstance(ref, VecNormalize) and isinstance(vec.venv, NativeVecEnv)
    np.testing.assert_allclose(vec.reset(), ref.reset(), rtol=1e-6, atol=1e-6)
    rng = np.random.default_rng(0)
    for t in range(45):
        action = np.clip(0.3 * rng.standard_normal((2, 3)), -1, 1).astype(np.float32)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ref.step(action), vec.step(action)
        np.testing.assert_array_equal(o2, o1, err_msg=f"step {t}")
        np.testing.assert_array_equal(r2, r1, err_msg=f"step {t}")
        np.testing.assert_array_equal(d2, d1)
        for a, b in zip(i1, i2, strict=True):
            if "terminal_observation" in a:  # normalised by VecNormalize in both
                np.testing.assert_array_equal(b["terminal_observation"], a["terminal_observation"])
    ref.close()
    vec.close()
    keywords = monitor_kwargs(load_hyperparams("ppo", env_id))["info_keywords"]
    for rank in range(2):
        files = [tmp_path / d / f"{rank}.monitor.csv" for d in ("old", "new")]
        heads, bodies = [], []
        for f in files:
            with open(f) as fh:
                heads.append(json.loads(fh.readline()[1:]))
                bodies.append(list(csv.DictReader(fh)))
        assert heads[0]["env_id"] == heads[1]["env_id"] == "ROV-Alloc-v0"
        assert len(bodies[0]) == len(bodies[1]) == 2
        for a, b in zip(*bodies, strict=True):
            assert list(a) == list(b) == ["r", "l", "t", *keywords]
            assert {k: v for k, v in a.items() if k != "t"} == {
                k: v for k, v in b.items() if k != "t"
            }


def test_seeds_and_options_reach_the_resets() -> None:
    ref, vec = _pair("ROV-Alloc-v0", "wls", seed=3)
    first = vec.reset()
    np.testing.assert_array_equal(first, ref.reset())
    vec.seed(3)
    np.testing.assert_array_equal(vec.reset(), first)  # the same seed: the same tasks
    vec.seed(4)
    assert not np.array_equal(vec.reset(), first)
    # per-env options, used once: env 1 on the thesis trajectory 1
    for v in (ref, vec):
        v.seed(3)
        v.set_options([{}, {"trajectory": 1}, {}])
    np.testing.assert_array_equal(vec.reset(), ref.reset())
    assert vec.get_attr("current_trajectory") == ref.get_attr("current_trajectory")
    assert vec.get_attr("current_trajectory", indices=[1]) == [1]
    ref.close()
    vec.close()


def test_the_adapter_is_a_sane_vecenv() -> None:
    from gymnasium.wrappers import RescaleAction
    from stable_baselines3.common.monitor import Monitor

    ref, vec = _pair("ROV-Alloc-v0", "wls")
    assert vec.num_envs == N and vec.render_mode is None
    assert vec.observation_space == ref.observation_space
    assert vec.action_space == ref.action_space
    obs = vec.reset()
    assert obs.shape == (N, 30) and obs.dtype == np.float32
    assert all(vec.observation_space.contains(o) for o in obs)
    assert len(vec.reset_infos) == N and "state" in vec.reset_infos[0]
    for wrapper in (Monitor, EpisodeMetrics, RescaleAction, BodyFrameErrors):
        assert vec.env_is_wrapped(wrapper) == ref.env_is_wrapped(wrapper) == [True] * N
    assert vec.get_attr("control_dt") == ref.get_attr("control_dt") == [0.05] * N
    assert vec.env_method("diverged") == ref.env_method("diverged")
    with pytest.raises(NotImplementedError):
        vec.env_method("diverged", indices=[0])
    obs, rew, done, infos = vec.step(np.zeros((N, 3), dtype=np.float32))
    assert rew.shape == done.shape == (N,) and len(infos) == N
    ref.close()
    vec.close()


def test_make_vec_env_picks_the_native_stack_where_it_exists() -> None:
    for env_id, alloc in (("Quadrotor-Alloc-v0", "raw"), ("ROV-Alloc-v0", "none")):
        hp = load_hyperparams("ppo", env_id)
        venv = make_vec_env(env_id, alloc, hp, n_envs=2)
        assert isinstance(venv, VecNormalize) and isinstance(venv.venv, NativeVecEnv)
        venv.close()
    hp = load_hyperparams("ppo", "ROV-Alloc-v0")
    venv = make_vec_env("ROV-Alloc-v0", "dca", hp, n_envs=1, normalize=False)
    assert isinstance(venv, DummyVecEnv)  # no batched dca: the DummyVecEnv stack
    with pytest.raises(ValueError, match="no native vector env"):
        make_vec_env("ROV-Alloc-v0", "dca", hp, n_envs=1, vectorized="native")
    with pytest.raises(ValueError, match="vectorized must be one of"):
        make_vec_env("ROV-Alloc-v0", "wls", hp, vectorized="subproc")
    hp_arms = load_hyperparams("ppo", "CoopManipulators-Alloc-v0")
    arms = make_vec_env("CoopManipulators-Alloc-v0", "sla", hp_arms, n_envs=1)
    assert isinstance(arms.venv, DummyVecEnv)
    arms.close()


def test_native_plan_takes_only_the_stack_it_reproduces() -> None:
    hp = load_hyperparams("ppo", "ROV-Alloc-v0")
    plan = native_plan("ROV-Alloc-v0", "wls", hp, {"duration": 2.0}, {})
    assert not isinstance(plan, str)
    assert plan.body_frame and plan.rescale
    assert plan.make_kwargs == {"trajectory": "random", "control_dt": 0.05, "physics_dt": 0.001,
                                "duration": 2.0, "allocator": "wls"}  # fmt: skip
    # the gym.make keywords win over rl_task's, as rl_task merges them
    plan = native_plan("ROV-Alloc-v0", "wls", hp, {"control_dt": 0.1}, {})
    assert not isinstance(plan, str) and plan.make_kwargs["control_dt"] == 0.1
    assert "rl_task" in str(native_plan("ROV-Alloc-v0", "wls", {}, {}, {}))
    quad = load_hyperparams("ppo", "Quadrotor-Alloc-v0")
    body = {
        **quad,
        "env_wrapper": [*quad["env_wrapper"], "allocenvs.agents.rl.envs.BodyFrameErrors"],
    }
    assert "for the ROV" in str(native_plan("Quadrotor-Alloc-v0", "wls", body, {}, {}))
    other = {**quad, "env_wrapper": [*quad["env_wrapper"], "gymnasium.wrappers.ClipAction"]}
    assert "lacks" in str(native_plan("Quadrotor-Alloc-v0", "wls", other, {}, {}))
    assert "lacks" in str(
        native_plan("Quadrotor-Alloc-v0", "wls", quad, {}, {"reset_keywords": ("x",)})
    )
    assert "no native" in str(native_plan("CoopManipulators-Alloc-v0", "sla", quad, {}, {}))


def test_ppo_learns_on_the_adapter(tmp_path: Path) -> None:
    from allocenvs.agents.rl.config import RunConfig
    from allocenvs.agents.rl.training import _callbacks, build_model

    hp = {**load_hyperparams("ppo", "Quadrotor-Alloc-v0"), "n_steps": 64, "batch_size": 64}
    venv = make_vec_env("Quadrotor-Alloc-v0", "wls", hp, n_envs=4, seed=0,
                        monitor_dir=tmp_path, env_kwargs=SHORT)  # fmt: skip
    assert isinstance(venv.venv, NativeVecEnv)
    model = build_model(RunConfig("Quadrotor-Alloc-v0", "wls", hyperparams=hp), venv, tmp_path)
    model.learn(512, callback=_callbacks(hp))
    assert model.num_timesteps >= 512
    keywords = monitor_kwargs(hp)["info_keywords"]
    assert model.ep_info_buffer and set(keywords) <= set(model.ep_info_buffer[0])
    venv.close()
    assert len(list(tmp_path.glob("*.monitor.csv"))) == 4


def test_a_step_info_is_a_dict_to_its_readers() -> None:
    import copy
    import pickle

    from allocenvs.agents.rl.vec import _EnvInfo

    ref, vec = _pair("ROV-Alloc-v0", "wls")
    ref.reset()
    vec.reset()
    eager = ref.step(np.zeros((N, 3), dtype=np.float32))[3][1]  # the DummyVecEnv's dict
    _, _, _, infos = vec.step(np.zeros((N, 3), dtype=np.float32))
    info = infos[1]
    assert isinstance(info, dict) and isinstance(info, _EnvInfo)
    assert "vce" in info and "episode" not in info and info.get("episode") is None
    assert info.get("nope", 7) == 7 and "final_obs" not in info
    with pytest.raises(KeyError):
        info["terminal_observation"]
    assert info["TimeLimit.truncated"] is False
    for other in (dict(info), copy.deepcopy(info), pickle.loads(pickle.dumps(info)), info.copy()):
        assert type(other) is dict and set(other) == set(eager)
    assert set(info) == set(eager) and len(info) == len(eager)
    assert info.pop("vce") == eager["vce"] and "vce" not in info.keys()
    ref.close()
    vec.close()


def test_the_speed_stage_times_both_stacks(tmp_path: Path) -> None:
    import yaml

    from allocenvs.agents.rl.config import hyperparams_file
    from allocenvs.agents.rl.speed import ppo_speed

    table = yaml.safe_load(hyperparams_file("ppo").read_text())
    for key, entry in table.items():
        if not key.startswith("_"):
            entry.update(n_envs=2, n_steps=16, batch_size=32, n_epochs=1)
    path = tmp_path / "ppo.yml"
    path.write_text(yaml.safe_dump(table))
    rows = ppo_speed(["ROV-Alloc-v0", "CoopManipulators-Alloc-v0"], steps=32, hyperparams=path,
                     runs=["shipped", "shipped native"], repeats=2)  # fmt: skip
    rov, arms = rows
    assert rov["shipped steps/s"] > 0 and rov["shipped native steps/s"] > 0
    assert rov["native ratio"] > 0
    assert arms["shipped native steps/s"] == arms["native ratio"] == ""  # no native arms
    assert "ratio" not in rov  # no SB3-defaults run asked for
    with pytest.raises(ValueError, match="runs must be among"):
        ppo_speed(["ROV-Alloc-v0"], runs=["fast"])
    with pytest.raises(ValueError, match="repeats"):
        ppo_speed(["ROV-Alloc-v0"], repeats=0)


def test_the_metrics_callback_sums_the_same_on_both_stacks() -> None:
    from allocenvs.agents.rl.callbacks import AllocationMetricsCallback
    from allocenvs.agents.rl.vec import shared_batch

    ref, vec = _pair("ROV-Alloc-v0", "wls")
    ref.reset()
    vec.reset()
    callbacks = [AllocationMetricsCallback(), AllocationMetricsCallback()]
    rng = np.random.default_rng(1)
    fast = 0
    for _ in range(45):
        action = np.clip(0.3 * rng.standard_normal((N, 3)), -1, 1).astype(np.float32)
        for cb, venv in zip(callbacks, (ref, vec), strict=True):
            infos = venv.step(action)[3]
            fast += venv is vec and shared_batch(infos) is not None
            cb.locals = {"infos": infos}
            cb._on_step()
    a, b = callbacks
    assert 0 < fast < 45  # the batched path, and the per-env one where episodes ended
    assert (a._n, a._sat) == (b._n, b._sat) and a._n == 45 * N
    assert (a._vce, a._de) == (b._vce, b._de)  # the same additions in the same order
    assert list(a._episodes) == list(b._episodes) and len(a._episodes) == 2 * N
    ref.close()
    vec.close()
