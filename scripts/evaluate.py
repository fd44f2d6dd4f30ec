"""Score a classical controller or a trained policy on a thesis trajectory: one row per episode.

Writes ``OUT/eval.csv`` (columns ``agent, allocator, trajectory, return,
tracking_rmse, vce_mean, vce_max, de_mean, saturation_rate, diverged``, then
more) and ``OUT/eval.md`` (the mean over the episodes) and prints the summary.
A policy is scored on the env it was trained on (its wrappers, its frozen
VecNormalize statistics, its control period), a classical controller on the
physical env; ``--same-task-as MODEL`` scores the controller at the policy's
control period, so both meet the same task.

Usage::

    python scripts/evaluate.py --env Quadrotor-Alloc-v0 --allocator wls --agent classical \\
        --trajectory 1 --out results/eval_q
    python scripts/evaluate.py --env Quadrotor-Alloc-v0 --allocator wls \\
        --agent runs/q/model.zip --episodes 1 --trajectory 2 --out results/eval_q_ppo
    python scripts/evaluate.py --env Quadrotor-Alloc-v0 --allocator wls --agent classical \\
        --same-task-as runs/q/model.zip --trajectory 2 --out results/eval_q_classical
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agents.reporting import write_results
from agents.rl.config import parse_env_kwargs
from agents.rl.envs import ALLOCATOR_CHOICES
from agents.rl.evaluation import PolicyAgent, Task, evaluate, load_agent, summary_table
from allocenvs.envs import ENV_IDS


def _trajectory(text: str) -> int | str:
    return int(text) if text in ("1", "2", "3") else text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, choices=sorted(ENV_IDS))
    parser.add_argument(
        "--allocator",
        default=None,
        choices=ALLOCATOR_CHOICES,
        help="allocator in the action path (default: a policy's own)",
    )
    parser.add_argument("--agent", required=True, help="'classical' or PATH/model.zip")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument(
        "--trajectory",
        type=_trajectory,
        default=1,
        choices=[1, 2, 3, "random"],
        help="1, 2, 3 (the thesis) or random",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the first reset")
    parser.add_argument(
        "--env-kwargs",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="robot arguments, e.g. control_dt:0.01 physics_dt:0.001",
    )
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
        agent = load_agent(args.agent)
        kwargs: dict[str, object] = {}
        if isinstance(agent, PolicyAgent):
            if agent.config.env_id != args.env:
                raise ValueError(
                    f"--env {args.env} but {args.agent} was trained on {agent.config.env_id}"
                )
            kwargs.update(agent.default_task().env_kwargs)
        if args.same_task_as is not None:
            other = load_agent(str(args.same_task_as))
            if not isinstance(other, PolicyAgent):
                raise ValueError("--same-task-as takes a model.zip")
            kwargs.update(other.default_task().env_kwargs)
        kwargs.update(parse_env_kwargs(args.env_kwargs))
        allocator = args.allocator
        if allocator is None:
            if not isinstance(agent, PolicyAgent):
                raise ValueError("--allocator is required for a classical controller")
            allocator = agent.config.allocator
        task = Task(args.env, allocator, args.trajectory, kwargs)
        rows = evaluate(agent, task, episodes=args.episodes, seed=args.seed)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    table = summary_table(rows)
    print(table)
    write_results(rows, table, args.out / "eval")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
