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
    track : (N, K, 2) float64
        Root floor position (x, z) along the route in the node's frame, metres, at times
        ``TRACK_DT_S · (1 … K)``; after the route ends, its end.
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


def standing_edges(a: Mapping[str, np.ndarray]) -> np.ndarray:
    """(E,) bool: edges along which the character stands (see :data:`STAND_SPEED_M_S`)."""
    samples = np.asarray(a["edge_samples"], dtype=np.float64)  # (E, S, 2) at 1/S … S/S
    dur = np.asarray(a["edge_duration"], dtype=np.float64)
    e_count, s_count = samples.shape[:2]
    path = np.concatenate([np.zeros((e_count, 1, 2)), samples], axis=1)
    step = np.linalg.norm(np.diff(path, axis=1), axis=2).max(axis=1)
    speed = step / np.maximum(dur / s_count, 1e-9)
    height = np.asarray(a["frame_root"])[:, 1]
    f0 = np.asarray(a["edge_frame"])
    n = np.asarray(a["edge_length"])
    kind = np.asarray(a["edge_kind"])
    trans = np.asarray(a["edge_transition"])
    rise = np.empty(e_count)
    for e in range(e_count):
        h = height[f0[e] : f0[e] + n[e] + 1]
        if kind[e] != CLIP:
            b0 = int(a["trans_dst"][trans[e]])
            h = np.concatenate([h, height[b0 : b0 + n[e]]])
        rise[e] = np.ptp(h)
    return (speed < STAND_SPEED_M_S) & (rise < STAND_RISE_M)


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
    # where each route ends, in the node's frame: settled in order of cost, so a node's
    # next node is always done before it
    end = np.zeros((n_nodes, 3))
    time_s = np.zeros(n_nodes)
    delta = np.asarray(a["edge_delta"], dtype=np.float64)
    samples = np.asarray(a["edge_samples"], dtype=np.float64)
    s_count = samples.shape[1]
    # the root's path along each route as (t, x, z) points, the next node's path appended
    paths: dict[int, np.ndarray] = {}
    for v in order:
        e = hop[v]
        if e < 0:
            paths[v] = np.zeros((1, 3))
            continue
        w = int(dst[e])
        end[v] = planar.compose(delta[e], end[w])
        time_s[v] = dur[e] + time_s[w]
        t_e = dur[e] * np.arange(1, s_count + 1) / s_count
        rest = paths[w]
        moved = planar.apply_xz(delta[e], rest[1:, 1:])
        paths[v] = np.concatenate([
            np.zeros((1, 3)),
            np.column_stack([t_e, samples[e]]),
            np.column_stack([rest[1:, 0] + dur[e], moved]),
        ])
    time_s[~np.isfinite(cost)] = np.inf
    finite = np.isfinite(time_s)
    k_count = max(1, int(np.ceil(time_s[finite].max() / TRACK_DT_S)) + 1)
    grid = TRACK_DT_S * np.arange(1, k_count + 1)
    track = np.zeros((n_nodes, k_count, 2))
    for v, path in paths.items():
        track[v, :, 0] = np.interp(grid, path[:, 0], path[:, 1])
        track[v, :, 1] = np.interp(grid, path[:, 0], path[:, 2])
    return IdleRoutes(edge, node, hop, time_s, cost, end, track)
