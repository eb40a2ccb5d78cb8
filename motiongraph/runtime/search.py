"""Branch-and-bound search for walks that follow a wanted floor path (Kovar et al. 2002, §5).

A walk is a sequence of consecutive edges. Its root path needs no forward kinematics: the
floor pose after edge ``e`` is ``planar.compose(P, edge_delta[e])`` and the world position of
sample ``k`` of edge ``e`` is ``planar.apply_xz(P, edge_samples[e, k])`` (see
:func:`motiongraph.build.structure.edge_search_data`). Samples sit at ``(k + 1) / S`` of the edge's
duration, k = 0 … S-1, so the last is the arrival and none is at the edge's start.

The error of a walk over a horizon H is

    f(walk) = Σ_samples ‖P′ − P(s)‖² · dt  +  w_t · Σ_edges edge_cost  +  Σ_edges c_label · duration

where P′ is the character's sample position, dt the sample spacing of its edge (duration / S),
s the arc length travelled so far (``s0`` plus the running length of the character's own sample
polyline, which a rigid transform leaves unchanged, so it is precomputed per edge) and P(s) the
point of the wanted path at arc length s, clamped to the path's end. Only samples at times
≤ H count, so every complete walk is scored over the same time window. Units: m²·s for the
first term; ``transition_weight`` is in m·s (it multiplies metres RMS); ``label_cost`` is in
m² per second of edge. All terms are non-negative, so a partial walk whose cost already reaches
the best complete walk's is cut (branch and bound).

Worked example of the units: with the default ``transition_weight = 0.1``, a 10 cm transition
costs 0.01 m²·s, as much as walking 10 cm off the path for one second. Walking straight on
at 1.3 m/s while the wanted ray turns 90° off leaves the target √2·1.3·t away, which costs
∫ 2 (1.3 t)² dt ≈ 3.8 m²·s over 1.5 s, so transitions that turn are taken readily; a
transition that gains nothing is not.

Layout: :func:`motiongraph.runtime.edgetables.edge_tables` turns the baked arrays into
per-edge Python tuples once per graph; :func:`motiongraph.runtime.branchbound.branch_and_bound`
is the kernel over those plain sequences (a first dive, then best first, cut by lower bounds
on what the rest of the horizon must cost); this module holds the weights, the per-edge costs
that do not depend on the path (:func:`edge_base_costs`) and the least of them still to pay
per node and time left (:func:`edge_base_to_go`), and the entry points
:func:`path_search` and :func:`steer_search`; :func:`walk_cost` is a plain numpy reference.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import numpy as np

from motiongraph.core import planar
from motiongraph.runtime.branchbound import BaseToGo, base_to_go, branch_and_bound, path_segments
from motiongraph.runtime.edgetables import edge_tables, segment_lengths
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.obstacles import (
    STOP_MARGIN_M,
    obstacle_grid,
    planning_grids,
    stop_tracks,
)
from motiongraph.scene.floormap import FloorMap

#: Seconds a call keeps back from its budget for the work after the search loop.
WRAP_UP_S = 2.5e-4
#: In a room, a complete steering walk must end with this much free floor ahead of it,
#: metres, so that the walk after the horizon can still stop or turn (the bundled graph's
#: routes into standing from walking cover 0.7–1.6 m, median 1.0 m, 10th–90th percentile;
#: at 1 m the character walking at a wall could often neither stop nor turn in time).
STOP_AHEAD_M = 1.5


@dataclass(frozen=True)
class SearchWeights:
    """Weights and limits of one search call.

    Attributes
    ----------
    transition_weight : float
        m·s per metre of transition cost (``edge_cost`` is RMS metres; clip edges cost 0).
    label_cost : tuple of float
        Length L (or shorter: missing labels cost 0). Additive cost per second of edge, m², by
        the edge's label index (``edge_label``), e.g. to avoid 'jump' and 'stop' edges, or to
        make 'walk' dearer than 'run' while Shift is held. See :func:`label_costs`.
    horizon_s : float
        A walk is complete when its duration reaches this, seconds.
    budget_s : float
        Wall-clock budget per call, seconds (``inf``: none). When it ends the best walk so far
        is returned.
    max_expansions : int
        Cap on expanded search nodes (deterministic alternative to the time budget).
    heading_weight : float
        Steering only: cost, m²·s, of ending the horizon facing away from the wanted
        heading, times ``1 − cos(error)`` (so 90° off costs this much, 180° twice). It is
        added when a walk completes, so every partial cost stays a lower bound. It makes
        steering turn sooner: the ray's position error alone rewards gradual veers.
    """

    transition_weight: float = 0.1
    label_cost: tuple[float, ...] = field(default=())
    horizon_s: float = 1.5
    budget_s: float = 0.004
    max_expansions: int = 200_000
    heading_weight: float = 0.0

    def __post_init__(self) -> None:
        lc = tuple(float(c) for c in np.asarray(self.label_cost, dtype=float).ravel())
        object.__setattr__(self, "label_cost", lc)
        for name in ("transition_weight", "horizon_s", "heading_weight"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SearchWeights.{name} must be finite and >= 0, got {v!r}")
        if not self.budget_s >= 0:  # inf is allowed: no time limit
            raise ValueError(f"SearchWeights.budget_s must be >= 0, got {self.budget_s!r}")
        if any(not (math.isfinite(c) and c >= 0) for c in lc):
            # branch and bound needs every term non-negative
            raise ValueError(f"SearchWeights.label_cost must be finite and >= 0, got {lc}")
        if self.horizon_s <= 0:
            raise ValueError(f"SearchWeights.horizon_s must be > 0, got {self.horizon_s}")
        if self.max_expansions < 1:
            raise ValueError(
                f"SearchWeights.max_expansions must be >= 1, got {self.max_expansions}"
            )

    def label_cost_array(self, num_labels: int) -> np.ndarray:
        """(L,) float64 cost per second by label, zero-padded."""
        out = np.zeros(num_labels)
        n = min(num_labels, len(self.label_cost))
        out[:n] = self.label_cost[:n]
        return out


def label_costs(labels: Sequence[str], costs: Mapping[str, float]) -> tuple[float, ...]:
    """A ``label_cost`` vector from names, e.g. ``label_costs(g.labels, {"jump": 1.0})``.

    Parameters
    ----------
    labels : sequence of str
        The graph's labels (``MotionGraph.labels``), length L.
    costs : mapping of str to float
        Cost per second of edge (m²) by label name; labels not named cost 0. Names the graph
        does not have are ignored, so one controller setting works on graphs without 'jump'.

    Returns
    -------
    tuple of float, length L
    """
    return tuple(float(costs.get(name, 0.0)) for name in labels)


def steering_label_costs(
    labels: Sequence[str],
    run: bool = False,
    allow_stop: bool = False,
    allow_jump: bool = False,
    cost: float = 1.0,
) -> tuple[float, ...]:
    """Label costs for interactive steering, m² per second of edge.

    Standing on the wanted ray costs no path error (the target advances only as far as the
    character walks), so while the player wants to move, 'stop' and 'stand' edges need a
    price; 'jump' edges likewise unless asked for, and every other action (crouch, turn,
    other, …: what is not walking or running), which has its own key; with ``run`` (Shift
    held) 'walk' edges are priced instead of 'run' ones.

    Parameters
    ----------
    labels : sequence of str
        The graph's labels, length L.
    run, allow_stop, allow_jump : bool
    cost : float
        Price of an unwanted label, m² per second (1 m² per second is as much as walking 1 m
        off the path).

    Returns
    -------
    tuple of float, length L
    """
    costs = {name: cost for name in labels if name not in ("walk", "run", "motion")}
    if allow_stop:
        costs.pop("stop", None)
        costs.pop("stand", None)
    if allow_jump:
        costs.pop("jump", None)
    if run:
        costs["walk"] = cost
    return label_costs(labels, costs)


@dataclass(frozen=True)
class SearchResult:
    """What a search call found.

    Attributes
    ----------
    edges : list of int
        Consecutive edges from the start node; never empty for a node with an exit.
    cost : float
        f of the walk (m²·s), counted up to the horizon.
    complete : bool
        The walk lasts the full horizon.
    optimal : bool
        The search finished (neither the budget nor ``max_expansions`` cut it), so ``edges`` is
        the best walk of the graph for this horizon.
    expanded : int
        Search nodes expanded.
    elapsed_s : float
        Wall-clock time of the call, seconds (by the injected clock).
    duration_s : float
        Duration of the walk, seconds.
    """

    edges: list[int]
    cost: float
    complete: bool
    optimal: bool
    expanded: int
    elapsed_s: float
    duration_s: float


@contextmanager
def gc_paused() -> Iterator[None]:
    """Pause Python's cyclic garbage collector inside a search call.

    A search allocates tens of thousands of small tuples; that triggers full collections
    that take milliseconds, which would blow a 4 ms budget. Nothing a search allocates is
    cyclic, so reference counting frees it all anyway. The previous state is restored.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()




def edge_base_costs(graph: MotionGraph, weights: SearchWeights) -> list[float]:
    """(E,) the per-edge cost that does not depend on the path, m²·s.

    ``transition_weight · edge_cost + label_cost[edge_label] · edge_duration``; kept with the
    graph per weight values.
    """

    def compute(g: MotionGraph) -> list[float]:
        a = g.arrays
        label = np.asarray(a["edge_label"], dtype=np.int64)
        lc = weights.label_cost_array(max(int(label.max()) + 1, len(weights.label_cost)))
        base = (
            weights.transition_weight * np.asarray(a["edge_cost"], dtype=np.float64)
            + lc[label] * np.asarray(a["edge_duration"], dtype=np.float64)
        )
        return base.tolist()

    return graph.derived(
        ("search_base_costs", weights.transition_weight, weights.label_cost), compute
    )


def edge_base_to_go(graph: MotionGraph, weights: SearchWeights) -> BaseToGo:
    """The per-node lower bound on the base costs still to pay over the horizon
    (:func:`motiongraph.runtime.branchbound.base_to_go` of :func:`edge_base_costs`), kept
    with the graph per weight values and horizon."""

    def compute(g: MotionGraph) -> BaseToGo:
        a = g.arrays
        return base_to_go(np.asarray(edge_base_costs(g, weights)), a["edge_dst"],
                          a["node_edge_ptr"], a["edge_duration"], weights.horizon_s)

    return graph.derived(
        ("search_base_to_go", weights.transition_weight, weights.label_cost, weights.horizon_s),
        compute,
    )


def prepare(graph: MotionGraph, weights: SearchWeights | None = None) -> None:
    """Build the tables a search with ``weights`` derives from a graph (edge tables, base
    costs and the base costs still to pay) now rather than on the first search: about a
    second on a graph of 90,000 edges, which a controller would otherwise spend inside its
    first steering tick."""
    w = weights if weights is not None else SearchWeights()
    edge_tables(graph)
    edge_base_costs(graph, w)
    edge_base_to_go(graph, w)


def path_search(
    graph: MotionGraph,
    start_node: int,
    start_pose: Sequence[float] | np.ndarray,
    path: np.ndarray,
    s0: float = 0.0,
    weights: SearchWeights | None = None,
    clock: Callable[[], float] = time.perf_counter,
    prune: bool = True,
    incumbent: Sequence[int] = (),
    end_heading: float | None = None,
    scene: FloorMap | None = None,
    stop_ahead_m: float = STOP_AHEAD_M,
) -> SearchResult:
    """The walk from ``start_node`` that best follows ``path`` for ``weights.horizon_s``.

    Anytime: when ``weights.budget_s`` or ``weights.max_expansions`` runs out, the best
    complete walk found so far is returned, or if none yet the longest partial one.

    Parameters
    ----------
    graph : MotionGraph
    start_node : int
    start_pose : (3,) float
        World floor pose (heading, x, z) of the start node's frame, radians and metres.
    path : (P, 2) float
        Wanted path, world floor polyline (x, z), metres.
    s0 : float
        Arc length along ``path`` already covered at the start, metres.
    weights : SearchWeights, optional
    clock : callable
        Seconds; injectable for tests.
    prune : bool
        False runs the exhaustive baseline (same cost, no cuts, graph order).
    incumbent : sequence of int, optional
        A walk from ``start_node`` tried first (e.g. the rest of the previous plan); its cost
        then bounds the search from the start, which matters when the budget is short.
    end_heading : float, optional
        With ``weights.heading_weight > 0``, the heading (radians) a complete walk should
        end facing (steering).
    scene : FloorMap, optional
        A room: a walk some of whose samples come within the body radius (and
        :data:`~motiongraph.runtime.obstacles.PLAN_MARGIN_M`) of an obstacle is no
        candidate, nor one whose end node's route into standing would touch one
        (on a graph that cannot stand: one that ends with an obstacle less than
        ``stop_ahead_m`` ahead; see
        :func:`motiongraph.runtime.branchbound.branch_and_bound`). When every walk collides
        the result is the longest free partial walk (``complete`` False).
    stop_ahead_m : float
        Metres (see ``scene``).

    Returns
    -------
    SearchResult

    Raises
    ------
    ValueError
        Bad node index or path.
    """
    w = weights if weights is not None else SearchWeights()
    # the graph's tables, built on first use, do not count against the budget
    tab = edge_tables(graph)
    base = edge_base_costs(graph, w)
    to_go = edge_base_to_go(graph, w) if prune else None
    t_begin = clock()
    n_nodes = len(tab.ptr) - 1
    if not 0 <= int(start_node) < n_nodes:
        raise ValueError(f"start_node {start_node} out of range 0..{n_nodes - 1}")
    pose = np.asarray(start_pose, dtype=np.float64).reshape(-1)
    if pose.shape != (3,):
        raise ValueError(f"start_pose must be (heading, x, z), got shape {pose.shape}")
    segments = path_segments(path)
    grids = ((None, None) if scene is None
             else planning_grids(scene, float(pose[1]), float(pose[2])))
    budget = w.budget_s - (clock() - t_begin) - WRAP_UP_S
    terminal = None
    if end_heading is not None and w.heading_weight > 0:
        terminal = (w.heading_weight, math.cos(end_heading), math.sin(end_heading))
    with gc_paused():
        edges, cost, complete, optimal, expanded = branch_and_bound(
            tab,
            base,
            int(start_node),
            (float(pose[0]), float(pose[1]), float(pose[2])),
            segments,
            max(float(s0), 0.0),
            w.horizon_s,
            budget,
            w.max_expansions,
            clock,
            prune,
            [int(e) for e in incumbent],
            terminal,
            to_go,
            grids[0],
            float(stop_ahead_m),
            None if scene is None else stop_tracks(graph),
            grids[1],
            None if scene is None else obstacle_grid(scene, STOP_MARGIN_M),
        )
    duration = math.fsum(tab.duration[e] for e in edges)
    return SearchResult(edges, cost, complete, optimal, expanded, clock() - t_begin, duration)


def steer_ray(
    graph: MotionGraph, start_pose: Sequence[float] | np.ndarray, heading: float, horizon_s: float
) -> np.ndarray:
    """(2, 2) the steering ray: from the start position along ``heading`` (radians), long
    enough that no walk of ``horizon_s`` reaches its end."""
    tab = edge_tables(graph)
    length = tab.arc_speed * (horizon_s + tab.max_duration) + 1.0
    x, z = float(start_pose[1]), float(start_pose[2])
    # plain floats: this runs inside the caller's 4 ms budget
    return np.array(
        [[x, z], [x + length * math.sin(heading), z + length * math.cos(heading)]]
    )


def steer_search(
    graph: MotionGraph,
    start_node: int,
    start_pose: Sequence[float] | np.ndarray,
    wanted_heading_rad: float,
    weights: SearchWeights | None = None,
    clock: Callable[[], float] = time.perf_counter,
    prune: bool = True,
    incumbent: Sequence[int] = (),
    scene: FloorMap | None = None,
) -> SearchResult:
    """Interactive steering: :func:`path_search` along a ray from the character.

    Parameters
    ----------
    wanted_heading_rad : float
        World heading to go in, radians (0 is +Z, +π/2 is +X; see
        :mod:`motiongraph.core.conventions`).
    scene : FloorMap, optional
        A room: collisions are a hard constraint (see :func:`path_search`). When no walk
        of the horizon is clear, the search is run again with 'stop' and 'stand' edges not
        priced, for a walk that stops short of the obstacles; if that fails too the result
        is the first search's longest clear partial walk (``complete`` False).

    Other parameters and the result are as in :func:`path_search`.

    Notes
    -----
    The target moves along the ray by the distance the character has walked, so standing still
    on the ray costs nothing: give 'stop' edges a label cost when the player wants to move
    (:func:`steering_label_costs`). A controller that searches again every 0.1 s should pass
    what is left of its previous walk as ``incumbent``: the 4 ms budget then refines that walk
    instead of starting from the greedy one.

    Examples
    --------
    Head towards world +X:

    >>> w = SearchWeights(label_cost=steering_label_costs(graph.labels))  # doctest: +SKIP
    >>> r = steer_search(graph, node, pose, math.radians(90), w)  # doctest: +SKIP
    """
    edge_tables(graph)  # built on first use, not counted against the budget
    t_begin = clock()
    w = weights if weights is not None else SearchWeights()
    ray = steer_ray(graph, start_pose, wanted_heading_rad, w.horizon_s)
    spent = clock() - t_begin
    w_left = replace(w, budget_s=max(0.0, w.budget_s - spent))
    r = path_search(graph, start_node, start_pose, ray, 0.0, w_left, clock, prune, incumbent,
                    end_heading=wanted_heading_rad, scene=scene)
    if scene is not None and not r.complete:
        # every walk of the horizon collides (or has no room ahead): one that stops short
        # of the obstacles will do, so stopping and standing are not priced this time (a
        # walk that has stopped needs no room ahead)
        calm = tuple(0.0 if name in ("stop", "stand") else c
                     for name, c in zip(graph.labels, w.label_cost_array(len(graph.labels)),
                                        strict=True))
        left = max(0.0, w.budget_s - (clock() - t_begin))
        r2 = path_search(graph, start_node, start_pose, ray, 0.0,
                         replace(w, label_cost=calm, budget_s=left), clock, prune, (),
                         end_heading=wanted_heading_rad, scene=scene)
        r = replace(r2, expanded=r.expanded + r2.expanded) if r2.complete else r
    return replace(r, elapsed_s=clock() - t_begin)


def walk_cost(
    graph: MotionGraph,
    start_pose: Sequence[float] | np.ndarray,
    edges: Sequence[int],
    path: np.ndarray,
    s0: float = 0.0,
    weights: SearchWeights | None = None,
) -> float:
    """f of a given walk, computed directly with numpy (a reference for the kernel).

    Parameters and units as in :func:`path_search`; samples after ``weights.horizon_s`` do
    not count. It loops over samples with ``np.interp`` on the polyline instead of the
    kernel's closed form, so the two agree only if both are right.
    """
    w = weights if weights is not None else SearchWeights()
    a = graph.arrays
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    base = np.asarray(edge_base_costs(graph, w))
    pose = np.asarray(start_pose, dtype=np.float64).reshape(3)
    total, t, s = 0.0, 0.0, float(s0)
    for e in edges:
        samp = np.asarray(a["edge_samples"][e], dtype=np.float64)
        n = len(samp)
        dur = float(a["edge_duration"][e])
        times = t + dur * np.arange(1, n + 1) / n
        world = planar.apply_xz(pose, samp)
        seg = segment_lengths(samp[None])[0]
        arc = s + np.cumsum(seg)
        if len(p) > 1 and cum[-1] > 0:
            target = np.stack([np.interp(arc, cum, p[:, 0]), np.interp(arc, cum, p[:, 1])], 1)
        else:
            target = np.broadcast_to(p[-1], world.shape)
        keep = times <= w.horizon_s + 1e-9
        err = np.sum((world - target)[keep] ** 2) * dur / n
        total += float(err) + float(base[e])
        pose = planar.compose(pose, a["edge_delta"][e])
        t += dur
        s = float(arc[-1])
        if t >= w.horizon_s - 1e-9:
            break
    return total
