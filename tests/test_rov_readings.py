"""The ROV's readings (U-31): the force-units PD law, the steady-lap window, the lap floor."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy.optimize import linprog

from allocenvs.agents.classical import controller_for
from allocenvs.agents.classical.rov_pd import ROVPDController
from allocenvs.agents.episode import run_episode
from allocenvs.agents.lap_floor import CRITERIA, _l1, floor_vce, lap_demand
from allocenvs.agents.rov_readings import EXPERIMENTS, READINGS, rov_experiments, rov_readings
from allocenvs.agents.runs import RunLog
from allocenvs.agents.steady_laps import LAP_COLUMNS, SteadyLaps
from allocenvs.envs.rov import LAP_PERIOD, OMEGA, ROVEnv
from allocenvs.plants import rov as plant


# ------------------------------------------------------------ the force-units law
@pytest.mark.parametrize("frame", ["inertial_literal", "body"])
def test_force_units_law_is_the_equation(frame: str) -> None:
    """gain_units="force": nu_d = M chi_d'' + K_P e + K_D e' on the inertial plant, and in the
    body frame the plant's eta_ddot = chi_d'' + J M^-1 J^T (K_P e + K_D e') (central
    difference of the plant's own pose rate, as for the acceleration law)."""
    params = plant.ROVParams(frame=frame)
    big = plant.ROVParams(frame=frame, thrust_min=-1e9, thrust_max=1e9)
    ctrl = ROVPDController(params, gain_units="force")
    B = plant.effectiveness(params)
    M = np.diag([46.0, 61.0, 30.5])
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = rng.normal(size=6)
        eta_dot = plant.pose_rate(x, params)
        obs = np.zeros(24)
        obs[0:3], obs[3:6] = x[:3], eta_dot
        obs[6:9] = plant.rotation_matrix(x[2]).T @ eta_dot
        obs[15:24] = rng.normal(size=9)
        pd = np.array([30.0, 30, 30]) * obs[18:21] + np.array([60.0, 60, 95]) * obs[21:24]
        nu_d = ctrl.act(obs, None)
        if frame == "inertial_literal":
            np.testing.assert_allclose(nu_d, M @ obs[15:18] + pd, rtol=1e-12, atol=1e-12)
        J = plant.rotation_matrix(x[2])
        u = np.linalg.pinv(B) @ nu_d
        h = 1e-6
        xp, xm = x + h * plant.dynamics(x, u, big), x - h * plant.dynamics(x, u, big)
        eta_ddot = (plant.pose_rate(xp, big) - plant.pose_rate(xm, big)) / (2 * h)
        coupling = np.linalg.inv(M) if frame == "inertial_literal" else J @ np.linalg.inv(M) @ J.T
        np.testing.assert_allclose(eta_ddot, obs[15:18] + coupling @ pd, rtol=1e-6, atol=1e-6)


def test_gain_units_are_checked_and_the_preset_chooses_them() -> None:
    with pytest.raises(ValueError, match="gain_units"):
        ROVPDController(gain_units="newton")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="gain_units"):
        ROVEnv(gain_units="newton")
    units = {p: controller_for(gym.make("allocenvs:ROV-Alloc-v0", preset=p)).gain_units
             for p in ("default", "thesis")}  # fmt: skip
    assert units == {"default": "acceleration", "thesis": "force"}
    env = gym.make("allocenvs:ROV-Alloc-v0", preset="thesis", gain_units="acceleration")
    assert controller_for(env).gain_units == "acceleration"
    assert controller_for(env, gain_units="force").gain_units == "force"


# ------------------------------------------------------------ the steady-lap window
def test_steady_lap_window_scores_the_logged_samples_from_its_start() -> None:
    """The lap period is 2 pi / omega; the window's max/mean are those of the 0.05 s log's
    samples from its start on (numpy over the log), NaN for a robot without laps."""
    assert LAP_PERIOD == pytest.approx(2 * math.pi / 0.4) and OMEGA == 0.4
    env = gym.make("allocenvs:ROV-Alloc-v0", allocator="simplex", preset="thesis", duration=2.0)
    log, laps = RunLog(50, 2), SteadyLaps(start=1.0)
    run_episode(controller_for(env), env, seed=0,
                on_step=lambda k, r: (log(k, r), laps(k, r)))  # fmt: skip
    assert env.unwrapped.lap_period == pytest.approx(LAP_PERIOD)
    a = log.arrays()
    keep = a["t"] >= 1.0 - 1e-9
    cols = laps.columns()
    assert cols["vce_max_laps"] == pytest.approx(a["vce"][keep].max())
    assert cols["vce_mean_laps"] == pytest.approx(a["vce"][keep].mean())
    assert cols["de_mean_laps"] == pytest.approx(a["de"][keep].mean())
    assert 0 < cols["psi_rmse"] < math.pi
    arm = gym.make("allocenvs:DiffDrive-Alloc-v0", duration=1.0)
    other = SteadyLaps()
    run_episode(controller_for(arm), arm, seed=0, on_step=other)
    assert all(math.isnan(v) for v in other.columns().values())
    assert set(other.columns()) == set(LAP_COLUMNS)
    with pytest.raises(ValueError, match="start"):
        SteadyLaps(start=-1.0)


# ------------------------------------------------------------ the lap floor
def test_floor_is_zero_for_attainable_demands_and_the_excess_beyond_a_box() -> None:
    B = plant.effectiveness(plant.ROVParams())
    lo, hi = np.full(4, -10.0), np.full(4, 16.0)
    inside = B @ np.array([[3.0, -4.0, 12.0, 1.0], [-9.0, 15.0, 0.0, 2.0]]).T
    for crit in CRITERIA:
        np.testing.assert_array_equal(floor_vce(B, lo, hi, inside.T, crit), 0.0)  # type: ignore[arg-type]
    # B = I, box [-1, 1]^2, demand (3, 2): the nearest point is the corner (1, 1) in l2 and
    # l1 (excess (2, 1)); the direction keeps a = 1/3 of the demand
    eye, box = np.eye(2), (np.full(2, -1.0), np.full(2, 1.0))
    nu = np.array([3.0, 2.0])
    assert floor_vce(eye, *box, nu, "l2")[0] == pytest.approx(math.sqrt(5))
    assert floor_vce(eye, *box, nu, "l1")[0] == pytest.approx(math.sqrt(5))
    assert floor_vce(eye, *box, nu, "dca")[0] == pytest.approx(2 / 3 * math.sqrt(13))
    # a pure-axis demand on two equal actuators: the excess over their sum
    assert floor_vce([[1.0, 1.0]], [-1.0, -1.0], [1.0, 1.0], [5.0], "dca")[0] == pytest.approx(3)
    with pytest.raises(ValueError, match="criterion"):
        floor_vce(eye, *box, nu, "linf")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="nu_d"):
        floor_vce(eye, *box, [1.0, 2.0, 3.0])


def test_floor_criteria_are_ordered_as_they_must_be() -> None:
    """On demands out of the ROV's reach: the l2 floor is the least 2-norm of all; the l1
    residual's 1-norm is at most the DCA's (the DCA's command is feasible for the LP), and
    at most that of the l2 answer; the DCA's scale is HiGHS' own maximum."""
    B = plant.effectiveness(plant.ROVParams())
    lo, hi = np.full(4, -10.0), np.full(4, 16.0)
    nus = np.random.default_rng(5).normal(scale=40.0, size=(12, 3))
    l2, l1, dca = (floor_vce(B, lo, hi, nus, c) for c in ("l2", "l1", "dca"))
    assert np.all(l2 > 0)
    assert np.all(l2 <= l1 + 1e-9) and np.all(l2 <= dca + 1e-9)
    for nu, f_dca in zip(nus, dca, strict=True):
        r1 = np.abs(_l1(B, lo, hi, nu)).sum()
        assert r1 <= f_dca / np.linalg.norm(nu) * np.abs(nu).sum() + 1e-7


def test_lap_demand_is_m_times_the_observed_reference_acceleration() -> None:
    """nu_d(t_k) = M chi_d''(t_k) with chi_d'' read from the env's observation at step k."""
    t, nu_d, env = lap_demand(1, duration=0.2)
    assert len(t) == 201 and t[1] == pytest.approx(1e-3)
    obs, _ = env.reset(seed=0)
    for k in range(5):
        np.testing.assert_allclose(nu_d[k], [46.0, 61.0, 30.5] * obs[15:18], rtol=1e-6)
        obs, *_ = env.step(np.zeros(4))
    with pytest.raises(ValueError, match="preset"):
        lap_demand(1, duration=0.1, preset="default")
    # an independent check of the attainability test: HiGHS feasibility of M chi_d''(15.7 s)
    B, (lo, hi) = env.effectiveness_matrix(), env.actuator_limits
    t, nu_d, _ = lap_demand(1, duration=16.0)
    for k in range(15700, 16001, 50):
        res = linprog(np.zeros(4), A_eq=B, b_eq=nu_d[k], bounds=list(zip(lo, hi, strict=True)))
        assert (floor_vce(B, lo, hi, nu_d[k], "l2")[0] == 0.0) == (res.status == 0)


# ------------------------------------------------------------ the scenarios
def test_readings_and_experiments_cover_every_combination_in_quick_mode() -> None:
    quick = rov_readings(quick=True)
    assert {(s.scenario, s.allocator, s.trajectory) for s in quick} == {
        (n, a, k) for n in READINGS for a in ("dca", "simplex", "wls", "pdip") for k in (1, 2, 3)
    }
    assert all(s.duration == 1.0 and s.preset == "thesis" for s in quick)
    for s in quick:
        units, dt = READINGS[s.scenario]
        assert s.env_options()["gain_units"] == units and s.env_options()["control_dt"] == dt
    assert all(s.duration is None for s in rov_readings())
    extra = rov_experiments(quick=True)
    assert {s.scenario for s in extra} == set(EXPERIMENTS)
    gamma = next(s for s in extra if s.scenario == "rov_pdip_gamma10")
    assert gamma.env_options()["allocator_kwargs"] == {"gamma": 10.0}
