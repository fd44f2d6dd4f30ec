"""Two cooperating UR5 arms carrying a box, load sharing in the action path (§3.4, §4.5).

One unit, though past 400 lines: the env class alone, about a third of it its
Gymnasium docstring (the observation, action and argument tables); the arms'
kinematics, dynamics and control law live in ``plants/ur5.py``,
``plants/grasped_object.py``, ``envs/arm_stack.py`` and ``envs/reference.py``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, Literal

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from ..allocation.sla import share_weights
from ..core import spatial
from ..core.checks import positive
from ..core.spatial import grasp_matrix
from ..plants import grasped_object as obj_plant
from ..plants import ur5
from ..plants.grasped_object import payload_wrench_bounds
from . import arm_stack
from ._base import FloatArray, Preset, RobotEnv
from .arm_stack import CoopControlParams
from .reference import OMEGA_N
from .reference import harmonic as _harmonic
from .reference import thesis_trajectory as _thesis_trajectory

__all__ = [
    "CHI_C0",
    "OBS_INDEX",
    "Q0",
    "CoopControlParams",
    "CoopManipulatorsEnv",
]

#: initial object position chi_c(0) (differs from p_d(0) of (4.16) by 10.4 cm, I-47)
CHI_C0 = np.array([0.0, 0.1566, 0.4804])
#: initial joint angles (U-22: the IK of the grasp at chi_c(0), elbow up, to the last digit);
#: construction runs the IK from them (which returns them unchanged: their pose error is
#: below its 1e-13 stopping test), and the random tasks' IK starts from them
Q0 = np.array(
    [
        [-2.937187052762229, -1.9019886081061659, 1.686200583635948,
         0.21578802447021472, 1.775201927622461, -1.5707963267948974],
        [-1.0427689716451947, -1.9019886081061859, 1.6862005836359713,
         0.21578802447010859, 0.528027355149702, 1.570796326794988],
    ]
)  # fmt: skip
#: UR5 bases: UR5_1 at (-0.4, 0, 0), UR5_2 at (+0.4, 0, 0) (§4.5), identity orientation (U-21)
BASES = ((-0.4, 0.0, 0.0), (0.4, 0.0, 0.0))

#: slices of the observation vector by name
OBS_INDEX: dict[str, slice] = {
    "position": slice(0, 3),
    "orientation": slice(3, 6),
    "velocity": slice(6, 9),
    "angular_velocity": slice(9, 12),
    "reference": slice(12, 15),
    "reference_rate": slice(15, 18),
    "reference_acceleration": slice(18, 21),
    "reference_orientation": slice(21, 24),
    "reference_angular_velocity": slice(24, 27),
    "reference_angular_acceleration": slice(27, 30),
    "position_error": slice(30, 33),
    "orientation_error": slice(33, 36),
    "contact_wrench_1": slice(36, 42),
    "contact_wrench_2": slice(42, 48),
}


def _ik(
    p_c: FloatArray, R_c: FloatArray, arms: list[ur5.UR5Params], objp: obj_plant.ObjectParams
) -> FloatArray:
    """Joint angles (2, 6) that put each flange on its grasp frame, by IK from :data:`Q0`."""
    g, R_g = obj_plant.grasp_frames(p_c, R_c, objp)
    out = np.empty((len(arms), 6))
    for k, arm in enumerate(arms):
        try:
            out[k] = ur5.inverse_kinematics(g[k], R_g[k], arm, Q0[k])
        except ValueError as exc:
            raise ValueError(
                f"no grasp configuration for arm {k + 1} with the object at {p_c.tolist()} "
                f"({exc}); it is outside the workspace"
            ) from None
    return out


_QP_SHARES = share_weights((0.6, 0.4)).tolist()


class CoopManipulatorsEnv(RobotEnv):
    """
    ## Description

    Two UR5 arms (dissertation §3.4, §4.5) hold a 7 kg, 0.2 m cube by opposite
    faces through a 6-D grasp spring-damper (U-23) and carry it along the
    desired trajectory of eq. (4.16).  The bases are at ``(-0.4, 0, 0)`` (UR5_1)
    and ``(+0.4, 0, 0)`` (UR5_2).  Each 10 ms step, each arm's wrench command
    goes through the impedance / CLIK / 1 kHz computed-torque stack of
    :mod:`allocenvs.envs.arm_stack`.  The scheme is the dissertation's
    position-based impedance: the commands move the end-effector references by
    ``K_d^-1 h_i`` (about 8.2 cm up for UR5_1 and 5.5 cm for UR5_2 under the
    box's weight), so the box rides above ``p_d``.

    ## Allocation

    ``nu = h_c`` (6): the net wrench on the box about its centre ``[f; n]``
    (N, N m, world frame); ``u = h = [h_1; h_2]`` (12): the wrench each end
    effector is commanded to exert on the box at its grasp point.
    ``B = G(R_c)``, the grasp matrix (4.15) at the measured orientation, 6 x 12
    and time-varying (the allocator is updated every step).  Actuator limits
    per arm and axis from the UR5's rated 5 kg payload (D-04): forces
    ``|f_j| <= 49.05`` N, torques ``|n_j| <= 4.905`` N m (``payload`` and
    ``payload_lever_arm`` change them).  Recommended allocator: ``"sla"``
    (static load allocation, eq. 3.119) with shares ``(0.6, 0.4)``, UR5_1
    taking 60 %; the QP allocators with ``Wu = share_weights(shares)`` share the
    load the same way while the limits are slack and respect them when they bind.

    ## Action Space

    With an allocator (the default of ``gym.make``) the action is the virtual
    control ``nu_d``, bounded as the preset says (:mod:`allocenvs.envs._base`,
    "The action with an allocator").  ``B = G(R_c)`` changes with the box's
    orientation; the box is that of ``G(I)``, the starting orientation.

    | Num | Action | Min (default) | Max (default) | Min, Max (thesis) | Unit |
    |-----|--------|---------------|---------------|-------------------|------|
    | 0-2 | f_c, net force on the box (world frame) | -196.2 | 196.2 | -Inf, Inf | N |
    | 3 | n_c,x, moment about the box centre | -19.62 | 19.62 | -Inf, Inf | N m |
    | 4-5 | n_c,y, n_c,z, moments about the box centre | -39.24 | 39.24 | -Inf, Inf | N m |

    Raw plant (``allocator=None``): the action is the actuator command ``u``,
    ``Box(-b, b, (12,), float32)``:

    | Num | Actuator | Min | Max | Unit |
    |-----|----------|-----|-----|------|
    | 0-2 | f_1, force of end effector 1 on the box | -49.05 | 49.05 | N |
    | 3-5 | n_1, moment of end effector 1 on the box | -4.905 | 4.905 | N m |
    | 6-8 | f_2, force of end effector 2 on the box | -49.05 | 49.05 | N |
    | 9-11 | n_2, moment of end effector 2 on the box | -4.905 | 4.905 | N m |

    ## Observation Space

    ``Box(-inf, inf, (48,), float32)``, slices by name in :data:`OBS_INDEX`;
    orientations are rotation vectors (``log`` of the rotation, ``|w| <= pi``).
    Min and Max are the range each entry takes (the space itself is unbounded):

    | Num | Observation | Min | Max | Unit |
    |-----|-------------|-----|-----|------|
    | 0-2 | box position ``p_c`` | -Inf | Inf | m |
    | 3-5 | box orientation ``log(R_c)`` | -pi | pi | rad |
    | 6-8 | box velocity | -Inf | Inf | m/s |
    | 9-11 | box angular velocity | -Inf | Inf | rad/s |
    | 12-14 | reference position ``p_d`` | -Inf | Inf | m |
    | 15-17 | reference velocity | -Inf | Inf | m/s |
    | 18-20 | reference acceleration | -Inf | Inf | m/s^2 |
    | 21-23 | reference orientation ``log(R_d)`` (0 for the thesis tasks) | -pi | pi | rad |
    | 24-26 | reference angular velocity | -Inf | Inf | rad/s |
    | 27-29 | reference angular acceleration | -Inf | Inf | rad/s^2 |
    | 30-32 | position error ``p_d - p_c`` | -Inf | Inf | m |
    | 33-35 | orientation error ``log(R_d R_c^T)`` | -pi | pi | rad |
    | 36-41 | measured wrench of end effector 1 on the box ``h_f,1`` | -Inf | Inf | N, N m |
    | 42-47 | measured wrench of end effector 2 on the box ``h_f,2`` | -Inf | Inf | N, N m |

    ## Rewards

    ``reward = dt exp(-(|p_d - p_c| / 0.05 m)^2 - (|log(R_d R_c^T)| / 0.1 rad)^2
    - w_I (|h_I| / 100 N)^2)``, ``w_I = internal_weight`` (term ``tracking``;
    ``h_I`` the internal wrench): in ``[0, dt]``, so ending early never pays (D-02).

    ## Starting State

    The arms hold the box at rest at ``chi_c(0) = (0, 0.1566, 0.4804)`` m,
    ``R_c = I``, springs unstretched, joint angles from the IK of the grasp
    (U-22).  ``p_d(0)`` of (4.16) differs from ``chi_c(0)`` by 10.4 cm (I-47): the
    run starts with the transient of Fig. 4.33.  ``"random"``: a random
    harmonic trajectory inside the thesis envelope (centre ``[-0.03, 0.03] x
    [-0.15, -0.05] x [0.35, 0.45]`` m, amplitudes up to ``(0.03, 0.3, 0.2)`` m,
    ``omega`` in ``[2pi/6, 2pi/3]``), the box within 0.1 m of its start, redrawn
    until both arms reach it.  ``"hold"``: stay at ``chi_c(0)``.

    ## Episode End

    Terminated when the state is not finite, or (``terminate_on_divergence``)
    when the box is ``divergence_distance`` from ``p_d`` or a grasp spring is
    stretched beyond ``grasp_loss_distance`` (the grasp is lost); truncated at
    ``duration`` (10 s).

    ## Info

    Beyond the keys of :class:`~allocenvs.envs._base.RobotEnv`:
    ``contact_wrenches`` (2, 6); ``internal_wrench``, the x force and three
    torques of end effector 1's part of ``(I - G^+ G) h_f`` (eq. 3.94;
    ``h_I,x > 0`` squeezes); ``internal_wrench_full`` (2, 6);
    ``internal_moment``, ``Delta x f_d`` (eq. 3.121, the allocator's shares if
    it has any, else ``shares``); ``allocation_consistency``
    ``|G u - G h_f|``; ``joint_torques`` (2, 6); ``torque_clipped`` (1 ms
    samples with a clipped torque); ``impedance_deviation`` (2, 6);
    ``object_pose_error`` (6); ``ee_positions``, ``ee_references``,
    ``ee_desired`` (2, 3); ``grasp_stretch`` (2); ``joint_positions`` (2, 6).

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (omega_n = 2pi/5, 2pi/4, 2pi/3), "random" or "hold" |
    | preset | "default" | "default" (joint torque limits) or "thesis" (none, as in §4.5) |
    | shares | (0.6, 0.4) | shares for the ``internal_moment`` diagnostic without an SLA |
    | contact | ContactParams() | grasp stiffness and damping |
    | grasp | None | "bilateral", "unilateral" (eq. 3.88 on the normal), None: ``contact``'s |
    | torque_limit | None | clip the joint torques to ``UR5Params.tau_max``; None: the preset's |
    | payload, payload_lever_arm | 5.0, 0.1 | kg, m: the per-arm wrench limits |
    | control | CoopControlParams() | impedance, CLIK and PID gains (Tables 4.20, 4.21) |
    | object_params | ObjectParams() | the box (Table 4.19) |
    | control_dt, physics_dt | 0.01, 0.001 | control period and 1 kHz plant/torque step, s |
    | duration | 10.0 | s |
    | internal_weight | 0.1 | weight of the internal wrench in the reward |
    | terminate_on_divergence | preset | default True, thesis False |
    | divergence_distance, grasp_loss_distance | 0.5, 0.05 | m |
    | render_mode | None | "human", "rgb_array" or "rgb_array_list" (side view, y-z) |

    ## Version History

    * v0: first version.
    """

    RECOMMENDED_ALLOCATOR: ClassVar[str] = "sla"
    #: every method, sla (one block of 6 columns per arm) included
    ALLOCATORS: ClassVar[tuple[str, ...]] = (*RobotEnv.ALLOCATORS, "sla")
    OBS_INDEX: ClassVar[dict[str, slice]] = OBS_INDEX
    time_varying_effectiveness: ClassVar[bool] = True
    TASKS: ClassVar[tuple[Any, ...]] = (1, 2, 3, "random", "hold")
    _ALLOC: ClassVar[dict[str, dict[str, Any]]] = {
        "sla": {"shares": (0.6, 0.4)},
        # balance the effort in units of each limit (forces and torques differ 10x, D-04)
        "linf": {"Wu": (1.0 / np.tile(payload_wrench_bounds(), 2)).tolist()},
        "wls": {"gamma": 1e6, "Wu": _QP_SHARES},
        "osqp": {"gamma": 1e6, "Wu": _QP_SHARES},
        "pdip": {"gamma": 1e6, "Wu": _QP_SHARES, "tol": 1e-8},
    }
    PRESETS: ClassVar[dict[str, Preset]] = {
        "default": Preset(
            "UR5 joint torque limits, the attainable demand box, termination when the box is lost",
            plant={"torque_limit": True},
            allocator_options=_ALLOC,
        ),
        "thesis": Preset.literal(
            "no joint torque limits (§4.5 has none), raw demand, runs to the end",
            allocator_options=_ALLOC,
            plant={"torque_limit": False},
        ),
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        preset: str = "default",
        shares: tuple[float, float] = (0.6, 0.4),
        contact: obj_plant.ContactParams | None = None,
        grasp: Literal["bilateral", "unilateral"] | None = None,
        torque_limit: bool | None = None,
        payload: float = 5.0,
        payload_lever_arm: float = 0.1,
        control: CoopControlParams | None = None,
        object_params: obj_plant.ObjectParams | None = None,
        control_dt: float = 0.01,
        physics_dt: float = 0.001,
        duration: float = 10.0,
        internal_weight: float = 0.1,
        terminate_on_divergence: bool | None = None,
        divergence_distance: float = 0.5,
        grasp_loss_distance: float = 0.05,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(
            preset, control_dt, physics_dt, duration, terminate_on_divergence, render_mode
        )
        from ..core.checks import choice, nonnegative, positive_vector

        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        beta = positive_vector("shares", shares, 2)
        if abs(beta.sum() - 1.0) > 1e-9:
            raise ValueError(f"shares must sum to 1, got {shares!r} (sum {beta.sum():.12g})")
        self.shares = beta
        cp = obj_plant.ContactParams() if contact is None else contact
        if not isinstance(cp, obj_plant.ContactParams):
            raise TypeError(f"contact must be a ContactParams, got {type(cp).__name__}")
        if grasp is not None:
            choice("grasp", grasp, ("bilateral", "unilateral"))
            cp = dataclasses.replace(cp, unilateral_normal=grasp == "unilateral")
        self.contact = cp
        self.control = CoopControlParams() if control is None else control
        if not isinstance(self.control, CoopControlParams):
            raise TypeError(f"control must be a CoopControlParams, got {type(control).__name__}")
        self.object_params = obj_plant.ObjectParams() if object_params is None else object_params
        if not isinstance(self.object_params, obj_plant.ObjectParams):
            raise TypeError(
                f"object_params must be an ObjectParams, got {type(object_params).__name__}"
            )
        if self.object_params.n_contacts != 2:
            raise ValueError(
                f"object_params must have 2 contacts, got {self.object_params.n_contacts}"
            )
        self.torque_limit = bool(self._plant_fields(torque_limit=torque_limit)["torque_limit"])
        self.internal_weight = nonnegative("internal_weight", internal_weight)
        self.divergence_distance = positive("divergence_distance", divergence_distance)
        self.grasp_loss_distance = positive("grasp_loss_distance", grasp_loss_distance)

        self.payload = positive("payload", payload)
        self.payload_lever_arm = positive("payload_lever_arm", payload_lever_arm)
        bound = payload_wrench_bounds(self.payload, self.payload_lever_arm)
        self._u_max = np.tile(bound, 2)
        self._u_min = -self._u_max
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(48,), dtype=np.float32)
        self._init_spaces()

        self.arm_params = [ur5.UR5Params(base_position=b) for b in BASES]
        self.stack = arm_stack.ArmStack.build(
            self.control, self.arm_params, self.object_params, self.contact,
            self.control_dt, self.n_substeps, self.torque_limit,
        )  # fmt: skip
        self._r = np.array(self.object_params.r)
        self._q0 = _ik(CHI_C0, np.eye(3), self.arm_params, self.object_params)
        self.current_trajectory: int | str = trajectory
        self._traj: dict[str, FloatArray] = _thesis_trajectory(OMEGA_N[1])
        self._set_state(arm_stack.initial_state(self._q0, CHI_C0, np.eye(3)), 0.0)
        self._last_h = np.zeros(12)

    # -------------------------------------------------------------- helpers
    def _set_state(self, s: arm_stack.StackState, t: float) -> None:
        """Adopt a stack state and compute what the step needs of it, once.

        End-effector positions, grasp stretches, ``G(R_c)``, ``log R_c``, the
        internal wrench ``(I - G^+ G) h_f`` and the pose error.  A non-finite
        state (the plant blew up) leaves NaN everywhere instead of raising, so
        the step can terminate with ``info["termination"]``.
        """
        self.s = s
        with np.errstate(all="ignore"):
            p_e = np.empty((2, 3))
            for k in range(2):
                p_e[k] = ur5.arm_kinematics(s.q[k], s.qd[k], self.stack.arms[k])[0]
            self._p_e = p_e
            self._stretch = np.linalg.norm(p_e - (s.p_c + self._r @ s.R_c.T), axis=1)
            finite = bool(np.all(np.isfinite(s.R_c)) and np.all(np.isfinite(s.h_f)))
            if finite:
                self._G = grasp_matrix(self._r, s.R_c)
                self._rot_c = spatial.so3_log_kernel(np.ascontiguousarray(s.R_c))
                h = s.h_f.ravel()
                G = self._G
                self._h_int = h - G.T @ np.linalg.solve(G @ G.T, G @ h)
            else:
                self._G = np.full((6, 12), np.nan)
                self._rot_c = np.full(3, np.nan)
                self._h_int = np.full(12, np.nan)
            self._G.setflags(write=False)
            self._des = self.desired(t)
            # R_d = I: log(R_d R_c^T) = -log(R_c)
            self._err = np.concatenate([self._des[0] - s.p_c, -self._rot_c])

    @property
    def p_c(self) -> FloatArray:
        """Box position (a copy), m."""
        return self.s.p_c.copy()

    @property
    def R_c(self) -> FloatArray:
        """Box orientation, object to world (a copy)."""
        return self.s.R_c.copy()

    def effectiveness_matrix(self) -> FloatArray:
        """``G(R_c)`` (6 x 12) at the measured box orientation (eq. 4.15), read-only."""
        return self._G

    def desired(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Desired box ``(p_d, pdot_d, pddot_d)`` at time ``t`` for the current task."""
        return _harmonic(t, **self._traj)

    # ----------------------------------------------------------------- task
    def _reset_task(self, options: dict[str, Any]) -> None:
        traj = options.get("trajectory", self.trajectory)
        self._check_trajectory(traj)
        self.current_trajectory = traj
        zero = np.zeros(3)
        if traj == "random":
            self._traj, p0, q0 = self._random_task()
        elif traj == "hold":
            self._traj = {"centre": CHI_C0.copy(), "amp": zero, "omega": zero, "phase": zero}
            p0, q0 = CHI_C0, self._q0
        else:
            self._traj = _thesis_trajectory(OMEGA_N[int(traj)])
            p0, q0 = CHI_C0, self._q0
        self._last_h = np.zeros(12)
        self._set_state(arm_stack.initial_state(q0, p0, np.eye(3)), 0.0)

    def _random_task(self) -> tuple[dict[str, FloatArray], FloatArray, FloatArray]:
        """A random task inside the thesis envelope whose start both arms reach (redrawn if not)."""
        rng = self.np_random
        for _ in range(100):
            traj = {
                "centre": np.array(
                    [rng.uniform(-0.03, 0.03), rng.uniform(-0.15, -0.05), rng.uniform(0.35, 0.45)]
                ),
                "amp": np.array(
                    [rng.uniform(0.0, 0.03), rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.2)]
                ),
                "omega": rng.uniform(2 * math.pi / 6, 2 * math.pi / 3, 3),
                "phase": rng.uniform(0.0, 2 * math.pi, 3),
            }
            p0 = _harmonic(0.0, **traj)[0] + rng.uniform(-0.1, 0.1, 3) / math.sqrt(3)
            try:
                q0 = _ik(p0, np.eye(3), self.arm_params, self.object_params)
            except ValueError:  # outside the workspace from Q0's branch: draw again
                continue
            return traj, p0, q0
        # not reached in practice (about 1 draw in 25 fails); keep the thesis start
        zero = np.zeros(3)
        return (
            {"centre": CHI_C0.copy(), "amp": zero, "omega": zero, "phase": zero},
            CHI_C0,
            self._q0,
        )

    def _advance(self, u: FloatArray) -> None:
        self._last_h = u.copy()
        p_d, v_d, a_d = self.desired(self.time)
        # end effectors (eq. 3.90 with R_d = I, w_d = 0, U-24): p_d,i = p_d + r_i
        tw = np.zeros((2, 6))
        acc = np.zeros((2, 6))
        tw[:, :3] = v_d
        acc[:, :3] = a_d
        with np.errstate(all="ignore"):
            new = arm_stack.step(self.stack, self.s, u.reshape(2, 6), p_d + self._r, tw, acc)
        self._set_state(new, self.time + self.control_dt)  # the caches: the step's end

    def _observation(self) -> NDArray[np.float32]:
        s = self.s
        p_d, v_d, a_d = self._des
        zero = np.zeros(3)
        obs = np.concatenate(
            [s.p_c, self._rot_c, s.twist_c, p_d, v_d, a_d, zero, zero, zero,
             self._err, s.h_f.ravel()]
        )  # fmt: skip
        return obs.astype(np.float32)

    def _reward(self) -> tuple[float, dict[str, float]]:
        err = self._err
        h_i = self._h_int
        cost = (float(err[:3] @ err[:3]) / 0.05**2 + float(err[3:] @ err[3:]) / 0.1**2
                + self.internal_weight * float(h_i @ h_i) / 100.0**2)  # fmt: skip
        r = self.dt * math.exp(-cost) if math.isfinite(cost) else 0.0
        return r, {"tracking": r}

    def _diverged(self) -> bool:
        err = float(np.linalg.norm(self._err[:3]))
        return not (err <= self.divergence_distance) or not (
            float(self._stretch.max()) <= self.grasp_loss_distance
        )

    def _tracking_error(self) -> float:
        return float(np.linalg.norm(self._err[:3]))

    def _diagnostic_shares(self) -> FloatArray:
        shares = getattr(self.allocator, "shares", None)
        return self.shares if shares is None else np.asarray(shares, dtype=np.float64)

    def _task_info(self) -> dict[str, Any]:
        s = self.s
        h_int = self._h_int.reshape(2, 6)
        G = self._G
        f_d = (G @ self._last_h)[:3]
        delta = s.R_c @ (self._diagnostic_shares() @ self._r)
        p_d, v_d, a_d = self._des
        zero = np.zeros(3)
        return {
            "contact_wrenches": s.h_f.copy(),
            "internal_wrench": np.array([h_int[0, 0], h_int[0, 3], h_int[0, 4], h_int[0, 5]]),
            "internal_wrench_full": h_int.copy(),
            "internal_moment": np.cross(delta, f_d),
            "allocation_consistency": float(np.linalg.norm(G @ (self._last_h - s.h_f.ravel()))),
            "joint_torques": s.tau.copy(),
            "torque_clipped": int(s.n_clipped),
            "impedance_deviation": s.e_imp.copy(),
            "object_pose_error": self._err.copy(),
            "state": np.concatenate([s.p_c, self._rot_c, s.twist_c]),
            "reference": np.concatenate([p_d, zero]),
            "reference_rate": np.concatenate([v_d, zero]),
            "reference_acceleration": np.concatenate([a_d, zero]),
            "tracking_error": self.last_step.tracking_error,
            "ee_positions": self._p_e.copy(),
            "ee_references": s.p_r.copy(),
            "ee_desired": p_d + self._r,
            "grasp_stretch": self._stretch.copy(),
            "joint_positions": s.q.copy(),
        }

    # --------------------------------------------------------------- render
    def _render_scene(self) -> dict[str, Any]:
        t = np.linspace(0.0, self.duration, 400)
        path = np.array([self.desired(x)[0][1:] for x in t])
        return {
            "xlim": (-0.7, 0.7),
            "ylim": (-0.1, 1.0),
            "xlabel": "y (m)",
            "ylabel": "z (m)",
            "title": f"Two UR5 arms ({self.preset}), trajectory {self.current_trajectory}",
            "path": path,
            "virtual_names": ["f_x", "f_y", "f_z", "n_x", "n_y", "n_z"],
        }

    def _render_frame(self) -> dict[str, Any]:
        s = self.s
        pieces = []
        for k in range(2):
            T = ur5.link_transforms(s.q[k], self.arm_params[k])
            pieces.append(T[:, 1:3, 3])
            pieces.append(np.full((1, 2), np.nan))
        half = 0.5 * self.object_params.edge
        corners = np.array([[0, -half, -half], [0, half, -half], [0, half, half], [0, -half, half]])
        return {
            "position": s.p_c[1:].copy(),
            "links": np.vstack(pieces),
            "body": (s.p_c + corners @ s.R_c.T)[:, 1:],
            "reference": self._des[0][1:],
            "text": f"t = {self.time:.2f} s, |p_d - p_c| = {np.linalg.norm(self._err[:3]):.3f} m",
        }
