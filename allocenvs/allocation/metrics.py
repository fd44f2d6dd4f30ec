"""Allocation metrics of the dissertation (eq. 2.56 and 2.57).

Both accept single vectors of shape ``(n,)`` or stacks of samples of shape
``(..., n)`` and return a float or an array over the leading axes.

Zero cases (U-06): a vector whose norm is below ``1e-12`` normalises to
the zero vector, and DE is 0 when the demand itself is zero.  So direct
allocation's zero answer to a nonzero demand has DE = 1.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ._finish import ZERO_NORM, vce_de

__all__ = ["direction_error", "vce_and_de", "vce_de_kernel", "virtual_control_error"]

#: the compiled ``(vce, de)`` of one sample, callable from other compiled code
vce_de_kernel = vce_de


def _pair(nu_d: ArrayLike, nu: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(nu_d, dtype=np.float64)
    b = np.asarray(nu, dtype=np.float64)
    if a.shape != b.shape or a.ndim == 0:
        raise ValueError(
            f"nu_d and nu must have the same shape (..., n), got {a.shape} and {b.shape}"
        )
    return a, b


def _result(x: np.ndarray) -> float | np.ndarray:
    return float(x) if x.ndim == 0 else x


def virtual_control_error(nu_d: ArrayLike, nu: ArrayLike) -> float | np.ndarray:
    r"""Virtual control error, eq. (2.56): :math:`\mathrm{VCE} = \|\nu_d - \nu\|_2`.

    ``nu`` is the achieved virtual control ``B @ u``.  VCE carries the mixed
    units of the virtual control and does not depend on any scaling of ``u``.
    """
    a, b = _pair(nu_d, nu)
    return _result(np.linalg.norm(a - b, axis=-1))


def direction_error(nu_d: ArrayLike, nu: ArrayLike) -> float | np.ndarray:
    r"""Direction error, eq. (2.57).

    .. math:: \mathrm{DE} = \left\| \frac{\nu_d}{\|\nu_d\|} - \frac{\nu}{\|\nu\|} \right\|_2

    with a near-zero vector normalised to zero and DE = 0 when ``nu_d`` = 0.
    Ranges from 0 (same direction) to 2 (opposite).
    """
    a, b = _pair(nu_d, nu)
    na = np.linalg.norm(a, axis=-1, keepdims=True)
    nb = np.linalg.norm(b, axis=-1, keepdims=True)
    ua = np.where(na >= ZERO_NORM, a / np.where(na >= ZERO_NORM, na, 1.0), 0.0)
    ub = np.where(nb >= ZERO_NORM, b / np.where(nb >= ZERO_NORM, nb, 1.0), 0.0)
    de = np.linalg.norm(ua - ub, axis=-1)
    de = np.where(na[..., 0] >= ZERO_NORM, de, 0.0)
    return _result(de)


def vce_and_de(nu_d: np.ndarray, nu: np.ndarray) -> tuple[float, float]:
    """Both metrics of one sample at once, compiled (for per-step use in a simulation).

    ``nu_d`` and ``nu`` must be float64 vectors of the same length; no checks.
    """
    vce, de = vce_de(nu_d, nu)
    return float(vce), float(de)
