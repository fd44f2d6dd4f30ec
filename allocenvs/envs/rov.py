"""ROV LUMA tracking a circle in the horizontal plane (SPEC §4)."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..core.jit import njit_cached
from ..plants import rov as plant
from ._base import FloatArray, RobotEnv
from .reference import ReferenceModel

__all__ = ["OBS_INDEX", "TRAJECTORIES", "ROVEnv"]

#: circle radius A_n of eq. (4.8) per thesis trajectory (chi_d1, chi_d2, chi_d3)
TRAJECTORIES = {1: 2.1, 2: 2.5, 3: 2.8}
#: angular rate of the thesis circles, rad/s (eq. 4.8)
OMEGA = 0.4
#: constant heading reference of the thesis, rad (eq. 4.8)
PSI_R = 1.0
#: reference-model poles (k1, k2) per DoF [x, y, psi] (Table 4.9 text)
REFERENCE_POLES = ((6.0, 6.0, 1.0), (3.0, 3.0, 0.5))

#: slices of the observation vector, by name (see the class docstring)
OBS_INDEX: dict[str, slice] = {
    "eta": slice(0, 3),
    "eta_dot": slice(3, 6),
    "nu_b": slice(6, 9),
    "chi_d": slice(9, 12),
    "chi_d_dot": slice(12, 15),
    "chi_d_ddot": slice(15, 18),
    "error": slice(18, 21),
    "error_dot": slice(21, 24),
}
N_OBS = 24

_PRESET_OF_FRAME = {"body": "physical", "inertial_literal": "thesis"}


@njit_cached
def _wrap(a: float) -> float:
    """Angle in (-pi, pi]."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


@njit_cached
def _refresh(
    x: np.ndarray,
    inertial: bool,
    xin: np.ndarray,
    r: np.ndarray,
    ksum: np.ndarray,
    kprod: np.ndarray,
    obs: np.ndarray,
) -> None:
    """Fill ``obs`` (layout of ``OBS_INDEX``) from the plant state ``x`` and the filter ``xin``.

    The reference-model outputs use the reference ``r`` of the current time (SPEC §1.4).
    """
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
    obs[2] = _wrap(x[2])
    obs[3] = xd
    obs[4] = yd
    obs[5] = pd
    obs[6] = us
    obs[7] = vs
    obs[8] = pd
    for i in range(3):
        x1 = xin[i, 0]
        d1 = -ksum[i] * x1 + xin[i, 1]
        obs[9 + i] = x1
        obs[12 + i] = d1
        obs[15 + i] = -ksum[i] * d1 + kprod[i] * (r[i] - x1)
        obs[18 + i] = x1 - x[i]
        obs[21 + i] = d1 - obs[3 + i]
    # heading error wrapped to (-pi, pi]: the shortest turn (psi_r = 1 from 0 never wraps)
    obs[20] = _wrap(obs[20])


@njit_cached
def _advance_filter(xin: np.ndarray, phi: np.ndarray, gam: np.ndarray, r: np.ndarray) -> None:
    """``xin <- Phi xin + Gam r`` per DoF (the exact ZOH step of :class:`ReferenceModel`)."""
    for i in range(xin.shape[0]):
        a, b = xin[i, 0], xin[i, 1]
        xin[i, 0] = phi[i, 0, 0] * a + phi[i, 0, 1] * b + gam[i, 0] * r[i]
        xin[i, 1] = phi[i, 1, 0] * a + phi[i, 1, 1] * b + gam[i, 1] * r[i]


class ROVEnv(RobotEnv):
    r"""
    ## Description

    The ROV LUMA of the dissertation (§3.2, §4.3) in the horizontal plane
    (x, y, yaw psi; roll, pitch, depth and the vertical thruster are left
    out).  It must follow a circle, ``x_r = A_n cos(0.4 t)``,
    ``y_r = A_n sin(0.4 t)``, ``psi_r = 1`` (eq. 4.8), passed through the
    second-order reference model of SPEC §1.4 with poles (6, 3) for x and y
    and (1, 0.5) for psi, from rest at the origin.  The env owns the
    reference: the desired pose ``chi_d``, its rate and acceleration, and
    the tracking error are all in the observation, so a controller needs
    nothing else.  The plant (:mod:`allocenvs.plants.rov`) is integrated with
    RK4, ``n_sub`` = 5 sub-steps per control period, under a zero-order hold
    on the thruster forces.

    Two presets (SPEC §4.8): ``"physical"`` (default) is Fossen's planar
    body-frame model ``eta_dot = J(psi) nu_b``,
    ``M nu_b_dot + C(nu_b) nu_b = B sat(u)``; ``"thesis"`` is the literal
    inertial reading ``M chi_ddot = B sat(u)`` of eq. (3.25) that
    regenerates the rankings of Tables 4.10-4.12.  The matching control laws
    are :class:`agents.classical.rov_pd.ROVPDController`'s.

    ## Allocation

    Actuators ``u = [f_1, f_2, f_3, f_4]``, thruster forces in N, each in
    ``[-10, 16]`` (Table 4.9; the asymmetry is that of the propellers).
    Virtual control ``nu = [f_x, f_y, tau_psi] = B u`` (N, N, N m), with ``B``
    (3 x 4) built from the thruster geometry of Table 4.7 by (3.39)-(3.40):
    column ``i`` is ``[cos a_i, sin a_i, (R_i x P_i)_z]``, rank 3 (SPEC §4.3;
    ``B_variant="thesis_eq_4_4"`` gives the printed eq. (4.4), whose third
    row the geometry does not give, I-15).  ``B`` is constant.  Frame of
    ``nu``: with ``preset="physical"`` it is the body-frame wrench (surge,
    sway, yaw); with ``preset="thesis"`` the same numbers act along the
    inertial axes whatever the heading (the thesis' simplification).  The raw
    plant's action is ``u``; with ``allocator=...`` it is ``nu_d``.

    What the thesis settings do here (measured; ``tests/test_env_rov.py``):

    * The PD of SPEC §4.6 (``K_D = diag(60, 60, 95)``) is unstable when
      sampled at the thesis' ``dt = 0.05`` s: the held demand overshoots,
      the velocity loop's discrete pole is ``1 - K_D dt = -2`` (x, y) and
      ``-3.75`` (psi).  With unbounded thrusters the run diverges within a
      second; with the real ones the saturation bounds it, in a chattering
      limit cycle whose demand is hundreds of N (this, more than the start,
      is why the VCE averages are in the hundreds to thousands, I-19).
      ``dt <= 0.02`` s is stable; at 0.01 s and unbounded thrusters the
      error is the feedforward-hold error, ~2 mm.
    * On ``chi_d1`` with the physical preset, WLS, PDIP and the LP
      (Simplex) follow the circle (rms position error 0.26-0.36 m after
      5 s); the LP gives up the heading (rms 1.2 rad), as the thesis says
      it does on ``chi_d3``.
    * The DCA does **not** track ``chi_d1`` (thesis: it does).  After the
      saturated start the demand is ~300 times the attainable set; keeping
      its direction, the DCA delivers it scaled by ``a ~ 0.004``, i.e. a PD
      with gains ``a K_P``, ``a K_D`` whose natural frequency
      ``sqrt(a K_P) ~ 0.33`` rad/s is below the circle's 0.4 rad/s.  The
      vehicle circles ~85 deg behind the reference, the error stays ~A_n and
      keeps the demand large.  The error-minimising methods saturate each
      axis towards the target instead and recover after ~10 s.

    ## Action Space

    Raw plant: ``Box(-10, 16, (4,), float32)``, thruster forces in N,
    saturated by the plant.  With an allocator: ``[f_x, f_y, tau_psi]`` (see
    :class:`~allocenvs.envs.wrappers.AllocationWrapper`; the thesis runs use
    ``demand_bounds=None`` so that the demand is never clipped).

    ## Observation Space

    ``Box(-inf, inf, (24,), float32)``, physical units (slices by name in
    :data:`OBS_INDEX`):

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0 | x (inertial) | m |
    | 1 | y (inertial) | m |
    | 2 | psi, wrapped to (-pi, pi] | rad |
    | 3 | x_dot (inertial) | m/s |
    | 4 | y_dot (inertial) | m/s |
    | 5 | psi_dot | rad/s |
    | 6 | u_s, surge speed = (J(psi)^T eta_dot)_x | m/s |
    | 7 | v_s, sway speed = (J(psi)^T eta_dot)_y | m/s |
    | 8 | r, yaw rate (= psi_dot) | rad/s |
    | 9-11 | chi_d = [x_d, y_d, psi_d], reference-model output | m, m, rad |
    | 12-14 | chi_d_dot | m/s, m/s, rad/s |
    | 15-17 | chi_d_ddot | m/s^2, m/s^2, rad/s^2 |
    | 18-20 | e = chi_d - eta (heading part wrapped to (-pi, pi]) | m, m, rad |
    | 21-23 | e_dot = chi_d_dot - eta_dot | m/s, m/s, rad/s |

    Rows 6-8 are given in both presets (in ``"thesis"`` they are a rotation of
    the state, not the state).

    ## Rewards

    ``reward = -dt (e_x^2 + e_y^2 + psi_weight e_psi^2)`` after the step, with
    ``e`` the tracking error of rows 18-20; the terms are in
    ``info["reward_terms"]`` as ``position`` and ``heading``.  The thesis uses
    no reward (SPEC U-29).

    ## Starting State

    Trajectories 1-3: ``eta = 0``, ``nu_b = 0`` and the reference model at
    rest at the origin (SPEC §4.7, U-08), so ``chi_d(0) = 0``,
    ``chi_d_dot(0) = 0`` and ``chi_d_ddot(0) = [18 A_n, 0, 0.5]``.  For
    ``"random"`` (for RL): the vehicle at rest at ``(x, y) ~ U(-0.5, 0.5)^2``,
    ``psi ~ U(-pi, pi)``, the reference model at rest at that pose, and a
    circle of radius ``A ~ U(1, 3)`` m, rate ``omega ~ +-U(0.2, 0.5)`` rad/s,
    centre ``~ U(-1, 1)^2`` m, phase ``~ U(0, 2 pi)``, and ``psi_r = psi(0) +
    U(-pi, pi)`` (so the reference never asks for more than half a turn).

    ## Episode End

    Terminated when the state is not finite, or (if
    ``terminate_on_divergence``) when the position error
    ``||[e_x, e_y]||`` exceeds ``divergence_distance`` = 10 m, about four
    circle radii (a vehicle that far off has lost the circle; keep it
    ``False`` to regenerate the thesis tables, which include diverged runs).
    Truncated at 1200 steps (60 s, the thesis duration) by the registry.

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (A_n = 2.1, 2.5, 2.8; eq. 4.8) or "random" (*) |
    | preset | "physical" | "physical" (body) or "thesis" (inertial_literal), SPEC §4.8 (**) |
    | B_variant | None | "geometry" or "thesis_eq_4_4"; None keeps the preset's (geometry) |
    | params | None | a full :class:`~allocenvs.plants.rov.ROVParams` instead of preset/B_variant |
    | dt | 0.05 | control period, s (thesis) |
    | n_sub | 5 | RK4 sub-steps per period (SPEC §4.4) |
    | psi_weight | 1.0 | weight of the squared heading error in the reward, m^2/rad^2 |
    | terminate_on_divergence | True | end the episode when the vehicle is lost |
    | divergence_distance | 10.0 | m |
    | render_mode | None | "human" or "rgb_array" |

    (*) ``reset(options={"trajectory": k})`` overrides it.  (**) Inferred from
    ``params.frame`` when ``params`` is given (e.g. other thrust limits).

    ## Version History

    * v0: first version.
    """

    #: allocator options per preset and method (SPEC §2.6, Table 4.9, eq. 4.9)
    ALLOCATOR_PRESETS: ClassVar[dict[str, dict[str, dict[str, Any]]]] = {
        # Forces (N) and the moment (N m) are of one order and u is in N, so the thesis
        # scaling is already well posed; the default keeps its yaw priority (4.9) for
        # every QP method (the library's PDIP takes Wv) and the library's solver tolerances.
        "default": {
            "wls": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
            "pdip": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
            "osqp": {"gamma": 1e3, "Wv": [10.0, 10.0, 25.0]},
            "simplex": {"Wv": [1.0, 1.0, 1.0]},
        },
        "thesis": {
            "wls": {
                "gamma": 1e3,
                "Wv": [10.0, 10.0, 25.0],
                "Wu": [1.0, 1.0, 1.0, 1.0],
                "u_pref": [0.0, 0.0, 0.0, 0.0],
            },
            # the thesis' PDIP has no weights (Table 4.9's W_v = I is formal) and QCAT's tol
            "pdip": {"gamma": 1e3, "tol": 1e-4, "u_pref": [0.0, 0.0, 0.0, 0.0]},
            "osqp": {
                "gamma": 1e3,
                "Wv": [10.0, 10.0, 25.0],
                "Wu": [1.0, 1.0, 1.0, 1.0],
                "u_pref": [0.0, 0.0, 0.0, 0.0],
            },
            "simplex": {"Wv": [1.0, 1.0, 1.0]},
        },
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        preset: str | None = None,
        B_variant: str | None = None,
        params: plant.ROVParams | None = None,
        dt: float = 0.05,
        n_sub: int = 5,
        psi_weight: float = 1.0,
        terminate_on_divergence: bool = True,
        divergence_distance: float = 10.0,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(render_mode, terminate_on_divergence)
        if params is None:
            changes = {} if B_variant is None else {"B_variant": B_variant}
            params = plant.ROVParams.preset("physical" if preset is None else preset, **changes)
        else:
            if B_variant is not None:
                raise TypeError("give B_variant or params, not both (set params.B_variant)")
            implied = _PRESET_OF_FRAME[params.frame]
            if preset is not None and preset != implied:
                raise ValueError(
                    f"preset {preset!r} contradicts params.frame={params.frame!r} "
                    f"(which is preset {implied!r}); leave preset out when giving params"
                )
        self.params = params
        self.preset = _PRESET_OF_FRAME[params.frame]
        for name, value in (("dt", dt), ("psi_weight", psi_weight),
                            ("divergence_distance", divergence_distance)):  # fmt: skip
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        if isinstance(n_sub, bool) or int(n_sub) != n_sub or n_sub < 1:
            raise ValueError(f"n_sub must be a positive integer, got {n_sub!r}")
        self.dt = float(dt)
        self.n_sub = int(n_sub)
        self.psi_weight = float(psi_weight)
        self.divergence_distance = float(divergence_distance)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        self._u_min, self._u_max = params.u_min, params.u_max
        self._B = plant.effectiveness(params)
        self._B.setflags(write=False)
        self._p = params.as_array()
        self._inertial = params.frame == "inertial_literal"
        self._init_action_space()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(N_OBS,), dtype=np.float32)
        self.reference_model = ReferenceModel(*REFERENCE_POLES, dt=self.dt)
        # the exact ZOH transition of the reference model, applied in place on the hot path
        rm = self.reference_model
        self._phi, self._gam = rm._Phi, rm._Gam
        self._ksum, self._kprod = rm.k1 + rm.k2, rm.k1 * rm.k2
        self._x = np.zeros(plant.N_STATE)
        self._obs = np.zeros(N_OBS)
        self._r = np.zeros(3)
        self._circle = (TRAJECTORIES[1], OMEGA, 0.0, 0.0, 0.0, PSI_R)
        self._k = 0
        self._trail: list[FloatArray] = []

    @property
    def state(self) -> FloatArray:
        """Plant state (a copy): ``[x, y, psi, u_s, v_s, r]`` (physical) or
        ``[x, y, psi, x_dot, y_dot, psi_dot]`` (thesis); psi is not wrapped."""
        return self._x.copy()

    def reference_input(self, t: float) -> FloatArray:
        """``chi_r(t) = [x_r, y_r, psi_r]`` of the current task (eq. 4.8), before the filter."""
        a, w, cx, cy, phase, psi_r = self._circle
        return np.array([cx + a * math.cos(w * t + phase), cy + a * math.sin(w * t + phase), psi_r])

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
        self.reference_model.reset(x0[:3])
        self._k = 0
        self._r = self.reference_input(0.0)
        _refresh(self._x, self._inertial, self.reference_model.x, self._r,
                 self._ksum, self._kprod, self._obs)  # fmt: skip
        self._trail = [x0[:2].copy()]

    def _advance(self, u: FloatArray) -> None:
        self._x = plant._step_unchecked(self._x, u, self.dt, self._p, self.n_sub)
        # the filter advances with the reference of the step's start held (SPEC §1.4)
        _advance_filter(self.reference_model.x, self._phi, self._gam, self._r)
        self._k += 1
        a, w, cx, cy, phase, psi_r = self._circle
        arg = w * self._k * self.dt + phase
        r = self._r
        r[0] = cx + a * math.cos(arg)
        r[1] = cy + a * math.sin(arg)
        r[2] = psi_r
        _refresh(self._x, self._inertial, self.reference_model.x, r,
                 self._ksum, self._kprod, self._obs)  # fmt: skip
        if self.render_mode is not None:
            self._trail.append(self._x[:2].copy())

    def _observation(self) -> NDArray[np.float32]:
        return self._obs.astype(np.float32)

    def _position_error(self) -> float:
        return math.hypot(self._obs[18], self._obs[19])

    def _reward(self, u: FloatArray) -> tuple[float, dict[str, float]]:
        o = self._obs
        pos = -self.dt * (o[18] * o[18] + o[19] * o[19])
        head = -self.dt * self.psi_weight * o[20] * o[20]
        return pos + head, {"position": pos, "heading": head}

    def _diverged(self) -> bool:
        return self._position_error() > self.divergence_distance

    def _task_info(self) -> dict[str, Any]:
        o = self._obs
        return {
            "state": self._x.copy(),
            "eta": o[0:3].copy(),
            "eta_dot": o[3:6].copy(),
            "nu_b": o[6:9].copy(),
            "reference": o[9:12].copy(),
            "reference_dot": o[12:15].copy(),
            "reference_ddot": o[15:18].copy(),
            "reference_input": self._r.copy(),
            "tracking_error": self._position_error(),
            "psi_error": float(o[20]),
        }

    # ---------------------------------------------------------------- render
    def _render_setup(self) -> dict[str, Any]:
        a, _, cx, cy, _, _ = self._circle
        th = np.linspace(0.0, 2.0 * np.pi, 181)
        path = np.column_stack([cx + a * np.cos(th), cy + a * np.sin(th)])
        lim = a + 1.5
        return {
            "xlim": (min(cx - lim, -1.0), max(cx + lim, 1.0)),
            "ylim": (min(cy - lim, -1.0), max(cy + lim, 1.0)),
            "title": f"ROV LUMA ({self.preset}), trajectory {self.current_trajectory}",
            "path": path,
        }

    def _render_frame(self) -> dict[str, Any]:
        x, y, psi = self._x[:3]
        c, s = math.cos(psi), math.sin(psi)
        # hull outline in the body frame; "forward" (all thrusters positive) is +y_body (SPEC §4.3)
        hull = np.array([[-0.3, -0.35], [0.3, -0.35], [0.3, 0.35], [0.0, 0.5], [-0.3, 0.35]])
        body = hull @ np.array([[c, s], [-s, c]]) + [x, y]
        return {
            "trail": np.array(self._trail),
            "body": body,
            "reference": self._obs[9:11].copy(),
            "text": f"t = {self.time:.2f} s, |e_xy| = {self._position_error():.2f} m",
        }
