"""What every method does the same way (allocation._base, _result, _checks, _options, _finish).

The result and its fields, the statuses and "met", the demand policy, input
checks, options, update/reset, copies: checked on every registered method,
against HiGHS, BVLS and numpy where an answer is compared (tests/oracles.py).
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from oracles import (
    bvls_qp,
    cgi_reference,
    highs_dca_scale,
    highs_l1,
    weighted_pinv,
)
from problems import (
    OPTIMISING,
    PROBLEMS,
    Problem,
    applicable,
    args_for,
    box_problems,
    build,
    grasp,
    quadrotor,
    rov,
)
from scipy.optimize import linprog

from allocenvs.allocation import (
    ALLOCATORS,
    AllocationResult,
    Option,
    PseudoInverse,
    direction_error,
    make_allocator,
    virtual_control_error,
)
from allocenvs.allocation._checks import weight_matrix, weight_vector

ALL = sorted(ALLOCATORS)


@pytest.mark.parametrize("method", ALL)
def test_bad_demand_is_an_error_naming_nu_d(method: str) -> None:
    alloc = make_allocator(method, *args_for(method))
    n = alloc.n
    for bad, exc, pattern in (
        (np.full(n, np.nan), ValueError, "nu_d must be finite"),
        (np.r_[np.inf, np.zeros(n - 1)], ValueError, "nu_d must be finite"),
        (np.zeros(n + 1), ValueError, rf"nu_d has shape \({n + 1},\), expected \({n},\)"),
        (np.zeros((n, 1)), ValueError, "nu_d has shape"),
        (np.zeros(n) + 1j, ValueError, "nu_d must be an array of real numbers, got complex"),
        ("abc", TypeError, "nu_d must be an array of real numbers, got str"),
        ({"x": 1.0}, TypeError, "nu_d must be an array of real numbers, got dict"),
        ([[1.0], [1.0, 2.0]], ValueError, "nu_d must be an array of real numbers"),
        (None, TypeError, "nu_d must be an array of real numbers"),
    ):
        with pytest.raises(exc, match=pattern):
            alloc(bad)


@pytest.mark.parametrize("method", ALL)
def test_bad_problem_data_is_value_error_naming_it(method: str) -> None:
    B, lo, hi = args_for(method)
    m = B.shape[1]
    with pytest.raises(ValueError, match=r"u_min must not exceed u_max: u_min\[1\]"):
        make_allocator(method, B, lo, np.where(np.arange(m) == 1, lo - 1, hi))
    with pytest.raises(ValueError, match=r"u_min has shape \(3,\), expected"):
        make_allocator(method, B, lo[:3], hi)
    with pytest.raises(ValueError, match="B must be a 2-D array"):
        make_allocator(method, B[0], lo, hi)
    with pytest.raises(ValueError, match="B must be finite"):
        make_allocator(method, np.where(B == B[0, 0], np.nan, B), lo, hi)
    with pytest.raises(ValueError, match="u_max contains NaN"):
        make_allocator(method, B, lo, np.full(m, np.nan))
    alloc = make_allocator(method, B, lo, hi)
    with pytest.raises(ValueError, match=rf"B has shape \({B.shape[0]}, {m - 1}\), expected"):
        alloc.update(B=B[:, :-1])
    with pytest.raises(ValueError, match="u_min must not exceed u_max"):
        alloc.update(u_min=hi + 1.0)


@pytest.mark.parametrize("method", ["dca", "simplex", "pdip", "linf"])
def test_methods_needing_finite_bounds_say_so(method: str) -> None:
    B, _, hi = args_for(method)
    with pytest.raises(ValueError, match="needs finite u_min and u_max"):
        make_allocator(method, B, np.full(B.shape[1], -np.inf), hi)


def test_bad_weights_are_value_errors() -> None:
    B, lo, hi = args_for("wls")
    with pytest.raises(ValueError, match="Wv has shape"):
        make_allocator("wls", B, lo, hi, Wv=np.ones(4))
    with pytest.raises(ValueError, match="Wu must have finite positive"):
        make_allocator("wls", B, lo, hi, Wu=[1, 0, 1, 1])
    with pytest.raises(ValueError, match="gamma must be a positive finite number"):
        make_allocator("pdip", B, lo, hi, gamma=-1)
    with pytest.raises(ValueError, match="max_iter must be a positive integer"):
        make_allocator("wls", B, lo, hi, max_iter=0)
    with pytest.raises(ValueError, match="shares must sum to 1"):
        make_allocator("sla", *args_for("sla"), shares=(0.6, 0.6))


@pytest.mark.parametrize("method", ALL)
def test_failures_mid_sequence_stay_finite_and_bounded(method: str) -> None:
    """A zeroed B column or collapsed bounds must never give a huge or non-finite command."""
    p = grasp() if method == "sla" else rov()
    alloc = make_allocator(method, p.B, p.u_min, p.u_max, **p.opts(method))
    rng = np.random.default_rng(13)
    demands = p.demands(rng, 30)
    B_fail = p.B.copy()
    B_fail[:, 1] = 0.0  # actuator 1 lost
    for k, nu_d in enumerate(demands):
        if k == 10:
            alloc.update(B=B_fail)
        if k == 20:  # actuator 2 stuck at a nonzero value, actuator 1 restored
            lo, hi = p.u_min.copy(), p.u_max.copy()
            lo[2] = hi[2] = 0.3 * p.u_max[2]
            alloc.update(B=p.B, u_min=lo, u_max=hi)
        res = alloc(nu_d)
        assert np.all(np.isfinite(res.u)) and np.all(np.isfinite(res.nu))
        assert np.all(res.u >= alloc.u_min) and np.all(res.u <= alloc.u_max)
        if k >= 20:
            assert res.u[2] == pytest.approx(0.3 * p.u_max[2])


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(box_problems())
def test_property_every_method_stays_in_bounds(data) -> None:
    B, lo, hi, nu = data
    for method in ALL:
        if method == "sla":
            continue
        res = make_allocator(method, B, lo, hi)(nu)
        assert np.all(np.isfinite(res.u))
        assert np.all(res.u >= lo) and np.all(res.u <= hi)
        assert res.vce >= 0 and 0 <= res.de <= 2 + 1e-12


@pytest.mark.parametrize("method", [m for m in ALL if m != "sla"])
def test_far_out_thrust_demand_saturates_every_rotor(method: str) -> None:
    """A pure-thrust demand a million times the reach: the answer is all rotors at the top.

    Analytic: for every method that minimises the error (or keeps the
    direction) the best B u for nu_d = (d, 0, 0, 0), d >> reach, is full
    collective thrust with no torque; the heuristics clip to the same point.
    """
    p = quadrotor()
    opts = p.opts(method)
    alloc = make_allocator(method, p.B, p.u_min, p.u_max, **opts)
    for d in (1e3, 1e6, 1e8):
        res = alloc(np.array([d, 0.0, 0.0, 0.0]))
        np.testing.assert_allclose(res.u, p.u_max, rtol=1e-6, err_msg=f"{method} at {d:g}")
        assert res.status in {"optimal", "saturated"}


@pytest.mark.parametrize("method", ALL)
def test_demands_beyond_the_limit_are_solved_along_their_direction(method: str) -> None:
    """The demand policy: any finite demand is answered, the same way by every method.

    Beyond DEMAND_RANGE_LIMIT times the attainable range the answer is the one
    for the demand's direction at the limit (so it no longer depends on the
    magnitude), while vce and de refer to the demand as given, without
    overflow.  Before, linf raised at 1.94e10, wls gave vce = inf at 1e300 and
    dca gave no_scale with u = 0 at 1e40.
    """
    args = args_for(method)
    alloc = make_allocator(method, *args)
    rng = np.random.default_rng(30)
    direction = rng.normal(size=alloc.n)
    direction /= np.linalg.norm(direction)
    limit = alloc.demand_limit
    reach = np.abs(args[0]) @ np.maximum(np.abs(args[1]), np.abs(args[2]))
    assert limit == pytest.approx(1e9 * reach.max())
    at_limit = make_allocator(method, *args)(direction * (limit / np.abs(direction).max()))
    for size in (1e15, 1e40, 1e300, 1.7e308):
        nu_d = direction * size
        res = make_allocator(method, *args)(nu_d)
        np.testing.assert_array_equal(res.nu_d, nu_d)
        # what the policy says, computed here: the demand scaled down to the limit
        ref = make_allocator(method, *args)(nu_d * (limit / np.abs(nu_d).max()))
        np.testing.assert_array_equal(res.u, ref.u)
        # and that is the answer at the limit, to the accuracy floating point leaves there
        np.testing.assert_allclose(res.nu, at_limit.nu, atol=1e-6 * np.linalg.norm(reach))
        assert np.isfinite(res.vce) and np.isfinite(res.de)
        # ||nu_d - B u|| for ||nu_d|| >> ||B u||: the exact value is ||nu_d|| to rounding
        assert res.vce == pytest.approx(size, rel=1e-12)
        assert res.de == pytest.approx(direction_error(direction, res.nu), abs=1e-9)
        assert res.status in {"saturated", "no_scale"} and not res.attained


def _policy_scaled(alloc, nu_d: np.ndarray) -> np.ndarray:
    """The demand the policy solves (docs/allocation.md): beyond the limit, scaled down to it."""
    size = np.abs(nu_d).max()
    return nu_d if size <= alloc.demand_limit else nu_d * (alloc.demand_limit / size)


def _l1_gain_max(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, d: np.ndarray) -> float:
    """HiGHS: max over the box of ``sum_{d_i != 0} sign(d_i) B_i u - sum_{d_i = 0} |B_i u|``.

    For ``nu_d = s d`` with ``s |d_i|`` beyond axis i's reach, the l1 error is
    ``s ||d||_1`` less this gain, so the l1 optimum at any such scale maximises it.
    """
    z = d == 0
    k = int(z.sum())
    c = np.r_[-(np.sign(d) @ B), np.ones(k)]  # minimise the negated gain; t_i >= |B_i u|
    A_ub = np.block([[B[z], -np.eye(k)], [-B[z], -np.eye(k)]]) if k else None
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(2 * k) if k else None,
                  bounds=[*zip(lo, hi, strict=True), *[(0, None)] * k], method="highs")  # fmt: skip
    assert res.status == 0
    return -float(res.fun)


def _l1_gain(B: np.ndarray, u: np.ndarray, d: np.ndarray) -> float:
    z = d == 0
    return float(np.sign(d) @ (B @ u) - np.abs(B[z] @ u).sum())


def _qp_cost_less_demand(u: np.ndarray, B: np.ndarray, x: np.ndarray, gamma: float) -> float:
    """``||u||^2 + gamma ||B u - x||^2 - gamma ||x||^2``: the cost without its huge constant."""
    Bu = B @ u
    return float(u @ u + gamma * (Bu @ Bu) - 2.0 * gamma * (x @ Bu))


_OSQP_FAR = pytest.mark.xfail(
    strict=True,
    reason="OSQP cold-started at demands near the limit stops up to ~10% of the span from "
    "the optimum and reports saturated (documented in docs/allocation.md, conditioning "
    "ranges: far beyond the box OSQP resolves the split only to about eps of the cost)",
)


@pytest.mark.parametrize("direction", ["axis", "generic"])
@pytest.mark.parametrize(
    "method", [pytest.param(m, marks=_OSQP_FAR) if m == "osqp" else m for m in ALL]
)
def test_demands_up_to_the_limit_are_solved_as_given(method: str, direction: str) -> None:
    """At half the demand limit (solved as given) and 500 times it (at the limit), each
    method's answer is its reference's: simplex/linf the l1 optimum (HiGHS), the QP
    methods the BVLS cost, dca HiGHS' scale, and the closed forms their numpy formula.

    At these sizes every reference is computed so that the demand's own size
    cancels: for ``nu_d = s d`` beyond every axis' reach the l1 error is
    ``s ||d||_1`` less a gain that does not depend on ``s`` (HiGHS maximises it),
    the QP cost is ``gamma s^2 ||d||^2`` plus terms the test computes without it.
    """
    B, lo, hi = args_for(method)
    alloc = make_allocator(method, B, lo, hi)
    rng = np.random.default_rng(31)
    d = np.eye(alloc.n)[0] if direction == "axis" else rng.normal(size=alloc.n)
    d = d / np.abs(d).max()
    reach = np.abs(B) @ np.maximum(np.abs(lo), np.abs(hi))
    R = float(np.linalg.norm(reach))
    for s in (0.5 * alloc.demand_limit, 500.0 * alloc.demand_limit):
        nu_d = s * d
        res = alloc(nu_d)
        np.testing.assert_array_equal(res.nu_d, nu_d)
        assert np.isfinite(res.vce) and not res.attained
        x = _policy_scaled(alloc, nu_d)
        if method in ("simplex", "linf"):
            g, g_ref = _l1_gain(B, res.u, d), _l1_gain_max(B, lo, hi, d)
            tol = 1e-9 * R
            if method == "linf":  # its l1 budget is E* (1 + 1e-14) + ..., not the docstring's
                tol += 4e-14 * float(np.abs(x).sum())  # E* + 1e-12 span (reported)
            assert g == pytest.approx(g_ref, abs=tol), (s, g, g_ref)
        elif method in ("wls", "pdip", "osqp"):
            ref = bvls_qp(B, lo, hi, x, alloc.gamma)
            c = _qp_cost_less_demand(res.u, B, x, alloc.gamma)
            c_ref = _qp_cost_less_demand(ref, B, x, alloc.gamma)
            scale = 2.0 * alloc.gamma * float(np.abs(x).max()) * R  # the size of its u terms
            assert abs(c - c_ref) <= 1e-9 * scale, (s, c, c_ref)
        elif method == "dca":
            a_unit = highs_dca_scale(B, lo, hi, d)
            assert res.extras["scale"] == pytest.approx(a_unit / s, rel=1e-7)
            np.testing.assert_allclose(res.nu, a_unit * d, atol=1e-7 * R)
        else:
            if method == "cgi":
                u_ref = cgi_reference(B, lo, hi, x)
            else:  # pinv, sequential with one priority group, sla with equal shares
                u_ref = np.clip(weighted_pinv(B, rcond=1e-10) @ x, lo, hi)
            np.testing.assert_allclose(res.u, u_ref, atol=1e-9 * np.abs(hi).max())


def test_result_is_a_frozen_dataclass_with_the_contract_fields() -> None:
    import dataclasses

    res = make_allocator("wls", *args_for("wls"))(np.array([1.0, 2.0, 0.1]))
    names = [f.name for f in dataclasses.fields(res)]
    assert names == [
        "u", "nu", "nu_d", "vce", "de", "status", "iterations", "attained", "extras"
    ]  # fmt: skip
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.vce = 0.0  # type: ignore[misc]
    assert all(getattr(res, name) is not None for name in names)  # every slot was set


@pytest.mark.parametrize("rate", [False, True], ids=["plain", "rate_limited"])
@pytest.mark.parametrize("method", ALL)
def test_a_rejected_update_changes_nothing(method: str, rate: bool) -> None:
    """An update that raises leaves B, u_min, u_max, the limits and the next answers as
    they were: the allocator answers as one that was never updated (same calls before)."""
    B, lo, hi = args_for(method)
    kw = {"rate_min": -50.0, "rate_max": 50.0, "dt": 0.05} if rate else {}
    a, never = make_allocator(method, B, lo, hi, **kw), make_allocator(method, B, lo, hi, **kw)
    rng = np.random.default_rng(43)
    demands = (B @ rng.uniform(lo, hi, size=(6, B.shape[1])).T * 1.4).T
    nan_B = B.copy()
    nan_B[0, 0] = np.nan
    rejected = [
        {"B": 2 * B, "u_min": hi + 1.0},  # a good B with bad bounds
        {"B": B[:, :-1], "u_min": lo - 1.0, "u_max": hi + 1.0},  # good bounds, bad B
        {"B": nan_B, "u_max": hi + 1.0},
        {"B": 2 * B, "u_min": np.full(B.shape[1], np.nan)},
    ]
    if ALLOCATORS[method].requires_finite_bounds:
        rejected.append({"B": 2 * B, "u_min": -np.inf})
    for k, bad in enumerate(rejected):
        a(demands[k]), never(demands[k])  # some warm-start state to keep
        with pytest.raises(ValueError):
            a.update(**bad)
        np.testing.assert_array_equal(a.B, B)
        np.testing.assert_array_equal(a.u_min, lo)
        np.testing.assert_array_equal(a.u_max, hi)
        assert a.demand_limit == never.demand_limit
        assert a.attain_tolerance == never.attain_tolerance
        got, exp = a(demands[k + 1]), never(demands[k + 1])
        np.testing.assert_array_equal(got.u, exp.u, err_msg=str(bad))
        assert (got.status, got.iterations) == (exp.status, exp.iterations)


BAD_CALLS = [
    (lambda B, lo, hi, m: dict(B=B + 0j), ValueError, "B must be an array of real numbers"),
    (lambda B, lo, hi, m: dict(B=[[1.0, 2.0], [3.0]]), ValueError, "B must be an array of real"),
    (lambda B, lo, hi, m: dict(B="B"), TypeError, "B must be an array of real numbers, got str"),
    (lambda B, lo, hi, m: dict(B={"a": 1}), TypeError, "B must be an array of real numbers"),
    (lambda B, lo, hi, m: dict(u_min=lo + 1j), ValueError, "u_min must be an array of real"),
    (lambda B, lo, hi, m: dict(u_max={"x": 1}), TypeError, "u_max must be an array of real"),
    (lambda B, lo, hi, m: dict(u_max="16"), TypeError, "u_max must be an array of real"),
    (lambda B, lo, hi, m: dict(B=np.zeros((0, m))), ValueError, "B must have at least one row"),
    (lambda B, lo, hi, m: dict(B=np.ones((2, 3), dtype=bool)), ValueError, "boolean"),
]


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize(("bad", "exc", "match"), BAD_CALLS)
def test_bad_problem_data_names_the_argument(method, bad, exc, match) -> None:
    """Before: complex silently truncated, ZeroDivisionError for sla's empty B, numpy's messages."""
    B, lo, hi = args_for(method)
    kw = {"B": B, "u_min": lo, "u_max": hi, **bad(B, lo, hi, B.shape[1])}
    with pytest.raises(exc, match=match):
        make_allocator(method, kw["B"], kw["u_min"], kw["u_max"])


@pytest.mark.parametrize(
    ("method", "option"),
    [(m, o) for m in ALL for o in ("max_iter", "tol", "gamma", "rcond", "a_max")
     if o in ALLOCATORS[m].option_names()],
)  # fmt: skip
def test_bad_numbers_name_the_option(method: str, option: str) -> None:
    """Before: max_iter=nan said "cannot convert float NaN to integer"."""
    B, lo, hi = args_for(method)
    for bad in (float("nan"), float("inf"), -1.0, 0.0):
        with pytest.raises(ValueError, match=rf"{option} must be a positive"):
            make_allocator(method, B, lo, hi, **{option: bad})
    for bad in ("5", 1 + 2j, True, [1]):
        with pytest.raises(TypeError, match=rf"{option} must be a real number"):
            make_allocator(method, B, lo, hi, **{option: bad})


def _copies(alloc):
    import cloudpickle

    return {
        "pickle": pickle.loads(pickle.dumps(alloc)),
        "cloudpickle": cloudpickle.loads(cloudpickle.dumps(alloc)),
        "deepcopy": copy.deepcopy(alloc),
    }


@pytest.mark.parametrize("rate", [False, True], ids=["plain", "rate_limited"])
@pytest.mark.parametrize("method", ALL)
def test_every_allocator_pickles_and_copies(method: str, rate: bool) -> None:
    """Before: osqp raised "cannot pickle 'module' object" (cloudpickle: the OSQPSolver)."""
    B, lo, hi = args_for(method)
    kw = {"rate_min": -50.0, "rate_max": 50.0, "dt": 0.05} if rate else {}
    alloc = make_allocator(method, B, lo, hi, **kw)
    rng = np.random.default_rng(40)
    warmup = B @ rng.uniform(lo, hi, size=(5, B.shape[1])).T
    for nu in warmup.T:
        alloc(nu * 1.5)  # leave some warm-start state behind
    copies = _copies(alloc)
    demands = B @ rng.uniform(lo, hi, size=(8, B.shape[1])).T * 1.3
    expected = [alloc(nu) for nu in demands.T]
    for how, other in copies.items():
        for nu, exp in zip(demands.T, expected, strict=True):
            got = other(nu)
            # the same answer: exactly for the direct methods, to ADMM rounding for OSQP
            tol = 1e-9 * (1 + np.abs(hi).max()) if method == "osqp" else 0.0
            np.testing.assert_allclose(got.u, exp.u, atol=tol, rtol=0, err_msg=how)
            assert got.status == exp.status


@pytest.mark.parametrize("method", [m for m in ALL if m != "sla"])
def test_unattainable_demand_is_never_optimal(method: str) -> None:
    """ROV, demand [30, 20, 5]: HiGHS says unattainable (l1 error 3.0).

    Before: wls, dca and linf said "optimal" (wls with vce 5.17), while none,
    cgi and sequential said "saturated".
    """
    lo, hi = np.full(4, -10.0), np.full(4, 16.0)
    nu_d = np.array([30.0, 20.0, 5.0])
    assert highs_l1(rov().B, lo, hi, nu_d) > 1.0
    res = make_allocator(method, rov().B, lo, hi)(nu_d)
    assert res.status == "saturated" and not res.attained and res.success


@pytest.mark.parametrize("method", ["dca", "simplex", "linf", "wls", "pdip", "osqp"])
def test_attainable_demand_is_optimal_for_every_optimising_method(method: str) -> None:
    lo, hi = np.full(4, -10.0), np.full(4, 16.0)
    nu_d = rov().B @ np.array([3.0, -4.0, 12.0, 1.0])
    opts = {"gamma": 1e8} if method in ("wls", "pdip", "osqp") else {}
    res = make_allocator(method, rov().B, lo, hi, **opts)(nu_d)
    assert res.status == "optimal" and res.attained


@pytest.mark.parametrize("method", ALL)
def test_reset_answers_as_a_new_allocator_would(method: str) -> None:
    B, lo, hi = args_for(method)
    rng = np.random.default_rng(42)
    demands = (B @ rng.uniform(lo, hi, size=(12, B.shape[1])).T * 1.4).T
    used = make_allocator(method, B, lo, hi, rate_min=-40.0, rate_max=40.0, dt=0.05)
    for nu in demands[::-1]:
        used(nu)
    used.reset()
    fresh = make_allocator(method, B, lo, hi, rate_min=-40.0, rate_max=40.0, dt=0.05)
    for nu in demands:
        a, b = used(nu), fresh(nu)
        np.testing.assert_array_equal(a.u, b.u)
        assert a.iterations == b.iterations and a.status == b.status


def test_reset_keeps_what_update_changed() -> None:
    p = rov()
    a = make_allocator("wls", p.B, p.u_min, p.u_max)
    hi = p.u_max.copy()
    hi[1] = 0.0
    a.update(u_max=hi)
    a.reset()
    np.testing.assert_array_equal(a.u_max, hi)


@pytest.mark.parametrize("method", ALL)
def test_options_are_declared_once_and_checked_alike(method: str) -> None:
    """The constructor and make_allocator refuse an unknown option the same way."""
    cls = ALLOCATORS[method]
    B, lo, hi = args_for(method)
    for construct in (lambda: cls(B, lo, hi, gama=1.0),
                      lambda: make_allocator(method, B, lo, hi, gama=1.0)):  # fmt: skip
        with pytest.raises(TypeError, match=r"unknown option\(s\) 'gama'") as info:
            construct()
        for name in cls.option_names():
            assert name in str(info.value)
    a = cls(B, lo, hi)
    opts = a.options()
    assert list(opts) == list(cls.option_names())
    for name in cls.option_names():
        assert hasattr(a, name)  # stored as an attribute, checked
    # options() rebuilds the same allocator
    again = make_allocator(method, B, lo, hi, **opts)
    nu = B @ (0.3 * hi)
    np.testing.assert_array_equal(again(nu).u, make_allocator(method, B, lo, hi)(nu).u)


def test_one_solve_hook_per_method() -> None:
    for cls in ALLOCATORS.values():
        assert "_solve" in vars(cls) or any("_solve" in vars(k) for k in cls.__mro__[1:-2])
        assert not any("_solve_and_finish" in vars(k) for k in cls.__mro__)


def test_results_carry_extras_without_a_per_call_allocation() -> None:
    from allocenvs.allocation._result import NO_EXTRAS

    p = rov()
    for method in ALL:
        if method == "sla":
            continue
        res = make_allocator(method, p.B, p.u_min, p.u_max)(np.array([5.0, 3.0, 0.2]))
        if method == "dca":
            assert set(res.extras) == {"scale"} and res.extras["scale"] > 1.0
        else:
            assert res.extras is NO_EXTRAS
    assert not hasattr(make_allocator("dca", p.B, p.u_min, p.u_max), "scale")


CASES = [(m, p) for m in ALL for p in PROBLEMS if applicable(m, p)]


IDS = [f"{m}-{p.name}" for m, p in CASES]


@pytest.mark.parametrize(("method", "problem"), CASES, ids=IDS)
def test_result_is_feasible_and_consistent(method: str, problem: Problem) -> None:
    rng = np.random.default_rng(0)
    alloc = build(method, problem)
    for nu_d in problem.demands(rng, 12):
        res = alloc(nu_d)
        assert isinstance(res, AllocationResult)
        assert res.u.shape == (problem.m,) and np.all(np.isfinite(res.u))
        assert np.all(res.u >= problem.u_min) and np.all(res.u <= problem.u_max)
        np.testing.assert_allclose(res.nu, problem.B @ res.u, rtol=1e-12, atol=1e-12)
        assert res.vce == pytest.approx(virtual_control_error(nu_d, res.nu), abs=1e-12)
        assert res.de == pytest.approx(direction_error(nu_d, res.nu), abs=1e-9)
        allowed = {"optimal", "saturated", "no_scale"}
        if method == "osqp":  # ADMM may stop at its iteration limit on stiff problems
            allowed.add("max_iter")
        assert res.status in allowed, res.status
        assert res.success == (res.status in {"optimal", "saturated"})
        # "met" is the same test for every method: vce within its tolerance
        tol_abs, tol_rel = alloc.attain_tolerance
        assert res.attained == (res.vce <= tol_abs + tol_rel * np.linalg.norm(nu_d))
        if res.success:
            assert (res.status == "optimal") == res.attained


# tolerances on ||B u - nu_d|| for attainable demands, relative to 1 + ||nu_d||;
# the QP methods trade error for control effort, so they are run with a large gamma
ATTAIN_TOL = {"dca": 1e-10, "simplex": 1e-10, "linf": 1e-9, "wls": 1e-6, "pdip": 1e-6,
              "osqp": 1e-4}  # fmt: skip


ATTAIN_OPTS = {"wls": {"gamma": 1e9}, "pdip": {"gamma": 1e9}, "osqp": {"gamma": 1e7}}


@pytest.mark.parametrize(
    ("method", "problem"),
    [(m, p) for m in OPTIMISING for p in PROBLEMS if applicable(m, p)],
    ids=[f"{m}-{p.name}" for m in OPTIMISING for p in PROBLEMS if applicable(m, p)],
)
def test_attainable_demands_are_met(method: str, problem: Problem) -> None:
    rng = np.random.default_rng(1)
    alloc = build(method, problem, **ATTAIN_OPTS.get(method, {}))
    for _ in range(10):
        nu_d = problem.B @ problem.interior_point(rng)
        res = alloc(nu_d)
        assert res.vce <= ATTAIN_TOL[method] * (1.0 + np.linalg.norm(nu_d)), (res.vce, nu_d)


def test_a_diagonal_weight_may_be_given_as_a_diagonal_matrix() -> None:
    """``weight_vector``: a diagonal matrix is its diagonal; any other matrix is refused."""
    got = weight_vector("Wu", np.diag([1.0, 2.0]), 2)
    assert got.shape == (2,)
    np.testing.assert_array_equal(got, [1.0, 2.0])
    for bad in ([[1.0, 0.5], [0.0, 2.0]], [[1.0, 0.0], [1e-300, 2.0]], np.eye(3)):
        with pytest.raises(ValueError, match=r"Wu must be a diagonal \(2, 2\) matrix"):
            weight_vector("Wu", bad, 2)
    # through a method with a diagonal weight: CGI's hand case of test_allocation_cgi.py
    # (B = [1 1 1], nu_d = 3, Wu = diag(1, 2, 2), u_max_0 = 1.5 -> (1.5, .75, .75))
    B, lo, hi = np.array([[1.0, 1.0, 1.0]]), np.full(3, -5.0), np.array([1.5, 5.0, 5.0])
    res = make_allocator("cgi", B, lo, hi, Wu=np.diag([1.0, 2.0, 2.0]))(np.array([3.0]))
    np.testing.assert_allclose(res.u, [1.5, 0.75, 0.75], atol=1e-12)


@pytest.mark.parametrize("bad", [[1.0, 0.0], [1.0, -2.0], [1.0, np.inf], [np.nan, 1.0], 0.0])
def test_a_zero_negative_or_non_finite_weight_entry_is_refused(bad) -> None:
    """Weights must be finite and positive (``Wu = 0`` would make ``Wu^-1`` infinite)."""
    with pytest.raises(ValueError, match="Wu must have finite positive entries"):
        weight_vector("Wu", bad, 2)
    with pytest.raises(ValueError, match="Wu must have finite positive diagonal entries"):
        weight_matrix("Wu", bad, 2)
    B, lo, hi = np.eye(2), np.full(2, -1.0), np.full(2, 1.0)
    for method in ("cgi", "pinv"):  # a diagonal weight, and a matrix one
        with pytest.raises(ValueError, match="Wu must have finite positive"):
            make_allocator(method, B, lo, hi, Wu=bad)


# (method, option, value, match): every weight and preference error names its option
NAMED_ERRORS = [
    ("cgi", "Wu", "abc", TypeError, r"^Wu must be an array of real numbers, got str"),
    ("cgi", "Wu", [[1, 2], [3]], ValueError, r"^Wu must be an array of real numbers"),
    ("cgi", "Wu", [1.0, 2.0, 3.0], ValueError, r"^Wu has shape \(3,\), expected \(4,\)"),
    ("cgi", "Wu", [1.0, 0.0, 1.0, 1.0], ValueError, r"^Wu must have finite positive entries"),
    ("pinv", "Wu", "abc", TypeError, r"^Wu must be an array of real numbers, got str"),
    ("pinv", "Wu", np.eye(3), ValueError, r"^Wu has shape \(3, 3\), expected \(4,\) or \(4, 4\)"),
    ("pinv", "Wu", np.full((4, 4), np.inf), ValueError, r"^Wu must be finite"),
    ("pinv", "Wu", np.ones((4, 4)), ValueError, r"^Wu must be nonsingular"),
    ("pinv", "u_pref", [1.0, 2.0, 3.0], ValueError,
     r"^u_pref has shape \(3,\), expected \(4,\) \(one per actuator\)"),
    ("pinv", "u_pref", [0.0, 0.0, 0.0, np.inf], ValueError, r"^u_pref must be finite"),
    ("wls", "warm_start", 1, TypeError, r"^warm_start must be True or False, got int 1"),
    ("osqp", "polish", "yes", TypeError, r"^polish must be True or False, got str 'yes'"),
]  # fmt: skip


@pytest.mark.parametrize(("method", "option", "value", "exc", "match"), NAMED_ERRORS)
def test_weight_preference_and_flag_errors_name_the_option(
    method, option, value, exc, match
) -> None:
    """docs/allocation.md, "Input errors": every bad argument is an error that names it."""
    with pytest.raises((ValueError, TypeError), match=match) as err:
        make_allocator(method, *args_for(method), **{option: value})
    assert err.type is exc


def test_a_scaled_demand_reports_the_iterations_and_extras_of_its_solve() -> None:
    """Beyond the demand limit DCA solves the demand scaled down to the limit.

    Its iteration count is that solve's, and ``extras["scale"]`` is restated for
    the demand as given (docs/allocation.md): HiGHS's largest scale of the
    direction, divided by the demand's size.
    """
    B, lo, hi = args_for("dca")
    direction = np.array([0.6, -0.8, 0.1])
    a_dir = highs_dca_scale(B, lo, hi, direction)
    assert 0.0 < a_dir < 1e4
    alloc = make_allocator("dca", B, lo, hi)
    for size in (1e20, 1e300):
        nu_d = direction * size
        assert np.abs(nu_d).max() > alloc.demand_limit  # the scaled path
        res = alloc(nu_d)
        at_limit = make_allocator("dca", B, lo, hi)(
            nu_d * (alloc.demand_limit / np.abs(nu_d).max())
        )
        assert type(res.iterations) is int and res.iterations >= 1
        assert res.iterations == at_limit.iterations
        assert res.extras["scale"] == pytest.approx(a_dir / size, rel=1e-7)


def test_the_tolerance_of_met_follows_an_updated_b() -> None:
    """``update(B=...)``: the demand limit and the tolerance follow the new B (worked by hand).

    WLS, n = m = 1, B = [b], Wu = Wv = 1, gamma = 1e4, box [-1, 1]: ``R = |b|``, the
    one singular value and column norm is ``|b|``, so ``q = min(1e-3, 4 / (1 + gamma
    b^2))`` and ``tol_abs = q R``; the demand limit is ``1e9 |b|``.
    """
    alloc = make_allocator("wls", [[1.0]], [-1.0], [1.0], gamma=1e4)
    for b in (1.0, 2.0, 0.5):
        if b != 1.0:
            alloc.update(B=[[b]])
        q = min(1e-3, 4.0 / (1.0 + 1e4 * b * b))  # QP_RTOL_CAP = 1e-3 (b = 0.5 is capped)
        tol_abs, tol_rel = alloc.attain_tolerance
        assert tol_abs == pytest.approx(q * b, rel=1e-12) and tol_rel == 0.0
        assert alloc.demand_limit == pytest.approx(1e9 * b, rel=1e-15)


def test_repr_names_the_class_and_the_sizes() -> None:
    B, lo, hi = args_for("pinv")
    assert repr(make_allocator("pinv", B, lo, hi)) == "PseudoInverse(n=3, m=4)"
    assert repr(make_allocator("none", B[:2], lo, hi)) == "PseudoInverse(n=2, m=4)"


def test_an_option_read_on_the_class_is_its_descriptor() -> None:
    """``Option.__get__``: class access gives the Option; an unset instance one raises."""
    opt = PseudoInverse.rcond
    assert isinstance(opt, Option) and opt.name == "rcond" and opt.default == 1e-10
    bare = PseudoInverse.__new__(PseudoInverse)  # the constructor has not stored it
    with pytest.raises(AttributeError, match="option 'rcond' is not set yet"):
        _ = bare.rcond


@pytest.mark.parametrize("method", ["wls", "pdip", "osqp"])
def test_fixing_or_freeing_an_actuator_updates_the_tolerance(method: str) -> None:
    """docs/allocation.md: the QP tolerance ``q`` is recomputed when an actuator becomes
    fixed or free, so after ``update`` it is a fresh allocator's on the same data."""
    B = np.array([[1.0, 1.0, 0.2], [0.0, 1.0, -1.0]])
    lo, hi = -np.ones(3), np.ones(3)
    alloc = make_allocator(method, B, lo, hi, gamma=1e4)
    fixed_lo, fixed_hi = lo.copy(), hi.copy()
    fixed_lo[1] = fixed_hi[1] = 0.5  # actuator 1 stuck
    for new_lo, new_hi in ((fixed_lo, fixed_hi), (lo, hi)):  # fixed, then free again
        alloc.update(u_min=new_lo, u_max=new_hi)
        fresh = make_allocator(method, B, new_lo, new_hi, gamma=1e4)
        assert alloc.attain_tolerance == fresh.attain_tolerance
    stuck = make_allocator(method, B, fixed_lo, fixed_hi, gamma=1e4)
    assert stuck.attain_tolerance != alloc.attain_tolerance  # the two differ: the test can see it


def test_error_messages_name_the_method_the_aliases_and_the_way_out() -> None:
    from allocenvs.allocation import register_allocator
    from allocenvs.allocation.pseudo_inverse import PseudoInverse

    B = np.eye(2)
    with pytest.raises(TypeError, match=r"^allocator 'wls'"):
        make_allocator("wls", B, -1, 1, gama=1.0)
    with pytest.raises(ValueError, match=r"\(aliases: none = pinv\)"):
        make_allocator("zzzz", B, -1, 1)
    clash = type("Clash", (PseudoInverse,), {"name": "wls"})
    with pytest.raises(ValueError, match=r"or pass replace=True to replace it$"):
        register_allocator(clash)
