"""The controller's side of baked steering policies: which weights to bake, and the
navigator's policy choice.

``mgbuild --policies`` bakes one steering policy per weight set the controller steers with
(:func:`steering_weight_sets`: walking, and running with Shift held), taken from a real
controller's navigator (:meth:`~motiongraph.runtime.control.navigate.Navigator._weights`) on
the graph just baked, so that the two cannot drift apart. At run time
:class:`PolicySteering` answers a steering call from the table baked for the weights the
navigator asks with, or says it has none (an action key's weights, settings changed since
the build, a graph without policies), and the navigator searches instead.
"""

from __future__ import annotations

import time
from dataclasses import replace

from motiongraph.runtime.control.params import CONTROLS, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.policy import PolicySet, SteerTable
from motiongraph.runtime.search import SearchWeights


def steering_weight_sets(graph: MotionGraph,
                         params: ControllerParams | None = None) -> dict[str, SearchWeights]:
    """The steering weights a controller on ``graph`` uses while walking and while running
    (Shift held), by name, as its navigator makes them.

    Parameters
    ----------
    graph : MotionGraph
    params : ControllerParams, optional

    Returns
    -------
    dict
        ``{"walk": SearchWeights, "run": SearchWeights}`` ("run" only if the graph has a
        'run' label).
    """
    from motiongraph.runtime.controller import Controller  # it imports this module

    ctl = Controller(graph, replace(params or ControllerParams(), control="search"),
                     prepare=False)  # only its navigator's weights are read
    nav = ctl.navigator
    out = {"walk": nav._weights(running=False)}
    if graph.label_index("run") is not None:
        out["run"] = nav._weights(running=True)
    return out


__all__ = ("CONTROLS", "PolicySteering", "steering_weight_sets")


class PolicySteering:
    """Steering calls answered by the graph's baked policies.

    Parameters
    ----------
    graph : MotionGraph

    Attributes
    ----------
    last_decision_ms : float
        Wall time of the last answer, milliseconds.
    """

    def __init__(self, graph: MotionGraph) -> None:
        self.policies = PolicySet.of(graph)
        self._tables: dict[tuple[float, tuple[float, ...], float, float], SteerTable | None] = {}
        self.last_decision_ms = 0.0

    def table(self, w: SearchWeights) -> SteerTable | None:
        """The table for these weights, or None."""
        key = (w.transition_weight, w.label_cost, w.horizon_s, w.heading_weight)
        if key not in self._tables:
            self._tables[key] = self.policies.for_weights(w)
        return self._tables[key]

    def walk(self, node: int, heading: float, wanted: float, w: SearchWeights,
             max_edges: int = 64) -> list[int] | None:
        """The policy's walk over the horizon from ``node`` (heading and wanted heading in
        radians, world), at most ``max_edges`` long, or None where no table was baked for
        ``w``."""
        t0 = time.perf_counter()
        tab = self.table(w)
        if tab is None:
            return None
        out = self.policies.walk(tab, node, heading, wanted, w.horizon_s, max_edges)
        self.last_decision_ms = (time.perf_counter() - t0) * 1e3
        return out
