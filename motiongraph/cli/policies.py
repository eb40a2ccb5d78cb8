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
    track = np.stack([idle.track[n] for n in range(graph.num_nodes)])
    stops = StopRoutes(np.ascontiguousarray(idle.end[:, 1:]), idle.time_s.copy(), track,
                       TRACK_DT_S)
    costs = GotoCosts(w.transition_weight, w.label_cost,
                      p.arrive_radius_m * p.plan_radius_share, FINISH_REST_WEIGHT)
    return GotoProblem(costs, stops)


def policy_request(bins: int = DEFAULT_BINS, goto: bool = False
                   ) -> Callable[[Mapping[str, np.ndarray], Mapping[str, Any]],
                                 dict[str, SteerCosts | GotoProblem]]:
    """The build's policy request (``build(policies=...)``): the steering weights of a
    controller with the default settings on the baked graph, solved with ``bins`` heading
    bins, and (``goto``) its go-to policy (off by default: it costs the bundled build
    about 25 s more)."""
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
    out: its solve would make the first start some 30 s longer (``mgbuild --goto-policy``
    bakes it)."""
    from motiongraph.build.cache import default_graph, source_digest

    tag = f"bins {DEFAULT_BINS} " + source_digest(packages=POLICY_PACKAGES)
    return default_graph(rebuild, announce, policies=policy_request(), policy_tag=tag)
