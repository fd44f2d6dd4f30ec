"""Median time per solve of every allocator on one problem, beside the obvious reference solvers.

A :class:`Case` is a problem (``B``, bounds, per-method options).
:func:`demand_stream` makes a smooth stream of demands of which about half are
unattainable (checked with the direct-allocation scale: ``a < 1``).
:func:`references` builds, for the same data, a precomputed pseudo-inverse and
clip, scipy's ``lsq_linear`` (BVLS) on the stacked WLS problem, scipy's
``linprog`` (HiGHS dual simplex) on the l1 and DCA linear programs, and raw
OSQP on both forms of the allocation QP (condensed, ``m`` variables, and
lifted, ``m + n``; see :mod:`allocenvs.allocation.osqp_qp`) with the same data
and settings the ``osqp`` allocator uses, called the way OSQP's documentation
shows (``update`` + ``solve`` of ``osqp.OSQP``): that is the target's
reference.  The allocator itself calls OSQP's compiled solver object
directly, which saves about 25 us a call; so raw OSQP called that way ("C
calls") is timed too, and the allocator's time over it is its own overhead.
OSQP runs twice: at the allocator's defaults with the case's weights
(``eps = 1e-8``), and at ``eps = 1e-6``, ``gamma = 1e4`` (:data:`OSQP_FAST`).
Each OSQP row also gets its largest relative cost error against BVLS
(:func:`qp_cost_error`), because a fast raw form that stops early is no
reference for speed.  :func:`run_case` measures all of it for one case;
``scripts/benchmark_allocators.py`` (through :mod:`allocenvs.agents.allocator_benchmark`)
runs the robots' cases and prints the tables.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.optimize import linprog, lsq_linear

from .dca import DCA
from .osqp_qp import OSQPAllocator
from .registry import ALLOCATORS, make_allocator

__all__ = [
    "OSQP_FAST",
    "OSQP_FAST_NAME",
    "TARGETS",
    "Case",
    "demand_stream",
    "median_us",
    "osqp_configs",
    "qp_cost_error",
    "raw_name",
    "raw_osqp",
    "references",
    "run_case",
]


@dataclass
class Case:
    """One benchmark problem: ``B``, the bounds, and options per allocator name."""

    name: str
    B: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    options: dict[str, dict[str, Any]] = field(default_factory=dict)


def demand_stream(case: Case, samples: int, seed: int = 0) -> tuple[np.ndarray, float]:
    """Smooth demands, scaled so that about half are unattainable; returns the fraction."""
    rng = np.random.default_rng(seed)
    n = case.B.shape[0]
    centre = case.B @ (0.5 * (case.u_min + case.u_max))
    span = np.abs(case.B) @ (0.5 * (case.u_max - case.u_min))
    t = np.arange(samples) * 2 * np.pi / 400.0
    freq = rng.uniform(0.5, 2.0, n)
    phase = rng.uniform(0, 2 * np.pi, n)
    wave = np.sin(np.outer(t, freq) + phase)
    dca = DCA(case.B, case.u_min, case.u_max)

    def stream(gain: float) -> tuple[np.ndarray, float]:
        nus = centre + gain * span * wave
        out = sum(dca(nu).extras["scale"] < 1.0 for nu in nus)
        return nus, out / len(nus)

    lo, hi = 0.01, 4.0
    for _ in range(14):  # bisection on the amplitude for a 50 % unattainable stream
        mid = 0.5 * (lo + hi)
        _, frac = stream(mid)
        lo, hi = (mid, hi) if frac < 0.5 else (lo, mid)
    return stream(0.5 * (lo + hi))


def median_us(fn: Callable[[np.ndarray], Any], demands: np.ndarray, warm: int = 20) -> float:
    """Median wall time of ``fn(nu)`` over ``demands`` in microseconds, after ``warm`` calls."""
    for nu in demands[:warm]:
        fn(nu)
    times = np.empty(len(demands))
    clock = time.perf_counter_ns
    for k, nu in enumerate(demands):
        t0 = clock()
        fn(nu)
        times[k] = clock() - t0
    return float(np.median(times)) / 1e3


def _qp_weights(case: Case, opts: dict[str, Any]) -> tuple[float, np.ndarray, np.ndarray]:
    n, m = case.B.shape
    gamma = float(opts.get("gamma", 1e6))
    Wv = np.diag(np.broadcast_to(np.asarray(opts.get("Wv", 1.0), dtype=float), (n,)))
    Wu = np.diag(np.broadcast_to(np.asarray(opts.get("Wu", 1.0), dtype=float), (m,)))
    return gamma, Wv, Wu


def raw_osqp(
    case: Case, opts: dict[str, Any], form: str, eps: float, c_calls: bool = False
) -> Callable[[np.ndarray], Any]:
    """Raw OSQP on one form of the allocation QP (the allocator's data, written out again).

    ``c_calls``: call the compiled solver object, as the allocator does, instead
    of the documented ``OSQP.update`` / ``OSQP.solve``.
    """
    B, lo, hi = case.B, case.u_min, case.u_max
    n, m = B.shape
    gamma, Wv, Wu = _qp_weights(case, opts)
    s = np.maximum(np.abs(lo), np.abs(hi))
    WuS = Wu * s
    H = 2.0 * WuS.T @ WuS
    M = Wv @ B * s
    if form == "condensed":
        Pc = H + 2.0 * gamma * M.T @ M
        c = float(np.max(np.diag(Pc)))
        P = sp.triu(sp.csc_matrix(Pc / c), format="csc")
        G = -2.0 * gamma * (M.T @ Wv) / c
        A = sp.identity(m, format="csc")
        l_q, u_q = lo / s, hi / s
        q0 = np.zeros(m)
    else:
        rho = float(np.max(np.abs(M)))
        c = float(np.max(np.diag(H)))
        P = sp.triu(sp.block_diag([H / c, 2.0 * gamma * rho**2 / c * sp.identity(n)]), format="csc")
        A = sp.csc_matrix(np.block([[M / rho, -np.eye(n)], [np.eye(m), np.zeros((m, n))]]))
        G = Wv / rho
        l_q = np.concatenate([np.zeros(n), lo / s])
        u_q = np.concatenate([np.zeros(n), hi / s])
        q0 = np.zeros(m + n)
    solver = osqp.OSQP()
    settings = {"eps_abs": eps, "eps_rel": eps, "max_iter": 20000, "polishing": False,
                "warm_starting": True, "verbose": False, "eps_prim_inf": 1e-12,
                "eps_dual_inf": 1e-12}  # fmt: skip
    solver.setup(P, q0, A, l_q, u_q, **settings)
    ext = solver._solver  # the compiled solver: no wrapper overhead

    if c_calls and form == "condensed":

        def solve(nu: np.ndarray) -> np.ndarray:
            ext.update_data_vec(q=G @ nu, l=None, u=None)
            ext.solve()
            return ext.solution.x[:m] * s

    elif c_calls:

        def solve(nu: np.ndarray) -> np.ndarray:
            r = G @ nu
            l_q[:n] = r
            u_q[:n] = r
            ext.update_data_vec(q=None, l=l_q, u=u_q)
            ext.solve()
            return ext.solution.x[:m] * s

    elif form == "condensed":

        def solve(nu: np.ndarray) -> np.ndarray:
            solver.update(q=G @ nu)
            return solver.solve(raise_error=False).x[:m] * s

    else:

        def solve(nu: np.ndarray) -> np.ndarray:
            r = G @ nu
            l_q[:n] = r
            u_q[:n] = r
            solver.update(l=l_q, u=u_q)
            return solver.solve(raise_error=False).x[:m] * s

    return solve


#: the second OSQP configuration (the one the speed issue was measured at)
OSQP_FAST = {"eps_abs": 1e-6, "eps_rel": 1e-6, "gamma": 1e4}
OSQP_FAST_NAME = "osqp (eps 1e-6, γ 1e4)"


def osqp_configs(case: Case) -> dict[str, dict[str, Any]]:
    """The two OSQP configurations of ``case``: its own options, and those with OSQP_FAST."""
    base = dict(case.options.get("osqp", {}))
    return {"osqp": base, OSQP_FAST_NAME: {**base, **OSQP_FAST}}


def references(case: Case) -> dict[str, Callable[[np.ndarray], Any]]:
    """The reference solvers of ``case``, by row name (see the module docstring)."""
    B, lo, hi = case.B, case.u_min, case.u_max
    n, m = B.shape
    P = np.linalg.pinv(B)

    def pinv_clip(nu: np.ndarray) -> np.ndarray:
        return np.clip(P @ nu, lo, hi)

    gamma, Wv, Wu = _qp_weights(case, case.options.get("wls", {}))
    A = np.vstack([np.sqrt(gamma) * Wv @ B, Wu])

    def bvls(nu: np.ndarray) -> Any:
        b = np.concatenate([np.sqrt(gamma) * Wv @ nu, np.zeros(m)])
        return lsq_linear(A, b, bounds=(lo, hi), method="bvls")

    c_l1 = np.concatenate([np.zeros(m), np.ones(n)])
    A_ub = np.block([[B, -np.eye(n)], [-B, -np.eye(n)]])
    bounds_l1 = [*zip(lo, hi, strict=True), *[(0, None)] * n]

    def linprog_l1(nu: np.ndarray) -> Any:
        return linprog(
            c_l1, A_ub=A_ub, b_ub=np.concatenate([nu, -nu]), bounds=bounds_l1, method="highs-ds"
        )

    c_dca = np.concatenate([np.zeros(m), [-1.0]])
    bounds_dca = [*zip(lo, hi, strict=True), (0, 1e4)]

    def linprog_dca(nu: np.ndarray) -> Any:
        return linprog(
            c_dca,
            A_eq=np.hstack([B, -nu[:, None]]),
            b_eq=np.zeros(n),
            bounds=bounds_dca,
            method="highs-ds",
        )

    refs: dict[str, Callable[[np.ndarray], Any]] = {
        "pinv+clip": pinv_clip,
        "BVLS (lsq_linear)": bvls,
        "linprog HiGHS (l1 LP)": linprog_l1,
        "linprog HiGHS (DCA LP)": linprog_dca,
    }
    for label, opts in osqp_configs(case).items():
        eps = float(opts.get("eps_rel", 1e-8))
        for form in ("condensed", "lifted"):
            refs[raw_name(label, form)] = raw_osqp(case, opts, form, eps)
            refs[raw_name(label, form, True)] = raw_osqp(case, opts, form, eps, c_calls=True)
    return refs


def raw_name(config: str, form: str, c_calls: bool = False) -> str:
    """The reference row of raw OSQP on ``form`` at the settings of ``config``."""
    suffix = config[len("osqp") :]
    return f"raw OSQP {form}{', C calls' if c_calls else ''}{suffix}"


def qp_cost_error(case: Case, opts: dict[str, Any], demands: np.ndarray,
                  solve: Callable[[np.ndarray], np.ndarray]) -> float:  # fmt: skip
    """Largest relative cost error of ``solve`` against BVLS over ``demands``."""
    gamma, Wv, Wu = _qp_weights(case, opts)
    A = np.vstack([np.sqrt(gamma) * Wv @ case.B, Wu])
    worst = 0.0
    for nu in demands:
        b = np.concatenate([np.sqrt(gamma) * Wv @ nu, np.zeros(case.B.shape[1])])
        ref = lsq_linear(A, b, bounds=(case.u_min, case.u_max), method="bvls", tol=1e-15).x
        c_ref = float(np.sum((A @ ref - b) ** 2))
        c = float(np.sum((A @ solve(nu) - b) ** 2))
        worst = max(worst, (c - c_ref) / (c_ref + 1e-9 * float(b @ b)))
    return worst


#: allocator -> (reference it is measured against, target ratio)
TARGETS = {
    "wls": ("BVLS (lsq_linear)", 0.25),
    "pdip": ("BVLS (lsq_linear)", 0.5),
    "simplex": ("linprog HiGHS (l1 LP)", 0.05),
    "dca": ("linprog HiGHS (DCA LP)", 0.05),
    "osqp": ("raw OSQP (same form)", 1.5),
    OSQP_FAST_NAME: ("raw OSQP (same form)", 1.5),
    "pinv": ("pinv+clip", 3.0),
}
#: the cases whose targets count (the others are timed only)
TARGET_CASES = ("quadrotor", "rov")


def _row(problem: str, solver: str, kind: str, us: float) -> dict[str, Any]:
    return {"problem": problem, "solver": solver, "kind": kind, "median_us": us, "ratio": "",
            "target": "", "met": "", "form": "", "cost_error": ""}  # fmt: skip


def _u_of(alloc: Any) -> Callable[[np.ndarray], np.ndarray]:
    def solve(nu: np.ndarray) -> np.ndarray:
        return np.asarray(alloc(nu).u)

    return solve


def run_case(case: Case, samples: int) -> tuple[list[dict[str, Any]], float]:
    """Time every reference and every allocator on ``samples`` demands of ``case``.

    Returns the rows (one per solver, ``kind`` ``"reference"``, ``"allocenvs"``
    or ``"ratio"``; ratio, target and whether it was met for the allocators of
    :data:`TARGETS`) and the fraction of unattainable demands.
    """
    rows: list[dict[str, Any]] = []
    demands, frac = demand_stream(case, samples)
    refs = references(case)
    ref_times = {name: median_us(fn, demands) for name, fn in refs.items()}
    accuracy = demands[:: max(1, len(demands) // 100)]
    for name, us in ref_times.items():
        row = _row(case.name, name, "reference", us)
        if name.startswith("raw OSQP") and "C calls" not in name:
            config = "osqp" if "(" not in name else OSQP_FAST_NAME
            opts = osqp_configs(case)[config]
            fresh = references(case)[name]
            row["cost_error"] = qp_cost_error(case, opts, accuracy, fresh)
        rows.append(row)
    allocs: dict[str, tuple[str, dict[str, Any]]] = {
        name: (name, case.options.get(name, {})) for name in sorted(ALLOCATORS)
    }
    allocs[OSQP_FAST_NAME] = ("osqp", osqp_configs(case)[OSQP_FAST_NAME])
    for label, (name, opts) in allocs.items():
        if name == "sla" and case.name != "6x12":
            continue
        alloc = make_allocator(name, case.B, case.u_min, case.u_max, **opts)
        us = median_us(alloc, demands)
        row = _row(case.name, label, "allocenvs", us)
        if label in TARGETS:
            ref, target = TARGETS[label]
            if name == "osqp":
                assert isinstance(alloc, OSQPAllocator)
                form = alloc.qp_form
                ref = raw_name(label, form)
                fresh = make_allocator(name, case.B, case.u_min, case.u_max, **opts)
                row["form"] = form
                row["cost_error"] = qp_cost_error(case, opts, accuracy, _u_of(fresh))
                for other in ("condensed", "lifted"):
                    for c_calls in (False, True):
                        raw = raw_name(label, other, c_calls)
                        rows.append(_row(case.name, f"{label} / {raw}", "ratio",
                                         us / ref_times[raw]))  # fmt: skip
            ratio = us / ref_times[ref]
            row.update(ratio=ratio, target=f"<= {target:g} x {TARGETS[label][0]}")
            if case.name in TARGET_CASES:
                row["met"] = "yes" if ratio <= target else "NO"
        rows.append(row)
    return rows, frac
