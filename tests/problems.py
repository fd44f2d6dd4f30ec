"""The shared set of allocation problems the allocator tests run on.

The robots' effectiveness matrices and limits are written out from the
dissertation (docs/departures.md) here, independently of the plant modules, so that the
allocation tests do not depend on the plants.  Also here: the builders the test
files share and the Hypothesis strategy of small random box problems.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from hypothesis import strategies as st

from allocenvs.allocation import Allocator, make_allocator


@dataclass(frozen=True)
class Problem:
    name: str
    B: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    #: per-method options that make the problem well posed (e.g. normalised Wu)
    options: dict[str, dict[str, Any]] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.B.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    def opts(self, method: str) -> dict[str, Any]:
        return dict(self.options.get(method, {}))

    def interior_point(self, rng: np.random.Generator) -> np.ndarray:
        """A command strictly inside the box (for attainable demands)."""
        lo, hi = self.u_min, self.u_max
        return lo + (hi - lo) * rng.uniform(0.05, 0.95, self.m)

    def demands(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Half attainable (B u for u inside the box), half scaled beyond the attainable set."""
        out = []
        for k in range(count):
            nu = self.B @ self.interior_point(rng)
            if k % 2:
                nu = nu * rng.uniform(2.0, 6.0) + rng.normal(size=self.n) * np.abs(nu).max()
            out.append(nu)
        return np.array(out)


def _qp_weights(u_min: np.ndarray, u_max: np.ndarray) -> dict[str, dict[str, Any]]:
    # I-33: weight actuators by their range so the control term is O(1)
    wu = 1.0 / np.maximum(np.abs(u_min), np.abs(u_max))
    return {"wls": {"Wu": wu}, "pdip": {"Wu": wu}, "osqp": {"Wu": wu}}


def roomba() -> Problem:
    r_d = 0.1175
    B = 0.5 * np.array([[1.0, 1.0], [1.0 / r_d, -1.0 / r_d]])  # eq. (4.2)
    return Problem("roomba", B, np.full(2, -0.2), np.full(2, 0.2), _qp_weights(-0.2, 0.2))


def rov() -> Problem:
    # B from the thruster geometry of Table 4.7 with R_p2,y = 0.2917 (I-15, I-16)
    c = np.cos(np.pi / 4)
    B = np.array(
        [
            [c, -c, c, -c],
            [c, c, c, c],
            [0.2378 * c + 0.2917 * c, 0.2378 * c + 0.2917 * c, -0.3667 * c + 0.2128 * c,
             -0.3667 * c + 0.2128 * c],
        ]
    )  # fmt: skip
    return Problem("rov", B, np.full(4, -10.0), np.full(4, 16.0), _qp_weights(-10.0, 16.0))


def quadrotor() -> Problem:
    kt, kd, arm = 8.704e-5, 1.399e-5, 0.152  # Table 4.13 corrected (I-25, I-26)
    B = np.array(
        [
            [kt, kt, kt, kt],
            [0.0, -arm * kt, 0.0, arm * kt],
            [arm * kt, 0.0, -arm * kt, 0.0],
            [-kd, kd, -kd, kd],
        ]
    )  # eq. (3.51)/(4.10) with the 1e-4 display factor restored (I-24)
    return Problem("quadrotor", B, np.zeros(4), np.full(4, 52900.0), _qp_weights(0.0, 52900.0))


def grasp() -> Problem:
    # two agents holding a box at r = -/+0.1 m (eq. 4.15), generous wrench bounds
    G = np.zeros((6, 12))
    for i, x in enumerate((-0.1, 0.1)):
        G[:, 6 * i : 6 * i + 6] = np.eye(6)
        G[3:, 6 * i : 6 * i + 3] = np.array([[0, 0, 0], [0, 0, -x], [0, x, 0]])
    lo = np.tile([-60.0, -60.0, -60.0, -10.0, -10.0, -10.0], 2)
    return Problem("grasp", G, lo, -lo, {"sla": {"shares": (0.6, 0.4)}})


def random_problem(seed: int, zero_lower: bool = False) -> Problem:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 7))
    m = int(rng.integers(n, 2 * n + 3))
    B = rng.normal(size=(n, m))
    hi = rng.uniform(0.2, 2.0, m)
    lo = np.zeros(m) if zero_lower else -rng.uniform(0.2, 2.0, m)
    name = f"random{'_rotor' if zero_lower else ''}_{seed}_{n}x{m}"
    return Problem(name, B, lo, hi)


def rank_deficient() -> Problem:
    rng = np.random.default_rng(7)
    B = rng.normal(size=(3, 5))
    B[2] = B[0] + 2.0 * B[1]  # rank 2
    return Problem("rank_deficient", B, np.full(5, -1.0), np.full(5, 1.0))


PROBLEMS: list[Problem] = [
    roomba(),
    rov(),
    quadrotor(),
    grasp(),
    rank_deficient(),
    *[random_problem(s) for s in range(4)],
    *[random_problem(100 + s, zero_lower=True) for s in range(2)],
]

# Methods that solve an optimisation problem and so meet attainable demands;
# "none", "cgi" and "sequential" are heuristics, "sla" ignores bounds.
OPTIMISING = ("dca", "simplex", "wls", "pdip", "osqp", "linf")


def applicable(method: str, problem: Problem) -> bool:
    """SLA needs a grasp matrix (columns in blocks of n)."""
    if method == "sla":
        return problem.name == "grasp"
    return True


def args_for(method: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(B, u_min, u_max)`` of the ROV, or of the grasp for SLA (which needs a grasp matrix)."""
    p = grasp() if method == "sla" else rov()
    return p.B, p.u_min, p.u_max


def build(method: str, problem: Problem, **extra: Any) -> Allocator:
    """``method`` on ``problem`` with the problem's options for it (and ``extra``)."""
    return make_allocator(
        method, problem.B, problem.u_min, problem.u_max, **{**problem.opts(method), **extra}
    )


_finite = st.floats(-5, 5, allow_nan=False, allow_infinity=False)


@st.composite
def box_problems(draw: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Hypothesis: ``(B, u_min, u_max, nu_d)`` with n in 2..5, m in n..2n+2, O(1) entries."""
    n = draw(st.integers(2, 5))
    m = draw(st.integers(n, 2 * n + 2))
    B = np.array(draw(st.lists(_finite, min_size=n * m, max_size=n * m))).reshape(n, m)
    lo = -np.array(draw(st.lists(st.floats(0, 2), min_size=m, max_size=m)))
    width = np.array(draw(st.lists(st.floats(0.01, 3), min_size=m, max_size=m)))
    nu = np.array(draw(st.lists(_finite, min_size=n, max_size=n)))
    return B, lo, lo + width, nu
