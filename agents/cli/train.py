"""Train SB3 policies on allocenvs tasks, through an allocator or on the raw plant.

One run writes ``OUT/model.zip``, ``OUT/config.yaml`` (everything needed to
run it again: ``--config OUT/config.yaml``), ``OUT/vecnormalize.pkl`` when the
hyperparameters normalise, TensorBoard logs and ``progress.csv`` in
``OUT/tb/`` and the Monitor files (learning curves) in ``OUT/monitor/``.
Several seeds, allocators or envs make a sweep: each run goes to
``OUT/<Robot>_<allocator>_<algo>_s<seed>/``, through local processes
(``--workers``) or Ray (``--ray``), and ``OUT/train.csv`` lists them.

Usage (``python scripts/train.py`` in a clone takes the same options)::

    allocenvs train --env Quadrotor-Alloc-v0 --allocator wls --seed 0 --out runs/q
    allocenvs train --env ROV-Alloc-v0 --allocator raw none wls --seed 0 1 2 \\
        --out runs/rov --workers 2
    allocenvs train --config runs/q/config.yaml --out runs/q_again

``--vectorized`` picks the vectorised env (default ``auto``: the native vector
env, all robots in one compiled step, where the robot and allocator have one;
``dummy``: SB3's ``DummyVecEnv`` over one env stack per env, the same episodes).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from allocenvs.agents.episode import ENV_ID_HELP, env_id_arg
from allocenvs.agents.executor import add_executor_arguments
from allocenvs.agents.rl.config import ALGOS, RunConfig, parse_env_kwargs, timesteps_notes
from allocenvs.agents.rl.envs import ALLOCATOR_CHOICES
from allocenvs.agents.rl.training import VECTORIZED, train_sweep
from allocenvs.agents.tabular import markdown_table, write_results
from allocenvs.envs import ENV_IDS


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog=prog,
        description=__doc__.splitlines()[0],
        usage="%(prog)s (--env ENV [ENV ...] --allocator ALLOC [ALLOC ...] | --config FILE) "
        "--out OUT [options]",
    )
    # required, but not with --config, which argparse's required=True cannot say: a group
    # of their own in --help, the usage line above, and parser.error below
    run = parser.add_argument_group("required (unless --config)")
    run.add_argument(
        "--env",
        nargs="+",
        action="extend",
        type=env_id_arg,
        choices=sorted(ENV_IDS),
        metavar="ENV",
        help=f"{ENV_ID_HELP} (several: a sweep)",
    )
    run.add_argument(
        "--allocator",
        nargs="+",
        action="extend",
        choices=ALLOCATOR_CHOICES,
        metavar="ALLOC",
        help=f"allocator(s) in the action path: {', '.join(ALLOCATOR_CHOICES)}; "
        "raw: the actuators directly",
    )
    parser.add_argument("--algo", default="ppo", choices=ALGOS)
    parser.add_argument(
        "--timesteps",
        type=int,
        default=None,
        help="env steps per run (default: the hyperparameters' n_timesteps)",
    )
    parser.add_argument("--seed", nargs="+", action="extend", type=int, help="seed(s), default 0")
    parser.add_argument("--out", type=Path, required=True, help="output folder (required)")
    parser.add_argument(
        "--hyperparams",
        type=Path,
        default=None,
        help="an RL Zoo hyperparameter file (default: the installed hyperparams/ALGO.yml)",
    )
    parser.add_argument(
        "--env-kwargs",
        nargs="+",
        default=None,
        metavar="KEY:VALUE",
        help="more gym.make arguments, e.g. control_dt:0.005",
    )
    parser.add_argument(
        "--config",
        type=Path,
        default=None,
        metavar="FILE",
        help="run a saved config.yaml again (the other run options are ignored)",
    )
    parser.add_argument(
        "--vectorized",
        default="auto",
        choices=VECTORIZED,
        help="auto: the native vector env where the robot and allocator have one "
        "(allocenvs.envs.vector.native_support), else DummyVecEnv; native: that or an "
        "error; dummy: always DummyVecEnv (the same episodes, slower)",
    )
    add_executor_arguments(parser)  # a sweep's
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    try:
        if args.config is not None:
            configs = [RunConfig.load(args.config)]
            if args.timesteps is not None:
                configs[0].n_timesteps = args.timesteps
        else:
            if not args.env or not args.allocator:
                parser.error("--env and --allocator are required (or --config)")
            env_kwargs = parse_env_kwargs(args.env_kwargs)
            configs = [
                RunConfig(
                    env_id=env,
                    allocator=alloc,
                    algo=args.algo,
                    seed=seed,
                    n_timesteps=args.timesteps,
                    env_kwargs=env_kwargs,
                    hyperparams_file=str(args.hyperparams or ""),
                )
                for env in args.env
                for alloc in args.allocator
                for seed in (args.seed or [0])
            ]
        for note in dict.fromkeys(  # once per distinct note, not once per seed
            note for c in configs for note in timesteps_notes(c.algo, c.hyperparams, c.timesteps)
        ):
            print(note, file=sys.stderr)
        results = train_sweep(
            configs,
            args.out,
            workers=args.workers,
            ray=args.ray,
            progress_bar=not args.no_progress,
            vectorized=args.vectorized,
        )
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    rows = [r.row() for r in results]
    table = markdown_table(rows, list(rows[0]))
    print(table)
    write_results(rows, table, args.out / "train")
    return 0
