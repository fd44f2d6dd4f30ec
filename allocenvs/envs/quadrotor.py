"""Quadrotor tracking a 3-D parabola-shaped path at 1 kHz (SPEC §5)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, Literal

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from scipy.linalg import expm

from ..core.jit import njit_cached
from ..plants import quadrotor as plant
from ._base import FloatArray, RobotEnv

__all__ = [
    "OBS_INDEX",
    "OBS_NAMES",
    "TRAJECTORIES",
    "QuadrotorEnv",
    "reference_4_14",
    "reference_sequence",
]

#: reference-model bandwidth k_f1 = k_f2 of x, y, z, psi per thesis trajectory (SPEC §5.5)
TRAJECTORIES: dict[int, float] = {1: 3.0, 2: 4.0, 3: 5.0}
#: the phi/theta filters of the controller are ten times faster (30, 40, 50; SPEC §5.5)
ATTITUDE_BANDWIDTH_RATIO = 10.0

#: observation entries, in order (the table of :class:`QuadrotorEnv`)
OBS_NAMES: tuple[str, ...] = (
    *("x", "y", "z", "phi", "theta", "psi", "x_dot", "y_dot", "z_dot", "w_x", "w_y", "w_z"),
    *("Omega_1", "Omega_2", "Omega_3", "Omega_4"),
    *("x_d", "y_d", "z_d", "psi_d"),
    *("x_d_dot", "y_d_dot", "z_d_dot", "psi_d_dot"),
    *("x_d_ddot", "y_d_ddot", "z_d_ddot", "psi_d_ddot"),
    *("e_x", "e_y", "e_z", "e_psi"),
    "k_att",
)
#: name -> index into the observation
OBS_INDEX: dict[str, int] = {name: i for i, name in enumerate(OBS_NAMES)}
_N_OBS = len(OBS_NAMES)
_REF = slice(16, 28)  # chi_d, chi_d_dot, chi_d_ddot for (x, y, z, psi): one table row
_K_ATT = OBS_INDEX["k_att"]

# the registry's horizon (10 s): the reference table is computed in chunks of this length
_CHUNK_SECONDS = 10.0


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


def _zoh(k: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact ZOH transition ``(Phi, Gam)`` of the reference model (SPEC §1.4), per DoF.

    The same discretisation as :class:`~allocenvs.envs.reference.ReferenceModel`
    with ``k_f1 = k_f2 = k``.
    """
    phi = np.empty((k.size, 2, 2))
    gam = np.empty((k.size, 2))
    for i, ki in enumerate(k):
        s, p = 2.0 * ki, ki * ki
        E = expm(np.array([[-s, 1.0, 0.0], [-p, 0.0, p], [0.0, 0.0, 0.0]]) * dt)
        phi[i], gam[i] = E[:2, :2], E[:2, 2]
    return phi, gam


@njit_cached
def _filter(
    phi: np.ndarray, gam: np.ndarray, k: np.ndarray, r: np.ndarray, x: np.ndarray, out: np.ndarray
) -> None:
    """Run the reference models over ``r`` (N, d) from state ``x`` (d, 2), updated in place.

    Row ``j`` of ``out`` (N, 3 d) gets ``chi_d, chi_d_dot, chi_d_ddot`` read at the start of
    step ``j`` with ``r[j]`` (SPEC §1.4), then the state advances with ``r[j]`` held.
    """
    n, d = r.shape
    for j in range(n):
        for i in range(d):
            s, p = 2.0 * k[i], k[i] * k[i]
            x1, x2, rj = x[i, 0], x[i, 1], r[j, i]
            d1 = -s * x1 + x2
            out[j, i] = x1
            out[j, d + i] = d1
            out[j, 2 * d + i] = -s * d1 + p * (rj - x1)
            x[i, 0] = phi[i, 0, 0] * x1 + phi[i, 0, 1] * x2 + gam[i, 0] * rj
            x[i, 1] = phi[i, 1, 0] * x1 + phi[i, 1, 1] * x2 + gam[i, 1] * rj


def reference_sequence(
    r: NDArray[np.float64], k: float | NDArray[np.float64], dt: float, chi0: Any = 0.0
) -> FloatArray:
    """Reference-model outputs for a sampled reference ``r`` (N, d), shape (N, 3 d).

    Row ``j`` is ``[chi_d (d), chi_d_dot (d), chi_d_ddot (d)]`` at ``t = j dt``, exactly what
    :class:`~allocenvs.envs.reference.ReferenceModel` (``k_f1 = k_f2 = k``) gives when
    stepped with ``outputs(r[j])`` then ``advance(r[j])``, started at rest at ``chi0``.
    """
    r = np.ascontiguousarray(r, dtype=np.float64)
    d = r.shape[1]
    kk = np.broadcast_to(np.asarray(k, dtype=np.float64), (d,)).copy()
    phi, gam = _zoh(kk, dt)
    c = np.broadcast_to(np.asarray(chi0, dtype=np.float64), (d,))
    x = np.stack([c, 2.0 * kk * c], axis=1)
    out = np.empty((r.shape[0], 3 * d))
    _filter(phi, gam, kk, r, x, out)
    return out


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


class QuadrotorEnv(RobotEnv):
    """
    ## Description

    The "+" quadrotor of the dissertation (§3.3, §4.4; SPEC §5) must track the
    3-D parabola-shaped path of eq. (4.14), ``x_r = cos(2 pi t/3)``,
    ``y_r = sin(pi t/3)``, ``z_r = 1``, ``psi_r = 0``, filtered per degree of
    freedom by the second-order reference model (3.41)-(3.43) with poles
    ``k_f1 = k_f2`` = 3, 4 or 5 (trajectories 1, 2, 3).  The plant is
    :mod:`allocenvs.plants.quadrotor`: z up, ZYX Euler angles, gyroscopic
    rotor terms with physical signs (I-30) and first-order rotor dynamics
    (3.55), integrated by compiled RK4 under a zero-order hold on ``u``.  The
    control period and the physics step are both 1 ms (the dissertation's);
    ``physics_dt`` may sub-step a longer ``control_dt``.

    The reference table of the whole episode (the reference model is linear
    and its input known in advance) is computed at reset with the exact ZOH
    discretisation, so a step only copies one row; it is extended in 10 s
    chunks if an episode runs longer.

    ## Allocation

    Virtual control ``nu = [T, tau_phi, tau_theta, tau_psi]`` (N, N m, N m, N m);
    actuators ``u = [Omega_1^2, ..., Omega_4^2]`` in ``[0, 52 900]`` rad^2/s^2
    (``Omega_max`` = 230 rad/s).  ``B_phys = 1e-4 B_4.10`` (I-24: the printed
    (4.10) dropped MATLAB's "1.0e-04 x"), with ``k_t = 8.704e-5`` N s^2 (I-25),
    ``k_d = 1.399e-5`` N m s^2 (I-26) and ``l = 0.152`` m::

        B = [[k_t, k_t, k_t, k_t], [0, -l k_t, 0, l k_t],
             [l k_t, 0, -l k_t, 0], [-k_d, k_d, -k_d, k_d]]

    square and invertible (cond 9.3 after the 1e4 scaling).  Hover is
    ``u = M g / (4 k_t)`` = 25 077 per rotor (158.4 rad/s; T/W = 2.11).  Since
    ``u_min = 0`` lies on the boundary of the box, direct allocation returns
    ``u = 0`` whenever ``B^-1 nu_d`` has a negative entry (DE = 1, SPEC §2.1).
    VCE uses the commanded ``u``, not the lagged rotor speeds (SPEC §1.3).

    Allocator presets (``gym.make(..., allocator=..., allocator_preset=...)``):
    ``"default"`` normalises the actuators, ``Wu = 1/u_max`` per rotor for
    ``wls``, ``pdip`` and ``osqp`` (SPEC I-33), so the control term
    ``||Wu u||^2`` is O(1) and the demand term dominates; ``"thesis"`` keeps the
    raw settings of SPEC §2.6 (``wls`` ``gamma = 1e6``, ``Wu = Wv = I``; ``pdip``
    ``gamma = 1e4``, QCAT's ``tol = 1e-4``), where ``||u||^2`` ~ 2.5e9 at hover
    swamps ``gamma ||B u - nu_d||^2`` and the vehicle falls: the dissertation's
    "WLSAS and PDIP were not able to handle saturation".  ``simplex`` uses
    ``Wv = 1_4`` in both.  The thesis experiments feed the controller's raw
    demand, so replicate them with ``demand_bounds=None``.

    ## Action Space

    Raw plant: ``Box(0, 52900, (4,), float32)``, the rotor commands
    ``Omega_i^2`` in rad^2/s^2, saturated by the plant.  With an allocator:
    ``[T, tau_phi, tau_theta, tau_psi]`` (see
    :class:`~allocenvs.envs.wrappers.AllocationWrapper`).

    ## Observation Space

    ``Box(-inf, inf, (33,), float32)``; ``chi = (x, y, z, psi)``, ``chi_d`` the
    reference-model outputs of the current step (names in :data:`OBS_NAMES`):

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0-2 | position x, y, z (inertial, z up) | m |
    | 3-5 | Euler angles phi, theta, psi (ZYX, not wrapped) | rad |
    | 6-8 | velocity x_dot, y_dot, z_dot (inertial) | m/s |
    | 9-11 | body rates w_x, w_y, w_z | rad/s |
    | 12-15 | rotor speeds Omega_1..Omega_4 (for w_R = O1 - O2 + O3 - O4) | rad/s |
    | 16-19 | reference chi_d: x_d, y_d, z_d, psi_d | m, rad |
    | 20-23 | reference rate chi_d_dot | m/s, rad/s |
    | 24-27 | reference acceleration chi_d_ddot | m/s^2, rad/s^2 |
    | 28-31 | tracking error chi_d - chi: e_x, e_y, e_z, e_psi | m, rad |
    | 32 | k_att, bandwidth of the controller's phi/theta reference filters | 1/s |

    Entries 0-15 are the plant state.  Without rotor dynamics the rotor
    speeds are those in effect over the last step, ``sqrt(u_{k-1})``.
    ``k_att`` is 30, 40, 50 for trajectories 1, 2, 3 (ten times the position
    bandwidth; SPEC §5.5): the phi/theta filters act on the controller's own
    outer-loop output, so they belong to the controller, which reads their
    bandwidth here (it is also ``info["attitude_filter_bandwidth"]``).

    ## Rewards

    ``reward = dt (1 - ||p_d - p||^2 - 0.1 (psi_d - psi)^2)``, i.e. the terms
    ``alive = dt``, ``tracking = -dt ||p_d - p||^2`` and
    ``heading = -0.1 dt (psi_d - psi)^2`` in ``info["reward_terms"]`` (``p`` the
    position).  Scaled by ``dt`` so that the return does not depend on the
    rate; the alive term makes ending the episode early never pay while the
    position error is below 1 m.  The dissertation uses no reward.

    ## Starting State

    Trajectories 1-3: everything at rest at zero (``chi(0) = 0``, rotors
    stopped, ``Omega(0) = 0``; SPEC §5.7, U-16), reference filters at rest at
    ``chi(0)``.  ``"random"``: position uniform in ``[-0.5, 0.5]^2 x [0, 1]`` m,
    yaw in ``[-0.5, 0.5]`` rad, rotors at hover speed, and a random smooth
    reference (per axis a constant plus two sinusoids of up to 0.4 Hz; the
    bandwidth ``k`` uniform in [2, 5] with ``k_att = 10 k``).
    ``reset(options={"initial_state": x0})`` starts from any 16-entry state.

    ## Episode End

    Terminated when the state is not finite or, if ``terminate_on_divergence``,
    when the 3-D position error exceeds ``divergence_distance`` (5 m, more than
    twice the size of the path) or ``|phi|`` or ``|theta|`` exceeds
    ``divergence_angle`` (pi/2: the thrust no longer holds the altitude and the
    ZYX Euler rates become singular at ``theta = pi/2``).  Truncated at 10 000
    steps (10 s at 1 kHz, the thesis run) by the registry.  Regenerate the
    thesis tables with ``terminate_on_divergence=False``: they include
    diverged runs that ran to the end.

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (eq. 4.14, k = 3, 4, 5) or "random"; reset option overrides |
    | control_dt | 0.001 | control period (one env step), s |
    | physics_dt | 0.001 | RK4 step, s; must divide ``control_dt`` |
    | params | QuadrotorParams() | plant parameters (Table 4.13 with SPEC §5.2) |
    | rotor_dynamics | None | override ``params.rotor_dynamics``: lag (3.55) or instant |
    | inertia | None | override ``params.inertia``: "thesis" or "physical" (I-31) |
    | gyro_signs | None | override ``params.gyro_signs``: "physical" or "thesis" (I-30) |
    | ground | None | override ``params.ground`` (clamp z >= 0) |
    | terminate_on_divergence | True | end the episode when the vehicle is lost |
    | divergence_distance | 5.0 | m, 3-D position error |
    | divergence_angle | pi/2 | rad, roll or pitch |
    | render_mode | None | "human" or "rgb_array" (top view) |

    ## Replication notes

    Qualitative, as SPEC §5.8 and §10 expect.  With
    ``agents.classical.quadrotor_backstepping.QuadrotorController``, the raw
    demand (``demand_bounds=None``) and 10 s runs, reproduced are: the LP
    ("simplex") is robust and its VCE max grows with the trajectory (1.41,
    6.66, 17.27; rms error 0.05, 0.13, 0.21 m); DCA has DE max = 1 from its
    ``u = 0`` answers (the thesis' "null vector"); "none" (clipped
    ``B^-1 nu_d``) diverges on trajectories 2 and 3; WLS and PDIP with the
    ``"thesis"`` preset let the vehicle fall on every trajectory (VCE max
    5.3e3 and 1.4e3), and with the ``"default"`` preset track like the LP
    (VCE max 1.30 on trajectory 1).

    Not reproduced, and why:

    * "none" on trajectory 1 and DCA on trajectory 3 stay stable (rms 0.09
      and 0.26 m); the thesis reports divergence.  Saturation here is brief
      (the start, where ``x_d_ddot(0) = k^2`` asks for a large tilt), and the
      tilt-compensated altitude law (I-35) holds the height through it.
      Whether the thesis' runs diverged depends on items it does not give
      (its altitude law is dimensionally wrong and has no gains, I-35; the
      rotor start and Q_i, U-16; attitude-command clipping, U-17): neither
      the literal altitude law (``altitude_law="thesis_literal"``, which
      tracks z poorly but stays stable) nor the thesis' gyroscopic signs
      make these runs diverge.
    * The thesis' average VCEs (3.19 LP, 4.7-6.9 DCA) are 100-1000 times
      ours (0.005-0.25): here the demand is attainable except in short
      bursts, so the VCE is zero most of the time.  The thesis' maxima (7.5,
      15, 26 LP) are 1.5-5 times larger.  Which part of its loop kept
      the demand outside the attainable set is not recoverable from the text.

    ## Version History

    * v0: first version.
    """

    #: allocator options per preset and method (SPEC §2.6, U-12, U-13, I-33)
    RESET_OPTIONS: ClassVar[tuple[str, ...]] = ("trajectory", "initial_state")
    ALLOCATOR_PRESETS: ClassVar[dict[str, dict[str, dict[str, Any]]]] = {
        "default": {
            "wls": {"gamma": 1e6, "Wv": [1.0] * 4, "Wu": [1.0 / 52900.0] * 4},
            "pdip": {"gamma": 1e4, "Wu": [1.0 / 52900.0] * 4},
            "osqp": {"gamma": 1e6, "Wu": [1.0 / 52900.0] * 4},
            "simplex": {"Wv": [1.0] * 4},
        },
        "thesis": {
            "wls": {"gamma": 1e6, "Wv": [1.0] * 4, "Wu": [1.0] * 4},
            "pdip": {"gamma": 1e4, "tol": 1e-4},
            "osqp": {"gamma": 1e6, "Wu": [1.0] * 4},
            "simplex": {"Wv": [1.0] * 4},
        },
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        control_dt: float = 1e-3,
        physics_dt: float = 1e-3,
        params: plant.QuadrotorParams | None = None,
        rotor_dynamics: bool | None = None,
        inertia: Literal["thesis", "physical"] | tuple[float, float, float] | None = None,
        gyro_signs: Literal["physical", "thesis"] | None = None,
        ground: bool | None = None,
        terminate_on_divergence: bool = True,
        divergence_distance: float = 5.0,
        divergence_angle: float = math.pi / 2,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(render_mode, terminate_on_divergence)
        overrides: dict[str, Any] = {
            name: value
            for name, value in (
                ("rotor_dynamics", rotor_dynamics),
                ("inertia", inertia),
                ("gyro_signs", gyro_signs),
                ("ground", ground),
            )
            if value is not None
        }
        base = plant.QuadrotorParams() if params is None else params
        self.params = dataclasses.replace(base, **overrides) if overrides else base
        for name, value in (("control_dt", control_dt), ("physics_dt", physics_dt)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        n_sub = round(control_dt / physics_dt)
        if n_sub < 1 or abs(n_sub * physics_dt - control_dt) > 1e-9 * control_dt:
            raise ValueError(
                f"physics_dt must divide control_dt, got control_dt={control_dt!r} and "
                f"physics_dt={physics_dt!r} (ratio {control_dt / physics_dt:.6g})"
            )
        for name, value in (
            ("divergence_distance", divergence_distance),
            ("divergence_angle", divergence_angle),
        ):
            if not (value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")
        self.dt = float(control_dt)
        self.physics_dt = self.dt / n_sub
        self._n_sub = int(n_sub)
        self.divergence_distance = float(divergence_distance)
        self.divergence_angle = float(divergence_angle)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        self._u_min, self._u_max = self.params.u_min, self.params.u_max
        self._B = plant.effectiveness(self.params)
        self._p = self.params.as_array()
        self._init_action_space()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(_N_OBS,), dtype=np.float32)
        self.state = np.zeros(plant.N_STATE)
        self._buf = np.zeros(_N_OBS)
        self._table = np.zeros((1, 12))
        self._k = 0
        self._err2 = 0.0
        self._trail: list[FloatArray] = []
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
            x0 = np.array(options["initial_state"], dtype=np.float64)
            if x0.shape != (plant.N_STATE,) or not np.all(np.isfinite(x0)):
                raise ValueError(
                    f"initial_state must be {plant.N_STATE} finite numbers, got shape {x0.shape}"
                )
            state = x0
        self._ref_params = self._random_reference(state) if traj == "random" else None
        self.attitude_bandwidth = ATTITUDE_BANDWIDTH_RATIO * self.bandwidth
        self.state = state
        # reference filters at rest at chi(0) (SPEC §1.4 [D]); chi(0) = 0 for the thesis runs
        chi0 = state[[0, 1, 2, 5]]
        self._chunk = round(_CHUNK_SECONDS / self.dt) + 1
        self._phi, self._gam = _zoh(np.full(4, self.bandwidth), self.dt)
        self._kvec = np.full(4, self.bandwidth)
        self._x_ref = np.stack([chi0, 2.0 * self.bandwidth * chi0], axis=1)
        self._table = self._compute_table(0, self._chunk)
        self._k = 0
        self._buf[_K_ATT] = self.attitude_bandwidth
        self._err2 = _observe(self.state, self._table[0], self._buf)
        self._trail = [self.state[:3].copy()]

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

    def _compute_table(self, start: int, n: int) -> FloatArray:
        """Reference rows ``start .. start + n - 1``, continuing the filter state."""
        t = (start + np.arange(n, dtype=np.float64)) * self.dt
        r = np.ascontiguousarray(self._raw_reference(t))
        out = np.empty((n, 12))
        _filter(self._phi, self._gam, self._kvec, r, self._x_ref, out)
        out.flags.writeable = False  # info["reference"] is a view into it
        return out

    def _advance(self, u: FloatArray) -> None:
        self.state = plant._step_unchecked(self.state, u, self.dt, self._p, self._n_sub)
        self._k += 1
        if self._k >= self._table.shape[0]:
            more = self._compute_table(self._table.shape[0], self._chunk)
            self._table = np.concatenate([self._table, more])
            self._table.flags.writeable = False
        self._err2 = _observe(self.state, self._table[self._k], self._buf)
        if self.render_mode is not None:
            self._trail.append(self.state[:3].copy())

    def _observation(self) -> NDArray[np.float32]:
        return self._buf.astype(np.float32)

    def _reward(self, u: FloatArray) -> tuple[float, dict[str, float]]:
        e_psi = self._buf[31]
        terms = {
            "alive": self.dt,
            "tracking": -self.dt * self._err2,
            "heading": -0.1 * self.dt * e_psi * e_psi,
        }
        return terms["alive"] + terms["tracking"] + terms["heading"], terms

    def _diverged(self) -> bool:
        s, lim = self.state, self.divergence_angle
        return self._err2 > self.divergence_distance**2 or abs(s[3]) > lim or abs(s[4]) > lim

    def _task_info(self) -> dict[str, Any]:
        row = self._table[self._k]
        return {
            "state": self.state.copy(),
            "reference": row[0:4],
            "reference_rate": row[4:8],
            "reference_acceleration": row[8:12],
            "tracking_error": math.sqrt(self._err2),
            "attitude_filter_bandwidth": self.attitude_bandwidth,
        }

    # ---------------------------------------------------------------- render
    def _render_setup(self) -> dict[str, Any]:
        path = self._table[:, 0:2]
        return {
            "xlim": (min(path[:, 0].min(), -1.0) - 0.5, max(path[:, 0].max(), 1.0) + 0.5),
            "ylim": (min(path[:, 1].min(), -1.0) - 0.5, max(path[:, 1].max(), 1.0) + 0.5),
            "title": f"Quadrotor, trajectory {self.current_trajectory} (top view)",
            "points": None,
            "path": path,
        }

    def _render_frame(self) -> dict[str, Any]:
        s = self.state
        R = plant.rotation_matrix(s[3], s[4], s[5])
        arm = 3.0 * self.params.arm_length  # drawn 3x larger than life, to be visible
        rotors = np.array([[-arm, 0, 0], [0, -arm, 0], [arm, 0, 0], [0, arm, 0]]) @ R.T
        body = rotors[:, :2] + s[:2]
        return {
            "trail": np.array(self._trail)[:, :2],
            "body": body,
            "reference": self._table[self._k, 0:2],
            "text": (
                f"t = {self.time:.2f} s, z = {s[2]:.2f} m, error = {math.sqrt(self._err2):.3f} m"
            ),
        }
