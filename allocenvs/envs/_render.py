"""A small matplotlib top-view renderer shared by the environments.

An env describes the scene once (``_render_setup``: limits, title, static
reference path) and each frame (``_render_frame``: the vehicle outline, the
travelled trail, the current reference point, a text line).  ``rgb_array``
draws off-screen with the Agg canvas; ``human`` shows a window when the
backend has one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


class Renderer:
    def __init__(self, mode: str, setup: dict[str, Any]) -> None:
        import matplotlib

        if mode == "rgb_array":
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(5, 5), dpi=80)
            FigureCanvasAgg(self.fig)
            self.plt = None
        else:
            import matplotlib.pyplot as plt

            if matplotlib.get_backend().lower() == "agg":
                # no display: still draw, so "human" mode works headless
                pass
            self.plt = plt
            self.fig = plt.figure(figsize=(5, 5), dpi=80)
        self.mode = mode
        self.ax = self.fig.add_subplot(1, 1, 1)
        self.setup = setup

    def draw(self, frame: dict[str, Any]) -> NDArray[np.uint8] | None:
        ax = self.ax
        ax.clear()
        s = self.setup
        ax.set_xlim(*s["xlim"])
        ax.set_ylim(*s["ylim"])
        ax.set_aspect("equal")
        ax.set_title(s.get("title", ""))
        ax.set_xlabel(s.get("xlabel", "x (m)"))
        ax.set_ylabel(s.get("ylabel", "y (m)"))
        ax.grid(True, alpha=0.3)
        path = s.get("path")
        if path is not None and len(path):
            ax.plot(path[:, 0], path[:, 1], "--", color="tab:gray", lw=1, label="reference")
        points = s.get("points")
        if points is not None and len(points):
            ax.plot(points[:, 0], points[:, 1], "o", color="tab:gray", ms=4)
        trail = frame.get("trail")
        if trail is not None and len(trail) > 1:
            ax.plot(trail[:, 0], trail[:, 1], "-", color="tab:blue", lw=1.5, label="travelled")
        body = frame.get("body")
        if body is not None:
            ax.fill(body[:, 0], body[:, 1], color="tab:orange", alpha=0.9)
        ref = frame.get("reference")
        if ref is not None:
            ax.plot([ref[0]], [ref[1]], "x", color="tab:red", ms=8, mew=2, label="target")
        if frame.get("text"):
            ax.text(0.02, 0.98, frame["text"], transform=ax.transAxes, va="top", fontsize=8)
        ax.legend(loc="lower right", fontsize=7)
        self.fig.canvas.draw()
        if self.mode == "rgb_array":
            buf = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
            return np.ascontiguousarray(buf[:, :, :3])
        if self.plt is not None:
            self.plt.pause(1e-3)
        return None

    def close(self) -> None:
        if self.plt is not None:
            self.plt.close(self.fig)
