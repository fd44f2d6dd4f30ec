"""ROV LUMA tracking a circle in the horizontal plane (dissertation §3.2, §4.3)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..core.checks import positive
from ..core.jit import njit_cached
from ..core.spatial import wrap_angle
from ..plants import rov as plant
from ._base import FloatArray, Preset, RobotEnv
from .reference import ReferenceTable

__all__ = ["LAP_PERIOD", "OBS_INDEX", "TRAJECTORIES", "ROVEnv"]

#: circle radius A_n of eq. (4.8) per thesis trajectory (chi_d1, chi_d2, chi_d3)
TRAJECTORIES = {1: 2.1, 2: 2.5, 3: 2.8}
#: angular rate of the thesis circles, rad/s (eq. 4.8)
OMEGA = 0.4
#: constant heading reference of the thesis, rad (eq. 4.8)
PSI_R = 1.0
#: one lap of the thesis circles, s (eq. 4.8: 2 pi / 0.4 = 15.71 s)
LAP_PERIOD = 2.0 * math.pi / OMEGA
#: reference-model poles (k1, k2) per DoF [x, y, psi] (§4.3)
REFERENCE_POLES = ((6.0, 6.0, 1.0), (3.0, 3.0, 0.5))

#: slices of the observation vector by name
OBS_INDEX: dict[str, slice] = {
    "eta": slice(0, 3),
    "eta_dot": slice(3, 6),
    "nu_b": slice(6, 9),
    "reference": slice(9, 12),
    "reference_rate": slice(12, 15),
    "reference_acceleration": slice(15, 18),
    "error": slice(18, 21),
    "error_rate": slice(21, 24),
}
N_OBS = 24


@njit_cached
def _observe(x: np.ndarray, inertial: bool, row: np.ndarray, obs: np.ndarray) -> None:
    """Fill ``obs`` (layout of ``OBS_INDEX``) from the plant state and the reference row."""
    c = math.cos(x[2])
    s = math.sin(x[2])
    if inertial:
        xd, yd, pd = x[3], x[4], x[5]
        us, vs = c * xd + s * yd, -s * xd + c * yd
    else:
        us, vs = x[3], x[4]
        xd, yd, pd = c * us - s * vs, s * us + c * vs, x[5]
    obs[0] = x[0]
    obs[1] = x[1]
    obs[2] = wrap_angle(x[2])
    obs[3] = xd
    obs[4] = yd
    obs[5] = pd
    obs[6] = us
    obs[7] = vs
    obs[8] = pd
    for i in range(9):
        obs[9 + i] = row[i]
    for i in range(3):
        obs[18 + i] = row[i] - x[i]
        obs[21 + i] = row[3 + i] - obs[3 + i]
    # heading error wrapped to (-pi, pi]: the shortest turn (psi_r = 1 from 0 never wraps)
    obs[20] = wrap_angle(obs[20])


@njit_cached
def _advance_and_observe(
    x: np.ndarray,
    u: np.ndarray,
    dt: float,
    p: np.ndarray,
    n_sub: int,
    inertial: bool,
    row: np.ndarray,
    obs: np.ndarray,
) -> np.ndarray:
    """The plant's step and the new observation in one compiled call (the 1 kHz hot path)."""
    x_new = plant.step_unchecked(x, u, dt, p, n_sub)
    _observe(x_new, inertial, row, obs)
    return x_new


class ROVEnv(RobotEnv):
    r"""
    ## Description

    The ROV LUMA in the horizontal plane (x, y, yaw; roll, pitch, depth and the
    vertical thruster left out, §4.3) follows the circle of eq. (4.8),
    ``x_r = A_n cos(0.4 t)``, ``y_r = A_n sin(0.4 t)``, ``psi_r = 1``, filtered by
    the second-order reference model (eq. 3.41-3.43) with poles (6, 3) for x, y
    and (1, 0.5) for psi, from rest at the origin (U-08).  Plant:
    :mod:`allocenvs.plants.rov`, RK4 under a zero-order hold on the thrusts.
    The controller runs at the physics rate, 1 ms, by default: the thesis'
    0.05 s is its logging interval (D-01); ``control_dt=0.05`` gives the held
    loop.  The thesis preset reads Table 4.9's PD gains in force units
    (``gain_units``, U-31), the default preset in acceleration units.

    ## Allocation

    ``nu = [f_x, f_y, tau_psi]`` (N, N, N m) from the thrusts ``u = [f_1..f_4]``
    (N, each in ``[-10, 16]``): ``B`` (3 x 4) from the thruster geometry of
    Table 4.7 (I-15, I-16; ``B_variant="thesis_eq_4_4"`` gives the printed
    eq. 4.4).  ``nu`` is the body-frame wrench with the ``"default"`` preset and
    acts along the inertial axes with ``"thesis"`` (I-17).  Recommended
    allocator: ``"wls"`` with eq. (4.9)'s weights ``Wv = diag(10, 10, 25)``
    (the heading gets priority; lowest direction error among LP/QP, §4.3).

    ## Action Space

    With an allocator (the default of ``gym.make``) the action is the virtual
    control ``nu_d``, bounded as the preset says (:mod:`allocenvs.envs._base`,
    "The action with an allocator").

    | Num | Action | Min (default) | Max (default) | Min, Max (thesis) | Unit |
    |-----|--------|---------------|---------------|-------------------|------|
    | 0 | f_x, force along x | -73.54 | 73.54 | -Inf, Inf | N |
    | 1 | f_y, force along y | -65.05 | 82.02 | -Inf, Inf | N |
    | 2 | tau_psi, yaw moment | -23.53 | 26.72 | -Inf, Inf | N m |

    Raw plant (``allocator=None``): the action is the actuator command ``u``,
    ``Box(-10, 16, (4,), float32)``:

    | Num | Actuator | Min | Max | Unit |
    |-----|----------|-----|-----|------|
    | 0-3 | f_1..f_4, thruster forces | -10 | 16 | N |

    ## Observation Space

    ``Box(-inf, inf, (24,), float32)``, slices by name in :data:`OBS_INDEX`; Min
    and Max are the range each entry takes (the space itself is unbounded):

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0-2 | eta = [x, y, psi], psi wrapped | -Inf, -Inf, -pi | Inf, Inf, pi | m, m, rad |
    | 3-5 | eta_dot (inertial) | -Inf | Inf | m/s, m/s, rad/s |
    | 6-8 | nu_b = [u_s, v_s, r] (body frame, = J(psi)^T eta_dot) | -Inf | Inf | m/s, m/s, rad/s |
    | 9-11 | reference chi_d (psi_r not wrapped) | -Inf | Inf | m, m, rad |
    | 12-14 | reference rate chi_d_dot | -Inf | Inf | m/s, m/s, rad/s |
    | 15-17 | reference acceleration chi_d_ddot | -Inf | Inf | m/s^2, m/s^2, rad/s^2 |
    | 18-20 | error chi_d - eta (heading wrapped) | -Inf, -Inf, -pi | Inf, Inf, pi | m, m, rad |
    | 21-23 | error rate chi_d_dot - eta_dot | -Inf | Inf | m/s, m/s, rad/s |

    ## Rewards

    ``reward = dt exp(-(e_x^2 + e_y^2) / (1 m)^2 - psi_weight e_psi^2 / (1 rad)^2)``
    (term ``tracking``); in ``[0, dt]``, so ending early never pays (D-02).

    ## Starting State

    Trajectories 1-3: at rest at the origin (``eta = 0``, ``nu_b = 0``) with the
    reference model at rest there.  ``"random"``: at rest at
    ``(x, y) ~ U(-0.5, 0.5)^2``, ``psi ~ U(-pi, pi)``, a circle of radius
    ``U(1, 3)`` m, rate ``+-U(0.2, 0.5)`` rad/s, centre ``U(-1, 1)^2`` m, random
    phase, and ``psi_r = psi(0) + U(-pi, pi)``.

    ## Episode End

    Terminated when the state is not finite or (if ``terminate_on_divergence``)
    when the position error exceeds ``divergence_distance``; truncated at
    ``duration`` (60 s, §4.3).  The metrics skip the first 0.45 s
    (:attr:`METRIC_START`; §4.3 drops the first 9 samples of 0.05 s, U-07).

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (A_n = 2.1, 2.5, 2.8) or "random"; the reset option overrides |
    | preset | "default" | "default" (body-frame plant) or "thesis" (inertial_literal, I-17) |
    | params | None | :class:`~allocenvs.plants.rov.ROVParams` instead of the preset's plant |
    | B_variant | None | "geometry" or "thesis_eq_4_4" replaces its field (of params) |
    | control_dt | 0.001 | control period, s (D-01) |
    | physics_dt | 0.001 | RK4 step, s |
    | duration | 60.0 | s |
    | gain_units | preset | the classical PD's gain units, "acceleration" or "force" (U-31) |
    | psi_weight | 1.0 | weight of the heading error in the reward, m^2/rad^2 |
    | terminate_on_divergence | preset | default True, thesis False |
    | divergence_distance | 10.0 | m |
    | render_mode | None | "human", "rgb_array" or "rgb_array_list" |

    ## Version History

    * v0: first version.
    """

    RECOMMENDED_ALLOCATOR: ClassVar[str] = "wls"
    OBS_INDEX: ClassVar[dict[str, slice]] = OBS_INDEX
    #: metrics start here, s (the thesis drops its first 9 samples of 0.05 s, U-07)
    METRIC_START: ClassVar[float] = 0.45
    #: the thesis logged (and scored) every 0.05 s (D-01)
    METRIC_INTERVAL: ClassVar[float | None] = 0.05
    #: the units of Table 4.9's PD gains per preset, which the classical controller
    #: (``controller_for``) takes: force units reach the tables' magnitudes over the
    #: steady laps on the thesis plant (U-31)
    PRESET_GAIN_UNITS: ClassVar[dict[str, str]] = {"default": "acceleration", "thesis": "force"}
    PRESETS: ClassVar[dict[str, Preset]] = {
        # Forces (N) and the moment (N m) are of one order and u is in N, so the thesis
        # scaling is already well posed; the default keeps eq. (4.9)'s yaw priority for
        # every QP method (this library's PDIP takes Wv) and the library's tolerances.
        "default": Preset(
            "body-frame plant (I-17), the attainable demand box, termination on divergence",
            plant={"frame": "body", "B_variant": "geometry"},
            allocator_options={
                "wls": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
                "pdip": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
                "osqp": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
                "simplex": {"Wv": [1.0, 1.0, 1.0]},
            },
        ),
        "thesis": Preset.literal(
            "the literal inertial plant (I-17) and Table 4.9's allocators, raw demand",
            allocator_options={
                "wls": {
                    "gamma": 1e3,
                    "Wv": [10.0, 10.0, 25.0],
                    "Wu": [1.0] * 4,
                    "u_pref": [0.0] * 4,
                },
                # the thesis' PDIP has no weights (Table 4.9's W_v = I is formal, I-22)
                "pdip": {"gamma": 1e3, "tol": 1e-4, "u_pref": [0.0] * 4},
                "osqp": {
                    "gamma": 1e3,
                    "Wv": [10.0, 10.0, 25.0],
                    "Wu": [1.0] * 4,
                    "u_pref": [0.0] * 4,
                },
                "simplex": {"Wv": [1.0, 1.0, 1.0]},
            },
            plant={"frame": "inertial_literal", "B_variant": "geometry"},
        ),
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        preset: str = "default",
        B_variant: str | None = None,
        params: plant.ROVParams | None = None,
        control_dt: float = 1e-3,
        physics_dt: float = 1e-3,
        duration: float = 60.0,
        gain_units: str | None = None,
        psi_weight: float = 1.0,
        terminate_on_divergence: bool | None = None,
        divergence_distance: float = 10.0,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            preset, control_dt, physics_dt, duration, terminate_on_divergence, render_mode
        )
        params = self._plant_params(plant.ROVParams, params, B_variant=B_variant)
        self.params = params
        units = self.PRESET_GAIN_UNITS[preset] if gain_units is None else gain_units
        if units not in ("acceleration", "force"):
            raise ValueError(
                f"gain_units must be 'acceleration', 'force' or None (the preset's), "
                f"got {gain_units!r}"
            )
        #: the units of the classical controller's PD gains (U-31)
        self.gain_units = units
        self.psi_weight = positive("psi_weight", psi_weight)
        self.divergence_distance = positive("divergence_distance", divergence_distance)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        self.current_trajectory: int | str = trajectory
        self._u_min, self._u_max = params.u_min, params.u_max
        self._B = plant.effectiveness(params)
        self._B.setflags(write=False)
        self._p = params.as_array()
        self._inertial = params.frame == "inertial_literal"
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(N_OBS,), dtype=np.float32)
        self._init_spaces()
        self._x = np.zeros(plant.N_STATE)
        self._obs = np.zeros(N_OBS)
        self._circle = (TRAJECTORIES[1], OMEGA, 0.0, 0.0, 0.0, PSI_R)
        self._table: ReferenceTable | None = None

    @property
    def state(self) -> FloatArray:
        """Plant state (a copy): ``[x, y, psi, u_s, v_s, r]`` (body frame) or
        ``[x, y, psi, x_dot, y_dot, psi_dot]`` (inertial_literal); psi is not wrapped."""
        return self._x.copy()

    @property
    def lap_period(self) -> float:
        """One lap of the current circle, ``2 pi / |omega|`` s (:data:`LAP_PERIOD` for
        trajectories 1-3; a random task's own after its reset)."""
        return 2.0 * math.pi / abs(self._circle[1])

    def reference_rows(self, n: int) -> FloatArray:
        """The first ``n`` rows of the filtered reference of this episode (after a reset):
        row ``k`` is ``[chi_d, chi_d_dot, chi_d_ddot]`` at ``t = k control_dt``, what the
        observation shows at step ``k`` (read-only)."""
        if self._table is None:
            raise RuntimeError("reference_rows needs a reset first")
        if type(n) is not int or n < 1:
            raise ValueError(f"n must be a positive integer, got {n!r}")
        return self._table.rows(n)

    def reference_input(self, t: FloatArray) -> FloatArray:
        """``chi_r(t) = [x_r, y_r, psi_r]`` of the current task (eq. 4.8), before the filter."""
        a, w, cx, cy, phase, psi_r = self._circle
        t = np.asarray(t, dtype=np.float64)
        arg = w * t + phase
        return np.column_stack([cx + a * np.cos(arg), cy + a * np.sin(arg),
                                np.full(t.shape, psi_r)])  # fmt: skip

    # ------------------------------------------------------------------ task
    def _reset_task(self, options: dict[str, Any]) -> None:
        traj = options.get("trajectory", self.trajectory)
        self._check_trajectory(traj)
        self.current_trajectory = traj
        x0 = np.zeros(plant.N_STATE)
        if traj == "random":
            rng = self.np_random
            x0[:3] = [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-np.pi, np.pi)]
            sign = 1.0 if rng.uniform() < 0.5 else -1.0
            self._circle = (
                float(rng.uniform(1.0, 3.0)),
                sign * float(rng.uniform(0.2, 0.5)),
                float(rng.uniform(-1.0, 1.0)),
                float(rng.uniform(-1.0, 1.0)),
                float(rng.uniform(0.0, 2.0 * np.pi)),
                float(x0[2] + rng.uniform(-np.pi, np.pi)),
            )
        else:
            self._circle = (TRAJECTORIES[int(traj)], OMEGA, 0.0, 0.0, 0.0, PSI_R)
        self._x = x0
        # (rows computed as the episode reaches them: the reset computes the first chunk)
        self._table = ReferenceTable(self.reference_input, *REFERENCE_POLES, dt=self.dt,
                                     chi0=x0[:3], size_hint=self._n_steps + 1)  # fmt: skip
        _observe(self._x, self._inertial, self._table.row(0), self._obs)

    def _advance(self, u: FloatArray) -> None:
        assert self._table is not None
        self._x = _advance_and_observe(self._x, u, self.dt, self._p, self.n_substeps,
                                       self._inertial, self._table.row(self._k + 1),
                                       self._obs)  # fmt: skip

    def _observation(self) -> NDArray[np.float32]:
        return self._obs.astype(np.float32)

    def _position_error(self) -> float:
        ex, ey = self._obs[18:20].tolist()
        return math.hypot(ex, ey)

    def _reward(self) -> tuple[float, dict[str, float]]:
        ex, ey, epsi = self._obs[18:21].tolist()
        r = self.dt * math.exp(-(ex * ex + ey * ey + self.psi_weight * epsi * epsi))
        return r, {"tracking": r}

    def _diverged(self) -> bool:
        return not self._position_error() <= self.divergence_distance

    def _tracking_error(self) -> float:
        return self._position_error()

    def _task_info(self) -> dict[str, Any]:
        o = self._obs
        return {
            "state": self._x.copy(),
            "eta": o[0:3].copy(),
            "eta_dot": o[3:6].copy(),
            "nu_b": o[6:9].copy(),
            "reference": o[9:12].copy(),
            "reference_rate": o[12:15].copy(),
            "reference_acceleration": o[15:18].copy(),
            "reference_input": self._raw_now(),
            "tracking_error": self.last_step.tracking_error,
            "psi_error": float(o[20]),
        }

    def _raw_now(self) -> FloatArray:
        a, w, cx, cy, phase, psi_r = self._circle
        arg = w * self.time + phase
        return np.array([cx + a * math.cos(arg), cy + a * math.sin(arg), psi_r])

    # ---------------------------------------------------------------- render
    def _render_scene(self) -> dict[str, Any]:
        a, _, cx, cy, _, _ = self._circle
        th = np.linspace(0.0, 2.0 * np.pi, 181)
        path = np.column_stack([cx + a * np.cos(th), cy + a * np.sin(th)])
        lim = a + 1.5
        return {
            "xlim": (min(cx - lim, -1.0), max(cx + lim, 1.0)),
            "ylim": (min(cy - lim, -1.0), max(cy + lim, 1.0)),
            "title": f"ROV LUMA ({self.preset}), trajectory {self.current_trajectory}",
            "path": path,
            "virtual_names": ["f_x", "f_y", "tau_psi"],
        }

    def _render_frame(self) -> dict[str, Any]:
        x, y, psi = self._x[:3]
        c, s = math.cos(psi), math.sin(psi)
        # hull outline in the body frame; "forward" (all thrusters positive) is +y_body (§4.3)
        hull = np.array([[-0.3, -0.35], [0.3, -0.35], [0.3, 0.35], [0.0, 0.5], [-0.3, 0.35]])
        return {
            "position": self._x[:2].copy(),
            "body": hull @ np.array([[c, s], [-s, c]]) + [x, y],
            "reference": self._obs[9:11].copy(),
            "text": f"t = {self.time:.2f} s, |e_xy| = {self._position_error():.2f} m",
        }
