"""The policies the tools bake: the steering weights of a default controller on the graph
just baked (walking, and running with Shift held) and its click-to-go planner's go-to
policy, for ``mgbuild`` and for the default graph ``mgplay`` builds into the cache folder.

The weights and the routes into the standing loop come from the runtime
(:func:`motiongraph.runtime.control.steerpolicy.steering_weight_sets`,
:func:`motiongraph.runtime.control.planning.plan_weights`,
:func:`motiongraph.runtime.idle.idle_routes`), the solves from the build side
(:mod:`motiongraph.build.policy`, :mod:`motiongraph.build.gotopolicy`); this module, above
both, joins them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from motiongraph.build.gotopolicy import GotoCosts, GotoProblem, StopRoutes
from motiongraph.build.policy import DEFAULT_BINS, SteerCosts
from motiongraph.core import planar

#: The packages whose code decides the baked weights (the controller's defaults, the
#: navigator's label prices) or the solve: the default graph's cache key includes them.
POLICY_PACKAGES = ("runtime",)

#: The name under which the go-to problem is passed to the build (one policy, not a weight
#: set of steering).
GOTO_NAME = "goto"


def goto_problem(graph: Any) -> GotoProblem | None:
    """The go-to problem of a default controller on ``graph`` (a
    :class:`~motiongraph.runtime.graph.MotionGraph`): its planner's weights and goal radius
    and the graph's routes into the standing loop; None if the graph cannot stand."""
    from motiongraph.runtime.astar import FINISH_REST_WEIGHT
    from motiongraph.runtime.control.params import ControllerParams
    from motiongraph.runtime.control.planning import plan_weights
    from motiongraph.runtime.idle import TRACK_DT_S, idle_routes

    idle = idle_routes(graph, graph.labels)
    if idle is None:
        return None
    p = ControllerParams()
    w = plan_weights(graph, p)
    track = route_tracks(graph.arrays, idle.hop, idle.track.shape[1], TRACK_DT_S)
    stops = StopRoutes(np.ascontiguousarray(idle.end[:, 1:]), idle.time_s.copy(), track,
                       TRACK_DT_S)
    costs = GotoCosts(w.transition_weight, w.label_cost,
                      p.arrive_radius_m * p.plan_radius_share, FINISH_REST_WEIGHT)
    return GotoProblem(costs, stops)


def route_tracks(arrays: Mapping[str, np.ndarray], hop: np.ndarray, steps: int,
                 dt: float) -> np.ndarray:
    """Every node's track along its route into the standing loop at once: what
    :attr:`motiongraph.runtime.idle.IdleRoutes.track` gives node by node (the root's floor
    position in the node's frame at times ``dt · (1 … steps)``, linear between the edges'
    root samples; after the route ends, its end; zeros where there is no route).

    Parameters
    ----------
    arrays : mapping
        ``edge_dst``, ``edge_delta``, ``edge_duration``, ``edge_samples`` (E, S, 2).
    hop : (N,) int
        Each node's first edge of its route; -1 at the loop and where there is none.
    steps : int
    dt : float
        Seconds.

    Returns
    -------
    (N, steps, 2) float64

    Notes
    -----
    A node's route is its first edge and then its next node's route: the routes are built
    a level at a time (one edge from the loop, then two, …) as padded rows of (time,
    point) samples, interpolated linearly as ``np.interp`` does. The points agree with the
    runtime's to rounding (its transforms compose in the other order).
    """
    dst = np.asarray(arrays["edge_dst"], dtype=np.int64)
    delta = np.asarray(arrays["edge_delta"], dtype=np.float64)
    dur = np.asarray(arrays["edge_duration"], dtype=np.float64)
    samples = np.asarray(arrays["edge_samples"], dtype=np.float64)
    hop = np.asarray(hop, dtype=np.int64)
    n_nodes, per_edge = len(hop), samples.shape[1]
    nxt = np.where(hop >= 0, dst[np.maximum(hop, 0)], -1)
    depth = np.where(hop < 0, 0, -1)
    while True:  # a route's length in edges: one more than its next node's
        todo = np.flatnonzero((depth < 0) & (depth[np.maximum(nxt, 0)] >= 0) & (nxt >= 0))
        if not len(todo):
            break
        depth[todo] = depth[nxt[todo]] + 1
    depth[depth < 0] = 0  # (no route: a track of zeros, like the loop's)
    cols = int(depth.max(initial=0)) * per_edge + 1  # the start, then each edge's samples
    # padding after a route's last sample: its end, at times a microsecond apart
    times = np.broadcast_to(1e-6 * np.arange(cols), (n_nodes, cols)).copy()
    points = np.zeros((n_nodes, cols, 2))
    frac = np.arange(1, per_edge + 1) / per_edge
    for level in range(1, int(depth.max(initial=0)) + 1):
        v = np.flatnonzero(depth == level)
        e, w = hop[v], nxt[v]
        times[v, 1: per_edge + 1] = dur[e, None] * frac
        times[v, per_edge + 1:] = dur[e, None] + times[w, 1: cols - per_edge]
        points[v, 1: per_edge + 1] = samples[e]
        points[v, per_edge + 1:] = planar.apply_xz(delta[e, None, :],
                                                   points[w, 1: cols - per_edge])
    # after a route's last sample, that sample (as np.interp holds it past the end)
    last = depth * per_edge
    pad = np.arange(cols)[None, :] > last[:, None]
    points[pad] = np.broadcast_to(points[np.arange(n_nodes), last][:, None, :],
                                  points.shape)[pad]
    # each row ends with its end once more, late enough for every query
    span = max(float(times[:, -1].max()), dt * steps) + 1.0
    xp = np.concatenate([times, np.full((n_nodes, 1), span - 0.5)], axis=1)
    fp = np.concatenate([points, points[:, -1:]], axis=1)
    x = np.broadcast_to(dt * np.arange(1, steps + 1), (n_nodes, steps))
    # the sample before each query: one search over all rows, each row's times moved into
    # an interval of its own; then np.interp's own formula in the row's times
    offset = span * np.arange(n_nodes)[:, None]
    j = np.searchsorted((xp + offset).ravel(), (x + offset).ravel(), side="right") - 1
    j = j.reshape(n_nodes, steps)
    j -= (xp.shape[1] * np.arange(n_nodes))[:, None]
    j = np.minimum(j, xp.shape[1] - 2)
    rows = np.arange(n_nodes)[:, None]
    t0, t1 = xp[rows, j], xp[rows, j + 1]
    p0, p1 = fp[rows, j], fp[rows, j + 1]
    slope = (p1 - p0) / (t1 - t0)[..., None]
    return slope * (x - t0)[..., None] + p0


def policy_request(bins: int = DEFAULT_BINS, goto: bool = False
                   ) -> Callable[[Mapping[str, np.ndarray], Mapping[str, Any]],
                                 dict[str, SteerCosts | GotoProblem]]:
    """The build's policy request (``build(policies=...)``): the steering weights of a
    controller with the default settings on the baked graph, solved with ``bins`` heading
    bins, and (``goto``) its go-to policy (off by default: 2–4 s and 9 MB more on the
    bundled set, which takes the default build past 10 s)."""
    from motiongraph.runtime.control.steerpolicy import steering_weight_sets
    from motiongraph.runtime.graph import MotionGraph

    def request(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
                ) -> dict[str, SteerCosts | GotoProblem]:
        graph = MotionGraph.from_arrays(arrays, meta)
        out: dict[str, SteerCosts | GotoProblem] = {
            name: SteerCosts(w.transition_weight, w.label_cost, w.horizon_s,
                             w.heading_weight, bins)
            for name, w in steering_weight_sets(graph).items()}
        problem = goto_problem(graph) if goto else None
        if problem is not None:
            out[GOTO_NAME] = problem
        return out

    return request


def default_graph_with_policies(rebuild: bool = False,
                                announce: Callable[[str], None] | None = None) -> Path:
    """The cached default graph with the default steering policies baked in, built first
    when needed (:func:`motiongraph.build.cache.default_graph`). The go-to policy is left
    out: it would take the first start's build past 10 s (``mgbuild --goto-policy`` bakes
    it). The cache key names the policies and this module's code."""
    from motiongraph.build.cache import default_graph, source_digest
    from motiongraph.core.graphfile import file_sha256

    tag = (f"bins {DEFAULT_BINS} steer {file_sha256(Path(__file__))[:16]} "
           + source_digest(packages=POLICY_PACKAGES))
    return default_graph(rebuild, announce, policies=policy_request(), policy_tag=tag)
