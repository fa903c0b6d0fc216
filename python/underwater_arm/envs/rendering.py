"""Matplotlib rendering of the arm (solid) and of its reference pose (dashed).

``rgb_array`` draws on an off-screen Agg canvas: no display needed. ``human`` opens a pyplot
window when the process has an interactive backend and a display; without one it draws
off-screen (silently: headless runs and ``check_env`` must not fail or warn).
"""

from __future__ import annotations

import os
import sys
import time
from typing import Any

import numpy as np

from .. import errors


def _has_display() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


class ArmRenderer:
    """Draws joint-frame origins (``ArmModel.frame_positions``) as a 3-D polyline."""

    def __init__(self, model: Any, mode: str, width: int, height: int, fps: float = 25.0) -> None:
        self.model = model
        self.mode = mode
        self.fps = fps
        self._last_frame: float | None = None
        dpi = 100
        self._window = False
        if mode == "human" and _has_display():
            import matplotlib.pyplot as plt

            backend = plt.get_backend().lower()
            if "agg" not in backend or "tkagg" in backend or "qtagg" in backend or "gtk" in backend:
                plt.ion()
                self.fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi)
                self._window = True
        if not self._window:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
            FigureCanvasAgg(self.fig)
        self.size = (width, height)
        # Every label must stay inside the frame at any size: fonts scale with the frame (10 pt
        # at 480 px), the 3-D box is shrunk a little inside a full-figure axes (the z label sits
        # right of the box), and the time and legend live on the figure, not the axes.
        fs = float(np.clip(10.0 * min(width, height) / 480.0, 4.0, 14.0))
        ax = self.fig.add_subplot(projection="3d")
        self.fig.subplots_adjust(left=0.0, right=0.95, bottom=0.05, top=0.96)
        ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.82)
        reach = float(np.max(np.linalg.norm(np.diff(model.frame_positions(np.zeros(model.dof)), axis=0), axis=1).sum()))
        reach = max(reach, 0.1) * 1.05
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach)
        ax.set_zlim(-reach, reach)
        pad = fs * 0.2
        ax.set_xlabel("x (m)", fontsize=fs, labelpad=pad)
        ax.set_ylabel("y (m)", fontsize=fs, labelpad=pad)
        ax.set_zlabel("z (m)", fontsize=fs, labelpad=pad)
        ax.tick_params(labelsize=0.85 * fs, pad=0)
        (self._ref,) = ax.plot([], [], [], "--", color="tab:orange", lw=2, label="reference")
        (self._arm,) = ax.plot([], [], [], "-o", color="tab:blue", lw=4, ms=5, label="arm")
        self.fig.legend(loc="upper left", fontsize=0.9 * fs, frameon=False)
        self._title = self.fig.suptitle("", x=0.98, y=0.98, ha="right", va="top", fontsize=fs)
        self.ax = ax

    def draw(self, q: np.ndarray, q_ref: np.ndarray, time: float) -> np.ndarray | None:
        """Draw the pose ``q`` and the reference ``q_ref`` (rad) at ``time`` (s). Returns an
        (height, width, 3) uint8 frame in rgb_array mode, None in human mode."""
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(q_ref))):
            raise errors.NonFiniteError("render: the pose holds NaN or inf")
        p = self.model.frame_positions(np.asarray(q, dtype=np.float64))
        r = self.model.frame_positions(np.asarray(q_ref, dtype=np.float64))
        self._arm.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
        self._ref.set_data_3d(r[:, 0], r[:, 1], r[:, 2])
        self._title.set_text(f"t = {time:.3f} s")
        if self._window:
            import matplotlib.pyplot as plt

            self.fig.canvas.draw_idle()
            # pace to real time: one frame per 1/fps s, minus the time spent drawing
            now = time.perf_counter()
            wait = 1.0 / self.fps - (now - self._last_frame) if self._last_frame is not None else 1.0 / self.fps
            plt.pause(max(1e-3, wait))
            self._last_frame = time.perf_counter()
            return None
        self.fig.canvas.draw()
        frame = np.asarray(self.fig.canvas.buffer_rgba())[..., :3]
        frame = np.ascontiguousarray(frame)
        if self.mode == "human":
            return None
        return frame

    def close(self) -> None:
        if self._window:
            import matplotlib.pyplot as plt

            plt.close(self.fig)
