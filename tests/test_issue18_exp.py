"""Issue 18's measures and options: the Simplex LP's solver choice, the per-step measures of a
run (u total variation, the Roomba's waypoints, the arms' force shares).

Oracles: HiGHS on the unscaled l1 LP (tests/oracles.py), sums done by hand, the
unique solution of a square invertible ``B``, and Newton's law on the box.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from oracles import highs_l1
from problems import roomba, rov

from agents.run_measures import StepMeasures, tv_rate
from allocenvs.allocation import make_allocator
from allocenvs.allocation.simplex import LP_METHODS


@pytest.mark.parametrize("method", LP_METHODS)
def test_simplex_lp_method_reaches_the_l1_optimum(method: str) -> None:
    """Every solver of the l1 LP gives HiGHS' optimum on the unscaled LP, inside the box."""
    p = rov()
    alloc = make_allocator("simplex", p.B, p.u_min, p.u_max, lp_method=method)
    rng = np.random.default_rng(3)
    for nu in rng.uniform(-40.0, 40.0, size=(6, 3)):
        res = alloc(nu)
        assert np.all(res.u >= p.u_min - 1e-9) and np.all(res.u <= p.u_max + 1e-9)
        assert np.abs(p.B @ res.u - nu).sum() == pytest.approx(
            highs_l1(p.B, p.u_min, p.u_max, nu), abs=1e-7
        )


def test_simplex_lp_methods_agree_where_the_optimum_is_unique() -> None:
    """On the Roomba (square, invertible B) the l1 optimum is one point: every solver gives it;
    inside the box it is ``B^-1 nu``."""
    p = roomba()
    inside = np.array([0.1, 0.3])
    assert make_allocator("simplex", p.B, p.u_min, p.u_max, lp_method="highs-ipm")(
        inside
    ).u == pytest.approx(np.linalg.solve(p.B, inside), abs=1e-9)
    for nu in (np.array([0.3, 2.0]), np.array([-0.1, -4.0]), np.array([0.25, 0.5])):
        us = [make_allocator("simplex", p.B, p.u_min, p.u_max, lp_method=m)(nu).u
              for m in LP_METHODS]  # fmt: skip
        for u in us[1:]:
            assert u == pytest.approx(us[0], abs=1e-7)


def test_simplex_lp_method_rejects_an_unknown_solver() -> None:
    p = roomba()
    with pytest.raises(ValueError, match="lp_method must be one of"):
        make_allocator("simplex", p.B, p.u_min, p.u_max, lp_method="revised")


def _fake_robot(us: list[list[float]], reach: float, dt: float) -> tuple[SimpleNamespace, list]:
    robot = SimpleNamespace(METRIC_START=0.0, control_dt=dt,
                            actuator_limits=(np.full(2, -reach), np.full(2, reach)),
                            last_step=None)  # fmt: skip
    return robot, [SimpleNamespace(u=np.array(u)) for u in us]


def test_u_tv_rate_by_hand() -> None:
    """u = (0, 0), (1, -1), (1, 1), (0.5, 1) with reach 2, dt 0.5 s: variation
    (1 + 1) + (0 + 2) + (0.5 + 0) = 4.5, over reach 2 = 2.25, over 3 steps x 0.5 s = 1.5 /s."""
    us = [[0.0, 0.0], [1.0, -1.0], [1.0, 1.0], [0.5, 1.0]]
    assert tv_rate(np.array(us), np.full(2, 2.0), 0.5) == pytest.approx(1.5)
    robot, steps = _fake_robot(us, 2.0, 0.5)
    m = StepMeasures(robot)  # type: ignore[arg-type]
    for k, step in enumerate(steps):
        robot.last_step = step
        m(k, robot)  # type: ignore[arg-type]
    assert m.row()["u_tv_rate"] == pytest.approx(1.5)
    # the second half of the 3 differences: the last 2, (0 + 2) + (0.5 + 0) over 2, 2 steps
    assert m.row()["u_tv_rate_late"] == pytest.approx(2.5 / 2 / (2 * 0.5))
    assert np.isnan(m.row()["waypoints_reached"]) and np.isnan(m.row()["share_1_mean"])
    with pytest.raises(ValueError, match="u must have shape"):
        tv_rate(np.zeros((1, 2)), np.ones(2), 0.1)
    with pytest.raises(ValueError, match="reach must be"):
        tv_rate(np.zeros((3, 2)), np.zeros(2), 0.1)


def test_waypoints_reached_on_a_path_counted_by_hand() -> None:
    """Trajectory 1's waypoints at y = -1 are x = -3, -2.5, -2, -1.5 (eq. 4.3: y = -1 for
    x < -1.25); the next, x = -1, lies at y = sin(-1) = -0.84, 0.16 m off the line y = -1.
    Driving straight along y = -1 from x = -4 to x = 1 passes the four within 0.1 m and
    never the fifth: 4 of 17."""
    import gymnasium as gym

    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator=None, trajectory=1)
    env.reset(seed=0)
    robot = env.unwrapped
    robot.state = np.array([-4.0, -1.0, 0.0])  # type: ignore[attr-defined]
    m = StepMeasures(robot)  # type: ignore[arg-type]
    for k in range(250):  # 25 s at 0.2 m/s: 5 m
        env.step(np.array([0.2, 0.2], dtype=np.float32))
        m(k, robot)  # type: ignore[arg-type]
    assert robot.state[0] == pytest.approx(1.0)  # type: ignore[attr-defined]
    row = m.row()
    assert (row["waypoints_reached"], row["waypoints_total"]) == (4, 17)
    assert row["u_tv_rate"] == 0.0  # a constant command


def test_the_arms_vertical_forces_obey_newton_on_the_box() -> None:
    """Newton on the box (7 kg, Table 4.19): the grasps' vertical forces sum to
    ``m (a_z + g)``, ``a_z`` the second difference of the logged box height (the forces vary
    by 18 N over the run, the law holds to 1 N, the difference's error); SLA commands UR5_1
    about 60 % of the vertical demand (eq. 3.119; the moment demand moves it a little)."""
    from agents.runs import RunSpec, run

    res = run(RunSpec("CoopManipulators-Alloc-v0", "thesis", "sla", 3, duration=2.0))
    log = res.log
    z, dt = log["position"][:, 2], 0.01
    a_z = (z[2:] - 2 * z[1:-1] + z[:-2]) / dt**2
    total = log["arm_fz"].sum(axis=1)[1:-1]
    later = slice(50, None)  # from 0.5 s: the grasp springs' first ringing settled
    assert np.ptp(7.0 * a_z[later]) > 10.0  # the law is tested on a moving box
    np.testing.assert_allclose(total[later], 7.0 * (a_z[later] + 9.81), atol=1.0)
    t = log["arm_t"]
    assert res.row["share_1_cmd_mean"] == pytest.approx(0.6, abs=0.01)
    fz = log["arm_fz"][t >= 1.0]
    assert res.row["share_1_mean"] == pytest.approx(float(np.mean(fz[:, 0] / fz.sum(axis=1))))


def test_the_waypoint_and_arm_claims_on_planted_rows() -> None:
    """Verdicts worked out by hand: Simplex misses only the last waypoint on t1 alone; the
    measured share is 60 % on t1 alone; the box is squeezed on neither."""
    from agents.claims import check_claims

    def row(robot: str, allocator: str, k: int, **cols: object) -> dict[str, object]:
        return {"robot": robot, "preset": "thesis", "allocator": allocator, "trajectory": k,
                "scenario": "grid", "diverged": False, "tracking_rmse": 0.1, **cols}  # fmt: skip

    rows = [row("DiffDrive", "simplex", 1, waypoints_reached=16.0, waypoints_total=17.0),
            row("DiffDrive", "simplex", 2, waypoints_reached=9.0, waypoints_total=12.0),
            row("CoopManipulators", "sla", 1, share_1_mean=0.62, share_1_cmd_mean=0.6,
                internal_force_mean=-1.0, internal_force_max=2.0, lift_1_mean=0.08,
                lift_2_mean=0.05),
            row("CoopManipulators", "sla", 2, share_1_mean=1.5, share_1_cmd_mean=0.6,
                internal_force_mean=-2.0, internal_force_max=3.0, lift_1_mean=0.08,
                lift_2_mean=0.05)]  # fmt: skip
    by_text = {v.text: v for v in check_claims(rows)}
    wp = by_text["Simplex visits every Roomba waypoint except the last one"]
    assert (wp.result, wp.evidence) == ("partly reproduced", "t1: 16 of 17, t2: 9 of 12")
    assert wp.reason.startswith("t2 (misses 3)")
    share = by_text["The end effectors' vertical forces on the box follow SLA's 60/40 sharing "
                    "policy"]  # fmt: skip
    assert share.result == "partly reproduced"
    squeeze = by_text["The box is squeezed along the run, except the initial instants"]
    assert squeeze.result == "not reproduced"


def test_odometry_pose_is_refused_by_the_native_vector_env_and_moves_the_estimate() -> None:
    """The native kernel observes the true pose, so pose="odometry" is an error there; in the
    env the observed pose is the dead reckoning, off the true one by the encoder
    quantisation (one count: 2 pi 0.036 / 508.8 = 0.44 mm) and the chords."""
    import gymnasium as gym

    with pytest.raises(ValueError, match="pose must be 'true' for the native vector env"):
        gym.make_vec("allocenvs:DiffDrive-Alloc-v0", num_envs=2,
                     vectorization_mode="vector_entry_point", pose="odometry")  # fmt: skip
    with pytest.raises(ValueError, match="pose must be 'true' or 'odometry'"):
        gym.make("allocenvs:DiffDrive-Alloc-v0", pose="gps")
    env = gym.make("allocenvs:DiffDrive-Alloc-v0", allocator=None, pose="odometry")
    env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(np.array([0.2, 0.15], dtype=np.float32))
    true_xy = env.unwrapped.state[:2]  # type: ignore[attr-defined]
    gap = float(np.hypot(*(obs[:2] - true_xy)))
    assert 0.0 < gap < 5e-3
