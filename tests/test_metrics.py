"""allocenvs.agents.metrics: a run's scores, against numpy over the same samples.

``MetricAccumulator`` on random sequences with the sampling rules of its
docstring (from ``METRIC_START`` on, every ``METRIC_INTERVAL``), and a real
run of the reproduction's runner whose row (``results.csv``) is recomputed
with numpy from its own log, where the log keeps exactly the scored samples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from allocenvs.agents.metrics import MetricAccumulator
from allocenvs.agents.runs import LOG_INTERVAL, RunSpec, run


@pytest.mark.parametrize(
    ("dt", "start", "interval"), [(0.1, 0.0, None), (1e-3, 0.45, 0.05), (0.02, 0.05, 0.06)]
)
def test_accumulator_is_numpy_over_the_documented_samples(
    dt: float, start: float, interval: float | None
) -> None:
    rng = np.random.default_rng(11)
    n = 2000
    vce, de, err = rng.exponential(size=(3, n))
    sat = rng.random(n) < 0.3
    acc = MetricAccumulator(dt, start, interval)
    for k in range(n):
        if acc.is_sample(k):
            acc.add(float(vce[k]), float(de[k]), float(err[k]), bool(sat[k]))
    # the samples by the docstring's rule: t_k = k dt >= start, every interval / dt steps
    t = np.arange(n) * dt
    every = 1 if interval is None else round(interval / dt)
    k = np.arange(n)
    sel = (t >= start - 1e-9 * dt) & (k % every == 0)
    got = acc.result()
    assert got["samples"] == sel.sum()
    assert got["vce_max"] == vce[sel].max() and got["de_max"] == de[sel].max()
    assert got["vce_mean"] == pytest.approx(vce[sel].mean(), rel=1e-12)
    assert got["de_mean"] == pytest.approx(de[sel].mean(), rel=1e-12)
    assert got["tracking_rmse"] == pytest.approx(np.sqrt(np.mean(err[sel] ** 2)), rel=1e-12)
    assert got["saturation_rate"] == pytest.approx(sat[sel].mean(), rel=1e-12)


def test_accumulator_without_samples_is_nan() -> None:
    got = MetricAccumulator(0.1, start=1.0).result()
    assert got["samples"] == 0
    assert all(math.isnan(got[k]) for k in got if k != "samples")


@pytest.mark.parametrize(
    ("env_id", "allocator", "duration"),
    [("DiffDrive-Alloc-v0", "simplex", 12.0), ("ROV-Alloc-v0", "wls", 6.0)],
)
def test_a_runs_row_is_numpy_over_its_logged_samples(
    env_id: str, allocator: str, duration: float
) -> None:
    """The row of a run, recomputed from its log (which, for these two robots, holds
    every scored sample: the log interval is the metric interval)."""
    import gymnasium as gym

    env = gym.make(f"allocenvs:{env_id}", allocator=allocator, preset="thesis")
    base = env.unwrapped
    dt, start, interval = base.control_dt, base.METRIC_START, base.METRIC_INTERVAL
    env.close()
    assert (interval or dt) == pytest.approx(LOG_INTERVAL[env_id])
    res = run(RunSpec(env_id, "thesis", allocator, 1, duration=duration))
    log, row = res.log, res.row
    sel = log["t"] >= start - 1e-9
    # the logged vce, de and saturation are recomputed from u, B and the limits first
    nu = np.einsum("kij,kj->ki", log["B"], log["u"])
    vce = np.linalg.norm(log["nu_d"] - nu, axis=1)
    np.testing.assert_allclose(log["vce"], vce, rtol=1e-9, atol=1e-12)
    span = log["u_max"] - log["u_min"]
    tol = np.where(np.isfinite(span), 1e-6 * span, 0.0)
    sat = np.any((log["u"] <= log["u_min"] + tol) | (log["u"] >= log["u_max"] - tol), axis=1)
    assert row["samples"] == sel.sum() > 10
    assert row["vce_max"] == pytest.approx(vce[sel].max(), rel=1e-9, abs=1e-12)
    assert row["vce_mean"] == pytest.approx(vce[sel].mean(), rel=1e-9, abs=1e-12)
    assert row["de_max"] == pytest.approx(log["de"][sel].max(), rel=1e-9, abs=1e-12)
    assert row["de_mean"] == pytest.approx(log["de"][sel].mean(), rel=1e-9, abs=1e-12)
    rmse = np.sqrt(np.mean(log["tracking_error"][sel] ** 2))
    assert row["tracking_rmse"] == pytest.approx(rmse, rel=1e-9)
    assert row["saturation_rate"] == pytest.approx(sat[sel].mean(), rel=1e-12)
    # the tracking error is the distance of the logged position to the logged reference
    dist = np.linalg.norm(log["position"] - log["reference"], axis=1)
    np.testing.assert_allclose(log["tracking_error"], dist, rtol=1e-9, atol=1e-12)
    assert row["steps"] == round(duration / dt) and row["sim_s"] == pytest.approx(duration)
