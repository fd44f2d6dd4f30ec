"""The matplotlib renderer shared by the environments: the robot beside its allocation.

Three panels: the scene (top or side view: the reference path, the travelled
trail, the vehicle, the current reference point), the actuators (each command
as a bar on its own range ``[u_min, u_max]``, red at a limit) and the virtual
control (demanded ``nu_d`` as an outline against achieved ``nu = B u`` as a bar,
per axis, in units of the attainable range, whose edges are the dashed lines).

The figure and its artists are made once and the static part (axes, ticks,
reference path, legends) is drawn once and kept as a background; a frame
restores that background, moves the animated artists
(``set_data``/``set_xy``/``set_width``) and draws only them (blitting): a few
milliseconds instead of a fresh figure.  ``rgb_array`` modes draw off-screen on
the Agg canvas; ``human`` shows a window (where the backend has one) and waits
so that frames come at real-time pace.

:class:`RenderMixin` is the environments' side: ``render()``, the frame clock
(one frame per ``1/render_fps`` s of simulated time), the travelled trail and
the renderer's lifetime (one per task, closed by ``close()`` and by the next
reset).  The env supplies the scene and each frame through its hooks.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ._base import StepRecord

FloatArray = NDArray[np.float64]

_SAT = "tab:red"
_OK = "tab:blue"
_SHOW = 2.5  # virtual-control panel: shown range, in attainable half-ranges


class Renderer:
    """Draws frames of one task; see the module docstring."""

    def __init__(
        self,
        mode: str,
        scene: dict[str, Any],
        actuators: tuple[NDArray[np.float64], NDArray[np.float64]],
        virtual: tuple[NDArray[np.float64], NDArray[np.float64]],
        fps: float,
    ) -> None:
        from matplotlib.figure import Figure

        self.mode = mode
        self.scene = scene
        self.fps = fps
        if mode == "human":
            import matplotlib.pyplot as plt

            self.plt: Any = plt
            self.fig = plt.figure(figsize=(8, 4.5), dpi=80)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            self.plt = None
            self.fig = Figure(figsize=(8, 4.5), dpi=80)
            FigureCanvasAgg(self.fig)
        self._wall_next: float | None = None
        gs = self.fig.add_gridspec(2, 2, width_ratios=(1.15, 1.0), left=0.07, right=0.98,
                                   top=0.92, bottom=0.1, wspace=0.3, hspace=0.55)  # fmt: skip
        self._scene_axes(self.fig.add_subplot(gs[:, 0]))
        self._actuator_axes(self.fig.add_subplot(gs[0, 1]), *actuators)
        self._virtual_axes(self.fig.add_subplot(gs[1, 1]), *virtual)
        self._animated = [self._trail, self._links, self._body, self._ref, self._text,
                          *self._bars_u, *self._bars_nu, *self._bars_nud]  # fmt: skip
        self._background: Any = None

    # ------------------------------------------------------------ the panels
    def _scene_axes(self, ax: Any) -> None:
        s = self.scene
        ax.set_xlim(*s["xlim"])
        ax.set_ylim(*s["ylim"])
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(s.get("title", ""), fontsize=9)
        ax.set_xlabel(s.get("xlabel", "x (m)"), fontsize=8)
        ax.set_ylabel(s.get("ylabel", "y (m)"), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        path = s.get("path")
        if path is not None and len(path):
            ax.plot(path[:, 0], path[:, 1], "--", color="tab:gray", lw=1, label="reference")
        points = s.get("points")
        if points is not None and len(points):
            ax.plot(points[:, 0], points[:, 1], "o", color="tab:gray", ms=3)
        (self._trail,) = ax.plot([], [], "-", color=_OK, lw=1.3, label="travelled", animated=True)
        (self._links,) = ax.plot([], [], "-", color="0.25", lw=2.0, animated=True)
        self._body = ax.fill([0.0], [0.0], color="tab:orange", alpha=0.9, animated=True)[0]
        (self._ref,) = ax.plot([], [], "x", color=_SAT, ms=8, mew=2, label="target",
                               animated=True)  # fmt: skip
        self._text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=7,
                             animated=True)  # fmt: skip
        ax.legend(loc="lower right", fontsize=6)
        self._scene_ax = ax

    def _actuator_axes(self, ax: Any, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        m = lo.shape[0]
        self._lo, self._span = lo, np.where(hi > lo, hi - lo, 1.0)
        self._zero = np.clip((np.clip(0.0, lo, hi) - lo) / self._span, 0.0, 1.0)
        rows = np.arange(m)
        self._bars_u = ax.barh(rows, np.zeros(m), left=self._zero, height=0.6, color=_OK,
                               animated=True)  # fmt: skip
        ax.vlines([0.0, 1.0], -0.5, m - 0.5, colors="k", lw=1)
        ax.set_xlim(-0.05, 1.05)
        ax.set_ylim(m - 0.5, -0.5)
        ax.set_yticks(rows, [f"u{j + 1}" for j in rows] if m <= 12 else [""] * m, fontsize=6)
        ax.set_xticks([0, 1], ["u_min", "u_max"], fontsize=7)
        ax.set_title("actuators (command within its limits)", fontsize=8)

    def _virtual_axes(self, ax: Any, lo: NDArray[np.float64], hi: NDArray[np.float64]) -> None:
        n = lo.shape[0]
        self._half = np.where(hi > lo, 0.5 * (hi - lo), 1.0)
        self._mid = 0.5 * (lo + hi)
        cols = np.arange(n)
        self._bars_nu = ax.bar(cols, np.zeros(n), width=0.6, color=_OK, label="achieved B u",
                               animated=True)  # fmt: skip
        self._bars_nud = ax.bar(cols, np.zeros(n), width=0.8, fill=False, edgecolor="k",
                                lw=1.2, label="demanded nu_d", animated=True)  # fmt: skip
        ax.hlines([-1.0, 1.0], -0.5, n - 0.5, colors="k", lw=0.8, linestyles="--")
        ax.set_ylim(-_SHOW, _SHOW)
        ax.set_xlim(-0.5, n - 0.5)
        names = self.scene.get("virtual_names") or [f"nu{i + 1}" for i in cols]
        ax.set_xticks(cols, names, fontsize=6)
        ax.tick_params(axis="y", labelsize=7)
        ax.set_title("virtual control (attainable range = dashed)", fontsize=8)
        ax.legend(loc="upper right", fontsize=6, ncol=2)

    # ----------------------------------------------------------------- frame
    def draw(self, frame: dict[str, Any], wait: float = 0.0) -> NDArray[np.uint8] | None:
        """Move the artists to ``frame`` and draw; ``wait``: the frame period (human mode)."""
        trail = frame.get("trail")
        if trail is not None and len(trail) > 1:
            self._trail.set_data(trail[:, 0], trail[:, 1])
        links = frame.get("links")
        if links is not None:
            self._links.set_data(links[:, 0], links[:, 1])
        body = frame.get("body")
        if body is not None:
            self._body.set_xy(body)
        ref = frame.get("reference")
        if ref is not None:
            self._ref.set_data([ref[0]], [ref[1]])
        self._text.set_text(frame.get("text", ""))
        u = frame["u"]
        x = np.clip((u - self._lo) / self._span, 0.0, 1.0)
        for j, bar in enumerate(self._bars_u):
            bar.set_x(min(self._zero[j], x[j]))
            bar.set_width(abs(x[j] - self._zero[j]) or 0.01)
            bar.set_color(_SAT if x[j] <= 1e-6 or x[j] >= 1 - 1e-6 else _OK)
        nu = np.clip((frame["nu"] - self._mid) / self._half, -_SHOW, _SHOW)
        nu_d = np.clip((frame["nu_d"] - self._mid) / self._half, -_SHOW, _SHOW)
        for i, (b1, b2) in enumerate(zip(self._bars_nu, self._bars_nud, strict=True)):
            b1.set_height(nu[i])
            b2.set_height(nu_d[i])
        canvas = self.fig.canvas
        if self._background is None:  # the static part, once
            canvas.draw()
            self._background = canvas.copy_from_bbox(self.fig.bbox)  # type: ignore[attr-defined]
        canvas.restore_region(self._background)  # type: ignore[attr-defined]
        for artist in self._animated:
            self.fig.draw_artist(artist)
        if self.plt is not None:
            canvas.blit(self.fig.bbox)
            now = time.perf_counter()
            if self._wall_next is None:
                self._wall_next = now
            self._wall_next += wait
            self.plt.pause(max(1e-3, self._wall_next - now))
            return None
        buf = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return np.ascontiguousarray(buf[:, :, :3])

    def close(self) -> None:
        if self.plt is not None:
            self.plt.close(self.fig)


class RenderMixin:
    """Rendering of a :class:`~allocenvs.envs._base.RobotEnv`; see the module docstring.

    The env calls :meth:`_init_render` in its constructor, :meth:`_start_render` at
    each reset and :meth:`_maybe_capture` after each step (when ``render_mode`` is
    set), and implements :meth:`_render_scene`, :meth:`_render_frame` and
    :meth:`_render_ranges`.
    """

    render_mode: str | None
    metadata: dict[str, Any]
    last_step: StepRecord

    @property
    def time(self) -> float:
        raise NotImplementedError

    def _init_render(self) -> None:
        self._renderer: Renderer | None = None
        self._frames: list[NDArray[np.uint8]] = []
        self._next_frame = 0.0
        self._trail: list[FloatArray] = []

    def render(self) -> Any:
        if self.render_mode is None:
            return None
        if self.render_mode == "rgb_array_list":
            frames, self._frames = self._frames, []
            return frames
        if self.render_mode == "rgb_array":
            return self._renderer_now().draw(self._render_state(), wait=0.0)
        return None  # human: frames are shown as the simulation reaches them

    def _renderer_now(self) -> Renderer:
        if self._renderer is None:
            actuators, virtual = self._render_ranges()
            self._renderer = Renderer(
                self.render_mode or "rgb_array",
                self._render_scene(),
                actuators=actuators,
                virtual=virtual,
                fps=float(self.metadata["render_fps"]),
            )
        return self._renderer

    def _start_render(self) -> None:
        self._frames = []
        self._next_frame = 0.0
        if self._renderer is not None:  # the scene (path, limits) belongs to the old task
            self._renderer.close()
            self._renderer = None
        self._trail = []
        if self.render_mode is not None:
            self._maybe_capture()

    def _maybe_capture(self) -> None:
        """At each frame instant (every ``1/render_fps`` s of simulation) extend the trail,
        and draw a frame in the modes that collect or show them."""
        t = self.time
        if t + 1e-9 < self._next_frame:
            return
        period = 1.0 / float(self.metadata["render_fps"])
        self._next_frame += period * (1 + math.floor((t - self._next_frame) / period + 1e-9))
        self._trail.append(np.asarray(self._render_frame()["position"], dtype=np.float64))
        if self.render_mode == "rgb_array":
            return  # drawn on demand, by render()
        frame = self._renderer_now().draw(self._render_state(), wait=period)
        if frame is not None:
            self._frames.append(frame)

    def _render_state(self) -> dict[str, Any]:
        r = self.last_step
        frame = self._render_frame()
        frame.update(u=r.u, nu_d=r.nu_d, nu=r.nu, trail=np.array(self._trail))
        return frame

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------- for the env
    def _render_scene(self) -> dict[str, Any]:
        """The static part: ``xlim``, ``ylim``, ``title``, ``path``, ``virtual_names``, ..."""
        raise NotImplementedError

    def _render_frame(self) -> dict[str, Any]:
        """The moving part now: ``position``, ``body``, ``reference``, ``text``, ..."""
        raise NotImplementedError

    def _render_ranges(
        self,
    ) -> tuple[tuple[FloatArray, FloatArray], tuple[FloatArray, FloatArray]]:
        """``((u_min, u_max), (nu_lo, nu_hi))``: the actuator and virtual-control panels' ranges."""
        raise NotImplementedError
