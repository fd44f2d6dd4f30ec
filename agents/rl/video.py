"""Videos of an agent on a task, drawn by the envs' own renderer."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..episode import Task, robot_env, run_episode
from .evaluation import Agent

__all__ = ["record_episode", "write_video"]


def record_episode(
    agent: Agent, task: Task, seed: int = 0, seconds: float | None = None
) -> tuple[list[NDArray[np.uint8]], float]:
    """The frames of one episode (``render_mode="rgb_array_list"``) and their rate, 1/s.

    The env draws a frame every ``1/render_fps`` s of simulated time and at most
    one per control step, so the rate is ``min(render_fps, 1/control_dt)``: the
    video plays in real time.

    The env is the one the evaluation builds for ``agent`` (a policy's own
    wrappers and statistics, or the physical env of a classical controller);
    ``seconds`` stops the episode early (simulated time).
    """
    if seconds is not None and not seconds > 0:
        raise ValueError(f"seconds must be positive, got {seconds!r}")
    video_task = Task(
        task.env_id,
        task.allocator,
        task.trajectory,
        {**task.env_kwargs, "render_mode": "rgb_array_list"},
        task.preset,
        task.faults,
        task.faults_known,
    )
    env, policy = agent.make_env(video_task, seed)
    base = robot_env(env)
    # a frame at each 1/render_fps s of simulated time, but at most one per control step
    fps = min(float(base.metadata["render_fps"]), 1.0 / base.control_dt)
    frames: list[NDArray[np.uint8]] = []

    def grab(k: int, robot: Any) -> None:
        frames.extend(robot.render())  # the frames drawn since the last call (reset's first)

    steps = None if seconds is None else max(1, math.ceil(seconds / base.control_dt - 1e-9))
    try:
        run_episode(policy, env, seed=seed, options=video_task.reset_options(), on_step=grab,
                    max_steps=steps)  # fmt: skip
    finally:
        env.close()
    return frames, fps


def write_video(frames: list[NDArray[np.uint8]], path: Path, fps: float) -> Path:
    """Write ``frames`` to ``path`` (.mp4 with imageio-ffmpeg, .gif with Pillow); the path written.

    Without imageio-ffmpeg an .mp4 falls back to a .gif beside it.
    """
    if not frames:
        raise ValueError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".mp4":
        try:
            import imageio.v2 as imageio
            import imageio_ffmpeg  # noqa: F401  (the writer imageio needs for mp4)
        except ImportError:
            path = path.with_suffix(".gif")
            print(
                "imageio-ffmpeg is not installed (pip install imageio imageio-ffmpeg): "
                f"writing {path} instead"
            )
        else:
            # macro_block_size=1: frames of any size, not only multiples of 16
            imageio.mimwrite(path, list(frames), fps=fps, macro_block_size=1)
            return path
    if path.suffix != ".gif":
        raise ValueError(f"video path must end in .mp4 or .gif, got {path}")
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=round(1000.0 / fps), loop=0
    )
    return path
