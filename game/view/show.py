"""What mgview draws: figures' tracks of world joint positions on one timeline.

Placement
---------
Each clip is moved on the floor (a planar transform: turn about +Y, then shift in x and z) so
that its first frame stands at its place in a row along +X, facing +Z; clips captured in
different places and directions then start side by side, and the camera's default view
(looking back towards -Z, a little from the side) sees them from the front.

Timeline
--------
Frames are shown as they are, never interpolated, so the frame number on the HUD is the frame
drawn. Clips of different rates share one timeline at the highest rate: timeline frame n is at
t = n / fps and shows frame floor(t * fps_clip) of each clip, and a shorter clip holds its last
frame. For example, with a 120 Hz and a 30 Hz clip, timeline frame 10 (t = 0.0833 s) shows
frames 10 and 2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from game.render.figure import bone_radii
from game.render.renderer import RenderParams
from motiongraph.core import planar, quat
from motiongraph.core.motion import Motion

#: Distance between clips shown side by side, metres.
SPACING = 1.5
#: Figure colours in order; None is the renderer's own character colours (mgplay's look).
PALETTE: tuple[tuple[float, float, float] | None, ...] = (
    None, (0.22, 0.55, 0.95), (0.30, 0.75, 0.38), (0.70, 0.42, 0.90), (0.92, 0.78, 0.22))
#: Ghosts (overlaid clips) are mixed this far towards the sky's horizon colour, which makes
#: them look faded into the background (the lit shader draws opaque figures only).
GHOST_MIX = 0.55
#: Ghost bones are this much thinner, so where a ghost's pose equals the main figure's it
#: hides inside it and only the differences show.
GHOST_RADIUS = 0.8


@dataclass(frozen=True, eq=False)
class Track:
    """One figure's frames, ready to draw.

    Attributes
    ----------
    name : str
    positions : (F, J, 3) float64
        World joint positions, metres, after placement.
    parents : (J,) int
    fps : float
    colour : (3,) float or None
        sRGB; None draws the renderer's default character colours.
    radii : (J,) float
        Bone radii, metres.
    transform : (3,) float
        The planar placement (θ, x, z) applied to the source's coordinates.
    blend : (F,) bool or None
        Frames drawn with the renderer's transition tint (a blend window).
    source_frames : (F,) float or None
        1-based frame numbers in the source file (graph clips), for the HUD.
    role : str
        What the figure is, for the HUD ("source", "transition", "destination").
    ghost : bool
        Drawn as a ghost (faded colour, thinner bones and joints) over the main figure.
    """

    name: str
    positions: np.ndarray
    parents: np.ndarray
    fps: float
    colour: tuple[float, float, float] | None
    radii: np.ndarray
    transform: np.ndarray
    blend: np.ndarray | None = None
    source_frames: np.ndarray | None = None
    role: str = ""
    ghost: bool = False

    @property
    def num_frames(self) -> int:
        """F."""
        return int(self.positions.shape[0])


@dataclass(frozen=True, eq=False)
class Show:
    """Tracks on one timeline plus what the slider marks.

    Attributes
    ----------
    kind : {"clips", "clip", "transition"}
        Clips from files, one clip of a graph, or one transition of a graph.
    tracks : tuple of Track
        Track 0 is the main figure.
    fps : float
        Timeline rate, Hz (the highest track rate).
    num_frames : int
        Timeline frames.
    ticks, marks : (T,) int, (M,) int
        Timeline frames marked below the slider's track (graph nodes) and above it
        (transitions leaving).
    spans : tuple of (first, last)
        Inclusive timeline frame ranges shaded on the slider (a blend window).
    """

    kind: str
    tracks: tuple[Track, ...]
    fps: float
    num_frames: int
    ticks: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    marks: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    spans: tuple[tuple[int, int], ...] = ()

    def track_frame(self, track: int, frame: int) -> int:
        """Frame of ``track`` shown at timeline ``frame`` (see the module's Timeline)."""
        tr = self.tracks[track]
        f = math.floor(frame * tr.fps / self.fps + 1e-9)
        return int(min(max(f, 0), tr.num_frames - 1))


def timeline_length(num_frames: int, fps: float, timeline_fps: float) -> int:
    """Timeline frames needed to show all ``num_frames`` of a clip at ``fps``.

    Examples
    --------
    >>> timeline_length(120, 30.0, 120.0)   # the last frame, 119, is at 3.9667 s
    477
    """
    return math.floor((num_frames - 1) * timeline_fps / fps + 1e-9) + 1


def placement(root: np.ndarray, heading: float, offset: Sequence[float]) -> np.ndarray:
    """(3,) planar transform that moves a character at ``root`` (x, _, z) facing ``heading``
    to the floor point ``offset`` (x, z) facing +Z."""
    local = planar.inverse(planar.from_pose(np.asarray(root, dtype=float)[[0, 2]],
                                            np.asarray(float(heading))))
    return planar.compose(planar.from_pose(np.asarray(offset, dtype=float), np.asarray(0.0)),
                          local)


def start_heading(root_rotations: np.ndarray, fps: float, seconds: float = 0.5) -> float:
    """The facing a clip starts with: the mean root yaw over its first ``seconds``.

    The root's yaw swings about ±10° with each stride, so one frame's yaw would tilt the
    placement; the mean over half a second is steadier.

    Parameters
    ----------
    root_rotations : (F, 4) float
    fps : float
    seconds : float
    """
    n = max(1, min(len(root_rotations), round(seconds * fps)))
    return float(np.mean(np.unwrap(quat.yaw(root_rotations[:n]))))


def row_offsets(count: int, overlay: bool, spacing: float = SPACING) -> np.ndarray:
    """(count, 2) floor positions (x, z) of figures: a row along +X centred on the origin,
    or all at the origin when overlaid."""
    x = np.zeros(count) if overlay else spacing * (np.arange(count) - (count - 1) / 2.0)
    return np.stack([x, np.zeros(count)], axis=1)


def track_colour(index: int, ghost: bool) -> tuple[float, float, float] | None:
    """Colour of figure ``index``; a ghost is faded towards the horizon colour."""
    c = PALETTE[index % len(PALETTE)]
    if not ghost:
        return c
    look = RenderParams()
    base = np.asarray(look.character if c is None else c)
    mixed = (1.0 - GHOST_MIX) * base + GHOST_MIX * np.asarray(look.sky_horizon)
    return (float(mixed[0]), float(mixed[1]), float(mixed[2]))


def clips_show(motions: Sequence[Motion], overlay: bool = False) -> Show:
    """Clips from files: side by side along +X, or overlaid (later ones as ghosts)."""
    fps = max(m.fps for m in motions)
    offsets = row_offsets(len(motions), overlay)
    tracks = []
    for i, m in enumerate(motions):
        pos = m.positions()
        t = placement(pos[0, 0], start_heading(m.rotations[:, 0], m.fps), offsets[i])
        tracks.append(Track(
            name=m.name or f"clip {i + 1}", positions=planar.apply(t, pos),
            parents=np.asarray(m.skeleton.parents), fps=float(m.fps),
            colour=track_colour(i, overlay and i > 0),
            radii=bone_radii(m.skeleton)
            * (GHOST_RADIUS if overlay and i > 0 else 1.0), transform=t,
            ghost=overlay and i > 0))
    n = max(timeline_length(tr.num_frames, tr.fps, fps) for tr in tracks)
    return Show("clips", tuple(tracks), fps, n)
