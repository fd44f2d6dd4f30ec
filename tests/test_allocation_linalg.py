"""allocenvs.core.linalg, the compiled kernels of the allocators (and plants): against numpy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from allocenvs.allocation import PDIP
from allocenvs.core.linalg import cholesky_solve, lstsq_columns


def test_cholesky_solve_matches_numpy_on_spd_matrices() -> None:
    rng = np.random.default_rng(3)
    for m in (1, 2, 5, 9):
        for _ in range(10):
            A = rng.normal(size=(m, m))
            H = A @ A.T + 1e-3 * np.eye(m)
            rhs = rng.normal(size=m)
            np.testing.assert_allclose(
                cholesky_solve(H, rhs), np.linalg.solve(H, rhs), rtol=1e-9, atol=1e-12
            )


@pytest.mark.parametrize(
    "H",
    [
        np.array([[1.0, 2.0], [2.0, 1.0]]),  # indefinite
        np.array([[1.0, 1.0], [1.0, 1.0]]),  # singular: the second pivot is 0
        np.array([[-1.0]]),
        np.zeros((3, 3)),
    ],
    ids=["indefinite", "singular", "negative", "zero"],
)
def test_cholesky_solve_refuses_what_numpy_refuses(H: np.ndarray) -> None:
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.cholesky(H)
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        cholesky_solve(H, np.ones(H.shape[0]))


def test_cholesky_solve_lets_nan_through() -> None:
    """NaN in H propagates (the plants' divergence checks see it) instead of raising."""
    H = np.array([[4.0, 1.0], [1.0, np.nan]])
    assert np.all(np.isnan(cholesky_solve(H, np.ones(2))))


def test_lstsq_columns_matches_numpy_with_columns_far_apart_in_scale() -> None:
    rng = np.random.default_rng(4)
    A = np.vstack([1e13 * rng.normal(size=(2, 4)), np.eye(4)])
    d = rng.normal(size=6)
    cols = np.array([0, 2, 3, 1])
    p = lstsq_columns(A, d, cols, 3)
    ref = np.linalg.lstsq(A[:, cols[:3]], d, rcond=None)[0]
    np.testing.assert_allclose(p, ref, rtol=1e-6, atol=1e-18)


def _qp_cost(B: np.ndarray, gamma: float, u: np.ndarray, nu_d: np.ndarray) -> float:
    return float(gamma * np.sum((B @ u - nu_d) ** 2) + np.sum(u**2))


#: a PDIP problem far past its range (kappa ~1e23: rank-one B of entries 1e6 on actuator
#: spans of 1e-11) whose Newton matrix is singular to rounding
SINGULAR_NEWTON = (
    np.array([[466805.52408776135, -948160.3608972658, -980131.1570443896,
               2409248.4398832032, 0.0]]),
    np.array([-2.0921984334637656e-12, -1.6489338926209734e-11, -1.4140263598523727e-12,
              -1.4795928267395305e-11, -1.8953874728446965e-11]),
    np.array([1.7721671946920305e-11, 6.5932016609398020e-12, 7.4297533537176197e-12,
              -8.3621120834327115e-12, -4.2727155644041813e-12]),
    np.array([-2.3868437827190328e-05]),
)  # fmt: skip


def test_pdip_says_failed_when_its_newton_matrix_is_singular() -> None:
    """PDIP's Cholesky meets a pivot <= 0 here: the call says "failed" with the safe command,
    instead of answering "optimal" with a cost far above BVLS's (scipy) for the same QP."""
    B, lo, hi, nu_d = SINGULAR_NEWTON
    gamma = 1e6
    res = PDIP(B, lo, hi, gamma=gamma)(nu_d)
    m = B.shape[1]
    A = np.vstack([np.sqrt(gamma) * B, np.eye(m)])
    b = np.concatenate([np.sqrt(gamma) * nu_d, np.zeros(m)])
    best = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
    cost, ref = _qp_cost(B, gamma, res.u, nu_d), _qp_cost(B, gamma, best, nu_d)
    assert res.status == "failed" or cost <= ref * (1 + 1e-6), (res.status, cost, ref)
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, np.clip(np.zeros(m), lo, hi))
    assert np.all(res.u >= lo) and np.all(res.u <= hi) and res.iterations == 0
