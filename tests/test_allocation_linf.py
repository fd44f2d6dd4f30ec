"""allocenvs.allocation.linf: l-infinity load balancing after l1 error minimisation.

Oracle: HiGHS (tests/oracles.py ``highs_linf``) on the two stages exactly as the
module docstring states them, weights and preferred control included.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    highs_l1,
    highs_linf,
)
from problems import (
    PROBLEMS,
    Problem,
    build,
    rov,
)
from scipy.optimize import linprog

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_linf_under_weights_reaches_both_highs_stages(problem: Problem) -> None:
    rng = np.random.default_rng(70)
    Wv = rng.uniform(0.5, 3.0, problem.n)
    Wu = rng.uniform(0.3, 3.0, problem.m)
    u_pref = problem.interior_point(rng) * 0.5
    alloc = make_allocator(
        "linf", problem.B, problem.u_min, problem.u_max, Wv=Wv, Wu=Wu, u_pref=u_pref
    )
    for nu_d in problem.demands(rng, 6):
        e_ref, t_ref = highs_linf(problem.B, problem.u_min, problem.u_max, nu_d, Wv, Wu, u_pref)
        res = alloc(nu_d)
        e = float(Wv @ np.abs(problem.B @ res.u - nu_d))
        t = float(np.max(Wu * np.abs(res.u - u_pref)))
        span = float(Wv @ (np.abs(problem.B) @ (problem.u_max - problem.u_min)))
        assert e == pytest.approx(e_ref, abs=1e-9 * (span + e_ref)), (e, e_ref)
        t_span = float(np.max(Wu * (problem.u_max - problem.u_min)))
        assert t == pytest.approx(t_ref, abs=1e-7 * t_span), (t, t_ref)
        assert res.status == ("optimal" if e_ref <= 1e-9 * span else "saturated")


def test_linf_with_bounds_of_1e10() -> None:
    """Before: linf returned "failed" at bounds +-1e10 (its peak rows were not scaled)."""
    for k in (1e-10, 1.0, 1e10):
        a = make_allocator("linf", rov().B, -k, k)
        nu_d = rov().B @ np.array([0.3, -0.2, 0.5, 0.1]) * k
        res = a(nu_d)
        assert res.status == "optimal" and res.vce <= 1e-9 * np.linalg.norm(nu_d)
        # HiGHS: min ||u||_inf s.t. B u = nu_d
        m = 4
        ref = linprog(
            np.r_[np.zeros(m), 1.0],
            A_ub=np.block([[np.eye(m), -np.ones((m, 1))], [-np.eye(m), -np.ones((m, 1))]]),
            b_ub=np.zeros(2 * m), A_eq=np.hstack([rov().B, np.zeros((3, 1))]), b_eq=nu_d / k,
            bounds=[(-1, 1)] * m + [(0, None)], method="highs",
        )  # fmt: skip
        assert np.abs(res.u).max() / k == pytest.approx(ref.fun, abs=1e-9)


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
            ref = highs_l1(problem.B, problem.u_min, problem.u_max, nu_d)
            res = alloc(nu_d)
            obj = float(np.abs(problem.B @ res.u - nu_d).sum())
            assert obj <= ref * (1 + 2e-9) + 1e-9
