"""allocenvs.allocation.pseudo_inverse: the (weighted) pseudo-inverse, then clipping (``pinv``).

Oracle: numpy's ``Wu^-1 pinv(B Wu^-1)`` (tests/oracles.py ``weighted_pinv``) and
the closed forms of the module docstring.
"""

from __future__ import annotations

import numpy as np
import pytest
from oracles import (
    weighted_pinv,
)
from problems import (
    PROBLEMS,
    build,
    quadrotor,
    rank_deficient,
    rov,
)

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
    weighted_pseudo_inverse,
)

ALL = sorted(ALLOCATORS)


def _weights(rng: np.random.Generator, m: int) -> list[np.ndarray]:
    """A diagonal weight (as a vector) and a full nonsingular one (as a matrix)."""
    full = np.diag(rng.uniform(0.5, 3.0, m)) + 0.3 * rng.normal(size=(m, m))
    assert np.linalg.cond(full) < 1e3
    return [rng.uniform(0.2, 5.0, m), full]


def test_weighted_pseudo_inverse_is_the_least_weighted_norm_right_inverse() -> None:
    rng = np.random.default_rng(50)
    for B in (rov().B, rng.normal(size=(2, 5)), rank_deficient().B):
        m = B.shape[1]
        np.testing.assert_allclose(weighted_pseudo_inverse(B), np.linalg.pinv(B), atol=1e-12)
        for Wu in _weights(rng, m):
            P = weighted_pseudo_inverse(B, Wu)
            np.testing.assert_allclose(P, weighted_pinv(B, Wu), atol=1e-10)
        # the vector form is the diagonal matrix
        w = rng.uniform(0.2, 5.0, m)
        np.testing.assert_array_equal(
            weighted_pseudo_inverse(B, w), weighted_pseudo_inverse(B, np.diag(w))
        )


def test_weighted_pseudo_inverse_minimises_the_weighted_norm_by_kkt() -> None:
    """For full-row-rank B, ``P nu`` solves ``min ||Wu u||^2 s.t. B u = nu`` (its KKT system)."""
    rng = np.random.default_rng(51)
    B = rng.normal(size=(3, 6))
    for Wu in _weights(rng, 6):
        W = np.diag(Wu) if Wu.ndim == 1 else Wu
        nu = rng.normal(size=3)
        K = np.block([[2 * W.T @ W, B.T], [B, np.zeros((3, 3))]])
        u_kkt = np.linalg.solve(K, np.r_[np.zeros(6), nu])[:6]
        np.testing.assert_allclose(weighted_pseudo_inverse(B, Wu) @ nu, u_kkt, atol=1e-10)


def test_pinv_under_weights_and_preferred_control_is_the_clipped_closed_form() -> None:
    """``u = sat(u_pref + Wu^-1 (B Wu^-1)^+ (nu_d - B u_pref))`` (module docstring), numpy."""
    rng = np.random.default_rng(52)
    p = rov()
    saturated = 0
    for Wu in _weights(rng, p.m):
        u_pref = rng.uniform(-3.0, 3.0, p.m)
        for name in ("pinv", "none"):
            alloc = make_allocator(name, p.B, p.u_min, p.u_max, Wu=Wu, u_pref=u_pref)
            P = weighted_pinv(p.B, Wu)
            for nu_d in p.demands(rng, 8):
                expected = np.clip(u_pref + P @ (nu_d - p.B @ u_pref), p.u_min, p.u_max)
                res = alloc(nu_d)
                np.testing.assert_allclose(res.u, expected, atol=1e-10)
                assert res.iterations == 0
                saturated += res.status == "saturated"
    assert saturated > 0  # the clip was exercised


def test_pinv_on_a_rank_deficient_b_gives_the_least_squares_solution() -> None:
    """Rank-deficient B: the least-squares solution of least weighted norm, unbounded."""
    rng = np.random.default_rng(53)
    p = rank_deficient()
    Wu = rng.uniform(0.5, 2.0, p.m)
    alloc = make_allocator("pinv", p.B, -np.inf, np.inf, Wu=Wu)
    for nu_d in rng.normal(size=(5, p.n)):
        u = alloc(nu_d).u
        np.testing.assert_allclose(u, weighted_pinv(p.B, Wu) @ nu_d, atol=1e-10)
        # least squares: the residual is orthogonal to the range of B
        np.testing.assert_allclose(p.B.T @ (p.B @ u - nu_d), 0.0, atol=1e-10)


def test_pinv_follows_an_updated_b() -> None:
    rng = np.random.default_rng(54)
    p = rov()
    Wu = rng.uniform(0.5, 2.0, p.m)
    alloc = make_allocator("pinv", p.B, -np.inf, np.inf, Wu=Wu)
    B2 = p.B.copy()
    B2[:, 1] *= 0.5
    alloc.update(B=B2)
    nu_d = rng.normal(size=p.n)
    np.testing.assert_allclose(alloc(nu_d).u, weighted_pinv(B2, Wu) @ nu_d, atol=1e-10)


@pytest.mark.parametrize("method", ["pinv", "sequential"])
def test_square_b_is_inverted_whatever_the_weights(method: str) -> None:
    """Square invertible B: ``B^-1 nu_d`` (eq. 2.5-2.7) for any Wu."""
    rng = np.random.default_rng(55)
    B = rng.normal(size=(4, 4))
    nu_d = rng.normal(size=4)
    u = make_allocator(method, B, -np.inf, np.inf, Wu=rng.uniform(0.1, 10, 4))(nu_d).u
    np.testing.assert_allclose(u, np.linalg.solve(B, nu_d), atol=1e-10)


def test_near_singular_b_does_not_blow_up_pseudo_inverse() -> None:
    """A column scaled to 1e-13 (a dying actuator) must not make 'none' command 1e13."""
    p = rov()
    B = p.B.copy()
    B[:, :2] *= 1e-13
    alloc = make_allocator("none", B, -np.inf, np.inf)
    u = alloc(np.array([5.0, 5.0, 1.0])).u
    assert np.abs(u).max() < 1e3


def test_unmanaged_saturation_reports_saturated() -> None:
    p = quadrotor()
    alloc = build("none", p)
    res = alloc(np.array([10.0, 0.0, 0.0, 2.0]))  # a yaw torque beyond reach
    assert res.status == "saturated"
    assert np.all(res.u >= 0) and res.vce > 0.1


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


def test_the_default_rcond_drops_singular_values_below_1e10_of_the_largest() -> None:
    """Module docstring: singular values below ``rcond`` (default 1e-10) times the largest
    are dropped.  ``B = diag(1, s)`` (plus a zero column): kept, the inverse has ``1/s``;
    dropped, 0.  ``s = 1e-12`` lies above numpy's own default cut-off (~1e-15)."""
    for s, kept in ((1e-9, True), (1e-12, False), (1e-3, True)):
        B = np.array([[1.0, 0.0, 0.0], [0.0, s, 0.0]])
        expected = np.array([[1.0, 0.0], [0.0, 1.0 / s if kept else 0.0], [0.0, 0.0]])
        np.testing.assert_allclose(weighted_pseudo_inverse(B), expected, rtol=1e-12, atol=0)
        # the allocator's rcond option has the same default
        u = make_allocator("pinv", B, -np.inf, np.inf)(np.array([2.0, 3.0 * s])).u
        np.testing.assert_allclose(u, [2.0, 3.0 if kept else 0.0, 0.0], rtol=1e-12, atol=0)


def test_weighted_pseudo_inverse_errors_name_wu() -> None:
    B = rov().B
    with pytest.raises(ValueError, match=r"^Wu has shape \(3, 3\), expected \(4,\) or \(4, 4\)"):
        weighted_pseudo_inverse(B, np.eye(3))
    with pytest.raises(ValueError, match=r"^Wu must have finite positive diagonal entries"):
        weighted_pseudo_inverse(B, [1.0, 1.0, 0.0, 1.0])


def test_pinv_with_a_preferred_control_and_weights_by_hand() -> None:
    """``u = u_pref + Wu^-1 (B Wu^-1)^+ (nu_d - B u_pref)``, B = [1 1], Wu = diag(1, 2).

    ``B Wu^-1 = [1, 1/2]``, its pseudo-inverse ``[1, 1/2]^T / (5/4)``, so
    ``Wu^-1 (B Wu^-1)^+ = [4/5, 1/5]^T``.  With ``u_pref = (1, 1)`` and ``nu_d = 3``:
    ``u = (1, 1) + (4/5, 1/5) (3 - 2) = (1.8, 1.2)``; zero iterations (a closed form).
    """
    B = np.array([[1.0, 1.0]])
    np.testing.assert_allclose(weighted_pseudo_inverse(B, [1.0, 2.0]), [[0.8], [0.2]], rtol=1e-15)
    res = make_allocator("pinv", B, [-5.0, -5.0], [5.0, 5.0], Wu=[1.0, 2.0], u_pref=[1.0, 1.0])(
        np.array([3.0])
    )
    np.testing.assert_allclose(res.u, [1.8, 1.2], rtol=1e-15)
    assert res.iterations == 0 and res.status == "optimal"
