"""The differential-drive task and Aicardi's controller (§3.1, §4.2; eq. 3.15, 3.17, 4.3)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from allocenvs.agents.classical import AicardiController
from allocenvs.envs.diffdrive import DiffDriveEnv, waypoints
from allocenvs.plants.diffdrive import DiffDriveParams


def test_waypoint_lists_of_spec() -> None:
    """U-30: the reconstructed lists of eq. (4.3) (4 decimals)."""
    w1 = waypoints(1)
    assert len(w1) == 17 and w1[0, 0] == -3 and w1[-1, 0] == 5
    np.testing.assert_allclose(
        w1[:, 1],
        [-1, -1, -1, -1, -0.8415, -0.4794, 0, 0.4794, 0.8415, 1, 1, 1, 1, 1, 1, 1, 1],
        atol=5e-5,
    )
    w2 = waypoints(2)
    np.testing.assert_allclose(w2[:, 0], [-2.75 + 0.75 * k for k in range(12)])
    np.testing.assert_allclose(
        w2[:, 1], [-1, -1, -0.9490, -0.4794, 0.2474, 0.8415, 1, 1, 1, 1, 1, 1], atol=5e-5
    )
    w3 = waypoints(3)
    np.testing.assert_allclose(w3[:, 1], [-1, -1, -0.4794, 0.4794, 1, 1, 1, 1, 1], atol=5e-5)
    with pytest.raises(ValueError, match="trajectory"):
        waypoints(4)


def test_aicardi_closed_loop_is_eq_3_17() -> None:
    """The law (3.15) in the polar kinematics (3.8) gives the closed loop (3.17)."""
    ctrl = AicardiController()
    rng = np.random.default_rng(0)
    for _ in range(200):
        r, alpha, theta = rng.uniform(0.05, 3), rng.uniform(-3, 3), rng.uniform(-3, 3)
        obs = np.zeros(9)
        obs[5:8] = r, alpha, theta
        v, w = ctrl.act(obs, None)
        rdot = -v * math.cos(alpha)
        alphadot = v * math.sin(alpha) / r - w
        thetadot = v * math.sin(alpha) / r
        k_r, k_a, k_t = 1.0, 1.0, 0.5
        sa = math.sin(alpha) / alpha
        assert rdot == pytest.approx(-k_r * r * math.cos(alpha) ** 2, abs=1e-12)
        assert alphadot == pytest.approx(
            -k_a * alpha - k_r * k_t * theta * math.cos(alpha) * sa, abs=1e-12
        )
        assert thetadot == pytest.approx(k_r * math.cos(alpha) * math.sin(alpha), abs=1e-12)


def test_observation_layout_matches_info() -> None:
    env = DiffDriveEnv()
    obs, info = env.reset(seed=0, options={"trajectory": 2})
    x, y, psi = info["state"]
    xg, yg = info["reference"]
    assert obs[0] == pytest.approx(x) and obs[1] == pytest.approx(y)
    assert obs[5] == pytest.approx(math.hypot(xg - x, yg - y), rel=1e-6)
    theta = math.atan2(yg - y, xg - x)
    assert obs[7] == pytest.approx(theta, abs=1e-6)
    assert obs[6] == pytest.approx(math.remainder(theta - psi, 2 * math.pi), abs=1e-6)
    # §3.1: at t = 0, r = 1.25, alpha = -pi/2, theta = 0 -> nu_d = (0, -1.571)
    assert obs[5] == pytest.approx(1.25) and obs[6] == pytest.approx(-math.pi / 2)
    nu_d, _ = AicardiController().predict(obs)
    np.testing.assert_allclose(nu_d, [0.0, -math.pi / 2], atol=1e-6)


def _run(allocator: str | None, trajectory: int, **kw):
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator=allocator, demand_bounds=None, **kw)
    obs, info = env.reset(seed=0, options={"trajectory": trajectory})
    ctrl = AicardiController()
    vce, de = [], []
    while True:
        nu_d, _ = ctrl.predict(obs)
        obs, _, terminated, truncated, info = env.step(nu_d)
        vce.append(info["vce"])
        de.append(info["de"])
        if terminated or truncated:
            break
    return np.array(vce), np.array(de), info


@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_unbounded_wheels_visit_every_waypoint(trajectory: int) -> None:
    """With the limits out of the way the controller alone reaches every waypoint."""
    wide = DiffDriveParams(wheel_speed_min=-1e3, wheel_speed_max=1e3)
    vce, _, info = _run("none", trajectory, params=wide)
    assert info["waypoints_reached"] == info["n_waypoints"]
    assert vce.max() < 1e-9  # nothing saturates


# Tables 4.4-4.6 (docs/thesis_tables.txt): VCE max, VCE avg, DE max, DE avg
THESIS = {
    ("simplex", 1): (0.71, 0.19, 0.70, 0.17), ("wls", 1): (0.64, 0.18, 0.63, 0.08),
    ("pdip", 1): (0.65, 0.19, 0.63, 0.10),
    ("simplex", 2): (0.97, 0.33, 0.81, 0.27), ("wls", 2): (0.97, 0.32, 0.74, 0.12),
    ("pdip", 2): (0.98, 0.31, 0.76, 0.10),
    ("simplex", 3): (1.31, 0.47, 0.92, 0.24), ("wls", 3): (1.29, 0.45, 0.82, 0.11),
    ("pdip", 3): (1.30, 0.45, 0.84, 0.08),
}  # fmt: skip
GAMMA = 1e6  # Table 4.3's gamma for WLS and PDIP (the thesis preset; Wv = Wu = I, u_pref = 0)


def _run_checked(allocator: str, trajectory: int) -> tuple[np.ndarray, np.ndarray, dict]:
    """:func:`_run` on the thesis preset, every 10th step checked against an independent
    solver of the named method's problem: the LP's weighted l1 error against HiGHS, the QP
    methods' cost against BVLS (tests/oracles.py).  A swapped allocator fails here: on these
    runs the QP answer's l1 error exceeds HiGHS' by up to 300x, and the LP answer's QP cost
    exceeds BVLS' by 1.4 % (both measured on trajectory 1)."""
    from oracles import bvls_qp, highs_l1, qp_cost

    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator=allocator, demand_bounds=None,
                   preset="thesis")  # fmt: skip
    base = env.unwrapped
    assert base.allocator.name == allocator
    B, (lo, hi) = base.effectiveness_matrix(), base.actuator_limits
    obs, info = env.reset(seed=0, options={"trajectory": trajectory})
    ctrl = AicardiController()
    vce, de, checked = [], [], 0
    for k in range(10**6):
        obs, _, terminated, truncated, info = env.step(ctrl.predict(obs)[0])
        vce.append(info["vce"])
        de.append(info["de"])
        nu_d, u = info["nu_d"], info["u"]
        if k % 10 == 0 and np.any(info["saturated"]):
            checked += 1
            if allocator == "simplex":
                best = highs_l1(B, lo, hi, nu_d)
                assert np.abs(nu_d - B @ u).sum() <= best * (1 + 1e-6) + 1e-9, k
            else:  # PDIP stops at tol 1e-4 (Table 4.3): 1e-3 of the optimal cost
                best = qp_cost(bvls_qp(B, lo, hi, nu_d, GAMMA), B, nu_d, GAMMA)
                assert qp_cost(u, B, nu_d, GAMMA) <= best * (1 + 1e-3) + 1e-12, k
        if terminated or truncated:
            break
    assert checked >= 10  # the saturated steps are where the methods differ
    return np.array(vce), np.array(de), info


@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_thesis_tables_are_reproduced(trajectory: int) -> None:
    """Tables 4.4-4.6, per allocator, and the orderings between them that the tables show.

    Bands against each table value: VCE max within 0.15 and VCE avg within 0.05 (what the
    reconstructed waypoints and timing of U-01 leave: our runs differ from the table by up to
    0.135 and 0.045), DE max within 0.08 (up to 0.076 here).  VCE alone cannot tell the
    methods apart (the tables' own spread is <= 0.07), so each step is also checked against
    the method's own problem (:func:`_run_checked`), and the tables' ordering of the
    direction error is asserted: the LP's DE max exceeds WLS's in all three tables (by
    0.07-0.10; here by 0.07-0.08), its DE avg likewise (here by 0.018-0.030).
    """
    runs = {a: _run_checked(a, trajectory) for a in ("simplex", "wls", "pdip")}
    for allocator, (vce, de, info) in runs.items():
        vmax, vavg, dmax, _ = THESIS[(allocator, trajectory)]
        assert abs(vce.max() - vmax) <= 0.15, allocator
        assert abs(vce.mean() - vavg) <= 0.05, allocator
        assert abs(de.max() - dmax) <= 0.08, allocator
        # the thesis: the robot visits every waypoint but the last few
        assert info["waypoints_reached"] >= info["n_waypoints"] - 2 - (allocator == "pdip")
    lp, qp = runs["simplex"], runs["wls"]
    assert lp[1].max() > qp[1].max() + 0.04
    assert lp[1].mean() > qp[1].mean() + 0.01
    # WLS and PDIP solve the same strictly convex QP (Table 4.3: gamma 1e6, Wv = Wu = I), so
    # their runs agree (the tables give them VCE max and avg within 0.01 of each other)
    assert abs(runs["pdip"][0].max() - qp[0].max()) <= 0.01
    assert abs(runs["pdip"][0].mean() - qp[0].mean()) <= 0.01


@pytest.mark.parametrize("trajectory", [1, 2, 3])
def test_dca_keeps_direction(trajectory: int) -> None:
    _, de, info = _run("dca", trajectory)
    assert de.max() < 1e-9  # thesis tables: DE = 0 for the DCA
    assert info["waypoints_reached"] >= info["n_waypoints"] - 3


def test_unmanaged_saturation_is_worse_than_allocation() -> None:
    v_none, _, info_none = _run("none", 1)
    v_wls, _, info_wls = _run("wls", 1)
    assert v_none.mean() > 2 * v_wls.mean()
    assert info_none["waypoints_reached"] < info_wls["waypoints_reached"]


def test_random_task_is_seeded() -> None:
    env = DiffDriveEnv(trajectory="random")
    a, _ = env.reset(seed=5)
    w_a = env.waypoints.copy()
    b, _ = env.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(w_a, env.waypoints)
    env.reset(seed=6)
    assert not np.array_equal(w_a, env.waypoints)


def test_goal_termination_option() -> None:
    wide = DiffDriveParams(wheel_speed_min=-1e3, wheel_speed_max=1e3)
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator="none", params=wide,
                   terminate_at_goal=True, demand_bounds=None)  # fmt: skip
    obs, _ = env.reset(seed=0)
    ctrl = AicardiController()
    steps = 0
    for steps in range(1, 501):  # noqa: B007 - the count is the point
        obs, _, terminated, truncated, info = env.step(ctrl.predict(obs)[0])
        if terminated or truncated:
            break
    assert terminated and steps < 500 and info["waypoints_reached"] == 17


def test_bad_constructor_arguments() -> None:
    with pytest.raises(ValueError, match="trajectory"):
        DiffDriveEnv(trajectory=7)
    with pytest.raises(ValueError, match="control_dt"):
        DiffDriveEnv(control_dt=0.0)
    with pytest.raises(ValueError, match="render_mode"):
        DiffDriveEnv(render_mode="ascii")
