"""Click-to-go: the anytime A* plan from a node to a floor target.

The cost of a walk is its time plus a weighted transition cost plus label costs, and the
heuristic is the least time in which a walk from the state's node can cover the straight-line
distance left (less the goal radius), by the node's speed tiers
(:mod:`motiongraph.runtime.reachbound`: how soon faster edges can be reached from it). It
never overestimates: a sample t seconds after a state is no farther from it than those
speeds allow, and every cost term is at least the time taken. It is never weaker than the
distance over the graph's top speed, and from a standing or crouching node far stronger.
The goal test is on edge *samples*, so the walk may end mid-edge: the result says at which
sample (and time) the root comes within the radius, and the caller stops there.

Two states in the same grid cell with the same heading bin at the same node are treated as
one (closed set on the quantised state), which is what keeps the search small; the plan is
therefore optimal only up to that quantisation (cell 0.25 m, 16 bins by default).

Plain A* with this heuristic still expands many states: it ignores that a plan must first
turn. So :func:`plan_to_target` is anytime: a first weighted pass (f = g + 3 h plus a turning
term) on macro edges (:mod:`motiongraph.runtime.macroedges`: choices at most every 0.3 s
along a clip) finds a plan quickly, then passes with ε = 2, 1.5 and 1 on the full graph look
for cheaper plans, pruned by the best cost so far, until the budget ends. Only a finished
ε = 1 pass proves the plan optimal.

The kernel (:func:`motiongraph.runtime.astar.astar_iter`) runs on the plain per-edge tables of
:func:`motiongraph.runtime.edgetables.edge_tables`; :func:`plan_iter` and
:func:`plan_to_target` are the wrappers.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motiongraph.runtime.astar import astar_iter
from motiongraph.runtime.edgetables import edge_tables
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import TRACK_DT_S
from motiongraph.runtime.macroedges import MacroTables, macro_tables
from motiongraph.runtime.obstacles import ObstacleGrid, StopTracks
from motiongraph.runtime.reachbound import reach_bounds
from motiongraph.runtime.search import gc_paused
from motiongraph.runtime.turnbound import TurnBounds
from motiongraph.runtime.walkingbound import WalkingBound

#: Heuristic weights ε of the anytime passes (see :func:`plan_to_target`): a first pass at
#: ε = 3 finds a plan quickly, and the last, plain A* (ε = 1), proves it optimal.
HEURISTIC_WEIGHTS = (3.0, 2.0, 1.5, 1.0)
#: Seconds a plan keeps back from its budget for the work after its last pass (freeing its
#: records, the result): without it the calls ended about 0.4 ms past a 50 ms budget.
WRAP_UP_S = 1e-3
#: Turning term of the inflated passes, seconds per radian of bearing (see
#: :func:`motiongraph.runtime.astar.astar_iter`). Far more than the time a turn takes (about
#: 1 s a radian at a walk): a pass that must first turn then turns before it fans out.
#: Measured by ``benchmarks/bench_search.py`` on the bundled and the nine-subject graphs:
#: at 1 s/rad a target behind needed up to 9,000 expansions of the first pass, at 4 s/rad
#: 2,400.
TURN_S_PER_RAD = 4.0


@dataclass(frozen=True)
class PlanWeights:
    """Cost weights of the planner (the cost unit is seconds).

    Attributes
    ----------
    transition_weight : float
        Seconds per metre of transition cost (``edge_cost``, RMS metres). The default 1.0
        makes a 10 cm transition worth taking only if it saves 0.1 s.
    label_cost : tuple of float
        Length L (missing labels cost 0): extra seconds per second of edge by label, e.g.
        ``{'walk': 0.5}`` through :func:`motiongraph.runtime.search.label_costs` to prefer running.
    """

    transition_weight: float = 1.0
    label_cost: tuple[float, ...] = field(default=())

    def __post_init__(self) -> None:
        lc = tuple(float(c) for c in np.asarray(self.label_cost, dtype=float).ravel())
        object.__setattr__(self, "label_cost", lc)
        if not (math.isfinite(self.transition_weight) and self.transition_weight >= 0):
            raise ValueError(
                f"PlanWeights.transition_weight must be finite and >= 0, "
                f"got {self.transition_weight!r}"
            )
        if any(not (math.isfinite(c) and c >= 0) for c in lc):
            # the heuristic counts time only, so it stays admissible only for costs >= time
            raise ValueError(f"PlanWeights.label_cost must be finite and >= 0, got {lc}")


@dataclass(frozen=True)
class PlanResult:
    """What the planner found.

    Attributes
    ----------
    edges : list of int
        Consecutive edges from the start node. If ``reached``, the last is the edge during
        which the root comes within the radius (possibly empty: already there).
    reached : bool
        Some sample of the last edge is within the radius of the target.
    final_distance : float
        Metres from the target: of the arrival sample if ``reached``, else of the walk's end.
    expanded : int
        States expanded.
    elapsed_s : float
        Wall-clock time of the call, seconds (by the injected clock).
    partial : bool
        The goal was not reached (budget, ``max_expansions`` or the reachable states ran
        out); ``edges`` is then the plan whose end is closest to the target.
    optimal : bool
        A pass with heuristic weight 1 finished: no cheaper plan exists up to the
        quantisation of the closed set.
    arrive_sample : int
        Index (0 … S-1) into ``edge_samples`` of the last edge where the root is first within
        the radius; -1 if not reached or no edge was needed.
    arrive_time_s : float
        Time from the start to that sample (or to the end of the walk), seconds.
    cost : float
        Cost of the plan up to the arrival, seconds.
    """

    edges: list[int]
    reached: bool
    final_distance: float
    expanded: int
    elapsed_s: float
    partial: bool
    optimal: bool
    arrive_sample: int
    arrive_time_s: float
    cost: float


def plan_costs(graph: MotionGraph, weights: PlanWeights) -> tuple[list[float], list[float]]:
    """Per-edge cost parts of the planner, seconds (kept with the graph per weights).

    Returns
    -------
    timed : list of float, length E
        ``duration · (1 + label_cost[label])``: the part spread evenly along the edge.
    fixed : list of float, length E
        ``transition_weight · edge_cost``: paid in full on entering the edge.
    """

    def compute(g: MotionGraph) -> tuple[list[float], list[float]]:
        a = g.arrays
        label = np.asarray(a["edge_label"], dtype=np.int64)
        n = max(int(label.max()) + 1, len(weights.label_cost))
        lc = np.zeros(n)
        lc[: len(weights.label_cost)] = weights.label_cost
        duration = np.asarray(a["edge_duration"], dtype=np.float64)
        timed = duration * (1.0 + lc[label])
        fixed = weights.transition_weight * np.asarray(a["edge_cost"], dtype=np.float64)
        return timed.tolist(), fixed.tolist()

    return graph.derived(
        ("plan_costs", weights.transition_weight, weights.label_cost), compute
    )


def macro_plan_costs(graph: MotionGraph, weights: PlanWeights) -> tuple[list[float], list[float]]:
    """:func:`plan_costs` summed over each macro edge's members
    (:mod:`motiongraph.runtime.macroedges`), kept with the graph per weights."""

    def compute(g: MotionGraph) -> tuple[list[float], list[float]]:
        macros = macro_tables(g, edge_tables(g).top_speed)
        timed, fixed = plan_costs(g, weights)
        return macros.member_sum(np.asarray(timed)), macros.member_sum(np.asarray(fixed))

    return graph.derived(
        ("macro_plan_costs", weights.transition_weight, weights.label_cost), compute
    )


def _from_macros(macros: MacroTables, walk: list[int], k: int, t_arr: float, cost: float,
                 tab: Any, timed: Sequence[float], fixed: Sequence[float], reached: bool
                 ) -> tuple[list[int], int, float, float]:
    """A macro pass's (edges, arrive_sample, arrive_time_s, cost) in the graph's edges. An
    arrival at a sample of the last macro edge ends on that member, and its time and cost
    are those of the member's sample (the kernel spread the macro's cost evenly)."""
    if not (reached and k >= 0 and walk):
        return macros.expand(walk), k, t_arr, cost
    edges = macros.expand(walk[:-1])
    j, k = divmod(k, macros.samples_per_edge)
    edges += macros.members[walk[-1]][: j + 1]
    n = macros.samples_per_edge
    last = edges[-1]
    t_arr = math.fsum(tab.duration[e] for e in edges[:-1]) + tab.duration[last] * (k + 1) / n
    cost = (math.fsum(timed[e] + fixed[e] for e in edges[:-1]) + fixed[last]
            + timed[last] * (k + 1) / n)
    return edges, k, t_arr, cost


def finish_lists(graph: MotionGraph, finish: Any) -> tuple:
    """The kernel's ``finish`` argument (:func:`motiongraph.runtime.astar.astar_iter`) for
    the routes ``finish`` (an :class:`motiongraph.runtime.idle.IdleRoutes`): plain lists,
    and the tracks as Python floats made on first use of each node
    (:class:`motiongraph.runtime.obstacles.StopTracks`), made once per routes object and
    kept with the graph."""
    # the cached value holds the routes object, so its id is not reused while the graph
    # keeps the lists
    _, lists = graph.derived(("finish_lists", id(finish)), lambda g: (finish, (
        finish.cost_s.tolist(), finish.end[:, 1].tolist(), finish.end[:, 2].tolist(),
        finish.time_s.tolist(), StopTracks(finish), TRACK_DT_S)))
    return lists


def prepare(graph: MotionGraph, weights: PlanWeights | None = None) -> None:
    """Build the tables the planner derives from a graph (edge tables, speed tiers, macro
    edges, per-weight costs) now rather than on the first plan: a few seconds on a graph of
    90,000 edges, which a controller would otherwise spend inside the tick of its first
    click."""
    w = weights if weights is not None else PlanWeights()
    edge_tables(graph)
    reach_bounds(graph)
    plan_costs(graph, w)
    macro_plan_costs(graph, w)


def drive(steps: Generator[None, None, Any]) -> Any:
    """Run a planning generator (:func:`motiongraph.runtime.astar.astar_iter`,
    :func:`plan_iter`) to its end and return its result."""
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value


def plan_to_target(*args: Any, **kwargs: Any) -> PlanResult:
    """The cheapest walk from ``start_node`` that brings the root within ``radius`` of a
    target: :func:`plan_iter` with the same arguments, run to its end (with the cyclic
    garbage collector paused)."""
    with gc_paused():
        return drive(plan_iter(*args, **kwargs))


def plan_iter(
    graph: MotionGraph,
    start_node: int,
    start_pose: Sequence[float] | np.ndarray,
    target_xz: Sequence[float] | np.ndarray,
    radius: float = 0.5,
    weights: PlanWeights | None = None,
    budget_s: float = 0.05,
    max_expansions: int = 1_000_000,
    cell: float = 0.25,
    heading_bins: int = 16,
    clock: Callable[[], float] = time.perf_counter,
    heuristic_weights: Sequence[float] = HEURISTIC_WEIGHTS,
    turn_s_per_rad: float = TURN_S_PER_RAD,
    finish: Any = None,
    macro_first: bool = True,
    obstacles: ObstacleGrid | None = None,
    walking: WalkingBound | None = None,
    first_obstacles: ObstacleGrid | None = None,
    turning: TurnBounds | None = None,
) -> Generator[None, None, PlanResult]:
    """The cheapest walk from ``start_node`` that brings the root within ``radius`` of a target,
    as a generator that yields every :data:`motiongraph.runtime.astar.YIELD_EVERY` expansions
    and returns a :class:`PlanResult` (:func:`plan_to_target` runs it to its end).

    Anytime: a first pass with an inflated heuristic and a turning term finds a plan quickly,
    then passes with smaller weights look for cheaper ones, each pruned by the best cost so
    far (with the admissible g + h), until the budget or ``max_expansions`` runs out or a
    pass with weight 1 finishes: that pass is plain A* with the admissible heuristic, so the
    plan is then optimal up to the quantisation. If no pass arrives, the plan whose end is
    closest to the target is returned with ``partial=True``.

    Parameters
    ----------
    graph : MotionGraph
    start_node : int
    start_pose : (3,) float
        World floor pose (heading, x, z) of the start node's frame, radians and metres.
    target_xz : (2,) float
        World floor point (x, z), metres.
    radius : float
        Goal radius, metres.
    weights : PlanWeights, optional
    budget_s : float
        Wall-clock budget of the call, seconds (:data:`WRAP_UP_S` of it is kept back for
        the work after the last pass; tables built on first use do not count).
    max_expansions : int
        Cap on expanded states over all passes (deterministic alternative to the budget).
    cell : float
        Grid cell of the closed set, metres.
    heading_bins : int
        Heading bins of the closed set.
    clock : callable
        Seconds; injectable for tests.
    heuristic_weights : sequence of float
        ε of each pass, each >= 1; ``(1.0,)`` is plain A* only.
    turn_s_per_rad : float
        Turning term of the passes with ε > 1 (see
        :func:`motiongraph.runtime.astar.astar_iter`), seconds per radian.
    finish : IdleRoutes, optional
        End standing: every walk continues with its last node's route into the standing
        loop (:func:`motiongraph.runtime.idle.idle_routes`), and the goal is that this route *ends*
        within the radius. ``edges`` then include the route, ``arrive_time_s`` is the time
        until the root is first within the radius, and ``arrive_sample`` is -1.
    macro_first : bool
        With more than one pass, run the first on macro edges
        (:mod:`motiongraph.runtime.macroedges`: choices at most every
        :data:`~motiongraph.runtime.macroedges.MIN_DECISION_S` along a clip), which finds a
        first plan in several times fewer expansions on graphs with dense transitions; the
        later passes search the full graph for cheaper plans.
    obstacles : ObstacleGrid, optional
        A room (:mod:`motiongraph.runtime.obstacles`): every pass takes only edges (and
        finishing routes) whose samples keep the body radius from the obstacles, and the
        first pass runs on the graph's edges, not macro edges (``macro_first`` is then
        ignored: committing to 0.3 s of a clip at each choice, its quick pass seldom
        threaded a doorway within the budget).
    first_obstacles : ObstacleGrid, optional
        The grid for the edges out of the start (default ``obstacles``; see
        :func:`motiongraph.runtime.obstacles.planning_grids`).
    walking : WalkingBound, optional
        The room's walking-distance bound to ``target_xz`` for the heuristic (every pass;
        admissible, see :func:`motiongraph.runtime.astar.astar_iter`).
    turning : TurnBounds, optional
        Per-node turning times (:func:`motiongraph.runtime.turnbound.turn_bounds`) for the
        inflated passes' estimate (see :func:`motiongraph.runtime.astar.astar_iter`); the
        passes with ε = 1 do not use it.

    Returns
    -------
    PlanResult

    Raises
    ------
    ValueError
        Bad node, pose, target or parameter.

    Examples
    --------
    Stop where the root arrives: play ``r.edges[:-1]`` in full, then the last edge up to
    ``(r.arrive_sample + 1) / S`` of its duration (samples are at 1/S … S/S of an edge).
    """
    w = weights if weights is not None else PlanWeights()
    # the graph's tables, built on first use, do not count against the budget
    tab = edge_tables(graph)
    timed, fixed = plan_costs(graph, w)
    reach = reach_bounds(graph)
    fin = None if finish is None else finish_lists(graph, finish)
    # in a room the first pass runs on the graph's own edges: a macro edge commits to 0.3 s
    # of its clip, and round walls and through doorways its quick pass found no plan in
    # budgets where the graph's edges found one
    macro_first = macro_first and obstacles is None
    if macro_first:
        macros = macro_tables(graph, tab.top_speed)
        timed_m, fixed_m = macro_plan_costs(graph, w)
    t_begin = clock()
    n_nodes = len(tab.ptr) - 1
    if not 0 <= int(start_node) < n_nodes:
        raise ValueError(f"start_node {start_node} out of range 0..{n_nodes - 1}")
    pose = np.asarray(start_pose, dtype=np.float64).reshape(-1)
    goal = np.asarray(target_xz, dtype=np.float64).reshape(-1)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ValueError(f"start_pose must be finite (heading, x, z), got {pose}")
    if goal.shape != (2,) or not np.isfinite(goal).all():
        raise ValueError(f"target_xz must be a finite (x, z), got {goal}")
    if not (radius >= 0 and cell > 0 and heading_bins >= 1 and max_expansions >= 1):
        raise ValueError(
            f"need radius >= 0, cell > 0, heading_bins >= 1, max_expansions >= 1; got "
            f"{radius}, {cell}, {heading_bins}, {max_expansions}"
        )
    eps = [float(x) for x in heuristic_weights]
    if not eps or any(not (x >= 1.0 and math.isfinite(x)) for x in eps):
        raise ValueError(f"heuristic_weights must be finite and >= 1, got {heuristic_weights}")
    deadline = t_begin + budget_s - WRAP_UP_S
    start = (float(pose[0]), float(pose[1]), float(pose[2]))
    target = (float(goal[0]), float(goal[1]))
    best = None  # (edges, dist, k, t_arr, cost) of the cheapest arrival
    nearest = None  # (edges, dist, t_end, cost) of the closest partial plan
    used = 0
    optimal = False
    for i, e_w in enumerate(eps):
        bound = best[4] if best is not None else math.inf
        coarse = macro_first and i == 0 and len(eps) > 1
        edges, reached, dist, n_exp, k, t_arr, cost, finished = yield from astar_iter(
            macros if coarse else tab,
            timed_m if coarse else timed,
            fixed_m if coarse else fixed,
            int(start_node),
            start,
            target,
            float(radius),
            float(cell),
            int(heading_bins),
            e_w,
            turn_s_per_rad if e_w > 1.0 else 0.0,
            bound,
            deadline,
            int(max_expansions) - used,
            clock,
            fin,
            reach,
            obstacles,
            walking,
            first_obstacles,
            turning,
        )
        used += n_exp
        if coarse:
            edges, k, t_arr, cost = _from_macros(macros, edges, k, t_arr, cost, tab, timed,
                                                 fixed, reached)
        if reached:
            best = (edges, dist, k, t_arr, cost)
        elif best is None and (nearest is None or dist < nearest[1]):
            nearest = (edges, dist, t_arr, cost)
        if finished and e_w <= 1.0:
            optimal = True  # nothing cheaper than `best` exists (up to the quantisation)
        stop = used >= max_expansions or clock() >= deadline
        if stop or optimal or (finished and best is None and i > 0):
            break
    elapsed = clock() - t_begin
    if best is not None:
        edges, dist, k, t_arr, cost = best
        if finish is not None:
            last = int(tab.dst[edges[-1]]) if edges else int(start_node)
            edges = edges + finish.route(np.asarray(graph.arrays["edge_dst"]), last)
        return PlanResult(edges, True, dist, used, elapsed, False, optimal, k, t_arr, cost)
    assert nearest is not None
    edges, dist, t_end, cost = nearest
    return PlanResult(edges, False, dist, used, elapsed, True, False, -1, t_end, cost)
