"""The controller's side of baked steering policies: which weights to bake, and the
navigator's policy choice.

``mgbuild --policies`` bakes one steering policy per weight set the controller steers with
(:func:`steering_weight_sets`: walking, and running with Shift held), taken from the
navigator's own :meth:`~motiongraph.runtime.control.navigate.Navigator._weights` so that the
two cannot drift apart. At run time :class:`PolicySteering` answers a steering call from the
table baked for the weights the navigator asks with, or says it has none (an action key's
weights, settings changed since the build, a graph without policies), and the navigator
searches instead.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from motiongraph.runtime.control.params import CONTROLS, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.policy import PolicySet, SteerTable
from motiongraph.runtime.search import SearchWeights


@dataclass
class _Labels:
    """The part of a graph that ``Navigator._weights`` reads."""

    labels: tuple[str, ...]

    def label_index(self, name: str) -> int | None:
        return self.labels.index(name) if name in self.labels else None


@dataclass
class _Intent:
    running: bool


@dataclass
class _WeightsOf:
    """Stands in for a navigator in ``Navigator._weights``: its settings, the graph's
    labels and whether Shift is held."""

    params: ControllerParams
    graph: _Labels
    intent: _Intent

    @property
    def _walk(self) -> int | None:
        return self.graph.label_index("walk")

    @property
    def _run(self) -> int | None:
        return self.graph.label_index("run")


def steering_weight_sets(labels: Sequence[str],
                         params: ControllerParams | None = None) -> dict[str, SearchWeights]:
    """The steering weights the controller uses while walking and while running, by name.

    Parameters
    ----------
    labels : sequence of str
        The graph's labels.
    params : ControllerParams, optional

    Returns
    -------
    dict
        ``{"walk": SearchWeights, "run": SearchWeights}`` ("run" only if the graph has a
        'run' label).
    """
    from motiongraph.runtime.control.navigate import Navigator  # navigate imports this module

    p = params if params is not None else ControllerParams()
    names = _Labels(tuple(labels))
    out = {"walk": Navigator._weights(_WeightsOf(p, names, _Intent(False)))}  # type: ignore[arg-type]
    if "run" in names.labels:
        out["run"] = Navigator._weights(_WeightsOf(p, names, _Intent(True)))  # type: ignore[arg-type]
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
