"""Real-time videos of episodes.

Gymnasium's ``RecordVideo`` captures one frame per ``env.step`` and writes the video at
``metadata["render_fps"]``, which for this env is its control rate (1000 steps per second by
default). A 10 s episode then becomes 10 000 frames at 1000 fps, which players cannot show.
:class:`RecordVideo` here keeps one frame per ``1/fps`` seconds of simulated time (every k-th
step) and writes the video at that rate, so an episode plays in real time at a normal frame
rate (25 fps by default).
"""

from __future__ import annotations

from typing import Any

from gymnasium.wrappers import RecordVideo as _GymRecordVideo

from .. import errors

#: Default frame rate of recorded videos and of ``render_mode="human"`` (frames per second of
#: simulated time).
VIDEO_FPS = 25.0


def frame_stride(control_period: float, fps: float = VIDEO_FPS) -> int:
    """Steps per frame so that frames are about ``1/fps`` s of simulated time apart (≥ 1)."""
    if not (isinstance(fps, (int, float)) and not isinstance(fps, bool) and 0 < fps < 1e6):
        raise errors.InvalidParameterError(f"fps = {fps!r}: expected a frame rate > 0 (frames per second)")
    return max(1, int(round(1.0 / (float(fps) * float(control_period)))))


class RecordVideo(_GymRecordVideo):
    """``gymnasium.wrappers.RecordVideo`` that plays in real time: it records the reset frame
    and then one frame every ``k = round(1 / (fps · control_period))`` steps, and writes the
    video at ``1 / (k · control_period)`` fps (25 fps at the default 1 kHz control rate, k = 40).
    Other keyword arguments are RecordVideo's (``episode_trigger``, ``video_length`` in frames,
    ``name_prefix``, ...). Needs ``moviepy``.

    >>> env = RecordVideo(gym.make("UnderwaterArm-v0", render_mode="rgb_array"), "videos")  # doctest: +SKIP
    """

    def __init__(self, env: Any, video_folder: str, *, fps: float = VIDEO_FPS, **kwargs: Any) -> None:
        if "fps" in kwargs:
            raise TypeError("pass fps as the keyword argument of underwater_arm.envs.RecordVideo")
        period = getattr(env.unwrapped, "control_period", None)
        if period is None:
            period = 1.0 / float(env.metadata.get("render_fps", 30))
        self.frame_stride = frame_stride(float(period), fps)
        self._step_in_episode = 0
        super().__init__(env, video_folder, fps=1.0 / (self.frame_stride * float(period)), **kwargs)

    def reset(self, **kwargs: Any):
        self._step_in_episode = 0
        return super().reset(**kwargs)

    def step(self, action: Any):
        self._step_in_episode += 1
        return super().step(action)

    def _capture_frame(self) -> None:
        if self._step_in_episode % self.frame_stride == 0:
            super()._capture_frame()
