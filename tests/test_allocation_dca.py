"""allocenvs.allocation.dca: direct allocation in its LP form.

Oracles: HiGHS (tests/oracles.py ``highs_dca_scale`` and the scale range below)
and the closed form for square ``B``.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    highs_dca_scale,
)
from problems import (
    PROBLEMS,
    Problem,
    build,
    quadrotor,
    rov,
)
from scipy.optimize import linprog

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


@pytest.mark.parametrize("problem", PROBLEMS, ids=[p.name for p in PROBLEMS])
def test_dca_matches_lp_scale_and_keeps_direction(problem: Problem) -> None:
    rng = np.random.default_rng(7)
    alloc = build("dca", problem)
    interior = bool(np.all(problem.u_min < 0) and np.all(problem.u_max > 0))
    for nu_d in problem.demands(rng, 16):
        a_ref = highs_dca_scale(problem.B, problem.u_min, problem.u_max, nu_d)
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
