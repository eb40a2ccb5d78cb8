"""The takeoff hurry: a jump asked for plays its anticipation (the crouch before the flight)
and the standing it starts from quicker than the data.

The bundled jumps are standing jumps: from quiet stance the actor crouches for about
0.65 s before the feet leave the ground, and the graph's quickest way into one from walking
starts its blend 0.7 to 1 s before the flight. A game's jump answers within a few tenths of
a second, so while Space is pending (and until the takeoff) the clip frames of a jump's
anticipation, the grounded frames of the jump label at most :data:`LEAD_S` before a flight
in their clip, play at ``ControllerParams.takeoff_hurry`` times their rate, and so do the
standing frames on the way there (a still stance of a jump or stop clip: the standing loop a
jump from standing starts in). The feet are planted through a crouch and the root barely
moves across the floor, so a quicker crouch shows no skate; the rate eases in and out with
an :data:`EASE_S` time constant so the motion's speed does not change in one frame. A
transition (a blend) is hurried only when every frame it blends, on both sides, would be:
a hurried blend out of walking would hurry the walking too.
"""

from __future__ import annotations

import math

import numpy as np

from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import switch_edges

#: Frames at most this long before a jump's flight starts count as its anticipation,
#: seconds (the bundled crouches start 0.6 to 0.7 s before the flight).
LEAD_S = 1.0
#: Time constant of the rate's easing in and out, seconds.
EASE_S = 0.05
#: A stance is still when its root moves slower than this across the floor, m/s ...
STILL_M_S = 0.15
#: ... and than this up or down, m/s.
STILL_RISE_M_S = 0.1
#: A flight is both feet off the ground for at least this many frames (as
#: :func:`motiongraph.runtime.routes.flight_edges` reads it).
FLIGHT_FRAMES = 3


def anticipation_frames(graph: MotionGraph, lead_s: float = LEAD_S
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Per stored frame: whether it is a jump's anticipation, and whether it flies.

    Parameters
    ----------
    graph : MotionGraph
    lead_s : float
        Seconds before a flight's first frame that count as its anticipation.

    Returns
    -------
    anticipation : (F,) bool
        Grounded frames of the "jump" label with a flight of that label starting at most
        ``lead_s`` later in the same clip (all False without a jump label).
    flying : (F,) bool
        Frames of the "jump" label with both feet off the ground.

    Computed once per graph and lead, kept with the graph (read-only arrays).
    """

    def compute(g: MotionGraph) -> tuple[np.ndarray, np.ndarray]:
        out = _anticipation_frames(g, lead_s)
        for x in out:
            x.flags.writeable = False
        return out

    return graph.derived(("takeoff_anticipation", float(lead_s)), compute)


def _anticipation_frames(graph: MotionGraph, lead_s: float) -> tuple[np.ndarray, np.ndarray]:
    """:func:`anticipation_frames`, computed."""
    a = graph.arrays
    n = len(a["frame_label"])
    jump = graph.label_index("jump")
    if jump is None:
        return np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    air = ~np.asarray(a["frame_contact"]).any(axis=1) & (np.asarray(a["frame_label"]) == jump)
    clip = np.asarray(a["frame_clip"])
    # a flight starts at f when f … f + FLIGHT_FRAMES - 1 fly, in one clip
    start = air.copy()
    for k in range(1, FLIGHT_FRAMES):
        start[:-k] &= air[k:] & (clip[k:] == clip[:-k])
        start[n - k:] = False
    # frames to the next flight start in the same clip (a backward scan over starts)
    lead = max(1, round(lead_s * graph.fps))
    idx = np.where(start, np.arange(n), n + lead + 1)
    nxt = np.minimum.accumulate(idx[::-1])[::-1]
    ahead = nxt - np.arange(n)
    same_clip = clip[np.minimum(nxt, n - 1)] == clip
    anticipation = (~air & (ahead <= lead) & same_clip
                    & (np.asarray(a["frame_label"]) == jump))
    return anticipation, air


def hurried_frames(graph: MotionGraph, lead_s: float = LEAD_S) -> np.ndarray:
    """(F,) bool: the frames a wanted jump plays quicker: its anticipation
    (:func:`anticipation_frames`) and the still stances of the "jump" and "stop" labels
    (root slower than :data:`STILL_M_S` across the floor and :data:`STILL_RISE_M_S` up or
    down, a foot on the ground)."""
    a = graph.arrays
    anticipation, flying = anticipation_frames(graph, lead_s)
    labels = [graph.label_index(n) for n in ("jump", "stop")]
    labels = [x for x in labels if x is not None]
    root = np.asarray(a["frame_root"], dtype=np.float64)
    clip = np.asarray(a["frame_clip"])
    step = np.zeros_like(root)
    step[1:] = (root[1:] - root[:-1]) * graph.fps
    first = np.ones(len(clip), dtype=bool)
    first[1:] = clip[1:] != clip[:-1]
    step[first] = np.nan  # a clip's first frame: judged by the step to its second
    nxt = np.roll(step, -1, axis=0)
    step[first] = nxt[first]
    step = np.nan_to_num(step, nan=np.inf)
    still = ((np.hypot(step[:, 0], step[:, 2]) < STILL_M_S) & (np.abs(step[:, 1]) < STILL_RISE_M_S)
             & np.isin(np.asarray(a["frame_label"]), labels)
             & np.asarray(a["frame_contact"]).any(axis=1))
    return anticipation | (still & ~flying)


class TakeoffHurry:
    """The playback rate of each tick: ``rate`` on the frames of :func:`hurried_frames`
    while a jump is wanted (until its takeoff), 1 otherwise, eased.

    Parameters
    ----------
    graph : MotionGraph
    rate : float
        The anticipation's playback rate (1: the data's timing).
    """

    def __init__(self, graph: MotionGraph, rate: float) -> None:
        a = graph.arrays
        self._kind = np.asarray(a["edge_kind"])
        self._frame = np.asarray(a["edge_frame"], dtype=np.int64)
        trans_dst = np.asarray(a["trans_dst"], dtype=np.int64)
        moved = (self._kind != 0) & (len(trans_dst) > 0)
        which = np.clip(np.asarray(a["edge_transition"], dtype=np.int64), 0,
                        max(len(trans_dst) - 1, 0))
        #: (E,) the first frame a transition blends into (a clip edge's own first frame)
        self._dst = np.where(moved, trans_dst[which] if len(trans_dst) else 0, self._frame)
        self._fps = graph.fps
        self._anticipation, self._flying = anticipation_frames(graph)
        hurried = hurried_frames(graph)
        count = np.concatenate([[0], np.cumsum(hurried)])
        n = np.asarray(a["edge_length"], dtype=np.int64)
        f0 = np.minimum(self._frame, len(hurried) - n)
        d0 = np.minimum(self._dst, len(hurried) - n)
        #: (F,) frames a wanted jump hurries, and (E,) blends it hurries (every frame of
        #: both sides hurried)
        self._hurried = hurried
        self._blend_ok = ((self._kind != 0) & (count[f0 + n] - count[f0] == n)
                          & (count[d0 + n] - count[d0] == n))
        #: (E,) switching transitions: they play their destination's frames alone
        self._switch = switch_edges(graph)
        self._target = float(rate)
        #: a jump is wanted and has not left the ground yet
        self.armed = False
        #: the rate last returned
        self.rate = 1.0

    def step(self, edge: int, edge_time: float, jump_wanted: bool, dt: float) -> float:
        """The rate to play this tick's ``dt`` at.

        Parameters
        ----------
        edge : int
            The edge playing.
        edge_time : float
            Seconds into it.
        jump_wanted : bool
            A Space press has not reached its jump edge yet.
        dt : float
            The tick, seconds.
        """
        p = int(edge_time * self._fps)
        clip_edge = self._kind[edge] == 0
        frame = (self._frame[edge] if clip_edge else self._dst[edge]) + p
        frame = min(frame, len(self._flying) - 1)
        if jump_wanted:
            self.armed = True
        if self._flying[frame] or not (jump_wanted or self._anticipation[frame]):
            self.armed = False
        own = clip_edge or self._switch[edge]  # the frames played are the stored ones
        quick = self._hurried[frame] if own else self._blend_ok[edge]
        want = self._target if self.armed and quick else 1.0
        self.rate = want + (self.rate - want) * math.exp(-dt / EASE_S)
        if abs(self.rate - want) < 1e-4:
            self.rate = want  # eased in: play exactly at the rate
        return self.rate
