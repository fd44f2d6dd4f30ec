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
