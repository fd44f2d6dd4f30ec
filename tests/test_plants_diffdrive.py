"""The Roomba kernels against the unicycle ODE written separately and integrated by scipy.

The reference is (3.6) with ``v = (v_r + v_l) / 2`` and ``omega = (v_r - v_l) /
(2 r_d)`` (eq. 3.18, 4.2; Table 4.2's ``r_d = 0.1175`` m, the thesis' 0.2 m/s
wheel limit), the heading carried as a unit complex number ``z = e^{i psi}``
(``z_dot = i omega z``, position rate ``v z``) instead of an angle.  It calls
nothing of the package.  The package's step is the exact arc, so the only
error left is the reference's own (rtol 1e-10).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest
from zoh import held_trajectory

from allocenvs.plants import diffdrive

FloatArray = np.ndarray

R_D = 0.1175
V_MAX = 0.2
CONTROL_DT = 0.1  # the env's control period, one exact arc per step
DURATION = 5.0


def wheel_to_body(u: FloatArray) -> tuple[float, float]:
    v_r, v_l = np.clip(u, -V_MAX, V_MAX)
    return 0.5 * (v_r + v_l), (v_r - v_l) / (2.0 * R_D)


def complex_rhs(s: FloatArray, u: FloatArray) -> FloatArray:
    """State ``[x, y, Re z, Im z]`` with ``z = e^{i psi}``."""
    v, omega = wheel_to_body(u)
    z = complex(s[2], s[3])
    z_dot = 1j * omega * z
    return np.array([v * z.real, v * z.imag, z_dot.real, z_dot.imag])


def held_command(t: float) -> FloatArray:
    return np.array([0.17, 0.08])


def varying_command(t: float) -> FloatArray:
    """Sinusoids through and beyond the 0.2 m/s limit."""
    return np.array([0.25 * math.sin(0.9 * t) + 0.1, 0.15 * math.cos(1.7 * t + 0.4) + 0.1])


def oracle(x0: FloatArray, command: Callable[[float], FloatArray], hold: float) -> FloatArray:
    s0 = np.array([x0[0], x0[1], math.cos(x0[2]), math.sin(x0[2])])
    return held_trajectory(complex_rhs, s0, command, hold, DURATION)


X0 = np.array([1.0, -2.0, 0.3])


@pytest.mark.parametrize(
    ("command", "hold"),
    [(held_command, DURATION), (varying_command, CONTROL_DT)],
    ids=["held", "varying"],
)
def test_diffdrive_step_follows_the_independent_model(
    command: Callable[[float], FloatArray], hold: float
) -> None:
    """Exact arcs: the tolerance, 1e-8 m, is 100 times the reference's error (rtol 1e-10)."""
    ref = oracle(X0, command, hold)
    x = X0.copy()
    got = [x]
    for k in range(round(DURATION / hold)):
        x = diffdrive.step(x, command(k * hold), hold)
        got.append(x)
    pose = np.array(got)
    assert np.max(np.hypot(*(ref[:, :2] - ref[0, :2]).T)) > 0.3  # the robot went somewhere
    np.testing.assert_allclose(pose[:, :2], ref[:, :2], rtol=0.0, atol=1e-8)
    # the heading against the reference's unit complex number (the step does not wrap it)
    np.testing.assert_allclose(np.cos(pose[:, 2]), ref[:, 2], rtol=0.0, atol=1e-8)
    np.testing.assert_allclose(np.sin(pose[:, 2]), ref[:, 3], rtol=0.0, atol=1e-8)


def test_diffdrive_dynamics_equal_the_independent_model() -> None:
    rng = np.random.default_rng(17)
    for _ in range(20):
        x = np.array([*rng.normal(size=2), rng.uniform(-7.0, 7.0)])
        u = rng.uniform(-0.4, 0.4, 2)  # some beyond the limits
        z = np.array([x[0], x[1], math.cos(x[2]), math.sin(x[2])])
        expected = complex_rhs(z, u)
        got = diffdrive.dynamics(x, u)
        np.testing.assert_allclose(got[:2], expected[:2], rtol=1e-14, atol=1e-16)
        # psi_dot = omega from z_dot = i omega z
        omega = (expected[3] * z[2] - expected[2] * z[3]) / (z[2] ** 2 + z[3] ** 2)
        assert got[2] == pytest.approx(omega, rel=1e-13, abs=1e-15)


def test_diffdrive_kernel_applies_the_effectiveness_matrix() -> None:
    """``[v, omega]`` read from the kernel's derivative is ``effectiveness() @ sat(u)``."""
    params = diffdrive.DiffDriveParams()
    B = diffdrive.effectiveness(params)
    rng = np.random.default_rng(29)
    for _ in range(10):
        u = rng.uniform(-0.4, 0.4, 2)
        d = diffdrive.dynamics([0.3, -0.1, 0.0], u, params)  # heading 0: x_dot = v, y_dot = 0
        assert d[1] == 0.0
        np.testing.assert_allclose(
            d[[0, 2]], B @ np.clip(u, params.u_min, params.u_max), rtol=1e-14, atol=1e-16
        )
