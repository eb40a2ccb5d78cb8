"""Frame timing of the game window: the frame's elapsed time, the HUD's rate and --stats."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

#: Longest frame the simulation is advanced by, seconds: after a stall (a breakpoint, a
#: dragged window) the game resumes instead of fast-forwarding.
MAX_FRAME_S = 0.25
#: Frames the HUD's rate is averaged over.
HUD_FRAMES = 120


class FrameTimer:
    """Times rendered frames with an injected clock.

    Parameters
    ----------
    clock : callable
        Wall clock, seconds; read once now and once per frame.
    keep_all : bool
        Keep every frame's duration for :meth:`summary` (``--stats``).
    """

    def __init__(self, clock: Callable[[], float], keep_all: bool = False) -> None:
        self.clock = clock
        self.keep_all = keep_all
        self.frames = 0
        self.recent: deque[float] = deque(maxlen=HUD_FRAMES)
        self.durations: list[float] = []
        self.sim_times: list[float] = []
        self._last = clock()

    def start_frame(self, sim_time: float) -> float:
        """Begin a frame; return the time since the last one, seconds, at most
        :data:`MAX_FRAME_S`. ``sim_time`` (seconds) is when the last frame ended in the
        simulation, kept with the last frame's duration."""
        now = self.clock()
        elapsed = now - self._last
        self._last = now
        frame_dt = min(elapsed, MAX_FRAME_S)
        self.recent.append(frame_dt)
        # the first frame's duration is the time since the timer started, not a frame
        if self.keep_all and self.frames > 0:
            self.durations.append(elapsed)
            self.sim_times.append(sim_time)
        return frame_dt

    def end_frame(self) -> None:
        """Count a rendered frame."""
        self.frames += 1

    def hud_line(self) -> str:
        """Frame rate and frame time over the last :data:`HUD_FRAMES` frames."""
        ft = np.array(self.recent) if self.recent else np.array([1 / 60])
        fps = 1.0 / max(float(np.mean(ft)), 1e-6)
        return (f"{fps:5.1f} fps  {np.mean(ft) * 1e3:5.1f} ms/frame  "
                f"(p99 {np.percentile(ft, 99) * 1e3:.1f} ms)")

    def summary(self, sim_seconds: float) -> dict:
        """The ``--stats`` report: frame count, mean rate, p50/p99/max frame time (ms), when
        the longest frame ended in simulation seconds, and the simulated seconds."""
        ft = np.array(self.durations) if self.durations else np.zeros(1)
        return {
            "frames": len(self.durations),
            "seconds": float(ft.sum()),
            "fps_mean": float(len(ft) / max(ft.sum(), 1e-9)),
            "frame_ms_p50": float(np.percentile(ft, 50) * 1e3),
            "frame_ms_p99": float(np.percentile(ft, 99) * 1e3),
            "frame_ms_max": float(ft.max() * 1e3),
            "frame_max_at_s": (round(float(self.sim_times[int(ft.argmax())]), 3)
                               if self.sim_times else 0.0),
            "sim_seconds": round(sim_seconds, 6),
        }
