"""Differential-drive robot (iRobot Roomba 621) following waypoints (SPEC §3)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..plants import diffdrive as plant
from ._base import FloatArray, RobotEnv

__all__ = ["DiffDriveEnv", "waypoints"]

#: (first x, last x, step) of the dissertation's three waypoint lists (SPEC §3.5)
TRAJECTORIES = {1: (-3.0, 5.0, 0.5), 2: (-2.75, 5.5, 0.75), 3: (-2.5, 5.5, 1.0)}


def waypoints(trajectory: int) -> FloatArray:
    """The waypoint list of eq. (4.3), ``(N, 2)``, with the "..." filled in (SPEC §3.5)."""
    if trajectory not in TRAJECTORIES:
        raise ValueError(f"trajectory must be 1, 2 or 3 (or 'random'), got {trajectory!r}")
    x0, x1, step = TRAJECTORIES[trajectory]
    x = np.arange(x0, x1 + 1e-9, step)
    y = np.where(x < -1.25, -1.0, np.where(x < 1.5, np.sin(x), 1.0))
    return np.column_stack([x, y])


def _wrap(a: float) -> float:
    """Angle in (-pi, pi]."""
    w = math.remainder(a, 2.0 * math.pi)
    return math.pi if w == -math.pi else w


class DiffDriveEnv(RobotEnv):
    """
    ## Description

    The iRobot Roomba 621 of the dissertation (§3.1, §4.2) as a kinematic
    unicycle: it must drive through a list of waypoints (a lane change), each
    counted as reached within ``epsilon`` = 0.1 m, after which the next one
    becomes the target (the last one is kept).  The plant integrates the arcs
    exactly under a zero-order hold on the wheel speeds.

    ## Allocation

    Virtual control ``nu = [v, omega]`` (forward speed m/s, yaw rate rad/s);
    actuators ``u = [v_r, v_l]`` (wheel speeds, m/s) in ``[-0.2, 0.2]`` each;
    ``B = 1/2 [[1, 1], [1/r_d, -1/r_d]]`` with ``r_d = 0.1175`` m (eq. 4.2),
    square and invertible.  The raw plant's action is ``u``; with
    ``allocator=...`` the action is ``nu_d``.

    ## Action Space

    Raw plant: ``Box([-0.2, -0.2], [0.2, 0.2])``, wheel speeds in m/s,
    saturated by the plant.  With an allocator: ``[v_d, omega_d]`` (see
    :class:`~allocenvs.envs.wrappers.AllocationWrapper`).

    ## Observation Space

    ``Box(-inf, inf, (9,), float32)``:

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0 | x | m |
    | 1 | y | m |
    | 2 | heading psi, wrapped to (-pi, pi] | rad |
    | 3 | target waypoint x_g | m |
    | 4 | target waypoint y_g | m |
    | 5 | distance to the target r | m |
    | 6 | alpha = wrap(theta - psi), bearing of the target seen from the robot | rad |
    | 7 | theta = atan2(y_g - y, x_g - x), direction of the target (goal heading 0) | rad |
    | 8 | waypoint index / (number of waypoints - 1) | - |

    ## Rewards

    ``reward = -dt r^2 + (number of waypoints reached this step)``; the terms
    are in ``info["reward_terms"]`` as ``tracking`` and ``waypoint``.

    ## Starting State

    ``[x, y, psi] = [-4, -1, pi/2]`` (thesis) for trajectories 1-3; for
    ``"random"`` a random start and a random lane-change waypoint list.

    ## Episode End

    Terminated when the state is not finite, when the target is farther than
    ``divergence_distance`` (if ``terminate_on_divergence``), or when the
    last waypoint is reached (if ``terminate_at_goal``).  Truncated at 500
    steps (50 s, the thesis duration) by the registry.

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (eq. 4.3) or "random"; ``options={"trajectory": k}`` overrides |
    | dt | 0.1 | control period, s (not stated in the thesis; SPEC U-01) |
    | epsilon | 0.1 | waypoint switching radius, m |
    | params | DiffDriveParams() | plant parameters |
    | terminate_on_divergence | True | end the episode when the robot is lost |
    | divergence_distance | 10.0 | m |
    | terminate_at_goal | False | end the episode at the last waypoint |
    | render_mode | None | "human" or "rgb_array" |

    ## Version History

    * v0: first version.
    """

    #: allocator options per preset and method (SPEC §2.6, Table 4.3)
    ALLOCATOR_PRESETS: ClassVar[dict[str, dict[str, dict[str, Any]]]] = {
        "default": {
            "wls": {"gamma": 1e6},
            "pdip": {"gamma": 1e6},
            "osqp": {"gamma": 1e6},
            "simplex": {"Wv": [1.0, 1.0]},
        },
        "thesis": {
            "wls": {"gamma": 1e6, "Wv": [1.0, 1.0], "Wu": [1.0, 1.0]},
            "pdip": {"gamma": 1e6, "tol": 1e-4},
            "osqp": {"gamma": 1e6},
            "simplex": {"Wv": [1.0, 1.0]},
        },
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        dt: float = 0.1,
        epsilon: float = 0.1,
        params: plant.DiffDriveParams | None = None,
        terminate_on_divergence: bool = True,
        divergence_distance: float = 10.0,
        terminate_at_goal: bool = False,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(render_mode, terminate_on_divergence)
        self.params = plant.DiffDriveParams() if params is None else params
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number, got {dt!r}")
        if not (math.isfinite(epsilon) and epsilon > 0):
            raise ValueError(f"epsilon must be a positive number, got {epsilon!r}")
        self.dt = float(dt)
        self.epsilon = float(epsilon)
        self.divergence_distance = float(divergence_distance)
        self.terminate_at_goal = bool(terminate_at_goal)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        self._u_min, self._u_max = self.params.u_min, self.params.u_max
        self._B = plant.effectiveness(self.params)
        self._p = self.params.as_array()
        self._init_action_space()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(9,), dtype=np.float32)
        self.state = np.zeros(3)
        self.waypoints = waypoints(1)
        self.index = 0
        self.reached = 0
        self._trail: list[FloatArray] = []

    # ------------------------------------------------------------------ task
    def _reset_task(self, options: dict[str, Any]) -> None:
        traj = options.get("trajectory", self.trajectory)
        self._check_trajectory(traj)
        self.current_trajectory = traj
        if traj == "random":
            rng = self.np_random
            start = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-np.pi, np.pi)])
            step = rng.uniform(0.5, 1.0)
            x = start[0] + 1.0 + step * np.arange(int(rng.integers(6, 13)))
            amp, freq, phase = rng.uniform(0.3, 1.5), rng.uniform(0.3, 1.0), rng.uniform(0, 6.3)
            y = start[1] + amp * np.sin(freq * (x - x[0]) + phase) - amp * np.sin(phase)
            self.waypoints = np.column_stack([x, y])
            self.state = start
        else:
            self.waypoints = waypoints(int(traj))
            self.state = np.array([-4.0, -1.0, np.pi / 2])
        self.index = 0
        self.reached = 0
        self._switch()
        self._trail = [self.state[:2].copy()]

    def _distance(self) -> float:
        g = self.waypoints[self.index]
        return math.hypot(g[0] - self.state[0], g[1] - self.state[1])

    def _switch(self) -> int:
        """Advance the target while it is reached (SPEC §3.4); return how many were reached."""
        count = 0
        last = len(self.waypoints) - 1
        while self._distance() <= self.epsilon:
            if self.index < last:
                self.index += 1
                count += 1
            else:
                if not getattr(self, "_goal_counted", False):
                    count += 1
                    self._goal_counted = True
                break
        self.reached += count
        return count

    def _advance(self, u: FloatArray) -> None:
        self.state = plant._step_unchecked(self.state, u, self.dt, self._p)
        self._new_reached = self._switch()
        if self.render_mode is not None:
            self._trail.append(self.state[:2].copy())

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        self._goal_counted = False
        self._new_reached = 0
        return super().reset(seed=seed, options=options)

    def _observation(self) -> NDArray[np.float32]:
        x, y, psi = self.state
        g = self.waypoints[self.index]
        dx, dy = g[0] - x, g[1] - y
        theta = math.atan2(dy, dx)
        alpha = _wrap(theta - psi)
        progress = self.index / max(1, len(self.waypoints) - 1)
        return np.array(
            [x, y, _wrap(psi), g[0], g[1], math.hypot(dx, dy), alpha, theta, progress],
            dtype=np.float32,
        )

    def _reward(self, u: FloatArray) -> tuple[float, dict[str, float]]:
        r = self._distance()
        terms = {"tracking": -self.dt * r * r, "waypoint": float(self._new_reached)}
        return terms["tracking"] + terms["waypoint"], terms

    def _diverged(self) -> bool:
        return self._distance() > self.divergence_distance

    def _task_done(self) -> bool:
        return self.terminate_at_goal and bool(getattr(self, "_goal_counted", False))

    def _task_info(self) -> dict[str, Any]:
        return {
            "state": self.state.copy(),
            "reference": self.waypoints[self.index].copy(),
            "tracking_error": self._distance(),
            "waypoint_index": self.index,
            "waypoints_reached": self.reached,
            "n_waypoints": len(self.waypoints),
        }

    # ---------------------------------------------------------------- render
    def _render_setup(self) -> dict[str, Any]:
        w = self.waypoints
        return {
            "xlim": (min(w[:, 0].min(), -4.5) - 0.5, w[:, 0].max() + 0.5),
            "ylim": (w[:, 1].min() - 2.0, w[:, 1].max() + 2.0),
            "title": f"DiffDrive, trajectory {self.current_trajectory}",
            "points": w,
            "path": w,
        }

    def _render_frame(self) -> dict[str, Any]:
        x, y, psi = self.state
        c, s = math.cos(psi), math.sin(psi)
        tri = np.array([[0.25, 0.0], [-0.15, 0.12], [-0.15, -0.12]])
        body = tri @ np.array([[c, s], [-s, c]]) + [x, y]
        return {
            "trail": np.array(self._trail),
            "body": body,
            "reference": self.waypoints[self.index],
            "text": f"t = {self.time:.1f} s, waypoints {self.reached}/{len(self.waypoints)}",
        }
