"""The one evaluation: scores anything with ``predict``, the same way for every robot."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from agents.classical import AicardiController, controller_for
from agents.evaluation import evaluate_grid, run_episode


def test_run_episode_scores_match_a_hand_loop() -> None:
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="wls", demand_bounds=None)
    res = run_episode(AicardiController(), env, env_id="DiffDrive-Alloc-v0", allocator="wls",
                      trajectory=2, keep_traces=True)  # fmt: skip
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


def test_any_predict_object_is_scored() -> None:
    class Still:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(2, dtype=np.float32), None

    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="dca")
    res = run_episode(Still(), env, trajectory=1, max_steps=30)
    assert res.steps == 30 and res.vce_max == 0.0 and res.de_max == 0.0
    assert res.final_error == pytest.approx(1.0)  # never moved from the start (SPEC §3.4)


def test_skip_drops_leading_samples() -> None:
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="none", demand_bounds=None)
    full = run_episode(AicardiController(), env, trajectory=1, keep_traces=True, max_steps=40)
    cut = run_episode(AicardiController(), env, trajectory=1, skip=10, max_steps=40)
    assert cut.vce_max == pytest.approx(full.traces["vce"][10:].max())


def test_grid_and_controller_lookup() -> None:
    rows = evaluate_grid(["DiffDrive-Alloc-v0"], ["wls", "dca"], [1, 3], max_steps=20)
    assert [(r.allocator, r.trajectory) for r in rows] == [("wls", 1), ("wls", 3), ("dca", 1),
                                                           ("dca", 3)]  # fmt: skip
    with pytest.raises(ValueError, match="no classical controller"):
        controller_for("CartPole-v1")
