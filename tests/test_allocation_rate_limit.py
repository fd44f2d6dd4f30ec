"""allocenvs.allocation.rate_limit: actuator rate limits around any method."""

from __future__ import annotations

import numpy as np
import pytest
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
