"""allocenvs.allocation.sequential: pseudo-inverse with prioritised desaturation (PX4 style).

Oracles: analytic cases worked by hand, and the loop of the module docstring
recomputed with numpy on small random problems, with numpy's weighted
pseudo-inverse (tests/oracles.py ``weighted_pinv``) and PX4's gain rule.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    weighted_pinv,
)
from problems import (
    build,
    quadrotor,
)

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)
from allocenvs.allocation.sequential import _desaturate, desaturation_gain

ALL = sorted(ALLOCATORS)


# two axes, two actuators each; actuator 1 costs twice actuator 0 (Wu = diag(1, 2, 1, 1))
B2 = np.array([[1.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 1.0]])
WU2 = np.array([1.0, 2.0, 1.0, 1.0])


def test_weighted_split_and_the_axis_given_up_analytic() -> None:
    """nu_d = (2, 1), bounds [-1, 1], axis 1 before axis 0.

    Weighted pseudo-inverse: axis 0 splits as 1/Wu^2, 4:1, so u = (1.6, .4, .5, .5);
    u_0 > 1, so axis 0's share d = (1.6, .4, 0, 0) is scaled by 1 + c with
    c = (1 - 1.6) / 1.6: u = (1, .25, .5, .5), nu = (1.25, 1).  Unweighted the
    split is (1, 1, .5, .5), which fits: nu = (2, 1).
    """
    lo, hi = -np.ones(4), np.ones(4)
    alloc = make_allocator("sequential", B2, lo, hi, Wu=WU2, priorities=[[1], [0]])
    res = alloc(np.array([2.0, 1.0]))
    np.testing.assert_allclose(res.u, [1.0, 0.25, 0.5, 0.5], atol=1e-12)
    np.testing.assert_allclose(res.nu, [1.25, 1.0], atol=1e-12)
    assert res.status == "saturated"
    plain = make_allocator("sequential", B2, lo, hi, priorities=[[1], [0]])(np.array([2.0, 1.0]))
    np.testing.assert_allclose(plain.u, [1.0, 1.0, 0.5, 0.5], atol=1e-12)
    assert plain.status == "optimal"


def test_preferred_control_under_weights_analytic() -> None:
    """nu_d = (0, 1), u_pref = (.5, 0, 0, 0): min (u_0 - .5)^2 + 4 u_1^2 s.t. u_0 + u_1 = 0
    gives u_0 = 0.1, u_1 = -0.1 (Lagrange), and axis 1 splits evenly: (.1, -.1, .5, .5)."""
    alloc = make_allocator(
        "sequential", B2, -1.0, 1.0, Wu=WU2, u_pref=[0.5, 0.0, 0.0, 0.0], priorities=[[0], [1]]
    )
    res = alloc(np.array([0.0, 1.0]))
    np.testing.assert_allclose(res.u, [0.1, -0.1, 0.5, 0.5], atol=1e-12)
    assert res.status == "optimal" and res.iterations == 0


def _gain(u: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """PX4's desaturation gain: the most negative plus the most positive of the gains that
    bring each violated actuator (with a non-negligible ``d_j``) back to its bound."""
    use = np.abs(d) >= 1e-12
    k = np.r_[((lo - u) / np.where(use, d, 1.0))[use & (u < lo)],
              ((hi - u) / np.where(use, d, 1.0))[use & (u > hi)]]  # fmt: skip
    return float(min(0.0, k.min(initial=0.0)) + max(0.0, k.max(initial=0.0)))


def _sequential_reference(B, lo, hi, nu_d, Wu, u_pref, groups, shift_axes=()):
    """The module docstring's loop in numpy, with numpy's weighted pseudo-inverse."""
    P = weighted_pinv(B, Wu, rcond=1e-10)
    u = u_pref + P @ (nu_d - B @ u_pref)

    def desaturate(u, d, c_lo, c_hi):
        c = min(max(_gain(u, d, lo, hi), c_lo), c_hi)
        u = u + c * d
        return u + min(max(0.5 * _gain(u, d, lo, hi), c_lo - c), c_hi - c) * d

    def inside(u):
        return bool(np.all((u >= lo) & (u <= hi)))

    for g in reversed(groups[1:]):
        if inside(u):
            break
        u = desaturate(u, P[:, g] @ nu_d[g], -1.0, 0.0)
    if shift_axes and not inside(u):
        u = desaturate(u, P[:, list(shift_axes)].sum(axis=1), -np.inf, np.inf)
    return np.clip(u, lo, hi)


@pytest.mark.parametrize("matrix_weight", [False, True], ids=["diagonal", "full"])
def test_matches_the_documented_desaturation_under_weights(matrix_weight: bool) -> None:
    """Random weighted problems with three priority groups (and airmode on half of them)."""
    rng = np.random.default_rng(61)
    desaturated = 0
    for k in range(60):
        n, m = 3, int(rng.integers(4, 7))
        B = rng.normal(size=(n, m))
        Wu = rng.uniform(0.3, 3.0, m)
        if matrix_weight:
            Wu = np.diag(Wu) + 0.2 * rng.normal(size=(m, m))
        lo, hi = -rng.uniform(0.3, 1.0, m), rng.uniform(0.3, 1.0, m)
        u_pref = 0.2 * rng.uniform(lo, hi)
        groups = [list(g) for g in np.array_split(rng.permutation(n), 3)]
        shift = [int(rng.integers(n))] if k % 2 else []
        nu_d = rng.normal(size=n) * rng.uniform(0.5, 3.0)
        alloc = make_allocator(
            "sequential", B, lo, hi, Wu=Wu, u_pref=u_pref, priorities=groups, shift_axes=shift
        )
        res = alloc(nu_d)
        ref = _sequential_reference(B, lo, hi, nu_d, Wu, u_pref, groups, shift)
        np.testing.assert_allclose(res.u, ref, atol=1e-9)
        desaturated += res.iterations > 0
    assert desaturated > 20, desaturated


def test_sequential_gives_up_yaw_first_on_quadrotor() -> None:
    p = quadrotor()
    kt, u_h = 8.704e-5, 25077.0
    nu_d = np.array([4 * kt * u_h, 0.02, -0.01, 1.5])  # yaw far beyond reach
    alloc = build("sequential", p, priorities=[[1, 2], [0], [3]])
    res = alloc(nu_d)
    np.testing.assert_allclose(res.nu[:3], nu_d[:3], rtol=1e-9, atol=1e-12)
    assert 0 < res.nu[3] < nu_d[3]
    assert res.status == "saturated" and not res.attained  # the yaw demand is not met
    # plain clipping loses thrust and attitude torques as well
    none = build("none", p)(nu_d)
    assert np.abs(none.nu[:3] - nu_d[:3]).max() > 1e-3


def test_sequential_airmode_keeps_attitude_at_full_thrust() -> None:
    p = quadrotor()
    kt = 8.704e-5
    nu_d = np.array([4 * kt * 52900.0, 0.05, 0.0, 0.0])  # full thrust plus a roll torque
    res = build("sequential", p, priorities=[[1, 2], [0], [3]], shift_axes=[0])(nu_d)
    np.testing.assert_allclose(res.nu[1:], nu_d[1:], atol=1e-9)
    assert res.nu[0] < nu_d[0]


# ----------------------------------------------------------- hand examples of PX4's rule
def test_desaturation_gain_analytic() -> None:
    """PX4's gain: over the violated actuators with |d_j| not negligible, the most negative
    plus the most positive of the gains (bound - u_j) / d_j (0 if there are none)."""
    lo, hi = np.zeros(2), np.ones(2)
    # one actuator over its upper bound: (1 - 1.5) / 2
    assert desaturation_gain(np.array([1.5, 0.5]), np.array([2.0, 1.0]), lo, hi) == -0.25
    # one under its lower bound: (0 + 0.2) / 0.4
    assert desaturation_gain(np.array([-0.2, 0.5]), np.array([0.4, 1.0]), lo, hi) == 0.5
    # both sides: -0.5 and +0.3 are added (balanced), -0.2
    g = desaturation_gain(np.array([1.5, -0.3]), np.array([1.0, 1.0]), lo, hi)
    assert g == pytest.approx(-0.2, abs=1e-15)
    # a zero entry of d is skipped, and the actuators after it still count
    assert desaturation_gain(np.array([2.0, 1.5]), np.array([0.0, 1.0]), lo, hi) == -0.5
    # a small but not negligible entry (0.5, 1e-12) counts
    assert desaturation_gain(np.array([1.5]), np.array([0.5]), lo[:1], hi[:1]) == -1.0
    assert desaturation_gain(np.array([1.5]), np.array([1e-12]), lo[:1], hi[:1]) == -0.5e12
    # nothing violated: 0
    assert desaturation_gain(np.array([0.0, 1.0]), np.array([1.0, 1.0]), lo, hi) == 0.0


def test_desaturate_applies_the_step_and_the_half_gain_cleanup_analytic() -> None:
    """u + c d with c the gain (clamped), then + c2 d with c2 half the new gain, clamped so
    that c + c2 stays in [c_lo, c_hi]."""
    lo, hi = np.zeros(2), np.ones(2)
    # both sides, unrestricted: c = -0.2 gives (1.3, -0.5); the new gain -0.3 + 0.5 = 0.2,
    # c2 = 0.1: (1.4, -0.4)
    u = _desaturate(np.array([1.5, -0.3]), np.ones(2), lo, hi, -np.inf, np.inf)
    np.testing.assert_allclose(u, [1.4, -0.4], rtol=0, atol=1e-15)
    # a group's gain is limited to [-1, 0]: c = max(-2, -1) = -1 gives 2; the half-gain
    # -0.5 would take c + c2 below -1, so c2 = 0 and u stays at 2 (clipped later)
    u = _desaturate(np.array([3.0]), np.ones(1), lo[:1], hi[:1], -1.0, 0.0)
    np.testing.assert_array_equal(u, [2.0])
    # and from above: c = min(0.5, 0) = 0 (the step may only shrink the group's share),
    # c2 = min(0.25, 0 - 0) = 0
    u = _desaturate(np.array([-0.5]), np.ones(1), lo[:1], hi[:1], -1.0, 0.0)
    np.testing.assert_array_equal(u, [-0.5])


# two axes, two actuators, (thrust, torque) = (u0 + u1, u0 - u1); P = pinv = B^T / 2
BT = np.array([[1.0, 1.0], [1.0, -1.0]])


def test_shift_axes_moves_the_command_along_the_thrust_direction_analytic() -> None:
    """Airmode by hand: nu_d = (1.8, 0.6), u in [0, 1].  P nu_d = (1.2, 0.6); the shift
    along d = P[:, 0] = (.5, .5) with gain (1 - 1.2) / .5 = -0.4 gives (1, 0.4): the torque
    0.6 is kept, the thrust drops to 1.4.  One desaturation step."""
    alloc = make_allocator("sequential", BT, 0.0, 1.0, shift_axes=[0])
    res = alloc(np.array([1.8, 0.6]))
    np.testing.assert_allclose(res.u, [1.0, 0.4], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.nu, [1.4, 0.6], rtol=0, atol=1e-12)
    assert res.status == "saturated" and res.iterations == 1
    # without shift_axes (one group): plain clipping, (1, 0.6), no step
    plain = make_allocator("sequential", BT, 0.0, 1.0)(np.array([1.8, 0.6]))
    np.testing.assert_allclose(plain.u, [1.0, 0.6], rtol=0, atol=1e-12)
    assert plain.iterations == 0


def test_iterations_count_the_desaturation_steps_analytic() -> None:
    """nu_d = (2.4, 1.2), u in [0, 1], torque kept first: P nu_d = (1.8, 0.6).  Step 1, the
    thrust group: d = (1.2, 1.2), c = max(-0.8 / 1.2, -1) = -2/3 gives (1, -0.2); the new
    gain is 0.2 / 1.2 = 1/6, half of it (inside [-1 - c, 0 - c]) c2 = 1/12 gives
    (1.1, -0.1): still saturated.  Step 2, the shift along (.5, .5): gains -0.2 and +0.2
    balance, c = 0, so u stays (1.1, -0.1) and is clipped to (1, 0).  Two steps."""
    alloc = make_allocator("sequential", BT, 0.0, 1.0, priorities=[[1], [0]], shift_axes=[0])
    res = alloc(np.array([2.4, 1.2]))
    np.testing.assert_allclose(res.u, [1.0, 0.0], rtol=0, atol=1e-12)
    assert res.iterations == 2
    # the same without the shift: one step
    one = make_allocator("sequential", BT, 0.0, 1.0, priorities=[[1], [0]])(np.array([2.4, 1.2]))
    np.testing.assert_allclose(one.u, [1.0, 0.0], rtol=0, atol=1e-12)
    assert one.iterations == 1


def test_three_groups_the_last_two_given_up_in_turn_analytic() -> None:
    """B = inv([[1, 1, 1], [0, 1, 0], [0, 0, 1]]), so P nu = (nu0 + nu1 + nu2, nu1, nu2);
    u in [-1, 1], nu_d = (.6, .5, .5), axis 0 first, then 1, then 2.  P nu_d = (1.6, .5, .5).
    Group 2, d = (.5, 0, .5): c = max(-1.2, -1) = -1 gives (1.1, .5, 0); the half gain
    -0.1 would take c + c2 below -1, so c2 = 0.  Group 1, d = (.5, .5, 0): c = -0.2 gives
    (1, .4, 0), inside.  Two steps; nu = B u = (.6, .4, 0): axis 0 kept, axis 2 given up."""
    B = np.array([[1.0, -1.0, -1.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    alloc = make_allocator("sequential", B, -1.0, 1.0, priorities=[[0], [1], [2]])
    res = alloc(np.array([0.6, 0.5, 0.5]))
    np.testing.assert_allclose(res.u, [1.0, 0.4, 0.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.nu, [0.6, 0.4, 0.0], rtol=0, atol=1e-12)
    assert res.iterations == 2 and res.status == "saturated"


def test_a_command_on_its_bounds_is_not_desaturated() -> None:
    """B = I: P nu_d = nu_d = (1, 0), exactly on u_max_0 and u_min_1; inside the closed
    box, so no step runs (iterations 0), with two groups and with shift_axes."""
    for opts in ({"priorities": [[0], [1]]}, {"priorities": [[0], [1]], "shift_axes": [0]},
                 {"shift_axes": [1]}, {}):  # fmt: skip
        res = make_allocator("sequential", np.eye(2), 0.0, 1.0, **opts)(np.array([1.0, 0.0]))
        np.testing.assert_array_equal(res.u, [1.0, 0.0])
        assert res.iterations == 0 and res.status == "optimal", opts
    # saturated with a single group and no shift_axes: clipped, nothing to desaturate
    res = make_allocator("sequential", np.eye(2), 0.0, 1.0)(np.array([2.0, 0.5]))
    np.testing.assert_array_equal(res.u, [1.0, 0.5])
    assert res.iterations == 0 and res.status == "saturated"


def test_rcond_is_the_pseudo_inverse_cut_off_analytic() -> None:
    """B = diag(1, 1e-3): with rcond = 1e-2 the small singular value is dropped (u_1 = 0),
    with the default 1e-10 it is kept (u_1 = 1e-4 / 1e-3 = 0.1)."""
    B = np.diag([1.0, 1e-3])
    nu_d = np.array([0.5, 1e-4])
    cut = make_allocator("sequential", B, -1.0, 1.0, rcond=1e-2)(nu_d)
    np.testing.assert_allclose(cut.u, [0.5, 0.0], rtol=0, atol=1e-15)
    kept = make_allocator("sequential", B, -1.0, 1.0)(nu_d)
    np.testing.assert_allclose(kept.u, [0.5, 0.1], rtol=1e-12)


# ------------------------------------------------------------------ priorities, checked
def test_priorities_left_out_form_the_last_group() -> None:
    alloc = make_allocator("sequential", np.eye(3), -1.0, 1.0, priorities=[[1]])
    assert alloc.priorities == [[1], [0, 2]]
    full = make_allocator("sequential", np.eye(3), -1.0, 1.0, priorities=[[2], [], [0, 1]])
    assert full.priorities == [[2], [0, 1]]


@pytest.mark.parametrize(
    ("priorities", "error", "message"),
    [
        ("01", TypeError, r"^priorities must be a sequence of axis groups, got str$"),
        (5, TypeError, r"^priorities must be a sequence of axis groups, got int$"),
        ([5], TypeError, r"^priorities must be a sequence of axis indices, got int$"),
        (["01"], TypeError, r"^priorities must be a sequence of axis indices, got str$"),
        ([[True]], TypeError, r"^priorities must hold integer axis indices, got True$"),
        ([[0.0]], TypeError, r"^priorities must hold integer axis indices, got 0\.0$"),
        ([[2]], ValueError, r"^priorities contains axis 2, expected 0 <= axis < n = 2$"),
        ([[-1]], ValueError, r"^priorities contains axis -1, expected 0 <= axis < n = 2$"),
        ([[0, 0]], ValueError, r"^priorities repeats an axis: \[0, 0\]$"),
        ([[1], [1]], ValueError, r"^priorities repeats an axis: \[1, 1\]$"),
    ],
)
def test_bad_priorities_are_refused_by_name(priorities, error, message) -> None:
    with pytest.raises(error, match=message):
        make_allocator("sequential", np.eye(2), -1.0, 1.0, priorities=priorities)


def test_bad_shift_axes_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match=r"^shift_axes contains axis 2, expected"):
        make_allocator("sequential", np.eye(2), -1.0, 1.0, shift_axes=[2])
    with pytest.raises(TypeError, match=r"^shift_axes must be a sequence of axis indices"):
        make_allocator("sequential", np.eye(2), -1.0, 1.0, shift_axes=0)
