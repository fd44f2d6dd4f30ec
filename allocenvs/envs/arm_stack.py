"""The two arms' own control stack: impedance, second-order CLIK and computed torque at 1 kHz.

From the allocation's point of view this stack is part of the plant of
:class:`~allocenvs.envs.coop_manipulators.CoopManipulatorsEnv`: it turns each
arm's end-effector wrench command ``h_i`` into joint torques and moves the
arms and the box.  Per 10 ms control period and arm (dissertation §3.4):

1. impedance (eq. 3.114), integrated exactly with ``h_i`` held (U-27)::

       M_d e_i'' + D_d e_i' + K_d e_i = h_i,
       p_r,i = p_d,i + e_i,p,  R_r,i = exp([e_i,o]^) R_d,i,  v_r,i = v_d,i + e_i',
       a_r,i = a_d,i + e_i''

2. second-order CLIK (eq. 3.105) on the joint reference ``(q_d, qd_d)`` with the
   damped least-squares inverse and the rotation-vector error (U-26)::

       qdd_d = J(q_d)^# [a_r + K_DV (v_r - J qd_d) + K_PV e(chi_r, k(q_d)) - Jdot qd_d]

3. ``n_substeps`` samples of computed torque + PID (eq. 3.107-3.109) at 1 kHz
   (U-25: the wrist's PD pole is unstable when sampled at 10 ms)::

       tau = M(q) qdd_d + C qd + G + K_PC e_q + K_DC e_q' + K_IC int e_q + J^T h_f,meas,

   with ``q_d, qd_d`` the exact integral of the held ``qdd_d`` at each sample,
   clipped to the joint torque limits when ``torque_limit``; each sample ends
   with one :func:`~allocenvs.plants.grasped_object.coupled_step` of both arms
   and the box.

:class:`ArmStack` holds the frozen parameters (the gains, the packed robot,
box and contact data, the exact impedance discretisation); :func:`step` is
pure: it maps a :class:`StackState` and the commands to the next state.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ..core import spatial
from ..core.jit import njit_cached
from ..core.linalg import cholesky_solve
from ..plants import grasped_object as obj_plant
from ..plants import ur5

__all__ = ["ArmStack", "CoopControlParams", "StackState", "initial_state", "step"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CoopControlParams:
    """Gains of the arm-level controllers (Tables 4.20 and 4.21; U-25, U-26).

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


# Rows of ArmStack.gains, the packed gain table the control kernel reads.
_ROW_K_PV = 0
_ROW_K_DV = 1
_ROW_K_PC = 2
_ROW_K_IC = 3
_ROW_K_DC = 4


@njit_cached
def _control_kernel(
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
    """Steps 2 and 3 of the module docstring for both arms (one compiled call).

    ``gains`` rows: K_PV, K_DV, K_PC, K_IC, K_DC.  Returns the new arm, joint
    reference, PID-integral and object states, the contact wrenches at the new
    state (2, 6), the last torques (2, 6), the CLIK acceleration (2, 6) and the
    number of 1 ms samples with a clipped torque.
    """
    n_arms = q.shape[0]
    K_PV, K_DV, K_PC = gains[_ROW_K_PV], gains[_ROW_K_DV], gains[_ROW_K_PC]
    K_IC, K_DC = gains[_ROW_K_IC], gains[_ROW_K_DC]
    # Second-order CLIK (3.105) with the DLS inverse, on the joint reference.
    qdd_ref = np.empty((n_arms, 6))
    for k in range(n_arms):
        p, R, J, jdqd = ur5.arm_kinematics(q_ref[k], qd_ref[k], arms[k])
        e = np.empty(6)
        e[:3] = p_r[k] - p
        e[3:] = spatial.so3_log_kernel(R_r[k] @ R.T)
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
                r, R_ci = obj_plant.grasp_geometry(obj, k)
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
        r, R_ci = obj_plant.grasp_geometry(obj, k)
        h_f, _ = obj_plant.contact_kernel(p_e, R_e, J @ qd[k], p_c, R_c, tw_c, r, R_ci, contact)
        h_f_all[k] = h_f
    return q, qd, q_ref_new, qd_ref_new, z_int, p_c, R_c, tw_c, h_f_all, tau, qdd_ref, n_clipped


class StackState(NamedTuple):
    """The stack's state between control periods (arrays, shapes per arm ``(2, ...)``)."""

    q: FloatArray  # joint angles (2, 6), rad
    qd: FloatArray  # joint speeds (2, 6), rad/s
    q_ref: FloatArray  # CLIK joint reference (2, 6)
    qd_ref: FloatArray  # its rate (2, 6)
    z_int: FloatArray  # PID integral of e_q (2, 6)
    p_c: FloatArray  # box position (3,)
    R_c: FloatArray  # box orientation (3, 3)
    twist_c: FloatArray  # box twist [v; w] (6,)
    e_imp: FloatArray  # impedance deviation (2, 6): position, rotation vector
    ed_imp: FloatArray  # its rate (2, 6)
    h_f: FloatArray  # measured contact wrenches (2, 6)
    tau: FloatArray  # last joint torques (2, 6)
    n_clipped: int  # 1 ms samples of the last period with a clipped torque
    p_r: FloatArray  # end-effector position references of the last period (2, 3)


def initial_state(q0: FloatArray, p_c: FloatArray, R_c: FloatArray) -> StackState:
    """At rest: ``q = q_d = q0``, every rate, integral, deviation and wrench zero."""
    z = np.zeros((2, 6))
    q = np.array(q0, dtype=np.float64)
    return StackState(q, z.copy(), q.copy(), z.copy(), z.copy(), np.array(p_c, dtype=np.float64),
                      np.array(R_c, dtype=np.float64), np.zeros(6), z.copy(), z.copy(),
                      z.copy(), z.copy(), 0, np.zeros((2, 3)))  # fmt: skip


@dataclass(frozen=True)
class ArmStack:
    """Frozen parameters of the stack for one control period ``dt``.

    Build it with :meth:`build`; the arrays are the packed forms the compiled
    kernels take.
    """

    control: CoopControlParams
    dt: float
    n_substeps: int
    torque_limit: bool
    arms: FloatArray
    obj: FloatArray
    contact: FloatArray
    tau_max: FloatArray
    gains: FloatArray
    imp_A: FloatArray
    imp_B: FloatArray
    R_ci: FloatArray

    @classmethod
    def build(
        cls,
        control: CoopControlParams,
        arm_params: list[ur5.UR5Params],
        object_params: obj_plant.ObjectParams,
        contact: obj_plant.ContactParams,
        dt: float,
        n_substeps: int,
        torque_limit: bool,
    ) -> ArmStack:
        c = control
        A = np.empty((6, 2, 2))
        Bm = np.empty((6, 2))
        for j in range(6):  # exact ZOH of each impedance axis: [e, e'] <- A [e, e'] + B h
            m, d, k = c.M_d[j], c.D_d[j], c.K_d[j]
            aug = np.zeros((3, 3))
            aug[:2, :2] = [[0.0, 1.0], [-k / m, -d / m]]
            aug[1, 2] = 1.0 / m
            E = scipy.linalg.expm(aug * dt)
            A[j], Bm[j] = E[:2, :2], E[:2, 2]
        return cls(
            control=c, dt=float(dt), n_substeps=int(n_substeps), torque_limit=bool(torque_limit),
            arms=np.ascontiguousarray(np.stack([ur5.pack(a) for a in arm_params])),
            obj=obj_plant.pack_object(object_params), contact=obj_plant.pack_contact(contact),
            tau_max=np.array([a.tau_max for a in arm_params]),
            gains=np.array([c.K_PV, c.K_DV, c.K_PC, c.K_IC, c.K_DC]),  # rows _ROW_K_*
            imp_A=A, imp_B=Bm, R_ci=np.array(object_params.R_ci),
        )  # fmt: skip


def step(
    stack: ArmStack,
    s: StackState,
    h: FloatArray,
    p_d: FloatArray,
    tw_d: FloatArray,
    acc_d: FloatArray,
) -> StackState:
    """One control period: the state after the wrench commands ``h`` (2, 6) are held.

    ``p_d`` (2, 3), ``tw_d`` (2, 6), ``acc_d`` (2, 6): the end effectors' desired
    position, twist and acceleration at the start of the period (eq. 3.90).
    """
    c = stack.control
    M_d, D_d, K_d = np.array(c.M_d), np.array(c.D_d), np.array(c.K_d)
    # Impedance (3.114): reference = desired + deviation, at the start of the period.
    edd = (h - D_d * s.ed_imp - K_d * s.e_imp) / M_d
    p_r = np.ascontiguousarray(p_d + s.e_imp[:, :3])
    R_r = np.empty((2, 3, 3))
    for k in range(2):
        R_r[k] = spatial.so3_exp_kernel(np.ascontiguousarray(s.e_imp[k, 3:])) @ stack.R_ci[k]
    v_r = tw_d + s.ed_imp
    a_r = acc_d + edd
    out = _control_kernel(
        s.q, s.qd, s.q_ref, s.qd_ref, s.z_int.copy(), s.p_c, s.R_c, s.twist_c,
        p_r, R_r, v_r, a_r, stack.arms, stack.obj, stack.contact, stack.gains,
        c.clik_damping, c.compensate_contact, stack.tau_max, stack.torque_limit,
        stack.dt / stack.n_substeps, stack.n_substeps,
    )  # fmt: skip
    q, qd, q_ref, qd_ref, z_int, p_c, R_c, tw_c, h_f, tau, _, n_clipped = out
    # Exact ZOH update of the impedance state with h held over the period.
    x = np.stack([s.e_imp, s.ed_imp], axis=-1)  # (2, 6, 2)
    x = np.einsum("jab,kjb->kja", stack.imp_A, x) + stack.imp_B[None] * h[..., None]
    return StackState(q, qd, q_ref, qd_ref, z_int, p_c, R_c, tw_c, x[..., 0].copy(),
                      x[..., 1].copy(), h_f, tau, int(n_clipped), p_r)  # fmt: skip
