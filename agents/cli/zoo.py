"""Run an RL Zoo command with the allocenvs ids registered (for those without --gym-packages).

``rl_zoo3.record_video`` (and ``record_training``) take no ``--gym-packages``
and look the id up in Gymnasium's registry before anything imports
allocenvs: ``KeyError: 'Quadrotor-Alloc-v0'``.  This runs the zoo module
after ``import allocenvs``, with the rest of the command line unchanged.

Usage (``python scripts/zoo.py`` in a clone takes the same options)::

    allocenvs zoo record_video --algo ppo --env Quadrotor-Alloc-v0 -f logs \\
        --exp-id 1 -n 500 -o videos
    allocenvs zoo train --algo ppo --env ROV-Alloc-v0 -conf "$HP/ppo.yml" --num-threads 1

where ``HP`` is the shipped hyperparameter folder,
:data:`allocenvs.agents.rl.config.HYPERPARAMS_DIR` (``agents/rl/hyperparams`` in a
clone).  ``--num-threads 1`` is RL Zoo's option for torch's threads, which it
leaves at torch's default otherwise (``scripts/train.py`` trains on one, several
times faster on a small CPU).

Before ``train`` with a YAML ``-conf`` file, the wrapper reads the entry as RL
Zoo will (``-n`` and ``-params`` over it) and says on stderr what a user would
not see: that SB3 rounds the run up to whole rollouts, that a SAC or TD3 run no
longer than ``learning_starts`` trains nothing
(:func:`allocenvs.agents.rl.config.timesteps_notes`), and that
``--num-threads`` was not given.
"""

from __future__ import annotations

import argparse
import runpy
import sys

import allocenvs  # noqa: F401  (registers the ids)


def train_notes(args: list[str]) -> list[str]:
    """What ``rl_zoo3.train ARGS`` will do that its output does not say (sentences).

    Read from the options RL Zoo reads (``--algo``, ``--env``, ``-n``,
    ``-conf``, ``-params``, ``--num-threads``); nothing where the entry cannot be
    read here (no YAML ``-conf``, an id of another package): RL Zoo reports its
    own errors.
    """
    from allocenvs.agents.rl.config import (
        ALGOS,
        load_hyperparams,
        parse_env_kwargs,
        timesteps_notes,
    )

    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-n", "--n-timesteps", type=int, default=-1)
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("-params", "--hyperparams", nargs="+", default=None)
    parser.add_argument("--num-threads", type=int, default=-1)
    try:
        known, _ = parser.parse_known_args(args)
    except SystemExit:  # a malformed option: RL Zoo's own parser says what
        return []
    notes = []
    if known.num_threads == -1:
        notes.append(
            "note: RL Zoo leaves torch at its default thread count; scripts/train.py "
            "trains on one, several times faster on a small CPU: add --num-threads 1"
        )
    conf = known.conf_file
    if known.algo not in ALGOS or conf is None or not str(conf).endswith((".yml", ".yaml")):
        return notes
    try:
        hp = load_hyperparams(known.algo, known.env, conf)
        hp.update(parse_env_kwargs(known.hyperparams, "-params"))
        steps = known.n_timesteps if known.n_timesteps > 0 else int(float(hp["n_timesteps"]))
        return notes + timesteps_notes(known.algo, hp, steps)
    except (ValueError, TypeError, KeyError, OSError):
        return notes


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args or args[0].startswith("-"):
        print(f"usage: {prog or 'python scripts/zoo.py'} MODULE [ARGS...]  (MODULE: train, "
              "enjoy, record_video, record_training, ...)", file=sys.stderr)  # fmt: skip
        return 2
    if args[0] == "train":
        for note in train_notes(args[1:]):
            print(note, file=sys.stderr)
    module = f"rl_zoo3.{args[0]}"
    sys.argv = [module, *args[1:]]
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0
