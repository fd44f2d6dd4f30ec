"""Run the classical controllers over robot x allocator x trajectory and tabulate the scores.

Writes ``OUTPUT.csv`` (one row per run) and ``OUTPUT.md`` (a Markdown table)
and prints the table.  Divergence does not stop a run (as in the
dissertation's tables, which include diverged runs).

Usage::

    python scripts/evaluate_classical.py --env DiffDrive-Alloc-v0 --output results/classical
    python scripts/evaluate_classical.py --allocator wls --allocator dca --trajectory 1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from agents.evaluation import EpisodeResult, evaluate_grid
from agents.reporting import write_results
from allocenvs.allocation import ALLOCATOR_ALIASES, ALLOCATORS
from allocenvs.envs import ENV_IDS

DEFAULT_ALLOCATORS = ["none", "dca", "simplex", "wls", "pdip", "osqp"]


def markdown(rows: list[dict[str, Any]]) -> str:
    cols = ["env_id", "allocator", "trajectory", "vce_max", "vce_mean", "de_max", "de_mean",
            "rmse", "final_error", "saturated_fraction", "steps"]  # fmt: skip
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        cells = [f"{r[c]:.3g}" if isinstance(r[c], float) else str(r[c]) for c in cols]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", action="append", choices=sorted(ENV_IDS), default=None)
    parser.add_argument(
        "--allocator",
        action="append",
        choices=sorted([*ALLOCATORS, *ALLOCATOR_ALIASES]),
        default=None,
    )
    parser.add_argument("--trajectory", action="append", type=int, choices=[1, 2, 3],
                        default=None)  # fmt: skip
    parser.add_argument("--preset", default="default", help="allocator preset (default/thesis)")
    parser.add_argument("--max-steps", type=int, default=None, help="cut every run short")
    parser.add_argument("--output", type=Path, default=None)
    args = parser.parse_args(argv)
    envs = args.env or [e for e in ENV_IDS if e != "CoopManipulators-Alloc-v0"]
    allocators = args.allocator or DEFAULT_ALLOCATORS

    def progress(r: EpisodeResult) -> None:
        print(f"  {r.env_id} {r.allocator} traj {r.trajectory}: rmse {r.rmse:.3g}",
              file=sys.stderr, flush=True)  # fmt: skip

    kw = {e: {"allocator_preset": args.preset} for e in envs}
    results = evaluate_grid(envs, allocators, args.trajectory or [1, 2, 3], env_kwargs=kw,
                            progress=progress, max_steps=args.max_steps)  # fmt: skip
    rows = [r.row() for r in results]
    table = markdown(rows)
    print(table)
    if args.output is not None:
        write_results(rows, table, args.output)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
