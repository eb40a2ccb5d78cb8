"""Click-to-go: A* over (node, quantised floor position, heading bin) to reach a target.

The cost of a walk is its time plus a weighted transition cost plus label costs, and the
heuristic is the straight-line distance left (less the goal radius) over the graph's top speed
(:func:`motiongraph.runtime.search.top_speed`), which never overestimates: a sample t
seconds after a state is at most ``top_speed · t`` from it, and every cost term is at least
the time taken.
The goal test is on edge *samples*, so the walk may end mid-edge: the result says at which
sample (and time) the root comes within the radius, and the caller stops there.

Two states in the same grid cell with the same heading bin at the same node are treated as
one (closed set on the quantised state), which is what keeps the search small; the plan is
therefore optimal only up to that quantisation (cell 0.25 m, 16 bins by default).

Plain A* with this heuristic needs 10⁵–10⁶ expansions for a 10 m target on the bundled
graph (seconds in Python): the heuristic assumes running at 3.3 m/s in a straight line while
most plans walk at about 1.3 m/s and must first turn. So :func:`plan_to_target` is anytime:
a first weighted pass (f = g + 3 h plus a turning term) finds a plan in a few milliseconds,
then passes with ε = 2, 1.5 and 1 look for cheaper plans, pruned by the best cost so far,
until the budget ends. Only a finished ε = 1 pass proves the plan optimal.

The kernel (:func:`astar_iter`) runs on the plain per-edge tables of
:func:`motiongraph.runtime.search.edge_tables`; :func:`plan_iter` and :func:`plan_to_target` are
the wrappers.
"""

from __future__ import annotations

import heapq
import math
import time
import weakref
from array import array
from collections.abc import Callable, Generator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motiongraph.runtime.idle import TRACK_DT_S
from motiongraph.runtime.search import (
    ArraysLike,
    EdgeTables,
    cached_per_graph,
    edge_tables,
    gc_paused,
    graph_arrays,
)

# per-edge costs by (id(edge_samples), weights) (see motiongraph.runtime.search.cached_per_graph)
_COSTS: dict[tuple, tuple[weakref.ref[Any], tuple[list[float], list[float]]]] = {}

#: Heuristic weights ε of the anytime passes (see :func:`plan_to_target`). A first pass at
#: ε = 3 reaches most targets 2-15 m away on the bundled graph within a few milliseconds,
#: while plain A* (ε = 1) needs 10⁵-10⁶ expansions there, seconds in Python.
HEURISTIC_WEIGHTS = (3.0, 2.0, 1.5, 1.0)
#: Turning term of the inflated passes, seconds per radian of bearing (see :func:`astar_iter`).
TURN_S_PER_RAD = 1.0
#: Weight of a finishing route's time after the root is within the goal radius (the stop
#: itself), against 1 for the time before it (see :func:`astar_iter`).
FINISH_REST_WEIGHT = 0.25
#: Time to free a pass's records, as a fraction of the time the pass took (measured).
TEARDOWN = 0.03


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


def heuristic_s(
    x: float, z: float, target_x: float, target_z: float, radius: float, speed: float
) -> float:
    """A lower bound on the time from floor point (x, z) to within ``radius`` of the target.

    ``max(0, distance − radius) / speed``, seconds, with ``speed`` the top speed in m/s
    (:func:`motiongraph.runtime.search.top_speed`); :func:`astar_iter` inlines the same expression.
    """
    return max(0.0, math.hypot(target_x - x, target_z - z) - radius) / speed


def plan_costs(graph: ArraysLike, weights: PlanWeights) -> tuple[list[float], list[float]]:
    """Per-edge cost parts of the planner, seconds (cached per graph and weights).

    Returns
    -------
    timed : list of float, length E
        ``duration · (1 + label_cost[label])``: the part spread evenly along the edge.
    fixed : list of float, length E
        ``transition_weight · edge_cost``: paid in full on entering the edge.
    """

    def compute(a: Mapping[str, np.ndarray]) -> tuple[list[float], list[float]]:
        label = np.asarray(a["edge_label"], dtype=np.int64)
        n = max(int(label.max()) + 1 if len(label) else 0, len(weights.label_cost))
        lc = np.zeros(n)
        lc[: len(weights.label_cost)] = weights.label_cost
        duration = np.asarray(a["edge_duration"], dtype=np.float64)
        timed = duration * (1.0 + lc[label])
        fixed = weights.transition_weight * np.asarray(a["edge_cost"], dtype=np.float64)
        return timed.tolist(), fixed.tolist()

    return cached_per_graph(
        _COSTS, graph, (weights.transition_weight, weights.label_cost), compute
    )


def drive(steps: Generator[None, None, Any]) -> Any:
    """Run a planning generator (:func:`astar_iter`, :func:`plan_iter`) to its end and
    return its result."""
    while True:
        try:
            next(steps)
        except StopIteration as stop:
            return stop.value


#: A planning generator yields after every this many expansions, so a caller can spread a
#: plan over several ticks (:class:`motiongraph.runtime.controller.Controller` does).
YIELD_EVERY = 32


def astar_iter(
    tab: EdgeTables,
    timed: Sequence[float],
    fixed: Sequence[float],
    start_node: int,
    start: tuple[float, float, float],
    target: tuple[float, float],
    radius: float,
    cell: float,
    heading_bins: int,
    heuristic_weight: float = 1.0,
    turn_s_per_rad: float = 0.0,
    cost_bound: float = math.inf,
    deadline: float = math.inf,
    max_expansions: int = 1 << 62,
    clock: Callable[[], float] = time.perf_counter,
    finish: tuple | None = None,
) -> Generator[None, None, tuple[list[int], bool, float, int, int, float, float, bool]]:
    """One A* pass from ``start_node`` to within ``radius`` of ``target`` (the kernel), as a
    generator: it yields every :data:`YIELD_EVERY` expansions and returns its result.

    Parameters
    ----------
    tab : EdgeTables
    timed, fixed : sequences of float, length E
        :func:`plan_costs`.
    start_node : int
    start : (heading, x, z)
        World floor pose at the start node, radians and metres.
    target : (x, z)
        Metres.
    radius, cell : float
        Metres.
    heading_bins : int
    heuristic_weight : float
        ε of weighted A*: f = g + ε h. With ε = 1 (and no turn term) the first arrival
        popped is the cheapest (up to the quantisation); with ε > 1 (and no turn term) it
        costs at most ε times that.
    turn_s_per_rad : float
        Adds this many seconds per radian between the heading and the bearing of the target
        to f. Not admissible: it steers a quick pass towards turning first, which on the
        bundled graph cuts the expansions to a first arrival about five-fold for targets to
        the side or behind.
    cost_bound : float
        States whose g + h (unweighted, a lower bound) reaches this are dropped: a plan of
        that cost is already known.
    deadline : float
        Clock time at which to stop, seconds.
    max_expansions : int
    clock : callable
    finish : (cost, x, z, time, track, track_dt), optional
        Per node, a fixed finishing route: its price (seconds), where it ends in the
        node's frame (x, z, metres), its duration (seconds), and the root's path along it
        ((N, K, 2) metres at ``track_dt · (1 … K)`` seconds). The goal is then that a walk
        *plus its finishing route* ends within the radius, not that the root passes
        through it. An arrival costs the walk, plus the route's time until the root is
        first within the radius, plus :data:`FINISH_REST_WEIGHT` of the rest of the route:
        the planner prefers arriving soon and still stopping there. The heuristic stays
        admissible, as that end is at least as far as the target less the radius.
        ``arrive_sample`` is -1 and ``arrive_time_s`` is the walk's duration plus the
        route's time until the root is first within the radius.

    Returns
    -------
    edges, reached, final_distance, expanded, arrive_sample, arrive_time_s, cost, finished
        The first seven as in :class:`PlanResult`; ``finished`` is False if the deadline or
        ``max_expansions`` stopped the pass. If not reached, the plan whose end is closest
        to the target.
    """
    t_begin = clock()
    ptr, dst, dur, sxs, szs = tab.ptr, tab.dst, tab.duration, tab.sx, tab.sz
    steps, turns, reach = tab.step, tab.turn, tab.reach
    gx, gz = float(target[0]), float(target[1])
    r2 = radius * radius
    inv_v = 1.0 / tab.top_speed if tab.top_speed > 0 else 0.0
    w_inv_v = heuristic_weight * inv_v
    turn = turn_s_per_rad
    inv_cell = 1.0 / cell
    two_pi = 2.0 * math.pi
    bin_scale = heading_bins / two_pi
    hypot, floor = math.hypot, math.floor
    push, pop = heapq.heappush, heapq.heappop
    inf = math.inf

    cos, sin = math.cos, math.sin
    th0, x0, z0 = start
    d0 = hypot(gx - x0, gz - z0)
    if finish is not None:
        f_cost, f_x, f_z, f_time, f_track, f_dt = finish

        def first_inside(n: int, th: float, x: float, z: float) -> float:
            """Seconds along node n's finishing route until the root is within the radius
            (0 if it is at the node already; else to the track's step)."""
            if (x - gx) ** 2 + (z - gz) ** 2 <= r2:
                return 0.0
            tr = f_track[n]
            ch, sh = cos(th), sin(th)
            wx = ch * tr[:, 0] + sh * tr[:, 1] + (x - gx)
            wz = ch * tr[:, 1] - sh * tr[:, 0] + (z - gz)
            inside = np.flatnonzero(wx * wx + wz * wz <= r2)
            t = (int(inside[0]) + 1) * f_dt if len(inside) else f_time[n]
            return min(t, f_time[n])

        c0, s0 = cos(th0), sin(th0)
        fx, fz = f_x[start_node], f_z[start_node]
        d_end = hypot(c0 * fx + s0 * fz + x0 - gx, c0 * fz - s0 * fx + z0 - gz)
        if d_end <= radius:
            t_in = first_inside(start_node, th0, x0, z0)
            cost = t_in + FINISH_REST_WEIGHT * (f_time[start_node] - t_in)
            return [], True, d_end, 0, -1, t_in, cost, True
    elif d0 <= radius:
        return [], True, d0, 0, -1, 0.0, 0.0, True
    # Records in flat typed arrays, not tuples: tearing down 10⁴ tuples of floats takes
    # milliseconds, which would overrun the budget. Record i: parent, edge taken (record 0 is
    # the start), heading, x, z and g at the edge's end; an arrival record (its sample index
    # in `arrivals`) keeps the pose of its edge's start instead. The heap holds (f, record);
    # record numbers grow, so ties are first-in first-out.
    r_parent, r_edge = array("q", [-1]), array("q", [-1])
    r_th, r_x, r_z, r_g = array("d", [th0]), array("d", [x0]), array("d", [z0]), array("d", [0.0])
    arrivals: dict[int, int] = {}
    heap: list[tuple[float, int]] = [(max(0.0, d0 - radius) * w_inv_v, 0)]
    # quantised state (node, cell x, cell z, heading bin) packed into one int, for the same
    # reason; cells are offset to be non-negative for |x|, |z| < 2^21 cells
    n_cells = 1 << 22
    off = 1 << 21
    closed: set[int] = set()
    best_g: dict[int, float] = {}
    near_rec, near_d = 0, d0  # the record whose end is closest to the target
    expanded = 0
    goal = -1
    finished = True
    while heap:
        _, ri = pop(heap)
        if ri in arrivals:
            goal = ri  # arrivals are queued at f = g, so this is the cheapest
            break
        node = dst[r_edge[ri]] if ri else start_node
        th, x, z = r_th[ri], r_x[ri], r_z[ri]
        key = (
            (node * n_cells + floor(x * inv_cell) + off) * n_cells + floor(z * inv_cell) + off
        ) * heading_bins + int(th % two_pi * bin_scale)
        if key in closed:
            continue
        closed.add(key)
        if expanded:
            if expanded >= max_expansions:
                finished = False
                break
            now = clock()
            spent = now - t_begin
            # stop if the next expansion, plus freeing what this pass built (about 3% of
            # the time it took to build), would overrun the deadline
            if now + spent / expanded + TEARDOWN * spent > deadline:
                finished = False
                break
        expanded += 1
        if not expanded % YIELD_EVERY:
            yield
        g = r_g[ri]
        c, s = cos(th), sin(th)
        d = hypot(gx - x, gz - z)
        for e in range(ptr[node], ptr[node + 1]):
            g1 = g + timed[e] + fixed[e]
            if finish is None and d <= radius + reach[e]:
                # the edge may pass within the radius: find the first sample that does
                xs, zs = sxs[e], szs[e]
                n = len(xs)
                for k in range(n):
                    px, pz = xs[k], zs[k]
                    wx = c * px + s * pz + x - gx
                    wz = c * pz - s * px + z - gz
                    if wx * wx + wz * wz <= r2:
                        gk = g + fixed[e] + timed[e] * (k + 1) / n
                        if gk < cost_bound:
                            arrivals[len(r_g)] = k
                            push(heap, (gk, len(r_g)))
                            r_parent.append(ri)
                            r_edge.append(e)
                            r_th.append(th)
                            r_x.append(x)
                            r_z.append(z)
                            r_g.append(gk)
                        break
            _, _, kx, kz = steps[e]
            x1 = c * kx + s * kz + x
            z1 = c * kz - s * kx + z
            th1 = th + turns[e]
            n1 = dst[e]
            if finish is not None:
                ch, sh = cos(th1), sin(th1)
                fx, fz = f_x[n1], f_z[n1]
                wx = ch * fx + sh * fz + x1 - gx
                wz = ch * fz - sh * fx + z1 - gz
                if wx * wx + wz * wz <= r2:
                    t_in = first_inside(n1, th1, x1, z1)
                    gk = g1 + t_in + FINISH_REST_WEIGHT * (f_time[n1] - t_in)
                    if gk < cost_bound:
                        arrivals[len(r_g)] = -1
                        push(heap, (gk, len(r_g)))
                        r_parent.append(ri)
                        r_edge.append(e)
                        r_th.append(th1)
                        r_x.append(x1)
                        r_z.append(z1)
                        r_g.append(gk)
            ckey = (
                (n1 * n_cells + floor(x1 * inv_cell) + off) * n_cells
                + floor(z1 * inv_cell)
                + off
            ) * heading_bins + int(th1 % two_pi * bin_scale)
            if ckey in closed or best_g.get(ckey, inf) <= g1:
                continue
            d1 = hypot(gx - x1, gz - z1)
            h1 = max(0.0, d1 - radius) * inv_v
            if g1 + h1 >= cost_bound:
                continue  # g + h is a lower bound of any plan through here
            f1 = g1 + h1 * heuristic_weight
            if finish is not None and heuristic_weight > 1.0:
                # inflated passes also count this node's finishing route (its price, with
                # the jump penalty): arrivals are queued with the route's time added, and
                # without it every state nearer the start would look cheaper than them
                # (not admissible, like the turn term)
                f1 += f_cost[n1]
            if turn and d1 > radius:
                # bearing of the target in the new local frame (R^T of the world offset)
                bx, bz = gx - x1, gz - z1
                ch, sh = cos(th1), sin(th1)
                f1 += turn * abs(math.atan2(bx * ch - bz * sh, bx * sh + bz * ch))
            best_g[ckey] = g1
            if d1 < near_d:
                near_rec, near_d = len(r_g), d1
            push(heap, (f1, len(r_g)))
            r_parent.append(ri)
            r_edge.append(e)
            r_th.append(th1)
            r_x.append(x1)
            r_z.append(z1)
            r_g.append(g1)

    def walk_to(ri: int) -> list[int]:
        out = []
        while ri > 0:
            out.append(r_edge[ri])
            ri = r_parent[ri]
        return out[::-1]

    if goal >= 0 and arrivals[goal] < 0:
        # a walk and its finishing route (from the record's node, at the record's pose)
        c, s = cos(r_th[goal]), sin(r_th[goal])
        n1 = dst[r_edge[goal]]
        fx, fz = f_x[n1], f_z[n1]
        dist = hypot(c * fx + s * fz + r_x[goal] - gx, c * fz - s * fx + r_z[goal] - gz)
        edges = walk_to(goal)
        t_arr = math.fsum(dur[i] for i in edges) + first_inside(n1, r_th[goal], r_x[goal],
                                                                 r_z[goal])
        return edges, True, dist, expanded, -1, t_arr, r_g[goal], True
    if goal >= 0:
        e, k = r_edge[goal], arrivals[goal]
        c, s = cos(r_th[goal]), sin(r_th[goal])
        px, pz = sxs[e][k], szs[e][k]
        dist = hypot(c * px + s * pz + r_x[goal] - gx, c * pz - s * px + r_z[goal] - gz)
        edges = walk_to(goal)
        t_arr = math.fsum(dur[i] for i in edges[:-1]) + dur[e] * (k + 1) / len(sxs[e])
        return edges, True, dist, expanded, k, t_arr, r_g[goal], True
    edges = walk_to(near_rec)
    t_end = math.fsum(dur[i] for i in edges)
    return edges, False, near_d, expanded, -1, t_end, r_g[near_rec], finished


def plan_to_target(*args: Any, **kwargs: Any) -> PlanResult:
    """The cheapest walk from ``start_node`` that brings the root within ``radius`` of a
    target: :func:`plan_iter` with the same arguments, run to its end (with the cyclic
    garbage collector paused)."""
    with gc_paused():
        return drive(plan_iter(*args, **kwargs))


def plan_iter(
    graph: ArraysLike,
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
) -> Generator[None, None, PlanResult]:
    """The cheapest walk from ``start_node`` that brings the root within ``radius`` of a target,
    as a generator that yields every :data:`YIELD_EVERY` expansions and returns a
    :class:`PlanResult` (:func:`plan_to_target` runs it to its end).

    Anytime: a first pass with an inflated heuristic and a turning term finds a plan quickly,
    then passes with smaller weights look for cheaper ones, each pruned by the best cost so
    far (with the admissible g + h), until the budget or ``max_expansions`` runs out or a
    pass with weight 1 finishes: that pass is plain A* with the admissible heuristic, so the
    plan is then optimal up to the quantisation. If no pass arrives, the plan whose end is
    closest to the target is returned with ``partial=True``.

    Parameters
    ----------
    graph : MotionGraph or mapping of str to ndarray
    start_node : int
    start_pose : (3,) float
        World floor pose (heading, x, z) of the start node's frame, radians and metres.
    target_xz : (2,) float
        World floor point (x, z), metres.
    radius : float
        Goal radius, metres.
    weights : PlanWeights, optional
    budget_s : float
        Wall-clock budget of the call, seconds.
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
        Turning term of the passes with ε > 1 (see :func:`astar_iter`), seconds per radian.
    finish : IdleRoutes, optional
        End standing: every walk continues with its last node's route into the standing
        loop (:func:`motiongraph.runtime.idle.idle_routes`), and the goal is that this route *ends*
        within the radius. ``edges`` then include the route, ``arrive_time_s`` is the time
        until the root is first within the radius, and ``arrive_sample`` is -1.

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
    t_begin = clock()
    w = weights if weights is not None else PlanWeights()
    tab = edge_tables(graph)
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
    timed, fixed = plan_costs(graph, w)
    fin = None
    if finish is not None:
        fin = (finish.cost_s.tolist(), finish.end[:, 1].tolist(), finish.end[:, 2].tolist(),
               finish.time_s.tolist(), finish.track, TRACK_DT_S)
    deadline = t_begin + budget_s
    start = (float(pose[0]), float(pose[1]), float(pose[2]))
    target = (float(goal[0]), float(goal[1]))
    best = None  # (edges, dist, k, t_arr, cost) of the cheapest arrival
    nearest = None  # (edges, dist, t_end, cost) of the closest partial plan
    used = 0
    optimal = False
    for i, e_w in enumerate(eps):
        bound = best[4] if best is not None else math.inf
        edges, reached, dist, n_exp, k, t_arr, cost, finished = yield from astar_iter(
            tab,
            timed,
            fixed,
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
        )
        used += n_exp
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
            edges = edges + finish.route(np.asarray(graph_arrays(graph)["edge_dst"]), last)
        return PlanResult(edges, True, dist, used, elapsed, False, optimal, k, t_arr, cost)
    assert nearest is not None
    edges, dist, t_end, cost = nearest
    return PlanResult(edges, False, dist, used, elapsed, True, False, -1, t_end, cost)
