"""The allocation API: registry, errors, update/reset, warm starts, failures, metrics, SLA."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles import bvls_qp, cgi_reference, highs_dca_scale, weighted_pinv
from problems import PROBLEMS, grasp, quadrotor, rov
from scipy.optimize import linprog, lsq_linear

from allocenvs.allocation import (
    ALLOCATOR_ALIASES,
    ALLOCATORS,
    RateLimited,
    direction_error,
    grasp_matrix,
    internal_moment,
    internal_wrench,
    load_sharing_closed_form,
    make_allocator,
    rate_window,
    virtual_centre_offset,
    virtual_control_error,
)

ALL = sorted(ALLOCATORS)


def _args(method: str):
    p = grasp() if method == "sla" else rov()
    return p.B, p.u_min, p.u_max


# ---------------------------------------------------------------- registry
def test_registry_names_the_dissertation_methods_and_more() -> None:
    assert {"pinv", "dca", "simplex", "wls", "pdip", "osqp", "sla"} <= set(ALLOCATORS)
    assert {"linf", "cgi", "sequential"} <= set(ALLOCATORS)
    # the dissertation's "none" is an alias, not a second registry entry
    assert ALLOCATOR_ALIASES == {"none": "pinv"} and "none" not in ALLOCATORS
    for name, cls in ALLOCATORS.items():
        assert cls.name == name
        assert cls.__module__.startswith("allocenvs.allocation.")
        doc = __import__(cls.__module__, fromlist=["_"]).__doc__
        # one module per method, whose docstring states its problem (or, for the
        # heuristics, its algorithm) in the shared vocabulary
        assert (doc and doc.count("\n") >= 10 and "u_min" in doc) or "nu_d" in doc, name


def test_unknown_name_suggests_nearest() -> None:
    with pytest.raises(ValueError, match=r"unknown allocator 'wsl'.*did you mean 'wls'"):
        make_allocator("wsl", *_args("wls"))
    with pytest.raises(ValueError, match="simplex"):
        make_allocator("simplx", *_args("wls"))


@pytest.mark.parametrize("method", ALL)
def test_unknown_option_is_type_error(method: str) -> None:
    with pytest.raises(TypeError, match="gama"):
        make_allocator(method, *_args(method), gama=1.0)


def test_rate_options_need_all_three() -> None:
    with pytest.raises(TypeError, match="dt"):
        make_allocator("wls", *_args("wls"), rate_min=-1.0, rate_max=1.0)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("method", ALL)
def test_bad_demand_is_value_error_naming_it(method: str) -> None:
    alloc = make_allocator(method, *_args(method))
    n = alloc.n
    for bad, pattern in (
        (np.full(n, np.nan), "nu_d must be finite"),
        (np.r_[np.inf, np.zeros(n - 1)], "nu_d must be finite"),
        (np.zeros(n + 1), rf"nu_d has shape \({n + 1},\), expected \({n},\)"),
        (np.zeros((n, 1)), "nu_d has shape"),
    ):
        with pytest.raises(ValueError, match=pattern):
            alloc(bad)


@pytest.mark.parametrize("method", ALL)
def test_bad_problem_data_is_value_error_naming_it(method: str) -> None:
    B, lo, hi = _args(method)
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
    B, _, hi = _args(method)
    with pytest.raises(ValueError, match="needs finite u_min and u_max"):
        make_allocator(method, B, np.full(B.shape[1], -np.inf), hi)


def test_bad_weights_are_value_errors() -> None:
    B, lo, hi = _args("wls")
    with pytest.raises(ValueError, match="Wv has shape"):
        make_allocator("wls", B, lo, hi, Wv=np.ones(4))
    with pytest.raises(ValueError, match="Wu must have finite positive"):
        make_allocator("wls", B, lo, hi, Wu=[1, 0, 1, 1])
    with pytest.raises(ValueError, match="gamma must be a positive finite number"):
        make_allocator("pdip", B, lo, hi, gamma=-1)
    with pytest.raises(ValueError, match="max_iter must be a positive integer"):
        make_allocator("wls", B, lo, hi, max_iter=0)
    with pytest.raises(ValueError, match="shares must sum to 1"):
        make_allocator("sla", *_args("sla"), shares=(0.6, 0.6))


# ---------------------------------------------------------------- warm start
SEQ_METHODS = ["wls", "osqp"]


@pytest.mark.parametrize("method", SEQ_METHODS)
@pytest.mark.parametrize("problem", PROBLEMS[:4], ids=[p.name for p in PROBLEMS[:4]])
def test_warm_start_never_changes_the_answer(method: str, problem) -> None:
    rng = np.random.default_rng(12)
    opts = problem.opts(method)
    warm = make_allocator(method, problem.B, problem.u_min, problem.u_max, **opts)
    cold = make_allocator(method, problem.B, problem.u_min, problem.u_max, warm_start=False, **opts)
    # a smooth stream that leaves and re-enters the attainable set
    base = problem.demands(rng, 2)
    Wu = np.broadcast_to(np.asarray(opts.get("Wu", 1.0), dtype=float), (problem.m,))

    def cost(u: np.ndarray, nu_d: np.ndarray) -> float:
        return float(np.sum((Wu * u) ** 2) + 1e6 * np.sum((problem.B @ u - nu_d) ** 2))

    it_warm = it_cold = 0
    for t in np.linspace(0, 2 * np.pi, 60):
        nu_d = np.cos(t) * base[0] + np.sin(t) * base[1]
        a, b = warm(nu_d), cold(nu_d)
        if method == "wls":  # exact: the same minimiser
            np.testing.assert_allclose(a.u, b.u, atol=1e-9 * (1 + np.abs(problem.u_max).max()))
        else:  # ADMM: the same cost to its tolerance (flat directions may differ in u)
            ca, cb = cost(a.u, nu_d), cost(b.u, nu_d)
            assert abs(ca - cb) <= 1e-5 * max(ca, cb) + 1e-9 * float(nu_d @ nu_d) * 1e6
        it_warm += a.iterations
        it_cold += b.iterations
    if method == "wls":
        assert it_warm <= it_cold


def test_reset_drops_warm_start() -> None:
    p = quadrotor()
    alloc = make_allocator("wls", p.B, p.u_min, p.u_max, **p.opts("wls"))
    first = alloc(np.array([8.0, 0.05, 0.0, 0.3]))
    again = alloc(np.array([8.0, 0.05, 0.0, 0.3]))
    assert again.iterations <= first.iterations
    alloc.reset()
    assert np.all(alloc.working_set == 0)
    assert alloc(np.array([8.0, 0.05, 0.0, 0.3])).iterations == first.iterations


# ---------------------------------------------------------- actuator failure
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


@pytest.mark.parametrize("method", ["wls", "pdip", "osqp"])
def test_lost_actuator_goes_to_preferred_control(method: str) -> None:
    """A zero column has no effect, so the QP optimum holds it at u_pref (an exact property)."""
    p = rov()
    u_pref = np.array([1.0, -2.0, 3.0, 0.5])
    alloc = make_allocator(method, p.B, p.u_min, p.u_max, u_pref=u_pref)
    B = p.B.copy()
    B[:, 3] = 0.0
    alloc.update(B=B)
    for nu_d in p.demands(np.random.default_rng(14), 6):
        assert alloc(nu_d).u[3] == pytest.approx(0.5, abs=1e-5)


def test_near_singular_b_does_not_blow_up_pseudo_inverse() -> None:
    """A column scaled to 1e-13 (a dying actuator) must not make 'none' command 1e13."""
    p = rov()
    B = p.B.copy()
    B[:, :2] *= 1e-13
    alloc = make_allocator("none", B, -np.inf, np.inf)
    u = alloc(np.array([5.0, 5.0, 1.0])).u
    assert np.abs(u).max() < 1e3


# ---------------------------------------------------------------- metrics
def test_metrics_analytic_cases() -> None:
    assert virtual_control_error([3.0, 4.0], [0.0, 0.0]) == pytest.approx(5.0)
    assert direction_error([1.0, 0.0], [2.0, 0.0]) == pytest.approx(0.0)
    assert direction_error([1.0, 0.0], [-3.0, 0.0]) == pytest.approx(2.0)
    assert direction_error([1.0, 0.0], [0.0, 5.0]) == pytest.approx(np.sqrt(2.0))
    # U-06 zero cases
    assert direction_error([1.0, 2.0], [0.0, 0.0]) == pytest.approx(1.0)
    assert direction_error([0.0, 0.0], [1.0, 0.0]) == 0.0
    assert direction_error([0.0, 0.0], [0.0, 0.0]) == 0.0
    batch = direction_error([[1.0, 0.0], [0.0, 0.0]], [[0.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(batch, [np.sqrt(2.0), 0.0])
    with pytest.raises(ValueError, match="same shape"):
        virtual_control_error([1.0, 2.0], [1.0])


# ---------------------------------------------------------------- SLA
R = np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])


def test_sla_weight_support_example() -> None:
    """Eq. (3.119): h_c = (0, 0, 68.67, 0, 0, 0) with shares 0.6/0.4."""
    G = grasp_matrix(R)
    alloc = make_allocator("sla", G, -np.inf, np.inf, shares=(0.6, 0.4))
    h = alloc(np.array([0, 0, 68.67, 0, 0, 0])).u.reshape(2, 6)
    np.testing.assert_allclose(h[0], [0, 0, 41.137, 0, -0.816, 0], atol=1e-3)
    np.testing.assert_allclose(h[1], [0, 0, 27.533, 0, -0.544, 0], atol=1e-3)
    np.testing.assert_allclose(virtual_centre_offset(R, (0.6, 0.4)), [-0.02, 0, 0], atol=1e-15)
    np.testing.assert_allclose(internal_moment(R, (0.6, 0.4), [0, 0, 68.67]), [0, 1.3734, 0])


def test_sla_equals_closed_form_and_kkt_solution() -> None:
    rng = np.random.default_rng(15)
    for _ in range(20):
        r = rng.normal(size=(3, 3)) * 0.2
        beta = rng.dirichlet(np.ones(3))
        R_c = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        G = grasp_matrix(r @ R_c.T)  # contact points in the world frame
        h_c = rng.normal(size=6) * 10
        h = make_allocator("sla", G, -np.inf, np.inf, shares=beta)(h_c).u
        np.testing.assert_allclose(G @ h, h_c, atol=1e-10)
        # KKT of min sum ||h_i||^2 / beta_i s.t. G h = h_c, solved directly
        W = np.diag(np.repeat(1.0 / beta, 6))
        K = np.block([[2 * W, G.T], [G, np.zeros((6, 6))]])
        sol = np.linalg.solve(K, np.concatenate([np.zeros(18), h_c]))
        np.testing.assert_allclose(h, sol[:18], atol=1e-9)
        np.testing.assert_allclose(
            h.reshape(3, 6), load_sharing_closed_form(h_c, r @ R_c.T, beta), atol=1e-9
        )
        # the load-sharing answer has no internal part... only when shares are equal;
        # in general its internal wrench is what the projector says it is
        hi = internal_wrench(G, h)
        np.testing.assert_allclose(G @ hi, 0.0, atol=1e-9)


def test_sla_maps_of_spec() -> None:
    G = grasp_matrix(R)
    alloc = make_allocator("sla", G, -np.inf, np.inf, shares=(0.6, 0.4))
    S = np.column_stack([alloc(e).u for e in np.eye(6)])
    S1 = S[:6]
    assert S1[1, 1] == pytest.approx(0.599049, abs=1e-6)
    assert S1[1, 5] == pytest.approx(-0.047544, abs=1e-6)
    assert S1[4, 2] == pytest.approx(-0.011886, abs=1e-6)
    assert S1[4, 4] == pytest.approx(0.594295, abs=1e-6)


# ---------------------------------------------------------------- rate limits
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


# ---------------------------------------------------------------- properties
finite = st.floats(-5, 5, allow_nan=False, allow_infinity=False)


@st.composite
def problems(draw):
    n = draw(st.integers(2, 5))
    m = draw(st.integers(n, 2 * n + 2))
    B = np.array(draw(st.lists(finite, min_size=n * m, max_size=n * m))).reshape(n, m)
    lo = -np.array(draw(st.lists(st.floats(0, 2), min_size=m, max_size=m)))
    width = np.array(draw(st.lists(st.floats(0.01, 3), min_size=m, max_size=m)))
    nu = np.array(draw(st.lists(finite, min_size=n, max_size=n)))
    return B, lo, lo + width, nu


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_property_every_method_stays_in_bounds(data) -> None:
    B, lo, hi, nu = data
    for method in ALL:
        if method == "sla":
            continue
        res = make_allocator(method, B, lo, hi)(nu)
        assert np.all(np.isfinite(res.u))
        assert np.all(res.u >= lo) and np.all(res.u <= hi)
        assert res.vce >= 0 and 0 <= res.de <= 2 + 1e-12


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems(), st.floats(0, 6))
def test_property_wls_is_optimal(data, log_gamma) -> None:
    B, lo, hi, nu = data
    gamma = 10.0**log_gamma
    u = make_allocator("wls", B, lo, hi, gamma=gamma)(nu).u
    A = np.vstack([np.sqrt(gamma) * B, np.eye(B.shape[1])])
    b = np.concatenate([np.sqrt(gamma) * nu, np.zeros(B.shape[1])])
    ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
    c, cr = np.sum((A @ u - b) ** 2), np.sum((A @ ref - b) ** 2)
    assert c - cr <= 1e-9 * (cr + 1e-9 * (b @ b) + 1e-12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problems())
def test_property_simplex_error_never_above_any_feasible_point(data) -> None:
    """The l1 optimum is no worse than any sampled feasible command (weak optimality)."""
    B, lo, hi, nu = data
    res = make_allocator("simplex", B, lo, hi)(nu)
    err = np.abs(B @ res.u - nu).sum()
    rng = np.random.default_rng(0)
    samples = rng.uniform(lo, hi, size=(200, B.shape[1]))
    assert err <= np.abs(samples @ B.T - nu).sum(axis=1).min() + 1e-9


# ---------------------------------------------------------------- layering
def test_allocation_layer_imports_no_gymnasium_and_nothing_above() -> None:
    root = Path(__file__).resolve().parents[1] / "allocenvs" / "allocation"
    forbidden = ("gymnasium", "allocenvs.envs", "allocenvs.plants", "agents", "scripts", "torch")
    for path in root.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                assert not name.startswith(forbidden), f"{path.name} imports {name}"


def test_sla_needs_a_grasp_matrix_and_is_the_pseudo_inverse_for_one_agent() -> None:
    """What tests/problems.py's ``applicable`` assumes of the library, checked on it.

    SLA's columns come in blocks of ``agent_dim`` (default ``n``): ROV's 3 x 4 B is
    refused, naming the sizes; a square B is one agent carrying everything,
    which is the plain pseudo-inverse (numpy), clipped.
    """
    p, q = rov(), quadrotor()
    with pytest.raises(ValueError, match="B has 4 columns, not a multiple of agent_dim = 3"):
        make_allocator("sla", p.B, p.u_min, p.u_max)
    one = make_allocator("sla", q.B, -np.inf, np.inf)
    nu_d = np.array([8.0, 0.05, -0.02, 0.3])
    np.testing.assert_allclose(one(nu_d).u, weighted_pinv(q.B) @ nu_d, rtol=1e-9)
    # agent_dim splits the columns instead: the ROV's 4 thrusters as 2 agents of 2
    two = make_allocator("sla", p.B, p.u_min, p.u_max, agent_dim=2, shares=(0.75, 0.25))
    Wu = np.repeat(1.0 / np.sqrt([0.75, 0.25]), 2)  # min sum ||h_i||^2 / beta_i
    nu_d = np.array([3.0, 4.0, 0.5])
    np.testing.assert_allclose(two(nu_d).u, weighted_pinv(p.B, Wu) @ nu_d, atol=1e-10)


# ---------------------------------------------------------------- far-out demands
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
    args = _args(method)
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
    "the optimum and reports saturated (reported to the lead)",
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
    B, lo, hi = _args(method)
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


def test_osqp_setup_failure_is_a_value_error() -> None:
    p = quadrotor()
    with pytest.raises(ValueError, match="OSQP could not set up"):
        make_allocator("osqp", p.B, -1e300, 1e300)


def test_result_arrays_do_not_feed_back_into_the_warm_start() -> None:
    p = rov()
    alloc = make_allocator("wls", p.B, p.u_min, p.u_max)
    nu_d = np.array([30.0, 10.0, 2.0])
    first = alloc(nu_d)
    reference = first.u.copy()
    first.u[:] = 0.0  # a caller scribbling on its result
    again = alloc(nu_d)
    np.testing.assert_allclose(again.u, reference, atol=1e-12)
    assert again.iterations <= 1


def test_result_is_a_frozen_dataclass_with_the_contract_fields() -> None:
    import dataclasses

    res = make_allocator("wls", *_args("wls"))(np.array([1.0, 2.0, 0.1]))
    names = [f.name for f in dataclasses.fields(res)]
    assert names == [
        "u", "nu", "nu_d", "vce", "de", "status", "iterations", "attained", "extras"
    ]  # fmt: skip
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.vce = 0.0  # type: ignore[misc]
    assert all(getattr(res, name) is not None for name in names)  # every slot was set


def test_conditioning_range_by_hand() -> None:
    """kappa = gamma max_j ||Wv B_j||^2 / min_j Wu_jj^2 over the free actuators (docs)."""
    from allocenvs.allocation.conditioning import in_exact_range, kappa, spans_resolvable

    B = np.array([[2.0, 0.0, 0.0], [0.0, 1.0, 5.0]])
    lo, hi = np.array([-1.0, -1.0, 0.3]), np.array([1.0, 1.0, 0.3])  # actuator 3 is fixed
    alloc = make_allocator("wls", B, lo, hi, gamma=10.0, Wu=[1.0, 0.5, 1e-9])
    assert kappa(alloc) == pytest.approx(10.0 * 4.0 / 0.25)  # the fixed column is left out
    assert spans_resolvable(alloc)
    tiny = make_allocator("pdip", B, lo, hi, gamma=10.0, Wu=[1.0, 1e-5, 1.0])
    assert not spans_resolvable(tiny) and not in_exact_range("pdip", tiny)
    assert in_exact_range("wls", make_allocator("wls", B, lo, hi, gamma=10.0, Wu=[1.0, 1e-5, 1.0]))
    assert not in_exact_range("wls", make_allocator("wls", B, lo, hi, gamma=1e13))
