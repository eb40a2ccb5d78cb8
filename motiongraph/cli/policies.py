"""The steering policies the tools bake: the weights of a default controller on the graph
just baked (walking, and running with Shift held), for ``mgbuild`` and for the default graph
``mgplay`` builds into the cache folder.

The weights come from the runtime (:func:`motiongraph.runtime.control.steerpolicy.
steering_weight_sets`), the solve from the build side (:mod:`motiongraph.build.policy`);
this module, above both, joins them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from motiongraph.build.policy import DEFAULT_BINS, SteerCosts

#: The packages whose code decides the baked weights (the controller's defaults, the
#: navigator's label prices) or the solve: the default graph's cache key includes them.
POLICY_PACKAGES = ("runtime",)


def policy_request(bins: int = DEFAULT_BINS
                   ) -> Callable[[Mapping[str, np.ndarray], Mapping[str, Any]],
                                 dict[str, SteerCosts]]:
    """The build's policy request (``build(policies=...)``): the steering weights of a
    controller with the default settings on the baked graph, solved with ``bins`` heading
    bins."""
    from motiongraph.runtime.control.steerpolicy import steering_weight_sets
    from motiongraph.runtime.graph import MotionGraph

    def request(arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]
                ) -> dict[str, SteerCosts]:
        graph = MotionGraph.from_arrays(arrays, meta)
        return {name: SteerCosts(w.transition_weight, w.label_cost, w.horizon_s,
                                 w.heading_weight, bins)
                for name, w in steering_weight_sets(graph).items()}

    return request


def default_graph_with_policies(rebuild: bool = False,
                                announce: Callable[[str], None] | None = None) -> Path:
    """The cached default graph with the default steering policies baked in, built first
    when needed (:func:`motiongraph.build.cache.default_graph`)."""
    from motiongraph.build.cache import default_graph, source_digest

    tag = f"bins {DEFAULT_BINS} " + source_digest(packages=POLICY_PACKAGES)
    return default_graph(rebuild, announce, policies=policy_request(), policy_tag=tag)
