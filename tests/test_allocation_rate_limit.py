"""allocenvs.allocation.rate_limit: actuator rate limits around any method."""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    bvls_qp,
)
from problems import (
    args_for,
    rov,
)

from allocenvs.allocation import (
    ALLOCATORS,
    PDIP,
    RateLimited,
    make_allocator,
    rate_window,
)

ALL = sorted(ALLOCATORS)


def test_rate_options_need_all_three() -> None:
    with pytest.raises(TypeError, match="dt"):
        make_allocator("wls", *args_for("wls"), rate_min=-1.0, rate_max=1.0)


def test_rate_window_analytic() -> None:
    lo, hi = rate_window([0.0, 5.0], [-1.0, -1.0], [10.0, 10.0], -2.0, 3.0, 0.5)
    np.testing.assert_allclose(lo, [-1.0, 4.0])
    np.testing.assert_allclose(hi, [1.5, 6.5])
    # previous command far outside moved bounds: position bounds win
    lo, hi = rate_window([9.0], [0.0], [2.0], -1.0, 1.0, 0.1)
    assert lo[0] == hi[0] == 2.0


@pytest.mark.parametrize("method", ["wls", "simplex", "dca", "pdip", "none"])
def test_rate_limited_commands_move_within_the_rate(method: str) -> None:
    p = rov()
    dt, rate = 0.05, 40.0
    alloc = make_allocator(method, p.B, p.u_min, p.u_max, rate_min=-rate, rate_max=rate, dt=dt,
                           u_init=np.zeros(4))  # fmt: skip
    assert isinstance(alloc, RateLimited)
    u_prev = np.zeros(4)
    for nu_d in p.demands(np.random.default_rng(16), 20):
        u = alloc(nu_d).u
        assert np.all(np.abs(u - u_prev) <= rate * dt + 1e-9)
        assert np.all(u >= p.u_min) and np.all(u <= p.u_max)
        u_prev = u
    # with rates too wide to bind, the answer is the unlimited one
    wide = make_allocator("wls", p.B, p.u_min, p.u_max, rate_min=-1e6, rate_max=1e6, dt=dt)
    plain = make_allocator("wls", p.B, p.u_min, p.u_max)
    nu_d = np.array([20.0, 5.0, 3.0])
    np.testing.assert_allclose(wide(nu_d).u, plain(nu_d).u, atol=1e-12)


def test_rate_limited_allocator_follows_a_changed_b() -> None:
    """Before: after update(B=1e6 B) the rate-limited wls kept the old demand limit and raised."""
    lo, hi = -10.0, 16.0
    a = make_allocator("wls", rov().B, lo, hi, rate_min=-100.0, rate_max=100.0, dt=0.01)
    a.update(B=1e6 * rov().B)
    plain = make_allocator("wls", 1e6 * rov().B, lo, hi)
    assert a.demand_limit == plain.demand_limit
    nu_d = np.array([1e11, 0.0, 0.0])
    np.testing.assert_allclose(a(nu_d).u, plain(nu_d).u, atol=1e-9)
    assert a.attain_tolerance == plain.attain_tolerance


def test_rate_limited_update_checks_bounds_as_its_inner_method_does() -> None:
    """Before: update(u_min=-inf) on a rate-limited pdip was accepted; the next call failed."""
    a = make_allocator("pdip", rov().B, -10, 16, rate_min=-100, rate_max=100, dt=0.01)
    with pytest.raises(ValueError, match="'pdip' allocator needs finite u_min and u_max"):
        a.update(u_min=-np.inf)
    np.testing.assert_array_equal(a.u_min, np.full(4, -10.0))  # unchanged
    assert a(np.array([1.0, 2.0, 0.1])).status == "optimal"
    assert isinstance(a, RateLimited) and isinstance(a.inner, PDIP)


def test_rate_window_empty_collapses_onto_the_nearest_position_bound() -> None:
    """The module docstring: an empty window (the position bounds moved more than rate*dt
    away from u_prev) collapses onto the position bound nearest u_prev.

    Actuator 0: u_prev = -9 below the new bounds [0, 2] (reach -9 +- 0.1): window [0, 0].
    Actuator 1: u_prev = 9 above [0, 2]: window [2, 2].  Actuator 2: u_prev = 1, an ordinary
    window [0.9, 1.1], untouched by its neighbours' collapse.
    """
    lo, hi = rate_window([-9.0, 9.0, 1.0], [0.0, 0.0, 0.0], [2.0, 2.0, 2.0], -1.0, 1.0, 0.1)
    np.testing.assert_allclose(lo, [0.0, 2.0, 0.9], rtol=0, atol=1e-15)
    np.testing.assert_allclose(hi, [0.0, 2.0, 1.1], rtol=0, atol=1e-15)
    assert lo.dtype == hi.dtype == np.float64


def test_rate_limited_update_of_one_bound_or_b_moves_the_window() -> None:
    """update(u_max=...) alone, update(u_min=...) alone and update(B=...): the position
    bounds, B and the next call's window follow (window by hand; u against BVLS on it)."""
    B = rov().B
    a = make_allocator("wls", B, -10.0, 16.0, rate_min=-100.0, rate_max=100.0, dt=0.01,
                       u_init=np.zeros(4))  # fmt: skip
    assert isinstance(a, RateLimited)
    nu_d = np.array([30.0, 10.0, 2.0])

    a.update(u_max=np.full(4, 0.5))  # only u_max
    np.testing.assert_array_equal(a.u_min, np.full(4, -10.0))
    np.testing.assert_array_equal(a.u_max, np.full(4, 0.5))
    res = a(nu_d)
    # window around u_init = 0 with reach 1: [max(-10, -1), min(0.5, 1)] = [-1, 0.5]
    np.testing.assert_array_equal(a.inner.u_min, np.full(4, -1.0))
    np.testing.assert_array_equal(a.inner.u_max, np.full(4, 0.5))
    np.testing.assert_allclose(res.u, bvls_qp(B, -np.ones(4), np.full(4, 0.5), nu_d, 1e6),
                               atol=1e-8)  # fmt: skip

    u_prev = res.u.copy()
    a.update(u_min=np.full(4, -0.25))  # only u_min
    np.testing.assert_array_equal(a.u_min, np.full(4, -0.25))
    np.testing.assert_array_equal(a.u_max, np.full(4, 0.5))
    res = a(-nu_d)
    lo, hi = np.maximum(-0.25, u_prev - 1.0), np.minimum(0.5, u_prev + 1.0)
    np.testing.assert_allclose(a.inner.u_min, lo, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.inner.u_max, hi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.u, bvls_qp(B, lo, hi, -nu_d, 1e6), atol=1e-8)

    u_prev = res.u.copy()
    a.update(B=2.0 * B)
    np.testing.assert_array_equal(a.B, 2.0 * B)
    np.testing.assert_array_equal(a.inner.B, 2.0 * B)
    np.testing.assert_array_equal(a.u_min, np.full(4, -0.25))  # bounds kept
    np.testing.assert_array_equal(a.u_max, np.full(4, 0.5))
    res = a(nu_d)
    lo, hi = np.maximum(-0.25, u_prev - 1.0), np.minimum(0.5, u_prev + 1.0)
    np.testing.assert_allclose(res.u, bvls_qp(2.0 * B, lo, hi, nu_d, 1e6), atol=1e-8)
    np.testing.assert_allclose(res.nu, 2.0 * B @ res.u, rtol=1e-12, atol=1e-12)


def test_rate_limited_errors_name_their_argument() -> None:
    args = args_for("wls")
    rates = {"rate_min": -1.0, "rate_max": 1.0}
    with pytest.raises(ValueError, match=r"^u_init has shape \(2,\), expected \(\d+,\) \(one per"):
        make_allocator("wls", *args, **rates, dt=0.1, u_init=[0.0, 0.0])
    with pytest.raises(ValueError, match=r"^u_init must be finite"):
        make_allocator("wls", *args, **rates, dt=0.1, u_init=np.full(args[0].shape[1], np.inf))
    with pytest.raises(ValueError, match=r"^dt "):
        make_allocator("wls", *args, **rates, dt=0.0)
    with pytest.raises(TypeError, match=r"^inner must be an Allocator, got int$"):
        RateLimited(3, **rates, dt=0.1)  # type: ignore[arg-type]


def test_rate_limited_is_a_wrapper_with_what_callers_use() -> None:
    """RateLimited holds its method (it is no Allocator itself); both have every member of
    AllocatorLike, and its answers are the method's own on the window worked out by hand."""
    from allocenvs.allocation import WLS, Allocator, AllocatorLike

    p = rov()
    a = make_allocator("wls", p.B, p.u_min, p.u_max, rate_min=-30.0, rate_max=20.0, dt=0.05,
                       u_init=np.zeros(4))  # fmt: skip
    assert isinstance(a, RateLimited) and not isinstance(a, Allocator)
    assert isinstance(a.inner, WLS) and a.name == "rate_limited"
    members = [m for m in dir(AllocatorLike) if not m.startswith("_")] + ["__call__"]
    assert {"solve", "update", "reset", "B", "u_min", "u_max", "name"} <= set(members)
    for obj in (a, a.inner):
        assert isinstance(obj, AllocatorLike)
        assert all(hasattr(obj, m) for m in members)
    hand = WLS(p.B, p.u_min, p.u_max)
    u_prev = np.zeros(4)
    for nu_d in p.demands(np.random.default_rng(5), 15):
        lo = np.maximum(p.u_min, u_prev - 30.0 * 0.05)
        hi = np.minimum(p.u_max, u_prev + 20.0 * 0.05)
        hand.update(u_min=lo, u_max=hi)
        want = hand(nu_d)
        got = a(nu_d)
        np.testing.assert_array_equal(got.u, want.u)
        assert got.status == want.status and got.iterations == want.iterations
        u_prev = want.u
    opts = a.options()
    assert sorted(opts) == ["dt", "rate_max", "rate_min", "u_init"]
    assert (opts["rate_min"], opts["rate_max"], opts["dt"]) == (-30.0, 20.0, 0.05)
    np.testing.assert_array_equal(opts["u_init"], np.zeros(4))
