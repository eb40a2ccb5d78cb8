"""The telemetry stage: what a controller reports about itself (log records, events,
messages for the player, planning time and a ground-speed estimate)."""

from __future__ import annotations

import math

import numpy as np

from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.graph import MotionGraph


class Telemetry:
    """Events, messages, planning time and speed of one controller.

    Parameters
    ----------
    graph : MotionGraph
    root : (3,) float
        The start root position, metres.
    speed_smoothing_s : float
        Time constant of the speed estimate, seconds.
    """

    def __init__(self, graph: MotionGraph, root: np.ndarray, speed_smoothing_s: float) -> None:
        self.graph = graph
        self._labels = graph.labels
        self.speed_smoothing_s = speed_smoothing_s
        #: (time s, name) of "target", "arrived", "standing" and "jump", in order
        self.events: list[tuple[float, str]] = []
        #: notes for the player, to be shown and cleared by the caller
        self.messages: list[str] = []
        #: wall-clock ms of search and planning this tick
        self.search_ms = 0.0
        #: wall-clock ms of the last click's A* (both searches, over all its slices)
        self.last_plan_ms = 0.0
        #: smoothed ground speed, m/s
        self.speed = 0.0
        self._last_root = np.array(root, dtype=float)

    def event(self, t: float, name: str) -> None:
        """Record event ``name`` at time ``t`` (seconds)."""
        self.events.append((t, name))

    def update_speed(self, root: np.ndarray, dt: float) -> None:
        """Fold the root's move since the last tick (``dt`` seconds ago) into the speed."""
        last = self._last_root
        d = math.hypot(root[0] - last[0], root[2] - last[2])
        inst = d / dt if dt > 0 else 0.0
        self.speed += (inst - self.speed) * min(1.0, dt / self.speed_smoothing_s)
        self._last_root = root.copy()

    def record(self, t: float, root: np.ndarray, heading: float, wanted: float | None,
               target: tuple[float, float] | None, standing: bool, edge: int,
               frame: int) -> dict:
        """One tick's log entry (JSON-serialisable).

        Parameters
        ----------
        t : float, seconds
        root : (3,) metres
        heading : float, radians
        wanted : float or None, radians
        target : (x, z) metres or None
        standing : bool
        edge, frame : int
            The edge playing and the stored frame at the playhead.
        """
        a = self.graph.arrays
        clip, src = self.graph.clip_of_frame(frame)
        return {
            "t": round(t, 6),
            "root": [round(float(x), 6) for x in root],
            "heading": round(math.degrees(heading), 4),
            "wanted_heading": None if wanted is None else round(math.degrees(wanted), 4),
            "target": None if target is None else [round(v, 6) for v in target],
            "speed": round(self.speed, 4),
            "gait": "idle" if standing else self._labels[int(a["edge_label"][edge])],
            "edge": edge,
            "in_transition": bool(a["edge_kind"][edge] != CLIP),
            "clip": clip,
            "frame": round(src, 3),
            "search_ms": round(self.search_ms, 4),
        }
