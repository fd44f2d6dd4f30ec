"""allocenvs.allocation.osqp_qp: the QP by OSQP, condensed or lifted.

Oracles: BVLS (scipy ``lsq_linear``) and closed forms of the unit-scale problem.
"""

from __future__ import annotations

import numpy as np
import pytest
from problems import (
    quadrotor,
    rov,
)
from scipy.optimize import lsq_linear

from allocenvs.allocation import (
    ALLOCATORS,
    make_allocator,
)

ALL = sorted(ALLOCATORS)


def test_osqp_setup_failure_is_a_value_error() -> None:
    p = quadrotor()
    with pytest.raises(ValueError, match="OSQP could not set up"):
        make_allocator("osqp", p.B, -1e300, 1e300)


def test_osqp_never_returns_a_stale_answer_and_never_prints(capfd) -> None:
    """B = 1e15 I, bounds 1e15, Wu = 1e-15, gamma = 1e-60: the unit problem in other units.

    Before: OSQP rejected the update of a demand of 1.3e30 (printing ``ERROR in
    osqp_update_data_vec: Problem data validation.``) and the allocator returned
    the previous demand's u.
    """
    k = 1e15
    alloc = make_allocator("osqp", k * np.eye(2), -k, k, Wu=1 / k, gamma=k**-4.0)
    rng = np.random.default_rng(0)
    previous = None
    for _ in range(6):
        nu_unit = rng.normal(size=2)  # the unit problem's demand
        res = alloc(nu_unit * k * k)
        # the unit problem's optimum: min |u|^2 + |u - nu|^2 over [-1, 1]^2
        ref = np.clip(nu_unit / 2.0, -1.0, 1.0)
        np.testing.assert_allclose(res.u / k, ref, atol=1e-6)
        assert res.status in ("optimal", "saturated")
        if previous is not None:
            assert not np.array_equal(res.u, previous)
        previous = res.u
    out, err = capfd.readouterr()
    assert "ERROR" not in out + err and out + err == ""


def test_osqp_rejected_update_is_a_failure_with_the_safe_command() -> None:
    """If OSQP rejects an update, the result is "failed" with the safe command, never old data."""
    p = rov()
    alloc = make_allocator("osqp", p.B, p.u_min, p.u_max)
    first = alloc(np.array([10.0, 20.0, 1.0]))
    assert first.status == "optimal"

    class Rejecting:
        """OSQP's solver object with update_data_vec rejecting the data (return code 1)."""

        def __init__(self, inner) -> None:
            self.inner = inner

        def update_data_vec(self, **_kw) -> int:
            return 1

        def __getattr__(self, name):
            return getattr(self.inner, name)

    alloc._ext = Rejecting(alloc._ext)
    res = alloc(np.array([-5.0, 3.0, 0.5]))
    assert res.status == "failed" and not res.success
    np.testing.assert_array_equal(res.u, np.clip(0.0, p.u_min, p.u_max))
    assert not np.array_equal(res.u, first.u)
    # the failure reset the solver: the next call is answered normally again
    again = alloc(np.array([-5.0, 3.0, 0.5]))
    assert again.status == "optimal" and again.attained


@pytest.mark.parametrize("scale", [1e12, 1e13, 1e14, 1e15])
def test_osqp_is_unit_invariant_at_large_scales(scale: float, capfd) -> None:
    """Scales 1e12..1e15 on B and the bounds: the same answer as BVLS at unit scale, silently."""
    rng = np.random.default_rng(int(np.log10(scale)))
    B, lo, hi = rng.normal(size=(2, 3)), -np.ones(3), np.ones(3)
    alloc = make_allocator("osqp", B * scale, lo * scale, hi * scale, Wu=1 / scale,
                           gamma=1e3 / scale**4)  # fmt: skip
    A = np.vstack([np.sqrt(1e3) * B, np.eye(3)])
    for _ in range(5):
        nu = rng.normal(size=2) * 2
        ref = lsq_linear(A, np.r_[np.sqrt(1e3) * nu, np.zeros(3)], bounds=(lo, hi),
                         method="bvls", tol=1e-15).x  # fmt: skip
        res = alloc(nu * scale * scale)
        np.testing.assert_allclose(res.u / scale, ref, atol=1e-5)
    out, err = capfd.readouterr()
    assert out + err == ""


def test_osqp_auto_form_follows_its_rule() -> None:
    """Condensed where the predicted error is small (square, well scaled), lifted where stiff."""
    q = quadrotor()
    cond = make_allocator("osqp", q.B, q.u_min, q.u_max, Wu=1 / 52900.0, gamma=1e4)
    assert cond.qp_form == "condensed"
    r = rov()
    lifted = make_allocator("osqp", r.B, r.u_min, r.u_max, Wu=1 / 16.0, gamma=1e6)
    assert lifted.qp_form == "lifted"


@pytest.mark.parametrize("form", ["condensed", "lifted"])
def test_both_osqp_forms_reach_bvls(form: str) -> None:
    rng = np.random.default_rng(41)
    for _ in range(10):
        n, m = int(rng.integers(1, 4)), int(rng.integers(2, 6))
        B = rng.normal(size=(n, m))
        lo, hi = -rng.uniform(0.2, 1, m), rng.uniform(0.2, 1, m)
        gamma = 10.0
        a = make_allocator("osqp", B, lo, hi, gamma=gamma, form=form)
        assert a.qp_form == form
        A = np.vstack([np.sqrt(gamma) * B, np.eye(m)])
        for _ in range(4):
            nu = rng.normal(size=n)
            b = np.r_[np.sqrt(gamma) * nu, np.zeros(m)]
            ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
            c, cr = np.sum((A @ a(nu).u - b) ** 2), np.sum((A @ ref - b) ** 2)
            assert c - cr <= 1e-6 * (cr + 1e-9 * b @ b)
        a.update(B=2.0 * B)  # the form may change; the answer must follow the new B
        nu = rng.normal(size=n)
        A2 = np.vstack([np.sqrt(gamma) * 2.0 * B, np.eye(m)])
        b = np.r_[np.sqrt(gamma) * nu, np.zeros(m)]
        ref = lsq_linear(A2, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
        c, cr = np.sum((A2 @ a(nu).u - b) ** 2), np.sum((A2 @ ref - b) ** 2)
        assert c - cr <= 1e-6 * (cr + 1e-9 * b @ b)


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
