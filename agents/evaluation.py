"""One evaluation for anything with ``predict``, and the robot x allocator x trajectory grid.

:func:`run_episode` drives one episode of an allocenvs env with any policy
that has SB3's ``predict(obs, state, episode_start, deterministic)`` (a
classical controller or a trained model) and scores it with the
dissertation's metrics: VCE and DE (eq. 2.56, 2.57) as maximum and mean over
the samples (SPEC §1.3; the ROV skips its first 9 samples, U-07), and the RMS
of ``info["tracking_error"]``.  :func:`evaluate_grid` loops robot x allocator
x trajectory over the classical controllers and returns one row per run.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["METRIC_SKIP", "EpisodeResult", "evaluate_grid", "run_episode"]

#: samples excluded from VCE/DE per id (SPEC U-07: the ROV drops k < 9)
METRIC_SKIP = {"ROV-Alloc-v0": 9}


@dataclass
class EpisodeResult:
    """Scores of one episode (and, if kept, its per-step traces)."""

    env_id: str
    allocator: str
    trajectory: Any
    steps: int
    vce_max: float
    vce_mean: float
    de_max: float
    de_mean: float
    rmse: float
    final_error: float
    terminated: bool
    truncated: bool
    saturated_fraction: float
    traces: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def row(self) -> dict[str, Any]:
        """The scores as a flat dict (no traces), for CSV/Markdown tables."""
        out = asdict(self)
        out.pop("traces")
        return out


def run_episode(
    policy: Any,
    env: gym.Env[Any, Any],
    *,
    env_id: str = "",
    allocator: str | None = None,
    trajectory: Any = 1,
    seed: int = 0,
    skip: int | None = None,
    keep_traces: bool = False,
    max_steps: int | None = None,
) -> EpisodeResult:
    """Run one episode of ``env`` with ``policy`` and score it.

    ``policy.reset()`` is called first when it exists (classical controllers
    keep integrators); the episode ends at termination, truncation or
    ``max_steps``.
    """
    if hasattr(policy, "reset"):
        policy.reset()
    obs, info = env.reset(seed=seed, options={"trajectory": trajectory})
    skip = METRIC_SKIP.get(env_id, 0) if skip is None else skip
    keys = ("vce", "de", "tracking_error")
    rec: dict[str, list[Any]] = {k: [] for k in keys}
    extra: dict[str, list[Any]] = {"nu_d": [], "nu": [], "u": [], "state": [], "reference": []}
    sat = []
    terminated = truncated = False
    steps = 0
    start = True
    while not (terminated or truncated):
        action, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        for k in keys:
            rec[k].append(float(info[k]))
        sat.append(bool(np.any(info["saturated"])))
        if keep_traces:
            for k in extra:
                extra[k].append(np.asarray(info[k], dtype=float).copy())
        if max_steps is not None and steps >= max_steps:
            break
    vce = np.array(rec["vce"])[skip:]
    de = np.array(rec["de"])[skip:]
    err = np.array(rec["tracking_error"])
    traces = {k: np.array(v) for k, v in {**rec, **extra}.items() if v} if keep_traces else {}
    return EpisodeResult(
        env_id=env_id,
        allocator=allocator or "raw",
        trajectory=trajectory,
        steps=steps,
        vce_max=float(vce.max()) if vce.size else float("nan"),
        vce_mean=float(vce.mean()) if vce.size else float("nan"),
        de_max=float(de.max()) if de.size else float("nan"),
        de_mean=float(de.mean()) if de.size else float("nan"),
        rmse=float(np.sqrt(np.mean(err**2))) if err.size else float("nan"),
        final_error=float(err[-1]) if err.size else float("nan"),
        terminated=bool(terminated),
        truncated=bool(truncated),
        saturated_fraction=float(np.mean(sat)) if sat else 0.0,
        traces=traces,
    )


def evaluate_grid(
    env_ids: Sequence[str],
    allocators: Sequence[str],
    trajectories: Iterable[Any] = (1, 2, 3),
    controller: Callable[[str, Any], Any] | None = None,
    env_kwargs: dict[str, dict[str, Any]] | None = None,
    seed: int = 0,
    keep_traces: bool = False,
    progress: Callable[[EpisodeResult], None] | None = None,
    max_steps: int | None = None,
) -> list[EpisodeResult]:
    """Every ``env_id x allocator x trajectory`` with the robot's classical controller.

    ``controller(env_id, trajectory)`` builds the policy (default: the robot's
    classical controller, :func:`agents.classical.controller_for`).  The demand is not
    clipped (``demand_bounds=None``), as in the dissertation's experiments,
    and divergence does not end a run unless ``env_kwargs`` says so, so that
    diverged runs are scored to the end like the thesis tables.
    """
    if controller is None:
        from .classical import controller_for

        controller = controller_for
    trajs = list(trajectories)
    results = []
    for env_id in env_ids:
        kw = {"terminate_on_divergence": False, **(env_kwargs or {}).get(env_id, {})}
        for allocator in allocators:
            env = gym.make(f"allocenvs:{env_id}", allocator=allocator, demand_bounds=None, **kw)
            for traj in trajs:
                policy = controller(env_id, traj)
                res = run_episode(policy, env, env_id=env_id, allocator=allocator,
                                  trajectory=traj, seed=seed, keep_traces=keep_traces,
                                  max_steps=max_steps)  # fmt: skip
                results.append(res)
                if progress is not None:
                    progress(res)
            env.close()
    return results
