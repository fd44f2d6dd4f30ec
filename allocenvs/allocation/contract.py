"""Check one allocation's result against the documented contract, with numpy.

:func:`check_result` recomputes, from the data of the call, everything
``docs/allocation.md`` ("The result", "Statuses", "The tolerance of met") says
an :class:`~allocenvs.allocation.AllocationResult` must satisfy, and returns
the violations it finds as sentences (an empty list: the result keeps the
contract).  It uses numpy only, not the library's compiled kernels, so it is an
independent check of them; use it on an allocator of your own (registered with
:func:`~allocenvs.allocation.register_allocator`) to see that it answers as the
built-in ones do::

    res = alloc(nu_d)
    assert not (bad := check_result(alloc, res, nu_d)), bad

It returns the list rather than raising so that a soak run can count and
report every violation of many calls; a test asserts that the list is empty.

What it cannot see from one call: whether ``u`` is the method's optimum (that
needs an oracle of the method's own problem) and whether a ``failed`` answer
reset the warm start (that needs the next call: compare it with a fresh
allocator's answer).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._finish import ZERO_NORM  # U-06's threshold: the one constant, not a copy
from ._result import FAILED, MAX_ITER, NO_SCALE, OPTIMAL, SATURATED, STATUSES, SUCCESS_STATUSES
from .conditioning import QP_RTOL_CAP, columns_separated, in_exact_range

__all__ = [
    "DE_ATOL",
    "EXACT_METHODS",
    "NU_RTOL",
    "QP_METHODS",
    "VCE_RTOL",
    "ZERO_NORM",
    "attainability_violations",
    "check_result",
]

#: ``nu = B u`` to this fraction of ``|B| |u|`` (rounding of a length-m sum)
NU_RTOL = 1e-12
#: ``vce`` to this relative accuracy (the scaled norm's rounding)
VCE_RTOL = 1e-12
#: ``de`` to this absolute accuracy (it lies in [0, 2])
DE_ATOL = 1e-9
#: the LP optimisers: an attainable demand is met exactly (docs/allocation.md)
EXACT_METHODS = ("simplex", "dca", "linf")
#: the QP methods, held to their documented exact range (``conditioning``)
QP_METHODS = ("wls", "pdip", "osqp")


def _norm(x: np.ndarray) -> float:
    """``||x||_2`` computed on ``x / max|x|`` (no overflow or underflow of the squares)."""
    s = float(np.max(np.abs(x))) if x.size else 0.0
    if s == 0.0:
        return 0.0
    return s * float(np.linalg.norm(x / s))


def _unit(x: np.ndarray) -> tuple[np.ndarray, float]:
    """``(x / ||x||, ||x||)``, the zero vector when ``||x|| < ZERO_NORM`` (U-06)."""
    nx = _norm(x)
    if nx < ZERO_NORM:
        return np.zeros_like(x), nx
    s = float(np.max(np.abs(x)))
    return (x / s) / (nx / s), nx


def _near_zero_norm(value: float) -> bool:
    # within rounding of the U-06 threshold: two correct norms may fall either side
    return abs(value - ZERO_NORM) <= 1e-9 * ZERO_NORM


def check_result(
    alloc: Any,
    res: Any,
    nu_d: ArrayLike,
    B: ArrayLike | None = None,
    u_min: ArrayLike | None = None,
    u_max: ArrayLike | None = None,
) -> list[str]:
    """The violations of the allocation contract by one call's result (empty: none).

    ``alloc`` is the allocator that answered (its ``attain_tolerance`` and, unless
    given, its ``B``, ``u_min`` and ``u_max`` are read *after* the call: pass
    ``B``/``u_min``/``u_max`` when the data of the call differ, e.g. the inner
    allocator of a rate limit, whose bounds are the call's window), ``res`` its
    :class:`~allocenvs.allocation.AllocationResult` and ``nu_d`` the demand
    that was passed.  Checked, each with numpy from these data:

    * ``status`` is one of :data:`~allocenvs.allocation.STATUSES`;
      ``iterations`` a non-negative integer;
    * ``u`` has shape ``(m,)``, is finite and lies within ``[u_min, u_max]``;
    * ``nu`` equals ``B @ u`` to rounding (:data:`NU_RTOL` of ``|B| |u|``);
    * ``nu_d`` on the result is the demand as given;
    * ``vce == ||nu_d - B u||_2`` (eq. 2.56, scaled: no overflow up to 1.7e308)
      to :data:`VCE_RTOL`, and ``de`` is eq. (2.57) with the zero cases of
      U-06 to :data:`DE_ATOL`;
    * the tolerance has the documented form: with
      ``r_i = sum_j |B_ij| max(|u_min_j|, |u_max_j|)`` over the bounded
      actuators, ``tol_abs = rtol ||r||`` for some ``rtol >= 0``, and
      ``tol_rel`` is ``rtol`` when an unbounded actuator acts on ``nu``
      (a nonzero column), 0 otherwise;
    * ``attained`` is ``vce <= tol_abs + tol_rel ||nu_d||``;
    * the status agrees: ``optimal`` is met, ``saturated`` is not, and
      ``success`` is ``status in {optimal, saturated}``; ``no_scale`` is not
      met unless ``nu_d`` is within the tolerance of 0.
    """
    bad: list[str] = []
    Bm = np.asarray(alloc.B if B is None else B, dtype=np.float64)
    lo = np.asarray(alloc.u_min if u_min is None else u_min, dtype=np.float64)
    hi = np.asarray(alloc.u_max if u_max is None else u_max, dtype=np.float64)
    d = np.asarray(nu_d, dtype=np.float64)
    n, m = Bm.shape
    status = res.status
    if status not in STATUSES:
        bad.append(f"unknown status {status!r} (documented: {', '.join(STATUSES)})")
    it = res.iterations
    if not isinstance(it, (int, np.integer)) or it < 0:
        bad.append(f"iterations {it!r} is not a non-negative integer")
    u = np.asarray(res.u)
    if u.shape != (m,) or not np.issubdtype(u.dtype, np.floating):
        bad.append(f"u has shape {u.shape} and dtype {u.dtype}, expected ({m},) floats")
        return bad
    if not np.all(np.isfinite(u)):
        bad.append(f"u is not finite: {u}")
        return bad
    out = np.flatnonzero((u < lo) | (u > hi))
    if out.size:
        j = int(out[0])
        bad.append(f"u[{j}] = {u[j]!r} outside [{lo[j]!r}, {hi[j]!r}]")
    nu = np.asarray(res.nu, dtype=np.float64)
    if nu.shape != (n,):
        bad.append(f"nu has shape {nu.shape}, expected ({n},)")
        return bad
    if not np.array_equal(np.asarray(res.nu_d), d):
        bad.append("nu_d on the result is not the demand as given")
    # B u in scaled arithmetic too (B 1e12 times u 1e300 overflows where B u need not)
    su = float(np.max(np.abs(u))) or 1.0
    Bu, scale = (Bm @ (u / su)) * su, (np.abs(Bm) @ np.abs(u / su)) * su
    if not np.all(np.abs(nu - Bu) <= NU_RTOL * scale):
        bad.append(f"nu = {nu} is not B u = {Bu}")
    # the metrics, from the result's own nu (checked against B u just above)
    e = max(float(np.max(np.abs(d))), float(np.max(np.abs(nu))))
    vce = e * float(np.linalg.norm(d / e - nu / e)) if e > 0.0 else 0.0
    if not abs(res.vce - vce) <= VCE_RTOL * vce + 1e-300:
        bad.append(f"vce {res.vce!r} is not ||nu_d - B u|| = {vce!r}")
    ud, nd = _unit(d)
    un, nn = _unit(nu)
    if not (_near_zero_norm(nd) or _near_zero_norm(nn)):
        de = 0.0 if nd < ZERO_NORM else float(np.linalg.norm(ud - un))
        if not abs(res.de - de) <= DE_ATOL:
            bad.append(f"de {res.de!r} is not eq. (2.57) = {de!r}")
    # the tolerance's documented form
    tol_abs, tol_rel = (float(t) for t in alloc.attain_tolerance)
    reach_u = np.maximum(np.abs(lo), np.abs(hi))
    bounded = np.isfinite(reach_u)
    R = _norm(np.abs(Bm[:, bounded]) @ reach_u[bounded])
    unbounded = bool(np.any(np.abs(Bm[:, ~bounded]) > 0.0))
    if not (tol_abs >= 0.0 and tol_rel >= 0.0):
        bad.append(f"attain_tolerance {(tol_abs, tol_rel)} is negative or NaN")
    elif unbounded:
        if R > 0.0 and not np.isclose(tol_abs, tol_rel * R, rtol=1e-9, atol=0.0):
            bad.append(f"tol_abs {tol_abs!r} is not tol_rel {tol_rel!r} times R = {R!r}")
    elif tol_rel != 0.0:
        bad.append(f"tol_rel {tol_rel!r} with every acting actuator bounded (expected 0)")
    elif R == 0.0 and tol_abs != 0.0:
        bad.append(f"tol_abs {tol_abs!r} with an attainable range R = 0")
    tol = tol_abs + tol_rel * nd
    met = bool(res.vce <= tol)
    if bool(res.attained) != met:
        bad.append(f"attained={res.attained} but vce {res.vce!r} vs tolerance {tol!r}")
    if status == OPTIMAL and not res.attained:
        bad.append("status optimal with the demand not met")
    if status == SATURATED and res.attained:
        bad.append("status saturated with the demand met")
    if status == NO_SCALE and res.attained and nd > tol:
        bad.append("status no_scale with a nonzero demand met")
    if bool(res.success) != (status in SUCCESS_STATUSES):
        bad.append(f"success={res.success} for status {status!r}")
    if status in (MAX_ITER, FAILED, NO_SCALE) and res.success:
        bad.append(f"status {status!r} reported as a success")
    return bad


def attainability_violations(
    method: str, alloc: Any, res: Any, kind: str, gates: Any | None = None
) -> list[str]:
    """The documented promises about *meeting* a demand, for one call (docs/allocation.md).

    ``kind`` says what the caller knows of the demand: ``"interior"`` or
    ``"corner"``: it is ``B u*`` with ``u*`` inside, or at a corner of, the box of
    this call (so it is attainable: a fact, not a solver's opinion); ``"huge"``:
    far beyond the attainable set; anything else: nothing.  ``alloc`` is the
    allocator whose data the call used.  Checked:

    * an exact method (:data:`EXACT_METHODS`) meets an attainable demand
      (``optimal``) where :func:`~allocenvs.allocation.conditioning.columns_separated`;
    * a QP method (:data:`QP_METHODS`) whose tolerance is below its cap and whose
      setup is :func:`~allocenvs.allocation.conditioning.in_exact_range` solves its
      problem, whatever the demand (OSQP excepted on a huge demand with an
      unbounded actuator, past its data limit: ``failed``), and meets ``B u*``
      for ``u*`` inside the box.

    ``gates`` (a ``collections.Counter`` or alike, if given) counts, under the keys
    ``exact_met``, ``qp_success`` and ``qp_met``, how often each check ran.
    """
    bad: list[str] = []
    if kind in ("interior", "corner") and method in EXACT_METHODS:
        if columns_separated(alloc.B):
            if gates is not None:
                gates["exact_met"] += 1
            if res.status != OPTIMAL:
                bad.append(f"attainable demand not met: {res.status}, vce {res.vce:.3g}")
    if method in QP_METHODS and alloc._rtol < QP_RTOL_CAP and in_exact_range(method, alloc):
        finite = bool(np.all(np.isfinite(alloc.u_min)) and np.all(np.isfinite(alloc.u_max)))
        past_osqp = method == "osqp" and kind == "huge" and not finite
        if gates is not None:
            gates["qp_success"] += 1
        if not (res.success or (past_osqp and res.status == FAILED)):
            bad.append(f"{res.status} inside the documented exact range")
        if kind == "interior":
            if gates is not None:
                gates["qp_met"] += 1
            if not res.attained:
                bad.append(f"attainable demand not met by a QP: vce {res.vce:.3g}")
    return bad
