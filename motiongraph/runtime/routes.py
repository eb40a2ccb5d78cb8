"""Quickest routes over the baked graph: one reverse Dijkstra from a set of goal nodes."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


def quickest_routes(
    src: np.ndarray, dst: np.ndarray, price: np.ndarray, goal: np.ndarray,
    goal_hop: np.ndarray | None = None, goal_cost: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each node's cheapest way to a goal node: one reverse Dijkstra over the edges
    (:func:`scipy.sparse.csgraph.dijkstra` from all goal nodes at once).

    Parameters
    ----------
    src, dst : (E,) int
        Edge ends.
    price : (E,) float
        Positive edge costs.
    goal : (N,) bool
        Goal nodes (cost 0).
    goal_hop : (N,) int, optional
        The first edge to report at goal nodes (default -1: none).
    goal_cost : (N,) float, optional
        What finishing at each goal node costs (non-negative; default 0). A goal node
        whose way on to another goal is cheaper than its own finish routes on, and its
        hop is that way's first edge.

    Returns
    -------
    cost : (N,) float64
        Inf where no goal is reachable.
    hop : (N,) int64
        First edge of the cheapest route (of parallel edges, the cheapest, then the lowest
        index); at goal nodes ``goal_hop`` (or -1).
    order : (M,) int64
        The nodes that reach a goal, cheapest first, so that a node's next node always
        comes before it.
    """
    n = len(goal)
    src = np.asarray(src, dtype=np.int64)
    dst = np.asarray(dst, dtype=np.int64)
    price = np.asarray(price, dtype=np.float64)
    hop = np.full(n, -1, dtype=np.int64) if goal_hop is None else np.array(goal_hop, np.int64)
    cost = np.full(n, np.inf)
    goals = np.flatnonzero(goal)
    if not len(goals):
        return cost, hop, np.zeros(0, dtype=np.int64)
    # of parallel edges keep the cheapest (then the lowest index): a sparse matrix would sum
    # them
    edge = np.lexsort((np.arange(len(src)), price, dst, src))
    key = src[edge] * n + dst[edge]
    first = np.ones(len(edge), dtype=bool)
    first[1:] = key[1:] != key[:-1]
    edge, key = edge[first], key[first]
    if goal_cost is None:
        reverse = csr_matrix((price[edge], (dst[edge], src[edge])), shape=(n, n))
        cost, pred = dijkstra(reverse, directed=True, indices=goals, min_only=True,
                              return_predecessors=True)[:2]
        routed = (pred >= 0) & ~np.asarray(goal, dtype=bool)
    else:
        # one source node n with an edge to each goal priced by its finish (shifted by 1:
        # a sparse matrix drops explicit zeros)
        finish = np.asarray(goal_cost, dtype=np.float64)[goals] + 1.0
        rows = np.concatenate([dst[edge], np.full(len(goals), n)])
        cols = np.concatenate([src[edge], goals])
        reverse = csr_matrix((np.concatenate([price[edge], finish]), (rows, cols)),
                             shape=(n + 1, n + 1))
        cost, pred = dijkstra(reverse, directed=True, indices=n, return_predecessors=True)
        cost, pred = cost[:n] - 1.0, pred[:n]
        routed = (pred >= 0) & (pred != n)
    u = np.flatnonzero(routed)
    hop[u] = edge[np.searchsorted(key, u * n + pred[u])]
    finite = np.flatnonzero(np.isfinite(cost))
    order = finite[np.argsort(cost[finite], kind="stable")]
    return cost, hop, order


def flight_edges(arrays: Mapping[str, np.ndarray], min_frames: int = 3,
                 label: int | None = None) -> np.ndarray:
    """(E,) bool: edges of a baked graph with a flight phase, both feet off the ground for
    at least ``min_frames`` consecutive frames (the source's, and for a transition also
    the destination's). This is what tells a jump from the standing frames that the same
    jump clip starts and ends with.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        A graph's arrays (``MotionGraph.arrays``): ``frame_contact``, ``edge_frame``,
        ``edge_length``, ``edge_kind``, ``edge_transition``, ``trans_dst`` (and
        ``frame_label`` with ``label``).
    label : int, optional
        Only frames of this label index fly: a jump's flight, not the few frames of a
        walking or running stride with no foot planted (a bridge from walking into a
        jump's takeoff leaves from those and is no flight yet).
    """
    f0 = np.asarray(arrays["edge_frame"], dtype=np.int64)
    n = np.asarray(arrays["edge_length"], dtype=np.int64)
    kind = np.asarray(arrays["edge_kind"])
    trans = np.asarray(arrays["edge_transition"])
    # a span [s, s + n) holds a flight when one of its frames s + min_frames - 1 … s + n - 1
    # is a flying frame
    flying = _flying(arrays, min_frames, label)
    count = np.concatenate([[0], np.cumsum(flying)])

    def holds_flight(start: np.ndarray, length: np.ndarray) -> np.ndarray:
        return count[start + length] > count[np.minimum(start + min_frames - 1,
                                                        start + length)]

    out = holds_flight(f0, n)
    moved = kind != 0  # a transition: its destination frames play too
    b0 = np.asarray(arrays["trans_dst"], dtype=np.int64)[trans[moved]]
    out[moved] |= holds_flight(b0, n[moved])
    return out


def flight_leads(arrays: Mapping[str, np.ndarray], fps: float, min_frames: int = 3,
                 label: int | None = None) -> np.ndarray:
    """(E,) seconds from the start of each edge of a baked graph to the first frame of its
    flight (as :func:`flight_edges` finds flights: both feet off the ground for at least
    ``min_frames`` frames, of label index ``label`` if given; for a crossfade, in either
    side's frames, for a switch in its destination's), at the graph's own rate; inf for an
    edge without a flight.

    A route to a jump is as quick as its takeoff, not as the start of the edge that holds
    the flight: a jump clip's edge from its quiet stance holds the whole crouch too.
    """
    flying = _flying(arrays, min_frames, label)
    f_count = len(flying)
    # next_fly[i]: the least f >= i with flying[f] (f_count: none)
    idx = np.where(flying, np.arange(f_count), f_count)
    next_fly = np.append(np.minimum.accumulate(idx[::-1])[::-1], f_count)
    n = np.asarray(arrays["edge_length"], dtype=np.int64)

    def lead(start: np.ndarray) -> np.ndarray:
        first = next_fly[np.minimum(start + min_frames - 1, f_count)]
        out = np.maximum(first - (min_frames - 1) - start, 0).astype(np.float64) / float(fps)
        out[first >= start + n] = np.inf
        return out

    out = lead(np.asarray(arrays["edge_frame"], dtype=np.int64))
    moved = np.asarray(arrays["edge_kind"]) != 0
    if moved.any():
        trans = np.asarray(arrays["edge_transition"])
        b0 = np.asarray(arrays["edge_frame"], dtype=np.int64).copy()
        b0[moved] = np.asarray(arrays["trans_dst"], dtype=np.int64)[trans[moved]]
        into = lead(b0)
        # a crossfade plays both sides (as flight_edges reads it); a switch its destination
        switch = np.zeros(len(n), dtype=bool)
        switch[moved] = np.asarray(arrays["trans_switch"], dtype=bool)[trans[moved]]
        out = np.where(moved, np.minimum(out, into), out)
        out[switch] = into[switch]
    return out


def _flying(arrays: Mapping[str, np.ndarray], min_frames: int, label: int | None
            ) -> np.ndarray:
    """(F,) bool: frames ``f`` where frames ``f - min_frames + 1 … f`` all have both feet off
    the ground (and are of label index ``label``, if given)."""
    air = ~np.asarray(arrays["frame_contact"]).any(axis=1)
    if label is not None:
        air &= np.asarray(arrays["frame_label"]) == label
    flying = air.copy()
    for k in range(1, min_frames):
        flying[k:] &= air[:-k]
        flying[:k] = False
    return flying
