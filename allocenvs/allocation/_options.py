"""The option machinery: :class:`Option`, its typical kinds, :class:`Configurable`.

A method declares each keyword option once, as an :class:`Option` class
attribute (default, check, description); :class:`Configurable` collects them
in declaration order, checks the given values in that order and keeps them as
given.  :class:`~allocenvs.allocation.Allocator` and
:class:`~allocenvs.allocation.rate_limit.RateLimited` are configured so;
:func:`check_option_names` is the ``TypeError`` for an unknown option that
they and :func:`~allocenvs.allocation.make_allocator` raise.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, Generic, TypeVar, overload

import numpy as np

from ..core import checks
from ._checks import preferred_control, weight_matrix, weight_vector
from ._result import FloatArray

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
