"""Record a video of a classical controller or a trained policy on a task (our renderer).

The env renders with ``render_mode="rgb_array_list"``: one frame per
``1/render_fps`` s of *simulated* time whatever the control period, so the
video plays in real time.  ``.mp4`` is written with imageio-ffmpeg
(``pip install imageio imageio-ffmpeg``, in the ``rl`` extra); ``.gif`` with
Pillow; without imageio-ffmpeg an ``.mp4`` request falls back to a GIF.

Usage::

    python scripts/record.py --env Quadrotor-Alloc-v0 --allocator wls --agent classical \\
        --trajectory 1 --out results/videos/quadrotor_classical.mp4
    python scripts/record.py --env Quadrotor-Alloc-v0 --agent runs/q/model.zip --trajectory 2 \\
        --seconds 5 --out results/videos/quadrotor_ppo.mp4
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from agents.rl.config import parse_env_kwargs
from agents.rl.envs import ALLOCATOR_CHOICES
from agents.rl.evaluation import PolicyAgent, Task, load_agent
from agents.rl.video import record_episode, write_video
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
    parser.add_argument("--trajectory", type=_trajectory, default=1, choices=[1, 2, 3, "random"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="stop after this much simulated time (default: the episode)",
    )
    parser.add_argument("--env-kwargs", nargs="+", default=None, metavar="KEY:VALUE")
    parser.add_argument("--out", type=Path, required=True, help="video file, .mp4 or .gif")
    args = parser.parse_args(argv)
    if args.out.suffix not in (".mp4", ".gif"):
        parser.error(f"--out must end in .mp4 or .gif, got {args.out}")
    try:
        agent = load_agent(args.agent)
        kwargs: dict[str, object] = {}
        allocator = args.allocator
        if isinstance(agent, PolicyAgent):
            kwargs.update(agent.default_task().env_kwargs)
            allocator = allocator or agent.config.allocator
        if allocator is None:
            raise ValueError("--allocator is required for a classical controller")
        kwargs.update(parse_env_kwargs(args.env_kwargs))
        task = Task(args.env, allocator, args.trajectory, kwargs)
        frames, fps = record_episode(agent, task, seed=args.seed, seconds=args.seconds)
        written = write_video(frames, args.out, fps)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{written}: {len(frames)} frames at {fps:g} fps")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
