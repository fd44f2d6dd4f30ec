"""Common machinery of every allocator: options, input checks, the result type, the lifecycle.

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
"""

from __future__ import annotations

import abc
import difflib
import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar, Generic, Protocol, TypeVar, overload, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core import checks
from ._finish import finish, max_abs

FloatArray = NDArray[np.float64]
#: An array argument that may be left out (``update``'s ``B``, ``u_min``, ``u_max``).
OptionalArray = ArrayLike | None

# ----------------------------------------------------------------- statuses
# A control loop always needs a ``u``, so saturation, an iteration limit or a
# numerical failure is reported here, never raised.  The table of what each means
# for every method is in docs/allocation.md.
OPTIMAL = "optimal"  # the method solved its problem and the demand was met
SATURATED = "saturated"  # the method solved its problem; the demand was not met
MAX_ITER = "max_iter"  # iteration limit reached; u is the last (feasible) iterate
NO_SCALE = "no_scale"  # DCA: no positive scale of nu_d is attainable; u = 0 (projected)
FAILED = "failed"  # numerical failure; u is a safe command inside the bounds
STATUSES = (OPTIMAL, SATURATED, MAX_ITER, NO_SCALE, FAILED)
SUCCESS_STATUSES = frozenset({OPTIMAL, SATURATED})

#: Demands beyond this many times the attainable range are solved at their own
#: direction, scaled down to this limit: beyond it the answer no longer depends
#: on the magnitude to floating-point accuracy, and the squares inside the QP
#: methods would overflow.
DEMAND_RANGE_LIMIT = 1e9
#: With an unbounded actuator the attainable range is infinite; the limit is
#: then this magnitude (its square, 1e200, still fits a float64 with room).
DEMAND_ABS_LIMIT = 1e100

#: The empty ``extras`` mapping every result without per-method outputs shares.
NO_EXTRAS: Mapping[str, Any] = MappingProxyType({})


@dataclass(frozen=True, slots=True)
class AllocationResult:
    """The answer of one allocation.

    Attributes
    ----------
    u : ndarray, shape (m,)
        Actuator command, always within ``[u_min, u_max]`` and finite.
    nu : ndarray, shape (n,)
        Achieved virtual control ``B @ u``.
    nu_d : ndarray, shape (n,)
        The demand as given (also when it was beyond the demand limit).
    vce : float
        Virtual control error ``||nu_d - B u||_2`` (eq. 2.56).
    de : float
        Direction error (eq. 2.57, zero cases of U-06).
    status : str
        ``"optimal"`` (problem solved, demand met), ``"saturated"`` (problem
        solved, demand not met), ``"max_iter"``, ``"no_scale"`` or ``"failed"``.
    iterations : int
        Solver iterations (0 for closed forms).
    attained : bool
        Whether the demand was met: ``vce`` within the method's tolerance
        (:attr:`Allocator.attain_tolerance`), whatever the status.
    extras : Mapping[str, Any]
        Per-method outputs of this call (e.g. DCA's ``"scale"``); empty for most.
    """

    u: FloatArray
    nu: FloatArray
    nu_d: FloatArray
    vce: float
    de: float
    status: str
    iterations: int
    attained: bool
    extras: Mapping[str, Any]

    @property
    def success(self) -> bool:
        """True when the method solved its problem (``optimal`` or ``saturated``)."""
        return self.status in SUCCESS_STATUSES


# Every allocation builds one result, so its construction is on the hot path: the
# frozen dataclass's __init__ goes through object.__setattr__ field by field; setting
# the slots through their descriptors is the same, at half the cost.
_SLOT_SETTERS = tuple(
    AllocationResult.__dict__[name].__set__
    for name in ("u", "nu", "nu_d", "vce", "de", "status", "iterations", "attained", "extras")
)


def _result(
    u: FloatArray,
    nu: FloatArray,
    nu_d: FloatArray,
    vce: float,
    de: float,
    status: str,
    it: int,
    attained: bool,
    extras: Mapping[str, Any],
) -> AllocationResult:
    res = object.__new__(AllocationResult)
    s_u, s_nu, s_nu_d, s_vce, s_de, s_status, s_it, s_att, s_ex = _SLOT_SETTERS
    s_u(res, u)
    s_nu(res, nu)
    s_nu_d(res, nu_d)
    s_vce(res, vce)
    s_de(res, de)
    s_status(res, status)
    s_it(res, it)
    s_att(res, attained)
    s_ex(res, extras)
    return res


# ------------------------------------------------------------- argument checks
def check_matrix(name: str, value: Any, shape: tuple[int, int] | None = None) -> FloatArray:
    """``value`` as a finite float64 ``(n, m)`` matrix with ``n, m >= 1`` (a new array)."""
    arr = checks.real_array(name, value)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (n, m), got shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} has shape {arr.shape}, expected {shape}")
    if arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{name} must have at least one row and one column, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got NaN or inf entries")
    return arr


def check_vector(name: str, value: Any, length: int, what: str) -> FloatArray:
    """``value`` as a float64 ``(length,)`` vector without NaN; a scalar broadcasts."""
    arr = checks.real_array(name, value)
    if arr.ndim == 0:
        arr = np.full(length, float(arr))
    if arr.shape != (length,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({length},) {what}")
    if np.any(np.isnan(arr)):
        raise ValueError(f"{name} contains NaN")
    return arr


def check_bounds(u_min: Any, u_max: Any, m: int) -> tuple[FloatArray, FloatArray]:
    """Validate actuator bounds against ``m`` actuators; scalars broadcast."""
    lo = check_vector("u_min", u_min, m, f"to match the {m} columns of B")
    hi = check_vector("u_max", u_max, m, f"to match the {m} columns of B")
    bad = np.flatnonzero(lo > hi)
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"u_min must not exceed u_max: u_min[{i}] = {lo[i]:g} > u_max[{i}] = {hi[i]:g}"
        )
    if np.any(lo == np.inf) or np.any(hi == -np.inf):
        raise ValueError("u_min may not be +inf and u_max may not be -inf")
    return lo, hi


def weight_matrix(name: str, value: ArrayLike | None, size: int) -> FloatArray:
    """A weight given as None (identity), a scalar, a vector (diagonal) or a matrix."""
    if value is None:
        return np.eye(size)
    arr = checks.real_array(name, value)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.ndim == 1:
        if arr.shape != (size,):
            raise ValueError(
                f"{name} has shape {arr.shape}, expected ({size},) or ({size}, {size})"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"{name} must have finite positive diagonal entries, got {arr}")
        return np.diag(arr)
    if arr.shape != (size, size):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({size},) or ({size}, {size})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if np.linalg.matrix_rank(arr) < size:
        raise ValueError(f"{name} must be nonsingular")
    return arr


def weight_vector(name: str, value: ArrayLike | None, size: int) -> FloatArray:
    """A diagonal weight given as None (ones), a scalar or a positive vector."""
    if value is None:
        return np.ones(size)
    arr = checks.real_array(name, value)
    if arr.ndim == 2:
        if arr.shape != (size, size) or np.any(arr != np.diag(np.diag(arr))):
            raise ValueError(
                f"{name} must be a diagonal ({size}, {size}) matrix or a ({size},) vector, "
                f"got shape {arr.shape}"
            )
        arr = np.diag(arr).copy()
    elif arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(f"{name} has shape {arr.shape}, expected ({size},)")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must have finite positive entries, got {arr}")
    return arr


def preferred_control(u_pref: ArrayLike | None, m: int) -> FloatArray:
    """The preferred control ``u_pref`` as a finite ``(m,)`` vector; default zero."""
    if u_pref is None:
        return np.zeros(m)
    arr = check_vector("u_pref", u_pref, m, "(one per actuator)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"u_pref must be finite, got {arr}")
    return arr


def check_demand(nu_d: ArrayLike, B: FloatArray) -> FloatArray:
    """``nu_d`` as a new float64 ``(n,)`` array for ``B`` of shape ``(n, m)``."""
    n = B.shape[0]
    if type(nu_d) is np.ndarray and nu_d.dtype == np.float64 and nu_d.shape == (n,):
        return nu_d.copy()  # the fast path; the result keeps its own copy
    arr = checks.real_array("nu_d", nu_d)
    if arr.shape != (n,):
        raise ValueError(
            f"nu_d has shape {arr.shape}, expected ({n},) to match B of shape {B.shape}"
        )
    return arr


def updated_bounds(
    lo: FloatArray,
    hi: FloatArray,
    u_min: OptionalArray,
    u_max: OptionalArray,
    check: Callable[[Any, Any], tuple[FloatArray, FloatArray]],
) -> tuple[FloatArray, FloatArray]:
    """The bounds ``(lo, hi)`` with ``u_min``/``u_max`` in their place (None keeps one),
    through ``check``; ``(lo, hi)`` themselves when neither is given."""
    if u_min is None and u_max is None:
        return lo, hi
    return check(lo if u_min is None else u_min, hi if u_max is None else u_max)


# ----------------------------------------------------------------- options
T = TypeVar("T")


class Option(Generic[T]):
    """One option of an allocator, declared once as a class attribute.

    ``gamma = positive_option(1e6, "Weight of the error term.")`` in a class
    body declares the option ``gamma``: the constructor (and
    :func:`~allocenvs.allocation.make_allocator`) accept it as a keyword,
    ``check(allocator, name, value)`` turns the given value into the stored
    one (it may read ``allocator.n``, ``allocator.m`` and the options declared
    before it) or raises an error that names the option, and the result is the
    instance attribute ``allocator.gamma`` (typed ``T`` for mypy).  Options are
    checked in the order they are declared.
    """

    name: str

    def __init__(
        self, default: Any, check: Callable[[Any, str, Any], T], doc: str, annotation: str = "Any"
    ) -> None:
        self.default = default
        self.check = check
        self.doc = doc
        self.annotation = annotation

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    @overload
    def __get__(self, obj: None, owner: type | None = None) -> Option[T]: ...
    @overload
    def __get__(self, obj: object, owner: type | None = None) -> T: ...
    def __get__(self, obj: object | None, owner: type | None = None) -> Option[T] | T:
        if obj is None:
            return self
        # the constructor stores the checked value in the instance, which shadows this
        raise AttributeError(f"option {self.name!r} is not set yet")

    def __repr__(self) -> str:
        return f"Option({self.name!r}, default={self.default!r})"


def positive_option(default: float, doc: str) -> Option[float]:
    """A positive finite real number."""
    return Option(default, lambda _a, name, v: checks.positive(name, v), doc, "float")


def count_option(default: int, doc: str) -> Option[int]:
    """A positive integer (an integral float such as ``5.0`` is accepted)."""
    return Option(default, lambda _a, name, v: checks.count(name, v), doc, "int")


def _flag(_a: Any, name: str, v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {type(v).__name__} {v!r}")
    return bool(v)


def flag_option(default: bool, doc: str) -> Option[bool]:
    """A boolean (``True``/``False`` or a numpy bool, nothing else)."""
    return Option(default, _flag, doc, "bool")


def weight_option(axis: str, doc: str, *, diagonal: bool = False) -> Option[FloatArray]:
    """A weight over the virtual controls (``axis="n"``) or the actuators (``"m"``).

    Stored as a matrix, or as the vector of the diagonal with ``diagonal=True``.
    """
    make = weight_vector if diagonal else weight_matrix
    return Option(None, lambda a, name, v: make(name, v, getattr(a, axis)), doc,
                  "ArrayLike | None")  # fmt: skip


def preference_option(doc: str = "Preferred control; default zero.") -> Option[FloatArray]:
    """``u_pref``: a finite vector, one entry per actuator."""
    return Option(None, lambda a, _n, v: preferred_control(v, a.m), doc, "ArrayLike | None")


def check_option_names(
    label: str, given: Mapping[str, Any], valid: tuple[str, ...], extra: tuple[str, ...] = ()
) -> None:
    """``TypeError`` naming the unknown options and listing the valid ones."""
    known = (*valid, *extra)
    unknown = [k for k in given if k not in known]
    if unknown:
        hints = []
        for k in unknown:
            close = difflib.get_close_matches(str(k), known, n=1)
            hints.append(f"{k!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
        raise TypeError(
            f"{label} got unknown option(s) {', '.join(hints)}; "
            f"it takes: {', '.join(known) if known else 'no options'}"
        )


# ------------------------------------------------------------ declared options
class Configurable:
    """A class whose keyword options are :class:`Option` class attributes.

    The options are collected from the class and its bases, in declaration
    order (:attr:`OPTIONS`); :meth:`_set_options` checks the given values in
    that order and stores them as instance attributes, and :meth:`options`
    returns them as given.  :class:`Allocator` and
    :class:`~allocenvs.allocation.rate_limit.RateLimited` are configured so.
    """

    #: The options, in the order they are checked (collected from the class).
    OPTIONS: ClassVar[tuple[Option[Any], ...]] = ()
    _option_names: ClassVar[tuple[str, ...]] = ()
    _given: dict[str, Any]

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        found: dict[str, Option[Any]] = {}
        for klass in reversed(cls.__mro__):
            for key, value in vars(klass).items():
                if isinstance(value, Option):
                    found.pop(key, None)
                    found[key] = value
        cls.OPTIONS = tuple(found.values())
        cls._option_names = tuple(found)

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """The names of the options, in declaration order."""
        return cls._option_names

    def options(self) -> dict[str, Any]:
        """The options as given (defaults filled in): enough to rebuild the object."""
        return dict(self._given)

    def _set_options(self, options: Mapping[str, Any]) -> None:
        """Check every option of ``options`` (names already checked) and store it."""
        given: dict[str, Any] = {}
        for opt in self.OPTIONS:
            value = options.get(opt.name, opt.default)
            self.__dict__[opt.name] = opt.check(self, opt.name, value)
            given[opt.name] = value
        self._given = given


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
