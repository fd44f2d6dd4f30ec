"""The RL results: is allocation in the action path worth it for PPO?  (docs/rl_results.md)

Stages, each resumable (finished runs are kept), into ``--out`` (default
``results/rl``):

* ``screen``: the "best other allocator" per robot: each candidate
  (dca, simplex, sequential) trained once, seed 100, half the budget; the best
  final return on the random training tasks wins (``screen.csv``, ``best_other.json``);
* ``train``: per robot, PPO through ``raw``, ``none``, ``wls``, the screened
  allocator (the arms: ``sla``) with seeds 0, 1, 2 and the shipped settings
  (``runs/<Robot>_<allocator>_ppo_s<seed>/``);
* ``evaluate``: every run on trajectories 1-3, and the classical controller
  through the same allocators at the RL control period and at its own
  (``eval.csv``);
* ``report``: ``rl_results.md`` (tables) and ``curves_<Robot>.png``;
* ``all``: the four in turn;
* ``speed``: PPO's training steps/s per robot: SB3's default PPO and the
  shipped settings on the ``DummyVecEnv`` stack, the shipped settings on the
  native vector env (``speed.csv``; ``--speed-steps``, ``--speed-runs``,
  ``--speed-repeats``; not part of ``all``).

Usage (``python scripts/rl_results.py`` in a clone takes the same options)::

    allocenvs rl-results all --workers 2
    allocenvs rl-results train --envs Quadrotor-Alloc-v0 --workers 2
    allocenvs rl-results report
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from allocenvs.agents.episode import ENV_ID_HELP, env_id_arg
from allocenvs.agents.executor import add_executor_arguments
from allocenvs.agents.rl import pipeline
from allocenvs.agents.rl.results_report import write_rl_results_report
from allocenvs.agents.rl.speed import SPEED_RUNS, ppo_speed
from allocenvs.agents.tabular import markdown_table, write_results
from allocenvs.envs import ENV_IDS

STAGES = ("screen", "train", "evaluate", "report", "all", "speed")


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    parser.add_argument("stage", choices=STAGES)
    parser.add_argument("--out", type=Path, default=Path("results/rl"))
    parser.add_argument(
        "--envs",
        nargs="+",
        type=env_id_arg,
        choices=sorted(ENV_IDS),
        default=list(pipeline.GRID),
        help=ENV_ID_HELP,
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    add_executor_arguments(parser)
    parser.add_argument(
        "--random-episodes",
        type=int,
        default=10,
        help="random tasks the classical controller is scored on (the curves' line)",
    )
    parser.add_argument(
        "--hyperparams",
        type=Path,
        default=None,
        help="a PPO file in RL Zoo's format (default: the shipped one)",
    )
    parser.add_argument(
        "--speed-steps", type=int, default=16384, help="speed: env steps per run (16384)"
    )
    parser.add_argument(
        "--speed-runs",
        nargs="+",
        choices=list(SPEED_RUNS),
        default=list(SPEED_RUNS),
        help="speed: the runs per robot (default: all three)",
    )
    parser.add_argument(
        "--speed-repeats",
        type=int,
        default=1,
        help="speed: run the list this many times, interleaved, and keep each run's best",
    )
    args = parser.parse_args(argv)
    stages = ("screen", "train", "evaluate", "report") if args.stage == "all" else (args.stage,)
    par = {"workers": args.workers, "ray": args.ray, "hyperparams": args.hyperparams}
    try:
        for stage in stages:
            t0 = time.perf_counter()
            if stage == "screen":
                best = pipeline.screen(
                    args.out, envs=[e for e in args.envs if e in pipeline.SCREENED], **par
                )
                print(f"best other allocator: {best}")
            elif stage == "train":
                pipeline.train_grid(args.out, seeds=args.seeds, envs=args.envs, **par)
            elif stage == "evaluate":
                pipeline.evaluate_grid(
                    args.out,
                    envs=args.envs,
                    seeds=args.seeds,
                    random_episodes=args.random_episodes,
                    **par,
                )
            elif stage == "speed":
                rows = ppo_speed(
                    args.envs,
                    args.speed_steps,
                    args.hyperparams,
                    args.speed_runs,
                    args.speed_repeats,
                )
                table = markdown_table(rows, list(rows[0]))
                write_results(rows, table, args.out / "speed")
                print(table)
            else:
                md = write_rl_results_report(
                    args.out, envs=args.envs, seeds=args.seeds, hyperparams=args.hyperparams
                )
                print(md)
            print(f"{stage}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    except (ValueError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0
