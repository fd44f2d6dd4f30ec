"""The compiled pieces of an allocation, for callers that batch allocations in their own kernels.

:class:`~allocenvs.allocation.Allocator.solve` is these, called from Python one
demand at a time; a batched caller (the native vector env,
:mod:`allocenvs.envs.vector`) calls them from its own compiled loop, so that its
answers are the allocator's to the last bit:

* :func:`max_abs` and the demand limit: the demand policy's scaling;
* :func:`affine`: ``P nu_d + offset``, the pseudo-inverse's answer;
* :func:`wls_active_set`: the active-set WLS iteration;
* :func:`finish`: the clip into the box, ``nu = B u``, VCE, DE and "met";
* :func:`matvec`: ``A x`` summed in index order.
"""

from __future__ import annotations

from ._finish import affine, finish, matvec, max_abs
from .wls import wls_active_set

__all__ = ["affine", "finish", "matvec", "max_abs", "wls_active_set"]
