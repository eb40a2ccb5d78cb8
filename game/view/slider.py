"""mgview's time slider: layout, pixel ↔ frame mapping, hit testing and the shapes to draw.

Everything here is plain geometry (no OpenGL, no pygame), so it is unit-tested without a
window. :meth:`Slider.rects` lists coloured rectangles; :func:`draw` hands them to
:meth:`game.render.hud.Hud.draw_rects`, the only GL call.

Pixels
------
Like :mod:`game.render.camera`: continuous coordinates, origin at the top-left corner, y down; the
integer pixel (i, j) covers [i, i + 1) x [j, j + 1). Mouse events report integer pixels, so
:meth:`Slider.press` and :meth:`Slider.drag` read a mouse at (i, j) as the point
(i + 0.5, j + 0.5).

Mapping
-------
Frame 0 sits at the left end ``x0`` of the track and the last frame F - 1 at its right end
``x1``: frame f is at ``x0 + (x1 - x0) * f / (F - 1)``. A point picks the nearest frame,
clamped to 0 … F - 1, so a press left of the track picks frame 0 and a drag past its right
end holds the last frame. For example, with F = 11 frames on a track from x = 100 to x = 200,
frame 3 is at x = 130, and the mouse pixel 134 (centre 134.5) picks round(3.45) = 3.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: An axis-aligned rectangle (x0, y0, x1, y1) in pixels, origin top-left.
Rect = tuple[float, float, float, float]
#: An sRGB colour with alpha, components in [0, 1].
RGBA = tuple[float, float, float, float]


@dataclass(frozen=True)
class SliderStyle:
    """Size and colours of the slider, built once.

    Attributes
    ----------
    margin : float
        Distance of the track's ends from the window's left and right edges, pixels.
    bottom : float
        Distance of the track's centre line above the window's bottom edge, pixels.
    hit_height : float
        Height of the band that takes presses, centred on the track, pixels. Much taller
        than the track so the slider is easy to grab.
    track_height, tick_height, handle_width, handle_height, tick_width : float
        Pixels.
    background, track, played, tick, mark, highlight, span, handle, outline : RGBA
        Panel behind the slider, the track, the part already played, node ticks (below the
        track), marks (above it, e.g. transitions), the highlighted mark, shaded frame spans
        (e.g. a blend window), and the playhead handle with its outline.
    """

    margin: float = 28.0
    bottom: float = 26.0
    hit_height: float = 32.0
    track_height: float = 6.0
    tick_height: float = 7.0
    tick_width: float = 2.0
    handle_width: float = 7.0
    handle_height: float = 24.0
    background: RGBA = (0.07, 0.09, 0.13, 0.62)
    track: RGBA = (0.55, 0.58, 0.63, 0.95)
    played: RGBA = (0.95, 0.62, 0.30, 0.95)
    tick: RGBA = (0.70, 0.86, 1.00, 0.95)
    mark: RGBA = (0.92, 0.36, 0.76, 0.90)
    highlight: RGBA = (1.00, 0.85, 0.30, 1.00)
    span: RGBA = (0.92, 0.30, 0.72, 0.55)
    handle: RGBA = (1.00, 1.00, 1.00, 1.00)
    outline: RGBA = (0.05, 0.06, 0.08, 0.90)


def tick_runs(xs: np.ndarray, width: float) -> np.ndarray:
    """Merge ticks at x positions into runs, so dense ticks cost one rectangle per run.

    Each tick covers ``width`` pixels centred on its rounded x; ticks whose pixels touch or
    overlap join one run.

    Parameters
    ----------
    xs : (T,) float
        Tick centres, pixels, in any order.
    width : float
        Tick width, pixels (> 0).

    Returns
    -------
    (K, 2) float64
        ``[start, stop)`` pixel ranges, sorted, K <= T.

    Examples
    --------
    >>> tick_runs(np.array([10.2, 11.0, 30.0]), 2.0).tolist()
    [[9.0, 12.0], [29.0, 31.0]]
    """
    if not width > 0:
        raise ValueError(f"tick width must be > 0, got {width}")
    xs = np.unique(np.round(np.asarray(xs, dtype=np.float64)))
    if xs.size == 0:
        return np.zeros((0, 2))
    starts = xs - width / 2.0
    stops = xs + width / 2.0
    # a new run starts where a tick begins after the previous tick ends
    new = np.concatenate([[True], starts[1:] > stops[:-1]])
    first = np.flatnonzero(new)
    last = np.concatenate([first[1:] - 1, [xs.size - 1]])
    return np.stack([starts[first], stops[last]], axis=1)


@dataclass
class Slider:
    """A horizontal time slider along the bottom of the window.

    Parameters
    ----------
    num_frames : int
        F, frames on the timeline (>= 1).
    ticks : (T,) int
        Frames marked below the track (e.g. the motion graph's nodes).
    marks : (M,) int
        Frames marked above the track (e.g. where transitions leave).
    highlight : int or None
        A frame whose mark is drawn bright and tall (e.g. the selected transition).
    spans : sequence of (first, last)
        Inclusive frame ranges shaded on the track (e.g. a blend window).
    size : (int, int)
        Window size (width, height), pixels; change it with :meth:`resize`.
    style : SliderStyle

    Attributes
    ----------
    dragging : bool
        True between a press on the slider and the release: the drag is captured, so moving
        off the slider keeps scrubbing (clamped to the ends).
    """

    num_frames: int
    ticks: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    marks: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    highlight: int | None = None
    spans: Sequence[tuple[int, int]] = ()
    size: tuple[int, int] = (1280, 720)
    style: SliderStyle = field(default_factory=SliderStyle)
    dragging: bool = False

    def __post_init__(self) -> None:
        if int(self.num_frames) < 1:
            raise ValueError(f"a slider needs at least 1 frame, got {self.num_frames}")
        self.num_frames = int(self.num_frames)
        self.ticks = np.asarray(self.ticks, dtype=np.int64).reshape(-1)
        self.marks = np.asarray(self.marks, dtype=np.int64).reshape(-1)

    # ----------------------------------------------------------------- layout
    def resize(self, width: int, height: int) -> None:
        """Lay the slider out for a window of ``width`` x ``height`` pixels."""
        self.size = (int(width), int(height))

    @property
    def track(self) -> tuple[float, float, float]:
        """(x0, x1, y): the track's left and right ends and its centre line, pixels.

        The ends keep at least 1 pixel apart, however narrow the window.
        """
        w, h = self.size
        m = min(self.style.margin, max((w - 1) / 2.0, 0.0))
        x0, x1 = m, max(w - m, m + 1.0)
        return x0, x1, h - self.style.bottom

    @property
    def hit_rect(self) -> Rect:
        """The band that takes presses: the track widened by half a handle, pixels."""
        x0, x1, y = self.track
        s = self.style
        return (x0 - s.handle_width / 2, y - s.hit_height / 2,
                x1 + s.handle_width / 2, y + s.hit_height / 2)

    # ----------------------------------------------------------------- mapping
    def x_of(self, frame: float | np.ndarray) -> float | np.ndarray:
        """Pixel x of frame(s) (continuous; clamped to the track's ends).

        With one frame, it sits in the middle of the track.
        """
        x0, x1, _ = self.track
        f = np.clip(np.asarray(frame, dtype=np.float64), 0, self.num_frames - 1)
        if self.num_frames == 1:
            out = np.full_like(f, (x0 + x1) / 2.0)
        else:
            out = x0 + (x1 - x0) * f / (self.num_frames - 1)
        return float(out) if out.ndim == 0 else out

    def pixel_of(self, frame: int) -> int:
        """The integer mouse pixel column that picks ``frame`` (the pixel containing it).

        ``frame_at(pixel_of(f) + 0.5) == f`` whenever the track has at least one pixel per
        frame.
        """
        return int(np.floor(self.x_of(frame)))

    def frame_at(self, x: float) -> int:
        """The frame nearest to pixel x (continuous), clamped to 0 … F - 1."""
        x0, x1, _ = self.track
        if self.num_frames == 1:
            return 0
        u = (float(x) - x0) / (x1 - x0)
        return int(np.clip(np.round(u * (self.num_frames - 1)), 0, self.num_frames - 1))

    def hit(self, x: float, y: float) -> bool:
        """Whether the point (x, y) (continuous pixels) is on the slider."""
        a, b, c, d = self.hit_rect
        return a <= x < c and b <= y < d

    # ----------------------------------------------------------------- mouse
    def press(self, pos: tuple[int, int]) -> int | None:
        """A left press at mouse pixel ``pos``: start a drag and return the frame picked, or
        None if the press is not on the slider."""
        x, y = pos[0] + 0.5, pos[1] + 0.5
        if not self.hit(x, y):
            return None
        self.dragging = True
        return self.frame_at(x)

    def drag(self, pos: tuple[int, int]) -> int | None:
        """The mouse moved to ``pos``: the frame picked while dragging, else None."""
        if not self.dragging:
            return None
        return self.frame_at(pos[0] + 0.5)

    def release(self, pos: tuple[int, int]) -> int | None:
        """The left button went up at ``pos``: end the drag and return its last frame (None
        when no drag was under way)."""
        if not self.dragging:
            return None
        self.dragging = False
        return self.frame_at(pos[0] + 0.5)

    # ----------------------------------------------------------------- drawing
    def rects(self, frame: int) -> list[tuple[Rect, RGBA]]:
        """The rectangles that draw the slider with the playhead at ``frame``, in order.

        Returns
        -------
        list of (Rect, RGBA)
            Panel, track, played part, spans, tick runs (below the track), mark runs (above
            it), the highlighted mark, then the handle's outline and the handle.
        """
        s = self.style
        x0, x1, y = self.track
        ht, tt = s.hit_height / 2, s.track_height / 2
        out: list[tuple[Rect, RGBA]] = [
            ((x0 - 12, y - ht, x1 + 12, y + ht), s.background),
            ((x0, y - tt, x1, y + tt), s.track),
        ]
        xf = float(self.x_of(frame))
        out.append(((x0, y - tt, xf, y + tt), s.played))
        for first, last in self.spans:
            a, b = self.x_of(np.array([first, last], dtype=np.float64))
            out.append(((float(a), y - tt - 2, max(float(b), float(a) + 1), y + tt + 2), s.span))
        for lo, hi in tick_runs(self.x_of(self.ticks) if self.ticks.size else np.zeros(0),
                                s.tick_width):
            out.append(((float(lo), y + tt + 1, float(hi), y + tt + 1 + s.tick_height), s.tick))
        for lo, hi in tick_runs(self.x_of(self.marks) if self.marks.size else np.zeros(0),
                                s.tick_width):
            out.append(((float(lo), y - tt - 1 - s.tick_height, float(hi), y - tt - 1), s.mark))
        if self.highlight is not None:
            xh = round(float(self.x_of(self.highlight)))
            out.append(((xh - 1.5, y - ht + 2, xh + 1.5, y + ht - 2), s.highlight))
        hw, hh = s.handle_width / 2, s.handle_height / 2
        xr = round(xf)
        out.append(((xr - hw - 1, y - hh - 1, xr + hw + 1, y + hh + 1), s.outline))
        out.append(((xr - hw, y - hh, xr + hw, y + hh), s.handle))
        return out


def draw(hud: Any, slider: Slider, frame: int) -> None:
    """Draw ``slider`` with the playhead at ``frame`` through ``hud``
    (a :class:`game.render.hud.Hud` with a current GL context)."""
    w, h = slider.size
    hud.draw_rects(slider.rects(frame), w, h)
