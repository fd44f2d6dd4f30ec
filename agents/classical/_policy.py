"""The policy interface every controller shares (Stable-Baselines3's ``predict``)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


class ClassicalPolicy:
    """Base of the classical controllers: SB3's ``predict`` over single or batched observations.

    Subclasses implement :meth:`act` for one observation (a float64 vector) and,
    if they keep internal states (integrators, filters), :meth:`reset`.  A
    batched call keeps one internal state per environment, and
    ``episode_start`` resets the ones whose episode just began, as SB3's
    vectorised evaluation expects.
    """

    def __init__(self) -> None:
        self._states: list[Any] = []

    def reset(self) -> None:
        """Forget every internal state (call at the start of an episode)."""
        self._states = []

    def initial_state(self) -> Any:
        """A fresh internal state for one environment (``None`` if stateless)."""
        return None

    def act(self, obs: NDArray[np.float64], state: Any) -> NDArray[np.float64]:
        raise NotImplementedError

    def predict(
        self,
        observation: NDArray[Any],
        state: tuple[NDArray[Any], ...] | None = None,
        episode_start: NDArray[Any] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float64], tuple[NDArray[Any], ...] | None]:
        """The demand ``nu_d`` for ``observation``, shape ``(obs_dim,)`` or ``(n_envs, obs_dim)``.

        Returns ``(action, None)`` as SB3 does for non-recurrent policies; the
        controller's own internal states are kept inside the object.  The demand
        stays float64: a float32 cast would make a vectorised evaluation differ
        from a single env's run in the last digits (SB3 and the envs take any
        float array).
        """
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim == 1:  # one env: the lean path of long runs
            if len(self._states) != 1 or (episode_start is not None and np.any(episode_start)):
                self._states = [self.initial_state()]
            return self.act(obs, self._states[0]), None
        if obs.ndim != 2:
            raise ValueError(
                f"observation must have shape (obs_dim,) or (n_envs, obs_dim), got {obs.shape}"
            )
        n = obs.shape[0]
        if len(self._states) != n:
            self._states = [self.initial_state() for _ in range(n)]
        if episode_start is not None:
            starts = np.atleast_1d(np.asarray(episode_start, dtype=bool))
            for i in np.flatnonzero(starts[:n]):
                self._states[i] = self.initial_state()
        return np.stack([self.act(obs[i], self._states[i]) for i in range(n)]), None
