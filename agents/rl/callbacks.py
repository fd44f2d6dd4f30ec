"""SB3 callbacks: the allocation's numbers in TensorBoard beside the return."""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from .envs import EPISODE_METRICS
from .vec import shared_batch

__all__ = ["AllocationMetricsCallback"]


class AllocationMetricsCallback(BaseCallback):
    """Log VCE, DE and the saturation rate, per step and per episode, to SB3's logger.

    Per rollout (what the policy did while collecting it), from every step's
    ``info``: ``alloc/step_vce_mean``, ``alloc/step_de_mean`` and
    ``alloc/step_saturation_rate`` (the fraction of steps with an actuator at a
    limit).  Per episode, from the scores :class:`~allocenvs.agents.rl.envs.EpisodeMetrics`
    adds at its end (the dissertation's sampling), averaged over the last
    ``window`` episodes as SB3 averages ``rollout/ep_rew_mean``:
    ``alloc/ep_<score>`` for each of :data:`~allocenvs.agents.rl.envs.EPISODE_METRICS`.
    The logger writes them wherever it writes (TensorBoard, CSV, stdout).

    Works with RL Zoo: ``callback: allocenvs.agents.rl.callbacks.AllocationMetricsCallback``.
    """

    def __init__(self, window: int = 100, verbose: int = 0) -> None:
        super().__init__(verbose)
        if not isinstance(window, int) or window < 1:
            raise ValueError(f"window must be a positive integer, got {window!r}")
        self._episodes: deque[dict[str, float]] = deque(maxlen=window)
        self._reset_steps()

    def _reset_steps(self) -> None:
        self._n = 0
        self._vce = 0.0
        self._de = 0.0
        self._sat = 0

    def _on_rollout_start(self) -> None:
        self._reset_steps()

    def _on_step(self) -> bool:
        infos: list[dict[str, Any]] = self.locals.get("infos", [])
        batch = shared_batch(infos)
        if batch is not None and "vce" in batch and bool(np.all(batch["_vce"])):
            # the native vector env, no episode ended: the same sums, one array a key
            sat = np.any(batch["saturated"], axis=1).tolist()
            for vce, de, s in zip(batch["vce"].tolist(), batch["de"].tolist(), sat, strict=True):
                self._n += 1
                self._vce += vce
                self._de += de
                self._sat += s
            return True
        for info in infos:
            if "vce" not in info:
                continue
            self._n += 1
            self._vce += float(info["vce"])
            self._de += float(info["de"])
            self._sat += bool(np.any(info["saturated"]))
            if "vce_mean" in info:  # the last step of an episode (EpisodeMetrics)
                self._episodes.append({k: float(info[k]) for k in EPISODE_METRICS})
        return True

    def _on_rollout_end(self) -> None:
        if self._n:
            self.logger.record("alloc/step_vce_mean", self._vce / self._n)
            self.logger.record("alloc/step_de_mean", self._de / self._n)
            self.logger.record("alloc/step_saturation_rate", self._sat / self._n)
        if self._episodes:
            for key in EPISODE_METRICS:
                values = [e[key] for e in self._episodes]
                self.logger.record(f"alloc/ep_{key}", float(np.nanmean(values)))
