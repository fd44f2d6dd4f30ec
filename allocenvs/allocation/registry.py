"""The allocator registry and its factory, ``make_allocator``."""

from __future__ import annotations

import difflib
import inspect
from typing import Any

from numpy.typing import ArrayLike

from ._base import Allocator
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

__all__ = ["ALLOCATORS", "make_allocator", "register_allocator"]

#: Registry name -> allocator class.
ALLOCATORS: dict[str, type[Allocator]] = {}


def register_allocator(cls: type[Allocator]) -> type[Allocator]:
    """Add an :class:`Allocator` subclass to :data:`ALLOCATORS` under ``cls.name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no registry name")
    ALLOCATORS[cls.name] = cls
    return cls


for _cls in (PseudoInverse, DCA, Simplex, WLS, PDIP, OSQPAllocator, SLA, LInf, CGI,
             SequentialDesaturation):  # fmt: skip
    register_allocator(_cls)


def _options_of(cls: type[Allocator]) -> list[str]:
    params = inspect.signature(cls.__init__).parameters.values()
    return [p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY]


_RATE_OPTIONS = ("rate_min", "rate_max", "dt", "u_init")


def make_allocator(
    name: str, B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike, **options: Any
) -> Allocator:
    """Build the allocator registered as ``name`` for ``B`` and the bounds.

    ``options`` are the method's keyword options (see its class).  Every
    method also takes actuator rate limits: ``rate_min``, ``rate_max`` and
    ``dt`` (and optionally ``u_init``) wrap it in
    :class:`~allocenvs.allocation.rate_limit.RateLimited`.

    Raises ``ValueError`` for an unknown name (suggesting the nearest one) and
    ``TypeError`` for an option the method does not take (listing those it does).
    """
    name = {"pinv": "none"}.get(name, name)  # interim alias until the registry is renamed
    try:
        cls = ALLOCATORS[name]
    except (KeyError, TypeError):
        names = sorted(ALLOCATORS)
        close = difflib.get_close_matches(str(name), names, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"unknown allocator {name!r}{hint} Known: {', '.join(names)}") from None
    valid = _options_of(cls)
    unknown = sorted(set(options) - set(valid) - set(_RATE_OPTIONS))
    if unknown:
        raise TypeError(
            f"allocator {name!r} got unknown option(s) {', '.join(unknown)}; "
            f"it takes: {', '.join([*valid, *_RATE_OPTIONS])}"
        )
    rate = {k: options.pop(k) for k in _RATE_OPTIONS if k in options}
    alloc = cls(B, u_min, u_max, **options)
    if rate:
        missing = [k for k in ("rate_min", "rate_max", "dt") if k not in rate]
        if missing:
            raise TypeError(
                f"rate limits need rate_min, rate_max and dt; missing {', '.join(missing)}"
            )
        return RateLimited(alloc, **rate)
    return alloc
