"""Every allocator on the shared problems, checked against solvers we did not write.

Oracles: scipy ``lsq_linear`` (BVLS) for the QP methods, HiGHS (through
``scipy.optimize.linprog``) for the LP methods, closed forms where they exist.
"""

from __future__ import annotations

import numpy as np
import pytest
from problems import OPTIMISING, PROBLEMS, Problem, applicable, quadrotor, rov
from scipy.optimize import linprog, lsq_linear

from allocenvs.allocation import (
    ALLOCATORS,
    AllocationResult,
    direction_error,
    make_allocator,
    virtual_control_error,
)

ALL = sorted(ALLOCATORS)
CASES = [(m, p) for m in ALL for p in PROBLEMS if applicable(m, p)]
IDS = [f"{m}-{p.name}" for m, p in CASES]


def build(method: str, problem: Problem, **extra: object):
    return make_allocator(
        method, problem.B, problem.u_min, problem.u_max, **{**problem.opts(method), **extra}
    )


# --------------------------------------------------------------- invariants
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


def test_sla_meets_any_demand_inside_bounds() -> None:
    from problems import grasp

    p = grasp()
    alloc = build("sla", p)
    rng = np.random.default_rng(2)
    for _ in range(20):
        h_c = rng.normal(size=6) * [10, 10, 40, 1, 1, 1]
        res = alloc(h_c)
        assert res.vce < 1e-10
        assert res.status == "optimal"


def test_unmanaged_saturation_reports_saturated() -> None:
    p = quadrotor()
    alloc = build("none", p)
    res = alloc(np.array([10.0, 0.0, 0.0, 2.0]))  # a yaw torque beyond reach
    assert res.status == "saturated"
    assert np.all(res.u >= 0) and res.vce > 0.1


# ------------------------------------------------------------- QP oracles
def _stacked(problem: Problem, gamma: float, Wu: np.ndarray, nu_d: np.ndarray):
    A = np.vstack([np.sqrt(gamma) * problem.B, np.diag(Wu)])
    b = np.concatenate([np.sqrt(gamma) * nu_d, np.zeros(problem.m)])
    return A, b


QP_TOL = {"wls": 1e-9, "pdip": 1e-7, "osqp": 2e-5}


@pytest.mark.parametrize("method", ["wls", "pdip", "osqp"])
@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_qp_methods_reach_bvls_cost(method: str, problem: Problem) -> None:
    rng = np.random.default_rng(3)
    gamma = 1e3
    Wu = np.asarray(problem.opts(method).get("Wu", np.ones(problem.m)), dtype=float)
    Wu = np.broadcast_to(Wu, (problem.m,))
    alloc = build(method, problem, gamma=gamma)
    for nu_d in problem.demands(rng, 10):
        A, b = _stacked(problem, gamma, Wu, nu_d)
        ref = lsq_linear(A, b, bounds=(problem.u_min, problem.u_max), method="bvls", tol=1e-15)
        cost_ref = float(np.sum((A @ ref.x - b) ** 2))
        res = alloc(nu_d)
        cost = float(np.sum((A @ res.u - b) ** 2))
        scale = cost_ref + 1e-9 * float(b @ b) + 1e-300
        assert (cost - cost_ref) / scale <= QP_TOL[method], (cost, cost_ref)
        assert (cost_ref - cost) / scale <= 1e-9  # nobody beats the exact optimum


def test_wls_weights_and_preferred_control_against_bvls() -> None:
    rng = np.random.default_rng(4)
    for _ in range(30):
        n, m = 3, 6
        B = rng.normal(size=(n, m))
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        Wv = np.diag(rng.uniform(0.5, 5, n))
        Wu = np.diag(rng.uniform(0.5, 2, m))
        u_pref = rng.uniform(lo, hi)
        gamma = 10 ** rng.uniform(0, 6)
        nu_d = rng.normal(size=n) * 2
        A = np.vstack([np.sqrt(gamma) * Wv @ B, Wu])
        b = np.concatenate([np.sqrt(gamma) * Wv @ nu_d, Wu @ u_pref])
        ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
        cost_ref = float(np.sum((A @ ref - b) ** 2))
        for method, tol in (("wls", 1e-9), ("pdip", 1e-7), ("osqp", 2e-5)):
            wu = np.diag(Wu) if method == "pdip" else Wu
            alloc = make_allocator(method, B, lo, hi, gamma=gamma, Wv=Wv, Wu=wu, u_pref=u_pref)
            u = alloc(nu_d).u
            cost = float(np.sum((A @ u - b) ** 2))
            assert cost - cost_ref <= tol * (cost_ref + 1e-9 * float(b @ b)), method
            if method == "wls":  # the minimiser is unique: the exact method finds it
                np.testing.assert_allclose(u, ref, atol=1e-7 * (1 + np.abs(ref).max()))


def test_wls_and_osqp_with_unbounded_actuators_against_bvls() -> None:
    """Infinite bounds on some actuators: still the optimum BVLS finds."""
    rng = np.random.default_rng(22)
    cases = [  # a case where an infinite bound once froze the working set
        (np.array([[0.0, -2.5, 0.5], [-0.5, 1.0, 0.5]]), np.array([-1.0, -1, -np.inf]),
         np.array([1.0, 1, np.inf]), np.array([-13.0, -6.0]))
    ]  # fmt: skip
    for _ in range(40):
        n, m = int(rng.integers(1, 5)), int(rng.integers(2, 7))
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        free = rng.random(m) < 0.4
        lo[free & (rng.random(m) < 0.7)] = -np.inf
        hi[free & (rng.random(m) < 0.7)] = np.inf
        cases.append((rng.normal(size=(n, m)), lo, hi, rng.normal(size=n) * 5))
    for B, lo, hi, nu_d in cases:
        gamma = 1e3
        A = np.vstack([np.sqrt(gamma) * B, np.eye(B.shape[1])])
        b = np.concatenate([np.sqrt(gamma) * nu_d, np.zeros(B.shape[1])])
        ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
        cost_ref = float(np.sum((A @ ref - b) ** 2))
        for method, tol in (("wls", 1e-9), ("osqp", 2e-5)):
            u = make_allocator(method, B, lo, hi, gamma=gamma)(nu_d).u
            assert np.all(u >= lo) and np.all(u <= hi)
            cost = float(np.sum((A @ u - b) ** 2))
            assert cost - cost_ref <= tol * (cost_ref + 1e-9 * float(b @ b)), (method, u, ref)


def test_osqp_is_not_fooled_by_a_spurious_infeasibility_certificate() -> None:
    """Badly scaled B (1e4 x the span): OSQP's default detection called it infeasible."""
    B = np.array([[1e4, -2e4]])
    lo, hi = -np.ones(2), np.ones(2)
    nu_d = np.array([1e5])
    gamma = 1e6
    A = np.vstack([np.sqrt(gamma) * B, np.eye(2)])
    b = np.concatenate([np.sqrt(gamma) * nu_d, np.zeros(2)])
    ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
    res = make_allocator("osqp", B, lo, hi, gamma=gamma)(nu_d)
    assert res.status == "saturated"  # solved; |B u| <= 3e4 cannot meet 1e5
    np.testing.assert_allclose(res.u, ref, atol=1e-6)


@pytest.mark.parametrize(("k_B", "k_u"), [(1e-4, 1.0), (1.0, 1e-4), (1e4, 1.0), (1e3, 1e3)])
def test_qp_methods_do_not_depend_on_units(k_B: float, k_u: float) -> None:
    """B -> k_B B, u -> k_u u, nu -> k_B k_u nu, Wu -> Wu / k_u, gamma -> gamma / (k_B k_u)^2
    is the same QP in other units: the answer is k_u times BVLS' unit-scale one."""
    rng = np.random.default_rng(24)
    k = k_B * k_u
    for _ in range(15):
        n, m = int(rng.integers(1, 5)), int(rng.integers(2, 8))
        B = rng.normal(size=(n, m))
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        Wu = rng.uniform(0.5, 2, m)
        gamma = 10 ** rng.uniform(0, 4)
        nu_d = B @ rng.uniform(lo, hi) * rng.choice([0.5, 1.0, 3.0])
        A = np.vstack([np.sqrt(gamma) * B, np.diag(Wu)])
        b = np.concatenate([np.sqrt(gamma) * nu_d, np.zeros(m)])
        ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
        cost_ref = float(np.sum((A @ ref - b) ** 2))
        for method, tol in (("wls", 1e-9), ("pdip", 1e-7), ("osqp", 2e-5)):
            alloc = make_allocator(
                method, B * k_B, lo * k_u, hi * k_u, gamma=gamma / k**2, Wu=Wu / k_u
            )
            u = alloc(nu_d * k).u / k_u
            cost = float(np.sum((A @ u - b) ** 2))
            assert cost - cost_ref <= tol * (cost_ref + 1e-9 * float(b @ b)), (method, k_B, k_u)


def test_wls_kkt_conditions() -> None:
    """Projected gradient of the stacked problem vanishes at the WLS answer (no solver needed)."""
    rng = np.random.default_rng(5)
    for problem in PROBLEMS:
        opts = problem.opts("wls")
        Wu = np.broadcast_to(np.asarray(opts.get("Wu", 1.0), dtype=float), (problem.m,))
        alloc = build("wls", problem, gamma=1e4)
        for nu_d in problem.demands(rng, 6):
            u = alloc(nu_d).u
            A, b = _stacked(problem, 1e4, Wu, nu_d)
            g = A.T @ (A @ u - b)
            gs = np.abs(A).max() * (np.abs(b).max() + np.abs(A).max() * np.abs(u).max())
            at_lo = u <= problem.u_min + 1e-12 * (1 + np.abs(problem.u_min))
            at_hi = u >= problem.u_max - 1e-12 * (1 + np.abs(problem.u_max))
            free = ~(at_lo | at_hi)
            assert np.all(np.abs(g[free]) <= 1e-8 * gs)
            assert np.all(g[at_lo & ~at_hi] >= -1e-8 * gs)
            assert np.all(g[at_hi & ~at_lo] <= 1e-8 * gs)


# ------------------------------------------------------------- LP oracles
def _highs_l1(problem: Problem, nu_d: np.ndarray, Wv: np.ndarray) -> float:
    n, m = problem.n, problem.m
    c = np.concatenate([np.zeros(m), Wv])
    A_ub = np.block([[problem.B, -np.eye(n)], [-problem.B, -np.eye(n)]])
    b_ub = np.concatenate([nu_d, -nu_d])
    bounds = [*zip(problem.u_min, problem.u_max, strict=True), *[(0, None)] * n]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, bounds=bounds, method="highs-ds")
    assert res.status == 0
    return float(res.fun)


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_simplex_reaches_highs_l1_optimum(problem: Problem) -> None:
    rng = np.random.default_rng(6)
    Wv = rng.uniform(0.5, 3.0, problem.n)
    alloc = build("simplex", problem, Wv=Wv)
    for nu_d in problem.demands(rng, 16):
        ref = _highs_l1(problem, nu_d, Wv)
        res = alloc(nu_d)
        obj = float(Wv @ np.abs(problem.B @ res.u - nu_d))
        assert obj == pytest.approx(ref, abs=1e-9 * (1 + abs(ref))), (obj, ref)
        assert res.success
        # HiGHS' optimum is zero exactly when the demand is attainable
        assert res.attained == (ref <= 1e-9 * (1 + float(np.abs(nu_d).sum())))


def _highs_dca_scale(problem: Problem, nu_d: np.ndarray) -> float:
    m = problem.m
    c = np.concatenate([np.zeros(m), [-1.0]])
    A_eq = np.hstack([problem.B, -nu_d[:, None]])
    bounds = [*zip(problem.u_min, problem.u_max, strict=True), (0, 1e4)]
    res = linprog(c, A_eq=A_eq, b_eq=np.zeros(problem.n), bounds=bounds, method="highs-ds")
    assert res.status == 0
    return float(res.x[-1])


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_dca_matches_lp_scale_and_keeps_direction(problem: Problem) -> None:
    rng = np.random.default_rng(7)
    alloc = build("dca", problem)
    interior = bool(np.all(problem.u_min < 0) and np.all(problem.u_max > 0))
    for nu_d in problem.demands(rng, 16):
        a_ref = _highs_dca_scale(problem, nu_d)
        res = alloc(nu_d)
        assert res.extras["scale"] == pytest.approx(a_ref, rel=1e-7, abs=1e-9)
        if res.success:
            assert res.attained == (a_ref >= 1.0 - 1e-9)
            assert res.de < 1e-8
            # scaled onto the boundary when unattainable, exact when attainable
            np.testing.assert_allclose(
                res.nu, min(a_ref, 1.0) * nu_d, atol=1e-8 * (1 + np.abs(nu_d).max())
            )
        else:
            assert res.status == "no_scale" and a_ref < 1e-9
            assert np.all(res.u == np.clip(0.0, problem.u_min, problem.u_max))
        if interior and problem.name != "rank_deficient":
            assert res.success  # 0 inside the box: some positive scale exists


@pytest.mark.parametrize(
    ("k_B", "k_u"), [(1e-4, 1.0), (1.0, 1e-4), (1e-6, 1e-6), (1e4, 1.0), (1e3, 1e3)]
)
def test_lp_methods_do_not_depend_on_units(k_B: float, k_u: float) -> None:
    """A change of units (B -> k_B B, u -> k_u u, nu -> k_B k_u nu) changes no LP answer.

    The oracle is HiGHS on the unit-scale problem; ours runs in the new units.
    """
    rng = np.random.default_rng(23)
    for _ in range(15):
        n, m = int(rng.integers(1, 5)), int(rng.integers(2, 8))
        B = rng.normal(size=(n, m))
        if rng.random() < 0.3 and n > 1:
            B[-1] = B[0] * rng.normal()  # rank-deficient
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        Wv = rng.uniform(0.5, 3, n)
        nu_d = B @ rng.uniform(lo, hi) * rng.choice([0.5, 1.0, 3.0])
        unit = Problem("unit", B, lo, hi, {})
        k = k_B * k_u
        Bk, lok, hik, nuk = B * k_B, lo * k_u, hi * k_u, nu_d * k
        res = make_allocator("simplex", Bk, lok, hik, Wv=Wv)(nuk)
        obj = float(Wv @ np.abs(Bk @ res.u - nuk)) / k
        ref = _highs_l1(unit, nu_d, Wv)
        assert obj == pytest.approx(ref, abs=1e-8 * (1 + float(np.abs(nu_d).sum())))
        dca = make_allocator("dca", Bk, lok, hik)
        res = dca(nuk)
        a_ref = _highs_dca_scale(unit, nu_d)
        assert res.extras["scale"] == pytest.approx(a_ref, rel=1e-7, abs=1e-9)
        if a_ref > 1e-9:
            np.testing.assert_allclose(
                res.nu / k, min(a_ref, 1.0) * nu_d, atol=1e-8 * (1 + np.abs(nu_d).max())
            )
        res = make_allocator("linf", Bk, lok, hik, Wv=Wv)(nuk)
        assert float(Wv @ np.abs(Bk @ res.u - nuk)) / k == pytest.approx(
            ref, abs=1e-8 * (1 + float(np.abs(nu_d).sum()))
        )


def test_dca_closed_form_for_square_b() -> None:
    """Closed form for invertible B, a* = min_i u_lim,i / u_d,i over the sign-matched limits."""
    rng = np.random.default_rng(8)
    from problems import roomba

    for problem in (roomba(), quadrotor()):
        alloc = build("dca", problem)
        Binv = np.linalg.inv(problem.B)
        for nu_d in problem.demands(rng, 20):
            u_d = Binv @ nu_d
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(
                    u_d > 0, problem.u_max / u_d, np.where(u_d < 0, problem.u_min / u_d, np.inf)
                )
            a_star = 0.0 if np.any(ratio < 0) else float(np.min(ratio))
            res = alloc(nu_d)
            np.testing.assert_allclose(
                res.u, min(a_star, 1.0) * u_d, atol=1e-9 * np.abs(problem.u_max).max()
            )


def test_dca_quadrotor_negative_inverse_gives_zero_and_de_one() -> None:
    """U-05: u_d = B^-1 nu_d with a negative component -> u = 0, DE = 1."""
    p = quadrotor()
    nu_d = np.array([1.0, 0.0, 0.0, 0.5])  # small thrust, large yaw: some rotor negative
    assert np.any(np.linalg.solve(p.B, nu_d) < 0)
    res = build("dca", p)(nu_d)
    assert res.status == "no_scale"
    assert np.all(res.u == 0.0)
    assert res.de == pytest.approx(1.0)
    assert not res.success


def _highs_scale_range(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, nu_d: np.ndarray):
    """HiGHS' smallest and largest ``a >= 0`` with ``B u = a nu_d``, ``lo <= u <= hi``."""
    m = B.shape[1]
    A_eq = np.hstack([B, -nu_d[:, None]])
    out = []
    for sign in (1.0, -1.0):
        res = linprog(
            np.r_[np.zeros(m), sign], A_eq=A_eq, b_eq=np.zeros(B.shape[0]),
            bounds=[*zip(lo, hi, strict=True), (0.0, 1e4)], method="highs",
        )  # fmt: skip
        if res.status == 2:  # no scale at all, 0 included: nu_d's ray misses the set
            return None
        assert res.status == 0
        out.append(float(res.x[-1]))
    return out[0], out[1]


def test_dca_meets_attainable_demands_when_zero_is_outside_the_box() -> None:
    """u / a leaves the box when 0 does; HiGHS says which scales are attainable."""
    rng = np.random.default_rng(21)
    checked = 0
    for _ in range(60):
        n, m = int(rng.integers(1, 4)), int(rng.integers(3, 7))
        B = rng.normal(size=(n, m))
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        stuck = rng.integers(m)  # an actuator failed away from 0
        lo[stuck] = hi[stuck] = rng.choice([-1, 1]) * rng.uniform(0.1, 0.5)
        alloc = make_allocator("dca", B, lo, hi)
        for nu_d in (B @ rng.uniform(lo, hi), rng.normal(size=n)):
            scales = _highs_scale_range(B, lo, hi, nu_d)
            res = alloc(nu_d)
            if scales is None or scales[1] < 1e-6:
                assert res.status == "no_scale"
                continue
            a_lo, a_hi = scales
            assert np.all(res.u >= lo) and np.all(res.u <= hi)
            assert res.success and res.de < 1e-7
            target = min(max(1.0, a_lo), a_hi)  # the attainable scale nearest 1
            assert res.attained == (abs(target - 1.0) < 1e-9)
            tol = 1e-7 * (1 + np.abs(nu_d).max())
            np.testing.assert_allclose(res.nu, target * nu_d, atol=tol)
            checked += 1
    assert checked > 50


def test_dca_zero_demand() -> None:
    p = rov()
    res = build("dca", p)(np.zeros(3))
    assert np.all(res.u == 0) and res.de == 0.0 and res.status == "optimal"


def test_linf_minimises_peak_effort() -> None:
    """For attainable demands linf reaches HiGHS' min ||u||_inf s.t. B u = nu_d."""
    rng = np.random.default_rng(9)
    for problem in (rov(), *[p for p in PROBLEMS if p.name.startswith("random_")]):
        alloc = build("linf", problem)
        m = problem.m
        for _ in range(6):
            nu_d = problem.B @ problem.interior_point(rng) * 0.5
            c = np.concatenate([np.zeros(m), [1.0]])
            A_ub = np.block([[np.eye(m), -np.ones((m, 1))], [-np.eye(m), -np.ones((m, 1))]])
            A_eq = np.hstack([problem.B, np.zeros((problem.n, 1))])
            bounds = [*zip(problem.u_min, problem.u_max, strict=True), (0, None)]
            ref = linprog(c, A_ub=A_ub, b_ub=np.zeros(2 * m), A_eq=A_eq, b_eq=nu_d,
                          bounds=bounds, method="highs-ds")  # fmt: skip
            res = alloc(nu_d)
            assert res.vce < 1e-9 * (1 + np.linalg.norm(nu_d))
            assert np.abs(res.u).max() == pytest.approx(ref.fun, abs=1e-9)


def test_linf_keeps_l1_optimum_when_unattainable() -> None:
    rng = np.random.default_rng(10)
    for problem in PROBLEMS[:3]:
        alloc = build("linf", problem)
        for nu_d in problem.demands(rng, 8)[1::2]:
            ref = _highs_l1(problem, nu_d, np.ones(problem.n))
            res = alloc(nu_d)
            obj = float(np.abs(problem.B @ res.u - nu_d).sum())
            assert obj <= ref * (1 + 2e-9) + 1e-9


# ------------------------------------------------------------- heuristics
@pytest.mark.parametrize("method", ["none", "cgi", "sequential"])
def test_heuristics_equal_pseudo_inverse_when_it_fits(method: str) -> None:
    rng = np.random.default_rng(11)
    for problem in PROBLEMS:
        alloc = build(method, problem)
        P = np.linalg.pinv(problem.B)
        for _ in range(5):
            nu_d = problem.B @ problem.interior_point(rng)
            u_p = P @ nu_d
            if np.all((u_p >= problem.u_min) & (u_p <= problem.u_max)):
                res = alloc(nu_d)
                np.testing.assert_allclose(res.u, u_p, atol=1e-9 * (1 + np.abs(u_p).max()))
                assert res.status == "optimal"


def test_cgi_redistributes_to_free_actuators() -> None:
    """CGI meets a demand that clipping misses when the free actuators can take it."""
    B = np.array([[1.0, 1.0, 1.0]])
    lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([0.5, 2.0, 2.0])
    nu_d = np.array([3.0])  # pinv: u = 1 each -> actuator 0 clips to 0.5
    clipped = make_allocator("none", B, lo, hi)(nu_d)
    cgi = make_allocator("cgi", B, lo, hi)(nu_d)
    assert clipped.vce == pytest.approx(0.5)
    assert cgi.vce < 1e-12
    np.testing.assert_allclose(cgi.u, [0.5, 1.25, 1.25])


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
