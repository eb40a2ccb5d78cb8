"""``mgview``: look at motion-capture clips and browse a motion graph's clips and transitions.

Examples
--------
::

    mgview 16.asf 16_15.amc 16_22.amc      # two clips side by side, 1.5 m apart
    mgview 16_15.amc 16_22.amc --overlay   # the second as a light ghost over the first
    mgview 16_15.bvh
    mgview graph.bin                       # step through its clips, play its transitions
    mgview 16_15.amc --export out --format jpg --range 0:120 --fps 30 --size 640x360
    mgview 16_15.amc --export walk.mp4     # pipes the frames to ffmpeg, if it is on PATH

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

Layers
------
Files → :func:`load_sources` (Motion list or MotionGraph) → :class:`Show` (tracks of world
joint positions on one timeline) → :class:`Viewer` (playhead, slider and graph browsing; pure,
no GL, unit-tested) → :class:`ViewerApp` (window, camera, renderer, HUD) or :func:`export`
(offscreen images or video). Only :mod:`game.window` touches pygame's display and events.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from game.render.camera import camera_record
from game.render.figure import bone_radii
from game.render.renderer import RenderParams
from game.view.slider import Slider
from motiongraph.cli.common import positive_number, run_cli, window_size
from motiongraph.core import planar, quat
from motiongraph.core.errors import FormatError, MotionGraphError
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.graphschema import CLIP
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import edge_poses, to_world

log = logging.getLogger(__name__)

PROG = "mgview"
#: Distance between clips shown side by side, metres.
SPACING = 1.5
#: Seconds of the source clip shown before a transition's blend, and of the destination after.
CONTEXT_S = 1.0
#: Playback speeds that [ and ] step through.
SPEEDS = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0)
#: Camera yaw of the default view: looking towards -Z (at figures facing +Z), turned 0.5 rad
#: so that side-by-side figures are seen from the front-right, not flat on.
VIEW_YAW = math.pi - 0.5
#: Figure colours in order; None is the renderer's own character colours (mgplay's look).
PALETTE: tuple[tuple[float, float, float] | None, ...] = (
    None, (0.22, 0.55, 0.95), (0.30, 0.75, 0.38), (0.70, 0.42, 0.90), (0.92, 0.78, 0.22))
#: Ghosts (overlaid clips) are mixed this far towards the sky's horizon colour, which makes
#: them look faded into the background (the lit shader draws opaque figures only).
GHOST_MIX = 0.55
#: Ghost bones are this much thinner, so where a ghost's pose equals the main figure's it
#: hides inside it and only the differences show.
GHOST_RADIUS = 0.8
#: Output suffixes that mean "a video through ffmpeg" for --export.
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".webm", ".avi", ".gif")
IMAGE_FORMATS = {"png": ".png", "jpg": ".jpg", "jpeg": ".jpg"}
#: Seconds a key is held before Left/Right repeat, and the repeat interval.
REPEAT_DELAY, REPEAT_INTERVAL = 0.4, 1.0 / 30.0

HELP = [
    ("Space", "play / pause"),
    ("Home / End", "stop and rewind / last frame"),
    ("Left / Right", "step one frame (hold to repeat)"),
    ("[ / ]", "slower / faster"),
    ("L", "loop on / off"),
    ("Left click, drag", "scrub on the time slider"),
    ("O", "side by side / overlaid"),
    ("PageDown, N / PageUp, B", "next / previous clip of a graph"),
    ("T / Shift+T", "next / previous transition from this clip"),
    ("C, Backspace", "back from a transition to its clip"),
    ("Right drag", "orbit the camera"),
    ("Middle drag", "pan"),
    ("Wheel", "zoom"),
    ("F", "camera follow / free"),
    ("S", "save this frame as an image"),
    ("Tab", "toggle the HUD"),
    ("H", "this help"),
    ("Esc", "quit"),
]

#: Key name (game.window.KEY_NAMES) to viewer action.
KEY_ACTIONS = {
    "space": "play", "home": "rewind", "end": "end", "left": "back", "right": "forward",
    "[": "slower", "]": "faster", "l": "loop", "o": "overlay",
    "pagedown": "next_clip", "n": "next_clip", "pageup": "prev_clip", "b": "prev_clip",
    "t": "next_transition", "c": "clip_view", "backspace": "clip_view",
    "f": "follow", "s": "shot", "tab": "hud", "h": "help", "escape": "quit",
}


class UsageError(MotionGraphError):
    """A command line that cannot be shown or exported as given."""


def key_action(key: str, shift: bool = False) -> str | None:
    """The viewer action of a key press, or None.

    Examples
    --------
    >>> key_action("t"), key_action("t", shift=True), key_action("x")
    ('next_transition', 'prev_transition', None)
    """
    action = KEY_ACTIONS.get(key)
    if action == "next_transition" and shift:
        return "prev_transition"
    return action


# =========================================================================== loading
def load_sources(
    paths: Sequence[str | os.PathLike[str]], asf: str | os.PathLike[str] | None = None
) -> list[Motion] | MotionGraph:
    """Read what the command line names: clips, or one graph file.

    Parameters
    ----------
    paths : sequence of path-like
        ``.amc`` and ``.bvh`` clips, each ``.asf`` being the skeleton of the ``.amc`` files
        after it; or one graph ``.bin`` on its own.
    asf : path-like, optional
        Skeleton of the ``.amc`` files that no positional ``.asf`` precedes (default: the one
        ``.asf`` beside each, as :func:`motiongraph.mocap.load.load_motion` finds it).

    Returns
    -------
    list of Motion, or MotionGraph

    Raises
    ------
    MotionGraphError
        A missing or malformed file, an unknown extension, or files that do not go together.
    """
    from motiongraph.mocap.asf import read_asf
    from motiongraph.mocap.load import load_motion

    ps = [Path(p) for p in paths]
    if not ps:
        raise UsageError("nothing to show: give MOTION.amc, MOTION.bvh, SKELETON.asf "
                         "MOTION.amc ... or graph.bin")
    for p in [*ps, *([Path(asf)] if asf is not None else [])]:
        if not p.is_file():
            raise MotionGraphError(f"{p}: no such file")
    graphs = [p for p in ps if p.suffix.lower() == ".bin"]
    if graphs:
        if len(ps) > 1:
            raise UsageError(f"{graphs[0]}: a graph file is viewed on its own, "
                             f"found {len(ps)} inputs")
        if asf is not None:
            raise UsageError(f"{asf}: --asf is for .amc files, not for a graph file")
        return MotionGraph.load(graphs[0])
    skeleton = read_asf(asf) if asf is not None else None
    used_option = asf is None
    pending: Path | None = None
    motions: list[Motion] = []
    for p in ps:
        ext = p.suffix.lower()
        if ext == ".asf":
            skeleton, pending = read_asf(p), p
        elif ext == ".amc":
            motions.append(load_motion(p, asf=skeleton))
            pending = None
            used_option = True
        elif ext == ".bvh":
            motions.append(load_motion(p))
        else:
            raise FormatError(p, None, "a .amc, .bvh, .asf or graph .bin file",
                              f"'{p.suffix or 'no extension'}'")
    if not motions:
        raise UsageError("nothing to show: a skeleton alone has no motion")
    if pending is not None:
        raise UsageError(f"{pending}: a skeleton must come before the .amc files it is for")
    if not used_option:
        raise UsageError(f"{asf}: --asf is for .amc files and none was given")
    return motions


# =========================================================================== tracks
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


# =========================================================================== graphs
@dataclass(frozen=True, eq=False)
class TransitionPlay:
    """A transition played with context, in the source clip's coordinates.

    Attributes
    ----------
    edge : int
        The transition edge.
    root : (P, 3) float64, metres
    rotations : (P, J, 4) float64, local (the root's in source-clip coordinates)
    phase : (P,) int8
        -1 for source frames before the blend, 0 for the blended window (exactly
        :func:`motiongraph.runtime.playback.edge_poses` of the edge), 1 for destination
        frames after.
    source_frames, dest_frames : (P,) int64
        Stored frames the unblended source and the (aligned) destination show alongside,
        timed so that both pass through the blend window together with the transition.
    align : (3,) float64
        The transition's planar alignment of destination onto source coordinates.
    """

    edge: int
    root: np.ndarray
    rotations: np.ndarray
    phase: np.ndarray
    source_frames: np.ndarray
    dest_frames: np.ndarray
    align: np.ndarray


def clip_frames(graph: MotionGraph, clip: int) -> np.ndarray:
    """(F,) stored frames of clip ``clip`` in playing order (the graph keeps them sorted)."""
    return np.flatnonzero(np.asarray(graph.arrays["frame_clip"]) == clip)


def transition_play(graph: MotionGraph, edge: int, before: int, after: int) -> TransitionPlay:
    """The frames of a transition edge with up to ``before`` source frames ahead of the blend
    and up to ``after`` destination frames behind it (fewer where a clip ends).

    Raises
    ------
    MotionGraphError
        ``edge`` is not a transition edge of the graph.
    """
    a = graph.arrays
    if not 0 <= edge < graph.num_edges or a["edge_kind"][edge] == CLIP:
        raise MotionGraphError(f"edge {edge} is not a transition of {graph.path or 'the graph'}")
    f0 = int(a["edge_frame"][edge])
    k = int(a["edge_length"][edge])
    t = int(a["edge_transition"][edge])
    b0 = int(a["trans_dst"][t])
    align = np.array(a["trans_align"][t], dtype=np.float64)
    frame_clip = a["frame_clip"]
    src = clip_frames(graph, int(frame_clip[f0]))
    dst = clip_frames(graph, int(frame_clip[b0]))
    i0 = int(np.searchsorted(src, f0))
    nb = min(before, i0)
    pre = src[i0 - nb : i0]
    j1 = int(np.searchsorted(dst, b0 + k))  # playback continues at B_{j+1} = b0 + k
    post = dst[j1 : j1 + after]
    blend_root, blend_rot = edge_poses(graph, edge)
    post_root, post_rot = to_world(align, a["frame_root"][post],
                                   a["frame_rot"][post].astype(np.float64))
    root = np.concatenate([np.asarray(a["frame_root"][pre], dtype=np.float64), blend_root,
                           post_root])
    rot = np.concatenate([a["frame_rot"][pre].astype(np.float64), blend_rot, post_rot])
    phase = np.concatenate([np.full(nb, -1), np.zeros(k), np.ones(len(post))]).astype(np.int8)
    steps = np.arange(len(phase)) - nb  # 0 at the blend's first frame
    j0 = int(np.searchsorted(dst, b0))
    return TransitionPlay(
        edge=int(edge), root=root, rotations=quat.normalize(rot), phase=phase,
        source_frames=src[np.clip(i0 + steps, 0, len(src) - 1)],
        dest_frames=dst[np.clip(j0 + steps, 0, len(dst) - 1)], align=align)


class GraphBrowser:
    """A graph's clips and transitions as :class:`Show` objects.

    Parameters
    ----------
    graph : MotionGraph

    Attributes
    ----------
    clips : list of (int, ndarray)
        (clip index in the graph's metadata, its stored frames), for the clips that kept
        frames, in the graph's order.
    """

    def __init__(self, graph: MotionGraph) -> None:
        self.graph = graph
        a = graph.arrays
        self.radii = bone_radii(graph.skeleton)
        self.parents = np.asarray(graph.skeleton.parents)
        self.clips = [(c, clip_frames(graph, c)) for c in range(len(graph.meta["clips"]))]
        self.clips = [(c, idx) for c, idx in self.clips if idx.size]
        trans = np.flatnonzero(np.asarray(a["edge_kind"]) != CLIP)
        self._trans = trans
        self._trans_clip = np.asarray(a["frame_clip"])[np.asarray(a["edge_frame"])[trans]]

    def name(self, i: int) -> str:
        """Name of listed clip ``i``."""
        return str(self.graph.meta["clips"][self.clips[i][0]]["name"])

    def label(self, i: int) -> str:
        """Label (walk, run, …) of listed clip ``i``."""
        return str(self.graph.meta["clips"][self.clips[i][0]]["label"])

    def index_of(self, text: str) -> int:
        """Listed clip by name or by its 1-based number on the HUD.

        Raises
        ------
        UsageError
            No such clip.
        """
        names = [self.name(i) for i in range(len(self.clips))]
        if text in names:
            return names.index(text)
        if text.isdigit() and 1 <= int(text) <= len(names):
            return int(text) - 1
        raise UsageError(f"--clip {text}: expected a clip name such as {names[0]} or a "
                         f"number 1 to {len(names)}")

    def clip_of_edge(self, edge: int) -> int:
        """Listed clip a transition edge leaves."""
        c = int(self.graph.arrays["frame_clip"][int(self.graph.arrays["edge_frame"][edge])])
        return [ci for ci, _ in self.clips].index(c)

    def transitions_from(self, i: int) -> np.ndarray:
        """Transition edges leaving listed clip ``i``, by source frame, then cost."""
        a = self.graph.arrays
        edges = self._trans[self._trans_clip == self.clips[i][0]]
        order = np.lexsort((a["edge_cost"][edges], a["edge_frame"][edges]))
        return edges[order]

    def clip_show(self, i: int) -> Show:
        """One clip, with its nodes as ticks and its transitions' sources as marks."""
        a = self.graph.arrays
        idx = self.clips[i][1]
        pos, _ = forward_kinematics(skeleton=self.graph.skeleton,
                                    root_positions=np.asarray(a["frame_root"][idx], np.float64),
                                    rotations=a["frame_rot"][idx].astype(np.float64))
        t = placement(pos[0, 0], float(a["frame_heading"][idx[0]]), (0.0, 0.0))
        track = Track(self.name(i), planar.apply(t, pos), self.parents, self.graph.fps,
                      track_colour(0, False), self.radii, t,
                      source_frames=np.asarray(a["frame_source"][idx]))
        nodes = np.asarray(a["node_frame"])
        ticks = np.searchsorted(idx, nodes[np.isin(nodes, idx)])
        marks = np.searchsorted(idx, a["edge_frame"][self.transitions_from(i)])
        return Show("clip", (track,), self.graph.fps, len(idx), ticks, np.unique(marks))

    def transition_show(self, edge: int, overlay: bool = False,
                        context: float = CONTEXT_S) -> Show:
        """A transition played with its blend (track 0), beside the unblended source
        (track 1) and the aligned destination (track 2), or overlaid with them as ghosts."""
        g = self.graph
        a = g.arrays
        n = max(0, round(context * g.fps))
        play = transition_play(g, edge, n, n)
        sk = g.skeleton

        def fk(root: np.ndarray, rot: np.ndarray) -> np.ndarray:
            return forward_kinematics(skeleton=sk, root_positions=root, rotations=rot)[0]

        main = fk(play.root, play.rotations)
        src_pos = fk(np.asarray(a["frame_root"][play.source_frames], np.float64),
                     a["frame_rot"][play.source_frames].astype(np.float64))
        dst_root, dst_rot = to_world(play.align, a["frame_root"][play.dest_frames],
                                     a["frame_rot"][play.dest_frames].astype(np.float64))
        dst_pos = fk(dst_root, dst_rot)
        first = play.source_frames[0]
        heading = float(a["frame_heading"][first])
        # source on the left of the screen, destination on the right (see VIEW_YAW)
        offsets = row_offsets(3, overlay)[[1, 0, 2]]
        names = [g.clip_of_frame(int(play.source_frames[0]))[0],
                 g.clip_of_frame(int(play.dest_frames[-1]))[0]]
        tracks = []
        for k, (pos, name, role, frames) in enumerate((
                (main, f"{names[0]} -> {names[1]}", "transition", None),
                (src_pos, names[0], "source", play.source_frames),
                (dst_pos, names[1], "destination", play.dest_frames))):
            t = placement(main[0, 0], heading, offsets[k])
            tracks.append(Track(
                name, planar.apply(t, pos), self.parents, g.fps,
                track_colour(k, overlay and k > 0),
                self.radii * (GHOST_RADIUS if overlay and k > 0 else 1.0), t,
                blend=(play.phase == 0) if k == 0 else None,
                source_frames=None if frames is None else np.asarray(a["frame_source"][frames]),
                role=role, ghost=overlay and k > 0))
        blend = np.flatnonzero(play.phase == 0)
        return Show("transition", tuple(tracks), g.fps, len(play.phase),
                    spans=((int(blend[0]), int(blend[-1])),))


# =========================================================================== playhead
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


# =========================================================================== viewer
class Viewer:
    """What mgview shows and how keys and the slider change it, with no window.

    Parameters
    ----------
    source : list of Motion, or MotionGraph
    overlay : bool
        Overlay clips (later ones as ghosts) instead of a row side by side.
    context : float
        Seconds of source and destination shown around a transition's blend.
    paused : bool
        Start paused.
    clip : str, optional
        Graph clip to start on (name, or 1-based number).
    edge : int, optional
        Graph transition edge to start on.
    """

    def __init__(self, source: list[Motion] | MotionGraph, overlay: bool = False,
                 context: float = CONTEXT_S, paused: bool = False, clip: str | None = None,
                 edge: int | None = None) -> None:
        self.overlay = overlay
        self.context = context
        self.message = ""
        self.size = (1280, 720)
        self.playhead = Playhead(1, 1.0, playing=not paused)
        self._was_playing = False
        self.set_source(source, clip=clip, edge=edge)

    # ----------------------------------------------------------------- content
    def set_source(self, source: list[Motion] | MotionGraph, clip: str | None = None,
                   edge: int | None = None) -> None:
        """Show new content (e.g. a dropped file), from its first frame.

        Raises
        ------
        UsageError
            ``clip`` or ``edge`` given without a graph, or naming nothing in it.
        """
        self.graph = source if isinstance(source, MotionGraph) else None
        self.motions = None if self.graph is not None else list(source)
        self.browser = GraphBrowser(self.graph) if self.graph is not None else None
        if self.browser is None and (clip is not None or edge is not None):
            raise UsageError("--clip and --transition need a graph file")
        self.clip_index = 0
        self.edge: int | None = None
        self.selected: int | None = None  # last transition played, marked on the slider
        if self.browser is not None:
            if edge is not None:
                transition_play(self.graph, edge, 0, 0)  # raises for a non-transition
                self.clip_index = self.browser.clip_of_edge(edge)
                self.edge = int(edge)
            elif clip is not None:
                self.clip_index = self.browser.index_of(clip)
        self._rebuild(0)

    def _rebuild(self, frame: int) -> None:
        if self.browser is None:
            self.show = clips_show(self.motions, self.overlay)
        elif self.edge is not None:
            self.show = self.browser.transition_show(self.edge, self.overlay, self.context)
        else:
            self.show = self.browser.clip_show(self.clip_index)
        old = self.playhead
        self.playhead = Playhead(self.show.num_frames, self.show.fps, playing=old.playing,
                                 loop=old.loop, speed_index=old.speed_index)
        self.playhead.seek(frame)
        highlight = None
        if self.show.kind == "clip" and self.selected is not None:
            highlight = self._clip_position(self.selected)
        self.slider = Slider(self.show.num_frames, ticks=self.show.ticks, marks=self.show.marks,
                             highlight=highlight, spans=self.show.spans, size=self.size)

    def _clip_position(self, edge: int) -> int:
        """Frame of the current graph clip where ``edge`` leaves it."""
        idx = self.browser.clips[self.clip_index][1]
        return int(np.searchsorted(idx, self.graph.arrays["edge_frame"][edge]))

    def resize(self, width: int, height: int) -> None:
        """The window is now ``width`` x ``height`` pixels."""
        self.size = (int(width), int(height))
        self.slider.resize(width, height)

    # ----------------------------------------------------------------- actions
    def act(self, action: str) -> None:
        """Do a viewer action (see :data:`KEY_ACTIONS`); window-only actions are ignored."""
        ph = self.playhead
        self.message = ""
        if action == "play":
            ph.toggle()
        elif action == "rewind":
            ph.rewind()
        elif action == "end":
            ph.playing = False
            ph.seek(ph.num_frames - 1)
        elif action == "back":
            ph.step(-1)
        elif action == "forward":
            ph.step(1)
        elif action == "slower":
            ph.faster(-1)
        elif action == "faster":
            ph.faster(1)
        elif action == "loop":
            ph.loop = not ph.loop
        elif action == "overlay":
            self.overlay = not self.overlay
            self._rebuild(ph.frame)
        elif action in ("next_clip", "prev_clip"):
            self._step_clip(1 if action == "next_clip" else -1)
        elif action in ("next_transition", "prev_transition"):
            self._step_transition(1 if action == "next_transition" else -1)
        elif action == "clip_view":
            if self.edge is not None:
                self.selected, self.edge = self.edge, None
                self._rebuild(0)
                self.playhead.seek(self._clip_position(self.selected))

    def _step_clip(self, step: int) -> None:
        if self.browser is None:
            self.message = "N / B step through the clips of a graph file"
            return
        self.edge = self.selected = None
        self.clip_index = (self.clip_index + step) % len(self.browser.clips)
        self._rebuild(0)

    def _step_transition(self, step: int) -> None:
        if self.browser is None:
            self.message = "T plays the transitions of a graph file"
            return
        edges = self.browser.transitions_from(self.clip_index)
        if edges.size == 0:
            self.message = f"no transition leaves {self.browser.name(self.clip_index)}"
            return
        if self.edge is None:
            # the transition leaving nearest to the playhead; the cheapest at a tie (sorted)
            idx = self.browser.clips[self.clip_index][1]
            where = np.searchsorted(idx, self.graph.arrays["edge_frame"][edges])
            k = int(np.argmin(np.abs(where - self.playhead.frame)))
            if self.selected is not None and self.selected in edges:
                # back on the clip at the transition just played: T moves on to the next one
                s = int(np.flatnonzero(edges == self.selected)[0])
                if where[s] == self.playhead.frame:
                    k = (s + step) % edges.size
        else:
            k = (int(np.flatnonzero(edges == self.edge)[0]) + step) % edges.size
        self.edge = self.selected = int(edges[k])
        self._rebuild(0)

    # ----------------------------------------------------------------- slider
    def scrub_start(self, frame: int) -> None:
        """A press on the slider: hold playback and jump to ``frame``."""
        self._was_playing = self.playhead.playing
        self.playhead.playing = False
        self.playhead.seek(frame)

    def scrub(self, frame: int) -> None:
        """The slider was dragged to ``frame``."""
        self.playhead.seek(frame)

    def scrub_end(self, frame: int) -> None:
        """The slider was let go at ``frame``: playback resumes if it ran before."""
        self.playhead.seek(frame)
        self.playhead.playing = self._was_playing

    # ----------------------------------------------------------------- output
    def track_frames(self) -> list[int]:
        """Frame of each track at the playhead."""
        f = self.playhead.frame
        return [self.show.track_frame(i, f) for i in range(len(self.show.tracks))]

    def figures(self) -> list[tuple[Track, np.ndarray, bool]]:
        """(track, (J, 3) world positions, tinted as blending) of each figure to draw."""
        out = []
        for tr, f in zip(self.show.tracks, self.track_frames(), strict=True):
            tint = bool(tr.blend[f]) if tr.blend is not None else False
            out.append((tr, tr.positions[f], tint))
        return out

    def focus(self) -> np.ndarray:
        """(3,) the point the camera follows: the mean of the figures' roots."""
        return np.mean([p[0] for _, p, _ in self.figures()], axis=0)

    def extent(self) -> float:
        """Half the width of the row of figures at frame 0, metres (for framing)."""
        roots = np.array([tr.positions[0, 0] for tr in self.show.tracks])
        return float(np.max(np.abs(roots[:, [0, 2]] - roots[:, [0, 2]].mean(axis=0))))

    def _speed_text(self) -> str:
        s = self.playhead.speed
        return f"{s:g}x" if s >= 1 else f"1/{round(1 / s)}x"

    def hud_lines(self) -> list[str]:
        """The status panel: frame, time, speed, what is shown."""
        ph = self.playhead
        lines = [f"frame {ph.frame} / {ph.num_frames - 1}   t {ph.time:.3f} s   speed "
                 f"{self._speed_text()}   {'playing' if ph.playing else 'paused'}   "
                 f"loop {'on' if ph.loop else 'off'}"]
        show = self.show
        frames = self.track_frames()
        if show.kind == "clips":
            for i, (tr, f) in enumerate(zip(show.tracks, frames, strict=True)):
                lines.append(f"{i + 1}. {tr.name}  {tr.fps:g} Hz  frame {f} / "
                             f"{tr.num_frames - 1}")
        elif show.kind == "clip":
            b = self.browser
            tr = show.tracks[0]
            n_trans = len(b.transitions_from(self.clip_index))
            lines += [
                f"graph {Path(self.graph.path).name}: clip {self.clip_index + 1} / "
                f"{len(b.clips)}  {tr.name} ({b.label(self.clip_index)})  at {tr.fps:g} Hz",
                f"source frame {tr.source_frames[frames[0]]:g}   {show.ticks.size} nodes, "
                f"{n_trans} transitions leave (T plays the nearest)",
            ]
        else:
            lines += self._transition_lines(frames)
        if self.message:
            lines.append(self.message)
        lines.append("H: help")
        return lines

    def _transition_lines(self, frames: list[int]) -> list[str]:
        a = self.graph.arrays
        e = self.edge
        edges = self.browser.transitions_from(self.clip_index)
        k = int(np.flatnonzero(edges == e)[0])
        src_name, src_frame = self.graph.clip_of_frame(int(a["edge_frame"][e]))
        t = int(a["edge_transition"][e])
        dst_name, dst_frame = self.graph.clip_of_frame(int(a["trans_dst"][t]))
        blend = self.show.tracks[0].blend
        first, last = self.show.spans[0]
        f = self.playhead.frame
        if blend[frames[0]]:
            phase = f"blending {f - first + 1} / {last - first + 1}"
        else:
            phase = "before the blend (source)" if f < first else "after the blend (destination)"
        where = ("ghosts: source blue, destination green" if self.overlay
                 else "left: source as captured   right: destination, aligned")
        n = int(a["edge_length"][e])
        return [
            f"transition {k + 1} / {len(edges)} (edge {e}): {src_name} frame {src_frame:g} -> "
            f"{dst_name} frame {dst_frame:g}",
            f"cost {float(a['edge_cost'][e]):.4f} m RMS   blend {n} frames "
            f"({n / self.graph.fps:.2f} s)   {phase}",
            where,
        ]

    def list_lines(self, rows: int = 11) -> list[str]:
        """A window of the graph's clip list around the current clip (empty for files)."""
        if self.browser is None:
            return []
        n = len(self.browser.clips)
        lo = min(max(self.clip_index - rows // 2, 0), max(n - rows, 0))
        out = [f"clips ({n})"]
        for i in range(lo, min(lo + rows, n)):
            mark = ">" if i == self.clip_index else " "
            out.append(f"{mark} {i + 1:2d}. {self.browser.name(i)}  {self.browser.label(i)}  "
                       f"{self.browser.clips[i][1].size} frames")
        return out

    def state(self) -> dict[str, Any]:
        """What is shown, as JSON-ready values (for ``--state`` and export sidecars)."""
        ph = self.playhead
        x0, x1, y = self.slider.track
        out: dict[str, Any] = {
            "frame": ph.frame, "time": round(ph.time, 6), "num_frames": ph.num_frames,
            "fps": ph.fps, "playing": ph.playing, "loop": ph.loop, "speed": ph.speed,
            "mode": self.show.kind, "overlay": self.overlay,
            "tracks": [tr.name for tr in self.show.tracks], "track_frames": self.track_frames(),
            "slider": {"x0": x0, "x1": x1, "y": y},
        }
        if self.browser is not None:
            out.update(clip=self.browser.name(self.clip_index), clip_index=self.clip_index,
                       edge=self.edge)
        return out


# =========================================================================== drawing
def _scene(viewer: Viewer, scene_cls: Any, t: float) -> Any:
    """The renderer Scene of the current frame: figure 0 plus the others as ``figures``."""
    scenes = []
    for tr, pos, tint in viewer.figures():
        colours = None if tr.colour is None else np.tile(tr.colour, (pos.shape[0], 1))
        # bone_radii sets the bones; bone_radius still sizes the joint spheres
        thin = {"bone_radius": scene_cls.bone_radius * GHOST_RADIUS} if tr.ghost else {}
        scenes.append(scene_cls(positions=pos, parents=tr.parents, colours=colours,
                                bone_radii=tr.radii, in_transition=tint, time=t, **thin))
    main = scenes[0]
    main.figures = tuple(scenes[1:])
    return main


def _frame_camera(camera: Any, viewer: Viewer, yaw: float | None) -> None:
    """Snap the camera to the figures, far enough back to see the whole row."""
    # half the horizontal field of view covers about 0.8 distance units at 16:9
    want = max(camera.params.distance, (viewer.extent() + 1.2) / 0.8)
    steps = -math.log(want / camera.distance_goal) / math.log(camera.params.zoom_step)
    camera.zoom(steps)
    camera.snap(viewer.focus(), yaw)


def _sidecar(viewer: Viewer, camera: Any, size: tuple[int, int]) -> dict[str, Any]:
    """Frame, joints drawn (all figures, concatenated) and camera matrices."""
    figs = viewer.figures()
    out = viewer.state()
    out.update(camera_record(camera, size))
    out["joints"] = np.round(np.concatenate([p for _, p, _ in figs]), 5).tolist()
    out["figure_joints"] = [int(p.shape[0]) for _, p, _ in figs]
    return out


class KeyRepeat:
    """Repeat held keys after a delay (SDL's own repeat is off in pygame).

    Parameters
    ----------
    keys : iterable of str
        Keys that repeat.
    delay, interval : float
        Seconds before the first repeat and between repeats.
    """

    def __init__(self, keys: Sequence[str], delay: float = REPEAT_DELAY,
                 interval: float = REPEAT_INTERVAL) -> None:
        self.keys = frozenset(keys)
        self.delay, self.interval = delay, interval
        self._next: dict[str, float] = {}

    def press(self, key: str, now: float) -> None:
        """``key`` went down at ``now`` seconds."""
        if key in self.keys:
            self._next[key] = now + self.delay

    def release(self, key: str) -> None:
        """``key`` went up."""
        self._next.pop(key, None)

    def due(self, now: float) -> list[str]:
        """Keys to repeat at ``now``, one entry per repeat owed (at most 5 each)."""
        out = []
        for key, t in self._next.items():
            n = 0
            while t <= now and n < 5:
                out.append(key)
                t += self.interval
                n += 1
            if t <= now:
                t = now + self.interval  # fell behind: do not spiral
            self._next[key] = t
        return out


class ViewerApp:
    """mgview's window: the loop that turns input into viewer actions and draws.

    Parameters
    ----------
    viewer : Viewer
    size : (int, int)
    offscreen : bool
        Draw with no display (SDL offscreen + EGL), e.g. for tests with ``duration``.
    state_path : str, optional
        Write :meth:`Viewer.state` plus camera and joints here (JSON, atomically) whenever
        it changes.
    shot_format : {"png", "jpg"}
        Format of S screenshots.
    duration : float, optional
        Quit after this many wall seconds.
    loader : callable, optional
        ``loader(path)`` returns the content of a dropped file.
    clock, sleep : callables
        Injectable wall clock and sleep, seconds.
    max_fps : float
        Frame cap, so an idle viewer does not spin a core.
    """

    def __init__(self, viewer: Viewer, size: tuple[int, int] = (1280, 720),
                 offscreen: bool = False, state_path: str | None = None,
                 shot_format: str = "png", duration: float | None = None,
                 loader: Callable[[str], list[Motion] | MotionGraph] | None = None,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, max_fps: float = 60.0) -> None:
        self.viewer = viewer
        self.size = size
        self.offscreen = offscreen
        self.state_path = Path(state_path) if state_path else None
        self.shot_suffix = IMAGE_FORMATS[shot_format]
        self.duration = duration
        self.loader = loader
        self.clock = clock
        self.sleep = sleep
        self.max_fps = max_fps
        self._last_state = ""

    def run(self) -> int:
        """Open the window and run until Esc, the window closing or ``duration``."""
        from game.render.camera import FollowCamera
        from game.render.hud import Hud
        from game.render.renderer import Renderer, Scene
        from game.window import Window

        window = Window(size=self.size, offscreen=self.offscreen,
                        title="mgview — Space plays, drag the slider, H for help")
        try:
            renderer = Renderer()
            renderer.init_gl()
            hud = Hud()
            hud.init_gl()
            hud.set_help(HELP)
            clips_hud = Hud(font_size=16, corner="top-right")
            clips_hud.init_gl()
            return self._loop(window, renderer, hud, clips_hud, FollowCamera(), Scene)
        finally:
            window.close()

    def _loop(self, window: Any, renderer: Any, hud: Any, clips_hud: Any, camera: Any,
              scene_cls: Any) -> int:
        from game.input import InputState
        from game.view import slider as slider_mod
        from game.window import (
            FileDropEvent,
            KeyEvent,
            MouseButtonEvent,
            MouseMotionEvent,
            QuitEvent,
            ResizeEvent,
            WheelEvent,
        )

        viewer = self.viewer
        viewer.resize(*window.size)
        _frame_camera(camera, viewer, VIEW_YAW)
        inputs = InputState()  # mgplay's camera gestures: right-drag, middle-drag, wheel
        repeat = KeyRepeat(("left", "right"))
        start = last = self.clock()
        shot = False
        while True:
            now = self.clock()
            dt = min(now - last, 0.25)
            last = now
            shown = (viewer.show, viewer.overlay)
            for ev in window.poll_events():
                if isinstance(ev, QuitEvent):
                    return 0
                if isinstance(ev, KeyEvent):
                    if not ev.down:
                        repeat.release(ev.key)
                        continue
                    repeat.press(ev.key, now)
                    action = key_action(ev.key, "shift" in window.keys_held)
                    if action == "quit":
                        return 0
                    if action == "follow":
                        camera.toggle_follow()
                    elif action == "shot":
                        shot = True
                    elif action == "help":
                        hud.toggle_help()
                    elif action == "hud":
                        hud.toggle()
                        clips_hud.toggle()
                    elif action is not None:
                        viewer.act(action)
                elif isinstance(ev, MouseButtonEvent) and ev.button == "left":
                    frame = (viewer.slider.press(ev.pos) if ev.down
                             else viewer.slider.release(ev.pos))
                    if frame is not None:
                        (viewer.scrub_start if ev.down else viewer.scrub_end)(frame)
                elif isinstance(ev, MouseMotionEvent) and viewer.slider.dragging:
                    frame = viewer.slider.drag(ev.pos)
                    if frame is not None:
                        viewer.scrub(frame)
                elif isinstance(ev, (MouseMotionEvent, WheelEvent)):
                    inputs.handle(ev, window.size)
                elif isinstance(ev, ResizeEvent):
                    viewer.resize(*ev.size)
                elif isinstance(ev, FileDropEvent):
                    self._drop(ev.path)
            for key in repeat.due(now):
                viewer.act(KEY_ACTIONS[key])
            for kind, value in inputs.camera_moves():
                getattr(camera, kind)(*value)
            if (viewer.show, viewer.overlay) != shown:
                _frame_camera(camera, viewer, None)  # new content: keep the user's yaw
            if not viewer.slider.dragging:
                viewer.playhead.advance(dt)
            camera.update(dt, viewer.focus(), None)
            w, h = window.size
            renderer.resize(w, h)
            renderer.render(camera, _scene(viewer, scene_cls, now - start))
            slider_mod.draw(hud, viewer.slider, viewer.playhead.frame)
            clips_hud.set_lines(viewer.list_lines())
            clips_hud.draw(w, h)
            hud.set_lines(viewer.hud_lines())
            hud.draw(w, h)  # last: its help overlay dims everything else
            if shot:
                shot = False
                self._screenshot(window)
            self._write_state(viewer, camera, window.size)
            window.swap()
            if self.duration is not None and now - start >= self.duration:
                return 0
            spare = 1.0 / self.max_fps - (self.clock() - now)
            if spare > 0:
                self.sleep(spare)

    def _drop(self, path: str) -> None:
        """Show a dropped file; a bad one leaves the view as it was and says why."""
        if self.loader is None:
            return
        try:
            self.viewer.set_source(self.loader(path))
        except (MotionGraphError, OSError) as exc:
            self.viewer.message = f"cannot show {Path(path).name}: {exc}"
            log.warning("%s", self.viewer.message)

    def _screenshot(self, window: Any) -> None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = Path(f"mgview-{stamp}{self.shot_suffix}")
        n = 2
        while path.exists():
            path = Path(f"mgview-{stamp}-{n}{self.shot_suffix}")
            n += 1
        window.save_screenshot(path)
        self.viewer.message = f"saved {path}"
        log.warning("saved screenshot %s", path)

    def _write_state(self, viewer: Viewer, camera: Any, size: tuple[int, int]) -> None:
        if self.state_path is None:
            return
        text = json.dumps(_sidecar(viewer, camera, size), separators=(",", ":"))
        if text != self._last_state:
            from motiongraph.core.atomic import atomic_write_text

            atomic_write_text(self.state_path, text + "\n")
            self._last_state = text


# =========================================================================== export
def parse_range(text: str | None, num_frames: int) -> tuple[int, int]:
    """``A:B`` (Python slice semantics: frames A … B-1; either end may be left out) to
    (A, B) within the timeline.

    Examples
    --------
    >>> parse_range("10:20", 100), parse_range(":5", 100), parse_range("90:", 100)
    ((10, 20), (0, 5), (90, 100))
    """
    if text is None:
        return 0, num_frames
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        a = int(parts[0]) if parts[0].strip() else 0
        b = int(parts[1]) if parts[1].strip() else num_frames
    except ValueError:
        raise UsageError(f"--range expects FIRST:STOP frame numbers such as 0:120, "
                         f"found '{text}'") from None
    if not 0 <= a < b <= num_frames:
        raise UsageError(f"--range {text}: expected 0 <= FIRST < STOP <= {num_frames} "
                         f"(the timeline has {num_frames} frames)")
    return a, b


def export_times(first: int, stop: int, timeline_fps: float, fps: float) -> np.ndarray:
    """Times (s) of the exported frames: from frame ``first`` every 1 / ``fps`` seconds
    while the timeline frame is below ``stop``.

    Examples
    --------
    >>> export_times(0, 40, 120.0, 30.0).size   # frames 0, 4, …, 36
    10
    """
    t0 = first / timeline_fps
    t_last = (stop - 1) / timeline_fps
    n = math.floor((t_last - t0) * fps + 1e-9) + 1
    return t0 + np.arange(n) / fps


def export(viewer: Viewer, dest: Path, fmt: str = "png", frames: tuple[int, int] | None = None,
           fps: float | None = None, size: tuple[int, int] = (1280, 720),
           hud: bool = False) -> str:
    """Render frames offscreen into numbered images with JSON sidecars, or into a video.

    Parameters
    ----------
    viewer : Viewer
    dest : Path
        A folder for images (made if missing), or a file with a suffix in
        :data:`VIDEO_SUFFIXES` for a video through ffmpeg.
    fmt : {"png", "jpg"}
        Image format.
    frames : (first, stop), optional
        Timeline frames first … stop-1 (default: all).
    fps : float, optional
        Output rate (default: the timeline's).
    size : (width, height)
    hud : bool
        Draw the HUD and the slider too.

    Returns
    -------
    str
        A one-line summary.

    Raises
    ------
    MotionGraphError
        No ffmpeg for a video, an unusable destination, or ffmpeg failing.

    Notes
    -----
    Image ``frame_NNNNNN.png`` (numbered from 0) comes with ``frame_NNNNNN.json``: the
    timeline frame and time, each track's frame, the joints drawn (all figures,
    concatenated; ``figure_joints`` gives the counts) and the camera's view and projection
    matrices, row-major, as :func:`game.render.camera.camera_record` writes them.
    """
    from game.render.camera import FollowCamera
    from game.render.hud import Hud
    from game.render.renderer import Renderer, Scene
    from game.view import slider as slider_mod
    from game.window import Window

    video = dest.suffix.lower() in VIDEO_SUFFIXES
    ffmpeg = _ffmpeg(dest) if video else None
    if not video:
        if dest.exists() and not dest.is_dir():
            raise UsageError(f"--export {dest}: expected a folder for the images, or a video "
                             f"file ending in {', '.join(VIDEO_SUFFIXES)}")
        dest.mkdir(parents=True, exist_ok=True)
    first, stop = frames if frames is not None else (0, viewer.show.num_frames)
    out_fps = float(fps or viewer.show.fps)
    times = export_times(first, stop, viewer.show.fps, out_fps)
    viewer.playhead.playing = False
    window = Window(size=size, offscreen=True)
    viewer.resize(*window.size)
    proc = None
    try:
        renderer = Renderer()
        renderer.init_gl()
        renderer.resize(*window.size)
        overlay = None
        if hud:
            overlay = Hud()
            overlay.init_gl()
        camera = FollowCamera()
        viewer.playhead.seek(math.floor(times[0] * viewer.show.fps + 1e-9))
        _frame_camera(camera, viewer, VIEW_YAW)
        w, h = window.size
        if ffmpeg is not None:
            proc = _start_ffmpeg(ffmpeg, dest, (w, h), out_fps)
        suffix = IMAGE_FORMATS[fmt]
        for i, t in enumerate(times):
            viewer.playhead.seek(math.floor(t * viewer.show.fps + 1e-9))
            if i:
                camera.update(1.0 / out_fps, viewer.focus(), None)
            renderer.render(camera, _scene(viewer, Scene, float(t)))
            if overlay is not None:
                slider_mod.draw(overlay, viewer.slider, viewer.playhead.frame)
                overlay.set_lines(viewer.hud_lines()[:-1])
                overlay.draw(w, h)
            if proc is not None:
                _feed(proc, window.read_pixels().tobytes(), dest)
            else:
                path = dest / f"frame_{i:06d}{suffix}"
                window.save_screenshot(path)
                side = _sidecar(viewer, camera, (w, h))
                side.update(index=i, export_time=round(float(t), 6))
                from motiongraph.core.atomic import atomic_write_text

                atomic_write_text(path.with_suffix(".json"),
                                  json.dumps(side, separators=(",", ":")) + "\n")
            window.swap()
        if proc is not None:
            _finish_ffmpeg(proc, dest)
            proc = None
            return f"{PROG}: wrote {dest}: {len(times)} frames {w}x{h} at {out_fps:g} fps"
        return (f"{PROG}: wrote {len(times)} {fmt} images {w}x{h} with JSON sidecars to {dest} "
                f"(timeline frames {first} to {stop - 1} at {out_fps:g} fps)")
    finally:
        if proc is not None:
            proc.kill()
            proc.wait()
        window.close()


def _ffmpeg(dest: Path) -> str:
    """The ffmpeg binary on PATH, or a one-line error saying what to do instead."""
    path = shutil.which("ffmpeg")
    if path is None:
        raise MotionGraphError(
            f"--export {dest}: writing a video needs ffmpeg on PATH, and there is none; "
            f"install ffmpeg, or export images with --export DIR --format png")
    if not dest.parent.is_dir():
        raise UsageError(f"--export {dest}: the folder {dest.parent} does not exist")
    return path


def _start_ffmpeg(ffmpeg: str, dest: Path, size: tuple[int, int],
                  fps: float) -> subprocess.Popen:
    w, h = size
    cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an"]
    if dest.suffix.lower() != ".gif":
        # yuv420p plays everywhere but needs even sizes
        cmd += ["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p"]
    return subprocess.Popen([*cmd, str(dest)], stdin=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _feed(proc: subprocess.Popen, data: bytes, dest: Path) -> None:
    try:
        proc.stdin.write(data)
    except BrokenPipeError:
        # run_cli treats a broken pipe as a closed stdout (exit 0): report ffmpeg's reason
        _finish_ffmpeg(proc, dest)
        raise MotionGraphError(f"--export {dest}: ffmpeg stopped reading frames") from None


def _finish_ffmpeg(proc: subprocess.Popen, dest: Path) -> None:
    try:
        proc.stdin.close()
    except BrokenPipeError:
        pass
    err = proc.stderr.read().decode(errors="replace").strip()
    proc.stderr.close()
    if proc.wait() != 0:
        last = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
        raise MotionGraphError(f"--export {dest}: ffmpeg failed: {last}")


# =========================================================================== CLI
def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgview."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description="View motion capture clips (side by side or overlaid) and browse a motion "
        "graph's clips and transitions; or export frames as images or video.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="MOTION.amc, MOTION.bvh, SKELETON.asf MOTION.amc ..., or graph.bin")
    p.add_argument("--asf", metavar="SKELETON.asf",
                   help="skeleton of the .amc inputs (default: the one .asf beside each)")
    p.add_argument("--overlay", action="store_true",
                   help="overlay the clips (later ones as ghosts) instead of side by side")
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--clip", help="graph clip to start on: its name or its number")
    p.add_argument("--transition", type=int, metavar="EDGE",
                   help="graph transition edge to start on (its number on the HUD)")
    p.add_argument("--context", type=positive_number, default=CONTEXT_S, metavar="SECONDS",
                   help=f"seconds shown before and after a transition's blend "
                   f"(default {CONTEXT_S:g})")
    p.add_argument("--size", default="1280x720", help="window or image size WxH")
    p.add_argument("--state", metavar="FILE",
                   help="keep the viewer's state (frame, time, camera, joints) in this JSON file")
    p.add_argument("--shot-format", choices=("png", "jpg"), default="png",
                   help="format of S screenshots (default png)")
    p.add_argument("--offscreen", action="store_true",
                   help="run the window loop with no display (SDL offscreen + EGL), for tests")
    p.add_argument("--duration", type=positive_number, metavar="SECONDS",
                   help="quit the window after this many seconds")
    g = p.add_argument_group("export (no window)")
    g.add_argument("--export", metavar="DIR|VIDEO",
                   help="write numbered images and JSON sidecars into DIR, or a video "
                   f"({', '.join(VIDEO_SUFFIXES)}) through ffmpeg")
    g.add_argument("--format", choices=("png", "jpg"), default="png",
                   help="image format for --export DIR (default png)")
    g.add_argument("--range", metavar="A:B",
                   help="timeline frames A to B-1 (either may be left out; default all)")
    g.add_argument("--fps", type=positive_number, help="output frame rate (default the clip's)")
    g.add_argument("--hud", action="store_true", help="draw the HUD and slider in exports")
    return p


def _main(argv: Sequence[str] | None) -> int:

    args = build_parser().parse_args(argv)
    size = window_size(args.size)
    if args.export is None and (args.range or args.fps or args.hud):
        raise UsageError("--range, --fps and --hud go with --export")
    dest = Path(args.export) if args.export else None
    if dest is not None and dest.suffix.lower() in VIDEO_SUFFIXES:
        _ffmpeg(dest)  # fail before loading anything
    source = load_sources(args.inputs, args.asf)
    viewer = Viewer(source, overlay=args.overlay, context=args.context, paused=args.paused,
                    clip=args.clip, edge=args.transition)
    if dest is not None:
        frames = parse_range(args.range, viewer.show.num_frames)
        print(export(viewer, dest, args.format, frames, args.fps, size, args.hud))
        return 0
    asf = args.asf

    def loader(path: str) -> list[Motion] | MotionGraph:
        return load_sources([path], asf if Path(path).suffix.lower() == ".amc" else None)

    app = ViewerApp(viewer, size=size, offscreen=args.offscreen, state_path=args.state,
                    shot_format=args.shot_format, duration=args.duration, loader=loader)
    return app.run()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgview``; returns the exit status (0, 2 on bad input)."""
    return run_cli(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
