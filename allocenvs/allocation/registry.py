"""The allocator registry and its factory, ``make_allocator``."""

from __future__ import annotations

import difflib
from typing import Any

from numpy.typing import ArrayLike

from ._base import Allocator
from ._options import check_option_names
from .cgi import CGI
from .dca import DCA
from .linf import LInf
from .osqp_qp import OSQPAllocator
from .pdip import PDIP
from .pseudo_inverse import PseudoInverse
from .rate_limit import RateLimited
from .sequential import SequentialDesaturation
from .simplex import Simplex
from .sla import SLA
from .wls import WLS

__all__ = ["ALLOCATORS", "ALLOCATOR_ALIASES", "make_allocator", "register_allocator"]

#: Registry name -> allocator class (canonical names only).
ALLOCATORS: dict[str, type[Allocator]] = {}
#: Other names ``make_allocator`` accepts -> the canonical name.  ``none`` is the
#: dissertation's name for unmanaged saturation (pseudo-inverse, then clip); it is
#: registered as ``pinv`` so that it is not mistaken for an env's ``allocator=None``.
ALLOCATOR_ALIASES: dict[str, str] = {"none": "pinv"}


def register_allocator(cls: type[Allocator], *, replace: bool = False) -> type[Allocator]:
    """Add an :class:`Allocator` subclass to :data:`ALLOCATORS` under ``cls.name``.

    A name that is already registered for another class, or an alias, is a
    ``ValueError`` (so a user's method never replaces a built-in one by accident);
    ``replace=True`` replaces a registered class on purpose.  Registering the same
    class again is a no-op.
    """
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no registry name")
    if cls.name in ALLOCATOR_ALIASES:
        raise ValueError(f"{cls.name!r} is an alias of {ALLOCATOR_ALIASES[cls.name]!r}")
    taken = ALLOCATORS.get(cls.name)
    if taken is not None and taken is not cls and not replace:
        raise ValueError(
            f"{cls.name!r} is already registered for {taken.__module__}.{taken.__qualname__}; "
            "choose another name, or pass replace=True to replace it"
        )
    ALLOCATORS[cls.name] = cls
    return cls


for _cls in (PseudoInverse, DCA, Simplex, WLS, PDIP, OSQPAllocator, SLA, LInf, CGI,
             SequentialDesaturation):  # fmt: skip
    register_allocator(_cls)


def allocator_class(name: str) -> type[Allocator]:
    """The class registered as ``name`` (or an alias of it); ValueError suggesting the nearest."""
    key = ALLOCATOR_ALIASES.get(name, name) if isinstance(name, str) else name
    try:
        return ALLOCATORS[key]
    except (KeyError, TypeError):
        names = sorted([*ALLOCATORS, *ALLOCATOR_ALIASES])
        close = difflib.get_close_matches(str(name), names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        aliases = ", ".join(f"{a} = {c}" for a, c in ALLOCATOR_ALIASES.items())
        raise ValueError(
            f"unknown allocator {name!r}{hint} Known: {', '.join(sorted(ALLOCATORS))} "
            f"(aliases: {aliases})"
        ) from None


def make_allocator(
    name: str, B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike, **options: Any
) -> Allocator | RateLimited:
    """Build the allocator registered as ``name`` for ``B`` and the bounds.

    ``options`` are the method's keyword options (see its class).  Every
    method also takes actuator rate limits: with ``rate_min``, ``rate_max``
    and ``dt`` (and optionally ``u_init``) the result is not the method's
    :class:`~allocenvs.allocation.Allocator` but a
    :class:`~allocenvs.allocation.rate_limit.RateLimited` wrapping it (the
    method is its ``inner``); without them it is the method itself.  Both
    have what :class:`~allocenvs.allocation.AllocatorLike` names.

    Raises ``ValueError`` for an unknown name (suggesting the nearest one) and
    ``TypeError`` for an option the method does not take (listing those it does).
    """
    cls = allocator_class(name)
    rate_names = RateLimited.option_names()
    check_option_names(f"allocator {name!r}", options, cls.option_names(), rate_names)
    rate = {k: options.pop(k) for k in rate_names if k in options}
    alloc = cls(B, u_min, u_max, **options)
    if rate:
        return RateLimited(alloc, **rate)
    return alloc
