"""The documented failure statuses, forced on purpose (docs/allocation.md, "Statuses").

* ``max_iter`` ("the last iterate, clipped to the box") on every iterative method
  (wls, pdip, osqp, simplex, dca, linf) with the smallest iteration limit, the
  iterate recomputed here from the method's documented algorithm (numpy, or by
  hand on problems small enough to pivot on paper);
* ``failed`` ("a safe command: the method's own if finite (linf: its stage-1
  answer), else clip(0, u_min, u_max); the warm start is reset"): by input
  where one forces it (DCA's rows 1e300 apart, an OSQP infeasibility
  certificate), otherwise by replacing the method's internal kernel with one
  that fails (named in each test: a singular basis for the LP methods, a
  breakdown for PDIP, a rejected update for OSQP, a NaN for WLS);
* ``no_scale`` on DCA: u = 0 projected into the box, DE by eq. (2.57) (1 when
  0 is in the box).

Every result also passes the contract of one call
(:func:`allocenvs.allocation.contract.check_result`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from oracles import bvls_qp, highs_l1

from allocenvs.allocation import _simplex, make_allocator, osqp_qp, pdip, wls
from allocenvs.allocation.contract import check_result


def _call(alloc: Any, nu_d: Any) -> Any:
    res = alloc(np.asarray(nu_d, dtype=float))
    bad = check_result(alloc, res, nu_d)
    assert not bad, (res.status, bad)
    assert np.all(np.isfinite(res.u)) and np.all(res.u >= alloc.u_min)
    assert np.all(res.u <= alloc.u_max)
    return res


def _same(a: Any, b: Any) -> None:
    """Two results of the same call on the same data: bit-identical answers."""
    assert a.status == b.status, (a, b)
    assert a.iterations == b.iterations, (a, b)
    np.testing.assert_array_equal(a.u, b.u)


def _l1(B: np.ndarray, u: np.ndarray, nu_d: np.ndarray) -> float:
    return float(np.abs(B @ u - nu_d).sum())


# A 1 x 2 l1 problem small enough to pivot by hand (the bounded simplex of
# allocenvs/allocation/_simplex.py: Dantzig's rule, the ratio test with the entering
# variable's own bound flip, the start at each bound nearest zero).  B = [1, 2], box
# [-1, 1]^2, nu_d = 2.5 (attainable: B u = 3 at most).  The start u = (-1, -1) has
# B u = -3 and the error slack e+ = 5.5 in the basis; pivot 1: u2 has the larger
# reduced cost and its own range (2) is shorter than e+'s ratio, so it flips to its
# upper bound: u = (-1, 1), B u = 1.  Pivot 2: u1 enters, e+ (1.5) leaves after
# u1 moves 1.5: u = (0.5, 1), B u = 2.5 = nu_d.  Pivot 3 finds nothing to price.
LP_B = np.array([[1.0, 2.0]])
LP_LO, LP_HI = -np.ones(2), np.ones(2)
LP_NU = np.array([2.5])
LP_AFTER_1 = np.array([-1.0, 1.0])
LP_AFTER_2 = np.array([0.5, 1.0])
# a 2 x 3 QP problem, a demand far out of reach and one inside
B3 = np.array([[1.0, 2.0, -0.5], [0.3, 0.0, 1.0]])
LO3, HI3 = -np.ones(3), 2 * np.ones(3)
FAR, NEXT = np.array([30.0, -20.0]), np.array([0.5, 0.2])


# ------------------------------------------------------------------ max_iter
def test_wls_max_iter_is_the_first_active_set_step() -> None:
    """WLS, one iteration: the box-centre start, the unconstrained step stopped at its first bound.

    Recomputed with numpy from the module docstring (the stacked least squares
    ``A = [sqrt(gamma) Wv B; Wu]``, the cold start at the box centre with every
    actuator free).  With two iterations the active set is found (optimal,
    BVLS's answer).
    """
    B, lo, hi, gamma = np.array([[1.0, 2.0]]), -np.ones(2), np.ones(2), 1e6
    nu_d = np.array([2.8])  # unconstrained: u = (0.56, 1.12), u2 leaves the box first
    alloc = make_allocator("wls", B, lo, hi, gamma=gamma, max_iter=1, warm_start=False)
    res = _call(alloc, nu_d)
    assert res.status == "max_iter" and res.iterations == 1
    u0 = 0.5 * (lo + hi)
    A = np.vstack([np.sqrt(gamma) * B, np.eye(2)])
    b = np.r_[np.sqrt(gamma) * nu_d, np.zeros(2)]
    p = np.linalg.lstsq(A, b - A @ u0, rcond=None)[0]
    alpha = np.min(np.where(p > 0, (hi - u0) / np.where(p > 0, p, 1), np.inf))
    expected = np.clip(u0 + alpha * p, lo, hi)
    assert expected[1] == 1.0 and 0.4 < expected[0] < 0.6  # the hand reasoning above
    np.testing.assert_allclose(res.u, expected, rtol=0, atol=1e-12)
    assert not res.attained  # B u = 2.5 of 2.8: met later, not yet
    two = _call(make_allocator("wls", B, lo, hi, gamma=gamma, max_iter=2), nu_d)
    assert two.status == "optimal"
    np.testing.assert_allclose(two.u, bvls_qp(B, lo, hi, nu_d, gamma), atol=1e-9)


def _pdip_one_step(B, lo, hi, nu_d, gamma):  # type: ignore[no-untyped-def]
    """PDIP's first iterate from its module docstring, on the full (unreduced) Newton system.

    Box-normalised ``y = (u - u_min) / span``: ``min ||Bs y - nu0||^2 + sum hd2 (y - y0)^2``,
    ``Bs = B span``, ``hd2 = span^2 / gamma`` (Wu = Wv = I, u_pref = 0), start
    ``y = w = 1/2`` with duals meeting stationarity (``s - z`` the gradient,
    ``1.1 |e|`` and ``0.1 |e|``), ``mu`` a tenth of the duality measure, one
    Newton step on ``grad f - s + z = 0``, ``y + w = 1``, ``y s = mu``, ``w z = mu``,
    0.9995 of the longest step that keeps ``(y, w, s, z)`` positive.
    """
    span = hi - lo
    Bs, nu0 = B * span, nu_d - B @ lo
    hd2, y0 = span**2 / gamma, -lo / span
    m = span.size
    H = 2.0 * (Bs.T @ Bs + np.diag(hd2))
    y, w = np.full(m, 0.5), np.full(m, 0.5)
    e = H @ y - 2.0 * (Bs.T @ nu0 + hd2 * y0)
    s = np.where(e > 0, 1.1 * e, np.where(e < 0, -0.1 * e, 1.0))
    z = np.where(e > 0, 0.1 * e, np.where(e < 0, -1.1 * e, 1.0))
    mu = 0.1 * (y @ s + w @ z) / (2 * m)
    eye, zero = np.eye(m), np.zeros((m, m))
    K = np.block([
        [H, zero, -eye, eye],
        [eye, eye, zero, zero],
        [np.diag(s), zero, np.diag(y), zero],
        [zero, np.diag(z), zero, np.diag(w)],
    ])  # fmt: skip
    rhs = np.r_[-(H @ y - 2.0 * (Bs.T @ nu0 + hd2 * y0) - s + z), 1.0 - y - w,
                mu - y * s, mu - w * z]  # fmt: skip
    d = np.linalg.solve(K, rhs)
    v = np.r_[y, w, s, z]
    neg = d < 0
    alpha = 0.9995 * min(1.0, float(np.min(-v[neg] / d[neg])) if neg.any() else 1.0)
    return lo + span * (y + alpha * d[:m])


def test_pdip_max_iter_is_the_first_newton_iterate() -> None:
    B, lo, hi, gamma, nu_d = B3, LO3, HI3, 1e4, np.array([1.0, -0.7])
    res = _call(make_allocator("pdip", B, lo, hi, gamma=gamma, max_iter=1), nu_d)
    assert res.status == "max_iter" and res.iterations == 1
    np.testing.assert_allclose(res.u, _pdip_one_step(B, lo, hi, nu_d, gamma), rtol=0, atol=1e-9)
    assert np.all(res.u > lo) and np.all(res.u < hi)  # an interior point's iterate
    # and with room it converges to the QP's optimum (BVLS), "optimal"
    full = _call(make_allocator("pdip", B, lo, hi, gamma=gamma), nu_d)
    assert full.status == "optimal"
    np.testing.assert_allclose(full.u, bvls_qp(B, lo, hi, nu_d, gamma), atol=1e-5)


def test_osqp_max_iter_is_its_last_iterate_clipped_and_retried_cold() -> None:
    """OSQP, two ADMM iterations: OSQP's own last iterate ``x``, scaled back, clipped to the box.

    ``x`` is read from OSQP's solver object (its C code's record of the
    iterate; after one iteration it is still the start, 0, so two are asked).
    A warm-started call that hits the limit is repeated from a fresh solver
    (osqp_qp's module docstring): it answers as a new allocator does.
    """
    B, lo, hi = B3, LO3, HI3
    alloc = make_allocator("osqp", B, lo, hi, max_iter=2)
    res = _call(alloc, FAR)  # far out: ADMM's second iterate leaves the box
    assert res.status == "max_iter"
    x = np.array(alloc._ext.solution.x)[:3] * alloc._s  # free actuators x range scale
    assert np.any((x < lo) | (x > hi)), x  # so that the clip matters here
    np.testing.assert_array_equal(res.u, np.clip(x, lo, hi))
    again = _call(alloc, NEXT)  # warm: limit hit, retried from a fresh solver
    fresh = make_allocator("osqp", B, lo, hi, max_iter=2)(NEXT)
    assert again.status == fresh.status == "max_iter"
    np.testing.assert_array_equal(again.u, fresh.u)
    assert again.iterations == fresh.iterations + 2  # the warm solve, then as a fresh one


def test_osqp_cold_solve_at_the_limit_is_not_repeated() -> None:
    """The retry is for warm starts (osqp_qp's docstring); a call after set-up or reset is cold.

    With a forced form (no second form to ask): a cold call at the limit is one
    solve, a warm one two (the warm one and the cold retry).  With ``auto`` the
    other form is asked once more after the same-form solves.
    """
    alloc = make_allocator("osqp", B3, LO3, HI3, max_iter=2, form="lifted")
    assert _call(alloc, FAR).iterations == 2  # after set-up: cold
    assert _call(alloc, NEXT).iterations == 4  # warm: retried once from a fresh solver
    alloc.reset()
    assert _call(alloc, NEXT).iterations == 2  # after reset: cold again
    auto = make_allocator("osqp", B3, LO3, HI3, max_iter=2)
    assert _call(auto, FAR).iterations == 4  # cold in its form, then the other form
    assert _call(auto, NEXT).iterations == 6  # warm, the cold retry, the other form


def test_simplex_max_iter_is_the_iterate_after_that_many_pivots() -> None:
    one = _call(make_allocator("simplex", LP_B, LP_LO, LP_HI, max_iter=1), LP_NU)
    assert one.status == "max_iter" and one.iterations == 1
    np.testing.assert_array_equal(one.u, LP_AFTER_1)
    assert one.vce == pytest.approx(1.5, rel=1e-15) and not one.attained
    # two pivots reach the optimum but the limit stops before pricing proves it:
    # max_iter, with "attained" computed as usual (met)
    two = _call(make_allocator("simplex", LP_B, LP_LO, LP_HI, max_iter=2), LP_NU)
    assert two.status == "max_iter" and two.attained
    np.testing.assert_allclose(two.u, LP_AFTER_2, atol=1e-15)
    three = _call(make_allocator("simplex", LP_B, LP_LO, LP_HI, max_iter=3), LP_NU)
    assert three.status == "optimal" and three.iterations == 2


def test_linf_max_iter_in_stage_1_and_in_stage_2() -> None:
    """linf: a limit in stage 1 gives stage 1's iterate; in stage 2, stage 1's l1 optimum.

    Stage 1 is the l1 LP above (three pivots to finish); stage 2, with its
    artificials, needs more than three.  Stage 2 out of iterations returns
    stage 1's answer (linf.py: "feasible and l1-optimal"), whose l1 error is
    HiGHS's optimum.
    """
    one = _call(make_allocator("linf", LP_B, LP_LO, LP_HI, max_iter=1), LP_NU)
    assert one.status == "max_iter"
    np.testing.assert_array_equal(one.u, LP_AFTER_1)
    three = _call(make_allocator("linf", LP_B, LP_LO, LP_HI, max_iter=3), LP_NU)
    assert three.status == "max_iter"
    np.testing.assert_allclose(three.u, LP_AFTER_2, atol=1e-15)
    assert _l1(LP_B, three.u, LP_NU) <= highs_l1(LP_B, LP_LO, LP_HI, LP_NU) + 1e-12
    # with room, stage 2 balances the peak: min max|u| s.t. u1 + 2 u2 = 2.5 is 5/6 each
    full = _call(make_allocator("linf", LP_B, LP_LO, LP_HI), LP_NU)
    assert full.status == "optimal"
    np.testing.assert_allclose(full.u, [5 / 6, 5 / 6], atol=1e-12)


def test_dca_max_iter_answers_the_safe_command() -> None:
    """DCA's LP out of iterations: max_iter, scale nan (dca.py), u = clip(0, u_min, u_max).

    docs/allocation.md says "the last iterate, clipped"; dca.py returns the
    safe zero command instead (its phase-1 iterate does not keep the demand's
    direction).  Asserted as the code does it; the mismatch is reported.
    """
    lo, hi = np.array([0.2, -1.0]), np.array([1.0, 1.0])  # 0 outside: the projection shows
    res = _call(make_allocator("dca", LP_B, lo, hi, max_iter=1), LP_NU)
    assert res.status == "max_iter" and np.isnan(res.extras["scale"])
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, hi))


# ------------------------------------------------------------------- failed
def test_dca_fails_on_rows_beyond_floating_point() -> None:
    """Rows of B 1e300 apart: the row-scaled demand overflows; failed, u = clip(0), scale nan."""
    B = np.array([[1.0, 0.0], [0.0, 1e-300]])
    lo, hi = np.array([0.5, -1.0]), np.array([1.0, 1.0])
    res = _call(make_allocator("dca", B, lo, hi), np.array([0.0, 1e9]))  # within the limit
    assert res.status == "failed" and np.isnan(res.extras["scale"])
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, hi))


def _singular(kernel: Any) -> Any:
    """``kernel`` that runs and then reports a singular basis (its x is kept)."""

    def fake(*args: Any) -> Any:
        x, _code, it = kernel(*args)
        return x, _simplex.SINGULAR, it

    return fake


def test_simplex_singular_basis_keeps_its_own_finite_answer(monkeypatch: Any) -> None:
    """No input forces a singular basis (the pivot tolerance prevents one): the kernel is
    replaced by one that solves and then reports SINGULAR.  failed, with the method's
    own (finite) answer; a NaN answer instead gives clip(0, u_min, u_max)."""
    monkeypatch.setattr(_simplex, "lp_from_basis", _singular(_simplex.lp_from_basis))
    res = _call(make_allocator("simplex", LP_B, LP_LO, LP_HI), LP_NU)
    assert res.status == "failed"
    np.testing.assert_allclose(res.u, LP_AFTER_2, atol=1e-15)  # its own answer
    monkeypatch.setattr(_simplex, "lp_from_basis", lambda *a: (np.full(6, np.nan), 3, 0))
    lo = np.array([0.25, -1.0])
    res = _call(make_allocator("simplex", LP_B, lo, LP_HI), LP_NU)
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, LP_HI))


def test_linf_failed_in_stage_1_or_2_answers_stage_1(monkeypatch: Any) -> None:
    """linf: stage 1 failing (singular basis, stubbed) gives stage 1's answer; so does stage 2."""
    stage1 = make_allocator("simplex", LP_B, LP_LO, LP_HI)(LP_NU)  # the reference
    monkeypatch.setattr(_simplex, "lp_with_artificials", _singular(_simplex.lp_with_artificials))
    res = _call(make_allocator("linf", LP_B, LP_LO, LP_HI), LP_NU)  # stage 2 "singular"
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, stage1.u)
    assert _l1(LP_B, res.u, LP_NU) <= highs_l1(LP_B, LP_LO, LP_HI, LP_NU) + 1e-12
    monkeypatch.undo()
    monkeypatch.setattr(_simplex, "lp_from_basis", _singular(_simplex.lp_from_basis))
    res = _call(make_allocator("linf", LP_B, LP_LO, LP_HI), LP_NU)  # stage 1 "singular"
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, stage1.u)


def test_pdip_breakdown_gives_the_safe_command(monkeypatch: Any) -> None:
    """A breakdown (the interior-point kernel stubbed to return NaN): failed, clip(0)."""
    monkeypatch.setattr(pdip, "pdip_box_qp", lambda Bs, *a: (np.full(Bs.shape[1], np.nan), 7, True))
    lo, hi = np.array([0.5, -1.0]), np.array([1.0, 1.0])
    res = _call(make_allocator("pdip", LP_B, lo, hi), LP_NU)
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, hi))


def test_osqp_infeasibility_certificate_gives_the_safe_command() -> None:
    """A spurious certificate by input (OSQP's detection tolerances opened wide through
    ``settings``): failed, clip(0, u_min, u_max)."""
    lo, hi = np.array([0.5, -1.0]), np.array([1.0, 1.0])
    alloc = make_allocator(
        "osqp", LP_B, lo, hi, settings={"eps_prim_inf": 1e6, "eps_dual_inf": 1e6}
    )
    res = _call(alloc, LP_NU)
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, hi))


def test_osqp_demand_past_its_data_limit() -> None:
    """With an unbounded actuator (demand limit 1e100) a demand of 1e28 passes OSQP's data
    limit: failed, the safe command clip(0, u_min, u_max) (docs/allocation.md); a demand
    1e10 times smaller on the same allocator is solved again (its closed form)."""
    B = np.zeros((4, 6))
    B[3, 5] = -1.0
    lo = np.r_[np.zeros(5), -np.inf]
    hi = np.r_[np.zeros(5), np.inf]
    alloc = make_allocator("osqp", B, lo, hi)
    res = _call(alloc, np.array([1e28, 1e28, 1e28, 1.5e28]))
    assert res.status == "failed" and res.iterations == 0
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, hi))
    nu_d = np.array([1e18, 1e18, 1e18, 1.5e18])
    res = _call(alloc, nu_d)
    assert res.success
    # one free actuator: min u5^2 + gamma (-u5 - 1.5e18)^2 gives u5 = -gamma 1.5e18 / (1 + gamma)
    gamma = alloc.gamma
    assert res.u[5] == pytest.approx(-gamma * 1.5e18 / (1 + gamma), rel=1e-5)


# ------------------------------------------- failed resets the warm start


def test_wls_failed_resets_the_warm_start(monkeypatch: Any) -> None:
    """WLS: a NaN from its kernel (stubbed) is failed; the next call answers as a new WLS."""
    alloc = make_allocator("wls", B3, LO3, HI3)
    _call(alloc, FAR)  # warm start: actuators at their bounds
    warm = make_allocator("wls", B3, LO3, HI3)
    warm(FAR)
    kernel = wls.wls_active_set

    def nan_kernel(*args: Any) -> Any:
        u, W, it, ok = kernel(*args)
        return np.full_like(u, np.nan), W, it, ok

    monkeypatch.setattr(wls, "wls_active_set", nan_kernel)
    res = _call(alloc, FAR)
    assert res.status == "failed"
    np.testing.assert_array_equal(res.u, np.clip(0.0, LO3, HI3))
    monkeypatch.undo()
    after = _call(alloc, NEXT)
    _same(after, make_allocator("wls", B3, LO3, HI3)(NEXT))
    # the check can fail: a warm-started WLS answers NEXT in fewer iterations
    assert warm(NEXT).iterations != after.iterations


def test_osqp_failed_resets_the_warm_start(monkeypatch: Any) -> None:
    """OSQP: a rejected update (the demand rows stubbed to overflow) is failed, and the
    next call answers as a new OSQP does (same iterate, same iteration count)."""
    alloc = make_allocator("osqp", B3, LO3, HI3)
    _call(alloc, FAR)
    warm = make_allocator("osqp", B3, LO3, HI3)
    warm(FAR)
    monkeypatch.setattr(osqp_qp, "_demand_rows", lambda *a: np.inf)
    res = _call(alloc, NEXT)
    assert res.status == "failed" and res.iterations == 0
    np.testing.assert_array_equal(res.u, np.clip(0.0, LO3, HI3))
    monkeypatch.undo()
    after = _call(alloc, NEXT)
    _same(after, make_allocator("osqp", B3, LO3, HI3)(NEXT))
    assert warm(NEXT).iterations != after.iterations  # the warm start shows


# ----------------------------------------------------------------- no_scale
@pytest.mark.parametrize(
    ("B", "lo", "hi", "nu_d", "de"),
    [
        # rotors (u_min = 0): a demand whose inverse has a negative part, u = 0, DE = 1
        (np.eye(2), np.zeros(2), np.ones(2), np.array([1.0, -1.0]), 1.0),
        (np.array([[1.0, 1.0]]), np.zeros(2), np.ones(2), np.array([-1.0]), 1.0),
        # a direction B cannot produce (a zero row), 0 inside the box away from the
        # LP's start (each bound nearest zero: -1): u = 0, DE = 1
        (np.array([[1.0, 1.0], [0.0, 0.0]]), -np.ones(2), 2 * np.ones(2), np.array([0.0, 1.0]), 1),
        # 0 outside the box: u = its projection, B u opposite to the demand, DE = 2
        (np.array([[1.0, 1.0]]), np.full(2, 0.5), np.ones(2), np.array([-1.0]), 2.0),
    ],
)
def test_dca_no_scale(B: np.ndarray, lo: np.ndarray, hi: np.ndarray, nu_d: np.ndarray,
                      de: float) -> None:  # fmt: skip
    res = _call(make_allocator("dca", B, lo, hi), nu_d)
    assert res.status == "no_scale" and not res.attained and res.extras["scale"] == 0.0
    np.testing.assert_array_equal(res.u, np.clip(0.0, lo, hi))
    assert res.de == pytest.approx(de, abs=1e-12)
    assert res.vce == pytest.approx(float(np.linalg.norm(nu_d - B @ res.u)), rel=1e-14)
