"""The allocation QP solved by OSQP (Stellato et al. 2020), warm-started.

Solves the same problem as :mod:`~allocenvs.allocation.wls`,

    min_u ||Wu (u - u_pref)||^2 + gamma ||Wv (B u - nu_d)||^2
    s.t.  u_min <= u <= u_max

in OSQP's form ``min 1/2 x^T P x + q^T x  s.t.  l <= A x <= u``, with the
actuators scaled by their range, ``u = S y`` (``S = diag(max(|u_min|, |u_max|))``
at set-up), ``M = Wv B S``, ``H = 2 S Wu^T Wu S`` and ``q_u = -2 S Wu^T Wu u_pref``,
in one of two forms (written for the free actuators: one with collapsed bounds
is a constant whose ``B u`` joins the demand and whose ``Wu u`` joins ``q_u``,
so that a failed actuator's weight does not set the scale of the live ones):

* **condensed** (``m`` variables): ``x = y``,
  ``P = H + 2 gamma M^T M``, ``q = q_u - 2 gamma M^T Wv nu_d``, ``A = I``,
  ``l = S^-1 u_min``, ``u = S^-1 u_max``; each call updates ``q``.
* **lifted** (``m + n`` variables): the weighted error gets its own variable,
  ``x = [y; e]``, ``e = (M y - Wv nu_d) / rho`` with ``rho = max |M_ij|``,
  ``P = blkdiag(H, 2 gamma rho^2 I)``, ``q = [q_u; 0]``,
  ``A = [[M / rho, -I], [I, 0]]``, ``l = [Wv nu_d / rho; S^-1 u_min]``,
  ``u = [Wv nu_d / rho; S^-1 u_max]``; each call updates the equality rows.

Both are divided by the largest diagonal entry of ``P``, so that OSQP sees
O(1) data whatever the units (a positive factor on the cost and a scale of
``e`` change no minimiser).  The scaling of ``u`` cuts the ADMM iterations on
the quadrotor (``u = Omega^2`` up to 5e4, ``Wu = 1/u_max``) from about 4700
to about 180.

**Which form** (``form="auto"``, the default).  The condensed form is about
1.5x cheaper per solve, but OSQP stops when its dual residual is below
``eps_rel`` times the size of ``q``, which carries ``gamma``: the control
term is then resolved only to about ``eps_rel * kappa`` of itself, with
``kappa = lambda_max(P) / lambda_min(H)`` the stiffness ``gamma`` brings.  The
predicted relative cost error of the condensed form is

    err_c = eps^2 lambda_max(P)^2 / (lambda_min(P) lambda_min(H)),   eps = max(eps_abs, eps_rel),

(measured: 1-35x above the error OSQP actually makes; tight when ``B`` has
more columns than rows, so that the control term alone fixes the null-space
part) and ``auto`` takes the condensed form when ``err_c <= 100 eps``
(:data:`CONDENSED_ERROR_FACTOR`; the lifted form reaches about ``eps``), the
lifted one otherwise; there the stiffness lands on a diagonal that OSQP's scaling
equilibrates, and the condensed form stalled at its iteration limit or
stopped with costs wrong by 1e-3..10 in our measurements (ROV with
``gamma >= 1e2``, random 4 x 7 with ``gamma >= 1e4``).  ``update(B=...)``
re-applies the rule and rebuilds the solver if the form changes.

**The other form after the limit** (``auto`` only).  Where the lifted form's
optimum is near-degenerate (a demand ``B u*`` with ``u*`` at a corner of the
box: a bound within ``~1/kappa`` of active) OSQP 1.x's duality-gap test does
not pass within ``max_iter`` although the iterate is accurate (to ~1e-8 of
the span), and the condensed form solves the same call, mostly in 75-175
iterations.  So when a call still
ends at ``max_iter`` (after the warm start's retry below), ``auto`` solves it
once more, from a cold start, in the other form (an allocator of that form,
built at the first need and dropped by ``update``), and keeps that answer if
it solved; the form that stalled is then started afresh for the next call
(its iterate is no warm start).  If both stop, the result is the first form's
``max_iter`` iterate.  ``iterations`` counts every solve, so one call runs at
most three times ``max_iter``.  Measured on the contract tests' strategies
(1500 problems, 4210 calls, saved and replayed): calls in the documented
range ending at ``max_iter`` 26 of 2284 -> 0, all calls 347 -> 7; the answers
taken from the other form were within 3.1e-5 of the actuator span of BVLS's
and their ``vce`` within 6.2e-7 of ``R``; on the benchmark's streams it ran
on one call of 2400.  A forced ``form`` is never changed.

**Robustness.**  Every vector is checked (finite, below OSQP's infinity 1e30)
before it reaches OSQP, and OSQP's return codes are checked, so a rejected
update is a ``"failed"`` status with the safe command, never the previous
call's answer, and OSQP never prints (its C code prints on rejected data;
the demand policy of :class:`~allocenvs.allocation.Allocator` and the
normalisation above keep the data in range for bounded actuators, so it is
not rejected).  With an unbounded actuator the demand limit is 1e100, and a
demand whose rows in the normalised data pass 1e28 (``_LIMIT``, below OSQP's
infinity) is answered ``"failed"`` with the safe command: OSQP cannot take it.
Solution polishing is off by default because OSQP 1.x prints a line to
stdout on every polished solve with no active bound, whatever ``verbose``
says (osqp/osqp issue #785); ``polish=True`` turns it on.

Conditioning range, measured against BVLS with ``kappa = gamma max_j ||Wv B_j||^2
/ min_j Wu_j^2``: the error term within 5e-8 of the attainable range and the
whole answer within ~2e-5 of the actuator span for ``kappa <= 1e12``, the
error term still for ``kappa <= 1e16``; beyond, half the solves end at
``max_iter`` or ``failed``.  Its tolerances are absolute on data normalised by
the largest control curvature, so an actuator whose weighted range
``Wu_j (u_max_j - u_min_j)`` is below ~1e-4 of the largest one's is not
resolved (normalise ``Wu`` by the ranges).

OSQP is an ADMM method: its answer is accurate to ``eps_abs``/``eps_rel``
(defaults 1e-8, tighter than OSQP's own 1e-3 because allocations are compared
with each other), not exact like :class:`~allocenvs.allocation.wls.WLS`, and in
directions where the cost is nearly flat two answers of the same cost may
differ.  An iteration or time limit is ``"max_iter"`` (with the last iterate,
clipped to the box); when a warm-started solve reaches the iteration limit it
is repeated once from a fresh solver (a cold one, after set-up, ``reset`` or a
``failed`` call, is not), before the other form is asked (above), because after
a very different demand (one far out of reach, say) the previous primal-dual
pair and OSQP's adapted ``rho`` can stall ADMM where a cold start converges.
OSQP's infeasibility detection is set to 1e-12 because the problem is always
feasible, and any other OSQP status gives the safe command with ``"failed"``.
The solver talks to OSQP's compiled solver object (``OSQP()._solver``) for the
per-call update and solve: the Python wrapper's ``update``/``solve`` cost about
25 us more per call and drop update's return code.  A pickled or copied
allocator rebuilds its OSQP solver and restores the warm start (primal-dual
pair and ``rho``), so it answers as the original does.

The data of both forms are built in :mod:`~allocenvs.allocation._osqp_data`
(which talks to no solver); this module is the lifecycle of one OSQP solver
(set-up, the per-call update, the warm start and its retry, the other form
after the limit, pickling), kept as one unit because every one of those steps
reads and changes the same solver object and its warm-start state.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import lru_cache
from typing import Any, ClassVar

import numpy as np
import osqp

from ..core.jit import njit_cached
from ._base import Allocator
from ._options import (
    Option,
    count_option,
    flag_option,
    positive_option,
    preference_option,
    weight_option,
)
from ._osqp_data import (
    CONDENSED_ERROR_FACTOR,
    bound_rows,
    condensed_error,
    qp_data,
    scaled_variables,
)
from ._qp_common import qp_attain_rtol
from ._result import FAILED, MAX_ITER, NO_EXTRAS, OPTIMAL, FloatArray

__all__ = ["CONDENSED_ERROR_FACTOR", "OSQPAllocator", "condensed_error"]

_LIMIT = 1e28  # largest |value| handed to OSQP as data
_SOLVED = (1, 2)  # OSQP_SOLVED, OSQP_SOLVED_INACCURATE
_ITERATE = (7, 8)  # max iterations, time limit: x is still a usable ADMM iterate
_FORMS = ("auto", "condensed", "lifted")


@lru_cache(maxsize=1)
def _algebra() -> str:
    """OSQP's default algebra, looked up once: ``osqp.OSQP()`` looks it up on every call by
    trying to import each backend (about 0.2 ms of failed imports, a solver set-up at every
    allocator ``reset``); the same backend is given to it by name instead."""
    return str(osqp.default_algebra())


@njit_cached
def _demand_rows(G: np.ndarray, nu_d: np.ndarray, base: np.ndarray, out: np.ndarray) -> float:
    """``out[:k] = base[:k] + G nu_d`` (``k`` rows of ``G``) in place; returns its ``max |.|``.

    ``inf`` if an entry is not finite.  One compiled call instead of three numpy
    operations and a check (the condensed form's ``q``, the lifted form's rows).
    """
    k, n = G.shape
    top = 0.0
    for i in range(k):
        v = base[i]
        for j in range(n):
            v += G[i, j] * nu_d[j]
        out[i] = v
        a = abs(v)
        if not a <= top:  # also catches NaN
            top = a if a == a else np.inf
    return top


def _check_settings(_alloc: Any, _name: str, value: Any) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TypeError(f"settings must be a dict of OSQP settings, got {type(value).__name__}")
    valid = [a for a in dir(osqp.OSQP().ext.OSQPSettings()) if not a.startswith("_")]
    unknown = sorted(k for k in value if k not in valid)
    if unknown:
        raise TypeError(
            f"settings has unknown OSQP setting(s) {', '.join(map(repr, unknown))}; "
            f"OSQP takes: {', '.join(valid)}"
        )
    return dict(value)


def _check_form(_alloc: Any, _name: str, value: Any) -> str:
    if value not in _FORMS:
        raise ValueError(f"form must be one of {list(_FORMS)}, got {value!r}")
    return str(value)


class OSQPAllocator(Allocator):
    """The allocation QP solved by OSQP; see the module docstring.

    Parameters
    ----------
    B, u_min, u_max
        See :class:`~allocenvs.allocation.Allocator`; infinite bounds are allowed.
    gamma : float
        Weight of the virtual-control error (default ``1e6``), as for
        :class:`~allocenvs.allocation.wls.WLS`.
    Wv, Wu, u_pref : array_like, optional
        As for :class:`~allocenvs.allocation.wls.WLS`.
    eps_abs, eps_rel : float
        OSQP's convergence tolerances.
    max_iter : int
        OSQP's ADMM iteration limit.
    polish : bool
        Polish the ADMM answer to the exact active-set solution (off by
        default; see the module docstring).
    warm_start : bool
        Warm-start each solve from the previous primal-dual pair.
    form : {"auto", "condensed", "lifted"}
        The QP's form; ``"auto"`` chooses by the rule of the module docstring.
    settings : dict, optional
        Further OSQP settings, passed through (see OSQP's documentation).

    Attributes
    ----------
    qp_form : str
        The form in use, ``"condensed"`` or ``"lifted"``.
    """

    name: ClassVar[str] = "osqp"
    gamma = positive_option(1e6, "Weight of the virtual-control error.")
    Wv = weight_option("n", "Virtual-control weight, (n,) diagonal or (n, n).")
    Wu = weight_option("m", "Actuator weight, (m,) diagonal or nonsingular (m, m).")
    u_pref = preference_option()
    eps_abs = positive_option(1e-8, "OSQP's absolute tolerance.")
    eps_rel = positive_option(1e-8, "OSQP's relative tolerance.")
    max_iter = count_option(20000, "OSQP's ADMM iteration limit.")
    polish = flag_option(False, "Polish the ADMM answer (OSQP prints when it does).")
    warm_start = flag_option(True, "Warm-start from the previous primal-dual pair.")
    form = Option("auto", _check_form, "QP form: 'auto', 'condensed' or 'lifted'.", "str")
    settings = Option(None, _check_settings, "Further OSQP settings.", "dict | None")
    requires_finite_bounds: ClassVar[bool] = False
    attain_rtol: ClassVar[float] = 1e-6  # ADMM accuracy at eps 1e-8
    _osqp: Any  # the osqp.OSQP object (None when every actuator is held)
    _ext: Any  # its compiled solver object

    # ------------------------------------------------------------------ data
    def _setup(self) -> None:
        self._settings: dict[str, Any] = {
            "eps_abs": self.eps_abs,
            "eps_rel": self.eps_rel,
            "max_iter": self.max_iter,
            "polishing": self.polish,
            "warm_starting": self.warm_start,
            "verbose": False,
            # The QP is always feasible and strictly convex, so any infeasibility
            # certificate is spurious; at OSQP's default 1e-4 badly scaled problems
            # (B times the span ~1e4) get one, with an x that solves nothing.
            "eps_prim_inf": 1e-12,
            "eps_dual_inf": 1e-12,
            **self.settings,
        }
        self._twin: OSQPAllocator | None = None  # the other form, built at need
        self._variables()
        self._data()

    def _variables(self) -> None:
        """The QP's variables: the free actuators, scaled by their range at this moment.

        Actuators with collapsed bounds are constants (their ``B u`` moves to the
        demand), so that a failed actuator's weight does not set the
        normalisation of the live ones.
        """
        self._free_set, self._free, self._s = scaled_variables(self.u_min, self.u_max)

    def _data(self) -> None:
        """The QP's matrices for the current B, in the form the rule picks."""
        d = qp_data(
            self.B, self.u_min, self._free_set, self._free, self._s, self.Wv, self.Wu,
            self.u_pref, self.gamma, max(self.eps_abs, self.eps_rel), self.form,
        )  # fmt: skip
        self.qp_form, self._P, self._q0, self._G, self._A = d.form, d.P, d.q0, d.G, d.A
        self._rows, self._base, self._held, self._rho, self._c = d.rows, d.base, d.held, d.rho, d.c
        self._qbuf = self._q0.copy()  # the condensed form's q, refilled by every call

    def _bounds_vectors(self) -> None:
        self._l, self._u = bound_rows(self.u_min, self.u_max, self._free, self._s, self._rows)

    def _attain_rtol(self) -> float:
        rtol = max(self.attain_rtol, 100.0 * max(self.eps_abs, self.eps_rel))
        return qp_attain_rtol(self, self.Wu, rtol)

    # ---------------------------------------------------------------- solver
    def _build(self, warm: tuple[FloatArray, FloatArray, float] | None = None) -> None:
        self._bounds_vectors()
        if self._free.size == 0:  # nothing to solve for (OSQP needs a variable)
            self._osqp = self._ext = None
            self._cold = True
            return
        solver = osqp.OSQP(algebra=_algebra())
        try:
            solver.setup(self._P, self._q0.copy(), self._A, self._l, self._u, **self._settings)
        except Exception as exc:  # OSQP raises its own exception types for bad data
            raise ValueError(
                f"OSQP could not set up the problem from B, u_min and u_max ({exc}); "
                "check that their magnitudes are within floating-point reason"
            ) from exc
        self._osqp = solver
        self._ext = solver._solver  # the compiled solver (see the module docstring)
        self._cold = True  # no solve since set-up: nothing to warm-start from
        if warm is not None:
            x, y, rho = warm
            self._ext.update_rho(rho)
            self._ext.warm_start(x, y)

    def reset(self) -> None:
        self._build()

    def _on_update(self, B_changed: bool, bounds_changed: bool) -> None:
        self._twin = None  # built again from the new data if it is needed
        if bounds_changed and not np.array_equal(self.u_max > self.u_min, self._free_set):
            # an actuator failed or recovered: other variables, a new solver
            self._variables()
            self._data()
            self._build()
            return
        held = self.u_min[~self._free_set]
        if B_changed or not np.array_equal(held, self._held):
            form, rows = self.qp_form, self._rows
            self._data()  # the held actuators' offset moves with B and with their values
            if self.qp_form != form or self._rows != rows or self._ext is None:
                self._build()
                return
        if self._ext is None:  # every actuator held: no solver to update
            self._bounds_vectors()
            return
        if B_changed:
            code = self._ext.update_data_mat(P_x=self._P.data, P_i=None, A_x=self._A.data, A_i=None)
            if self._rows and code == 0:  # lifted: q is constant but for the normalisation
                code = self._ext.update_data_vec(q=self._q0, l=None, u=None)
            if code != 0:
                self._build()
                return
        if bounds_changed:
            self._bounds_vectors()
            code = self._ext.update_data_vec(q=None, l=self._l, u=self._u)
            if code != 0:
                self._build()

    # ------------------------------------------------------------------ solve
    def _solve(self, nu_d: FloatArray) -> tuple[FloatArray, str, int, Mapping[str, Any]]:
        cold = self._cold  # before the solve: _admm marks the solver warm
        u, status, it = self._admm(nu_d)
        if status == MAX_ITER and not cold:
            # A warm start must never cost the answer: after a very different demand
            # (e.g. one far out of reach) the previous pair and OSQP's adapted rho
            # can stall ADMM; start once more from a fresh solver.
            self._build()
            u, status, more = self._admm(nu_d)
            it += more
        if status == MAX_ITER and self.form == "auto":
            # Where one form stalls the other may not (module docstring, "Which form"):
            # solve once, cold, in the other form, and keep its answer if it solved.
            u_other, status_other, more = self._other_form(nu_d)
            it += more
            if status_other == OPTIMAL:
                u, status = u_other, OPTIMAL
                # this form's iterate did not converge: no warm start from it
                self._build()
        return u, status, it, NO_EXTRAS

    def _other_form(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:
        """``nu_d`` solved from a cold start by the form ``auto`` did not pick."""
        twin = self._twin
        if twin is None:
            options = self.options()
            options["form"] = "condensed" if self.qp_form == "lifted" else "lifted"
            try:
                twin = self._twin = type(self)(self.B, self.u_min, self.u_max, **options)
            except ValueError:  # data OSQP rejects in that form: no second opinion
                return self._fallback(), FAILED, 0
        else:
            twin.reset()
        return twin._admm(nu_d)

    def _admm(self, nu_d: FloatArray) -> tuple[FloatArray, str, int]:
        """Update the demand, solve; ``(u, status, iterations)``."""
        ext = self._ext
        if self._free.size == 0:  # every actuator held: nothing to choose
            return self.u_min.copy(), OPTIMAL, 0
        if self._rows:  # lifted: the equality rows carry the demand, l = u there
            top = _demand_rows(self._G, nu_d, self._base, self._l)
            if not top < _LIMIT:
                return self._fallback(), FAILED, 0
            self._u[: self._rows] = self._l[: self._rows]
            code = ext.update_data_vec(q=None, l=self._l, u=self._u)
        else:  # condensed: the linear term carries the demand
            top = _demand_rows(self._G, nu_d, self._base, self._qbuf)
            if not top < _LIMIT:
                return self._fallback(), FAILED, 0
            code = ext.update_data_vec(q=self._qbuf, l=None, u=None)
        if code != 0:  # rejected: never return the previous demand's answer
            return self._fallback(), FAILED, 0
        ext.solve()
        self._cold = not self.warm_start
        info = ext.info
        val = info.status_val
        it = int(info.iter)
        if val in _SOLVED:
            status = OPTIMAL
        elif val in _ITERATE:
            status = MAX_ITER
        else:  # a certificate or an error instead of an iterate: the safe command
            return self._fallback(), FAILED, it
        # non-finite entries are caught by the base class, which falls back safely
        u = self.u_min.copy()
        u[self._free] = ext.solution.x[: self._free.size] * self._s
        return u, status, it

    # ------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        ext = state.pop("_ext")
        state.pop("_osqp")
        if ext is None:
            state["_warm"] = None
            return state
        sol = ext.solution
        state["_warm"] = (
            np.array(sol.x, dtype=np.float64), np.array(sol.y, dtype=np.float64),
            float(ext.get_settings().rho),
        )  # fmt: skip
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        warm = state.pop("_warm")
        self.__dict__.update(state)
        self._build(warm)
