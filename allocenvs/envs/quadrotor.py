"""Quadrotor tracking a 3-D parabola-shaped path at 1 kHz (dissertation §3.3, §4.4)."""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..core.checks import positive
from ..core.jit import njit_cached
from ..plants import quadrotor as plant
from ._base import FloatArray, Preset, RobotEnv
from .reference import ReferenceTable

__all__ = ["OBS_INDEX", "TRAJECTORIES", "QuadrotorEnv", "reference_4_14"]

#: reference-model bandwidth k_f1 = k_f2 of x, y, z, psi per thesis trajectory (§4.4)
TRAJECTORIES: dict[int, float] = {1: 3.0, 2: 4.0, 3: 5.0}
#: the phi/theta filters of the controller are ten times faster (30, 40, 50; §4.4)
ATTITUDE_BANDWIDTH_RATIO = 10.0

#: slices of the observation vector by name
OBS_INDEX: dict[str, slice] = {
    "position": slice(0, 3),
    "euler": slice(3, 6),
    "velocity": slice(6, 9),
    "body_rates": slice(9, 12),
    "rotor_speeds": slice(12, 16),
    "reference": slice(16, 20),
    "reference_rate": slice(20, 24),
    "reference_acceleration": slice(24, 28),
    "error": slice(28, 32),
    "k_att": slice(32, 33),
}
_N_OBS = 33
_K_ATT = 32
_U_MAX = 230.0**2


def reference_4_14(t: NDArray[np.float64]) -> FloatArray:
    """The raw references of eq. (4.14) at times ``t``: columns ``x_r, y_r, z_r, psi_r``.

    ``x_r = sin(2 pi t/3 + pi/2) = cos(2 pi t/3)``, ``y_r = sin(pi t/3)``, ``z_r = 1``,
    ``psi_r = 0`` (the path is the parabola ``x = 1 - 2 y^2``).
    """
    t = np.asarray(t, dtype=np.float64)
    r = np.zeros((t.size, 4))
    r[:, 0] = np.cos(2.0 * np.pi * t / 3.0)
    r[:, 1] = np.sin(np.pi * t / 3.0)
    r[:, 2] = 1.0
    return r


@njit_cached
def _observe(s: np.ndarray, row: np.ndarray, buf: np.ndarray) -> float:
    """Fill ``buf[:32]`` from the state and the reference row; return the squared 3-D error."""
    for i in range(16):
        buf[i] = s[i]
    for i in range(12):
        buf[16 + i] = row[i]
    ex, ey, ez = row[0] - s[0], row[1] - s[1], row[2] - s[2]
    buf[28] = ex
    buf[29] = ey
    buf[30] = ez
    buf[31] = row[3] - s[5]
    return ex * ex + ey * ey + ez * ez


@njit_cached
def _advance_and_observe(
    s: np.ndarray,
    u: np.ndarray,
    dt: float,
    p: np.ndarray,
    n_sub: int,
    row: np.ndarray,
    buf: np.ndarray,
) -> tuple[np.ndarray, float]:
    """The plant's step and the new observation in one compiled call (the 1 kHz hot path)."""
    s_new = plant.step_unchecked(s, u, dt, p, n_sub)
    return s_new, _observe(s_new, row, buf)


class QuadrotorEnv(RobotEnv):
    """
    ## Description

    The "+" quadrotor of the dissertation tracks the 3-D parabola-shaped path of
    eq. (4.14), ``x_r = cos(2 pi t/3)``, ``y_r = sin(pi t/3)``, ``z_r = 1``,
    ``psi_r = 0``, filtered per degree of freedom by the reference model
    (eq. 3.41-3.43) with ``k_f1 = k_f2`` = 3, 4, 5 (trajectories 1-3).  Plant:
    :mod:`allocenvs.plants.quadrotor` (z up, I-29; ZYX Euler angles; rotor lag
    eq. 3.55), RK4 under a zero-order hold on ``u``, control and physics at
    1 ms (§4.4).

    ## Allocation

    ``nu = [T, tau_phi, tau_theta, tau_psi]`` (N, N m x3) from the rotor commands
    ``u = [Omega_1^2..Omega_4^2]`` (rad^2/s^2, each in ``[0, 52 900]``) through
    ``B = 1e-4 B_4.10`` (I-24, I-25, I-26), square and invertible.  ``u_min = 0``
    lies on the box's boundary, so direct allocation answers ``u = 0`` whenever
    ``B^-1 nu_d`` has a negative entry (U-05).  Recommended allocator: ``"wls"``
    with actuator weights ``Wu = 1/u_max`` (the default preset; in raw
    ``Omega^2`` units ``||u||^2`` swamps the error term and the QP methods let
    the vehicle fall, as the thesis found, I-33).

    ## Action Space

    With an allocator (the default of ``gym.make``) the action is the virtual
    control ``nu_d``, bounded as the preset says (:mod:`allocenvs.envs._base`,
    "The action with an allocator").

    | Num | Action | Min (default) | Max (default) | Min, Max (thesis) | Unit |
    |-----|--------|---------------|---------------|-------------------|------|
    | 0 | T, total thrust | -9.209 | 27.63 | -Inf, Inf | N |
    | 1 | tau_phi, roll moment | -1.400 | 1.400 | -Inf, Inf | N m |
    | 2 | tau_theta, pitch moment | -1.400 | 1.400 | -Inf, Inf | N m |
    | 3 | tau_psi, yaw moment | -2.960 | 2.960 | -Inf, Inf | N m |

    Raw plant (``allocator=None``): the action is the actuator command ``u``,
    ``Box(0, 52900, (4,), float32)``:

    | Num | Actuator | Min | Max | Unit |
    |-----|----------|-----|-----|------|
    | 0-3 | Omega_1^2..Omega_4^2, rotor commands | 0 | 52900 | rad^2/s^2 |

    ## Observation Space

    ``Box(-inf, inf, (33,), float32)``, slices by name in :data:`OBS_INDEX`
    (``chi = (x, y, z, psi)``); Min and Max are the range each entry takes
    (the space itself is unbounded):

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0-2 | position x, y, z (inertial, z up) | -Inf | Inf | m |
    | 3-5 | Euler angles phi, theta, psi (ZYX, not wrapped) | -Inf | Inf | rad |
    | 6-8 | velocity (inertial) | -Inf | Inf | m/s |
    | 9-11 | body rates w_x, w_y, w_z | -Inf | Inf | rad/s |
    | 12-15 | rotor speeds Omega_1..Omega_4 (from rest or hover) | 0 | 230 | rad/s |
    | 16-19 | reference chi_d | -Inf | Inf | m, rad |
    | 20-23 | reference rate chi_d_dot | -Inf | Inf | m/s, rad/s |
    | 24-27 | reference acceleration chi_d_ddot | -Inf | Inf | m/s^2, rad/s^2 |
    | 28-31 | error chi_d - chi | -Inf | Inf | m, rad |
    | 32 | k_att, the bandwidth of the controller's phi/theta filters | 20 | 50 | 1/s |

    ``k_att`` is ten times the position bandwidth (30, 40, 50; §4.4): those
    filters act on the controller's own outer-loop output, so they belong to
    the controller, which reads their bandwidth here.

    ## Rewards

    ``reward = dt exp(-||p_d - p||^2 / (1 m)^2 - 0.1 (psi_d - psi)^2 / (1 rad)^2)``
    (term ``tracking``): in ``[0, dt]``, so ending early never pays (D-02).

    ## Starting State

    Trajectories 1-3: at rest at zero with the rotors stopped (U-16).
    ``"random"``: position in ``[-0.5, 0.5]^2 x [0, 1]`` m, yaw in
    ``[-0.5, 0.5]`` rad, rotors at hover speed, a random smooth reference (per
    axis a constant plus two sinusoids of up to 0.4 Hz) with ``k ~ U(2, 5)``.
    ``reset(options={"initial_state": x0})`` starts from any 16-entry state.

    ## Episode End

    Terminated when the state is not finite or (if ``terminate_on_divergence``)
    when the position error exceeds ``divergence_distance`` or ``|phi|`` or
    ``|theta|`` exceeds ``divergence_angle``; truncated at ``duration`` (10 s).

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 or "random"; the reset option overrides |
    | preset | "default" | "default" (physical inertia, gyroscopic signs) or "thesis" (I-30, I-31) |
    | control_dt, physics_dt | 0.001, 0.001 | s; physics_dt must divide control_dt |
    | duration | 10.0 | s |
    | params | None | a :class:`~allocenvs.plants.quadrotor.QuadrotorParams`, not the preset's |
    | rotor_dynamics, inertia, gyro_signs, ground | None | each replaces its field (of params) |
    | terminate_on_divergence | preset | default True, thesis False |
    | divergence_distance, divergence_angle | 5.0, pi/2 | m, rad |
    | render_mode | None | "human", "rgb_array" or "rgb_array_list" (top view) |

    The thrust the rotors realise, ``B Omega^2`` from the rotor speeds (which lag
    the command ``u``), is the property :attr:`rotor_thrust`, read at any step:
    ``info["vce"]`` stays eq. (2.56) on the command ``B u`` as in every env, and
    the same keys in ``info`` are what the native vector env gives too.

    ## Version History

    * v0: first version.
    """

    RECOMMENDED_ALLOCATOR: ClassVar[str] = "wls"
    OBS_INDEX: ClassVar[dict[str, slice]] = OBS_INDEX
    RESET_OPTIONS: ClassVar[tuple[str, ...]] = (
        "trajectory", "initial_state", "faults", "faults_known",
    )  # fmt: skip
    PRESETS: ClassVar[dict[str, Preset]] = {
        "default": Preset(
            "physical inertia and gyroscopic signs, actuators weighted by 1/u_max (I-33)",
            plant={"inertia": "physical", "gyro_signs": "physical"},  # I-30, I-31
            allocator_options={
                "wls": {"gamma": 1e6, "Wv": [1.0] * 4, "Wu": [1.0 / _U_MAX] * 4},
                "pdip": {"gamma": 1e4, "Wu": [1.0 / _U_MAX] * 4},
                "osqp": {"gamma": 1e6, "Wu": [1.0 / _U_MAX] * 4},
                "simplex": {"Wv": [1.0] * 4},
            },
        ),
        "thesis": Preset.literal(
            "Table 4.13's inertia, the printed gyroscopic signs, raw Omega^2 allocation",
            allocator_options={
                "wls": {"gamma": 1e6, "Wv": [1.0] * 4, "Wu": [1.0] * 4},
                "pdip": {"gamma": 1e4, "tol": 1e-4},
                "osqp": {"gamma": 1e6, "Wu": [1.0] * 4},
                "simplex": {"Wv": [1.0] * 4},
            },
            plant={"inertia": "thesis", "gyro_signs": "thesis"},
        ),
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        preset: str = "default",
        control_dt: float = 1e-3,
        physics_dt: float = 1e-3,
        duration: float = 10.0,
        params: plant.QuadrotorParams | None = None,
        rotor_dynamics: bool | None = None,
        inertia: Literal["thesis", "physical"] | tuple[float, float, float] | None = None,
        gyro_signs: Literal["physical", "thesis"] | None = None,
        ground: bool | None = None,
        terminate_on_divergence: bool | None = None,
        divergence_distance: float = 5.0,
        divergence_angle: float = math.pi / 2,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            preset, control_dt, physics_dt, duration, terminate_on_divergence, render_mode
        )
        self.params = self._plant_params(
            plant.QuadrotorParams, params, rotor_dynamics=rotor_dynamics, inertia=inertia,
            gyro_signs=gyro_signs, ground=ground,
        )  # fmt: skip
        self.divergence_distance = positive("divergence_distance", divergence_distance)
        self.divergence_angle = positive("divergence_angle", divergence_angle)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        self._u_min, self._u_max = self.params.u_min, self.params.u_max
        self._B = plant.effectiveness(self.params)
        self._B.setflags(write=False)
        self._p = self.params.as_array()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(_N_OBS,), dtype=np.float32)
        self._init_spaces()
        self.state = np.zeros(plant.N_STATE)
        self._buf = np.zeros(_N_OBS)
        self._table: ReferenceTable | None = None
        self._err2 = 0.0
        self.current_trajectory: int | str = trajectory
        self._ref_params: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None
        #: position/yaw reference-model bandwidth k_f1 = k_f2 of the current episode, 1/s
        self.bandwidth = TRAJECTORIES[1]
        #: bandwidth of the controller's phi/theta filters (observation entry 32), 1/s
        self.attitude_bandwidth = ATTITUDE_BANDWIDTH_RATIO * self.bandwidth

    # ------------------------------------------------------------------ task
    def _reset_task(self, options: dict[str, Any]) -> None:
        traj = options.get("trajectory", self.trajectory)
        self._check_trajectory(traj)
        self.current_trajectory = traj
        state = np.zeros(plant.N_STATE)
        if traj == "random":
            rng = self.np_random
            state[0:3] = rng.uniform([-0.5, -0.5, 0.0], [0.5, 0.5, 1.0])
            state[5] = rng.uniform(-0.5, 0.5)
            state[12:16] = math.sqrt(plant.hover_command(self.params)[0])
            self.bandwidth = float(rng.uniform(2.0, 5.0))
        else:
            self.bandwidth = TRAJECTORIES[int(traj)]
        if "initial_state" in options:
            from ..core.checks import array

            state = array("initial_state", options["initial_state"], (plant.N_STATE,))
        self._ref_params = self._random_reference(state) if traj == "random" else None
        self.attitude_bandwidth = ATTITUDE_BANDWIDTH_RATIO * self.bandwidth
        self.state = state
        # reference filters at rest at chi(0) (U-08); chi(0) = 0 for the thesis runs
        k = np.full(4, self.bandwidth)
        # (rows computed as the episode reaches them: the reset computes the first chunk)
        self._table = ReferenceTable(self._raw_reference, k, k, self.dt, chi0=state[[0, 1, 2, 5]],
                                     size_hint=self._n_steps + 1)  # fmt: skip
        self._buf[_K_ATT] = self.attitude_bandwidth
        self._err2 = _observe(self.state, self._table.row(0), self._buf)

    def _raw_reference(self, t: FloatArray) -> FloatArray:
        if self._ref_params is None:
            return reference_4_14(t)
        const, amp, freq, phase = self._ref_params
        arg = 2.0 * np.pi * t[:, None, None] * freq + phase  # (N, 4, 2)
        return const + (amp * np.sin(arg)).sum(axis=2)

    def _random_reference(
        self, state: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """A constant plus two sinusoids per axis; x, y, psi start at the vehicle's."""
        rng = self.np_random
        amp = rng.uniform(0.0, [[0.75], [0.75], [0.3], [0.4]], size=(4, 2))
        freq = rng.uniform(0.05, 0.4, size=(4, 2))
        phase = rng.uniform(0.0, 2.0 * np.pi, size=(4, 2))
        const = np.array([0.0, 0.0, rng.uniform(0.5, 1.5), 0.0])
        const[[0, 1, 3]] = state[[0, 1, 5]] - (amp * np.sin(phase)).sum(axis=1)[[0, 1, 3]]
        return const, amp, freq, phase

    def _advance(self, u: FloatArray) -> None:
        assert self._table is not None
        self.state, self._err2 = _advance_and_observe(
            self.state, u, self.dt, self._p, self.n_substeps, self._table.row(self._k + 1),
            self._buf,
        )  # fmt: skip

    def _observation(self) -> NDArray[np.float32]:
        return self._buf.astype(np.float32)

    @property
    def rotor_thrust(self) -> FloatArray:
        """The virtual control the rotors produce now, ``B Omega^2`` (N, N m x3), shape (4,).

        ``Omega`` are the rotor speeds of the state (entries 12-15): after a step,
        those at the end of its hold, which with the rotor lag (U-16) trail the
        command; ``info["nu"] = B u`` is the command's.  ``||nu_d - rotor_thrust||``
        is the VCE on the realised thrust (the reproduction's ``vce_rotor_*``
        columns).  With ``rotor_dynamics=False`` it equals ``info["nu"]`` (up to
        rounding).  An effectiveness fault reaches the rotors as a lower command,
        so the nominal ``B`` applies here.
        """
        w = self.state[plant.N_STATE - 4 :]
        return np.asarray(self._B @ (w * w), dtype=np.float64)

    def _reward(self) -> tuple[float, dict[str, float]]:
        e_psi = self._buf[31]
        r = self.dt * math.exp(-self._err2 - 0.1 * e_psi * e_psi)
        return r, {"tracking": r}

    def _diverged(self) -> bool:
        s, lim = self.state, self.divergence_angle
        return not (
            self._err2 <= self.divergence_distance**2 and abs(s[3]) <= lim and abs(s[4]) <= lim
        )

    def _tracking_error(self) -> float:
        return math.sqrt(self._err2)

    def _task_info(self) -> dict[str, Any]:
        b = self._buf
        return {
            "state": self.state.copy(),
            "reference": b[16:20].copy(),
            "reference_rate": b[20:24].copy(),
            "reference_acceleration": b[24:28].copy(),
            "tracking_error": self.last_step.tracking_error,
            "attitude_filter_bandwidth": self.attitude_bandwidth,
        }

    # ---------------------------------------------------------------- render
    def _render_scene(self) -> dict[str, Any]:
        assert self._table is not None
        path = self._table.rows(self._n_steps + 1)[:, 0:2]
        return {
            "xlim": (min(path[:, 0].min(), -1.0) - 0.5, max(path[:, 0].max(), 1.0) + 0.5),
            "ylim": (min(path[:, 1].min(), -1.0) - 0.5, max(path[:, 1].max(), 1.0) + 0.5),
            "title": f"Quadrotor ({self.preset}), trajectory {self.current_trajectory} (top view)",
            "path": path,
            "virtual_names": ["T", "tau_phi", "tau_theta", "tau_psi"],
        }

    def _render_frame(self) -> dict[str, Any]:
        s = self.state
        R = plant.rotation_matrix(s[3], s[4], s[5])
        arm = 3.0 * self.params.arm_length  # drawn 3x larger than life, to be visible
        rotors = np.array([[-arm, 0, 0], [0, -arm, 0], [arm, 0, 0], [0, arm, 0]]) @ R.T
        return {
            "position": s[:2].copy(),
            "body": rotors[:, :2] + s[:2],
            "reference": self._buf[16:18].copy(),
            "text": (
                f"t = {self.time:.2f} s, z = {s[2]:.2f} m, error = {math.sqrt(self._err2):.3f} m"
            ),
        }
