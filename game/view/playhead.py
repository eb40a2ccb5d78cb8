"""mgview's playhead: the timeline position, play and pause, looping and speed."""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Playback speeds that [ and ] step through.
SPEEDS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)


@dataclass
class Playhead:
    """Where the timeline is and how it moves.

    Attributes
    ----------
    num_frames : int
    fps : float
    position : float
        Timeline frames, continuous while playing; the frame shown is its floor.
    playing, loop : bool
    speed_index : int
        Index into :data:`SPEEDS`.

    Notes
    -----
    Looping plays frame F - 1 for one frame period like any other and then frame 0, so a
    loop lasts F / fps seconds. Without looping, playback stops on the last frame.
    """

    num_frames: int
    fps: float
    position: float = 0.0
    playing: bool = True
    loop: bool = True
    speed_index: int = SPEEDS.index(1.0)

    @property
    def frame(self) -> int:
        """The frame shown."""
        return int(min(max(math.floor(self.position + 1e-9), 0), self.num_frames - 1))

    @property
    def time(self) -> float:
        """Seconds of the frame shown (frame / fps)."""
        return self.frame / self.fps

    @property
    def speed(self) -> float:
        """Playback speed factor."""
        return SPEEDS[self.speed_index]

    def advance(self, dt: float) -> None:
        """Move on by ``dt`` wall seconds when playing."""
        if not self.playing:
            return
        self.position += dt * self.fps * self.speed
        last = self.num_frames - 1
        if self.loop:
            self.position %= self.num_frames
        elif self.position >= last:
            self.position = float(last)
            self.playing = False

    def seek(self, frame: float) -> None:
        """Jump to ``frame`` (clamped)."""
        self.position = float(min(max(frame, 0), self.num_frames - 1))

    def step(self, frames: int) -> None:
        """Pause and move by whole frames (clamped)."""
        self.playing = False
        self.seek(self.frame + frames)

    def toggle(self) -> None:
        """Play or pause; playing from the last frame without looping starts over."""
        if not self.playing and not self.loop and self.frame >= self.num_frames - 1:
            self.position = 0.0
        self.playing = not self.playing

    def rewind(self) -> None:
        """Stop at frame 0."""
        self.playing = False
        self.position = 0.0

    def faster(self, steps: int) -> None:
        """Move the speed ``steps`` places through :data:`SPEEDS` (clamped)."""
        self.speed_index = int(min(max(self.speed_index + steps, 0), len(SPEEDS) - 1))
