"""allocenvs.allocation.metrics: VCE (eq. 2.56) and DE (eq. 2.57) with the zero cases of U-06.

Oracles: analytic values, and the formulas recomputed with numpy on vectors
divided by a power of two (exact in floating point) where the squares would
overflow or underflow.
"""

from __future__ import annotations

import numpy as np
import pytest

from allocenvs.allocation import (
    ALLOCATORS,
    direction_error,
    vce_and_de,
    virtual_control_error,
)

ALL = sorted(ALLOCATORS)


# (nu_d, nu, vce, de), worked by hand
ANALYTIC = [
    ([3.0, 4.0], [0.0, 0.0], 5.0, 1.0),  # U-06: nu = 0 normalises to 0, DE = 1
    ([1.0, 0.0], [2.0, 0.0], 1.0, 0.0),
    ([1.0, 0.0], [-3.0, 0.0], 4.0, 2.0),
    ([1.0, 0.0], [0.0, 5.0], np.sqrt(26.0), np.sqrt(2.0)),
    ([0.0, 0.0], [1.0, 0.0], 1.0, 0.0),  # U-06: DE = 0 when nu_d = 0
    ([0.0, 0.0], [0.0, 0.0], 0.0, 0.0),
    ([1.0, 1.0, 0.0], [1.0, 0.0, 0.0], 1.0, np.sqrt(2.0 - np.sqrt(2.0))),
]


@pytest.mark.parametrize(("nu_d", "nu", "vce", "de"), ANALYTIC)
def test_vce_and_de_analytic(nu_d, nu, vce, de) -> None:
    got = vce_and_de(np.array(nu_d), np.array(nu))
    assert isinstance(got[0], float) and isinstance(got[1], float)
    assert got[0] == pytest.approx(vce, rel=1e-15, abs=1e-300)
    assert got[1] == pytest.approx(de, rel=1e-14, abs=1e-15)


def _unit(x: np.ndarray) -> np.ndarray:
    """``x / ||x||`` computed on ``x * 2^-e`` (exact) with ``2^e`` near ``max |x|``;
    zero when ``||x|| < 1e-12`` (U-06)."""
    e = int(np.frexp(np.abs(x).max())[1]) if np.any(x) else 0
    y = np.ldexp(x, -e)
    norm = np.linalg.norm(y)
    return y / norm if np.ldexp(norm, e) >= 1e-12 else np.zeros_like(x)


def _numpy_reference(nu_d: np.ndarray, nu: np.ndarray, k: int) -> tuple[float, float]:
    """VCE on ``(nu_d - nu) * 2^-k`` scaled back by ``2^k``; DE from the two unit vectors."""
    vce = float(np.ldexp(np.linalg.norm(np.ldexp(nu_d, -k) - np.ldexp(nu, -k)), k))
    if not np.any(_unit(nu_d)):
        return vce, 0.0
    return vce, float(np.linalg.norm(_unit(nu_d) - _unit(nu)))


@pytest.mark.parametrize("size", [1e150, 1e200, 1e300, 1.7e308])
def test_vce_and_de_at_overflow_scale(size: float) -> None:
    """Demands whose squares (and sums) overflow, beside an answer of order 1 or as large."""
    rng = np.random.default_rng(90)
    k = int(np.ceil(np.log2(size)))
    for _ in range(10):
        direction = rng.normal(size=4)
        direction /= np.linalg.norm(direction)  # so that ||nu_d|| = size is a float
        nu_d = direction * size
        for nu in (rng.normal(size=4), nu_d * rng.uniform(0.1, 0.9), np.zeros(4)):
            vce, de = vce_and_de(nu_d, nu)
            ref_vce, ref_de = _numpy_reference(nu_d, nu, k)
            assert np.isfinite(vce) and vce == pytest.approx(ref_vce, rel=1e-14)
            assert de == pytest.approx(ref_de, abs=1e-12)


@pytest.mark.parametrize("size", [1e-150, 1e-200, 1e-300])
def test_vce_and_de_at_underflow_scale(size: float) -> None:
    """Tiny vectors: VCE without underflow of the squares; DE = 0, as nu_d counts as zero."""
    rng = np.random.default_rng(91)
    k = int(np.floor(np.log2(size)))
    nu_d, nu = rng.normal(size=3) * size, rng.normal(size=3) * size
    vce, de = vce_and_de(nu_d, nu)
    ref_vce, ref_de = _numpy_reference(nu_d, nu, k)
    assert vce == pytest.approx(ref_vce, rel=1e-14) and vce > 0.0
    assert de == ref_de == 0.0


def test_metrics_analytic_cases() -> None:
    assert virtual_control_error([3.0, 4.0], [0.0, 0.0]) == pytest.approx(5.0)
    assert direction_error([1.0, 0.0], [2.0, 0.0]) == pytest.approx(0.0)
    assert direction_error([1.0, 0.0], [-3.0, 0.0]) == pytest.approx(2.0)
    assert direction_error([1.0, 0.0], [0.0, 5.0]) == pytest.approx(np.sqrt(2.0))
    # U-06 zero cases
    assert direction_error([1.0, 2.0], [0.0, 0.0]) == pytest.approx(1.0)
    assert direction_error([0.0, 0.0], [1.0, 0.0]) == 0.0
    assert direction_error([0.0, 0.0], [0.0, 0.0]) == 0.0
    batch = direction_error([[1.0, 0.0], [0.0, 0.0]], [[0.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(batch, [np.sqrt(2.0), 0.0])
    with pytest.raises(ValueError, match="same shape"):
        virtual_control_error([1.0, 2.0], [1.0])


def test_single_vectors_give_python_floats() -> None:
    """The module docstring: a single vector gives a float (not a 0-d array)."""
    assert type(virtual_control_error([3.0, 4.0], [0.0, 0.0])) is float
    assert type(direction_error([1.0, 0.0], [0.0, 1.0])) is float
    assert type(direction_error([0.0, 0.0], [0.0, 1.0])) is float  # the U-06 zero case too


def test_a_norm_of_exactly_1e12_is_normalised() -> None:
    """U-06: a norm *below* 1e-12 counts as zero, so one of exactly 1e-12 is normalised.

    Worked by hand: [1e-12, 0] normalises to [1, 0], so DE to [1, 0] is 0 and to
    [0, 1] is sqrt(2); one ulp below 1e-12 it is the zero vector: DE is 0 as a
    demand, and 1 as an answer to a unit demand.
    """
    at = [1e-12, 0.0]
    assert np.linalg.norm(at) == 1e-12  # the threshold itself, exactly
    below = [float(np.nextafter(1e-12, 0.0)), 0.0]
    assert direction_error(at, [1.0, 0.0]) == pytest.approx(0.0, abs=1e-15)
    assert direction_error([1.0, 0.0], at) == pytest.approx(0.0, abs=1e-15)
    assert direction_error(at, [0.0, 1.0]) == pytest.approx(np.sqrt(2.0), rel=1e-15)
    assert direction_error([0.0, 1.0], at) == pytest.approx(np.sqrt(2.0), rel=1e-15)
    assert direction_error(below, [0.0, 1.0]) == 0.0
    assert direction_error([0.0, 1.0], below) == pytest.approx(1.0, rel=1e-15)
    # the same on a stack, lane by lane
    np.testing.assert_allclose(
        direction_error([at, below, [0.0, 1.0]], [[0.0, 1.0], [0.0, 1.0], at]),
        [np.sqrt(2.0), 0.0, np.sqrt(2.0)],
        rtol=1e-15,
    )


def test_vce_of_a_stack_is_one_norm_per_sample() -> None:
    """Eq. (2.56) over the last axis only: shape ``(3,)`` for three 2-vectors."""
    vce = virtual_control_error(np.zeros((3, 2)), np.ones((3, 2)))
    assert isinstance(vce, np.ndarray) and vce.shape == (3,)
    np.testing.assert_allclose(vce, [np.sqrt(2.0)] * 3, rtol=1e-15)
    vce = virtual_control_error([[3.0, 4.0], [0.0, 0.0], [1.0, -1.0]], np.zeros((3, 2)))
    np.testing.assert_allclose(vce, [5.0, 0.0, np.sqrt(2.0)], rtol=1e-15)
    grid = virtual_control_error(np.ones((2, 3, 4)), np.zeros((2, 3, 4)))
    np.testing.assert_allclose(grid, np.full((2, 3), 2.0), rtol=1e-15)
