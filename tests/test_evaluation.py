"""The one evaluation: scores anything with ``predict``, the same way for every robot."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.classical import AicardiController, controller_for
from agents.evaluation import evaluate_grid, run_episode


def test_run_episode_scores_match_a_hand_loop() -> None:
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="wls", demand_bounds=None)
    res = run_episode(AicardiController(), env, env_id="DiffDrive-Alloc-v0", trajectory=2,
                      keep_traces=True)  # fmt: skip
    obs, _ = env.reset(seed=0, options={"trajectory": 2})
    ctrl = AicardiController()
    vce, de, err = [], [], []
    while True:
        obs, _, term, trunc, info = env.step(ctrl.predict(obs)[0])
        vce.append(np.linalg.norm(info["nu_d"] - info["nu"]))
        n_d, n = info["nu_d"], info["nu"]
        de.append(np.linalg.norm(n_d / np.linalg.norm(n_d) - n / np.linalg.norm(n)))
        err.append(info["tracking_error"])
        if term or trunc:
            break
    assert res.steps == len(vce) == 500
    assert res.vce_max == pytest.approx(max(vce)) and res.vce_mean == pytest.approx(np.mean(vce))
    assert res.de_max == pytest.approx(max(de), abs=1e-9)
    assert res.rmse == pytest.approx(np.sqrt(np.mean(np.square(err))))
    assert res.traces["nu_d"].shape == (500, 2)
    assert set(res.row()) >= {"vce_max", "de_mean", "rmse", "allocator", "trajectory"}
    assert res.allocator == "wls" and res.preset == "default"


def test_any_predict_object_is_scored() -> None:
    class Still:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(2, dtype=np.float32), None

    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="dca")
    res = run_episode(Still(), env, trajectory=1, max_steps=30)
    assert res.steps == 30 and res.vce_max == 0.0 and res.de_max == 0.0
    assert res.final_error == pytest.approx(1.0)  # never moved from the start (§3.1)


def test_rov_metrics_are_the_thesis_samples() -> None:
    """D-01, D-10 (U-07): the ROV is scored on its 0.05 s samples from 0.45 s on."""
    env = gym.make("allocenvs:ROV-Alloc-v0", preset="thesis")
    ctrl = controller_for(env)
    res = run_episode(ctrl, env, trajectory=1, keep_traces=True, max_steps=2000)
    vce = res.traces["vce"]  # one per step; step k made its demand at t = k ms
    k = np.arange(vce.size)
    samples = (k >= 450) & (k % 50 == 0)
    assert res.vce_max == pytest.approx(vce[samples].max())
    assert res.vce_mean == pytest.approx(vce[samples].mean())
    assert vce[:450].max() > res.vce_max  # the start is what the window drops


def test_grid_and_controller_lookup() -> None:
    rows = evaluate_grid(["DiffDrive-Alloc-v0"], ["wls", "dca"], [1, 3], max_steps=20)
    assert [(r.allocator, r.trajectory) for r in rows] == [("wls", 1), ("wls", 3), ("dca", 1),
                                                           ("dca", 3)]  # fmt: skip
    with pytest.raises(TypeError, match="allocenvs environment"):
        controller_for(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="raw plant"):
        controller_for(gym.make("allocenvs:DiffDrive-Alloc-v0", allocator=None))
    with pytest.raises(ValueError, match="RescaleAction"):
        controller_for(gym.wrappers.RescaleAction(gym.make("allocenvs:DiffDrive-Alloc-v0"), -1, 1))
