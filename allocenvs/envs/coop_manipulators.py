"""Two cooperating UR5 arms carrying a box, load sharing in the action path (SPEC §6).

The raw plant's actuators are the two end-effector wrench commands
``h = [h_1; h_2]`` (the allocation's ``u``); the box is moved by the net wrench
``G h`` (the allocation's ``nu``).  Inside the env, per 10 ms control step and
per arm: the impedance controller (3.114) turns the arm's wrench command into
a deviation of its end-effector reference, the second-order CLIK (3.105) turns
the reference into joint references, and a computed-torque PID (3.107)-(3.109)
at 1 kHz drives the joints, with the arms and the box integrated at 1 ms by
:func:`allocenvs.plants.grasped_object.coupled_step`.  The CLIK and the
1 kHz loop of one control step are a single compiled call.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
import scipy.linalg
from gymnasium import spaces
from numpy.typing import NDArray

from ..allocation.sla import share_weights
from ..core import spatial
from ..core.jit import njit_cached
from ..core.linalg import cholesky_solve
from ..core.spatial import grasp_matrix
from ..plants import grasped_object as obj_plant
from ..plants import ur5
from ._base import FloatArray, RobotEnv

__all__ = [
    "CHI_C0",
    "OMEGA_N",
    "Q0",
    "CoopControlParams",
    "CoopManipulatorsEnv",
    "payload_wrench_bounds",
    "trajectory_416",
]

#: omega_n of trajectories 1, 2, 3 of eq. (4.16), rad/s
OMEGA_N = {1: 2.0 * math.pi / 5.0, 2: 2.0 * math.pi / 4.0, 3: 2.0 * math.pi / 3.0}
#: initial object position chi_c(0) [T] (differs from p_d(0) of (4.16) by 10.4 cm, SPEC I-47)
CHI_C0 = np.array([0.0, 0.1566, 0.4804])
#: initial joint angles of SPEC §6.12 (IK of the grasp at chi_c(0), elbow up), refined at import
Q0 = np.array(
    [
        [-2.937187, -1.901989, 1.686201, 0.215788, 1.775202, -1.570796],
        [-1.042769, -1.901989, 1.686201, 0.215788, 0.528027, 1.570796],
    ]
)
#: UR5 bases [T]: UR5_1 at (-0.4, 0, 0), UR5_2 at (+0.4, 0, 0), identity orientation [D]
BASES = ((-0.4, 0.0, 0.0), (0.4, 0.0, 0.0))

_G0 = 9.81


def trajectory_416(t: float, omega_n: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Desired object position, velocity, acceleration of eq. (4.16) at time ``t``.

    ``p_d = [0, 0.3 cos(w t + pi/6) - 0.1, 0.4 + 0.2 cos(w t + pi/8)]``, with its
    analytic derivatives; ``R_d = I`` and ``omega_d = 0`` (SPEC §6.6, U-24).
    """
    return _harmonic(t, **_thesis_trajectory(omega_n))


def _thesis_trajectory(omega_n: float) -> dict[str, FloatArray]:
    return {
        "centre": np.array([0.0, -0.1, 0.4]),
        "amp": np.array([0.0, 0.3, 0.2]),
        "omega": np.full(3, omega_n),
        "phase": np.array([0.0, math.pi / 6, math.pi / 8]),
    }


def _harmonic(
    t: float, centre: FloatArray, amp: FloatArray, omega: FloatArray, phase: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``centre + amp cos(omega t + phase)`` per axis and its first two derivatives."""
    arg = omega * t + phase
    c, s = np.cos(arg), np.sin(arg)
    return centre + amp * c, -amp * omega * s, -amp * omega**2 * c


def payload_wrench_bounds(payload: float = 5.0, lever_arm: float = 0.1) -> FloatArray:
    """Per-arm wrench bound ``[F, F, F, T, T, T]`` from a payload rating (SPEC §6, issue 4).

    ``F = payload g`` per force axis (N) and ``T = payload g lever_arm`` per torque
    axis (N m): the wrench the rated payload's weight exerts when its centre of
    mass sits ``lever_arm`` from the flange.  See :class:`CoopManipulatorsEnv`.
    """
    if not (math.isfinite(payload) and payload > 0):
        raise ValueError(f"payload must be a positive mass in kg, got {payload!r}")
    if not (math.isfinite(lever_arm) and lever_arm > 0):
        raise ValueError(f"payload_lever_arm must be a positive length in m, got {lever_arm!r}")
    f = payload * _G0
    return np.array([f, f, f, f * lever_arm, f * lever_arm, f * lever_arm])


@dataclass(frozen=True)
class CoopControlParams:
    """Gains of the arm-level controllers (Tables 4.20 and 4.21 [T]; SPEC §6.9-§6.11).

    Attributes
    ----------
    M_d, D_d, K_d : 6 floats
        Impedance (3.114) inertia, damping, stiffness, diagonal ``[trans x3, rot x3]``:
        ``diag(10, 0.1)``, ``diag(50, 10)``, ``diag(500, 10)`` per block.
    K_PV, K_DV : 6 floats
        Second-order CLIK (3.105): ``diag(500, 150, 150, 50, 50, 50)`` and
        ``diag(50, 50, 50, 13.8, 13.8, 13.8)`` (the thesis swaps the names, I-43).
    K_PC, K_IC, K_DC : 6 floats
        Computed-torque PID (3.109), applied at torque level at 1 kHz.
    clik_damping : float
        ``lambda`` of the damped least-squares inverse ``(J^T J + lambda^2 I)^-1 J^T``
        (U-26), 1e-3.
    compensate_contact : bool
        Include ``J^T h_f,meas`` (3.96) in the torque (U-25), default True.
    """

    M_d: tuple[float, ...] = (10.0, 10.0, 10.0, 0.1, 0.1, 0.1)
    D_d: tuple[float, ...] = (50.0, 50.0, 50.0, 10.0, 10.0, 10.0)
    K_d: tuple[float, ...] = (500.0, 500.0, 500.0, 10.0, 10.0, 10.0)
    K_PV: tuple[float, ...] = (500.0, 150.0, 150.0, 50.0, 50.0, 50.0)
    K_DV: tuple[float, ...] = (50.0, 50.0, 50.0, 13.8, 13.8, 13.8)
    K_PC: tuple[float, ...] = (233.0, 233.0, 150.0, 25.0, 17.0, 0.4)
    K_IC: tuple[float, ...] = (1.0, 0.73, 0.18, 0.077, 0.11, 0.0027)
    K_DC: tuple[float, ...] = (0.77, 1.55, 1.0, 0.33, 0.17, 0.06)
    clik_damping: float = 1e-3
    compensate_contact: bool = True

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name in ("clik_damping", "compensate_contact"):
                continue
            arr = np.asarray(getattr(self, f.name), dtype=np.float64)
            if arr.shape != (6,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise ValueError(
                    f"CoopControlParams.{f.name} must be 6 finite non-negative numbers, "
                    f"got {getattr(self, f.name)!r}"
                )
            object.__setattr__(self, f.name, tuple(float(x) for x in arr))
        if min(self.M_d) <= 0:
            raise ValueError(f"CoopControlParams.M_d must be positive, got {self.M_d}")
        if not (math.isfinite(self.clik_damping) and self.clik_damping >= 0):
            raise ValueError(f"clik_damping must be finite and >= 0, got {self.clik_damping!r}")


# ---------------------------------------------------------------------------
# Compiled control step: CLIK at the outer rate, CT-PID + plant at 1 kHz
# ---------------------------------------------------------------------------


@njit_cached
def _control_step(
    q: np.ndarray,
    qd: np.ndarray,
    q_ref: np.ndarray,
    qd_ref: np.ndarray,
    z_int: np.ndarray,
    p_c: np.ndarray,
    R_c: np.ndarray,
    tw_c: np.ndarray,
    p_r: np.ndarray,
    R_r: np.ndarray,
    v_r: np.ndarray,
    a_r: np.ndarray,
    arms: np.ndarray,
    obj: np.ndarray,
    contact: np.ndarray,
    gains: np.ndarray,
    lam: float,
    compensate: bool,
    tau_max: np.ndarray,
    torque_limit: bool,
    dt: float,
    n_sub: int,
) -> tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int,
]:  # fmt: skip
    """One control period of both arms; see :meth:`CoopManipulatorsEnv._advance`.

    ``gains`` rows: K_PV, K_DV, K_PC, K_IC, K_DC.  Returns the new arm, joint
    reference, PID-integral and object states, the contact wrenches at the new
    state (2, 6), the last torques (2, 6), the CLIK acceleration (2, 6) and the
    number of 1 ms samples with a clipped torque.
    """
    n_arms = q.shape[0]
    K_PV, K_DV, K_PC, K_IC, K_DC = gains[0], gains[1], gains[2], gains[3], gains[4]
    # Second-order CLIK (3.105) with the DLS inverse, on the joint reference.
    qdd_ref = np.empty((n_arms, 6))
    for k in range(n_arms):
        p, R, J, jdqd = ur5.arm_kinematics(q_ref[k], qd_ref[k], arms[k])
        e = np.empty(6)
        e[:3] = p_r[k] - p
        e[3:] = spatial.log_so3(R_r[k] @ R.T)
        rhs = a_r[k] + K_DV * (v_r[k] - J @ qd_ref[k]) + K_PV * e - jdqd
        A = J.T @ J
        for i in range(6):
            A[i, i] += lam * lam
        qdd_ref[k] = cholesky_solve(A, J.T @ rhs)

    tau = np.zeros((n_arms, 6))
    n_clipped = 0
    for j in range(n_sub):
        s = j * dt
        for k in range(n_arms):
            # The joint reference is the exact integral of the held CLIK acceleration.
            qr = q_ref[k] + s * qd_ref[k] + 0.5 * s * s * qdd_ref[k]
            qdr = qd_ref[k] + s * qdd_ref[k]
            p_e, R_e, J, M, h = ur5.arm_terms(q[k], qd[k], arms[k])
            e_q = qr - q[k]
            tk = M @ qdd_ref[k] + h + K_PC * e_q + K_DC * (qdr - qd[k]) + K_IC * z_int[k]
            if compensate:
                base = 11 + 12 * k
                r = obj[base : base + 3].copy()
                R_ci = obj[base + 3 : base + 12].copy().reshape(3, 3)
                h_f, _ = obj_plant.contact_kernel(
                    p_e, R_e, J @ qd[k], p_c, R_c, tw_c, r, R_ci, contact
                )
                tk = tk + J.T @ h_f
            z_int[k] = z_int[k] + dt * e_q
            if torque_limit:
                clipped = False
                for i in range(6):
                    if tk[i] > tau_max[k, i]:
                        tk[i] = tau_max[k, i]
                        clipped = True
                    elif tk[i] < -tau_max[k, i]:
                        tk[i] = -tau_max[k, i]
                        clipped = True
                if clipped:
                    n_clipped += 1
            tau[k] = tk
        q, qd, p_c, R_c, tw_c, _ = obj_plant.coupled_step(
            q, qd, tau, p_c, R_c, tw_c, dt, arms, obj, contact, True
        )
    T = n_sub * dt
    q_ref_new = q_ref + T * qd_ref + 0.5 * T * T * qdd_ref
    qd_ref_new = qd_ref + T * qdd_ref
    h_f_all = np.empty((n_arms, 6))
    for k in range(n_arms):
        p_e, R_e, J, _ = ur5.arm_kinematics(q[k], qd[k], arms[k])
        base = 11 + 12 * k
        r = obj[base : base + 3].copy()
        R_ci = obj[base + 3 : base + 12].copy().reshape(3, 3)
        h_f, _ = obj_plant.contact_kernel(p_e, R_e, J @ qd[k], p_c, R_c, tw_c, r, R_ci, contact)
        h_f_all[k] = h_f
    return q, qd, q_ref_new, qd_ref_new, z_int, p_c, R_c, tw_c, h_f_all, tau, qdd_ref, n_clipped


# ---------------------------------------------------------------------------
# Initial configuration
# ---------------------------------------------------------------------------


def _ik(
    p_c: FloatArray, R_c: FloatArray, arms: list[ur5.UR5Params], objp: obj_plant.ObjectParams
) -> FloatArray:
    """Joint angles (2, 6) that put each flange on its grasp frame; Newton from :data:`Q0`."""
    g, R_g = obj_plant.grasp_frames(p_c, R_c, objp)
    out = Q0.copy()
    for k, arm in enumerate(arms):
        q = out[k].copy()
        for _ in range(50):
            p, R = ur5.forward_kinematics(q, arm)
            err = np.concatenate([g[k] - p, obj_plant.so3_log(R_g[k] @ R.T)])
            if np.abs(err).max() < 1e-13:
                break
            q = q + np.linalg.solve(ur5.jacobian(q, arm), err)
        p, R = ur5.forward_kinematics(q, arm)
        err = np.concatenate([g[k] - p, obj_plant.so3_log(R_g[k] @ R.T)])
        if np.abs(err).max() > 1e-10:
            raise ValueError(
                f"no grasp configuration for arm {k + 1} with the object at {p_c.tolist()} "
                f"(IK residual {np.abs(err).max():.2e} m/rad); it is outside the workspace"
            )
        out[k] = q
    return out


# ---------------------------------------------------------------------------
# The environment
# ---------------------------------------------------------------------------


class CoopManipulatorsEnv(RobotEnv):
    """
    ## Description

    Two UR5 arms (dissertation §3.4, §4.5; SPEC §6) hold a 7 kg, 0.2 m cube by
    opposite faces and carry it along the desired object trajectory (4.16).
    The arms' bases are at ``(-0.4, 0, 0)`` (UR5_1) and ``(+0.4, 0, 0)`` (UR5_2);
    the box is held through a 6-D grasp spring-damper (SPEC §6.4).  Each 10 ms
    control step, for arm ``i`` with wrench command ``h_i``:

    1. impedance (3.114), integrated exactly with ``h_i`` held (SPEC §6.9, U-27)::

           M_d e_i'' + D_d e_i' + K_d e_i = h_i,
           p_r,i = p_d,i + e_i,p,  R_r,i = exp([e_i,o]^) R_d,i,
           v_r,i = v_d,i + e_i',   a_r,i = a_d,i + e_i''

       with the end-effector trajectory of the kinematic constraint (3.90):
       ``p_d,i = p_d + R_d r_i``, ``R_d,i = R_d R_ci`` (SPEC §6.4-§6.6);
    2. second-order CLIK (3.105) on the joint reference ``(q_d, qd_d)`` (U-26)::

           qdd_d = J(q_d)^# [a_r + K_DV (v_r - J qd_d) + K_PV e(chi_r, k(q_d)) - Jdot qd_d],

       ``J^#`` the damped least-squares inverse (lambda = 1e-3), ``e`` position
       and rotation-vector error ``log(R_r R(q_d)^T)``;
    3. ten 1 ms samples of computed torque + PID (3.107)-(3.109), SPEC §6.11::

           tau = M(q) qdd_d + C qd + G + K_PC e_q + K_DC e_q' + K_IC int e_q + J^T h_f,meas,

       ``e_q = q_d - q`` with ``q_d, qd_d`` the exact integral of the held
       ``qdd_d`` at each 1 ms sample (so the torque loop sees a smooth
       reference rather than a 10 ms staircase), clipped to the UR5 joint
       torque limits (150 N m base/shoulder/elbow, 28 N m wrists,
       ``UR5Params.tau_max``) when ``torque_limit``; then one
       :func:`~allocenvs.plants.grasped_object.coupled_step` of both arms and
       the box (semi-implicit Euler, implicit grasp damping).

    The torque loop runs at 1 kHz (SPEC §6.11, U-25): for a free wrist its
    joint-6 PD pole, ``-K_DC/M_66 ~ -460 1/s``, is unstable when sampled at
    10 ms.  (Holding the box, the plant's implicit grasp dampers add
    ``dt d_rot`` of apparent inertia to the wrist and a 10 ms loop happens to
    survive, ``n_substeps=1``; the default keeps the 1 kHz loop.)  The scheme is
    the dissertation's position-based impedance: the wrench command moves the
    end-effector references by ``K_d^-1 h_i`` (about 8.2 cm up for UR5_1 and
    5.5 cm for UR5_2 under the box weight), so the box rides above ``p_d`` and
    the unequal lifts squeeze a vertical shear through it (SPEC §6.13).

    ## Allocation

    ``nu = h_c`` (6): the net wrench on the box about its centre ``[f; n]``
    (N, N m, world frame).  ``u = h = [h_1; h_2]`` (12): the wrench each end
    effector is commanded to exert on the box at its grasp point (force;
    torque, world frame).  ``B = G(R_c)``, the grasp matrix (4.15) at the
    measured box orientation, ``G_i = [[I, 0], [(R_c r_i)^, I]]``, 6 x 12 and
    time-varying (``time_varying_effectiveness = True``; the wrapper updates
    the allocator every step).  The dissertation's allocator is ``"sla"``
    with shares ``(0.6, 0.4)`` (UR5_1 takes 60 %).

    Actuator limits, per arm and axis: the UR5's rated payload (5 kg,
    Universal Robots UR5 CB3 technical specification; dissertation §4.5,
    "admits a maximum payload of 5 kg") turned into a wrench box:

    * force ``|f_j| <= 5 kg x 9.81 m/s^2 = 49.05 N`` per axis: the rated
      payload's weight, applied to each axis separately.  The rating is a
      vertical load, so a per-axis box is a little generous off-axis (its
      corners reach sqrt(3) x 49 N); the box is what the QP allocators can
      take, and the dissertation's load (7 kg, 41.1 N for the 60 % arm plus
      at most 4 N of acceleration on trajectory 3) stays inside it on the
      vertical axis;
    * torque ``|n_j| <= 49.05 N x 0.1 m = 4.905 N m`` per axis: the rated
      payload with its centre of mass 0.1 m from the flange, which is where
      this task puts the load (the grasp sticks ``|r_i| = 0.1`` m reach from
      the flange to the box centre).  The SLA commands at most about 1.2 N m.

    ``payload`` and ``payload_lever_arm`` change them.  With these bounds
    ``"sla"`` is unconstrained, as in the dissertation; ``"wls"``, ``"osqp"``
    and ``"pdip"`` with ``Wu = share_weights(shares)`` share the load the same
    way while the bounds are slack and respect them when they bind (e.g.
    with ``payload=3.5``).  The joint torque limits are the plant's own
    (``torque_limit``), not allocation bounds.

    ## Action Space

    Raw plant: ``Box(-b, b, (12,), float32)`` with ``b = [49.05 x3, 4.905 x3]``
    per arm, the wrench commands ``[h_1; h_2]``, saturated by the plant.  With
    an allocator: the object wrench ``h_c`` (6), see
    :class:`~allocenvs.envs.wrappers.AllocationWrapper`.

    ## Observation Space

    ``Box(-inf, inf, (48,), float32)``; orientations are rotation vectors
    (axis x angle, ``log`` of the rotation matrix, ``|w| <= pi``):

    | Num | Observation | Unit |
    |-----|-------------|------|
    | 0-2 | object position ``p_c`` | m |
    | 3-5 | object orientation ``log(R_c)`` | rad |
    | 6-8 | object velocity ``v_c`` | m/s |
    | 9-11 | object angular velocity ``w_c`` | rad/s |
    | 12-14 | desired position ``p_d`` | m |
    | 15-17 | desired velocity ``pdot_d`` | m/s |
    | 18-20 | desired acceleration ``pddot_d`` | m/s^2 |
    | 21-23 | desired orientation ``log(R_d)`` (0 for the thesis tasks) | rad |
    | 24-26 | desired angular velocity ``w_d`` | rad/s |
    | 27-29 | desired angular acceleration ``wdot_d`` | rad/s^2 |
    | 30-32 | position error ``p_d - p_c`` | m |
    | 33-35 | orientation error ``log(R_d R_c^T)`` | rad |
    | 36-41 | measured wrench of end effector 1 on the box ``h_f,1`` | N, N m |
    | 42-47 | measured wrench of end effector 2 on the box ``h_f,2`` | N, N m |

    ## Rewards

    ``reward = -dt [ (|p_d - p_c| / 0.05 m)^2 + (|log(R_d R_c^T)| / 0.1 rad)^2
    + w_I (|h_I| / 100 N)^2 ]`` with ``w_I = internal_weight`` (0.1): a
    tracking reward in units of a 5 cm / 0.1 rad error, plus a small penalty
    on the measured internal wrench.  Terms in ``info["reward_terms"]`` as
    ``position``, ``orientation`` and ``internal``.  (The thesis has no reward.)

    ## Starting State

    The arms hold the box at ``chi_c(0) = (0, 0.1566, 0.4804)`` m, ``R_c = I``,
    at rest, with the grasp springs unstretched (the box first sags by about
    3.4 mm), joint angles from the IK of SPEC §6.12 (refined by Newton to
    1e-13), ``q_d = q``, ``qd_d = 0``, impedance and PID states 0.  For the
    thesis trajectories ``p_d(0) = (0, 0.1598, 0.5848)`` differs from
    ``chi_c(0)`` by 10.4 cm in z (SPEC I-47, kept): the run starts with the
    initial transient of Fig. 4.33.  ``"random"`` starts the box within 0.1 m of
    its random trajectory's ``p_d(0)``; ``"hold"`` asks the box to stay at
    ``chi_c(0)``.

    ## Episode End

    Terminated when the state is not finite, or (``terminate_on_divergence``)
    when the box is ``divergence_distance`` (0.5 m) from ``p_d`` or a grasp
    spring is stretched beyond ``grasp_loss_distance`` (0.05 m; the grasp is
    lost).  Truncated at 1000 steps (10 s, the thesis duration) by the registry.

    ## Info

    Beyond the allocation keys of :class:`~allocenvs.envs._base.RobotEnv`
    (``nu_d = h_c``, ``u = h``, ``nu = G h``, ``vce``, ``de``, ...):

    | key | meaning |
    |---|---|
    | contact_wrenches | measured ``h_f`` (2, 6), wrench of each end effector on the box |
    | internal_wrench | ``[h_I,x, h_I,phi, h_I,theta, h_I,psi]``, see (a) |
    | internal_wrench_full | ``(I - G^+ G) h_f`` (2, 6), eq. (3.94) |
    | internal_moment | ``Delta x f_d`` (3.121), see (b) |
    | allocation_consistency | ``|G u - G h_f|``, commanded vs measured net wrench |
    | joint_torques | last applied torques (2, 6), N m |
    | torque_clipped | 1 ms samples in this step where an arm's torque was clipped |
    | impedance_deviation | ``e_i`` (2, 6): position (m) and rotation vector (rad) |
    | object_pose_error | ``[p_d - p_c; log(R_d R_c^T)]`` (6,) |
    | state | ``[p_c, log R_c, v_c, w_c]`` (12,) |
    | reference | ``[p_d, log R_d, pdot_d, w_d]`` (12,) |
    | tracking_error | ``|p_d - p_c|``, m |
    | ee_positions, ee_references, ee_desired | ``p_e,i``, ``p_r,i``, ``p_d,i`` (2, 3) |
    | grasp_stretch | ``|p_e,i - g_i|`` (2,), m |
    | joint_positions | ``q`` (2, 6), rad |

    (a) SPEC §6.5: the x force and the three torques of end effector 1's part
    of the internal wrench ``(I - G^+ G) h_f`` of the *measured* contact
    wrenches; ``h_I,x > 0`` squeezes the box.  (b) ``Delta = R_c sum beta_i r_i``
    with the env's ``shares`` argument (the env cannot see the allocator's),
    ``f_d`` the force part of ``G u``: the analytic moment that would be left
    if each arm carried only ``beta_i f_d`` (SPEC §6.8).

    ## Arguments

    | name | default | meaning |
    |---|---|---|
    | trajectory | 1 | 1, 2, 3 (eq. 4.16), "random" or "hold"; see (c) |
    | shares | (0.6, 0.4) | shares for the ``internal_moment`` diagnostic, see (d) |
    | contact | ContactParams() | grasp: ``k_pe`` (N/m), ``k_de``, ``k_rot`` (N m/rad), ``d_rot`` |
    | grasp | None | "bilateral", "unilateral" (3.88 on the normal), None: keep ``contact``'s |
    | torque_limit | True | clip the joint torques to ``UR5Params.tau_max`` |
    | payload, payload_lever_arm | 5.0, 0.1 | kg, m: the per-arm wrench bounds above |
    | control | CoopControlParams() | impedance, CLIK and PID gains (Tables 4.20, 4.21) |
    | object_params | ObjectParams() | the box (Table 4.19) |
    | dt, n_substeps | 0.01, 10 | control period (s) and 1 ms plant/torque samples per period |
    | internal_weight | 0.1 | weight of the internal-wrench reward term |
    | terminate_on_divergence | True | end the episode when the box is lost |
    | divergence_distance, grasp_loss_distance | 0.5, 0.05 | m |
    | render_mode | None | "human" or "rgb_array" (side view, y-z plane) |

    (c) omega_n = 2pi/5, 2pi/4, 2pi/3 for trajectories 1, 2, 3;
    ``reset(options={"trajectory": k})`` overrides.  ``"random"``: per axis
    ``centre + A cos(omega t + phi)`` with centre in ``[-0.03, 0.03] x [-0.15,
    -0.05] x [0.35, 0.45]`` m, ``A`` in ``[0, 0.03] x [0, 0.3] x [0, 0.2]`` m,
    ``omega`` in ``[2pi/6, 2pi/3]`` rad/s, ``phi`` in ``[0, 2pi)`` (the thesis
    envelope, where the arms stay away from singularities), ``R_d = I``.
    (d) The allocator's own shares are ``allocator_kwargs={"shares": ...}``
    (``"sla"``) or ``Wu=share_weights(shares)`` (QP allocators).  ``gym.make``
    hands an ``sla`` allocator's shares to the env for this diagnostic (and
    refuses two different sets); for a QP allocator give ``shares`` to the env.

    ## Version History

    * v0: first version.
    """

    time_varying_effectiveness: ClassVar[bool] = True

    # per-step caches (see _update_kinematics and _desired_now)
    _des_t: float
    _des: tuple[FloatArray, FloatArray, FloatArray]
    _err: FloatArray
    _G: FloatArray
    _h_int: FloatArray
    _rot_c: FloatArray
    _p_e: FloatArray
    _stretch: FloatArray

    #: allocator options per preset (SPEC §6.8): SLA with the thesis shares, and
    #: the QP allocators with the weight that makes them share the load the same way
    TASKS: ClassVar[tuple[Any, ...]] = (1, 2, 3, "random", "hold")
    ALLOCATOR_PRESETS: ClassVar[dict[str, dict[str, dict[str, Any]]]] = {
        preset: {
            "sla": {"shares": (0.6, 0.4)},
            "wls": {"gamma": 1e6, "Wu": share_weights((0.6, 0.4)).tolist()},
            "osqp": {"gamma": 1e6, "Wu": share_weights((0.6, 0.4)).tolist()},
            "pdip": {"gamma": 1e6, "Wu": share_weights((0.6, 0.4)).tolist(), "tol": 1e-8},
        }
        for preset in ("default", "thesis")
    }

    def __init__(
        self,
        trajectory: int | str = 1,
        shares: tuple[float, float] = (0.6, 0.4),
        contact: obj_plant.ContactParams | None = None,
        grasp: Literal["bilateral", "unilateral"] | None = None,
        torque_limit: bool = True,
        payload: float = 5.0,
        payload_lever_arm: float = 0.1,
        control: CoopControlParams | None = None,
        object_params: obj_plant.ObjectParams | None = None,
        dt: float = 0.01,
        n_substeps: int = 10,
        internal_weight: float = 0.1,
        terminate_on_divergence: bool = True,
        divergence_distance: float = 0.5,
        grasp_loss_distance: float = 0.05,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(render_mode, terminate_on_divergence)
        self._check_trajectory(trajectory)
        self.trajectory = trajectory
        beta = np.asarray(shares, dtype=np.float64)
        if beta.shape != (2,) or np.any(~np.isfinite(beta)) or np.any(beta <= 0):
            raise ValueError(f"shares must be two positive numbers, got {shares!r}")
        if abs(beta.sum() - 1.0) > 1e-9:
            raise ValueError(f"shares must sum to 1, got {shares!r} (sum {beta.sum():.12g})")
        self.shares = beta
        cp = obj_plant.ContactParams() if contact is None else contact
        if not isinstance(cp, obj_plant.ContactParams):
            raise TypeError(f"contact must be a ContactParams, got {type(cp).__name__}")
        if grasp is not None:
            if grasp not in ("bilateral", "unilateral"):
                raise ValueError(f"grasp must be 'bilateral', 'unilateral' or None, got {grasp!r}")
            cp = dataclasses.replace(cp, unilateral_normal=grasp == "unilateral")
        self.contact = cp
        self.control = CoopControlParams() if control is None else control
        if not isinstance(self.control, CoopControlParams):
            raise TypeError(f"control must be a CoopControlParams, got {type(control).__name__}")
        self.object_params = obj_plant.ObjectParams() if object_params is None else object_params
        if self.object_params.n_contacts != 2:
            raise ValueError(
                f"object_params must have 2 contacts, got {self.object_params.n_contacts}"
            )
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number, got {dt!r}")
        if int(n_substeps) != n_substeps or n_substeps < 1:
            raise ValueError(f"n_substeps must be a positive integer, got {n_substeps!r}")
        self.dt = float(dt)
        self.n_substeps = int(n_substeps)
        self.torque_limit = bool(torque_limit)
        self.internal_weight = float(internal_weight)
        self.divergence_distance = float(divergence_distance)
        self.grasp_loss_distance = float(grasp_loss_distance)

        bound = payload_wrench_bounds(payload, payload_lever_arm)
        self.payload = float(payload)
        self.payload_lever_arm = float(payload_lever_arm)
        self._u_max = np.tile(bound, 2)
        self._u_min = -self._u_max
        self._init_action_space()
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(48,), dtype=np.float32)

        self.arm_params = [ur5.UR5Params(base_position=b) for b in BASES]
        self._arms = np.ascontiguousarray(np.stack([ur5.pack(a) for a in self.arm_params]))
        self._tau_max = np.array([a.tau_max for a in self.arm_params])
        self._obj = obj_plant.pack_object(self.object_params)
        self._contact = obj_plant.pack_contact(self.contact)
        c = self.control
        self._gains = np.array([c.K_PV, c.K_DV, c.K_PC, c.K_IC, c.K_DC])
        self._r = np.array(self.object_params.r)
        self._R_ci = np.array(self.object_params.R_ci)
        self._imp_A, self._imp_B = self._impedance_discretisation()
        self._M_d = np.array(c.M_d)
        self._D_d = np.array(c.D_d)
        self._K_d = np.array(c.K_d)
        self._q0 = _ik(CHI_C0, np.eye(3), self.arm_params, self.object_params)
        self._reset_state(CHI_C0, np.eye(3), self._q0)
        self._t = 0.0
        self._update_kinematics()
        self._traj: dict[str, FloatArray] = _thesis_trajectory(OMEGA_N[1])
        self.current_trajectory: int | str = 1

    # -------------------------------------------------------------- helpers
    def _impedance_discretisation(self) -> tuple[FloatArray, FloatArray]:
        """Exact ZOH maps per axis: ``[e, e'] <- A [e, e'] + B h`` (6, 2, 2), (6, 2)."""
        c = self.control
        A = np.empty((6, 2, 2))
        B = np.empty((6, 2))
        for j in range(6):
            m, d, k = c.M_d[j], c.D_d[j], c.K_d[j]
            aug = np.zeros((3, 3))
            aug[:2, :2] = [[0.0, 1.0], [-k / m, -d / m]]
            aug[1, 2] = 1.0 / m
            E = scipy.linalg.expm(aug * self.dt)
            A[j] = E[:2, :2]
            B[j] = E[:2, 2]
        return A, B

    def _reset_state(self, p_c: FloatArray, R_c: FloatArray, q0: FloatArray) -> None:
        self.q = np.array(q0, dtype=np.float64)
        self.qd = np.zeros((2, 6))
        self.q_ref = self.q.copy()
        self.qd_ref = np.zeros((2, 6))
        self.z_int = np.zeros((2, 6))
        self.p_c = np.array(p_c, dtype=np.float64)
        self.R_c = np.array(R_c, dtype=np.float64)
        self.twist_c = np.zeros(6)
        self.e_imp = np.zeros((2, 6))
        self.ed_imp = np.zeros((2, 6))
        self.h_f = np.zeros((2, 6))
        self.tau = np.zeros((2, 6))
        self._n_clipped = 0
        self._last_u = np.zeros(12)
        self._p_r = np.zeros((2, 3))
        self._trail: list[FloatArray] = []

    def effectiveness_matrix(self) -> FloatArray:
        """``G(R_c)`` (6 x 12) at the measured box orientation (eq. 4.15)."""
        return self._G.copy()

    def desired(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Desired box ``(p_d, pdot_d, pddot_d)`` at time ``t`` for the current task."""
        return _harmonic(t, **self._traj)

    def _desired_now(self) -> tuple[FloatArray, FloatArray, FloatArray]:
        if self._des_t != self._t:
            self._des = self.desired(self._t)
            p_d = self._des[0]
            # R_d = I: log(R_d R_c^T) = -log(R_c)
            self._err = np.concatenate([p_d - self.p_c, -self._rot_c])
            self._des_t = self._t
        return self._des

    # ----------------------------------------------------------------- task
    def _reset_task(self, options: dict[str, Any]) -> None:
        traj = options.get("trajectory", self.trajectory)
        self._check_trajectory(traj)
        self.current_trajectory = traj
        zero = np.zeros(3)
        if traj == "random":
            rng = self.np_random
            self._traj = {
                "centre": np.array(
                    [rng.uniform(-0.03, 0.03), rng.uniform(-0.15, -0.05), rng.uniform(0.35, 0.45)]
                ),
                "amp": np.array(
                    [rng.uniform(0.0, 0.03), rng.uniform(0.0, 0.3), rng.uniform(0.0, 0.2)]
                ),
                "omega": rng.uniform(2 * math.pi / 6, 2 * math.pi / 3, 3),
                "phase": rng.uniform(0.0, 2 * math.pi, 3),
            }
            p0 = self.desired(0.0)[0] + rng.uniform(-0.1, 0.1, 3) / math.sqrt(3)
            q0 = _ik(p0, np.eye(3), self.arm_params, self.object_params)
        elif traj == "hold":
            self._traj = {"centre": CHI_C0.copy(), "amp": zero, "omega": zero, "phase": zero}
            p0, q0 = CHI_C0, self._q0
        else:
            self._traj = _thesis_trajectory(OMEGA_N[int(traj)])
            p0, q0 = CHI_C0, self._q0
        self._reset_state(p0, np.eye(3), q0)
        self._update_kinematics()
        self._trail = [self.p_c.copy()]

    def _update_kinematics(self) -> None:
        """Quantities of the current state, computed once per step.

        End-effector positions, grasp stretches, ``G(R_c)``, ``log R_c`` and the
        internal wrench ``(I - G^+ G) h_f`` with ``G^+ = G^T (G G^T)^-1`` (G has
        full row rank for any orientation).
        """
        self._p_e = np.empty((2, 3))
        for k in range(2):
            p, _, _, _ = ur5.arm_kinematics(self.q[k], self.qd[k], self._arms[k])
            self._p_e[k] = p
        g = self.p_c + self._r @ self.R_c.T
        self._stretch = np.linalg.norm(self._p_e - g, axis=1)
        self._G = grasp_matrix(self._r, self.R_c)
        self._rot_c = spatial.log_so3(np.ascontiguousarray(self.R_c))
        h = self.h_f.ravel()
        G = self._G
        self._h_int = h - G.T @ np.linalg.solve(G @ G.T, G @ h)
        self._des_t = math.nan

    def _ee_desired(self, t: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """End-effector desired ``p_d,i`` (2, 3), twist (2, 6), acceleration (2, 6), eq. (3.90).

        ``R_d = I`` and ``w_d = wdot_d = 0`` (U-24), so ``p_d,i = p_d + r_i`` and
        the end effectors share the box's velocity and acceleration.
        """
        p_d, v_d, a_d = self.desired(t)
        p = p_d + self._r
        tw = np.zeros((2, 6))
        acc = np.zeros((2, 6))
        tw[:, :3] = v_d
        acc[:, :3] = a_d
        return p, tw, acc

    def _advance(self, u: FloatArray) -> None:
        h = u.reshape(2, 6)
        self._last_u = u.copy()
        p_d, tw_d, acc_d = self._ee_desired(self._t)
        # Impedance (3.114): reference = desired + deviation, at the start of the period.
        edd = (h - self._D_d * self.ed_imp - self._K_d * self.e_imp) / self._M_d
        p_r = p_d + self.e_imp[:, :3]
        R_r = np.empty((2, 3, 3))
        for k in range(2):
            R_r[k] = spatial.exp_so3(np.ascontiguousarray(self.e_imp[k, 3:])) @ self._R_ci[k]
        v_r = tw_d + self.ed_imp
        a_r = acc_d + edd
        self._p_r = p_r
        out = _control_step(
            self.q, self.qd, self.q_ref, self.qd_ref, self.z_int,
            self.p_c, self.R_c, self.twist_c,
            np.ascontiguousarray(p_r), R_r, v_r, a_r,
            self._arms, self._obj, self._contact, self._gains,
            self.control.clik_damping, self.control.compensate_contact,
            self._tau_max, self.torque_limit, self.dt / self.n_substeps, self.n_substeps,
        )  # fmt: skip
        (self.q, self.qd, self.q_ref, self.qd_ref, self.z_int, self.p_c, self.R_c,
         self.twist_c, self.h_f, self.tau, _, self._n_clipped) = out  # fmt: skip
        # Exact ZOH update of the impedance state with h held over the period.
        x = np.stack([self.e_imp, self.ed_imp], axis=-1)  # (2, 6, 2)
        x = np.einsum("jab,kjb->kja", self._imp_A, x) + self._imp_B[None] * h[..., None]
        self.e_imp = x[..., 0].copy()
        self.ed_imp = x[..., 1].copy()
        self._update_kinematics()
        if self.render_mode is not None:
            self._trail.append(self.p_c.copy())

    def _pose_error(self) -> FloatArray:
        self._desired_now()
        return self._err

    def _observation(self) -> NDArray[np.float32]:
        p_d, v_d, a_d = self._desired_now()
        zero = np.zeros(3)
        obs = np.concatenate(
            [self.p_c, self._rot_c, self.twist_c, p_d, v_d, a_d, zero, zero, zero,
             self._err, self.h_f.ravel()]
        )  # fmt: skip
        return obs.astype(np.float32)

    def _reward(self, u: FloatArray) -> tuple[float, dict[str, float]]:
        err = self._pose_error()
        h_i = self._h_int
        terms = {
            "position": -self.dt * float(err[:3] @ err[:3]) / 0.05**2,
            "orientation": -self.dt * float(err[3:] @ err[3:]) / 0.1**2,
            "internal": -self.dt * self.internal_weight * float(h_i @ h_i) / 100.0**2,
        }
        return sum(terms.values()), terms

    def _diverged(self) -> bool:
        err = float(np.linalg.norm(self._pose_error()[:3]))
        return err > self.divergence_distance or float(self._stretch.max()) > (
            self.grasp_loss_distance
        )

    def _task_info(self) -> dict[str, Any]:
        h_int = self._h_int.reshape(2, 6)
        G = self._G
        f_d = (G @ self._last_u)[:3]
        delta = self.R_c @ (self.shares @ self._r)
        p_d, v_d, _ = self._desired_now()
        err = self._err.copy()
        zero = np.zeros(3)
        return {
            "contact_wrenches": self.h_f.copy(),
            "internal_wrench": np.array([h_int[0, 0], h_int[0, 3], h_int[0, 4], h_int[0, 5]]),
            "internal_wrench_full": h_int.copy(),
            "internal_moment": np.cross(delta, f_d),
            "allocation_consistency": float(
                np.linalg.norm(G @ self._last_u - G @ self.h_f.ravel())
            ),
            "joint_torques": self.tau.copy(),
            "torque_clipped": int(self._n_clipped),
            "impedance_deviation": self.e_imp.copy(),
            "object_pose_error": err,
            "state": np.concatenate([self.p_c, self._rot_c, self.twist_c]),
            "reference": np.concatenate([p_d, zero, v_d, zero]),
            "tracking_error": float(np.linalg.norm(err[:3])),
            "ee_positions": self._p_e.copy(),
            "ee_references": self._p_r.copy(),
            "ee_desired": p_d + self._r,
            "grasp_stretch": self._stretch.copy(),
            "joint_positions": self.q.copy(),
        }

    # --------------------------------------------------------------- render
    def _render_setup(self) -> dict[str, Any]:
        t = np.linspace(0.0, 10.0, 400)
        path = np.array([self.desired(s)[0][1:] for s in t])
        return {
            "xlim": (-0.7, 0.7),
            "ylim": (-0.1, 1.0),
            "xlabel": "y (m)",
            "ylabel": "z (m)",
            "title": f"Two UR5 arms, trajectory {self.current_trajectory} (side view)",
            "path": path,
        }

    def _render_frame(self) -> dict[str, Any]:
        # The renderer draws one polyline ("trail"): both arms' links, then the
        # box's travelled path, separated by NaN breaks.
        pieces = []
        for k in range(2):
            T = ur5.link_transforms(self.q[k], self.arm_params[k])
            pieces.append(T[:, 1:3, 3])
            pieces.append(np.full((1, 2), np.nan))
        pieces.append(np.array(self._trail)[:, 1:])
        half = 0.5 * self.object_params.edge
        corners = np.array([[0, -half, -half], [0, half, -half], [0, half, half], [0, -half, half]])
        box = (self.p_c + corners @ self.R_c.T)[:, 1:]
        return {
            "trail": np.vstack(pieces),
            "body": box,
            "reference": self.desired(self._t)[0][1:],
            "text": f"t = {self.time:.2f} s, |p_d - p_c| = {np.linalg.norm(self._err[:3]):.3f} m",
        }
