"""The reference table computed lazily, and the ZOH transition cached (issue 17).

A reset builds the table but computes only its first chunk; a step that reads
past the rows computed so far computes the next.  The filter is sequential, so
the rows must not depend on how they are chunked: each test below compares
bit for bit (``assert_array_equal``), never to a tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from allocenvs.envs.quadrotor import QuadrotorEnv, reference_4_14
from allocenvs.envs.reference import ReferenceModel, ReferenceTable, zoh_transition
from allocenvs.envs.rov import REFERENCE_POLES, ROVEnv

N = 1_203  # rows compared: several chunks, and a last one cut short


def _random_quadrotor_raw(seed: int):  # type: ignore[no-untyped-def]
    env = QuadrotorEnv(trajectory="random")
    env.reset(seed=seed)
    return env._raw_reference, np.full(4, env.bandwidth), env.state[[0, 1, 2, 5]].copy()


def _random_rov_raw(seed: int):  # type: ignore[no-untyped-def]
    env = ROVEnv(trajectory="random")
    env.reset(seed=seed)
    return env.reference_input, env.state[:3].copy()


def _one_shot(raw, k1, k2, dt, chi0, n):  # type: ignore[no-untyped-def]
    """The rows computed in one go, the way the table did before it was lazy."""
    return ReferenceTable(raw, k1, k2, dt, chi0=chi0, chunk=n).rows(n).copy()


def _stepped(raw, k1, k2, dt, chi0, n):  # type: ignore[no-untyped-def]
    """The rows by definition: the model's outputs then advance, one step at a time."""
    model = ReferenceModel(k1, k2, dt)
    model.reset(chi0)
    r = raw(np.arange(n, dtype=np.float64) * dt)
    out = np.empty((n, 3 * model.size))
    for j in range(n):
        out[j] = model.step(np.ascontiguousarray(r[j]))
    return out


CASES = {
    "quadrotor eq. 4.14, 1 kHz": lambda: (reference_4_14, np.full(4, 3.0), np.full(4, 3.0),
                                          1e-3, np.zeros(4)),
    "quadrotor random, RL 50 Hz": lambda: (lambda r: (r[0], r[1], r[1], 0.02, r[2]))(
        _random_quadrotor_raw(7)),
    "ROV random, 20 Hz": lambda: (lambda r: (r[0], *REFERENCE_POLES, 0.05, r[1]))(
        _random_rov_raw(11)),
    "ROV random, 1 kHz": lambda: (lambda r: (r[0], *REFERENCE_POLES, 1e-3, r[1]))(
        _random_rov_raw(12)),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize(
    ("chunk", "max_chunk"), [(1, 1), (7, 7), (128, 128), (1, 1024), (16, 1024), (7, 100)]
)
def test_lazy_rows_are_bit_identical_to_a_one_shot_table(
    case: str, chunk: int, max_chunk: int
) -> None:
    raw, k1, k2, dt, chi0 = CASES[case]()
    expected = _one_shot(raw, k1, k2, dt, chi0, N)
    table = ReferenceTable(raw, k1, k2, dt, chi0=chi0, chunk=chunk, max_chunk=max_chunk,
                           size_hint=300)  # fmt: skip
    got = np.array([table.row(k) for k in range(N)])  # read one at a time, as an episode does
    np.testing.assert_array_equal(got, expected)
    np.testing.assert_array_equal(table.rows(N), expected)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_table_is_the_reference_model_stepped(case: str) -> None:
    raw, k1, k2, dt, chi0 = CASES[case]()
    table = ReferenceTable(raw, k1, k2, dt, chi0=chi0, chunk=64)
    np.testing.assert_array_equal(table.rows(N), _stepped(raw, k1, k2, dt, chi0, N))


def test_a_jump_far_ahead_and_the_buffer_growing_keep_the_rows() -> None:
    raw, k1, k2, dt, chi0 = CASES["quadrotor eq. 4.14, 1 kHz"]()
    expected = _one_shot(raw, k1, k2, dt, chi0, N)
    table = ReferenceTable(raw, k1, k2, dt, chi0=chi0, chunk=5, size_hint=8)
    early = table.row(3)
    np.testing.assert_array_equal(table.row(N - 1), expected[N - 1])  # computes all between
    np.testing.assert_array_equal(early, expected[3])  # a view of the old buffer, unchanged
    np.testing.assert_array_equal(table.rows(N), expected)
    assert not table.row(0).flags.writeable and not table.rows(10).flags.writeable
    at_once = ReferenceTable(raw, k1, k2, dt, chi0=chi0, chunk=5, size_hint=8)
    np.testing.assert_array_equal(at_once.rows(N), expected)  # the missing rows in one chunk
    np.testing.assert_array_equal(at_once.row(N + 40), _one_shot(raw, k1, k2, dt, chi0, N + 41)[-1])
    with pytest.raises(ValueError):
        table.row(0)[0] = 1.0


@pytest.mark.parametrize(
    "make",
    [
        lambda: QuadrotorEnv(terminate_on_divergence=False),
        lambda: ROVEnv(terminate_on_divergence=False),
        lambda: QuadrotorEnv(control_dt=0.02, terminate_on_divergence=False),
    ],
)
def test_a_reset_computes_the_first_chunk_only_and_steps_read_on(make) -> None:  # type: ignore[no-untyped-def]
    env = make()
    env.reset(seed=0, options={"trajectory": "random"})
    table = env._table
    assert table is not None
    first = 16
    assert table._n == first < env._n_steps + 1  # not the whole episode
    for _ in range(first + 3):  # the step reads row k + 1: the next chunk, twice as long
        env.step(np.zeros(env.action_space.shape))
    assert table._n == first + 2 * first
    # and the env read the same rows as a table computed at once for the whole episode
    raw = env._raw_reference if isinstance(env, QuadrotorEnv) else env.reference_input
    expected = _one_shot(raw, table._model.k1, table._model.k2, env.dt,
                         table.row(0)[: table.size], env._n_steps + 1)  # fmt: skip
    np.testing.assert_array_equal(table.rows(env._n_steps + 1), expected)


# ------------------------------------------------------------------ the ZOH transition
def _expm_pair(k1: float, k2: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    s, p = k1 + k2, k1 * k2
    E = expm(np.array([[-s, 1.0, 0.0], [-p, 0.0, p], [0.0, 0.0, 0.0]]) * dt)
    return E[:2, :2], E[:2, 2]


@pytest.mark.parametrize(
    ("k1", "k2", "dt"),
    [
        (np.full(4, 3.0), np.full(4, 3.0), 1e-3),  # repeated poles, as the quadrotor
        (np.array([6.0, 6.0, 1.0]), np.array([3.0, 3.0, 0.5]), 1e-3),  # the ROV's
        (np.array([2.3456, 4.9, 0.01]), np.array([2.3456, 0.7, 100.0]), 0.02),
        (np.array([50.0]), np.array([50.0]), 0.1),
    ],
)
def test_zoh_transition_is_expm_to_the_last_bit_cached_or_not(
    k1: np.ndarray, k2: np.ndarray, dt: float
) -> None:
    for _ in range(2):  # the first call computes, the second reads the cache
        phi, gam = zoh_transition(k1, k2, dt)
        for i in range(k1.shape[0]):
            e_phi, e_gam = _expm_pair(float(k1[i]), float(k2[i]), dt)
            np.testing.assert_array_equal(phi[i], e_phi)
            np.testing.assert_array_equal(gam[i], e_gam)
        phi[:] = np.nan  # the caller's arrays are its own: the cache is not written through
        gam[:] = np.nan


def test_the_cache_tells_apart_what_differs() -> None:
    base = zoh_transition(np.array([3.0]), np.array([3.0]), 1e-3)
    for k1, k2, dt in [(3.0, 3.0, 2e-3), (3.0, np.nextafter(3.0, 4.0), 1e-3), (3.0, 2.0, 1e-3)]:
        other = zoh_transition(np.array([k1]), np.array([k2]), dt)
        assert not np.array_equal(other[0], base[0])
        np.testing.assert_array_equal(other[0][0], _expm_pair(k1, k2, dt)[0])
