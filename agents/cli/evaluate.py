"""Score a classical controller or a trained policy on a thesis trajectory: one row per episode.

Writes ``OUT/eval.csv`` (columns ``agent, allocator, trajectory, return,
tracking_rmse, vce_mean, vce_max, de_mean, saturation_rate, diverged``, then
more) and ``OUT/eval.md`` (the mean over the episodes) and prints the summary.
A policy is scored on the env it was trained on (its wrappers, its frozen
VecNormalize statistics, its control period), a classical controller on the
physical env; ``--same-task-as MODEL`` scores the controller at the policy's
control period, so both meet the same task.

Usage (``python scripts/evaluate.py`` in a clone takes the same options)::

    allocenvs evaluate --env Quadrotor-Alloc-v0 --allocator wls --agent classical \\
        --trajectory 1 --out results/eval_q
    allocenvs evaluate --env Quadrotor-Alloc-v0 --allocator wls \\
        --agent runs/q/model.zip --episodes 1 --trajectory 2 --out results/eval_q_ppo
    allocenvs evaluate --env Quadrotor-Alloc-v0 --allocator wls --agent classical \\
        --same-task-as runs/q/model.zip --trajectory 2 --out results/eval_q_classical
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from allocenvs.agents.rl.cli import add_task_arguments, task_from_args
from allocenvs.agents.rl.evaluation import episode_means_table, evaluate
from allocenvs.agents.tabular import write_results


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    add_task_arguments(parser)
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument(
        "--same-task-as",
        type=Path,
        default=None,
        metavar="MODEL",
        help="the robot arguments (control period) a policy was trained with",
    )
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        agent, task = task_from_args(args, args.same_task_as)
        rows = evaluate(agent, task, episodes=args.episodes, seed=args.seed)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    table = episode_means_table(rows)
    print(table)
    write_results(rows, table, args.out / "eval")
    return 0
