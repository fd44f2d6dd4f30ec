"""The classical controllers over robot x allocator x trajectory, scored by the one runner.

:func:`classical_grid` is ``scripts/evaluate_classical.py``: every ``env_id x
allocator x trajectory`` with the robot's controller
(:func:`allocenvs.agents.classical.controller_for`), each episode run and scored by
:func:`allocenvs.agents.episode.run_episode`, one row per run: the task's columns
(``env_id``, ``preset``, ``allocator``, ``trajectory``) then
:data:`allocenvs.agents.episode.SCORE_COLUMNS`.  The reproduction grid
(:mod:`allocenvs.agents.reproduce`) is the same runner with the dissertation's grid, its
open questions and logs.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from .episode import Task, run_episode

__all__ = ["TASK_COLUMNS", "classical_grid"]

#: the columns before the scores in a row of :func:`classical_grid`
TASK_COLUMNS: tuple[str, ...] = ("env_id", "preset", "allocator", "trajectory")


def classical_grid(
    env_ids: Sequence[str],
    allocators: Sequence[str],
    trajectories: Iterable[int | str] = (1, 2, 3),
    preset: str = "default",
    env_kwargs: dict[str, dict[str, Any]] | None = None,
    seed: int = 0,
    progress: Callable[[dict[str, Any]], None] | None = None,
    max_steps: int | None = None,
    show_progress: bool = False,
) -> list[dict[str, Any]]:
    """Every ``env_id x allocator x trajectory`` with the robot's classical controller.

    The env is made with ``preset`` (the thesis preset feeds the raw demand and
    lets diverged runs finish, as the dissertation's tables do) and
    ``env_kwargs[env_id]``; ``max_steps`` cuts every run short; ``progress`` is
    called with each row as it is made.
    """
    from .classical import controller_for
    from .tabular import progress as bar

    trajs = list(trajectories)
    rows: list[dict[str, Any]] = []
    cases = [(e, a) for e in env_ids for a in allocators]
    for env_id, allocator in bar(cases, desc="runs") if show_progress else cases:
        for traj in trajs:
            task = Task(env_id, allocator, traj, (env_kwargs or {}).get(env_id, {}), preset)
            env = task.make_env()
            score = run_episode(controller_for(env), env, seed=seed,
                                options=task.reset_options(), max_steps=max_steps)  # fmt: skip
            env.close()
            row = {"env_id": env_id, "preset": preset, "allocator": allocator,
                   "trajectory": traj, **score.row()}  # fmt: skip
            rows.append(row)
            if progress is not None:
                progress(row)
    return rows
