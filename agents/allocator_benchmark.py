"""The allocator benchmark on the robots' problems, and its two tables.

Problems (:func:`cases`): the quadrotor (4 x 4, u = Omega^2 in [0, 52900]), the
ROV LUMA (3 x 4, thrusts in [-10, 16] N) and a random 6 x 12 problem (bounds
+-1).  :func:`run` measures each with
:func:`allocenvs.allocation.benchmark.run_case` (every allocator beside the
reference solvers; see that module) and :func:`markdown` writes the timing
table (solvers x problems) and the OSQP ratio and cost-error table.
``scripts/benchmark_allocators.py`` is its command line.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from allocenvs.allocation.benchmark import Case, run_case
from allocenvs.plants import quadrotor, rov

from .tabular import markdown_table, progress

__all__ = ["cases", "markdown", "run"]


def cases() -> list[Case]:
    """The quadrotor, the ROV and a random 6 x 12 problem, with the robots' QP weights."""
    qp = quadrotor.QuadrotorParams()
    q_hi = qp.u_max
    wu_q = 1.0 / q_hi  # I-33: normalised actuators so the QP is well posed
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


def run(samples: int) -> tuple[list[dict[str, Any]], dict[str, float]]:
    """Every case measured on ``samples`` demands: the rows and each case's unattainable share."""
    rows: list[dict[str, Any]] = []
    fractions: dict[str, float] = {}
    all_cases = cases()
    for case in progress(all_cases, total=len(all_cases), desc="benchmark"):
        case_rows, fractions[case.name] = run_case(case, samples)
        rows += case_rows
    return rows, fractions


def markdown(rows: list[dict[str, Any]], fractions: dict[str, float], samples: int) -> str:
    """The timing table (solvers x problems) and the OSQP ratio/cost-error table."""
    problems = list(dict.fromkeys(r["problem"] for r in rows))
    timed = [r for r in rows if r["kind"] != "ratio"]
    solvers = list(dict.fromkeys(r["solver"] for r in timed))
    lookup = {(r["problem"], r["solver"]): r for r in rows}
    pivot = []
    for s in solvers:
        cells: dict[str, Any] = {"solver": s, "target": ""}
        for p in problems:
            r = lookup.get((p, s))
            if r is None:
                cells[p] = "—"
                continue
            cell = f"{r['median_us']:.1f}"
            if r["ratio"] != "":
                form = f"{r['form'][0]}, " if r["form"] else ""
                cell += f" ({form}{r['ratio']:.3f}{' ✗' if r['met'] == 'NO' else ''})"
                cells["target"] = r["target"]
            cells[p] = cell
        pivot.append(cells)
    columns = {"solver": "solver", **{p: f"{p} µs (ratio)" for p in problems}, "target": "target"}
    intro = (
        f"Median µs per solve over {samples} smooth demands per problem (unattainable: "
        + ", ".join(f"{p} {100 * f:.0f} %" for p, f in fractions.items())
        + "). Ratio = allocenvs / its reference in the same run; targets apply to the "
        "quadrotor and ROV. An osqp row is measured against raw OSQP on the form it chose "
        "(c = condensed, l = lifted)."
    )
    extra = []
    for s in dict.fromkeys(r["solver"] for r in rows if r["kind"] == "ratio"):
        extra.append({"row": s, **{p: f"{lookup[(p, s)]['median_us']:.3f}" if (p, s) in lookup
                                   else "—" for p in problems}})  # fmt: skip
    for s in solvers:
        errs = {p: lookup.get((p, s), {}).get("cost_error", "") for p in problems}
        if any(e != "" for e in errs.values()):
            extra.append({"row": s, **{p: "—" if e == "" else f"cost err {e:.1e}"
                                       for p, e in errs.items()}})  # fmt: skip
    osqp_intro = (
        "OSQP: the allocator's time over raw OSQP on each form, and each row's largest relative "
        "cost error against BVLS (on 100 of the demands)."
    )
    second = markdown_table(extra, {"row": "row", **{p: p for p in problems}})
    return "\n".join([intro, "", markdown_table(pivot, columns), "", osqp_intro, "", second])
