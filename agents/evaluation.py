"""One evaluation for anything with ``predict``, and the robot x allocator x trajectory grid.

:func:`run_episode` drives one episode of an allocenvs env with any policy that
has SB3's ``predict(obs, state, episode_start, deterministic)`` (a classical
controller or a trained model) and scores it with the dissertation's metrics:
VCE and DE (eq. 2.56, 2.57) as maximum and mean over the env's samples, the RMS
tracking error and the fraction of samples with a saturated actuator, exactly
as the reproduction runner (:mod:`agents.metrics`).
:func:`evaluate_grid` loops robot x allocator x trajectory with the classical
controllers and returns one row per run.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from .metrics import MetricAccumulator

__all__ = ["EpisodeResult", "evaluate_grid", "run_episode"]


@dataclass
class EpisodeResult:
    """Scores of one episode (and, if kept, its per-step traces)."""

    env_id: str
    preset: str
    allocator: str
    trajectory: Any
    steps: int
    episode_return: float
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
    trajectory: Any = 1,
    seed: int = 0,
    keep_traces: bool = False,
    max_steps: int | None = None,
    options: dict[str, Any] | None = None,
) -> EpisodeResult:
    """Run one episode of ``env`` with ``policy`` and score it (:mod:`agents.metrics`).

    ``policy.reset()`` is called first when it exists (classical controllers
    keep integrators); the episode ends at termination, truncation or
    ``max_steps``.  ``options`` are extra reset options (e.g. ``faults``).
    """
    base = env.unwrapped
    if hasattr(policy, "reset"):
        policy.reset()
    obs, info = env.reset(seed=seed, options={"trajectory": trajectory, **(options or {})})
    acc = MetricAccumulator.for_env(env)
    extra: dict[str, list[Any]] = {"nu_d": [], "nu": [], "u": [], "state": [], "reference": []}
    rec: dict[str, list[float]] = {"vce": [], "de": [], "tracking_error": [], "time": []}
    total = 0.0
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        action, _ = policy.predict(obs, episode_start=np.array([steps == 0]), deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if acc.is_sample(steps):
            acc.add(
                info["vce"], info["de"], info["tracking_error"], bool(np.any(info["saturated"]))
            )
        steps += 1
        if keep_traces:
            for k in rec:
                rec[k].append(float(info[k]))
            for k in extra:
                extra[k].append(np.asarray(info[k], dtype=float).copy())
        if max_steps is not None and steps >= max_steps:
            break
    scores = acc.result()
    traces = {k: np.array(v) for k, v in {**rec, **extra}.items() if v} if keep_traces else {}
    allocator = getattr(getattr(base, "allocator", None), "name", None) or "raw"
    return EpisodeResult(
        env_id=env_id or (env.spec.id if env.spec is not None else type(base).__name__),
        preset=str(getattr(base, "preset", "")),
        allocator=allocator,
        trajectory=trajectory,
        steps=steps,
        episode_return=total,
        vce_max=scores["vce_max"],
        vce_mean=scores["vce_mean"],
        de_max=scores["de_max"],
        de_mean=scores["de_mean"],
        rmse=scores["tracking_rmse"],
        final_error=float(info["tracking_error"]),
        terminated=bool(terminated),
        truncated=bool(truncated),
        saturated_fraction=scores["saturation_rate"],
        traces=traces,
    )


def evaluate_grid(
    env_ids: Sequence[str],
    allocators: Sequence[str],
    trajectories: Iterable[Any] = (1, 2, 3),
    preset: str = "default",
    env_kwargs: dict[str, dict[str, Any]] | None = None,
    seed: int = 0,
    keep_traces: bool = False,
    progress: Callable[[EpisodeResult], None] | None = None,
    max_steps: int | None = None,
    show_progress: bool = False,
) -> list[EpisodeResult]:
    """Every ``env_id x allocator x trajectory`` with the robot's classical controller.

    The env is made with ``preset`` (the thesis preset feeds the raw demand and
    lets diverged runs finish, as the dissertation's tables do) and the
    controller with :func:`agents.classical.controller_for`.
    """
    from .classical import controller_for
    from .tabular import progress as bar

    trajs = list(trajectories)
    results = []
    cases = [(e, a) for e in env_ids for a in allocators]
    for env_id, allocator in bar(cases, desc="runs") if show_progress else cases:
        kw = {"preset": preset, **(env_kwargs or {}).get(env_id, {})}
        env = gym.make(f"allocenvs:{env_id}", allocator=allocator, **kw)
        policy = controller_for(env)
        for traj in trajs:
            res = run_episode(policy, env, env_id=env_id, trajectory=traj, seed=seed,
                              keep_traces=keep_traces, max_steps=max_steps)  # fmt: skip
            res.allocator = allocator
            results.append(res)
            if progress is not None:
                progress(res)
        env.close()
    return results
