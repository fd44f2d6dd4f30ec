"""The common skeleton of the robot environments: the raw plant, its limits and its info.

A :class:`RobotEnv` is the *raw plant*: its action is the actuator vector
``u``, which the plant saturates to ``[u_min, u_max]`` as a real actuator does.
Putting an allocator in the action path (so that the action is the virtual
control ``nu_d``) is the job of
:class:`~allocenvs.envs.wrappers.AllocationWrapper`.

Every step's ``info`` carries the allocation contract, filled here for the raw
plant (where the "demand" is ``B`` times the commanded ``u``) and overwritten
by the wrapper with the allocator's own values:

=================== ======================================================
key                 meaning
=================== ======================================================
``nu_d``            demanded virtual control
``u``               actuator command applied (after saturation)
``nu``              achieved virtual control ``B @ u``
``vce``, ``de``     virtual control and direction errors (eq. 2.56, 2.57)
``saturated``       bool mask of actuators at a limit
``alloc_status``    allocator status (``"raw"`` without an allocator)
``alloc_iterations`` allocator iterations (0 without an allocator)
``reward_terms``    the reward's terms, by name
=================== ======================================================

plus each robot's state and reference in physical units.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import Env, spaces
from numpy.typing import NDArray

from ..allocation.metrics import vce_and_de
from ._fast import all_finite32, saturate

FloatArray = NDArray[np.float64]


class RobotEnv(Env[NDArray[np.float32], NDArray[np.float32]]):
    """Base of the raw-plant environments; see the module docstring.

    Subclasses set ``dt``, ``_u_min``, ``_u_max`` and ``observation_space`` in
    ``__init__`` (before calling :meth:`_init_action_space`) and implement
    :meth:`effectiveness_matrix`, :meth:`_reset_task`, :meth:`_advance`,
    :meth:`_observation`, :meth:`_reward`, :meth:`_diverged` and
    :meth:`_task_info`.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}  # noqa: RUF012
    #: True when ``B`` changes with the state (the allocator is then updated each step)
    time_varying_effectiveness: ClassVar[bool] = False
    #: the tasks ``reset(options={"trajectory": ...})`` accepts
    TASKS: ClassVar[tuple[Any, ...]] = (1, 2, 3, "random")
    #: the keys ``reset(options=...)`` accepts; any other is a TypeError
    RESET_OPTIONS: ClassVar[tuple[str, ...]] = ("trajectory",)

    dt: float
    _u_min: FloatArray
    _u_max: FloatArray
    _B: FloatArray

    def __init__(self, render_mode: str | None = None, terminate_on_divergence: bool = True):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        self.terminate_on_divergence = bool(terminate_on_divergence)
        self._renderer: Any = None
        #: set by AllocationWrapper, which fills the allocation keys of info itself
        self._external_allocation = False

    def _init_action_space(self) -> None:
        self.action_space = spaces.Box(
            low=self._u_min.astype(np.float32),
            high=self._u_max.astype(np.float32),
            dtype=np.float32,
        )

    # ----------------------------------------------------------- public API
    @property
    def actuator_limits(self) -> tuple[FloatArray, FloatArray]:
        """``(u_min, u_max)``, the bounds the plant saturates to."""
        return self._u_min.copy(), self._u_max.copy()

    def effectiveness_matrix(self) -> FloatArray:
        """``B`` now (``nu = B u``), read-only; constant-``B`` robots keep it in ``self._B``."""
        view = self._B.view()
        view.flags.writeable = False
        return view

    @classmethod
    def _check_trajectory(cls, trajectory: Any) -> None:
        # exact type: True == 1 and 1.0 == 1 in Python, but neither names a task
        if type(trajectory) not in (int, str) or trajectory not in cls.TASKS:
            names = ", ".join(repr(t) if isinstance(t, str) else str(t) for t in cls.TASKS)
            raise ValueError(f"trajectory must be one of {names}; got {trajectory!r}")

    # ------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(self.RESET_OPTIONS))
        if unknown:
            raise TypeError(
                f"unknown reset options {unknown}; {type(self).__name__} takes "
                f"{list(self.RESET_OPTIONS)}"
            )
        if self._renderer is not None:  # the scene (path, limits) belongs to the old task
            self._renderer.close()
            self._renderer = None
        self._reset_task(options)
        self._t = 0.0
        u0 = np.clip(np.zeros(len(self._u_min)), self._u_min, self._u_max)
        info = self._step_info(u0, u0)
        if self.render_mode == "human":
            self.render()
        return self._observation(), info

    def step(
        self, action: NDArray[np.float32] | FloatArray
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        u_cmd = np.asarray(action, dtype=np.float64)
        if u_cmd.shape != self._u_min.shape:
            raise ValueError(
                f"action has shape {u_cmd.shape}, expected {self._u_min.shape}: "
                "one entry per actuator"
            )
        u, at_limit, finite = saturate(u_cmd, self._u_min, self._u_max)
        if not finite:
            raise ValueError(f"action must be finite, got {u_cmd}")
        # B as the command saw it (it may change with the state over the step)
        B = None if self._external_allocation else self.effectiveness_matrix()
        self._advance(u)
        self._t += self.dt
        obs = self._observation()
        reward, terms = self._reward(u)
        finite = all_finite32(obs)
        terminated = (not finite) or (self.terminate_on_divergence and self._diverged())
        terminated = terminated or self._task_done()
        info = self._task_info()
        info["u"] = u
        info["saturated"] = at_limit
        info["reward_terms"] = terms
        info["time"] = self._t
        if B is not None:
            info.update(self._raw_allocation_info(B, u_cmd, u))
        if not finite:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            reward = 0.0
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), bool(terminated), False, info

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            return None
        if self._renderer is None:
            from ._render import Renderer

            self._renderer = Renderer(self.render_mode, self._render_setup())
        return self._renderer.draw(self._render_frame())

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------- helpers
    @property
    def time(self) -> float:
        """Simulated time since the reset, s."""
        return self._t

    def _raw_allocation_info(
        self, B: FloatArray, u_cmd: FloatArray, u: FloatArray
    ) -> dict[str, Any]:
        """Allocation keys for the raw plant: the demand is ``B`` times the command."""
        nu_d = B @ u_cmd
        nu = B @ u
        vce, de = vce_and_de(nu_d, nu)
        return {"nu_d": nu_d, "nu": nu, "vce": vce, "de": de, "alloc_status": "raw",
                "alloc_iterations": 0}  # fmt: skip

    def _step_info(self, u_cmd: FloatArray, u: FloatArray) -> dict[str, Any]:
        info = self._task_info()
        u, at_limit, _ = saturate(u, self._u_min, self._u_max)
        info["u"] = u
        info["saturated"] = at_limit
        info["time"] = self._t
        info.update(self._raw_allocation_info(self.effectiveness_matrix(), u_cmd, u))
        return info

    # ------------------------------------------------------- for subclasses
    def _reset_task(self, options: dict[str, Any]) -> None:
        raise NotImplementedError

    def _advance(self, u: FloatArray) -> None:
        raise NotImplementedError

    def _observation(self) -> NDArray[np.float32]:
        raise NotImplementedError

    def _reward(self, u: FloatArray) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def _diverged(self) -> bool:
        raise NotImplementedError

    def _task_done(self) -> bool:
        return False

    def _task_info(self) -> dict[str, Any]:
        raise NotImplementedError

    def _render_setup(self) -> dict[str, Any]:
        raise NotImplementedError

    def _render_frame(self) -> dict[str, Any]:
        raise NotImplementedError
