"""The one episode runner against episodes stepped and scored by hand.

Each test steps the same env with the same policy in a plain loop, computes the
scores from ``info`` with numpy by their definitions (VCE, eq. 2.56; DE, eq.
2.57; the env's samples; divergence at any step) and compares them with
:func:`allocenvs.agents.episode.run_episode`'s :class:`~allocenvs.agents.episode.Score`.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from allocenvs.agents.classical import AicardiController, controller_for
from allocenvs.agents.episode import SCORE_COLUMNS, Task, _steps_are_the_robots, run_episode
from allocenvs.agents.evaluation import TASK_COLUMNS, classical_grid
from allocenvs.agents.metrics import MetricAccumulator


def _hand_scores(env: gym.Env[Any, Any], policy: Any, options: dict[str, Any], start: int = 0,
                 every: int = 1) -> dict[str, Any]:  # fmt: skip
    """The scores of one episode from a plain loop over ``info`` (samples: ``k >= start``,
    ``k % every == 0``)."""
    robot = env.unwrapped
    policy.reset()
    obs, _ = env.reset(seed=0, options=options)
    lo, hi = robot.actuator_limits
    reach = np.maximum(np.abs(lo), np.abs(hi))
    vce, de, err, sat, effort, lost = [], [], [], [], [], []
    total, k, done = 0.0, 0, False
    info: dict[str, Any] = {}
    while not done:
        action, _ = policy.predict(obs, episode_start=np.array([k == 0]))
        obs, reward, term, trunc, info = env.step(action)
        total += reward
        lost.append(robot.diverged())
        if k >= start and k % every == 0:
            n_d, n = np.asarray(info["nu_d"]), np.asarray(info["nu"])
            vce.append(np.linalg.norm(n_d - n))
            a, b = np.linalg.norm(n_d), np.linalg.norm(n)
            # U-06: a zero demand has no direction error; a zero B u counts as direction 0
            if a < 1e-12:
                de.append(0.0)
            else:
                de.append(np.linalg.norm(n_d / a - (n / b if b >= 1e-12 else 0.0)))
            err.append(info["tracking_error"])
            sat.append(bool(np.any(info["saturated"])))
            effort.append(np.max(np.abs(info["u"]) / reach))
        k += 1
        done = term or trunc
    return {
        "return": total,
        "vce_max": max(vce),
        "vce_mean": np.mean(vce),
        "de_max": max(de),
        "de_mean": np.mean(de),
        "tracking_rmse": math.sqrt(np.mean(np.square(err))),
        "saturation_rate": np.mean(sat),
        "effort_max": max(effort),
        "effort_mean": np.mean(effort),
        "diverged": any(lost) or "termination" in info,
        "success": not (any(lost) or "termination" in info),
        "termination": info.get("termination", ""),
        "final_error": info["tracking_error"],
        "steps": k,
        "sim_s": k * robot.control_dt,
        "samples": len(vce),
        "lost": lost,
    }


def _check(score: Any, hand: dict[str, Any]) -> None:
    row = score.row()
    assert tuple(row) == SCORE_COLUMNS
    for key in SCORE_COLUMNS:
        if isinstance(hand[key], bool | str | int) and not isinstance(hand[key], float):
            assert row[key] == hand[key], key
        else:
            assert row[key] == pytest.approx(hand[key], rel=1e-12, abs=1e-12), key


def test_scores_are_the_hand_computed_episode() -> None:
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="wls", demand_bounds=None)
    hand = _hand_scores(env, AicardiController(), {"trajectory": 2})
    score = run_episode(AicardiController(), env, seed=0, options={"trajectory": 2})
    assert hand["steps"] == 500 and hand["samples"] == 500
    assert 0 < hand["saturation_rate"] < 1  # both kinds of sample occur
    _check(score, hand)


def test_rov_is_scored_on_its_thesis_samples() -> None:
    """D-01, D-10 (U-07): the ROV counts its 0.05 s samples from 0.45 s on."""
    env = gym.make("allocenvs:ROV-Alloc-v0", preset="thesis", duration=3.0)
    ctrl = controller_for(env)
    hand = _hand_scores(env, ctrl, {"trajectory": 1}, start=450, every=50)
    score = run_episode(ctrl, env, seed=0, options={"trajectory": 1})
    assert hand["samples"] == 51  # k = 450, 500, ..., 2950
    _check(score, hand)
    vce: list[float] = []
    run_episode(ctrl, env, seed=0, options={"trajectory": 1},
                on_step=lambda k, robot: vce.append(robot.current_info()["vce"]))  # fmt: skip
    assert len(vce) == 3000 and max(vce[:450]) > score.vce_max  # what the window drops


def test_metric_start_moves_the_first_sample() -> None:
    env = gym.make("allocenvs:Quadrotor-Alloc-v0", allocator="wls", duration=0.5)
    ctrl = controller_for(env)
    faults = [{"actuator": 0, "time": 0.2, "effectiveness": 0.5}]
    options = {"trajectory": 1, "faults": faults, "faults_known": False}
    hand = _hand_scores(env, ctrl, options, start=200)
    _check(run_episode(ctrl, env, seed=0, options=options, metric_start=0.2), hand)


def test_diverged_means_lost_at_any_step() -> None:
    """A robot that drives away and back is lost for a while: that counts (any step)."""

    class AwayAndBack:
        def __init__(self, speed: float) -> None:
            self.speed, self.k = speed, 0

        def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                    deterministic: bool = True) -> tuple[Any, None]:  # fmt: skip
            self.k += 1
            v = self.speed if self.k <= 10 else -self.speed if self.k <= 20 else 0.0
            return np.array([v, 0.0]), None

        def reset(self) -> None:
            self.k = 0

    errors: list[float] = []

    def record(k: int, robot: Any) -> None:
        errors.append(robot.last_step.tracking_error)

    for speed in (0.2, -0.2):  # one of the two directions leads away from the goal
        errors.clear()
        probe = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="dca")
        run_episode(AwayAndBack(speed), probe, options={"trajectory": 1}, on_step=record)
        if max(errors) > errors[-1] + 0.1:
            break
    limit = 0.5 * (max(errors) + errors[-1])  # above the last error, below the largest
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="dca", divergence_distance=limit,
                   terminate_on_divergence=False)  # fmt: skip
    hand = _hand_scores(env, AwayAndBack(speed), {"trajectory": 1})
    assert any(hand["lost"]) and not hand["lost"][-1]  # lost in between, back at the end
    score = run_episode(AwayAndBack(speed), env, options={"trajectory": 1})
    _check(score, hand)
    assert score.diverged and not score.termination


def test_any_predict_object_and_max_steps() -> None:
    class Still:
        def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                    deterministic: bool = True) -> tuple[Any, None]:  # fmt: skip
            return np.zeros(2, dtype=np.float32), None

    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="dca")
    score = run_episode(Still(), env, options={"trajectory": 1}, max_steps=30)
    assert score.steps == 30 and score.vce_max == 0.0 and score.de_max == 0.0
    assert score.final_error == pytest.approx(1.0)  # never moved from the start (§3.1)
    with pytest.raises(ValueError, match="max_steps"):
        run_episode(Still(), env, max_steps=0)
    with pytest.raises(TypeError, match="allocenvs environment"):
        run_episode(Still(), gym.make("CartPole-v1"))


def test_task_checks_its_fields() -> None:
    with pytest.raises(ValueError, match="env must be one of"):
        Task("ROV-v0", "wls")
    with pytest.raises(ValueError, match="allocator must be one of"):
        Task("ROV-Alloc-v0", "wsl")
    with pytest.raises(TypeError, match="env_kwargs must not contain"):
        Task("ROV-Alloc-v0", "wls", 1, {"preset": "thesis"})
    raw = Task("allocenvs:ROV-Alloc-v0", None)  # type: ignore[arg-type]
    assert raw.env_id == "ROV-Alloc-v0" and raw.allocator == "raw"
    assert raw.make_env().unwrapped.allocator is None


def test_classical_grid_rows() -> None:
    rows = classical_grid(["DiffDrive-Alloc-v0"], ["wls", "dca"], [1, 3], max_steps=20)
    cases = [(r["allocator"], r["trajectory"]) for r in rows]
    assert cases == [("wls", 1), ("wls", 3), ("dca", 1), ("dca", 3)]
    assert all(tuple(r) == TASK_COLUMNS + SCORE_COLUMNS for r in rows)
    assert all(r["steps"] == 20 for r in rows)


def test_controller_lookup_refuses_what_it_cannot_drive() -> None:
    with pytest.raises(TypeError, match="allocenvs environment"):
        controller_for(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="raw plant"):
        controller_for(gym.make("allocenvs:DiffDrive-Alloc-v0", allocator=None))
    with pytest.raises(ValueError, match="RescaleAction"):
        controller_for(gym.wrappers.RescaleAction(gym.make("allocenvs:DiffDrive-Alloc-v0"), -1, 1))


@pytest.mark.parametrize("env_id", ["ROV-Alloc-v0", "Quadrotor-Alloc-v0"])
def test_gym_makes_own_wrappers_are_stepped_through_with_the_same_numbers(env_id: str) -> None:
    """Beneath gym.make's wrappers the runner steps the robot without info; beneath any
    other wrapper it calls ``env.step``: the same transition, the same scores and log."""
    env = gym.make(f"allocenvs:{env_id}", duration=0.3)
    ctrl = controller_for(env)
    logs: dict[str, list[Any]] = {"lean": [], "wrapped": []}

    def log_to(name: str) -> Any:
        return lambda k, robot: logs[name].append(robot.last_step.u)

    lean = run_episode(ctrl, env, seed=0, on_step=log_to("lean"))
    assert _steps_are_the_robots(env) and not _steps_are_the_robots(gym.Wrapper(env))
    wrapped = run_episode(ctrl, gym.Wrapper(env), seed=0, on_step=log_to("wrapped"))
    assert lean == wrapped
    np.testing.assert_array_equal(np.array(logs["lean"]), np.array(logs["wrapped"]))


def test_samples_between_and_the_held_rmse_by_hand() -> None:
    """Samples every 3rd demand from demand 2 on (start 2 dt): demands 3, 6, 9 of 0..9."""
    acc = MetricAccumulator(control_dt=0.1, start=0.2, interval=0.3)
    assert [k for k in range(10) if acc.is_sample(k)] == [3, 6, 9]
    assert acc.samples_between(0, 10) == 3 and acc.samples_between(4, 10) == 2
    assert acc.samples_between(7, 9) == 0 and acc.samples_between(9, 9) == 0
    assert acc.samples_between(0, 3) == 0 and acc.samples_between(3, 4) == 1
    for e in (1.0, 2.0):
        acc.add(0.0, 0.0, e, False)
    # two samples run (1, 2), three more held at 4: sqrt((1 + 4 + 3 * 16) / 5)
    assert acc.held_rmse(3, 4.0) == pytest.approx(math.sqrt(53 / 5), rel=1e-15)
    assert acc.held_rmse(0, 4.0) == pytest.approx(math.sqrt(5 / 2), rel=1e-15)


def test_an_episode_lost_early_is_scored_over_its_whole_horizon() -> None:
    """A quadrotor that lets go of its rotors (zero command) falls, the default preset ends
    the episode at step k of N; its RMS is that of the errors it had, with the last one held
    for the N - k steps it never ran (every step is a sample on the quadrotor)."""
    env = gym.make("allocenvs:Quadrotor-Alloc-v0", allocator=None, duration=3.0)
    robot = env.unwrapped
    errors: list[float] = []

    class Drop:
        def predict(self, obs: Any, state: Any = None, episode_start: Any = None,
                    deterministic: bool = True) -> tuple[Any, None]:  # fmt: skip
            return np.zeros(env.action_space.shape, dtype=np.float32), None

    score = run_episode(Drop(), env, seed=0,
                        on_step=lambda k, r: errors.append(r.last_step.tracking_error))  # fmt: skip
    n_total = robot.horizon_steps
    assert score.diverged and not score.success and score.termination
    assert 0 < score.steps < n_total
    e = np.array(errors)
    held = np.concatenate([e, np.full(n_total - len(e), e[-1])])
    assert score.tracking_rmse == pytest.approx(float(np.sqrt(np.mean(held**2))), rel=1e-12)
    assert score.tracking_rmse > float(np.sqrt(np.mean(e**2)))  # the truncated RMS flatters
