"""Quickest routes over the baked graph: one reverse Dijkstra from a set of goal nodes."""

from __future__ import annotations

import heapq
from collections.abc import Mapping

import numpy as np


def quickest_routes(
    src: np.ndarray, dst: np.ndarray, price: np.ndarray, goal: np.ndarray,
    goal_hop: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Each node's cheapest way to a goal node: one reverse Dijkstra over the edges.

    Parameters
    ----------
    src, dst : (E,) int
        Edge ends.
    price : (E,) float
        Non-negative edge costs.
    goal : (N,) bool
        Goal nodes (cost 0).
    goal_hop : (N,) int, optional
        The first edge to report at goal nodes (default -1: none).

    Returns
    -------
    cost : (N,) float64
        Inf where no goal is reachable.
    hop : (N,) int64
        First edge of the cheapest route; at goal nodes ``goal_hop`` (or -1).
    order : list of int
        Nodes in the order they were settled (cheapest first), so that a node's next node
        always comes before it.
    """
    n = len(goal)
    cost = np.full(n, np.inf)
    hop = np.full(n, -1, dtype=np.int64) if goal_hop is None else np.array(goal_hop, np.int64)
    incoming: list[list[int]] = [[] for _ in range(n)]
    for e, d in enumerate(dst.tolist()):
        incoming[d].append(e)
    src_l, price_l = src.tolist(), np.asarray(price, dtype=np.float64).tolist()
    heap = [(0.0, int(v)) for v in np.flatnonzero(goal)]
    cost[goal] = 0.0
    heapq.heapify(heap)
    order: list[int] = []
    while heap:
        d, v = heapq.heappop(heap)
        if d > cost[v]:
            continue
        order.append(v)
        for e in incoming[v]:
            u = src_l[e]
            nd = d + price_l[e]
            if nd < cost[u]:
                cost[u] = nd
                hop[u] = e
                heapq.heappush(heap, (nd, u))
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
    air = ~np.asarray(arrays["frame_contact"]).any(axis=1)
    if label is not None:
        air &= np.asarray(arrays["frame_label"]) == label
    f0 = np.asarray(arrays["edge_frame"])
    n = np.asarray(arrays["edge_length"])
    kind = np.asarray(arrays["edge_kind"])
    trans = np.asarray(arrays["edge_transition"])
    dst = np.asarray(arrays["trans_dst"])
    out = np.zeros(len(f0), dtype=bool)
    for e in range(len(f0)):
        spans = [air[f0[e] : f0[e] + n[e]]]
        if kind[e] != 0:  # a transition: its destination frames play too
            spans.append(air[dst[trans[e]] : dst[trans[e]] + n[e]])
        for s in spans:
            run = 0
            for flying in s:
                run = run + 1 if flying else 0
                if run >= min_frames:
                    out[e] = True
                    break
    return out
