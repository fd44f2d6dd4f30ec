"""allocenvs.allocation.wls: the active-set weighted least squares QP.

Oracles: BVLS (scipy ``lsq_linear``), the KKT conditions, closed forms.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from oracles import (
    stacked_qp,
)
from problems import (
    PROBLEMS,
    box_problems,
    build,
    quadrotor,
    rov,
)
from scipy.optimize import lsq_linear

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


def test_reset_drops_warm_start() -> None:
    p = quadrotor()
    alloc = make_allocator("wls", p.B, p.u_min, p.u_max, **p.opts("wls"))
    first = alloc(np.array([8.0, 0.05, 0.0, 0.3]))
    again = alloc(np.array([8.0, 0.05, 0.0, 0.3]))
    assert again.iterations <= first.iterations
    alloc.reset()
    assert np.all(alloc.working_set == 0)
    assert alloc(np.array([8.0, 0.05, 0.0, 0.3])).iterations == first.iterations


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(box_problems(), st.floats(0, 6))
def test_property_wls_is_optimal(data, log_gamma) -> None:
    B, lo, hi, nu = data
    gamma = 10.0**log_gamma
    u = make_allocator("wls", B, lo, hi, gamma=gamma)(nu).u
    A = np.vstack([np.sqrt(gamma) * B, np.eye(B.shape[1])])
    b = np.concatenate([np.sqrt(gamma) * nu, np.zeros(B.shape[1])])
    ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
    c, cr = np.sum((A @ u - b) ** 2), np.sum((A @ ref - b) ** 2)
    assert c - cr <= 1e-9 * (cr + 1e-9 * (b @ b) + 1e-12)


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


def test_wls_extreme_weight_ratio_keeps_both_terms() -> None:
    """Before: [0, 0] at 1e10 (right at 1e9: [0, .5]); the second actuator has no effect."""
    for k in (1e9, 1e10, 1e14, 1e20):
        u = make_allocator("wls", [[k, 0], [0, 0]], -1, 1, u_pref=[0, 0.5])(np.zeros(2)).u
        np.testing.assert_allclose(u, [0.0, 0.5], atol=1e-12)


def test_wls_minimises_the_error_term_with_columns_1e15_apart() -> None:
    """A 4 x 5 case with column scales 1e-1..1e15: before, wls said "optimal" with vce 5.5e12.

    The demand is attainable (B u* for u* inside the box), so the exact QP
    optimum misses it by at most ||u*|| / sqrt(gamma) = 1e-3 (its cost is no more
    than u*'s), far below the rounding of a 1e15 demand: the answer must be
    exact to rounding, and no worse than BVLS's (pdip and osqp reach 7 and 13).
    """
    B = np.array([
        [1.0815215037545660e-01, 2.2401566334960283e+12, 5.2597379417792904e+00,
         7.2166306827003242e+00, 5.0707212537873531e+14],
        [-3.1186492230573970e-01, 1.3163954057127271e+12, -7.0127987177912274e+00,
         6.9555055281370604e-01, -2.1383953375270203e+13],
        [3.1427462079075019e-01, 8.1911013879732773e+12, -6.4732031754449855e+00,
         1.5870683780774766e-01, -5.7091873191819712e+14],
        [7.7822965972555525e-01, -5.0322247951422178e+12, -1.1053199227980540e+01,
         -1.6950841681657786e-01, 1.5630021893707212e+15],
    ])  # fmt: skip
    nu_d = B @ np.array([0.5, -0.3, 0.2, 0.7, -0.6])
    res = make_allocator("wls", B, -1, 1)(nu_d)
    assert res.status == "optimal"
    assert res.vce <= 1e-15 * np.linalg.norm(nu_d)
    A = np.vstack([1e3 * B, np.eye(5)])
    ref = lsq_linear(A, np.r_[1e3 * nu_d, np.zeros(5)], bounds=(-1, 1), method="bvls").x
    assert res.vce <= np.linalg.norm(B @ ref - nu_d) + 1e-15 * np.linalg.norm(nu_d)


def test_wls_kkt_conditions() -> None:
    """Projected gradient of the stacked problem vanishes at the WLS answer (no solver needed)."""
    rng = np.random.default_rng(5)
    for problem in PROBLEMS:
        opts = problem.opts("wls")
        Wu = np.broadcast_to(np.asarray(opts.get("Wu", 1.0), dtype=float), (problem.m,))
        alloc = build("wls", problem, gamma=1e4)
        for nu_d in problem.demands(rng, 6):
            u = alloc(nu_d).u
            A, b = stacked_qp(problem.B, nu_d, 1e4, Wu=Wu)
            g = A.T @ (A @ u - b)
            gs = np.abs(A).max() * (np.abs(b).max() + np.abs(A).max() * np.abs(u).max())
            at_lo = u <= problem.u_min + 1e-12 * (1 + np.abs(problem.u_min))
            at_hi = u >= problem.u_max - 1e-12 * (1 + np.abs(problem.u_max))
            free = ~(at_lo | at_hi)
            assert np.all(np.abs(g[free]) <= 1e-8 * gs)
            assert np.all(g[at_lo & ~at_hi] >= -1e-8 * gs)
            assert np.all(g[at_hi & ~at_lo] <= 1e-8 * gs)


def test_a_bound_that_becomes_infinite_frees_its_actuator_from_the_warm_start() -> None:
    """B = [1, 0.5], u in [-1, 1], gamma = 1e6.  nu_d = 3 puts both actuators at u_max
    (the working set (+1, +1)).  Then u_max_0 = inf: with u_1 = 1 held, the cost
    u_0^2 + 1 + gamma (u_0 + 0.5 - 3)^2 is least at u_0 = 2.5 gamma / (1 + gamma), and u_1
    stays (its gradient 2 - 2.5 gamma / (1 + gamma) < 0 pushes it up).  By the module
    docstring's method, a warm start from the old point with actuator 0 freed (a bound that
    vanished cannot hold it) solves this in one iteration: the subproblem's step is feasible
    and the one multiplier non-negative.  The same answer as a fresh allocator's; and the
    mirror image for u_min."""
    gamma = 1e6
    B = np.array([[1.0, 0.5]])
    u_star = 2.5 * gamma / (1.0 + gamma)
    for sign, bound in ((1.0, "u_max"), (-1.0, "u_min")):
        alloc = make_allocator("wls", B, -1.0, 1.0, gamma=gamma)
        first = alloc(np.array([3.0 * sign]))
        np.testing.assert_array_equal(first.u, [sign, sign])
        np.testing.assert_array_equal(alloc.working_set, [sign, sign])
        new = np.array([sign * np.inf, sign])
        alloc.update(**{bound: new})
        res = alloc(np.array([3.0 * sign]))
        np.testing.assert_allclose(res.u, [sign * u_star, sign], rtol=1e-14, atol=0)
        assert res.iterations == 1 and res.success
        lo, hi = (np.array([-1.0, -1.0]), new) if sign > 0 else (new, np.array([1.0, 1.0]))
        cold = make_allocator("wls", B, lo, hi, gamma=gamma)(np.array([3.0 * sign]))
        np.testing.assert_allclose(res.u, cold.u, rtol=1e-14, atol=0)

        # the other bounds vanish too, under no actuator: the warm start stays optimal
        other = "u_min" if sign > 0 else "u_max"
        alloc.update(**{other: np.full(2, -sign * np.inf)})
        again = alloc(np.array([3.0 * sign]))
        np.testing.assert_allclose(again.u, [sign * u_star, sign], rtol=1e-14, atol=0)
        assert again.iterations == 1
