"""The bottom layer: numerics every other layer shares, importing nothing from allocenvs.

* :mod:`~allocenvs.core.jit`: numba's ``njit`` with an on-disk cache that falls
  back gracefully on read-only installs;
* :mod:`~allocenvs.core.linalg`: tiny dense least squares and Cholesky, compiled;
* :mod:`~allocenvs.core.spatial`: ``skew``, SO(3) exponential and logarithm,
  the grasp matrix;
* :mod:`~allocenvs.core.checks`: argument checks whose errors name the argument;
* :mod:`~allocenvs.core.integrate`: fixed-step RK4 under a zero-order hold.

``allocation`` and ``plants`` may import this package; it imports neither.
"""
