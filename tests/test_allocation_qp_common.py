"""The three QP methods together (wls, pdip, osqp; allocenvs.allocation._qp_common).

They minimise ``||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2`` over the box;
the oracle is BVLS (scipy ``lsq_linear``, tests/oracles.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    stacked_qp,
)
from problems import (
    PROBLEMS,
    Problem,
    build,
    rov,
)
from scipy.optimize import lsq_linear

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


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
        A, b = stacked_qp(problem.B, nu_d, gamma, Wu=Wu)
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
