"""One test (or a few) per item of the reliability issue, each failing on the code before its fix.

The reproducers are the issue's own; the oracles are HiGHS (through
``scipy.optimize.linprog``), BVLS (``lsq_linear``) and closed forms.
"""

from __future__ import annotations

import copy
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from problems import grasp, quadrotor, rov
from scipy.optimize import linprog, lsq_linear

from allocenvs.allocation import ALLOCATORS, PDIP, RateLimited, make_allocator

ALL = sorted(ALLOCATORS)
ROV_B = np.array(
    [[0.7071, -0.7071, 0.7071, -0.7071], [0.7071, 0.7071, 0.7071, 0.7071],
     [0.3744, 0.3744, -0.1088, -0.1088]]
)  # fmt: skip


def _args(method: str):
    p = grasp() if method == "sla" else rov()
    return p.B, p.u_min, p.u_max


def _l1_optimum(B, lo, hi, nu_d) -> float:
    """HiGHS' min sum |B u - nu_d| over the box."""
    n, m = B.shape
    res = linprog(
        np.r_[np.zeros(m), np.ones(n)],
        A_ub=np.block([[B, -np.eye(n)], [-B, -np.eye(n)]]), b_ub=np.r_[nu_d, -nu_d],
        bounds=[*zip(lo, hi, strict=True), *[(0, None)] * n], method="highs",
    )  # fmt: skip
    assert res.status == 0
    return float(res.fun)


# ------------------------------------------------------------------ B1
def test_import_and_solve_without_any_cache_locator(tmp_path) -> None:
    """Read-only install: numba finds no cache location (only NUMBA_CACHE_DIR would do).

    Before core.jit's fallback, ``import allocenvs`` raised ``RuntimeError: cannot
    cache function ...: no locator available``.
    """
    code = textwrap.dedent(
        """
        import numba.core.caching as c
        c.CacheImpl._locator_classes = [
            k for k in c.CacheImpl._locator_classes if k.__name__ == "_UserProvidedCacheLocator"
        ]
        import numpy as np
        import allocenvs
        from allocenvs.allocation import make_allocator
        for name in ("wls", "pdip", "simplex", "dca", "pinv"):
            r = make_allocator(name, np.eye(2), -1, 1)(np.array([0.5, -0.25]))
            assert r.status == "optimal" and r.vce < 1e-4, (name, r)
        print("ok")
        """
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "TMPDIR": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("ok")


# ------------------------------------------------------------------ B2
@pytest.mark.parametrize("k", [1e-11, 1.0, 1e11])
@pytest.mark.parametrize("zero_row", [0, 1, None])
@pytest.mark.parametrize("method", ["simplex", "linf", "dca"])
def test_lp_methods_with_a_zero_row_in_any_units(k: float, zero_row, method: str) -> None:
    """B = 1e-11 [[0,0,0],[1,.5,-.3],[.2,1,.4]], nu_d = B [.3,-.2,.1] is attainable.

    Before: simplex said optimal after 0 iterations with vce = 10 |nu_d|, linf
    vce = |nu_d| (exact at unit scale and without the zero row).
    """
    B = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, -0.3], [0.2, 1.0, 0.4]])
    if zero_row is None:
        B[0] = [0.3, -0.7, 0.5]
    elif zero_row == 1:
        B = B[[1, 0, 2]]
    B = k * B
    nu_d = B @ np.array([0.3, -0.2, 0.1])
    res = make_allocator(method, B, -1, 1)(nu_d)
    assert res.status == "optimal" and res.attained
    assert res.vce <= 1e-9 * np.linalg.norm(nu_d)
    # an unattainable demand in the same units: the l1 optimum HiGHS finds at unit scale
    far = k * np.array([0.0, 3.0, -2.0])
    if method != "dca":
        r = make_allocator(method, B, -1, 1)(far)
        obj = float(np.abs(B @ r.u - far).sum()) / k
        assert obj == pytest.approx(_l1_optimum(B / k, -np.ones(3), np.ones(3), far / k), rel=1e-9)


# ------------------------------------------------------------------ B3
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


# ------------------------------------------------------------------ B4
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


# ------------------------------------------------------------------ B6
def test_rate_limited_allocator_follows_a_changed_b() -> None:
    """Before: after update(B=1e6 B) the rate-limited wls kept the old demand limit and raised."""
    lo, hi = -10.0, 16.0
    a = make_allocator("wls", ROV_B, lo, hi, rate_min=-100.0, rate_max=100.0, dt=0.01)
    a.update(B=1e6 * ROV_B)
    plain = make_allocator("wls", 1e6 * ROV_B, lo, hi)
    assert a.demand_limit == plain.demand_limit
    nu_d = np.array([1e11, 0.0, 0.0])
    np.testing.assert_allclose(a(nu_d).u, plain(nu_d).u, atol=1e-9)
    assert a.attain_tolerance == plain.attain_tolerance


def test_rate_limited_update_checks_bounds_as_its_inner_method_does() -> None:
    """Before: update(u_min=-inf) on a rate-limited pdip was accepted; the next call failed."""
    a = make_allocator("pdip", ROV_B, -10, 16, rate_min=-100, rate_max=100, dt=0.01)
    with pytest.raises(ValueError, match="'pdip' allocator needs finite u_min and u_max"):
        a.update(u_min=-np.inf)
    np.testing.assert_array_equal(a.u_min, np.full(4, -10.0))  # unchanged
    assert a(np.array([1.0, 2.0, 0.1])).status == "optimal"
    assert isinstance(a, RateLimited) and isinstance(a.inner, PDIP)


@pytest.mark.parametrize("rate", [False, True], ids=["plain", "rate_limited"])
@pytest.mark.parametrize("method", ALL)
def test_a_rejected_update_changes_nothing(method: str, rate: bool) -> None:
    """An update that raises leaves B, u_min, u_max, the limits and the next answers as
    they were: the allocator answers as one that was never updated (same calls before)."""
    B, lo, hi = _args(method)
    kw = {"rate_min": -50.0, "rate_max": 50.0, "dt": 0.05} if rate else {}
    a, never = make_allocator(method, B, lo, hi, **kw), make_allocator(method, B, lo, hi, **kw)
    rng = np.random.default_rng(43)
    demands = (B @ rng.uniform(lo, hi, size=(6, B.shape[1])).T * 1.4).T
    nan_B = B.copy()
    nan_B[0, 0] = np.nan
    rejected = [
        {"B": 2 * B, "u_min": hi + 1.0},  # a good B with bad bounds
        {"B": B[:, :-1], "u_min": lo - 1.0, "u_max": hi + 1.0},  # good bounds, bad B
        {"B": nan_B, "u_max": hi + 1.0},
        {"B": 2 * B, "u_min": np.full(B.shape[1], np.nan)},
    ]
    if ALLOCATORS[method].requires_finite_bounds:
        rejected.append({"B": 2 * B, "u_min": -np.inf})
    for k, bad in enumerate(rejected):
        a(demands[k]), never(demands[k])  # some warm-start state to keep
        with pytest.raises(ValueError):
            a.update(**bad)
        np.testing.assert_array_equal(a.B, B)
        np.testing.assert_array_equal(a.u_min, lo)
        np.testing.assert_array_equal(a.u_max, hi)
        assert a.demand_limit == never.demand_limit
        assert a.attain_tolerance == never.attain_tolerance
        got, exp = a(demands[k + 1]), never(demands[k + 1])
        np.testing.assert_array_equal(got.u, exp.u, err_msg=str(bad))
        assert (got.status, got.iterations) == (exp.status, exp.iterations)


# ------------------------------------------------------------------ B7
BAD_CALLS = [
    (lambda B, lo, hi, m: dict(B=B + 0j), ValueError, "B must be an array of real numbers"),
    (lambda B, lo, hi, m: dict(B=[[1.0, 2.0], [3.0]]), ValueError, "B must be an array of real"),
    (lambda B, lo, hi, m: dict(B="B"), TypeError, "B must be an array of real numbers, got str"),
    (lambda B, lo, hi, m: dict(B={"a": 1}), TypeError, "B must be an array of real numbers"),
    (lambda B, lo, hi, m: dict(u_min=lo + 1j), ValueError, "u_min must be an array of real"),
    (lambda B, lo, hi, m: dict(u_max={"x": 1}), TypeError, "u_max must be an array of real"),
    (lambda B, lo, hi, m: dict(u_max="16"), TypeError, "u_max must be an array of real"),
    (lambda B, lo, hi, m: dict(B=np.zeros((0, m))), ValueError, "B must have at least one row"),
    (lambda B, lo, hi, m: dict(B=np.ones((2, 3), dtype=bool)), ValueError, "boolean"),
]


@pytest.mark.parametrize("method", ALL)
@pytest.mark.parametrize(("bad", "exc", "match"), BAD_CALLS)
def test_bad_problem_data_names_the_argument(method, bad, exc, match) -> None:
    """Before: complex silently truncated, ZeroDivisionError for sla's empty B, numpy's messages."""
    B, lo, hi = _args(method)
    kw = {"B": B, "u_min": lo, "u_max": hi, **bad(B, lo, hi, B.shape[1])}
    with pytest.raises(exc, match=match):
        make_allocator(method, kw["B"], kw["u_min"], kw["u_max"])


def test_sla_with_an_empty_grasp_matrix() -> None:
    with pytest.raises(ValueError, match=r"B must have at least one row and one column"):
        make_allocator("sla", np.zeros((0, 12)), -1, 1)


@pytest.mark.parametrize("method", ALL)
def test_bad_demands_name_nu_d(method: str) -> None:
    a = make_allocator(method, *_args(method))
    n = a.n
    for bad, exc, match in (
        (np.zeros(n) + 1j, ValueError, "nu_d must be an array of real numbers, got complex"),
        ("abc", TypeError, "nu_d must be an array of real numbers, got str"),
        ({"x": 1.0}, TypeError, "nu_d must be an array of real numbers, got dict"),
        ([[1.0], [1.0, 2.0]], ValueError, "nu_d must be an array of real numbers"),
        (None, TypeError, "nu_d must be an array of real numbers"),
    ):
        with pytest.raises(exc, match=match):
            a(bad)


@pytest.mark.parametrize(
    ("method", "option"),
    [(m, o) for m in ALL for o in ("max_iter", "tol", "gamma", "rcond", "a_max")
     if o in ALLOCATORS[m].option_names()],
)  # fmt: skip
def test_bad_numbers_name_the_option(method: str, option: str) -> None:
    """Before: max_iter=nan said "cannot convert float NaN to integer"."""
    B, lo, hi = _args(method)
    for bad in (float("nan"), float("inf"), -1.0, 0.0):
        with pytest.raises(ValueError, match=rf"{option} must be a positive"):
            make_allocator(method, B, lo, hi, **{option: bad})
    for bad in ("5", 1 + 2j, True, [1]):
        with pytest.raises(TypeError, match=rf"{option} must be a real number"):
            make_allocator(method, B, lo, hi, **{option: bad})


def test_linf_with_bounds_of_1e10() -> None:
    """Before: linf returned "failed" at bounds +-1e10 (its peak rows were not scaled)."""
    for k in (1e-10, 1.0, 1e10):
        a = make_allocator("linf", ROV_B, -k, k)
        nu_d = ROV_B @ np.array([0.3, -0.2, 0.5, 0.1]) * k
        res = a(nu_d)
        assert res.status == "optimal" and res.vce <= 1e-9 * np.linalg.norm(nu_d)
        # HiGHS: min ||u||_inf s.t. B u = nu_d
        m = 4
        ref = linprog(
            np.r_[np.zeros(m), 1.0],
            A_ub=np.block([[np.eye(m), -np.ones((m, 1))], [-np.eye(m), -np.ones((m, 1))]]),
            b_ub=np.zeros(2 * m), A_eq=np.hstack([ROV_B, np.zeros((3, 1))]), b_eq=nu_d / k,
            bounds=[(-1, 1)] * m + [(0, None)], method="highs",
        )  # fmt: skip
        assert np.abs(res.u).max() / k == pytest.approx(ref.fun, abs=1e-9)


# ------------------------------------------------------------------ B8
def _copies(alloc):
    import cloudpickle

    return {
        "pickle": pickle.loads(pickle.dumps(alloc)),
        "cloudpickle": cloudpickle.loads(cloudpickle.dumps(alloc)),
        "deepcopy": copy.deepcopy(alloc),
    }


@pytest.mark.parametrize("rate", [False, True], ids=["plain", "rate_limited"])
@pytest.mark.parametrize("method", ALL)
def test_every_allocator_pickles_and_copies(method: str, rate: bool) -> None:
    """Before: osqp raised "cannot pickle 'module' object" (cloudpickle: the OSQPSolver)."""
    B, lo, hi = _args(method)
    kw = {"rate_min": -50.0, "rate_max": 50.0, "dt": 0.05} if rate else {}
    alloc = make_allocator(method, B, lo, hi, **kw)
    rng = np.random.default_rng(40)
    warmup = B @ rng.uniform(lo, hi, size=(5, B.shape[1])).T
    for nu in warmup.T:
        alloc(nu * 1.5)  # leave some warm-start state behind
    copies = _copies(alloc)
    demands = B @ rng.uniform(lo, hi, size=(8, B.shape[1])).T * 1.3
    expected = [alloc(nu) for nu in demands.T]
    for how, other in copies.items():
        for nu, exp in zip(demands.T, expected, strict=True):
            got = other(nu)
            # the same answer: exactly for the direct methods, to ADMM rounding for OSQP
            tol = 1e-9 * (1 + np.abs(hi).max()) if method == "osqp" else 0.0
            np.testing.assert_allclose(got.u, exp.u, atol=tol, rtol=0, err_msg=how)
            assert got.status == exp.status


# ------------------------------------------------------------------ B9
@pytest.mark.parametrize("method", [m for m in ALL if m != "sla"])
def test_unattainable_demand_is_never_optimal(method: str) -> None:
    """ROV, demand [30, 20, 5]: HiGHS says unattainable (l1 error 3.0).

    Before: wls, dca and linf said "optimal" (wls with vce 5.17), while none,
    cgi and sequential said "saturated".
    """
    lo, hi = np.full(4, -10.0), np.full(4, 16.0)
    nu_d = np.array([30.0, 20.0, 5.0])
    assert _l1_optimum(ROV_B, lo, hi, nu_d) > 1.0
    res = make_allocator(method, ROV_B, lo, hi)(nu_d)
    assert res.status == "saturated" and not res.attained and res.success


@pytest.mark.parametrize("method", ["dca", "simplex", "linf", "wls", "pdip", "osqp"])
def test_attainable_demand_is_optimal_for_every_optimising_method(method: str) -> None:
    lo, hi = np.full(4, -10.0), np.full(4, 16.0)
    nu_d = ROV_B @ np.array([3.0, -4.0, 12.0, 1.0])
    opts = {"gamma": 1e8} if method in ("wls", "pdip", "osqp") else {}
    res = make_allocator(method, ROV_B, lo, hi, **opts)(nu_d)
    assert res.status == "optimal" and res.attained


# ------------------------------------------------------------------ B10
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


# ------------------------------------------------------------------ B11
@pytest.mark.parametrize("method", ALL)
def test_reset_answers_as_a_new_allocator_would(method: str) -> None:
    B, lo, hi = _args(method)
    rng = np.random.default_rng(42)
    demands = (B @ rng.uniform(lo, hi, size=(12, B.shape[1])).T * 1.4).T
    used = make_allocator(method, B, lo, hi, rate_min=-40.0, rate_max=40.0, dt=0.05)
    for nu in demands[::-1]:
        used(nu)
    used.reset()
    fresh = make_allocator(method, B, lo, hi, rate_min=-40.0, rate_max=40.0, dt=0.05)
    for nu in demands:
        a, b = used(nu), fresh(nu)
        np.testing.assert_array_equal(a.u, b.u)
        assert a.iterations == b.iterations and a.status == b.status


def test_reset_keeps_what_update_changed() -> None:
    p = rov()
    a = make_allocator("wls", p.B, p.u_min, p.u_max)
    hi = p.u_max.copy()
    hi[1] = 0.0
    a.update(u_max=hi)
    a.reset()
    np.testing.assert_array_equal(a.u_max, hi)


# ------------------------------------------------------------------ A
@pytest.mark.parametrize("method", ALL)
def test_options_are_declared_once_and_checked_alike(method: str) -> None:
    """The constructor and make_allocator refuse an unknown option the same way."""
    cls = ALLOCATORS[method]
    B, lo, hi = _args(method)
    for build in (lambda: cls(B, lo, hi, gama=1.0), lambda: make_allocator(method, B, lo, hi,
                                                                           gama=1.0)):  # fmt: skip
        with pytest.raises(TypeError, match="unknown option") as info:
            build()
        for name in cls.option_names():
            assert name in str(info.value)
    a = cls(B, lo, hi)
    opts = a.options()
    assert list(opts) == list(cls.option_names())
    for name in cls.option_names():
        assert hasattr(a, name)  # stored as an attribute, checked
    # options() rebuilds the same allocator
    again = make_allocator(method, B, lo, hi, **opts)
    nu = B @ (0.3 * hi)
    np.testing.assert_array_equal(again(nu).u, make_allocator(method, B, lo, hi)(nu).u)


def test_one_solve_hook_per_method() -> None:
    for cls in ALLOCATORS.values():
        assert "_solve" in vars(cls) or any("_solve" in vars(k) for k in cls.__mro__[1:-2])
        assert not any("_solve_and_finish" in vars(k) for k in cls.__mro__)


def test_results_carry_extras_without_a_per_call_allocation() -> None:
    from allocenvs.allocation._base import NO_EXTRAS

    p = rov()
    for method in ALL:
        if method == "sla":
            continue
        res = make_allocator(method, p.B, p.u_min, p.u_max)(np.array([5.0, 3.0, 0.2]))
        if method == "dca":
            assert set(res.extras) == {"scale"} and res.extras["scale"] > 1.0
        else:
            assert res.extras is NO_EXTRAS
    assert not hasattr(make_allocator("dca", p.B, p.u_min, p.u_max), "scale")


def test_pinv_is_the_name_and_none_its_alias() -> None:
    from allocenvs.allocation import ALLOCATOR_ALIASES

    p = rov()
    assert "pinv" in ALLOCATORS and "none" not in ALLOCATORS
    assert ALLOCATOR_ALIASES["none"] == "pinv"
    assert type(make_allocator("none", p.B, p.u_min, p.u_max)) is ALLOCATORS["pinv"]
    with pytest.raises(ValueError, match="did you mean 'pinv'"):
        make_allocator("pinvv", p.B, p.u_min, p.u_max)
    with pytest.raises(ValueError, match="did you mean 'none'"):
        make_allocator("nonee", p.B, p.u_min, p.u_max)
