"""The skeleton every robot environment shares: presets, allocation in the step, one info writer.

A :class:`RobotEnv` is a robot with its task (reference, reward, episode end).
Its step has one path, whether or not an allocator is attached:

1. the action is turned into a demand and a command: with an allocator (the
   default of ``gym.make``) the action is the virtual control ``nu_d``,
   clipped to the action space, and the allocator answers with ``u_cmd``;
   without one (``allocator=None``, the raw plant) the action is ``u_cmd``
   itself and the demand is ``nu_d = B u_cmd``;
2. the plant saturates the command to its own limits, ``u = sat(u_cmd)`` (a
   real actuator does; an allocator's ``u_cmd`` is already inside them unless
   its bounds differ from the plant's, e.g. an actuator fault it was not told
   about);
3. ``nu = B u`` is what the plant produces, with ``B`` taken before the
   physics step (time-varying effectiveness); ``vce = ||nu_d - nu||`` and the
   direction error ``de`` are computed from these;
4. the physics advance ``control_dt`` with ``u`` held.

The allocation keys of ``info``, written by :meth:`RobotEnv._info` after
``reset`` and after every step:

==================== ==================================================================
key                  meaning
==================== ==================================================================
``nu_d``             demanded virtual control (after clipping to the action space)
``u_cmd``            actuator command sent to the plant (the allocator's answer)
``u``                actuator command the plant applied, ``sat(u_cmd)``
``nu``               achieved virtual control ``B u``
``vce``, ``de``      virtual control and direction errors (eq. 2.56, 2.57)
``saturated``        bool mask of actuators at a limit
``alloc_status``     allocator status; ``"raw"`` without an allocator, ``"reset"`` after reset
``alloc_iterations`` allocator iterations (0 without an allocator)
``reward_terms``     the reward's terms, by name
``time``             simulated time since reset, s
``state``            the plant state (physical units)
``reference``        the reference now; ``reference_rate`` and ``reference_acceleration``
                     its first two derivatives
``tracking_error``   the scalar tracking error the reward and the metrics use
==================== ==================================================================

plus each robot's own keys (its docstring).  After ``reset`` no demand has
been made: ``u_cmd = u`` is the actuators' resting command, ``nu_d = nu = B u``
and ``vce = de = 0``.

The action with an allocator is the virtual control ``nu_d``.  The
``"default"`` preset bounds it by the attainable box (per axis,
``{B u : u_min <= u <= u_max}``) widened 2x about its centre
(``demand_margin``); ``"thesis"`` leaves it unbounded; demands outside are
clipped (:mod:`allocenvs.envs.wrappers`).  Each env's docstring tabulates the
bounds.

Presets (:attr:`RobotEnv.PRESETS`): ``"default"`` is the well-posed setup and
``"thesis"`` the dissertation's literal one; a :class:`Preset` sets the plant
(:attr:`Preset.plant`), the allocator options per method, the demand bounds and
termination on divergence together.  The plant's parameters follow one rule in
every env (:meth:`RobotEnv._plant_params`): the base is ``params`` if given
(it must be the plant's parameter dataclass, else a ``TypeError`` naming
``params``), else the preset's plant; each fine-grained plant keyword that is
given (not None) then replaces that field of the base
(``dataclasses.replace``).  A robot without a parameter dataclass (the arms)
reads its plant-side switches from :attr:`Preset.plant` by the same rule.

An allocator enters the action path one way: :class:`~allocenvs.envs.wrappers.AllocationWrapper`,
which ``gym.make`` applies (:mod:`allocenvs.envs.registration`); a robot takes
the allocators of its :attr:`RobotEnv.ALLOCATORS`.  Rendering is
:class:`~allocenvs.envs._render.RenderMixin`'s.

The module is one unit: what it holds is the step's one path and what that
path reads (the preset, the plant rule, the allocator slot, the faults in
force, the reset that starts it) and the ``info`` it writes; choosing an
allocator and its demand box is :mod:`allocenvs.envs.wrappers`', drawing is
:mod:`allocenvs.envs._render`'s.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal, NamedTuple, TypeVar

import numpy as np
from gymnasium import Env, spaces
from numpy.typing import ArrayLike, NDArray

from ..allocation import ALLOCATOR_ALIASES, ALLOCATORS, AllocatorLike
from ..core.checks import positive, real_array
from ._fast import actuate, all_finite32, as_command, at_limit_mask, clip_demand, finite_command
from ._render import RenderMixin
from .faults import FaultSchedule

__all__ = ["DemandBounds", "FloatArray", "Preset", "RobotEnv", "StepRecord", "attainable_box"]

FloatArray = NDArray[np.float64]
DemandBounds = Literal["attainable"] | tuple[ArrayLike, ArrayLike] | None
P = TypeVar("P")

#: the methods that share a load among agents: they fit a robot of several agents only
LOAD_SHARING_ALLOCATORS = ("sla",)


@dataclass(frozen=True)
class Preset:
    """What a preset sets: the plant, the allocators' options, the demand box, termination.

    Attributes
    ----------
    description : str
        One line for the docs.
    plant : mapping
        What the preset sets in the plant: field values of the plant's parameter
        dataclass (the base of the rule in the module docstring), or for a robot
        without one its plant-side switches (the arms' joint torque limit).
    allocator_options : mapping
        Options per allocator name, the starting point of ``allocator_kwargs``.
    demand_bounds : "attainable" or None
        The action space with an allocator: the widened attainable box, or
        unbounded (the dissertation feeds the controller's demand as it is).
    terminate_on_divergence : bool
        End the episode when the robot is lost (the thesis tables include
        diverged runs that ran to the end, so ``"thesis"`` turns it off).
    """

    description: str
    plant: Mapping[str, Any] = field(default_factory=dict)
    allocator_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    demand_bounds: Literal["attainable"] | None = "attainable"
    terminate_on_divergence: bool = True

    @classmethod
    def literal(
        cls,
        description: str,
        allocator_options: Mapping[str, Any],
        plant: Mapping[str, Any] | None = None,
    ) -> Preset:
        """A ``"thesis"`` preset: the raw demand, and diverged runs that finish (D-07)."""
        return cls(description, dict(plant or {}), allocator_options, demand_bounds=None,
                   terminate_on_divergence=False)  # fmt: skip


def attainable_box(
    B: ArrayLike, u_min: ArrayLike, u_max: ArrayLike
) -> tuple[FloatArray, FloatArray]:
    """Per-axis bounds of ``{B u : u_min <= u <= u_max}`` (interval arithmetic, exact per axis)."""
    B = np.asarray(B, dtype=np.float64)
    lo = np.asarray(u_min, dtype=np.float64)
    hi = np.asarray(u_max, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        a, b = B * lo, B * hi
    a = np.where(B == 0, 0.0, a)
    b = np.where(B == 0, 0.0, b)
    return np.minimum(a, b).sum(axis=1), np.maximum(a, b).sum(axis=1)


class StepRecord(NamedTuple):
    """What the last step (or the reset) did: the allocation keys of ``info``, unboxed."""

    nu_d: FloatArray
    u_cmd: FloatArray
    u: FloatArray
    nu: FloatArray
    vce: float
    de: float
    saturated: NDArray[np.bool_]
    status: str
    iterations: int
    reward_terms: dict[str, float]
    termination: str | None
    tracking_error: float
    B: FloatArray  # the plant's B of the step (faults included): nu = B u


class RobotEnv(RenderMixin, Env[NDArray[np.float32], NDArray[np.float32]]):
    """Base of the robot environments; see the module docstring.

    Subclasses call ``super().__init__`` first, then set ``_u_min``, ``_u_max``,
    ``_B`` (constant-``B`` robots), ``observation_space`` and call
    :meth:`_init_spaces`; they implement :meth:`_reset_task`, :meth:`_advance`,
    :meth:`_observation`, :meth:`_reward`, :meth:`_diverged`,
    :meth:`_task_info` and the render hooks.

    Parameters
    ----------
    preset : {"default", "thesis"}
        See :attr:`PRESETS`.
    control_dt : float
        Control period (one env step), s.
    physics_dt : float
        Integration step, s; must divide ``control_dt``.
    duration : float
        Episode length in simulated seconds (truncation).
    terminate_on_divergence : bool or None
        None: the preset's.
    render_mode : {"human", "rgb_array", "rgb_array_list"} or None
        ``"rgb_array"`` draws the current state on ``render()``;
        ``"rgb_array_list"`` collects one frame per ``1/render_fps`` s of
        simulated time and ``render()`` returns those since the last call (use
        it to record videos); ``"human"`` shows those frames in a window, paced
        to real time.
    """

    metadata = {  # noqa: RUF012 (Gymnasium's convention: a class attribute)
        "render_modes": ["human", "rgb_array", "rgb_array_list"],
        "render_fps": 25,
    }
    #: the presets every env offers
    PRESETS: ClassVar[dict[str, Preset]] = {}
    #: the allocator ``gym.make`` attaches when none is named
    RECOMMENDED_ALLOCATOR: ClassVar[str] = "wls"
    #: the library's allocators that fit this robot (``AllocationWrapper`` refuses the others)
    ALLOCATORS: ClassVar[tuple[str, ...]] = tuple(
        name for name in ALLOCATORS if name not in LOAD_SHARING_ALLOCATORS
    )
    #: slices of the observation vector by name (controllers read it through this)
    OBS_INDEX: ClassVar[dict[str, slice]] = {}
    #: metrics (VCE/DE maxima and means) count from this time, s
    METRIC_START: ClassVar[float] = 0.0
    #: time between the metrics' samples, s; None: every control step
    METRIC_INTERVAL: ClassVar[float | None] = None
    #: True when ``B`` changes with the state (the allocator is then updated each step)
    time_varying_effectiveness: ClassVar[bool] = False
    #: the tasks ``reset(options={"trajectory": ...})`` accepts
    TASKS: ClassVar[tuple[Any, ...]] = (1, 2, 3, "random")
    #: the keys ``reset(options=...)`` accepts; any other is a TypeError
    RESET_OPTIONS: ClassVar[tuple[str, ...]] = ("trajectory", "faults", "faults_known")

    _u_min: FloatArray
    _u_max: FloatArray
    _B: FloatArray

    def __init__(
        self,
        preset: str,
        control_dt: float,
        physics_dt: float,
        duration: float,
        terminate_on_divergence: bool | None,
        render_mode: str | None,
    ) -> None:
        if preset not in self.PRESETS:
            raise ValueError(
                f"preset must be one of {sorted(self.PRESETS)} for {type(self).__name__}, "
                f"got {preset!r}"
            )
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.preset = preset
        self.control_dt = positive("control_dt", control_dt)
        physics_dt = positive("physics_dt", physics_dt)
        n_sub = round(self.control_dt / physics_dt)
        if n_sub < 1 or abs(n_sub * physics_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise ValueError(
                f"physics_dt must divide control_dt, got control_dt={control_dt!r} and "
                f"physics_dt={physics_dt!r} (ratio {self.control_dt / physics_dt:.6g})"
            )
        self.physics_dt = self.control_dt / n_sub
        self.n_substeps = int(n_sub)
        self.duration = positive("duration", duration)
        self._n_steps = max(1, round(self.duration / self.control_dt))
        spec = self.PRESETS[preset]
        self.terminate_on_divergence = (
            spec.terminate_on_divergence
            if terminate_on_divergence is None
            else bool(terminate_on_divergence)
        )
        self.render_mode = render_mode
        self._init_render()
        self.allocator: AllocatorLike | None = None
        self._demand_lo: FloatArray | None = None
        self._demand_hi: FloatArray | None = None
        self._faults = FaultSchedule.empty()
        self._k = 0
        self._broken: tuple[NDArray[np.float32], float, bool, bool] | None = None

    @property
    def dt(self) -> float:
        """The control period, s (alias of :attr:`control_dt`)."""
        return self.control_dt

    def _plant_fields(self, **fine: Any) -> dict[str, Any]:
        """The preset's plant (:attr:`Preset.plant`), each ``fine`` keyword given (not None)
        replacing its entry: the rule of the module docstring without ``params``."""
        given = {name: value for name, value in fine.items() if value is not None}
        return {**self.PRESETS[self.preset].plant, **given}

    def _plant_params(self, params_type: type[P], params: object, **fine: Any) -> P:
        """The plant parameters by the rule of the module docstring: ``params`` if given (a
        ``params_type``), else ``params_type(**preset.plant)``; then each ``fine`` keyword
        that is given replaces its field (``dataclasses.replace``)."""
        if params is None:
            base = params_type(**self.PRESETS[self.preset].plant)
        elif isinstance(params, params_type):
            base = params
        else:
            raise TypeError(
                f"params must be a {params_type.__name__} or None, got {type(params).__name__}"
            )
        given = {name: value for name, value in fine.items() if value is not None}
        return dataclasses.replace(base, **given) if given else base  # type: ignore[type-var]

    def _init_spaces(self) -> None:
        """The raw plant's action space; call once ``_u_min``/``_u_max`` are set."""
        self._u_min.setflags(write=False)
        self._u_max.setflags(write=False)
        self._lim_lo = self._u_min.copy()
        self._lim_hi = self._u_max.copy()
        self._gain = np.ones(self._u_min.shape[0])
        self.action_space = spaces.Box(
            low=self._u_min.astype(np.float32), high=self._u_max.astype(np.float32),
            dtype=np.float32,
        )  # fmt: skip
        self._u_rest = np.clip(np.zeros(self._u_min.shape[0]), self._u_min, self._u_max)
        none = np.zeros(0)  # nothing has happened before the first reset
        self.last_step = StepRecord(none, none, none, none, 0.0, 0.0, np.zeros(0, bool), "reset",
                                    0, {}, None, math.nan, np.zeros((0, 0)))  # fmt: skip

    # ------------------------------------------------------------- allocation
    def _set_allocator(self, allocator: AllocatorLike, low: FloatArray, high: FloatArray) -> None:
        """Put ``allocator`` in the action path, the action space becoming the demand box
        ``[low, high]``; :class:`~allocenvs.envs.wrappers.AllocationWrapper` calls this."""
        self.allocator = allocator
        self._demand_lo, self._demand_hi = low, high
        self.action_space = spaces.Box(low=low.astype(np.float32), high=high.astype(np.float32),
                                       dtype=np.float32)  # fmt: skip

    def allocator_options(self, name: str) -> dict[str, Any]:
        """This env's preset options for the allocator ``name`` (a copy)."""
        opts = self.PRESETS[self.preset].allocator_options
        name = ALLOCATOR_ALIASES.get(name, name)
        return {k: (list(v) if isinstance(v, tuple | list) else v)
                for k, v in opts.get(name, {}).items()}  # fmt: skip

    # ----------------------------------------------------------- public API
    @property
    def actuator_limits(self) -> tuple[FloatArray, FloatArray]:
        """``(u_min, u_max)``, the nominal bounds the plant saturates to (copies)."""
        return self._u_min.copy(), self._u_max.copy()

    def effectiveness_matrix(self) -> FloatArray:
        """``B`` now (``nu = B u``), read-only; constant-``B`` robots keep it in ``self._B``."""
        return self._B

    @property
    def time(self) -> float:
        """Simulated time since the reset, s."""
        return self._k * self.control_dt

    @property
    def horizon_steps(self) -> int:
        """The control steps of a whole episode (``duration / control_dt``, D-06)."""
        return self._n_steps

    def diverged(self) -> bool:
        """The robot is lost now (the env's divergence criterion), whether or not that ends
        the episode (``terminate_on_divergence``)."""
        return bool(self._broken is not None or self._diverged())

    @property
    def plant_limits(self) -> tuple[FloatArray, FloatArray]:
        """``(u_min, u_max)`` the plant saturates to now: the nominal ones narrowed by faults."""
        return self._lim_lo.copy(), self._lim_hi.copy()

    def plant_effectiveness(self) -> FloatArray:
        """``B`` of the plant now, with any fault's loss of effectiveness (``nu = this @ u``)."""
        return self._true_B(self.effectiveness_matrix())

    @property
    def faults(self) -> FaultSchedule:
        """The actuator faults of this episode (see :mod:`allocenvs.envs.faults`)."""
        return self._faults

    @classmethod
    def _check_trajectory(cls, trajectory: Any) -> None:
        # exact type: True == 1 and 1.0 == 1 in Python, but neither names a task
        if type(trajectory) not in (int, str) or trajectory not in cls.TASKS:
            names = ", ".join(repr(t) if isinstance(t, str) else str(t) for t in cls.TASKS)
            raise ValueError(f"trajectory must be one of {names}; got {trajectory!r}")

    # ------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(self.RESET_OPTIONS))
        if unknown:
            raise TypeError(
                f"unknown reset options {unknown}; {type(self).__name__} takes "
                f"{list(self.RESET_OPTIONS)}"
            )
        faults = FaultSchedule.parse(
            options.get("faults"), self._u_min, self._u_max, options.get("faults_known", True)
        )
        self._k = 0
        self._broken = None
        self._reset_task(options)
        self._faults = faults
        self._apply_faults(reset=True)
        u0 = np.clip(self._u_rest, self._lim_lo, self._lim_hi)
        B0 = self._true_B(self.effectiveness_matrix())
        nu0 = B0 @ u0
        self.last_step = StepRecord(nu0, u0, u0, nu0, 0.0, 0.0,
                                    at_limit_mask(u0, self._lim_lo, self._lim_hi), "reset", 0, {},
                                    None, self._tracking_error(), B0)  # fmt: skip
        self._start_render()
        return self._observation(), self.current_info()

    def step(
        self, action: NDArray[np.float32] | FloatArray
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated = self.step_without_info(action)
        return obs, reward, terminated, truncated, self.current_info()

    def step_without_info(
        self, action: NDArray[np.float32] | FloatArray
    ) -> tuple[NDArray[np.float32], float, bool, bool]:
        """:meth:`step` without building ``info`` (the same transition, a few us cheaper).

        For long runs that read ``info`` only now and then: :meth:`current_info`
        gives it for the current step, and :attr:`last_step` the allocation's
        numbers, at any time.
        """
        # (the per-step Python is kept short, issue 17: a float32 or float64 action vector
        # of the right shape goes to the compiled helpers as it is, any other through _action)
        if self._broken is not None:  # the state blew up: repeat the terminal transition
            return self._broken
        B = self.effectiveness_matrix()  # as the command sees it (it may change over the step)
        faults = self._faults
        if faults.faults and faults.pending(self._k * self.control_dt):
            self._apply_faults()
        alloc = self.allocator
        plain = type(action) is np.ndarray and (action.dtype is _F32 or action.dtype is _F64)
        if alloc is None:
            if plain and action.shape == self._u_min.shape:
                u_cmd, finite_u = as_command(action)
                if not finite_u:
                    raise ValueError(f"action (u) must be finite, got {u_cmd}")
            else:
                u_cmd = finite_command(_action(action, self._u_min.shape[0]))
            nu_d = B @ u_cmd
            status, iterations = "raw", 0
        else:
            lo = self._demand_lo
            assert lo is not None
            demand = action if plain and action.shape == lo.shape else _action(action, B.shape[0])
            nu_d, nan = clip_demand(demand, lo, self._demand_hi)
            if nan:
                raise ValueError(f"action (nu_d) must not contain NaN, got {action}")
            if self.time_varying_effectiveness:
                alloc.update(B=self._allocator_B(B))
            res = alloc.solve(nu_d)
            u_cmd, status, iterations = res.u, res.status, res.iterations
        u, at_limit, nu, vce, de = actuate(u_cmd, self._lim_lo, self._lim_hi, self._gain, B, nu_d)
        if faults.scaled:
            self._advance(u * self._gain)
            B = B * self._gain  # the plant's B: nu = B u
        else:
            self._advance(u)
        self._k += 1
        obs = self._observation()
        reward, terms = self._reward()
        finite = all_finite32(obs)
        lost = self.terminate_on_divergence and self._diverged()
        terminated = (not finite) or lost or self._task_done()
        truncated = (not terminated) and self._k >= self._n_steps
        ending = None if finite and not lost else ("diverged" if finite else "non-finite state")
        # StepRecord(...) without its Python-level __new__ (the same tuple, a third the time)
        record = (nu_d, u_cmd, u, nu, vce, de, at_limit, status, iterations, terms, ending,
                  self._tracking_error(), B)  # fmt: skip
        self.last_step = _new_tuple(StepRecord, record)
        if not finite:
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            self._broken = (obs, 0.0, True, False)
            return self._broken
        if self.render_mode is not None:
            self._maybe_capture()
        return obs, float(reward), bool(terminated), bool(truncated)

    def current_info(self) -> dict[str, Any]:
        """``info`` of the current step (or of the reset), the one writer (module docstring)."""
        nu_d, u_cmd, u, nu, vce, de, saturated, status, iterations, terms, ending, _, _ = (
            self.last_step
        )
        info = self._task_info()
        info["nu_d"] = nu_d
        info["u_cmd"] = u_cmd
        info["u"] = u
        info["nu"] = nu
        info["vce"] = vce
        info["de"] = de
        info["saturated"] = saturated
        info["alloc_status"] = status
        info["alloc_iterations"] = iterations
        info["reward_terms"] = terms
        t = self._k * self.control_dt  # self.time
        info["time"] = t
        if ending is not None:
            info["termination"] = ending
        if self._faults.faults:
            info["faults"] = self._faults.active(t)
        return info

    # ---------------------------------------------------------------- faults
    def _true_B(self, B: FloatArray) -> FloatArray:
        return B * self._gain if self._faults.scaled else B

    def _allocator_B(self, B: FloatArray) -> FloatArray:
        """``B`` as the allocator is told it: with the known effectiveness losses."""
        return B * self._faults.known_gain if self._faults.known_scaled else B

    def _apply_faults(self, reset: bool = False) -> None:
        """Bring the plant (and, if known, the allocator) to the faults active now.

        With ``reset`` (the episode's start) the allocator is first brought back to
        the nominal ``B`` and limits, so that a fault of the last episode (or a
        user's ``update``) does not outlive it, and ``reset()``; the faults active
        at ``t = 0``, if known, then reach it by an ``update``, as any later fault
        does.  An ``update`` to the data the allocator already holds is skipped (the
        nominal ones after a nominal episode; no fault at ``t = 0``): every
        allocator's state after ``reset()`` is a function of its data and options,
        so such an ``update`` changes nothing, and it costs as much as a few steps
        (factorisations, an SVD, a solver's set-up).
        """
        f = self._faults
        lo, hi, gain = f.apply(self.time, self._u_min, self._u_max)
        self._lim_lo, self._lim_hi, self._gain = lo, hi, gain
        alloc = self.allocator
        if alloc is None:
            return

        def _holds(B: FloatArray, u_min: FloatArray, u_max: FloatArray) -> bool:
            return bool(np.array_equal(alloc.B, B) and np.array_equal(alloc.u_min, u_min)
                        and np.array_equal(alloc.u_max, u_max))  # fmt: skip

        B = self.effectiveness_matrix()
        if reset:
            if not _holds(B, self._u_min, self._u_max):
                alloc.update(B=B, u_min=self._u_min, u_max=self._u_max)
            alloc.reset()
        if f.known:
            B = self._allocator_B(B)
            if not (reset and _holds(B, lo, hi)):
                alloc.update(B=B, u_min=lo, u_max=hi)

    # ------------------------------------------------------------- rendering
    def _render_ranges(
        self,
    ) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
        """The renderer's ranges: the actuators' and the attainable virtual control's."""
        lo, hi = attainable_box(self.effectiveness_matrix(), self._u_min, self._u_max)
        return (self._u_min, self._u_max), (lo, hi)

    # ------------------------------------------------------- for subclasses
    def _reset_task(self, options: dict[str, Any]) -> None:
        raise NotImplementedError

    def _advance(self, u: FloatArray) -> None:
        raise NotImplementedError

    def _observation(self) -> NDArray[np.float32]:
        raise NotImplementedError

    def _reward(self) -> tuple[float, dict[str, float]]:
        raise NotImplementedError

    def _diverged(self) -> bool:
        raise NotImplementedError

    def _tracking_error(self) -> float:
        raise NotImplementedError

    def _task_done(self) -> bool:
        return False

    def _task_info(self) -> dict[str, Any]:
        raise NotImplementedError


_F32, _F64 = np.dtype(np.float32), np.dtype(np.float64)
_new_tuple = tuple.__new__


def _action(action: Any, n: int) -> FloatArray:
    """The action as a float64 vector of ``n`` real numbers, or an error naming it."""
    if isinstance(action, np.ndarray) and action.dtype.kind in "iuf":
        arr = action.astype(np.float64)
    else:
        arr = real_array("action", action)
    if arr.shape != (n,):
        raise ValueError(f"action has shape {arr.shape}, expected ({n},)")
    return arr
