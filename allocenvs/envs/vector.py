"""A native vector env: ``N`` robots of one id stepped, allocation included, in one compiled call.

``gym.make_vec("allocenvs:Quadrotor-Alloc-v0", num_envs=N,
vectorization_mode="vector_entry_point", allocator="wls")`` returns an
:class:`AllocVectorEnv` where :func:`native_support` says the id and the
allocator have a batched kernel (today: the quadrotor, the ROV and the Roomba,
with the raw plant, ``"pinv"``/``"none"`` or ``"wls"``), and Gymnasium's
``SyncVectorEnv`` over ``gym.make`` otherwise (the arms, whose step is
dominated by the UR5 kinematics and the load-sharing allocator, the other
allocators, a rate-limited allocator).

What is batched and what is not.  A step of all ``N`` robots is one call of a
compiled kernel, :func:`_step_batch`, that runs for each robot the functions the
single env's step runs (the demand clip, the allocator's solve with its demand
policy, warm start and "met" test, the plant's saturation, the plant's RK4 and
the observation), so the vector env cannot drift from the single env: a test
holds its observations, rewards, ends and ``info`` to ``N`` single envs' within
1e-12.  Resets, fault onsets and rendering stay in Python: each robot is a
real :class:`~allocenvs.envs._base.RobotEnv` (:attr:`AllocVectorEnv.robots`),
reset by its own ``reset`` (same seeds, same random tasks), and the batch
arrays are loaded from it; they are rare next to steps (one per episode, one
per fault).

Gymnasium 1.x conventions: autoreset ``"NextStep"`` by default (the step after
an episode's end resets that robot and returns its reset observation with
reward 0), ``"SameStep"`` on request (``info["final_obs"]`` and
``info["final_info"]`` then carry the last step), the mode in
``metadata["autoreset_mode"]``; ``info`` is a dict of arrays with a ``_key``
mask per key, exactly the dict ``SyncVectorEnv`` builds from the single envs'
``info``; ``reset(seed=s)`` seeds robot ``i`` with ``s + i``;
``reset(options={"reset_mask": mask})`` resets only the masked robots.
Per-robot tasks and faults: ``reset_options``, one dict for all robots or one
per robot, is given to every reset of that robot (autoresets included), under
the ``options`` of an explicit ``reset``.  ``render()`` draws robot 0.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from numpy.typing import NDArray

from ..allocation import ALLOCATOR_ALIASES, AllocatorLike
from ..allocation.kernels import affine, finish, matvec, max_abs, wls_active_set
from ..allocation.pseudo_inverse import PseudoInverse
from ..allocation.wls import WLS
from ..core.jit import njit_cached
from ..plants import quadrotor as plant_quadrotor
from ..plants import rov as plant_rov
from ._base import DemandBounds, FloatArray, RobotEnv, StepRecord
from ._fast import actuate, clip_demand
from .diffdrive import DiffDriveEnv
from .diffdrive import _advance_and_observe as _diff_advance
from .quadrotor import QuadrotorEnv
from .quadrotor import _advance_and_observe as _quad_advance
from .registration import ENV_IDS, _load, env_class, make_alloc_env
from .rov import ROVEnv
from .rov import _advance_and_observe as _rov_advance

__all__ = ["NATIVE_ALLOCATORS", "AllocVectorEnv", "make_alloc_vector_env", "native_support"]

#: allocators with a batched kernel (None: the raw plant); "none" is pinv's alias
NATIVE_ALLOCATORS: tuple[str | None, ...] = (None, "pinv", "wls")
#: robots with a batched kernel, by class, and the kernel's robot code
_ROBOTS: dict[type[RobotEnv], int] = {QuadrotorEnv: 0, ROVEnv: 1, DiffDriveEnv: 2}
_QUAD, _ROV, _DIFF = 0, 1, 2
_RAW, _PINV, _WLS = 0, 1, 2
#: status codes of the kernel -> info["alloc_status"]
STATUS_NAMES = ("optimal", "saturated", "max_iter", "failed", "raw", "reset")
_OPT, _SAT, _MAXIT, _FAILED, _ST_RAW, _ST_RESET = range(6)
_ENDINGS = (None, "diverged", "non-finite state")
#: rows of the reference table the batch holds per robot (refilled as episodes reach them):
#: a reset loads the first _TABLE_FIRST, each refill twice the last, up to _TABLE_BLOCK
_TABLE_BLOCK = 512
_TABLE_FIRST = 32


def native_support(env_id: str | type[RobotEnv], allocator: str | AllocatorLike | None) -> bool:
    """Whether ``env_id`` with ``allocator`` (a name, a ready allocator or None) has a batched
    kernel, i.e. whether ``gym.make_vec`` gives an :class:`AllocVectorEnv` for it."""
    cls = env_class(env_id) if isinstance(env_id, str) else env_id
    if cls not in _ROBOTS:
        return False
    if allocator is None:
        return True
    if isinstance(allocator, str):
        return ALLOCATOR_ALIASES.get(allocator, allocator) in NATIVE_ALLOCATORS
    return type(allocator) in (PseudoInverse, WLS)


# ------------------------------------------------------------------ the kernel
@njit_cached
def _allocate(
    method: int,
    i: int,
    nu_d: np.ndarray,
    Ba: np.ndarray,
    a_lo: np.ndarray,
    a_hi: np.ndarray,
    dlim: np.ndarray,
    tol_abs: np.ndarray,
    tol_rel: np.ndarray,
    P: np.ndarray,
    off: np.ndarray,
    A: np.ndarray,
    Wv_s: np.ndarray,
    b_tail: np.ndarray,
    U: np.ndarray,
    W: np.ndarray,
    cold: np.ndarray,
    max_iter: int,
    warm: bool,
) -> tuple[np.ndarray, int, int]:
    """Robot ``i``'s allocator answer, as ``Allocator.solve`` gives it: the demand policy
    (scaled to the demand limit), the method, ``finish`` (clip, "met", the safe command
    on a non-finite answer) and the warm start kept (``U``, ``W``) or dropped on failure."""
    size = max_abs(nu_d)
    nu_s = nu_d * (dlim[i] / size) if size > dlim[i] else nu_d
    m = a_lo.shape[1]
    if method == _PINV:
        u = affine(P[i], nu_s, off[i])
        status, it = _OPT, 0
    else:
        if warm:
            u0, W0 = U[i].copy(), W[i].copy()
        else:
            u0, W0 = cold[i].copy(), np.zeros(m, dtype=np.int64)
        u, Wn, it, ok = wls_active_set(
            A[i], Wv_s[i], b_tail[i], nu_s, a_lo[i], a_hi[i], u0, W0, max_iter
        )
        U[i, :] = u
        W[i, :] = Wn
        status = _OPT if ok else _MAXIT
    uo, _, _, _, finite, attained = finish(Ba[i], u, a_lo[i], a_hi[i], nu_d, tol_abs[i],
                                           tol_rel[i])  # fmt: skip
    if not finite:
        fb = np.zeros(m)
        uo, _, _, _, _, attained = finish(Ba[i], fb, a_lo[i], a_hi[i], nu_d, tol_abs[i],
                                          tol_rel[i])  # fmt: skip
        status = _FAILED
    if status == _FAILED:
        if method == _WLS:  # Allocator._finish resets a failed method's warm start
            U[i, :] = cold[i]
            W[i, :] = 0
    elif status == _OPT and not attained:
        status = _SAT
    return uo, status, it


@njit_cached
def _step_batch(
    robot: int,
    method: int,
    active: np.ndarray,
    actions: np.ndarray,
    dbox: np.ndarray,
    B: np.ndarray,
    box: np.ndarray,
    scal: np.ndarray,
    ints: np.ndarray,
    flags: np.ndarray,
    Ba: np.ndarray,
    P: np.ndarray,
    off: np.ndarray,
    A: np.ndarray,
    Wv_s: np.ndarray,
    b_tail: np.ndarray,
    U: np.ndarray,
    W: np.ndarray,
    max_iter: int,
    warm: bool,
    rec: np.ndarray,
    ns: int,
    table: np.ndarray,
    n_steps: int,
    dt: float,
    p: np.ndarray,
    n_sub: int,
    task: np.ndarray,
    circle: np.ndarray,
    tod: bool,
    obs: np.ndarray,
    reward: np.ndarray,
    sat: np.ndarray,
    summary: np.ndarray,
) -> int:
    """One step of every ``active`` robot; returns -1, or the first robot whose action is
    invalid (NaN; not finite for the raw plant), before anything has moved.

    ``rec`` (N, K) holds each robot's record, in the columns of :func:`_columns`: the
    plant state, the observation (float64), then ``nu_d, u_cmd, u, nu, vce, de,
    tracking error, reward (tracking term), time`` and the robot's extra (the
    quadrotor's attitude filter bandwidth, the ROV's raw reference input, the Roomba's
    waypoint term).  ``task``: the quadrotor's ``[divergence_distance,
    divergence_angle]``, the ROV's ``[divergence_distance, psi_weight, inertial]``, the
    Roomba's ``[divergence_distance, epsilon, terminate_at_goal]``; ``circle``: the
    ROV's task circle per robot; ``table``: the reference rows (the Roomba's waypoints).
    The per-robot arrays come packed (fewer arguments, a cheaper call): ``box`` (N, 6, m) holds the
    plant's ``u_min, u_max, gain`` and the allocator's ``u_min, u_max`` and cold start;
    ``scal`` (N, 3) the allocator's demand limit and tolerances; ``ints`` (9, N) the
    step counts, table bases, statuses, iterations and endings (and the Roomba's
    waypoint index, waypoints reached, goal counted, number of waypoints); ``flags`` (4, N) the
    fault scaling, terminated, truncated and lost; ``dbox`` (2, n) the demand box.
    """
    lim_lo, lim_hi, gain = box[:, 0], box[:, 1], box[:, 2]
    a_lo, a_hi, cold = box[:, 3], box[:, 4], box[:, 5]
    dlim, tol_abs, tol_rel = scal[:, 0], scal[:, 1], scal[:, 2]
    k, base, status, iters, ending = ints[0], ints[1], ints[2], ints[3], ints[4]
    # (the Roomba's waypoint index, waypoints reached, goal counted, count: ints[5:9])
    scaled, terminated, truncated, lost_now = flags[0], flags[1], flags[2], flags[3]
    dlo, dhi = dbox[0], dbox[1]
    N, n_act = actions.shape
    for i in range(N):
        if active[i]:
            for j in range(n_act):
                v = actions[i, j]
                if v != v or (method == _RAW and not math.isfinite(v)):
                    return i
    n_obs = obs.shape[1]
    n, m = B.shape
    c = ns + n_obs
    summary[0] = 0  # robots whose episode ended (terminated or truncated)
    summary[1] = 0  # robots lost or blown up (an info["termination"])
    for i in range(N):
        if not active[i]:
            continue
        if method == _RAW:
            u_cmd = actions[i].copy()
            nu_d = matvec(B, u_cmd)
            st, it = _ST_RAW, 0
        else:
            nu_d, _ = clip_demand(actions[i], dlo, dhi)
            u_cmd, st, it = _allocate(method, i, nu_d, Ba, a_lo, a_hi, dlim, tol_abs, tol_rel,
                                      P, off, A, Wv_s, b_tail, U, W, cold, max_iter,
                                      warm)  # fmt: skip
        u, at, nu, v_e, d_e = actuate(u_cmd, lim_lo[i], lim_hi[i], gain[i], B, nu_d)
        ua = u * gain[i] if scaled[i] else u
        row = table[i, k[i] + 1 - base[i]] if robot != _DIFF else table[i, 0]
        x = rec[i, 0:ns].copy()
        goal_done = False
        tracking = 0.0
        buf = rec[i, ns:c]
        if robot == _QUAD:
            s_new, err2 = _quad_advance(x, ua, dt, p, n_sub, row, buf)
            e_psi = buf[31]
            r = dt * math.exp(-err2 - 0.1 * e_psi * e_psi)
            lim = task[1]
            div = not (err2 <= task[0] ** 2 and abs(s_new[3]) <= lim and abs(s_new[4]) <= lim)
            e = math.sqrt(err2)
        elif robot == _ROV:
            s_new = _rov_advance(x, ua, dt, p, n_sub, task[2] != 0.0, row, buf)
            ex, ey, epsi = buf[18], buf[19], buf[20]
            r = dt * math.exp(-(ex * ex + ey * ey + task[1] * epsi * epsi))
            e = math.hypot(ex, ey)
            div = not e <= task[0]
        else:  # the Roomba: DiffDriveEnv's own compiled step, switch and observation
            n_wp = ints[8, i]
            s_new, idx, count, goal = _diff_advance(
                x, ua, dt / n_sub, p, n_sub, table[i, :n_wp], ints[5, i], ints[7, i] != 0,
                task[1], buf,
            )  # fmt: skip
            ints[5, i] = idx
            ints[6, i] += count
            ints[7, i] = goal
            e = buf[5]
            tracking = dt * math.exp(-e * e)
            rec[i, c + 2 * n + 2 * m + 5] = float(count)  # the reward's waypoint term
            r = tracking + float(count)
            div = not e <= task[0]
            goal_done = task[2] != 0.0 and ints[7, i] != 0
        rec[i, 0:ns] = s_new
        k[i] += 1
        finite = True
        for j in range(n_obs):
            o = np.float32(buf[j])
            if not math.isfinite(o):
                finite = False
            obs[i, j] = o
        lost = tod and div
        term = (not finite) or lost or (robot == _DIFF and goal_done)
        terminated[i] = term
        truncated[i] = (not term) and k[i] >= n_steps
        ending[i] = 0 if (finite and not lost) else (1 if finite else 2)
        summary[0] += terminated[i] or truncated[i]
        summary[1] += ending[i] != 0
        lost_now[i] = (not finite) or div
        if finite:
            reward[i] = r
        else:
            reward[i] = 0.0
            for j in range(n_obs):
                if not math.isfinite(obs[i, j]):
                    obs[i, j] = 0.0
        rec[i, c : c + n] = nu_d
        rec[i, c + n : c + n + m] = u_cmd
        rec[i, c + n + m : c + n + 2 * m] = u
        rec[i, c + n + 2 * m : c + 2 * n + 2 * m] = nu
        q = c + 2 * n + 2 * m
        t = k[i] * dt
        rec[i, q] = v_e
        rec[i, q + 1] = d_e
        rec[i, q + 2] = e
        rec[i, q + 3] = tracking if robot == _DIFF else r
        rec[i, q + 4] = t
        if robot == _ROV:  # the raw reference input now, as ROVEnv._raw_now
            a_, w_, cx, cy, ph, psi_r = (circle[i, 0], circle[i, 1], circle[i, 2],
                                         circle[i, 3], circle[i, 4], circle[i, 5])  # fmt: skip
            arg = w_ * t + ph
            rec[i, q + 5] = cx + a_ * math.cos(arg)
            rec[i, q + 6] = cy + a_ * math.sin(arg)
            rec[i, q + 7] = psi_r
        sat[i, :] = at
        status[i] = st
        iters[i] = it
    return -1


# --------------------------------------------------------------- the vector env
class AllocVectorEnv(VectorEnv[Any, Any, Any]):
    """``num_envs`` robots of one id, stepped together in compiled code; see the module docstring.

    Parameters
    ----------
    env_cls : str or type
        An env id (``"Quadrotor-Alloc-v0"``), a ``"module:Class"`` path or a
        :class:`RobotEnv` subclass with a batched kernel (:func:`native_support`).
    num_envs : int
        Number of robots, at least 1.
    allocator, allocator_kwargs, demand_bounds, demand_margin
        As for ``gym.make`` (:func:`~allocenvs.envs.registration.make_alloc_env`); every
        robot gets its own allocator.
    reset_options : dict or sequence of dicts, optional
        Reset options of every reset (autoresets too): one dict for all robots, or
        ``num_envs`` dicts, one per robot (per-robot tasks and faults).
    autoreset_mode : "NextStep" or "SameStep"
        Gymnasium's autoreset modes (``gymnasium.vector.AutoresetMode``).
    **env_kwargs
        The env's constructor arguments (``preset``, ``control_dt``, ``trajectory``,
        ``render_mode`` (robot 0 draws), ...).
    """

    def __init__(
        self,
        env_cls: str | type[RobotEnv],
        num_envs: int,
        allocator: str | AllocatorLike | None = "recommended",
        allocator_kwargs: Mapping[str, Any] | None = None,
        demand_bounds: DemandBounds | Literal["preset"] = "preset",
        demand_margin: float = 2.0,
        reset_options: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
        autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
        **env_kwargs: Any,
    ) -> None:
        cls = _env_cls(env_cls)
        if isinstance(allocator, str) and allocator == "recommended":
            allocator = cls.RECOMMENDED_ALLOCATOR
        if type(num_envs) is not int or num_envs < 1:
            raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
        if not native_support(cls, allocator):
            raise ValueError(
                f"{cls.__name__} with allocator {allocator!r} has no batched kernel; natively "
                f"vectorised: {', '.join(c.__name__ for c in _ROBOTS)} with allocators "
                f"{list(NATIVE_ALLOCATORS)} (gym.make_vec falls back to SyncVectorEnv)"
            )
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode must be 'NextStep' or 'SameStep', got {autoreset_mode!r}"
            ) from None
        if mode == AutoresetMode.DISABLED:
            raise ValueError("autoreset_mode must be 'NextStep' or 'SameStep', got 'Disabled'")
        if isinstance(allocator, AllocatorLike) and num_envs > 1:
            raise TypeError(
                "allocator must be a registry name or None for num_envs > 1 (each robot needs "
                "its own allocator); got a ready allocator"
            )
        if env_kwargs.get("pose", "true") != "true":
            raise ValueError(
                f"pose must be 'true' for the native vector env (its kernel observes the true "
                f"pose), got {env_kwargs['pose']!r}; use vectorization_mode='sync'"
            )
        render_mode = env_kwargs.pop("render_mode", None)
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(
                f"render_mode must be None, 'rgb_array' or 'human' for the vector env (robot 0 "
                f"draws), got {render_mode!r}"
            )
        self.envs = [
            make_alloc_env(cls, allocator, allocator_kwargs, demand_bounds, demand_margin,
                           render_mode=render_mode if i == 0 else None, **env_kwargs)
            for i in range(num_envs)
        ]  # fmt: skip
        self.robots: list[RobotEnv] = [e.unwrapped for e in self.envs]  # type: ignore[misc]
        r0 = self.robots[0]
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.metadata = {**r0.metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        self.single_action_space = r0.action_space
        self.single_observation_space = r0.observation_space
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._reset_options = _per_robot("reset_options", reset_options, num_envs)
        self._robot = _ROBOTS[cls]
        alloc = r0.allocator
        self._method = (
            _RAW if alloc is None else (_PINV if isinstance(alloc, PseudoInverse) else _WLS)
        )
        self._init_batch()
        self._autoreset = np.zeros(num_envs, dtype=np.bool_)
        self._started = False

    # ------------------------------------------------------------ batch data
    def _init_batch(self) -> None:
        N, r0 = self.num_envs, self.robots[0]
        B = r0.effectiveness_matrix()
        n, m = B.shape
        self._B = np.ascontiguousarray(B, dtype=np.float64)
        lo, hi = r0._demand_lo, r0._demand_hi
        self._dlo = np.zeros(n) if lo is None else np.ascontiguousarray(lo, dtype=np.float64)
        self._dhi = np.zeros(n) if hi is None else np.ascontiguousarray(hi, dtype=np.float64)
        # the per-robot arrays, packed as the kernel takes them (_step_batch), and views
        self._box = np.zeros((N, 6, m))
        self._box[:, 2] = 1.0
        self._lim_lo, self._lim_hi, self._gain = self._box[:, 0], self._box[:, 1], self._box[:, 2]
        self._a_lo, self._a_hi, self._cold = self._box[:, 3], self._box[:, 4], self._box[:, 5]
        self._scal = np.zeros((N, 3))
        self._ints = np.zeros((9, N), dtype=np.int64)
        self._k, self._base, self._status, self._iters, self._ending = self._ints[:5]
        self._flags = np.zeros((4, N), dtype=np.bool_)
        self._scaled, self._terminated, self._truncated = self._flags[:3]
        #: whether each robot is lost after the last step (its ``diverged()``), before any reset
        self.step_diverged = self._flags[3]
        self._dbox = np.stack([self._dlo, self._dhi])
        self._Ba = np.zeros((N, n, m))
        pinv, wls = self._method == _PINV, self._method == _WLS
        self._P = np.zeros((N, m, n) if pinv else (1, 1, 1))
        self._off = np.zeros((N, m) if pinv else (1, 1))
        self._A = np.zeros((N, n + m, m) if wls else (1, 1, 1))
        self._Wv_s = np.zeros((N, n, n) if wls else (1, 1, 1))
        self._b_tail = np.zeros((N, m) if wls else (1, 1))
        self._U = np.zeros((N, m) if wls else (1, 1))
        self._W = np.zeros((N, m) if wls else (1, 1), dtype=np.int64)
        alloc = r0.allocator
        self._max_iter = int(alloc.max_iter) if isinstance(alloc, WLS) else 0
        self._warm = bool(alloc.warm_start) if isinstance(alloc, WLS) else True
        # the robot: its record (state, observation, the step's numbers) in one array
        self._read_settings()
        if self._robot == _QUAD:
            ns, d, extra = plant_quadrotor.N_STATE, 4, 1
        elif self._robot == _ROV:
            ns, d, extra = plant_rov.N_STATE, 3, 3
        else:
            ns, d, extra = 3, 0, 1
        n_obs = _dim(self.single_observation_space)
        self._ns, self._c = ns, ns + n_obs
        q0 = self._c + 2 * n + 2 * m
        self._q = q0
        self._rec = np.zeros((N, q0 + 5 + extra))
        self._circle = np.zeros((N, 6))
        self._p = np.ascontiguousarray(r0._p)  # type: ignore[attr-defined]
        # the reference rows a block at a time (the Roomba: its waypoints, grown as needed)
        self._table = np.zeros((N, _TABLE_BLOCK, 3 * d) if d else (N, 16, 2))
        # what the last step (or reset) did, per robot, beside the record
        self._obs = np.zeros((N, n_obs), dtype=np.float32)
        self._reward = np.zeros(N)
        self._has_terms = np.zeros(N, dtype=np.bool_)
        self._sat = np.zeros((N, m), dtype=np.bool_)
        self._fault_robots: list[int] = []
        self._all = np.ones(N, dtype=np.bool_)
        self._all.flags.writeable = False
        self._names = np.array(STATUS_NAMES, dtype=object)
        self._n, self._m = n, m
        self._everyone = np.ones(N, dtype=np.bool_)  # (writeable: one kernel signature)
        self._none = np.zeros(N, dtype=np.bool_)
        self._none.flags.writeable = False
        self._act_shape = (N, _dim(self.single_action_space))
        self._refill_in = 0
        self._held = np.full(N, _TABLE_BLOCK, dtype=np.int64)  # rows of the table loaded
        self._summary = np.zeros(2, dtype=np.int64)
        self._terms_full = False  # every robot's info has reward_terms (none was just reset)
        self._col_index = self._column_index()
        self._mask_keys = [f"_{key}" for key, _ in self._col_index] + [
            "_saturated", "_alloc_status", "_alloc_iterations", "_reward_terms",
        ]  # fmt: skip
        if self._robot == _DIFF:
            self._mask_keys += [
                "_reference_rate", "_reference_acceleration", "_waypoint_index",
                "_waypoints_reached", "_n_waypoints",
            ]  # fmt: skip

    def _read_settings(self) -> None:
        """The robots' settings the kernel reads (robot 0's: every robot has the same)."""
        r0 = self.robots[0]
        if isinstance(r0, QuadrotorEnv):
            self._task = np.array([r0.divergence_distance, r0.divergence_angle])
        elif isinstance(r0, DiffDriveEnv):
            self._task = np.array([r0.divergence_distance, r0.epsilon, float(r0.terminate_at_goal)])
        else:
            assert isinstance(r0, ROVEnv)
            self._task = np.array([r0.divergence_distance, r0.psi_weight, float(r0._inertial)])
        self._settings = (r0._n_steps, r0.dt, r0.n_substeps)
        self._tod = bool(r0.terminate_on_divergence)

    def _column_index(self) -> list[tuple[str, tuple[slice, slice | int]]]:
        """Where each float ``info`` key sits in the record (:func:`_step_batch`'s columns)."""
        n, m, c, q, ns = self._n, self._m, self._c, self._q, self._ns
        o = ns  # the observation's columns
        cols: dict[str, slice | int]
        if self._robot == _QUAD:
            cols = {
                "state": slice(0, ns),
                "reference": slice(o + 16, o + 20),
                "reference_rate": slice(o + 20, o + 24),
                "reference_acceleration": slice(o + 24, o + 28),
                "attitude_filter_bandwidth": q + 5,
            }
        elif self._robot == _DIFF:
            cols = {"state": slice(0, ns), "reference": slice(o + 3, o + 5)}
        else:
            cols = {
                "state": slice(0, ns),
                "eta": slice(o, o + 3),
                "eta_dot": slice(o + 3, o + 6),
                "nu_b": slice(o + 6, o + 9),
                "reference": slice(o + 9, o + 12),
                "reference_rate": slice(o + 12, o + 15),
                "reference_acceleration": slice(o + 15, o + 18),
                "reference_input": slice(q + 5, q + 8),
                "psi_error": o + 20,
            }
        cols.update({
            "tracking_error": q + 2,
            "nu_d": slice(c, c + n),
            "u_cmd": slice(c + n, c + n + m),
            "u": slice(c + n + m, c + n + 2 * m),
            "nu": slice(c + n + 2 * m, c + 2 * n + 2 * m),
            "vce": q,
            "de": q + 1,
            "time": q + 4,
        })  # fmt: skip
        return [(key, (slice(None), col)) for key, col in cols.items()]

    def _columns(self, rec: FloatArray) -> dict[str, FloatArray]:
        """Views of ``rec`` by ``info`` key (the allocation's and the robot's float keys)."""
        return {key: rec[index] for key, index in self._col_index}

    def _load_allocator(self, i: int) -> None:
        alloc = self.robots[i].allocator
        if alloc is None:
            return
        assert isinstance(alloc, PseudoInverse | WLS)
        self._Ba[i] = alloc.B
        self._a_lo[i], self._a_hi[i] = alloc.u_min, alloc.u_max
        self._scal[i] = (alloc.demand_limit, *alloc.attain_tolerance)
        if isinstance(alloc, PseudoInverse):
            self._P[i], self._off[i] = alloc.P, alloc._offset
        else:
            self._A[i], self._Wv_s[i], self._b_tail[i] = alloc._A, alloc._Wv_s, alloc._b_tail
            self._U[i], self._W[i] = alloc._u, alloc._W
            self._cold[i] = alloc._cold_start()[0]

    def _store_allocator(self, i: int) -> None:
        """Give robot ``i``'s allocator the warm start the kernel kept."""
        alloc = self.robots[i].allocator
        if isinstance(alloc, WLS):
            alloc._u, alloc._W = self._U[i].copy(), self._W[i].copy()

    def _load_plant(self, i: int) -> None:
        r = self.robots[i]
        self._lim_lo[i], self._lim_hi[i], self._gain[i] = r._lim_lo, r._lim_hi, r._gain
        self._scaled[i] = r._faults.scaled

    def _load_table(self, i: int, start: int) -> None:
        robot = self.robots[i]
        if isinstance(robot, DiffDriveEnv):  # the waypoints, whole
            wp = robot.waypoints
            if wp.shape[0] > self._table.shape[1]:
                grown = np.zeros((self.num_envs, 2 * wp.shape[0], 2))
                grown[:, : self._table.shape[1]] = self._table
                self._table = grown
            self._table[i, : wp.shape[0]] = wp
            self._ints[5:9, i] = (robot.index, robot.reached, robot._goal_counted, wp.shape[0])
            self._base[i] = 1 << 40  # never refilled
            return
        tab = robot._table  # type: ignore[attr-defined]
        rows = _TABLE_FIRST if start == 0 else min(_TABLE_BLOCK, 2 * int(self._held[i]))
        self._table[i, :rows] = tab.rows(start + rows)[start:]
        self._base[i], self._held[i] = start, rows
        self._refill_in = 0

    def _load_reset(self, i: int) -> None:
        """Load robot ``i``, just reset, into the batch (its state, task, allocator, record)."""
        r = self.robots[i]
        self._k[i] = r._k
        info = r.current_info()
        cols = self._columns(self._rec[i : i + 1])
        for key, view in cols.items():
            view[0] = info[key]
        ns = self._ns
        if self._robot == _QUAD:
            assert isinstance(r, QuadrotorEnv)
            self._rec[i, ns : self._c] = r._buf
        elif isinstance(r, DiffDriveEnv):
            self._rec[i, ns : self._c] = r._observation()
            self._rec[i, ns + 3 : ns + 5] = r.waypoints[r.index]  # float64, as info has it
        else:
            assert isinstance(r, ROVEnv)
            self._rec[i, ns : self._c] = r._obs
            self._circle[i] = r._circle
        self._load_table(i, 0)
        self._load_plant(i)
        self._load_allocator(i)
        self._obs[i] = r._observation()
        self._reward[i] = 0.0
        self._has_terms[i] = False
        self._terms_full = False
        self._terminated[i] = self._truncated[i] = False
        self._sat[i] = info["saturated"]
        self._status[i], self._iters[i] = _ST_RESET, 0
        self._ending[i] = 0
        if r._faults:
            if i not in self._fault_robots:
                self._fault_robots.append(i)
        elif i in self._fault_robots:
            self._fault_robots.remove(i)

    def _sync_robot(self, i: int) -> None:
        """Write the batch's robot ``i`` back into its :class:`RobotEnv` (for render, call)."""
        r = self.robots[i]
        r._k = int(self._k[i])
        row = self._rec[i]
        ns, c, q = self._ns, self._c, self._q
        if self._robot == _QUAD:
            assert isinstance(r, QuadrotorEnv)
            r.state = row[:ns].copy()
            r._buf[:] = row[ns:c]
            r._err2 = float(row[q + 2]) ** 2
        elif isinstance(r, DiffDriveEnv):
            r.state = row[:ns].copy()
            r.index, r.reached = int(self._ints[5, i]), int(self._ints[6, i])
            r._goal_counted = bool(self._ints[7, i])
            r._new_reached = int(row[q + 5]) if self._status[i] != _ST_RESET else r._new_reached
        else:
            assert isinstance(r, ROVEnv)
            r._x = row[:ns].copy()
            r._obs[:] = row[ns:c]
        self._store_allocator(i)
        if self._status[i] != _ST_RESET:
            cols = {key: np.copy(v[0]) for key, v in self._columns(self._rec[i : i + 1]).items()}
            terms: dict[str, float] = {}
            if self._has_terms[i]:
                terms["tracking"] = float(row[q + 3])
                if self._robot == _DIFF:
                    terms["waypoint"] = float(row[q + 5])
            r.last_step = StepRecord(
                cols["nu_d"], cols["u_cmd"], cols["u"], cols["nu"], float(cols["vce"]),
                float(cols["de"]), self._sat[i].copy(), STATUS_NAMES[self._status[i]],
                int(self._iters[i]), terms, _ENDINGS[self._ending[i]],
                float(cols["tracking_error"]),
                self._B * self._gain[i] if self._scaled[i] else self._B,
            )  # fmt: skip

    # ------------------------------------------------------------ gym API
    def reset(
        self,
        *,
        seed: int | Sequence[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset every robot (or those of ``options["reset_mask"]``); robot ``i`` gets seed
        ``seed + i`` (or ``seed[i]``) and ``reset_options`` under ``options``."""
        N = self.num_envs
        if seed is None or isinstance(seed, int | np.integer):
            seeds = [None if seed is None else int(seed) + i for i in range(N)]
        else:
            seeds = list(seed)
            if len(seeds) != N:
                raise ValueError(f"seed must have num_envs = {N} entries, got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(N, dtype=np.bool_)
        elif not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (N,)):
            raise TypeError(f"options['reset_mask'] must be a bool numpy array of shape ({N},)")
        for i in np.flatnonzero(mask):
            self._reset_robot(int(i), seeds[i], options)
        self._autoreset = self._autoreset & ~mask
        self._started = True
        rows = mask if not mask.all() else None
        return self._obs.copy(), self._info(rows)

    def _reset_robot(self, i: int, seed: int | None, options: Mapping[str, Any]) -> None:
        self.robots[i].reset(seed=seed, options={**self._reset_options[i], **options})
        self._load_reset(i)

    def step(
        self, actions: Any
    ) -> tuple[
        NDArray[np.float32], FloatArray, NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]
    ]:
        """Step every robot (autoresetting those whose episode ended, as the mode says)."""
        if not self._started:
            raise gym.error.ResetNeeded("call reset() before step()")
        N = self.num_envs
        a = actions
        if not (type(a) is np.ndarray and a.dtype == np.float64 and a.flags.c_contiguous):
            a = np.ascontiguousarray(actions, dtype=np.float64)
        if a.shape != self._act_shape:
            raise ValueError(f"actions has shape {a.shape}, expected {self._act_shape}")
        n_steps, dt, n_sub = self._settings
        next_step = self.autoreset_mode == AutoresetMode.NEXT_STEP
        any_reset = next_step and bool(self._autoreset.any())
        resetting = self._autoreset if any_reset else self._none
        active = ~resetting if any_reset else self._everyone
        for i in self._fault_robots:
            r = self.robots[i]
            if active[i] and r._faults.pending(int(self._k[i]) * r.control_dt):
                self._sync_robot(i)
                r._apply_faults()
                self._load_plant(i)
                self._load_allocator(i)
        if self._refill_in <= 0:  # a table block runs out: the next rows the episodes reach
            for j in np.flatnonzero(self._k + 1 >= self._base + self._held).tolist():
                self._load_table(j, int(self._k[j]) + 1)
            self._refill_in = int(np.min(self._base + self._held - 1 - self._k))
        self._refill_in -= 1
        bad = _step_batch(
            self._robot, self._method, active, a, self._dbox, self._B, self._box, self._scal,
            self._ints, self._flags, self._Ba, self._P, self._off, self._A, self._Wv_s,
            self._b_tail, self._U, self._W, self._max_iter, self._warm, self._rec, self._ns,
            self._table, n_steps, dt, self._p, n_sub, self._task, self._circle, self._tod,
            self._obs, self._reward, self._sat, self._summary,
        )  # fmt: skip
        if bad >= 0:
            what = "finite" if self._method == _RAW else "free of NaN"
            raise ValueError(f"actions[{bad}] (env {bad}) must be {what}, got {a[bad]}")
        n_done, n_ended = int(self._summary[0]), int(self._summary[1])
        if any_reset:
            self._has_terms[active] = True
            self.step_diverged[resetting] = False
            for j in np.flatnonzero(resetting).tolist():
                self._reset_robot(j, None, {})
        else:
            self._has_terms.fill(True)
            self._terms_full = True
        if not n_done:
            info = self._info(n_ended=n_ended)
            self._autoreset = self._none
        elif next_step:
            info = self._info(n_ended=n_ended)
            self._autoreset = self._terminated | self._truncated
        else:  # same-step autoreset: the last step's obs and info go in final_obs, final_info
            done = self._terminated | self._truncated
            final_info = _restrict(self._info(n_ended=n_ended), done)
            final_obs = np.full(N, None, dtype=object)
            ended = (self._reward.copy(), self._terminated.copy(), self._truncated.copy())
            for j in np.flatnonzero(done).tolist():
                final_obs[j] = self._obs[j].copy()
                self._reset_robot(j, None, {})
            self._reward[:], self._terminated[:], self._truncated[:] = ended
            info = self._info()
            info["final_obs"], info["_final_obs"] = final_obs, done.copy()
            info["final_info"], info["_final_info"] = final_info, done.copy()
        return (self._obs.copy(), self._reward.copy(), self._terminated.copy(),
                self._truncated.copy(), info)  # fmt: skip

    # ------------------------------------------------------------------ info
    def _info(
        self, rows: NDArray[np.bool_] | None = None, n_ended: int | None = None
    ) -> dict[str, Any]:
        """``info`` as ``SyncVectorEnv`` batches the robots' (all rows, or ``rows`` only);
        ``n_ended``: how many robots have an ending, if known (the kernel counts them)."""
        N = self.num_envs
        q = self._q
        rec = self._rec.copy()
        info: dict[str, Any] = self._columns(rec)
        info["saturated"] = self._sat.copy()
        info["alloc_status"] = self._names[self._status]
        info["alloc_iterations"] = self._iters.copy()
        names = [("tracking", q + 3)] + ([("waypoint", q + 5)] if self._robot == _DIFF else [])
        terms_info: dict[str, Any] = {}
        if rows is None and self._terms_full:
            for name, col in names:
                terms_info[name], terms_info[f"_{name}"] = rec[:, col], self._all
        else:
            terms = self._has_terms.copy() if rows is None else self._has_terms & rows
            if terms.any():
                for name, col in names:
                    terms_info[name] = np.where(terms, rec[:, col], 0.0)
                    terms_info[f"_{name}"] = terms
        info["reward_terms"] = terms_info
        if self._robot == _DIFF:
            info["reference_rate"] = np.zeros((N, 2))
            info["reference_acceleration"] = np.zeros((N, 2))
            info["waypoint_index"] = self._ints[5].copy()
            info["waypoints_reached"] = self._ints[6].copy()
            info["n_waypoints"] = self._ints[8].copy()
        full = self._all if rows is None else rows.copy()
        info.update(dict.fromkeys(self._mask_keys, full))
        if n_ended is None or n_ended:
            ended = self._ending != 0
            if rows is not None:
                ended &= rows
        if (n_ended is None or n_ended) and ended.any():
            term = np.full(N, None, dtype=object)
            for j in np.flatnonzero(ended).tolist():
                term[j] = _ENDINGS[self._ending[j]]
            info["termination"], info["_termination"] = term, ended
        faulted = [i for i in self._fault_robots if rows is None or rows[i]]
        if faulted:
            active = np.full(N, None, dtype=object)
            mask = np.zeros(N, dtype=np.bool_)
            for j in faulted:
                r = self.robots[j]
                active[j] = r._faults.active(int(self._k[j]) * r.control_dt)
                mask[j] = True
            info["faults"], info["_faults"] = active, mask
        return info

    # --------------------------------------------------------- the rest of it
    def render(self) -> Any:
        """Robot 0's frame (``render_mode`` ``"rgb_array"`` or ``"human"``)."""
        self._sync_robot(0)
        return self.robots[0].render()

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """Call (or read) ``name`` on every robot's env, after bringing it up to date."""
        out = []
        for i, env in enumerate(self.envs):
            self._sync_robot(i)
            attr = env.get_wrapper_attr(name)
            out.append(attr(*args, **kwargs) if callable(attr) else attr)
        return tuple(out)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Read ``name`` of every robot's env."""
        return self.call(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Set ``name`` on every robot's env; the robots share their settings in the kernel,
        so one value for all (a list or tuple of ``num_envs`` equal values is accepted)."""
        vals = list(values) if isinstance(values, list | tuple) else [values] * self.num_envs
        if len(vals) != self.num_envs or any(not _same(v, vals[0]) for v in vals):
            raise ValueError(
                f"values must be one value for every robot (the kernel shares {name!r}), "
                f"got {values!r}"
            )
        for env in self.envs:
            env.set_wrapper_attr(name, vals[0])
        self._read_settings()

    def close_extras(self, **kwargs: Any) -> None:
        """Close every robot's env."""
        for env in self.envs:
            env.close()


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(np.all(np.asarray(a) == np.asarray(b)))
    except (TypeError, ValueError):
        return a is b


def _dim(space: gym.Space[Any]) -> int:
    shape = space.shape
    assert shape is not None and len(shape) == 1
    return int(shape[0])


def _restrict(info: dict[str, Any], rows: NDArray[np.bool_]) -> dict[str, Any]:
    """``info`` with every ``_key`` mask narrowed to ``rows`` (the ``final_info`` of the done)."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            out[key] = value & rows
        elif isinstance(value, dict):
            out[key] = _restrict(value, rows)
        else:
            out[key] = value
    return out


def _per_robot(
    what: str, value: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None, n: int
) -> list[dict[str, Any]]:
    if value is None:
        return [{} for _ in range(n)]
    if isinstance(value, Mapping):
        return [dict(value) for _ in range(n)]
    items = list(value)
    if len(items) != n or not all(isinstance(v, Mapping) for v in items):
        raise ValueError(f"{what} must be a dict or a sequence of num_envs = {n} dicts")
    return [dict(v) for v in items]


def _env_cls(env_cls: str | type[RobotEnv]) -> type[RobotEnv]:
    """The class of an id, of a ``"module:Class"`` path (the ids' spec), or the class itself."""
    if isinstance(env_cls, str):
        key = env_cls.removeprefix("allocenvs:")
        return env_class(key) if key in ENV_IDS else _load(env_cls)
    return env_cls


def make_alloc_vector_env(
    num_envs: int,
    env_cls: str | type[RobotEnv],
    allocator: str | AllocatorLike | None = "recommended",
    autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
    **kwargs: Any,
) -> VectorEnv[Any, Any, Any]:
    """The ids' ``vector_entry_point``: an :class:`AllocVectorEnv` where :func:`native_support`
    says so, else ``SyncVectorEnv`` over ``gym.make`` (same arguments, same autoreset mode)."""
    cls = _env_cls(env_cls)
    if isinstance(allocator, str) and allocator == "recommended":
        allocator = cls.RECOMMENDED_ALLOCATOR
    if native_support(cls, allocator):
        return AllocVectorEnv(cls, num_envs, allocator, autoreset_mode=autoreset_mode, **kwargs)
    reset_options = kwargs.pop("reset_options", None)
    if reset_options is not None:
        raise TypeError("reset_options is an argument of the native vector env only")

    def make() -> gym.Env[Any, Any]:
        return make_alloc_env(cls, allocator, **kwargs)

    return gym.vector.SyncVectorEnv(
        [make for _ in range(num_envs)], autoreset_mode=AutoresetMode(autoreset_mode)
    )
