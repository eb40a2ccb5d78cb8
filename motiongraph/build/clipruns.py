"""Clip runs: walks of a graph's own edges that play a clip on for a while, taken by the
go-to solve (:mod:`motiongraph.build.gotopolicy`) as actions of their own."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from motiongraph.core import planar
from motiongraph.core.graphschema import CLIP


def clip_runs(arrays: Mapping[str, np.ndarray], price: np.ndarray, seconds: float,
              first: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Walks that play a clip on (its clip edges only) until they have lasted ``seconds``:
    from every node whose clip goes on, or, with ``first``, after each of those edges
    that is shorter. They are sequences of the graph's own edges, which the solve takes
    as more actions so that a sweep carries values a second along a clip, and
    over a short transition and the clip after it, instead of one edge at a time (the
    fixed point is that of the single edges, up to the interpolation a run skips).

    Parameters
    ----------
    arrays : mapping
        ``node_edge_ptr``, ``edge_dst``, ``edge_kind``, ``edge_delta``, ``edge_duration``.
    price : (E,) float
        Each edge's cost, seconds.
    seconds : float
    first : (M,) int, optional
        Edges to start with.

    Returns
    -------
    src, dst : (R,) int64
    delta : (R, 3) float64
        The composed planar transforms.
    cost : (R,) float64
        Summed prices.
    """
    ptr = np.asarray(arrays["node_edge_ptr"], dtype=np.int64)
    dst = np.asarray(arrays["edge_dst"], dtype=np.int64)
    kind = np.asarray(arrays["edge_kind"])
    delta = np.asarray(arrays["edge_delta"], dtype=np.float64)
    duration = np.asarray(arrays["edge_duration"], dtype=np.float64)
    n_nodes = len(ptr) - 1
    clip_edge = np.full(n_nodes, -1, dtype=np.int64)
    src = np.repeat(np.arange(n_nodes), np.diff(ptr))
    on_clip = np.flatnonzero(kind == CLIP)
    clip_edge[src[on_clip[::-1]]] = on_clip[::-1]  # the first clip edge of each node
    if first is None:
        start = np.flatnonzero(clip_edge >= 0)
        node = start.copy()
        pose = np.zeros((len(start), 3))
        t = np.zeros(len(start))
        cost = np.zeros(len(start))
    else:
        first = np.asarray(first, dtype=np.int64)
        first = first[duration[first] < seconds - 1e-9]
        start, node = src[first], dst[first].copy()
        pose, t, cost = delta[first].copy(), duration[first].copy(), price[first].copy()
    going = np.ones(len(start), dtype=bool)
    while going.any():
        e = clip_edge[node]
        going &= (e >= 0) & (t < seconds - 1e-9)
        i = np.flatnonzero(going)
        e = e[i]
        pose[i] = planar.compose(pose[i], delta[e])
        t[i] += duration[e]
        cost[i] += price[e]
        node[i] = dst[e]
    done = t >= seconds - 1e-9  # (a clip that ends sooner gives no run)
    return start[done], node[done], pose[done], cost[done]
