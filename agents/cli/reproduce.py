"""Regenerate the dissertation's chapters 4 and 5: every table beside ours, its figures, its claims,
the open questions answered.  The project's main job.

Usage (``python scripts/reproduce.py`` in a clone takes the same options)::

    allocenvs reproduce                          # everything, into results/
    allocenvs reproduce --quick --out /tmp/q     # short horizons (CI)
    allocenvs reproduce --robots ROV-Alloc-v0 --allocators wls dca --trajectories 1
    allocenvs reproduce --workers 2              # local processes (default: all cores)
    allocenvs reproduce --ray local              # or --ray auto / ray://host:10001
    allocenvs reproduce --fresh                  # all runs again (default: a call into a
                                                 # folder a killed call left resumes it)
    python scripts/reproduce.py --publish .      # a full run, then its rows kept in the clone
                                                 # and the README's summary regenerated
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from allocenvs.agents.executor import TasksFailed, add_executor_arguments, make_executor
from allocenvs.agents.reproduce import GRID_ALLOCATORS, PRESETS, ROBOTS, reproduce
from allocenvs.agents.runs import robot_name
from allocenvs.agents.tabular import atomic_write_text
from allocenvs.allocation import ALLOCATOR_ALIASES


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    short = {robot_name(r): r for r in ROBOTS}  # "ROV" for "ROV-Alloc-v0"
    parser.add_argument("--robots", nargs="+", choices=[*ROBOTS, *short], default=list(ROBOTS),
                        help="ids or their short names (ROV, ...)")  # fmt: skip
    names = sorted({a for v in GRID_ALLOCATORS.values() for a in v})
    # the grid names the pseudo-inverse by the dissertation's "none"; its registry name is pinv
    aliases = {canonical: alias for alias, canonical in ALLOCATOR_ALIASES.items()}
    parser.add_argument("--allocators", nargs="+", choices=names + sorted(aliases), default=None,
                        help="only these (default: each robot's list)")  # fmt: skip
    parser.add_argument("--trajectories", nargs="+", type=int, choices=[1, 2, 3], default=[1, 2, 3])
    parser.add_argument("--preset", nargs="+", choices=PRESETS, default=list(PRESETS),
                        dest="presets")  # fmt: skip
    parser.add_argument("--quick", action="store_true", help="short horizons (CI)")
    add_executor_arguments(parser, workers=None)
    parser.add_argument("--no-questions", action="store_true", help="the grid only")
    parser.add_argument("--no-figures", action="store_true", help="no PNG figures")
    parser.add_argument("--fresh", action="store_true",
                        help="run everything again (default: a call into an --out that an "
                        "earlier call left, finished or killed, reuses the runs whose row in "
                        "OUT/rows matches their spec and the code)")  # fmt: skip
    parser.add_argument("--publish", type=Path, default=None, metavar="ROOT",
                        help="after a full run, keep its results.csv in "
                        "ROOT/docs/data/reproduction and regenerate the summary in "
                        "ROOT/README.md and ROOT/docs/reproduction.md from it "
                        "(ROOT: a clone)")  # fmt: skip
    args = parser.parse_args(argv)
    if args.publish is not None and (args.quick or args.no_questions or args.no_figures):
        parser.error("--publish needs the full run: not with --quick, --no-questions, --no-figures")
    args.robots = [short.get(r, r) for r in args.robots]
    if args.allocators is not None:
        args.allocators = [aliases.get(a, a) for a in args.allocators]
    t0 = time.perf_counter()
    executor = make_executor(args.workers, args.ray)
    try:
        timings = reproduce(args.out, args.robots, args.allocators, args.trajectories,
                            args.presets, quick=args.quick, executor=executor,
                            questions=not args.no_questions, figures=not args.no_figures,
                            fresh=args.fresh)  # fmt: skip
    except TasksFailed as exc:
        print(f"reproduce: {exc}", file=sys.stderr)
        for failure in exc.failures:  # the tracebacks, after the summary
            print(f"--- {failure}\n{failure.traceback}", file=sys.stderr)
        print(f"reproduce: {len(exc.failures)} runs failed (listed above); the others are kept "
              f"in {args.out / 'rows'}: run the same command again to retry only the failed "
              "ones", file=sys.stderr)  # fmt: skip
        return 1
    finally:
        executor.close()
    timings["total_s"] = time.perf_counter() - t0
    atomic_write_text(args.out / "timings.json", json.dumps(timings, indent=2))
    print(f"wrote {args.out / 'report.md'} and {args.out / 'results.csv'}: "
          + json.dumps({k: round(v, 1) if isinstance(v, float) else v
                        for k, v in timings.items()}), file=sys.stderr)  # fmt: skip
    if args.publish is not None:
        from allocenvs.agents.fidelity import publish

        for path in publish(args.out / "results.csv", args.publish):
            print(f"published {path}", file=sys.stderr)
    return 0
