"""Run an RL Zoo command with the allocenvs ids registered (for those without --gym-packages).

``rl_zoo3.record_video`` (and ``record_training``) take no ``--gym-packages``
and look the id up in Gymnasium's registry before anything imports
allocenvs: ``KeyError: 'Quadrotor-Alloc-v0'``.  This runs the zoo module
after ``import allocenvs``, with the rest of the command line unchanged.

Usage (``python scripts/zoo.py`` in a clone takes the same options)::

    allocenvs zoo record_video --algo ppo --env Quadrotor-Alloc-v0 -f logs \\
        --exp-id 1 -n 500 -o videos
    allocenvs zoo train --algo ppo --env ROV-Alloc-v0 -conf "$HP/ppo.yml"

where ``HP`` is the shipped hyperparameter folder,
:data:`allocenvs.agents.rl.config.HYPERPARAMS_DIR` (``agents/rl/hyperparams`` in a
clone).
"""

from __future__ import annotations

import runpy
import sys

import allocenvs  # noqa: F401  (registers the ids)


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0].startswith("-"):
        print(f"usage: {prog or 'python scripts/zoo.py'} MODULE [ARGS...]  (MODULE: train, "
              "enjoy, record_video, record_training, ...)", file=sys.stderr)  # fmt: skip
        return 2
    module = f"rl_zoo3.{args[0]}"
    sys.argv = [module, *args[1:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0
