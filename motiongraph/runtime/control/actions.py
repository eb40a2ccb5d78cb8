"""Routes to the graph's actions: its jump edges, and each node's quickest way to a jump, to a
run edge, to a walk edge and to each of the graph's other actions (:func:`offered_actions`:
labels such as crouch or sidestep with enough motion behind them). They depend only on the
graph, so they are kept with it (:meth:`MotionGraph.derived`) and shared by every controller
on it.

A route to a label leads into that label's *core* (:func:`label_core`): its edges that can
be played one after another for as long as wanted. A bridge may join a short segment of a
label (a run clip whose only way on is back into walking), and a route that ended there
would have the character run for half a second and walk again with Shift still held."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.routes import flight_edges, flight_leads, quickest_routes


@dataclass(frozen=True)
class ActionRoutes:
    """Attributes
    ----------
    jump_edges : (E,) bool or None
        Jump edges: a jump is its flight, not the standing frames around it in the same
        clip (None: the graph has no jump label).
    jump_hops, run_hops, walk_hops : (N,) int64 or None
        For each node, the first edge of the quickest route to a jump edge, to an edge of
        the run core and to an edge of the walk core (:func:`label_core`; -1: none; None:
        no such label).
    """

    jump_edges: np.ndarray | None
    jump_hops: np.ndarray | None
    run_hops: np.ndarray | None
    walk_hops: np.ndarray | None
    #: quickest routes to each other action's edges, by label index, filled on first use
    _label_hops: dict[int, np.ndarray] = field(default_factory=dict, repr=False)

    def hops_to(self, graph: MotionGraph, label: int) -> np.ndarray:
        """(N,) for each node, the first edge of the quickest route to an edge of the core
        of label index ``label`` (:func:`label_core`; -1: none), computed on first use."""
        if label not in self._label_hops:
            self._label_hops[label] = label_routes(
                graph, label_core(graph, label), detours(graph, self.jump_edges, label))
        return self._label_hops[label]


#: Labels that are locomotion or standing, steered or stood by their own keys (no action
#: key): walking, running, jumping (Space) and standing or stopping (letting go).
LOCOMOTION_LABELS = frozenset({"walk", "run", "jump", "stop", "stand", "idle", "motion"})


def offered_actions(graph: MotionGraph, min_seconds: float) -> list[str]:
    """The graph's actions beyond walk, run and jump, for the action keys "1", "2", …:
    every other label (not standing, not "other") with at least ``min_seconds`` of edges,
    in the graph's label order.

    Parameters
    ----------
    graph : MotionGraph
    min_seconds : float
        Least total duration of a label's clip edges, seconds.
    """
    a = graph.arrays
    label = np.asarray(a["edge_label"], dtype=np.int64)
    clip = np.asarray(a["edge_kind"]) == 0
    seconds = np.bincount(label[clip], weights=np.asarray(a["edge_duration"])[clip],
                          minlength=len(graph.labels))
    return [name for i, name in enumerate(graph.labels)
            if name not in LOCOMOTION_LABELS and name != "other"
            and seconds[i] >= min_seconds]


def action_routes(graph: MotionGraph) -> ActionRoutes:
    """The graph's :class:`ActionRoutes`, computed once per graph."""
    return graph.derived("controller.action_routes", _compute)


def _compute(graph: MotionGraph) -> ActionRoutes:
    a = graph.arrays
    jump, run, walk = (graph.label_index(k) for k in ("jump", "run", "walk"))
    label = np.asarray(a["edge_label"])
    jump_edges = (label == jump) & flight_edges(a, label=jump) if jump is not None else None
    jump_hops = (label_routes(graph, jump_edges, detours(graph, jump_edges, None),
                              flight_leads(a, graph.fps, label=jump))
                 if jump is not None else None)
    run_hops = (label_routes(graph, label_core(graph, run), detours(graph, jump_edges, run))
                if run is not None else None)
    walk_hops = (label_routes(graph, label_core(graph, walk), detours(graph, jump_edges, walk))
                 if walk is not None else None)
    return ActionRoutes(jump_edges, jump_hops, run_hops, walk_hops)


def label_core(graph: MotionGraph, label: int) -> np.ndarray:
    """(E,) bool: the core of a label: its edges inside the largest strongly connected set
    of its edges (the most edges), where the motion can go on as long as wanted; all of its
    edges when none of them forms a cycle (a clip that plays once).

    Parameters
    ----------
    graph : MotionGraph
    label : int
        Label index.
    """
    a = graph.arrays
    edges = np.asarray(a["edge_label"]) == label
    sel = np.flatnonzero(edges)
    if not len(sel):
        return edges
    src = np.asarray(a["edge_src"], dtype=np.int64)[sel]
    dst = np.asarray(a["edge_dst"], dtype=np.int64)[sel]
    n = graph.num_nodes
    adj = coo_matrix((np.ones(len(sel)), (src, dst)), shape=(n, n))
    _, comp = connected_components(adj, directed=True, connection="strong")
    inside = comp[src] == comp[dst]
    if not inside.any():
        return edges
    biggest = int(np.argmax(np.bincount(comp[src[inside]])))
    core = np.zeros_like(edges)
    core[sel[inside & (comp[src] == biggest)]] = True
    return core


#: A route to a label prices the flights of jumps and the edges of other actions (sneak, hop,
#: …) at this many seconds per second on top of their duration, so that Shift does not run
#: by way of a jump nor an action key reach its action through another one (such a detour
#: is taken only where it is five times quicker). Standing and stopping frames, and the
#: standing start of a jump clip, are on the way.
DETOUR_PRICE = 5.0


def label_routes(graph: MotionGraph, goal: np.ndarray, detours: np.ndarray | None = None,
                 lead: np.ndarray | None = None) -> np.ndarray:
    """(N,) for each node, the first edge of the quickest route to an edge in ``goal``
    ((E,) bool; -1: none), by edge durations, with the ``detours`` edges ((E,) bool)
    priced by :data:`DETOUR_PRICE`: at a goal edge's source, that edge.

    ``lead`` ((E,) seconds, optional) is how long into each goal edge the goal itself
    starts (a jump's flight, :func:`~motiongraph.runtime.routes.flight_leads`): a route is
    then as quick as its arrival there, and a node with several goal edges takes the one
    with the least lead (of equal leads the lowest edge)."""
    a = graph.arrays
    src = np.asarray(a["edge_src"], dtype=np.int64)
    nodes = np.zeros(graph.num_nodes, dtype=bool)
    first = np.full(graph.num_nodes, -1, dtype=np.int64)
    finish = None if lead is None else np.full(graph.num_nodes, np.inf)
    for e in np.flatnonzero(goal)[::-1]:  # the lowest goal edge of a node wins
        if finish is not None:
            if lead[e] > finish[src[e]]:
                continue
            finish[src[e]] = lead[e]
        nodes[src[e]] = True
        first[src[e]] = e
    price = np.asarray(a["edge_duration"], dtype=np.float64)
    if detours is not None:
        price = price * np.where(detours, 1.0 + DETOUR_PRICE, 1.0)
    _, hop, _ = quickest_routes(src, np.asarray(a["edge_dst"], dtype=np.int64), price,
                                nodes, first, finish)
    return hop


def detours(graph: MotionGraph, jump_edges: np.ndarray | None, goal_label: int | None
            ) -> np.ndarray:
    """(E,) bool: the edges a route to ``goal_label`` (None: a jump's flight) goes round: the
    jump flights ``jump_edges`` (unless it is the route to them) and the edges of every
    action label but the goal's (labels that are not locomotion, :data:`LOCOMOTION_LABELS`)."""
    label = np.asarray(graph.arrays["edge_label"])
    actions = [i for i, n in enumerate(graph.labels)
               if n not in LOCOMOTION_LABELS and n != "other" and i != goal_label]
    out = np.isin(label, actions)
    if jump_edges is not None and goal_label is not None:
        out |= jump_edges
    return out


def follow(graph: MotionGraph, hops: np.ndarray, node: int, goal: np.ndarray | int,
           max_edges: int) -> list[int]:
    """The precomputed quickest route from ``node`` up to the first edge in ``goal`` (an
    (E,) bool mask, or a label index), at most ``max_edges`` edges long."""
    a = graph.arrays
    route = []
    for _ in range(max_edges):
        e = int(hops[node])
        if e < 0:
            break
        route.append(e)
        if goal[e] if isinstance(goal, np.ndarray) else a["edge_label"][e] == goal:
            break
        node = int(a["edge_dst"][e])
    return route
