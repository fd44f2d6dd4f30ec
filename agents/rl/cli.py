"""Command-line pieces shared by ``allocenvs evaluate`` and ``allocenvs record``.

Both take an agent (``classical`` or a ``model.zip``) and a task described the
same way; :func:`add_task_arguments` declares those options and
:func:`task_from_args` turns them into the agent and its :class:`Task`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from allocenvs.envs import ENV_IDS

from ..episode import ENV_ID_HELP, Task, env_id_arg
from .config import parse_env_kwargs
from .envs import ALLOCATOR_CHOICES
from .evaluation import Agent, PolicyAgent, load_agent

__all__ = ["add_task_arguments", "task_from_args"]


def _trajectory(text: str) -> int | str:
    return int(text) if text in ("1", "2", "3") else text


def add_task_arguments(parser: argparse.ArgumentParser) -> None:
    """``--env --allocator --agent --trajectory --seed --env-kwargs``."""
    parser.add_argument(
        "--env", required=True, type=env_id_arg, choices=sorted(ENV_IDS), help=ENV_ID_HELP
    )
    parser.add_argument(
        "--allocator",
        default=None,
        choices=ALLOCATOR_CHOICES,
        help="allocator in the action path (default: a policy's own)",
    )
    parser.add_argument("--agent", required=True, help="'classical' or PATH/model.zip")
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


def task_from_args(
    args: argparse.Namespace, same_task_as: Path | None = None
) -> tuple[Agent, Task]:
    """The agent and the task of the options; a ``ValueError`` for what does not fit.

    A policy brings the robot arguments it was trained with (its control
    period) and its allocator; ``same_task_as`` (a ``model.zip``) gives a
    policy's robot arguments to another agent; ``--env-kwargs`` wins over both.
    """
    agent = load_agent(args.agent)
    kwargs: dict[str, object] = {}
    if isinstance(agent, PolicyAgent):
        if agent.config.env_id != args.env:
            raise ValueError(
                f"--env {args.env} but {args.agent} was trained on {agent.config.env_id}"
            )
        kwargs.update(agent.default_task().env_kwargs)
    if same_task_as is not None:
        other = load_agent(str(same_task_as))
        if not isinstance(other, PolicyAgent):
            raise ValueError("--same-task-as takes a model.zip")
        kwargs.update(other.default_task().env_kwargs)
    kwargs.update(parse_env_kwargs(args.env_kwargs))
    allocator = args.allocator
    if allocator is None:
        if not isinstance(agent, PolicyAgent):
            raise ValueError("--allocator is required for a classical controller")
        allocator = agent.config.allocator
    return agent, Task(args.env, allocator, args.trajectory, kwargs)
