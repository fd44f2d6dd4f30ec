"""The lap floor: the smallest VCE any allocator of a criterion can have on the ROV's circles.

With perfect tracking the ROV of the thesis preset (the inertial plant
``M chi_ddot = B sat(u)``, I-17) needs the wrench ``nu_d(t) = M chi_d_ddot(t)``
along its reference.  Where that demand lies outside the attainable set
``{B u : u_min <= u <= u_max}`` no allocator can meet it, and at each sample
the smallest VCE ``||nu_d - B u||`` an allocator of each criterion can reach is:

* ``"l2"`` (a QP such as WLSAS or PDIP, unweighted): ``min ||nu_d - B u||_2``
  over the box, by :func:`scipy.optimize.lsq_linear`: the floor of every
  allocator whatsoever;
* ``"l1"`` (the Simplex LP): the 2-norm of the residual of
  ``min ||nu_d - B u||_1`` over the box, by :func:`scipy.optimize.linprog`
  (HiGHS; where the l1 optimum is not unique, HiGHS' vertex);
* ``"dca"`` (direction preserving): ``(1 - a) ||nu_d||`` for the largest
  ``a`` in ``[0, 1]`` with ``B u = a nu_d``, ``u`` in the box (``linprog``).

The demand, ``B``, the box and the masses are read from the env
(:class:`~allocenvs.envs.rov.ROVEnv`, ``preset="thesis"`` by default) and the
samples are those of the runs' scores (:class:`~allocenvs.agents.metrics.MetricAccumulator`
with the env's ``METRIC_INTERVAL``): the window from ``METRIC_START`` (0.45 s,
D-10) and the steady laps from the end of the first lap (``lap_period``,
:mod:`allocenvs.agents.steady_laps`).  None of the solvers is this library's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog, lsq_linear

from allocenvs.envs.rov import ROVEnv
from allocenvs.plants.rov import mass_matrix

from .metrics import MetricAccumulator

__all__ = [
    "CRITERIA",
    "Criterion",
    "FloorSummary",
    "floor_vce",
    "lap_demand",
    "lap_floor",
]

Criterion = Literal["l2", "l1", "dca"]
#: the allocation criteria whose floor is computed (module docstring)
CRITERIA: tuple[str, ...] = get_args(Criterion)
#: a demand whose l1 distance to the attainable set is below this (N) is attainable
_ATTAINABLE_TOL = 1e-7

FloatArray = NDArray[np.float64]


def _box(B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike) -> tuple[FloatArray, ...]:
    B = np.atleast_2d(np.asarray(B, dtype=np.float64))
    lo = np.asarray(u_min, dtype=np.float64).reshape(-1)
    hi = np.asarray(u_max, dtype=np.float64).reshape(-1)
    m = B.shape[1]
    if lo.shape != (m,) or hi.shape != (m,):
        raise ValueError(f"u_min and u_max must have B's {m} columns, got {lo.shape}, {hi.shape}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo <= hi)):
        raise ValueError(f"u_min <= u_max must hold, finite, got {lo} and {hi}")
    return B, lo, hi


def _l1(B: FloatArray, lo: FloatArray, hi: FloatArray, nu: FloatArray) -> FloatArray:
    """The residual ``nu - B u`` of ``min ||nu - B u||_1``, u in the box (HiGHS)."""
    k, m = B.shape
    # variables [u (m), s (k)], s >= |nu - B u|
    c = np.concatenate([np.zeros(m), np.ones(k)])
    eye = np.eye(k)
    a_ub = np.block([[B, -eye], [-B, -eye]])
    b_ub = np.concatenate([nu, -nu])
    bounds = [(lo[j], hi[j]) for j in range(m)] + [(0.0, None)] * k
    res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
    if res.status != 0:
        raise RuntimeError(f"HiGHS (l1 floor) failed: {res.message}")
    out: FloatArray = nu - B @ res.x[:m]
    return out


def _dca_scale(B: FloatArray, lo: FloatArray, hi: FloatArray, nu: FloatArray) -> float:
    """The largest ``a`` in [0, 1] with ``B u = a nu``, u in the box (HiGHS)."""
    k, m = B.shape
    c = np.concatenate([np.zeros(m), [-1.0]])
    a_eq = np.hstack([B, -nu.reshape(k, 1)])
    bounds = [(lo[j], hi[j]) for j in range(m)] + [(0.0, 1.0)]
    res = linprog(c, A_eq=a_eq, b_eq=np.zeros(k), bounds=bounds, method="highs")
    if res.status != 0:
        # a = 0 is feasible only when 0 is in the box; otherwise no u keeps the direction
        return 0.0 if res.status == 2 else math.nan
    return float(min(1.0, max(0.0, res.x[m])))


def floor_vce(
    B: ArrayLike,
    u_min: ArrayLike,
    u_max: ArrayLike,
    nu_d: ArrayLike,
    criterion: Criterion = "l2",
) -> FloatArray:
    """The smallest VCE ``||nu_d - B u||_2`` an allocator of ``criterion`` reaches, per demand.

    Parameters
    ----------
    B : array_like, shape (k, m)
        Effectiveness matrix.
    u_min, u_max : array_like, shape (m,)
        The actuator box.
    nu_d : array_like, shape (k,) or (n, k)
        Demands, one per row.
    criterion : {"l2", "l1", "dca"}
        Module docstring.

    Returns
    -------
    numpy.ndarray, shape (n,)
        The VCE floor of each demand, N (0 where the demand is attainable).

    Raises
    ------
    ValueError
        An unknown ``criterion``, or shapes that do not match ``B``.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    return _floors(B, u_min, u_max, nu_d, (criterion,))[criterion]


def _floors(
    B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike, nu_d: ArrayLike, criteria: Sequence[str]
) -> dict[str, FloatArray]:
    """:func:`floor_vce` for several criteria at once (one l1 solve per demand)."""
    B_, lo, hi = _box(B, u_min, u_max)
    nus = np.atleast_2d(np.asarray(nu_d, dtype=np.float64))
    if nus.ndim != 2 or nus.shape[1] != B_.shape[0]:
        raise ValueError(f"nu_d must have B's {B_.shape[0]} rows per demand, got {nus.shape}")
    out = {c: np.zeros(nus.shape[0]) for c in criteria}
    for i, nu in enumerate(nus):
        r1 = _l1(B_, lo, hi, nu)
        if np.abs(r1).sum() <= _ATTAINABLE_TOL * (1.0 + np.abs(nu).sum()):
            continue  # attainable: every criterion meets it
        for crit in criteria:
            if crit == "l1":
                out[crit][i] = float(np.linalg.norm(r1))
            elif crit == "l2":
                res = lsq_linear(B_, nu, bounds=(lo, hi), method="bvls", tol=1e-12)
                out[crit][i] = float(np.linalg.norm(nu - B_ @ res.x))
            else:
                out[crit][i] = (1.0 - _dca_scale(B_, lo, hi, nu)) * float(np.linalg.norm(nu))
    return out


def lap_demand(
    trajectory: int,
    duration: float = 60.0,
    preset: str = "thesis",
    B_variant: str | None = None,
    control_dt: float = 1e-3,
) -> tuple[FloatArray, FloatArray, ROVEnv]:
    """The perfect-tracking demand ``nu_d(t_k) = M chi_d_ddot(t_k)`` at every control step.

    Returns ``(t, nu_d, env)``: the times ``k control_dt`` (k = 0 .. duration /
    control_dt), the demands (one row each), and the env (reset) they were read
    from, whose ``effectiveness_matrix()`` and ``actuator_limits`` are the
    plant's.  Only the inertial plant's demand is ``M chi_d_ddot``: a preset or
    ``params`` with the body-frame plant is a ValueError.
    """
    env = ROVEnv(trajectory=trajectory, preset=preset, B_variant=B_variant,
                 control_dt=control_dt, duration=duration)  # fmt: skip
    if env.params.frame != "inertial_literal":
        raise ValueError(
            f"preset must give the inertial plant (M chi_ddot = B u), got frame "
            f"{env.params.frame!r} from preset {preset!r}"
        )
    env.reset(seed=0)
    n = round(env.duration / env.control_dt) + 1
    rows = env.reference_rows(n)
    acc = rows[:, 6:9]
    nu_d: FloatArray = np.ascontiguousarray(acc @ mass_matrix(env.params).T, dtype=np.float64)
    t: FloatArray = np.arange(n, dtype=np.float64) * env.control_dt
    return t, nu_d, env


@dataclass(frozen=True)
class FloorSummary:
    """The VCE floor of one trajectory and criterion over the two windows, N."""

    trajectory: int
    criterion: str
    vce_max: float
    vce_mean: float
    vce_max_laps: float
    vce_mean_laps: float
    unattainable: float  # fraction of the steady-lap samples out of reach


def _window(acc: MetricAccumulator, vce: FloatArray, ks: Sequence[int]) -> tuple[float, float]:
    for k in ks:
        if acc.is_sample(k):
            acc.add(float(vce[k]), 0.0, 0.0, False)
    s = acc.result()
    return s["vce_max"], s["vce_mean"]


def lap_floor(
    trajectories: Sequence[int] = (1, 2, 3),
    criteria: Sequence[str] = CRITERIA,
    duration: float = 60.0,
    preset: str = "thesis",
    B_variant: str | None = None,
) -> list[FloorSummary]:
    """The floor of each trajectory and criterion: max and mean over the scores' windows.

    The samples are the runs' (every ``METRIC_INTERVAL`` from ``METRIC_START``,
    and from ``lap_period`` for the steady laps); ``duration`` (s) is the
    runs' length.
    """
    out = []
    for traj in trajectories:
        t, nu_d, env = lap_demand(traj, duration, preset, B_variant)
        dt, every = env.control_dt, env.METRIC_INTERVAL
        first = MetricAccumulator(dt, env.METRIC_START, every)
        ks = [k for k in range(len(t)) if first.is_sample(k)]
        B = env.effectiveness_matrix()
        lo, hi = env.actuator_limits
        laps = MetricAccumulator(dt, env.lap_period, every)
        lap_ks = [k for k in ks if laps.is_sample(k)]
        bad = [c for c in criteria if c not in CRITERIA]
        if bad:
            raise ValueError(f"criteria must be among {', '.join(CRITERIA)}, got {bad}")
        floors = _floors(B, lo, hi, nu_d[ks], criteria)
        for crit in criteria:
            vce = np.full(len(t), np.nan)
            vce[ks] = floors[crit]
            mx, mean = _window(MetricAccumulator(dt, env.METRIC_START, every), vce, ks)
            mx_l, mean_l = _window(MetricAccumulator(dt, env.lap_period, every), vce, ks)
            out_of_reach = float(np.mean(vce[lap_ks] > 0)) if lap_ks else math.nan
            out.append(FloorSummary(traj, crit, mx, mean, mx_l, mean_l, out_of_reach))
        env.close()
    return out
