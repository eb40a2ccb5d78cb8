"""The A* kernel of click-to-go, over plain per-edge tables.

:func:`astar_iter` is one pass of (weighted) A* over states (node, quantised floor position,
heading bin) towards a floor target, as a generator so that a caller can spread it over
several ticks; :mod:`motiongraph.runtime.planner` runs the anytime schedule of passes around
it. The heuristic is the least time in which a walk from the state's node can cover the
straight-line distance left, less the goal radius, by the node's speed tiers
(:class:`motiongraph.runtime.reachbound.ReachBounds`); without them, that distance over the
graph's top speed (:func:`heuristic_s`, :func:`motiongraph.runtime.edgetables.top_speed`).
"""

from __future__ import annotations

import heapq
import math
import time
from array import array
from bisect import bisect_right
from collections.abc import Callable, Generator, Sequence

from motiongraph.runtime.edgetables import EdgeTables
from motiongraph.runtime.obstacles import ObstacleGrid
from motiongraph.runtime.reachbound import ReachBounds
from motiongraph.runtime.turnbound import ANGLE_BINS, TurnBounds
from motiongraph.runtime.walkingbound import WalkingBound

#: Weight of a finishing route's time after the root is within the goal radius (the stop
#: itself), against 1 for the time before it (see :func:`astar_iter`).
FINISH_REST_WEIGHT = 0.25
#: Time to free a pass's records, as a fraction of the time the pass took, kept back from
#: the deadline.
TEARDOWN = 0.03
#: A planning generator yields after every this many expansions, so a caller can spread a
#: plan over several ticks (:class:`motiongraph.runtime.controller.Controller` does).
YIELD_EVERY = 32


def heuristic_s(
    x: float, z: float, target_x: float, target_z: float, radius: float, speed: float
) -> float:
    """A lower bound on the time from floor point (x, z) to within ``radius`` of the target.

    ``max(0, distance − radius) / speed``, seconds, with ``speed`` the top speed in m/s
    (:func:`motiongraph.runtime.edgetables.top_speed`); :func:`astar_iter` inlines the same
    expression.
    """
    return max(0.0, math.hypot(target_x - x, target_z - z) - radius) / speed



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
    bounds: ReachBounds | None = None,
    obstacles: ObstacleGrid | None = None,
    walking: WalkingBound | None = None,
    first_obstacles: ObstacleGrid | None = None,
    turning: TurnBounds | None = None,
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
        to f. Not admissible: it steers a quick pass towards turning first, so that targets
        to the side or behind are reached in fewer expansions.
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
        (``track[n]``: ``(xs, zs, reach)``, the K points' x and z in metres at
        ``track_dt · (1 … K)`` seconds as Python floats and their largest distance from
        the node, as :class:`motiongraph.runtime.obstacles.StopTracks` holds them; the
        collision test is then one look-up where the node keeps that reach from the
        obstacles, as for an edge). The goal is then that a walk
        *plus its finishing route* ends within the radius, not that the root passes
        through it. An arrival costs the walk, plus the route's time until the root is
        first within the radius, plus :data:`FINISH_REST_WEIGHT` of the rest of the route:
        the planner prefers arriving soon and still stopping there. The heuristic stays
        admissible, as that end is at least as far as the target less the radius.
        ``arrive_sample`` is -1 and ``arrive_time_s`` is the walk's duration plus the
        route's time until the root is first within the radius.
    bounds : ReachBounds, optional
        Per-node speed tiers (:func:`motiongraph.runtime.reachbound.reach_bounds`) for the
        heuristic; without them it is the distance over ``tab.top_speed``. Either is a lower
        bound on the time left.
    obstacles : ObstacleGrid, optional
        A room: an edge some of whose samples, placed at the state, may collide is not
        taken (nor arrived on), and a finishing route that may collide does not arrive.
    first_obstacles : ObstacleGrid, optional
        The grid for the edges out of the start (default ``obstacles``; see
        :func:`motiongraph.runtime.obstacles.planning_grids`).
    turning : TurnBounds, optional
        With a turning term (``turn_s_per_rad > 0``): the heuristic part of f is at least
        the time the state's node needs to turn toward the target (or the way round the
        walls), :class:`motiongraph.runtime.turnbound.TurnBounds`, so that a state near
        the target but facing away no longer looks nearly arrived. Not admissible (like
        the turning term); the pruning by ``cost_bound`` keeps the admissible h.
    walking : WalkingBound, optional
        The room's walking-distance bound to the target (:class:`WalkingBound`): the
        heuristic's distance is the larger of it and the straight line, so it goes round
        walls and stays admissible (the speed tiers bound the *arc length* a walk covers,
        and any root path to the target is at least that long).

    Returns
    -------
    edges, reached, final_distance, expanded, arrive_sample, arrive_time_s, cost, finished
        The first seven as in :class:`PlanResult`; ``finished`` is False if the deadline or
        ``max_expansions`` stopped the pass. If not reached, the plan whose end is closest
        to the target.
    """
    t_begin = clock()
    ptr, dst, dur, samp = tab.ptr, tab.dst, tab.duration, tab.samp
    steps, turns, reach = tab.step, tab.turn, tab.reach
    gx, gz = float(target[0]), float(target[1])
    r2 = radius * radius
    inv_v = 1.0 / tab.top_speed if tab.top_speed > 0 else 0.0
    if bounds is not None:
        rb_cum, rb_tau, rb_inv = bounds.cum, bounds.tau, bounds.inv_speed
    else:  # one tier at the top speed, from time 0
        rb_cum = rb_tau = [(0.0,)] * (len(ptr) - 1)
        rb_inv = (inv_v,)
    turn = turn_s_per_rad
    if turning is not None and turn:
        t_tab, t_scale, t_slip = turning.time_s, turning.bins_per_rad, turning.slip
    else:
        t_tab, t_scale, t_slip = None, 0.0, 0.0
    t_stride = ANGLE_BINS + 1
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
            txs, tzs, _ = f_track[n]
            ch, sh = cos(th), sin(th)
            dx, dz = x - gx, z - gz
            for k in range(len(txs)):
                px, pz = txs[k], tzs[k]
                wx = ch * px + sh * pz + dx
                wz = ch * pz - sh * px + dz
                if wx * wx + wz * wz <= r2:
                    return min((k + 1) * f_dt, f_time[n])
            return f_time[n]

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
    if walking is not None:
        w_x0, w_z0, w_inv, w_nx, w_nz, w_len, w_fx, w_fz = walking.lookup()
    else:
        w_x0 = w_z0 = w_inv = 0.0
        w_nx = w_nz = 0
        w_len = w_fx = w_fz = ()
    if obstacles is not None:
        first = first_obstacles if first_obstacles is not None else obstacles
    h0 = 0.0
    dh0 = max(d0, walking.at(x0, z0)) if walking is not None else d0
    if dh0 > radius:
        cn = rb_cum[start_node]
        j = bisect_right(cn, dh0 - radius) - 1
        h0 = rb_tau[start_node][j] + (dh0 - radius - cn[j]) * rb_inv[j] if dh0 < inf else inf
    heap: list[tuple[float, int]] = [(h0 * heuristic_weight, 0)]
    # quantised state (node, cell x, cell z, heading bin) packed into one int, for the same
    # reason; cells are offset to be non-negative for |x|, |z| < 2^21 cells
    n_cells = 1 << 22
    off = 1 << 21
    closed: set[int] = set()
    best_g: dict[int, float] = {}
    # the record whose end is closest to the target (by the walking bound, in a room)
    near_rec, near_d, near_key = 0, d0, dh0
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
            # stop if the next expansion, plus freeing what this pass built (TEARDOWN of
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
        if obstacles is not None:
            grid = obstacles if ri else first
            spare, edge_hits = grid.spare_at(x, z), grid.edge_hits
        else:
            spare = inf
        for e in range(ptr[node], ptr[node + 1]):
            if spare <= reach[e] and edge_hits(samp[e][0], samp[e][1], c, s, x, z, reach[e]):
                continue  # some sample of the edge may be inside an obstacle
            g1 = g + timed[e] + fixed[e]
            if finish is None and d <= radius + reach[e]:
                # the edge may pass within the radius: find the first sample that does
                row = samp[e]
                xs, zs = row[0], row[1]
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
            if finish is not None or turn:
                ch, sh = cos(th1), sin(th1)  # (the finishing route's and the turn term's)
            if finish is not None:
                fx, fz = f_x[n1], f_z[n1]
                wx = ch * fx + sh * fz + x1 - gx
                wz = ch * fz - sh * fx + z1 - gz
                if wx * wx + wz * wz <= r2 and (
                        obstacles is None
                        or not obstacles.edge_hits(f_track[n1][0], f_track[n1][1], ch, sh,
                                                   x1, z1, f_track[n1][2])):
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
            dh = d1
            bx, bz = gx - x1, gz - z1  # where the turning term turns toward
            if walking is not None:
                # WalkingBound.at, inlined
                fx = (x1 - w_x0) * w_inv + 0.5
                fz = (z1 - w_z0) * w_inv + 0.5
                if 0.0 <= fx < w_nx and 0.0 <= fz < w_nz:
                    wi = int(fz) * w_nx + int(fx)
                    dw = w_len[wi]
                    if dw > dh:
                        dh = dw
                    if w_fx[wi] == w_fx[wi]:  # (not nan) along the way round the walls
                        bx, bz = w_fx[wi] - x1, w_fz[wi] - z1
            h1 = 0.0
            if dh > radius:
                if dh == inf:
                    continue  # the target cannot be walked to from here
                # ReachBounds.time_s, inlined
                cn = rb_cum[n1]
                j = bisect_right(cn, dh - radius) - 1
                h1 = rb_tau[n1][j] + (dh - radius - cn[j]) * rb_inv[j]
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
                # bearing of the target (or of the way round the walls) in the new local
                # frame (R^T of the world offset)
                bear = abs(math.atan2(bx * ch - bz * sh, bx * sh + bz * ch))
                f1 += turn * bear
                if t_tab is not None:
                    # the node's least time to turn that far (less the root's slip and
                    # the goal circle's half-angle), when it exceeds the distance's
                    need = bear - t_slip - radius / d1
                    if need > 0.0:
                        ht = t_tab[n1 * t_stride + int(need * t_scale)]
                        if ht > h1:
                            f1 += (ht - h1) * heuristic_weight
            best_g[ckey] = g1
            if dh < near_key:
                near_rec, near_d, near_key = len(r_g), d1, dh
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
        px, pz = samp[e][0][k], samp[e][1][k]
        dist = hypot(c * px + s * pz + r_x[goal] - gx, c * pz - s * px + r_z[goal] - gz)
        edges = walk_to(goal)
        t_arr = math.fsum(dur[i] for i in edges[:-1]) + dur[e] * (k + 1) / len(samp[e][0])
        return edges, True, dist, expanded, k, t_arr, r_g[goal], True
    edges = walk_to(near_rec)
    t_end = math.fsum(dur[i] for i in edges)
    return edges, False, near_d, expanded, -1, t_end, r_g[near_rec], finished

