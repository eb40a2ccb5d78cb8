"""The playhead: the edge playing, the edges queued after it, and where new edges start.

Edges are played as :class:`~motiongraph.runtime.playback.PlacedEdge` segments, built from
clip-space frames kept in a :class:`SegmentCache`. The heading assist's turn is a planar
transform ``adjust`` on top of the segment being played, folded into the next segment's
placement when that starts.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from motiongraph.core import planar
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import (
    EdgeSegment,
    PlacedEdge,
    edge_segment,
    edge_transfer,
    frame_transform,
    place_edge,
    switch_edges,
)


@dataclass
class Tick:
    """The simulation clock shared by the stages: time now and the step, seconds."""

    now: float = 0.0
    dt: float = 1.0 / 60.0


class SegmentCache:
    """Clip-space frames of recently played edges (:func:`edge_segment`), oldest dropped.

    Parameters
    ----------
    graph : MotionGraph
    capacity : int
        Edges kept.
    switch : bool
        Transitions switch at once (for inertialization) instead of crossfading.
    """

    def __init__(self, graph: MotionGraph, capacity: int, switch: bool) -> None:
        self.graph = graph
        self.capacity = capacity
        self.switch = switch
        self._edges: dict[int, EdgeSegment] = {}

    def __contains__(self, edge: int) -> bool:
        return edge in self._edges

    def get(self, edge: int) -> EdgeSegment:
        """The edge's frames, computed on first use."""
        hit = self._edges.get(edge)
        if hit is None:
            hit = edge_segment(self.graph, edge, switch=self.switch)
            if len(self._edges) >= self.capacity:
                del self._edges[next(iter(self._edges))]  # the oldest
            self._edges[edge] = hit
        return hit


class Playhead:
    """Where the walk is: the segment playing, the time into it, and the queued edges.

    Parameters
    ----------
    graph : MotionGraph
    start_edge : int
    world : (3,) float64
        Clip-to-world transform of the start edge.
    cache : SegmentCache
    tick : Tick
    """

    def __init__(self, graph: MotionGraph, start_edge: int, world: np.ndarray,
                 cache: SegmentCache, tick: Tick) -> None:
        self.graph = graph
        self._a = graph.arrays
        self._fps = graph.fps
        self.cache = cache
        self.tick = tick
        self._switch = switch_edges(graph)
        self.segment = place_edge(graph, start_edge, world, cache.get(start_edge))
        #: seconds into the segment's edge
        self.edge_time = 0.0
        #: (3,) planar transform the heading assist has added on top of the segment's world
        self.adjust = np.zeros(3)
        #: edges to play after the segment, in order
        self.queue: list[int] = []
        self._path_key: tuple | None = None
        self._path: np.ndarray = np.zeros((0, 3))

    # -- where the walk is -----------------------------------------------------------------
    def frame_point(self) -> tuple[int, float]:
        """(i0, u): the segment's frame before the playhead and the fraction to the next."""
        q = self.edge_time * self._fps
        i0 = min(int(q), len(self.segment.roots) - 2)
        return i0, q - i0

    def frame_index(self) -> int:
        """The stored frame playing (for logs): a crossfade's source frame, a switch's
        destination frame (the one shown)."""
        a = self._a
        e = self.segment.edge
        p = min(int(self.edge_time * self._fps), int(a["edge_length"][e]) - 1)
        if self._switch[e]:
            return int(a["trans_dst"][a["edge_transition"][e]]) + p
        return int(a["edge_frame"][e]) + p

    def end_state(self, assisted: bool = True) -> tuple[int, np.ndarray]:
        """(node, world floor pose (3,)) where the segment's edge ends: where new edges
        start (``assisted``: with the heading assist's turn so far, as the character will
        be)."""
        a = self._a
        e = self.segment.edge
        node = int(a["edge_dst"][e])
        world = planar.compose(self.segment.world, edge_transfer(self.graph, e))
        if assisted:
            world = planar.compose(self.adjust, world)
        f = int(a["node_frame"][node])
        return node, planar.compose(world, frame_transform(self.graph, f))

    def time_to_node(self) -> float:
        """Absolute time, seconds, at which the segment's edge ends (where plans start)."""
        n = float(self._a["edge_length"][self.segment.edge])
        return self.tick.now + max(n / self._fps - self.edge_time, 0.0)

    # -- moving on -------------------------------------------------------------------------
    def advance(self, dt: float, choose: Callable[[], int],
                started: Callable[[PlacedEdge], None]) -> None:
        """Play ``dt`` seconds on; at each edge's end ``choose()`` the next one (with the
        playhead still on the ending edge), place it, and report it to ``started``."""
        a = self._a
        self.edge_time += dt
        while self.edge_time * self._fps >= a["edge_length"][self.segment.edge] - 1e-9:
            self.edge_time -= a["edge_length"][self.segment.edge] / self._fps
            seg = self.segment
            nxt = choose()
            world = planar.compose(
                self.adjust, planar.compose(seg.world, edge_transfer(self.graph, seg.edge))
            )
            self.adjust = np.zeros(3)
            self.segment = place_edge(self.graph, nxt, world, self.cache.get(nxt))
            started(self.segment)

    def prefetch(self, edges: int) -> None:
        """Prepare the clip-space frames of the next ``edges`` queued edges, if not yet
        cached: at most one edge a tick, so that the tick an edge starts on only places it."""
        for e in self.queue[:edges]:
            if e not in self.cache:
                self.cache.get(int(e))
                return

    def planned_path(self, edges: int) -> np.ndarray | None:
        """(P, 3) world floor points of the first ``edges`` queued edges, or None."""
        if not self.queue:
            return None
        # drawn every frame, but it changes only with the plan or the edge being played;
        # the assist's turn (which changes every tick while turning) is applied afterwards
        key = (self.segment, tuple(self.queue[:edges]))
        if self._path_key != key:
            a = self._a
            _, pose = self.end_state(assisted=False)
            pts = [np.array([pose[1], 0.0, pose[2]])]
            for e in self.queue[:edges]:
                xz = planar.apply_xz(pose, a["edge_samples"][e].astype(np.float64))
                pts.extend(np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]]))
                pose = planar.compose(pose, a["edge_delta"][e])
            self._path_key, self._path = key, np.array(pts)
        if not self.adjust.any():
            return self._path
        return planar.apply(self.adjust, self._path)
