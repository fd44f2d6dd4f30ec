"""Median time per solve of every allocator, beside the obvious reference solvers.

Problems: the quadrotor (4 x 4, u = Omega^2 in [0, 52900]), the ROV LUMA
(3 x 4, thrusts in [-10, 16] N) and a random 6 x 12 problem (bounds +-1).
Each runs a smooth stream of demands of which about half are unattainable
(checked with the direct-allocation scale: ``a < 1``).  References, in the
same run and on the same demands: a precomputed pseudo-inverse and clip,
scipy's ``lsq_linear`` (BVLS) on the stacked WLS problem, scipy's ``linprog``
(HiGHS dual simplex) on the l1 and DCA linear programs, and raw OSQP
(``update`` + ``solve``) on the same lifted QP and settings that the ``osqp``
allocator uses.

Usage::

    python scripts/benchmark_allocators.py                 # full run, Markdown to stdout
    python scripts/benchmark_allocators.py --samples 200   # quick run
    python scripts/benchmark_allocators.py --output results/bench
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from scipy.optimize import linprog, lsq_linear

from agents.reporting import write_results
from allocenvs.allocation import ALLOCATORS, DCA, make_allocator
from allocenvs.plants import quadrotor, rov


@dataclass
class Case:
    name: str
    B: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    options: dict[str, dict[str, Any]] = field(default_factory=dict)


def cases() -> list[Case]:
    qp = quadrotor.QuadrotorParams()
    q_hi = qp.u_max
    wu_q = 1.0 / q_hi  # SPEC I-33: normalised actuators so the QP is well posed
    rp = rov.ROVParams()
    rng = np.random.default_rng(2019)
    B12 = rng.normal(size=(6, 12))
    return [
        Case(
            "quadrotor",
            quadrotor.effectiveness(qp),
            qp.u_min,
            q_hi,
            {"wls": {"Wu": wu_q}, "pdip": {"Wu": wu_q, "gamma": 1e6}, "osqp": {"Wu": wu_q}},
        ),
        Case(
            "rov",
            rov.effectiveness(rp),
            rp.u_min,
            rp.u_max,
            # Table 4.9 / eq. 4.9: gamma = 1e3, Wv = diag(10, 10, 25) for WLS
            {
                "wls": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
                "pdip": {"gamma": 1e3},
                "osqp": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
            },
        ),
        Case("6x12", B12, -np.ones(12), np.ones(12), {"sla": {"agent_dim": 6}}),
    ]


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
        out = 0
        for nu in nus:
            dca(nu)
            out += dca.scale < 1.0
        return nus, out / len(nus)

    lo, hi = 0.01, 4.0
    for _ in range(14):  # bisection on the amplitude for a 50 % unattainable stream
        mid = 0.5 * (lo + hi)
        _, frac = stream(mid)
        lo, hi = (mid, hi) if frac < 0.5 else (lo, mid)
    return stream(0.5 * (lo + hi))


def median_us(fn: Callable[[np.ndarray], Any], demands: np.ndarray, warm: int = 20) -> float:
    for nu in demands[:warm]:
        fn(nu)
    times = np.empty(len(demands))
    clock = time.perf_counter_ns
    for k, nu in enumerate(demands):
        t0 = clock()
        fn(nu)
        times[k] = clock() - t0
    return float(np.median(times)) / 1e3


def references(case: Case) -> dict[str, Callable[[np.ndarray], Any]]:
    B, lo, hi = case.B, case.u_min, case.u_max
    n, m = B.shape
    P = np.linalg.pinv(B)

    def pinv_clip(nu: np.ndarray) -> np.ndarray:
        return np.clip(P @ nu, lo, hi)

    wls = case.options.get("wls", {})
    gamma = float(wls.get("gamma", 1e6))
    Wv = np.diag(np.broadcast_to(np.asarray(wls.get("Wv", 1.0), dtype=float), (n,)))
    Wu = np.diag(np.broadcast_to(np.asarray(wls.get("Wu", 1.0), dtype=float), (m,)))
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

    # raw OSQP on the lifted QP the osqp allocator builds, same settings
    o = case.options.get("osqp", {})
    g_o = float(o.get("gamma", 1e6))
    Wv_o = np.diag(np.broadcast_to(np.asarray(o.get("Wv", 1.0), dtype=float), (n,)))
    Wu_o = np.diag(np.broadcast_to(np.asarray(o.get("Wu", 1.0), dtype=float), (m,)))
    s = np.maximum(np.abs(lo), np.abs(hi))
    WuS = Wu_o * s
    Pq = sp.triu(sp.block_diag([2 * WuS.T @ WuS, 2 * g_o * sp.identity(n)]), format="csc")
    Aq = sp.csc_matrix(np.block([[Wv_o @ B * s, -np.eye(n)], [np.eye(m), np.zeros((m, n))]]))
    solver = osqp.OSQP()
    l_q = np.concatenate([np.zeros(n), lo / s])
    u_q = np.concatenate([np.zeros(n), hi / s])
    solver.setup(
        Pq,
        np.zeros(m + n),
        Aq,
        l_q,
        u_q,
        eps_abs=1e-8,
        eps_rel=1e-8,
        max_iter=20000,
        polishing=False,
        warm_starting=True,
        verbose=False,
    )

    def raw_osqp(nu: np.ndarray) -> Any:
        r = Wv_o @ nu
        l_q[:n] = r
        u_q[:n] = r
        solver.update(l=l_q, u=u_q)
        return solver.solve(raise_error=False)

    return {
        "pinv+clip": pinv_clip,
        "BVLS (lsq_linear)": bvls,
        "linprog HiGHS (l1 LP)": linprog_l1,
        "linprog HiGHS (DCA LP)": linprog_dca,
        "raw OSQP": raw_osqp,
    }


# allocator -> (reference it is measured against, target ratio)
TARGETS = {
    "wls": ("BVLS (lsq_linear)", 0.25),
    "pdip": ("BVLS (lsq_linear)", 0.5),
    "simplex": ("linprog HiGHS (l1 LP)", 0.05),
    "dca": ("linprog HiGHS (DCA LP)", 0.05),
    "osqp": ("raw OSQP", 1.5),
    "none": ("pinv+clip", 3.0),
}


def run(samples: int) -> tuple[list[dict[str, Any]], dict[str, float]]:
    rows: list[dict[str, Any]] = []
    fractions: dict[str, float] = {}
    for case in cases():
        demands, frac = demand_stream(case, samples)
        fractions[case.name] = frac
        ref_times = {name: median_us(fn, demands) for name, fn in references(case).items()}
        for name, us in ref_times.items():
            rows.append(
                {
                    "problem": case.name,
                    "solver": name,
                    "kind": "reference",
                    "median_us": us,
                    "ratio": "",
                    "target": "",
                    "met": "",
                }
            )
        for name in sorted(ALLOCATORS):
            opts = case.options.get(name, {})
            if name == "sla" and case.name != "6x12":
                continue
            alloc = make_allocator(name, case.B, case.u_min, case.u_max, **opts)
            us = median_us(alloc, demands)
            row: dict[str, Any] = {
                "problem": case.name,
                "solver": name,
                "kind": "allocenvs",
                "median_us": us,
                "ratio": "",
                "target": "",
                "met": "",
            }
            if name in TARGETS:
                ref, target = TARGETS[name]
                ratio = us / ref_times[ref]
                row.update(ratio=ratio, target=f"<= {target:g} x {ref}")
                if case.name in ("quadrotor", "rov"):
                    row["met"] = "yes" if ratio <= target else "NO"
            rows.append(row)
        print(f"  {case.name}: done", file=sys.stderr, flush=True)
    return rows, fractions


def markdown(rows: list[dict[str, Any]], fractions: dict[str, float], samples: int) -> str:
    problems = list(dict.fromkeys(r["problem"] for r in rows))
    solvers = list(dict.fromkeys(r["solver"] for r in rows))
    lookup = {(r["problem"], r["solver"]): r for r in rows}
    head = "| solver | " + " | ".join(f"{p} µs (ratio)" for p in problems) + " | target |"
    lines = [
        f"Median µs per solve over {samples} smooth demands per problem "
        + "(unattainable: "
        + ", ".join(f"{p} {100 * f:.0f} %" for p, f in fractions.items())
        + "). Ratio = allocenvs / its reference in the same run; targets apply to the "
        "quadrotor and ROV.",
        "",
        head,
        "|" + "---|" * (len(problems) + 2),
    ]
    for s in solvers:
        cells = []
        target = ""
        for p in problems:
            r = lookup.get((p, s))
            if r is None:
                cells.append("—")
                continue
            cell = f"{r['median_us']:.1f}"
            if r["ratio"] != "":
                cell += f" ({r['ratio']:.3f}{' ✗' if r['met'] == 'NO' else ''})"
                target = r["target"]
            cells.append(cell)
        lines.append(f"| {s} | " + " | ".join(cells) + f" | {target} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000, help="demands per problem")
    parser.add_argument(
        "--output", type=Path, default=None, help="write OUTPUT.csv and OUTPUT.md as well"
    )
    args = parser.parse_args(argv)
    if args.samples < 50:
        parser.error("--samples must be at least 50")
    rows, fractions = run(args.samples)
    table = markdown(rows, fractions, args.samples)
    print(table)
    if args.output is not None:
        write_results(rows, table, args.output)
    missed = [r for r in rows if r["met"] == "NO"]
    for r in missed:
        print(
            f"target missed: {r['solver']} on {r['problem']}: {r['ratio']:.3f} ({r['target']})",
            file=sys.stderr,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
