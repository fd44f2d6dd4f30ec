"""Differential-drive robot (iRobot Roomba 621) driving through waypoints (§3.1, §4.2)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..core.checks import positive
from ..core.jit import njit_cached
from ..core.spatial import wrap_angle
from ..plants import diffdrive as plant
from ._base import FloatArray, Preset, RobotEnv

__all__ = ["OBS_INDEX", "DiffDriveEnv", "waypoints"]

#: (first x, last x, step) of the dissertation's three waypoint lists (eq. 4.3, U-30)
TRAJECTORIES = {1: (-3.0, 5.0, 0.5), 2: (-2.75, 5.5, 0.75), 3: (-2.5, 5.5, 1.0)}

#: slices of the observation vector by name
OBS_INDEX: dict[str, slice] = {
    "position": slice(0, 2),
    "heading": slice(2, 3),
    "target": slice(3, 5),
    "distance": slice(5, 6),
    "alpha": slice(6, 7),
    "theta": slice(7, 8),
    "progress": slice(8, 9),
}


def waypoints(trajectory: int) -> FloatArray:
    """The waypoint list of eq. (4.3), ``(N, 2)``, with the "..." filled in (U-30)."""
    if trajectory not in TRAJECTORIES:
        raise ValueError(f"trajectory must be 1, 2 or 3 (or 'random'), got {trajectory!r}")
    x0, x1, step = TRAJECTORIES[trajectory]
    x = np.arange(x0, x1 + 1e-9, step)
    y = np.where(x < -1.25, -1.0, np.where(x < 1.5, np.sin(x), 1.0))
    return np.column_stack([x, y])


@njit_cached
def _switch_and_observe(
    s: np.ndarray,
    wp: np.ndarray,
    idx: int,
    goal: bool,
    epsilon: float,
    buf: np.ndarray,
) -> tuple[int, int, bool]:
    """The waypoint switch (U-02) at state ``s``, then the observation into ``buf[:9]``.

    The target advances while it is within ``epsilon``; the last one counts once
    (``goal``).  Returns ``(index, waypoints reached now, goal counted)``.
    """
    last = wp.shape[0] - 1
    count = 0
    while math.hypot(wp[idx, 0] - s[0], wp[idx, 1] - s[1]) <= epsilon:
        if idx < last:
            idx += 1
            count += 1
        else:
            if not goal:
                count += 1
                goal = True
            break
    gx, gy = wp[idx, 0], wp[idx, 1]
    dx, dy = gx - s[0], gy - s[1]
    theta = math.atan2(dy, dx)
    buf[0] = s[0]
    buf[1] = s[1]
    buf[2] = wrap_angle(s[2])
    buf[3] = gx
    buf[4] = gy
    buf[5] = math.hypot(dx, dy)
    buf[6] = wrap_angle(theta - s[2])
    buf[7] = theta
    buf[8] = idx / max(1, last)
    return idx, count, goal


@njit_cached
def _advance_and_observe(
    x: np.ndarray,
    u: np.ndarray,
    h: float,
    p: np.ndarray,
    n_sub: int,
    wp: np.ndarray,
    idx: int,
    goal: bool,
    epsilon: float,
    buf: np.ndarray,
) -> tuple[np.ndarray, int, int, bool]:
    """``n_sub`` exact arcs of ``h`` under ``u`` held, then :func:`_switch_and_observe`, in one
    compiled call (the env's step and the native vector env's): ``(state, index, reached
    now, goal counted)``."""
    s = x
    for _ in range(n_sub):
        s = plant.step_unchecked(s, u, h, p)
    idx, count, goal = _switch_and_observe(s, wp, idx, goal, epsilon, buf)
    return s, idx, count, goal


class DiffDriveEnv(RobotEnv):
    """
    ## Description

    The Roomba of the dissertation as a kinematic unicycle that must pass a list
    of waypoints (a lane change).  A waypoint counts as reached within
    ``epsilon`` = 0.1 m, after which the next one is the target; the last is kept
    (U-02).  The plant integrates the arcs exactly under a zero-order hold on
    the wheel speeds (U-04).  With ``pose="odometry"`` the controller sees,
    and the waypoint switch uses, the encoder dead reckoning of (3.11)-(3.12)
    (I-03) instead of the true pose: whole encoder counts of the wheels'
    travel (``c_b`` counts per turn of a wheel of radius ``r_w``), one pose
    update per control step; the tracking error and the divergence stay the
    true pose's.

    ## Allocation

    ``nu = [v, omega]`` (m/s, rad/s) from the wheel speeds ``u = [v_r, v_l]``
    (m/s, each in ``[-0.2, 0.2]``): ``B = 1/2 [[1, 1], [1/r_d, -1/r_d]]``,
    ``r_d = 0.1175`` m (eq. 4.2), square and invertible.  Recommended
    allocator: ``"wls"`` (Table 4.3's weights; the smallest direction error of
    the error-minimising methods in Tables 4.4-4.6).

    ## Action Space

    With an allocator (the default of ``gym.make``) the action is the virtual
    control ``nu_d``, bounded as the preset says (:mod:`allocenvs.envs._base`,
    "The action with an allocator").

    | Num | Action | Min (default) | Max (default) | Min, Max (thesis) | Unit |
    |-----|--------|---------------|---------------|-------------------|------|
    | 0 | v_d, forward speed | -0.4 | 0.4 | -Inf, Inf | m/s |
    | 1 | omega_d, turn rate | -3.404 | 3.404 | -Inf, Inf | rad/s |

    Raw plant (``allocator=None``): the action is the actuator command ``u``,
    ``Box(-0.2, 0.2, (2,), float32)``:

    | Num | Actuator | Min | Max | Unit |
    |-----|----------|-----|-----|------|
    | 0 | v_r, right wheel speed | -0.2 | 0.2 | m/s |
    | 1 | v_l, left wheel speed | -0.2 | 0.2 | m/s |

    ## Observation Space

    ``Box(-inf, inf, (9,), float32)``, slices by name in :data:`OBS_INDEX`; Min
    and Max are the range each entry takes (the space itself is unbounded):

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0-1 | position x, y | -Inf | Inf | m |
    | 2 | heading psi, wrapped to (-pi, pi] | -pi | pi | rad |
    | 3-4 | target waypoint x_g, y_g | -Inf | Inf | m |
    | 5 | distance to the target r | 0 | Inf | m |
    | 6 | alpha = wrap(theta - psi), the target's bearing from the robot | -pi | pi | rad |
    | 7 | theta = atan2(y_g - y, x_g - x) (goal heading 0, U-03) | -pi | pi | rad |
    | 8 | waypoint index / (number of waypoints - 1) | 0 | 1 | - |

    ## Rewards

    ``reward = dt exp(-r^2 / (1 m)^2) + (waypoints reached this step)``, terms
    ``tracking`` and ``waypoint`` in ``info["reward_terms"]``; never negative,
    so ending an episode early never pays (D-02).

    ## Starting State

    ``[x, y, psi] = [-4, -1, pi/2]`` for trajectories 1-3 (§4.2); ``"random"``:
    a random start and a random lane-change list of 6-12 waypoints.

    ## Episode End

    Terminated when the state is not finite, when the target is farther than
    ``divergence_distance`` (if ``terminate_on_divergence``), or at the last
    waypoint (if ``terminate_at_goal``); truncated at ``duration`` (50 s).

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (eq. 4.3) or "random"; the reset option overrides |
    | preset | "default" | "default" or "thesis" (allocator options, demand bounds, termination) |
    | control_dt | 0.1 | control period, s (not in the thesis, U-01) |
    | physics_dt | control_dt | the arcs are exact, so only a divisor of control_dt |
    | duration | 50.0 | s |
    | epsilon | 0.1 | waypoint switching radius, m |
    | params | DiffDriveParams() | plant parameters |
    | terminate_on_divergence | preset | default preset True, thesis False |
    | divergence_distance | 10.0 | m |
    | terminate_at_goal | False | end at the last waypoint |
    | pose | "true" | "true" or "odometry": what the controller and the switch see (U-04) |
    | render_mode | None | "human", "rgb_array" or "rgb_array_list" |

    ## Version History

    * v0: first version.
    """

    RECOMMENDED_ALLOCATOR: ClassVar[str] = "wls"
    OBS_INDEX: ClassVar[dict[str, slice]] = OBS_INDEX
    PRESETS: ClassVar[dict[str, Preset]] = {
        "default": Preset(
            "well posed: the attainable demand box, termination on divergence",
            allocator_options={
                "wls": {"gamma": 1e6},
                "pdip": {"gamma": 1e6},
                "osqp": {"gamma": 1e6},
                "simplex": {"Wv": [1.0, 1.0]},
            },
        ),
        "thesis": Preset.literal(
            "the dissertation's settings (Table 4.3): raw demand, runs to the end",
            allocator_options={
                "wls": {"gamma": 1e6, "Wv": [1.0, 1.0], "Wu": [1.0, 1.0]},
                "pdip": {"gamma": 1e6, "tol": 1e-4},
                "osqp": {"gamma": 1e6},
                "simplex": {"Wv": [1.0, 1.0]},
            },
        ),
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        preset: str = "default",
        control_dt: float = 0.1,
        physics_dt: float | None = None,
        duration: float = 50.0,
        epsilon: float = 0.1,
        params: plant.DiffDriveParams | None = None,
        terminate_on_divergence: bool | None = None,
        divergence_distance: float = 10.0,
        terminate_at_goal: bool = False,
        render_mode: str | None = None,
        pose: str = "true",
    ) -> None:
        if pose not in ("true", "odometry"):
            raise ValueError(f"pose must be 'true' or 'odometry', got {pose!r}")
        self.pose = pose
        pdt = control_dt if physics_dt is None else physics_dt
        super().__init__(preset, control_dt, pdt, duration, terminate_on_divergence, render_mode)
        self.params = self._plant_params(plant.DiffDriveParams, params)
        self.epsilon = positive("epsilon", epsilon)
        self.divergence_distance = positive("divergence_distance", divergence_distance)
        self.terminate_at_goal = bool(terminate_at_goal)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        self.current_trajectory: int | str = trajectory
        self._u_min, self._u_max = self.params.u_min, self.params.u_max
        self._B = plant.effectiveness(self.params)
        self._B.setflags(write=False)
        self._p = self.params.as_array()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(9,), dtype=np.float32)
        self._init_spaces()
        self.state = np.array([-4.0, -1.0, np.pi / 2])
        self.waypoints = waypoints(1)
        self.index = 0
        self.reached = 0
        self._goal_counted = False
        self._new_reached = 0
        self._buf = np.zeros(9)  # the observation, float64
        self._estimate = self.state.copy()  # the dead-reckoned pose (pose="odometry")
        self._encoder = np.zeros(2)  # the wheels' travel in encoder counts (not whole)
        self._counted = np.zeros(2)  # the whole counts read so far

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
        self.waypoints = np.ascontiguousarray(self.waypoints, dtype=np.float64)
        self._estimate = self.state.copy()
        self._encoder = np.zeros(2)
        self._counted = np.zeros(2)
        self.index, self._new_reached, self._goal_counted = _switch_and_observe(
            self.state, self.waypoints, 0, False, self.epsilon, self._buf
        )
        self.reached = self._new_reached

    def _distance(self) -> float:
        g = self.waypoints[self.index]
        return math.hypot(g[0] - self.state[0], g[1] - self.state[1])

    def _advance(self, u: FloatArray) -> None:
        if self.pose == "odometry":
            self._advance_odometry(u)
            return
        self.state, self.index, self._new_reached, self._goal_counted = _advance_and_observe(
            self.state, u, self.physics_dt, self._p, self.n_substeps, self.waypoints,
            self.index, self._goal_counted, self.epsilon, self._buf,
        )  # fmt: skip
        self.reached += self._new_reached

    def _advance_odometry(self, u: FloatArray) -> None:
        """The true arcs, then the encoders' whole counts and the dead reckoning (I-03), whose
        pose the waypoint switch and the observation use."""
        s = self.state
        for _ in range(self.n_substeps):
            s = plant.step_unchecked(s, u, self.physics_dt, self._p)
        self.state = s
        prm = self.params
        speeds = np.clip(u, prm.u_min, prm.u_max)
        self._encoder += speeds * self.control_dt * prm.c_b / (2.0 * math.pi * prm.r_w)
        counts = np.trunc(self._encoder) - self._counted
        self._counted += counts
        self._estimate = plant.odometry(self._estimate, counts[0], counts[1], prm)
        self.index, self._new_reached, self._goal_counted = _switch_and_observe(
            self._estimate, self.waypoints, self.index, self._goal_counted, self.epsilon,
            self._buf,
        )  # fmt: skip
        self.reached += self._new_reached

    def _observation(self) -> NDArray[np.float32]:
        return self._buf.astype(np.float32)

    def _reward(self) -> tuple[float, dict[str, float]]:
        r = self._distance()
        terms = {"tracking": self.dt * math.exp(-r * r), "waypoint": float(self._new_reached)}
        return terms["tracking"] + terms["waypoint"], terms

    def _diverged(self) -> bool:
        return not self._distance() <= self.divergence_distance

    def _tracking_error(self) -> float:
        return self._distance()

    def _task_done(self) -> bool:
        return self.terminate_at_goal and self._goal_counted

    def _task_info(self) -> dict[str, Any]:
        return {
            "state": self.state.copy(),
            "reference": self.waypoints[self.index].copy(),
            "reference_rate": np.zeros(2),
            "reference_acceleration": np.zeros(2),
            "tracking_error": self.last_step.tracking_error,
            "waypoint_index": self.index,
            "waypoints_reached": self.reached,
            "n_waypoints": len(self.waypoints),
        }

    # ---------------------------------------------------------------- render
    def _render_scene(self) -> dict[str, Any]:
        w = self.waypoints
        return {
            "xlim": (min(w[:, 0].min(), -4.5) - 0.5, w[:, 0].max() + 0.5),
            "ylim": (w[:, 1].min() - 2.0, w[:, 1].max() + 2.0),
            "title": f"DiffDrive ({self.preset}), trajectory {self.current_trajectory}",
            "points": w,
            "path": w,
            "virtual_names": ["v", "omega"],
        }

    def _render_frame(self) -> dict[str, Any]:
        x, y, psi = self.state
        c, s = math.cos(psi), math.sin(psi)
        tri = np.array([[0.25, 0.0], [-0.15, 0.12], [-0.15, -0.12]])
        return {
            "position": self.state[:2].copy(),
            "body": tri @ np.array([[c, s], [-s, c]]) + [x, y],
            "reference": self.waypoints[self.index],
            "text": f"t = {self.time:.1f} s, waypoints {self.reached}/{len(self.waypoints)}",
        }
