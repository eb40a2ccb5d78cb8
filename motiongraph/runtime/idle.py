"""Standing still: the graph's standing loop and the quickest way into it from anywhere.

A motion graph has no pause: every node needs a next edge. A character can still stand when
the graph holds a *loop of standing edges*, edges where the root barely moves, so that
playing them one after another is an idle. On the bundled data such a loop exists among the
standing frames around the jumps; the stop clips lead into it.

:func:`idle_routes` finds that loop (the largest strongly connected set of standing edges)
and, by one reverse Dijkstra, each node's quickest route into it, with where that route
ends (a planar transform in the node's frame). The planner uses the routes to end a
click-to-go walk standing at the target, and the controller to idle once it is there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from motiongraph.core import planar
from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.routes import quickest_routes

#: Standing: the root moves slower than this along the whole edge, m/s ...
STAND_SPEED_M_S = 0.2
#: ... and its height varies less than this, metres (no crouch, no flight).
STAND_RISE_M = 0.05
#: A route into the loop prices non-standing jump edges at this many seconds per second, so
#: that stopping walks into a stop clip rather than jumping.
JUMP_PENALTY = 5.0

#: Time step of the route tracks (see :attr:`IdleRoutes.track`), seconds.
TRACK_DT_S = 0.05


@dataclass(frozen=True)
class IdleRoutes:
    """The standing loop and the routes into it.

    Attributes
    ----------
    edge : (E,) bool
        Edges of the standing loop (both ends in it, standing).
    node : (N,) bool
        Nodes of the standing loop.
    hop : (N,) int64
        First edge of the quickest route into the loop; -1 at loop nodes.
    time_s : (N,) float64
        Duration of that route, seconds (0 at loop nodes).
    cost_s : (N,) float64
        Its price: time, with non-standing jump edges at :data:`JUMP_PENALTY`.
    end : (N, 3) float64
        Planar transform (turn, dx, dz) from the node's frame to the frame where the route
        enters the loop, radians and metres.
    track : (N, K, 2) float64 or RouteTracks
        Root floor position (x, z) along the route in the node's frame, metres, at times
        ``TRACK_DT_S · (1 … K)``; after the route ends, its end. ``track[node]`` is that
        node's (K, 2) track (a :class:`RouteTracks` makes it on first use).
    """

    edge: np.ndarray
    node: np.ndarray
    hop: np.ndarray
    time_s: np.ndarray
    cost_s: np.ndarray
    end: np.ndarray
    track: np.ndarray

    def route(self, graph_dst: np.ndarray, node: int) -> list[int]:
        """Edges from ``node`` into the loop (empty at a loop node)."""
        out = []
        while not self.node[node] and self.hop[node] >= 0 and len(out) < len(self.hop):
            e = int(self.hop[node])
            out.append(e)
            node = int(graph_dst[e])
        return out

    def stand(self, graph: MotionGraph, node: int, seconds: float) -> list[int]:
        """Edges of the loop from its node ``node`` lasting at least ``seconds`` (fewer
        where the loop ends): at each node the loop edge whose root moves least (the
        lowest edge index of equals)."""
        a = graph.arrays
        delta, dur, dst = a["edge_delta"], a["edge_duration"], a["edge_dst"]
        out: list[int] = []
        t = 0.0
        while t < seconds:
            edges = [int(e) for e in graph.out_edges(node) if self.edge[e]]
            if not edges:
                break
            e = min(edges, key=lambda i: (math.hypot(delta[i][1], delta[i][2]), i))
            out.append(e)
            t += float(dur[e])
            node = int(dst[e])
        return out


def standing_edges(a: Mapping[str, np.ndarray]) -> np.ndarray:
    """(E,) bool: edges along which the character stands (see :data:`STAND_SPEED_M_S`)."""
    samples = np.asarray(a["edge_samples"], dtype=np.float64)  # (E, S, 2) at 1/S … S/S
    dur = np.asarray(a["edge_duration"], dtype=np.float64)
    e_count, s_count = samples.shape[:2]
    path = np.concatenate([np.zeros((e_count, 1, 2)), samples], axis=1)
    step = np.linalg.norm(np.diff(path, axis=1), axis=2).max(axis=1)
    speed = step / np.maximum(dur / s_count, 1e-9)
    height = np.asarray(a["frame_root"])[:, 1].astype(np.float64)
    f0 = np.asarray(a["edge_frame"], dtype=np.int64)
    n = np.asarray(a["edge_length"], dtype=np.int64)
    # the height over the edge's frames (one more: where it ends), and for a transition
    # over the destination's frames it blends in too
    low, high = _range_min_max(height, f0, f0 + n + 1)
    moved = np.asarray(a["edge_kind"]) != CLIP
    b0 = np.asarray(a["trans_dst"], dtype=np.int64)[np.asarray(a["edge_transition"])[moved]]
    low_b, high_b = _range_min_max(height, b0, b0 + n[moved])
    low[moved] = np.minimum(low[moved], low_b)
    high[moved] = np.maximum(high[moved], high_b)
    rise = high - low
    return (speed < STAND_SPEED_M_S) & (rise < STAND_RISE_M)


def _range_min_max(x: np.ndarray, start: np.ndarray, stop: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The least and greatest of ``x[start[i]:stop[i]]`` for each i (slices not empty), by
    :func:`numpy.ufunc.reduceat` over interleaved bounds."""
    bounds = np.empty(2 * len(start), dtype=np.int64)
    bounds[0::2], bounds[1::2] = start, np.minimum(stop, len(x))
    padded = np.append(x, x[-1])  # (a bound may be len(x))
    return (np.minimum.reduceat(padded, bounds)[0::2],
            np.maximum.reduceat(padded, bounds)[0::2])


def idle_routes(graph: MotionGraph, labels: Sequence[str]) -> IdleRoutes | None:
    """The standing loop of ``graph`` and the quickest routes into it; None if it has none.
    Computed on first use and kept with the graph.

    Parameters
    ----------
    graph : MotionGraph
    labels : sequence of str
        Label names, indexed by ``edge_label`` (for the jump penalty).
    """
    labels = tuple(labels)
    return graph.derived(("idle_routes", labels), lambda g: _compute(g.arrays, labels))


def _compute(a: Mapping[str, np.ndarray], labels: tuple[str, ...]) -> IdleRoutes | None:
    """The routes of :func:`idle_routes`, computed from a graph's arrays."""
    src = np.asarray(a["edge_src"], dtype=np.int64)
    dst = np.asarray(a["edge_dst"], dtype=np.int64)
    n_nodes = len(np.asarray(a["node_edge_ptr"])) - 1
    stand = standing_edges(a)
    if not stand.any():
        return None
    sel = np.flatnonzero(stand)
    adj = coo_matrix((np.ones(len(sel)), (src[sel], dst[sel])), shape=(n_nodes, n_nodes))
    _, comp = connected_components(adj, directed=True, connection="strong")
    in_cycle = comp[src[sel]] == comp[dst[sel]]  # an edge inside a strong component
    if not in_cycle.any():
        return None
    sizes = np.bincount(comp[src[sel][in_cycle]], minlength=comp.max() + 1)
    loop = int(np.argmax(sizes))
    node = comp == loop
    edge = stand & node[src] & node[dst]
    dur = np.asarray(a["edge_duration"], dtype=np.float64)
    label = np.asarray(a["edge_label"], dtype=np.int64)
    jump = labels.index("jump") if "jump" in labels else -1
    price = dur * np.where((label == jump) & ~stand, JUMP_PENALTY, 1.0)
    cost, hop, order = quickest_routes(src, dst, price, node)
    delta = np.asarray(a["edge_delta"], dtype=np.float64)
    end, time_s = _route_ends(hop, dst, delta, dur, order, n_nodes)
    finite = np.isfinite(time_s)
    k_count = max(1, int(np.ceil(time_s[finite].max() / TRACK_DT_S)) + 1)
    track = RouteTracks(hop, dst, delta, dur, np.asarray(a["edge_samples"], np.float64),
                        k_count)
    return IdleRoutes(edge, node, hop, time_s, cost, end, track)


def _route_ends(hop: np.ndarray, dst: np.ndarray, delta: np.ndarray, dur: np.ndarray,
                order: np.ndarray, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Where each node's route ends ((N, 3) planar transform in the node's frame) and how
    long it takes ((N,) s; inf: no route), a level of routes at a time: the nodes one edge
    from the loop, then two, … (``order``: cheapest first, so a node's next node is done
    before it)."""
    end = np.zeros((n_nodes, 3))
    time_s = np.full(n_nodes, np.inf)
    time_s[order] = 0.0
    depth = np.full(n_nodes, -1, dtype=np.int64)
    routed = order[hop[order] >= 0]
    depth[order[hop[order] < 0]] = 0
    nxt = dst[hop[routed]]
    # a route's length in edges: one more than its next node's (which comes before it)
    depth_l, nxt_l = depth.tolist(), nxt.tolist()
    for v, w in zip(routed.tolist(), nxt_l, strict=True):
        depth_l[v] = depth_l[w] + 1
    depth = np.asarray(depth_l, dtype=np.int64)
    for level in range(1, int(depth.max(initial=0)) + 1):
        v = np.flatnonzero(depth == level)
        e = hop[v]
        w = dst[e]
        end[v] = planar.compose(delta[e], end[w])
        time_s[v] = dur[e] + time_s[w]
    return end, time_s


class RouteTracks:
    """The (N, K, 2) tracks of :attr:`IdleRoutes.track`, each made the first time it is
    asked for (a graph of 30,000 nodes would take seconds and 100 MB for all of them).

    ``tracks[node]`` is the (K, 2) track of ``node``: the root's floor position (x, z) in
    the node's frame along its route into the loop at times ``TRACK_DT_S · (1 … K)``,
    metres, linear between the edges' stored root samples; after the route ends, its end.
    ``tracks[node, k]`` and the like index into it.

    Parameters
    ----------
    hop, dst : (N,) and (E,) int
        The routes' first edges and the edges' ends.
    delta : (E, 3) float64
        Each edge's planar transform from its start to its end.
    dur : (E,) float64
        Edge durations, seconds.
    samples : (E, S, 2) float64
        Root floor positions along each edge at ``1/S … S/S`` of its duration.
    k_count : int
        K.
    """

    def __init__(self, hop: np.ndarray, dst: np.ndarray, delta: np.ndarray, dur: np.ndarray,
                 samples: np.ndarray, k_count: int) -> None:
        self._hop, self._dst, self._delta, self._dur = hop, dst, delta, dur
        self._samples = samples
        self.shape = (len(hop), k_count, 2)
        self._grid = TRACK_DT_S * np.arange(1, k_count + 1)
        self._made: dict[int, np.ndarray] = {}

    def __len__(self) -> int:
        return self.shape[0]

    def __getitem__(self, key: int | tuple) -> np.ndarray:
        node, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        node = int(node)
        track = self._made.get(node)
        if track is None:
            track = self._made[node] = self._make(node)
        return track[rest] if rest else track

    def _make(self, node: int) -> np.ndarray:
        route = []
        v = node
        while self._hop[v] >= 0 and len(route) < len(self._hop):
            e = int(self._hop[v])
            route.append(e)
            v = int(self._dst[e])
        if not route:
            return np.zeros(self.shape[1:])
        edges = np.asarray(route)
        # each edge's start in the node's frame: the transforms composed along the route
        starts = np.zeros((len(edges), 3))
        for i in range(1, len(edges)):
            starts[i] = planar.compose(starts[i - 1], self._delta[edges[i - 1]])
        s_count = self._samples.shape[1]
        dur = self._dur[edges]
        t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
        times = t0[:, None] + dur[:, None] * np.arange(1, s_count + 1) / s_count
        points = planar.apply_xz(starts[:, None, :], self._samples[edges])
        times = np.concatenate([[0.0], times.ravel()])
        points = np.concatenate([np.zeros((1, 2)), points.reshape(-1, 2)])
        return np.column_stack([np.interp(self._grid, times, points[:, 0]),
                                np.interp(self._grid, times, points[:, 1])])
