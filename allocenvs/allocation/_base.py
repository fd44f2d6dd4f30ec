"""The allocator lifecycle: the base class :class:`Allocator`, the protocol :class:`AllocatorLike`.

Every allocator solves some version of

    find u  with  u_min <= u <= u_max  and  B u as close to nu_d as its criterion allows,

with ``B`` of shape ``(n, m)`` (``n`` virtual controls, ``m`` actuators).  The
allocator owns ``B`` and the bounds, so that the per-step call takes only the
demand: ``allocator(nu_d) -> AllocationResult``.  ``update`` changes ``B`` or the
bounds between steps (time-varying effectiveness, rate windows, failures) and
keeps any warm-start state that is still meaningful; ``reset`` drops it.

What the base class does for every method, so that no method does it differently:

* **Options.**  A method declares its options once, as :class:`Option` entries
  in ``OPTIONS`` (name, default, check, description).  The constructor checks
  them in that order, stores the checked values as attributes and the values
  as given in :meth:`Allocator.options`; an unknown option is a ``TypeError``
  that lists the valid ones.  The method builds what it needs in ``_setup``.
* **One solve hook.**  ``_solve(nu_d) -> (u, status, iterations, extras)`` says
  whether the method *solved its problem* (``"optimal"``, ``"max_iter"``,
  ``"no_scale"``, ``"failed"``); the base class clips ``u``, forms ``nu = B u``,
  the metrics, and decides whether the demand was *met* (``attained``), which
  turns a solved-but-unmet ``"optimal"`` into ``"saturated"``.
* **The demand policy** (see ``docs/allocation.md``): NaN or inf in ``nu_d`` is
  a ``ValueError``; every finite demand is answered; a demand beyond
  :data:`DEMAND_RANGE_LIMIT` times the attainable range is solved along its own
  direction, scaled down to that limit, while ``nu_d``, ``vce`` and ``de`` on
  the result refer to the demand as given (computed with scaled norms, so they
  do not overflow).

What the base class builds on has modules of its own: the result type and the
statuses in :mod:`~allocenvs.allocation._result`, the argument checks in
:mod:`~allocenvs.allocation._checks`, :class:`Option` and :class:`Configurable`
in :mod:`~allocenvs.allocation._options`.
"""

from __future__ import annotations

import abc
import inspect
import math
from collections.abc import Mapping
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._checks import OptionalArray, check_bounds, check_demand, check_matrix, updated_bounds
from ._finish import finish, max_abs
from ._options import Configurable, check_option_names
from ._result import (
    DEMAND_ABS_LIMIT,
    DEMAND_RANGE_LIMIT,
    FAILED,
    NO_EXTRAS,
    OPTIMAL,
    SATURATED,
    AllocationResult,
    FloatArray,
    _result,
)


# --------------------------------------------------------------- the protocol
@runtime_checkable
class AllocatorLike(Protocol):
    """What the layers above use of an allocator: an :class:`Allocator` or a wrapper of one.

    :class:`Allocator` (every registered method) and
    :class:`~allocenvs.allocation.rate_limit.RateLimited` (a method behind a
    rate window) have all of it; :func:`~allocenvs.allocation.make_allocator`
    returns one or the other.
    """

    @property
    def name(self) -> str:
        """The registry name (``"rate_limited"`` for the wrapper)."""

    @property
    def B(self) -> FloatArray:
        """The effectiveness matrix, ``(n, m)``."""

    @property
    def u_min(self) -> FloatArray:
        """Lower actuator bounds, ``(m,)``."""

    @property
    def u_max(self) -> FloatArray:
        """Upper actuator bounds, ``(m,)``."""

    @property
    def demand_limit(self) -> float:
        """Largest ``max |nu_d_i|`` solved as given."""

    @property
    def attain_tolerance(self) -> tuple[float, float]:
        """``(tol_abs, tol_rel)`` of "met"."""

    def __call__(self, nu_d: ArrayLike) -> AllocationResult:
        """Allocate ``nu_d`` after checking it."""

    def solve(self, nu_d: FloatArray) -> AllocationResult:
        """Allocate a float64 ``(n,)`` demand (no shape checks)."""

    def update(
        self, B: OptionalArray = None, u_min: OptionalArray = None, u_max: OptionalArray = None
    ) -> None:
        """Change ``B`` and/or the bounds between calls."""

    def reset(self) -> None:
        """Forget warm-start state."""

    def options(self) -> dict[str, Any]:
        """The options as given."""


# --------------------------------------------------------------- the base class
class Allocator(Configurable, abc.ABC):
    """Base class of every allocator.

    Parameters
    ----------
    B : array_like, shape (n, m)
        Control effectiveness matrix, ``nu = B u``.
    u_min, u_max : array_like, shape (m,) or scalar
        Actuator bounds; ``u_min <= u_max``.  Equal bounds fix an actuator
        (a failure); ``-inf``/``inf`` are allowed where a method says so.
    **options
        The method's options (its ``OPTIONS``); an unknown one is a ``TypeError``.

    Notes
    -----
    Subclasses declare their options as :class:`Option` class attributes,
    build their data in ``_setup`` (and, if cheaper, refresh it in
    ``_on_update``), and implement the one solve hook
    ``_solve(nu_d) -> (u, status, iterations, extras)``.
    """

    name: ClassVar[str] = ""
    #: Whether the method needs finite bounds (LP, interior point, ...).
    requires_finite_bounds: ClassVar[bool] = True
    #: Relative tolerance of "met": ``vce <= attain_rtol * R`` with ``R`` the
    #: attainable range (see :attr:`attain_tolerance`); QP methods add their
    #: ``gamma`` trade-off to it.
    attain_rtol: ClassVar[float] = 1e-9

    _rtol: float = -1.0  # the relative tolerance of "met", computed when B changes
    _free_mask: NDArray[np.bool_] = np.zeros(0, dtype=bool)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        # a signature for help() and inspect: B and the bounds, then the options
        if "__init__" not in cls.__dict__:
            kind = inspect.Parameter.KEYWORD_ONLY
            params = [
                *[
                    inspect.Parameter(p, inspect.Parameter.POSITIONAL_OR_KEYWORD,
                                      annotation="ArrayLike")
                    for p in ("B", "u_min", "u_max")
                ],
                *[
                    inspect.Parameter(o.name, kind, default=o.default, annotation=o.annotation)
                    for o in cls.OPTIONS
                ],
            ]  # fmt: skip
            cls.__signature__ = inspect.Signature(params, return_annotation="None")  # type: ignore[attr-defined]

    def __init__(self, B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike, **options: Any) -> None:
        check_option_names(f"{type(self).__name__}", options, self._option_names)
        self.B = check_matrix("B", B)
        self.n, self.m = self.B.shape
        self.u_min, self.u_max = self._check_bounds(u_min, u_max)
        self._set_options(options)
        self._setup()
        self._refresh_limits(True)
        self.reset()

    # ----------------------------------------------------------------- lifecycle
    def __call__(self, nu_d: ArrayLike) -> AllocationResult:
        """Allocate the demand ``nu_d`` (shape ``(n,)``), after checking it."""
        return self.solve(check_demand(nu_d, self.B))

    def solve(self, nu_d: FloatArray) -> AllocationResult:
        """Allocate a float64 ``(n,)`` demand without the shape and type checks of a call.

        The hot path for callers that validate once themselves (the env
        wrapper).  A non-finite entry is still a ``ValueError``; the demand
        policy of the module docstring applies.  ``nu_d`` is kept on the result.
        """
        size = max_abs(nu_d)  # inf if an entry is not finite
        if size > self._demand_limit:
            if not math.isfinite(size):
                raise ValueError(f"nu_d must be finite, got {nu_d}")
            return self._solve_scaled(nu_d, size)
        u, status, iterations, extras = self._solve(nu_d)
        return self._finish(nu_d, u, status, iterations, extras)

    def update(
        self, B: OptionalArray = None, u_min: OptionalArray = None, u_max: OptionalArray = None
    ) -> None:
        """Change the effectiveness matrix and/or the bounds between calls.

        Shapes must stay the same, and the new data must meet the method's
        requirements (finite bounds where it needs them): everything is checked
        before anything changes.  Warm-start state is kept where it is still
        valid (it is projected onto the new bounds), so a rate window that
        moves every step costs nothing extra.  The demand limit and the
        tolerance of "met" follow the new data.

        :meth:`reset` does not undo an ``update``: the allocator keeps the
        ``B`` and bounds it was last given (an env re-creates or re-updates
        them at its own reset).
        """
        newB = self.B if B is None else check_matrix("B", B, (self.n, self.m))
        lo, hi = updated_bounds(self.u_min, self.u_max, u_min, u_max, self._check_bounds)
        self.B, self.u_min, self.u_max = newB, lo, hi
        self._on_update(B is not None, u_min is not None or u_max is not None)
        self._refresh_limits(B is not None)

    def reset(self) -> None:
        """Forget warm-start state, so the next call answers as a new allocator would.

        It does not restore a ``B`` or bounds changed by :meth:`update`.
        """

    # ------------------------------------------------------------ the tolerance
    @property
    def attain_tolerance(self) -> tuple[float, float]:
        """``(tol_abs, tol_rel)``: met means ``vce <= tol_abs + tol_rel ||nu_d||``.

        ``tol_abs`` is the method's relative tolerance times the attainable
        range ``R = ||r||_2``, ``r_i = sum_j |B_ij| max(|u_min_j|, |u_max_j|)``
        (the bound on ``|nu_i|`` over the box).  ``tol_rel`` is zero unless an
        actuator is unbounded (then ``R`` covers the bounded ones only and the
        tolerance grows with the demand).
        """
        return self._tol_abs, self._tol_rel

    @property
    def demand_limit(self) -> float:
        """Largest ``max |nu_d_i|`` solved as given (see the module docstring)."""
        return self._demand_limit

    def _attain_rtol(self) -> float:
        """The relative tolerance of "met" for the current data (QP methods override)."""
        return self.attain_rtol

    def _refresh_limits(self, B_changed: bool) -> None:
        reach_u = np.maximum(np.abs(self.u_min), np.abs(self.u_max))
        bounded = np.isfinite(reach_u)
        absB = np.abs(self.B)
        reach = absB[:, bounded] @ reach_u[bounded]
        unbounded = bool(np.any(absB[:, ~bounded] > 0.0))
        peak = float(reach.max())
        self._demand_limit = DEMAND_ABS_LIMIT if unbounded else DEMAND_RANGE_LIMIT * peak
        free = self.u_max > self.u_min
        if B_changed or self._rtol < 0.0 or not np.array_equal(free, self._free_mask):
            # (recomputed only when B or the set of movable actuators changes: a rate
            # window that moves every step costs no SVD)
            self._rtol = self._attain_rtol()
            self._free_mask = free
        rtol = self._rtol
        self._tol_abs = rtol * float(np.linalg.norm(reach))
        self._tol_rel = rtol if unbounded else 0.0

    # ------------------------------------------------------------------ helpers
    def _finish(
        self,
        nu_d: FloatArray,
        u: FloatArray,
        status: str,
        iterations: int,
        extras: Mapping[str, Any],
    ) -> AllocationResult:
        u, nu, vce, de, finite, attained = finish(
            self.B, u, self.u_min, self.u_max, nu_d, self._tol_abs, self._tol_rel
        )
        if not finite:  # NaN or inf from the method: the safe command instead
            u, nu, vce, de, _, attained = finish(
                self.B, self._fallback(), self.u_min, self.u_max, nu_d,
                self._tol_abs, self._tol_rel,
            )  # fmt: skip
            status, extras = FAILED, NO_EXTRAS
        if status == FAILED:
            self.reset()  # a warm start from a failure is not to be trusted
            return _result(u, nu, nu_d, vce, de, FAILED, iterations, attained, extras)
        if status == OPTIMAL and not attained:
            status = SATURATED
        return _result(u, nu, nu_d, vce, de, status, iterations, attained, extras)

    def _solve_scaled(self, nu_d: FloatArray, size: float) -> AllocationResult:
        """The demand policy: solve ``nu_d`` scaled down to the limit, report against ``nu_d``."""
        factor = self._demand_limit / size
        u, status, iterations, extras = self._solve(nu_d * factor)
        return self._finish(nu_d, u, status, iterations, self._rescale_extras(extras, factor))

    def _rescale_extras(self, extras: Mapping[str, Any], factor: float) -> Mapping[str, Any]:
        """Extras computed for ``factor * nu_d``, restated for ``nu_d`` (hook; default: as is)."""
        return extras

    def _check_bounds(self, u_min: Any, u_max: Any) -> tuple[FloatArray, FloatArray]:
        lo, hi = check_bounds(u_min, u_max, self.m)
        if self.requires_finite_bounds and not (
            np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
        ):
            raise ValueError(
                f"the {self.name or type(self).__name__!r} allocator needs finite u_min and "
                f"u_max, got u_min = {lo}, u_max = {hi}"
            )
        return lo, hi

    def _fallback(self) -> FloatArray:
        """A command inside the bounds, as close to zero as possible."""
        return np.clip(np.zeros(self.m), self.u_min, self.u_max)

    def _setup(self) -> None:
        """Hook: build whatever the method needs from ``B``, the bounds and its options."""

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        """Hook: recompute what depends on ``B`` or the bounds (default: ``_setup`` again)."""
        self._setup()

    @abc.abstractmethod
    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        """Return ``(u, status, iterations, extras)``; ``u`` is clipped afterwards.

        ``status`` says whether the method solved its problem (``"optimal"``),
        not whether the demand was met; the base class decides that.
        """

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n}, m={self.m})"
