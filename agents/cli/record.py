"""Record a video of a classical controller or a trained policy on a task (our renderer).

The env renders with ``render_mode="rgb_array_list"``: one frame per
``1/render_fps`` s of *simulated* time whatever the control period, so the
video plays in real time.  ``.mp4`` is written with imageio-ffmpeg
(``pip install imageio imageio-ffmpeg``, in the ``rl`` extra); ``.gif`` with
Pillow; without imageio-ffmpeg an ``.mp4`` request falls back to a GIF.

Usage (``python scripts/record.py`` in a clone takes the same options)::

    allocenvs record --env Quadrotor-Alloc-v0 --allocator wls --agent classical \\
        --trajectory 1 --out results/videos/quadrotor_classical.mp4
    allocenvs record --env Quadrotor-Alloc-v0 --agent runs/q/model.zip --trajectory 2 \\
        --seconds 5 --out results/videos/quadrotor_ppo.mp4
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from allocenvs.agents.rl.cli import add_task_arguments, task_from_args
from allocenvs.agents.rl.video import record_episode, write_video


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    add_task_arguments(parser)
    parser.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="stop after this much simulated time (default: the episode)",
    )
    parser.add_argument("--out", type=Path, required=True, help="video file, .mp4 or .gif")
    args = parser.parse_args(argv)
    if args.out.suffix not in (".mp4", ".gif"):
        parser.error(f"--out must end in .mp4 or .gif, got {args.out}")
    try:
        agent, task = task_from_args(args)
        frames, fps = record_episode(agent, task, seed=args.seed, seconds=args.seconds)
        written = write_video(frames, args.out, fps)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{written}: {len(frames)} frames at {fps:g} fps")
    return 0
