"""The branch-and-bound kernel of the steering search, over plain per-edge tables.

:func:`branch_and_bound` searches (a first dive depth first, then best first) for the walk
whose root path best follows a wanted floor path (see :mod:`motiongraph.runtime.search` for
the cost and its units); :func:`base_to_go` makes its table of the path-independent costs
still to pay; :func:`path_segments` turns the wanted path into the arc-length segments it
reads. The kernel works on plain Python sequences
(:class:`motiongraph.runtime.edgetables.EdgeTables`), not arrays.
"""

from __future__ import annotations

import heapq
import math
import time
from array import array
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiongraph.runtime.edgetables import EdgeTables
from motiongraph.runtime.obstacles import ObstacleGrid, StopTracks

#: A complete walk whose last edge moves slower than this (arc length over duration, m/s)
#: has stopped, and needs no free floor ahead of it (see :func:`branch_and_bound`).
STILL_M_S = 0.3

#: (seg_s, ox, oz, dx, dz), see :func:`path_segments`.
PathSegments = tuple[
    Sequence[float], Sequence[float], Sequence[float], Sequence[float], Sequence[float]
]


def path_segments(path: np.ndarray) -> PathSegments:
    """The wanted path as segments parameterised by arc length, for the kernel.

    Segment j holds the points ``(ox[j] + (s - seg_s[j]) dx[j], oz[j] + (s - seg_s[j]) dz[j])``
    for ``seg_s[j] <= s <= seg_s[j + 1]``; (dx, dz) is a unit vector. Zero-length pieces are
    dropped, and a last "hold" segment with direction (0, 0) from the path's length to
    infinity keeps the target at the path's end.

    Parameters
    ----------
    path : (P, 2) float
        World floor polyline (x, z), metres; P >= 1 (one point: the path has ended).

    Returns
    -------
    seg_s : list of float, length K + 1
        Arc length where each segment starts, metres, then ``inf``.
    ox, oz, dx, dz : list of float, length K
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if len(p) == 0 or not np.isfinite(p).all():
        raise ValueError(f"path must be (P >= 1, 2) finite floor points, got shape {p.shape}")
    step = np.diff(p, axis=0)
    length = np.hypot(step[:, 0], step[:, 1])
    keep = length > 1e-9
    step, length = step[keep], length[keep]
    starts = p[:-1][keep]
    cum = np.concatenate([[0.0], np.cumsum(length)])
    unit = step / length[:, None] if len(length) else np.zeros((0, 2))
    ox = [*starts[:, 0].tolist(), float(p[-1, 0])]
    oz = [*starts[:, 1].tolist(), float(p[-1, 1])]
    dx = [*unit[:, 0].tolist(), 0.0]
    dz = [*unit[:, 1].tolist(), 0.0]
    return [*cum.tolist(), math.inf], ox, oz, dx, dz


@dataclass(frozen=True, eq=False)
class BaseToGo:
    """The cheapest path-independent cost that must still be paid, per node and time left
    (:func:`base_to_go`), flat for the kernel.

    Attributes
    ----------
    cost : array of float, length N · stride
        ``cost[n · stride + k]``: a lower bound on the ``base`` cost of any walk from node n
        that lasts more than ``k · step`` seconds (k = stride − 1 stands for all longer
        times), m²·s.
    stride : int
        Time steps per node, K + 1.
    inv_step : float
        1 / step, per second; step is the shortest edge duration.
    """

    cost: Sequence[float]
    stride: int
    inv_step: float


def base_to_go(
    base: np.ndarray, dst: np.ndarray, ptr: np.ndarray, duration: np.ndarray, horizon_s: float
) -> BaseToGo:
    """:class:`BaseToGo` for walks of up to ``horizon_s``, by dynamic programming over time.

    With q the shortest edge duration and ``m_e = ceil(duration_e / q)``, the bound for more
    than ``k q`` seconds left at node n is

        T[n, k] = min over edges e out of n of  base_e + (T[dst_e, k − m_e] if k ≥ m_e else 0),

    since a walk that must last more than ``k q`` takes one more edge, after which more
    than ``(k − m_e) q`` is left. ``T`` grows with k, so a caller may round the time left
    down to a step.

    Parameters
    ----------
    base : (E,) float
        Non-negative cost per edge, m²·s.
    dst : (E,) int
    ptr : (N+1,) int
        CSR pointers of out-edges (edges sorted by source; every node has one).
    duration : (E,) float
        Seconds, > 0.
    horizon_s : float
        Longest time left to cover, seconds.
    """
    base = np.asarray(base, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.int64)
    starts = np.asarray(ptr, dtype=np.int64)[:-1]
    duration = np.asarray(duration, dtype=np.float64)
    q = float(duration.min())
    steps = np.ceil(duration / q - 1e-9).astype(np.int64)
    k_count = max(1, math.ceil(horizon_s / q - 1e-9)) + 1
    table = np.zeros((len(starts), k_count))
    for k in range(k_count):
        back = k - steps
        rest = np.where(back >= 0, table[dst, np.maximum(back, 0)], 0.0)
        table[:, k] = np.minimum.reduceat(base + rest, starts)
    # stored as float32, rounded down so that it stays a lower bound
    flat = (table * (1.0 - 1e-6)).astype(np.float32).ravel()
    return BaseToGo(array("f", flat.tobytes()), k_count, 1.0 / q)


def branch_and_bound(
    tab: EdgeTables,
    base: Sequence[float],
    start_node: int,
    start: tuple[float, float, float],
    path: PathSegments,
    s0: float,
    horizon_s: float,
    budget_s: float = math.inf,
    max_expansions: int = 1 << 62,
    clock: Callable[[], float] = time.perf_counter,
    prune: bool = True,
    incumbent: Sequence[int] = (),
    terminal: tuple[float, float, float] | None = None,
    to_go: BaseToGo | None = None,
    obstacles: ObstacleGrid | None = None,
    stop_ahead_m: float = 0.0,
    stops: StopTracks | None = None,
    first_obstacles: ObstacleGrid | None = None,
    stop_obstacles: ObstacleGrid | None = None,
) -> tuple[list[int], float, bool, bool, int]:
    """Branch and bound over walks from ``start_node`` (the kernel).

    The error of a child whose samples all fall on one segment of the path is evaluated in
    closed form from the edge's sample moments (:class:`EdgeTables` ``mom``): for a straight
    target ``P(s) = o + s d`` the sum over samples of ``‖R p_k + t − o − (s + a_k) d‖²``
    expands into per-edge sums of ``‖p‖²``, ``a²``, ``a p``, ``p`` and ``a``, so each child
    costs a dozen multiplications instead of a loop over samples. Children that straddle a
    corner of the path, or that cross the horizon, take the per-sample loop.

    **Order.** Children are ranked by their cost plus a look-ahead (an estimate, not a
    bound): the deviation at the child's end held for the rest of the horizon, plus the
    error a heading off the path by φ would build at the edge's speed v,
    ``∫ (2 v sin(φ/2) τ)² dτ``. The search first dives depth first, best child first (or
    along ``incumbent``), which completes a walk within a few expansions and gives a bound;
    from then on it is best first: the open walk with the best estimate, at any depth, is
    expanded next. A budget that ends early has then spent its expansions where the
    estimate says the optimum is, not only near the end of the first walk.

    **Bounds.** A partial walk is cut when its cost plus a lower bound on what the rest of
    the horizon must add reaches the best complete walk's cost. The bound is the sum of

    - the path-independent edge costs still to pay (``to_go``, per node and time left: the
      cheapest way to fill the horizon with ``base`` costs alone), and
    - the *lag*: on a straight piece of path, the target is the point at the walk's own arc
      length, so the component of the deviation along the path, ``(P′ − P(s)) · d``, can
      only fall (each chord of the walk adds its length to s and at most that to the
      projection). A walk that is ``b`` metres behind its target stays at least that far
      from it, which costs at least ``b²`` per second of samples still to come
      (the horizon left, less the longest sample spacing). It applies while the rest of
      the walk cannot leave the current segment (always, on a steering ray).

    Both are exact lower bounds, so with no budget the result is still the optimum.

    Parameters
    ----------
    tab : EdgeTables
    base : sequence of float, length E
        Path-independent cost per edge (:func:`motiongraph.runtime.search.edge_base_costs`).
    start_node : int
    start : (heading, x, z)
        World floor pose at the start node, radians and metres.
    path : tuple of sequences
        :func:`path_segments` of the wanted path.
    s0 : float
        Arc length along the path at the start, metres.
    horizon_s, budget_s : float
        Seconds.
    max_expansions : int
    clock : callable
        Returns seconds.
    prune : bool
        False for the exhaustive baseline: no bound cuts, depth first in graph order.
    incumbent : sequence of int
        A walk from ``start_node`` to try first (e.g. what is left of the previous plan), so
        that its cost bounds the search from the start.
    terminal : (weight, cos h, sin h) or None
        A heading cost added to complete walks: ``weight · (1 − cos(end heading − h))``.
    to_go : BaseToGo, optional
        :func:`base_to_go` of ``base`` for at least this horizon; None: that bound is 0.
    obstacles : ObstacleGrid, optional
        A room: collisions are a hard constraint. A child edge some of whose samples may
        be inside the obstacles grown by the body radius is no candidate, and neither is a
        complete walk whose end faces an obstacle nearer than ``stop_ahead_m`` (its points
        every 0.25 m up to that distance ahead of the end, along the end heading, must be
        free), so that what follows the horizon has room to stop or turn; a walk whose last
        edge is (nearly) still, slower than :data:`STILL_M_S`, has stopped and needs none.
        If every walk collides, the longest free partial walk is returned (``complete``
        False; possibly empty).
    stop_ahead_m : float
        Metres (see ``obstacles``).
    first_obstacles : ObstacleGrid, optional
        The grid for the edges out of the start (default ``obstacles``; see
        :func:`motiongraph.runtime.obstacles.planning_grids`).
    stop_obstacles : ObstacleGrid, optional
        The grid the stopping routes are tested on (default ``obstacles``): a wider one
        leaves room for the played walk to drift from the plan before it stops.
    stops : StopTracks, optional
        With ``obstacles``: instead of the room ahead, a complete walk must be able to stop
        where it ends: its end node's route into standing, placed at the end frame, must be
        clear too. A walk then always leaves a clear way to stand still, so a later search
        that finds no clear walk can fall back on the rest of this one and that route.

    Returns
    -------
    edges, cost, complete, optimal, expanded
        As in :class:`SearchResult`.
    """
    t_begin = clock()
    t_stop = t_begin + budget_s
    ptr, dst, dur, dts = tab.ptr, tab.dst, tab.duration, tab.dt
    samp, steps, moms, ahead = tab.samp, tab.step, tab.mom, tab.ahead
    arc_end = tab.arc_end
    seg_s, seg_ox, seg_oz, seg_dx, seg_dz = path
    h_eps = horizon_s - 1e-9
    inf = math.inf
    n_inc = len(incumbent)
    arc_speed = tab.arc_speed
    # samples still to come after time t cover at least (horizon - t - max_dt) seconds
    n_samp = len(samp[0][0])
    max_dt = tab.max_duration / n_samp
    if to_go is not None:
        tg, tg_stride, tg_inv_q = to_go.cost, to_go.stride, to_go.inv_step
        tg_last = tg_stride - 1
    else:
        tg, tg_stride, tg_inv_q, tg_last = (0.0,), 0, 0.0, 0
    push, pop = heapq.heappush, heapq.heappop
    reach = tab.reach
    if obstacles is not None:
        spare_at = obstacles.spare_at
        first = first_obstacles if first_obstacles is not None else obstacles
        stop_hits = (stop_obstacles if stop_obstacles is not None else obstacles).edge_hits
    # points ahead of a complete walk's end that must be free, metres: every 0.25 m
    n_ahead = math.ceil(stop_ahead_m / 0.25 - 1e-9)
    ahead_at = [stop_ahead_m * (i + 1) / n_ahead for i in range(n_ahead)]
    still_v2 = 2.0 / 3.0 * STILL_M_S**2  # (ahead[e][5] is 2 v² / 3)

    best_cost = inf
    best_edges: list[int] = []
    # longest partial walk seen, returned if no walk reached the horizon in the budget
    part_t, part_cost, part_link = -1.0, inf, None
    th = start[0]
    j0 = 0
    while s0 > seg_s[j0 + 1]:
        j0 += 1
    # An open entry is (estimate, count, bound, cost, depth, edge, parent frame, on the
    # incumbent); the frame of an expanded node is (node, cos, sin, x, z, arc length, path
    # segment, time, walk), the walk a linked list (last edge, rest) back to the root. A
    # child's frame is made only when it is popped: many pushed children are cut first, once
    # the bound has improved. Entries sit on a stack during the first dive, then on a heap
    # (ordered by estimate, then by the push count, so ties are resolved the same each run).
    root = (int(start_node), math.cos(th), math.sin(th), start[1], start[2], s0, j0, 0.0, None)
    open_: list[tuple[Any, ...]] = [(0.0, 0, 0.0, 0.0, 0, -1, root, n_inc > 0)]
    count = 1
    diving = True
    expanded = 0
    stopped = False
    while open_:
        _, _, bound0, cost0, depth, e_in, parent, on_inc = open_.pop() if diving else pop(open_)
        if prune and bound0 >= best_cost:
            continue  # the bound improved since this entry was pushed
        if depth:
            _, pc, ps, ptx, ptz, parc, pj, pt, plink = parent
            link = (e_in, plink)
            kc, ks, kx, kz = steps[e_in]
            node = dst[e_in]
            c = pc * kc - ps * ks
            s = ps * kc + pc * ks
            tx = pc * kx + ps * kz + ptx
            tz = pc * kz - ps * kx + ptz
            arc0 = parc + arc_end[e_in]
            j = pj
            while arc0 > seg_s[j + 1]:
                j += 1
            t0 = pt + dur[e_in]
            if t0 > part_t or (t0 == part_t and cost0 < part_cost):
                part_t, part_cost, part_link = t0, cost0, link
        else:
            node, c, s, tx, tz, arc0, j, t0, link = root
        if expanded:
            if expanded >= max_expansions:
                stopped = True
                break
            # stop before an expansion that would overrun the budget (the root is always
            # expanded, so some walk is returned)
            now = clock()
            if now + (now - t_begin) / expanded > t_stop:
                stopped = True
                break
        expanded += 1
        # the target on segment j, as seen from this node's frame (R^T of world vectors)
        sj, oxj, ozj, dxj, dzj = seg_s[j], seg_ox[j], seg_oz[j], seg_dx[j], seg_dz[j]
        s_next = seg_s[j + 1]
        rwx = tx - oxj - (arc0 - sj) * dxj
        rwz = tz - ozj - (arc0 - sj) * dzj
        rx, rz = c * rwx - s * rwz, s * rwx + c * rwz
        ddx, ddz = c * dxj - s * dzj, s * dxj + c * dzj
        unit = dxj * dxj + dzj * dzj  # 1 on the path, 0 on the hold segment
        rr = rx * rx + rz * rz
        rd = rx * ddx + rz * ddz
        kids = []
        if obstacles is not None:
            grid = obstacles if depth else first
            spare, edge_hits = grid.spare_at(tx, tz), grid.edge_hits
        else:
            spare = inf
        for e in range(ptr[node], ptr[node + 1]):
            if spare <= reach[e] and edge_hits(samp[e][0], samp[e][1], c, s, tx, tz,
                                               reach[e]):
                continue  # a collision: not a candidate
            dt = dts[e]
            t1 = t0 + dur[e]
            done = t1 >= h_eps
            if done and obstacles is not None:
                # the walk must still be able to stop (or, with no stopping routes, have
                # room ahead), from its end frame
                kc, ks, kx, kz = steps[e]
                ce, se = c * kc - s * ks, s * kc + c * ks
                ex_ = c * kx + s * kz + tx
                ez_ = c * kz - s * kx + tz
                if stops is not None:
                    sxs, szs, sreach = stops[dst[e]]
                    if stop_hits(sxs, szs, ce, se, ex_, ez_, sreach):
                        continue
                elif ahead[e][5] > still_v2:
                    blocked = False
                    for f in ahead_at:
                        if spare_at(ex_ + f * se, ez_ + f * ce) < 0.0:
                            blocked = True
                            break
                    if blocked:
                        continue
            if not done and arc0 + arc_end[e] <= s_next:
                spp, saa, bx, bz, cx, cz, da = moms[e]
                err = spp + unit * saa + n_samp * rr + 2.0 * (
                    rx * cx + rz * cz - ddx * bx - ddz * bz - rd * da
                )
                if err < 0.0:
                    err = 0.0  # rounding of an exact zero
            else:
                xs, zs, ars = samp[e]
                m = n_samp
                if done:
                    # only samples at times <= horizon count
                    m = min(m, int((horizon_s - t0) / dt + 1e-9))
                err = 0.0
                k = j
                for i in range(m):
                    a = arc0 + ars[i]
                    while a > seg_s[k + 1]:
                        k += 1
                    u = a - seg_s[k]
                    x, z = xs[i], zs[i]
                    ex = c * x + s * z + tx - seg_ox[k] - u * seg_dx[k]
                    ez = c * z - s * x + tz - seg_oz[k] - u * seg_dz[k]
                    err += ex * ex + ez * ez
            cost = cost0 + base[e] + err * dt
            if done:
                if terminal is not None:
                    tkc, tks = steps[e][0], steps[e][1]
                    ce, se = c * tkc - s * tks, s * tkc + c * tks
                    cost += terminal[0] * (1.0 - (ce * terminal[1] + se * terminal[2]))
                if cost < best_cost:
                    best_cost = cost
                    best_edges = _walk(link)
                    best_edges.append(e)
                continue
            if not prune:
                kids.append((0.0, e, cost, cost))
                continue
            rest = horizon_s - t1
            # the base costs still to pay (see the docstring)
            k = int(rest * tg_inv_q - 1e-6)
            bound = cost + tg[dst[e] * tg_stride + (k if k < tg_last else tg_last)]
            if bound >= best_cost:
                continue
            lx, lz, al, kc, ks, v2 = ahead[e]
            # deviation at the child's end, in this node's frame
            ex = lx + rx - al * ddx
            ez = lz + rz - al * ddz
            behind = -(ex * ddx + ez * ddz)
            if behind > 0.0 and rest > max_dt and arc0 + al + arc_speed * rest <= s_next:
                bound += behind * behind * (rest - max_dt)  # the lag (see the docstring)
                if bound >= best_cost:
                    continue
            # ordering look-ahead (see the docstring)
            off = unit * (1.0 - (ks * ddx + kc * ddz))
            kids.append((cost + rest * (ex * ex + ez * ez + v2 * off * rest * rest), e, cost,
                         bound))
        d1 = depth + 1
        frame = (node, c, s, tx, tz, arc0, j, t0, link)
        if diving and best_edges and prune:
            # a walk is complete: from now on, best first (what the dive left open too)
            diving = False
            heapq.heapify(open_)
        if not diving:
            for est, e, cost, bound in kids:
                push(open_, (est, count, bound, cost, d1, e, frame, False))
                count += 1
            continue
        if prune:
            # best child on top of the stack: the first dive is the greedy walk, which gives
            # a bound early
            kids.sort(reverse=True)
        else:
            kids.reverse()
        want = -1
        if on_inc and depth < n_inc:
            # the incumbent's next edge goes on top, so the first dive follows it
            want = incumbent[depth]
            for i, kid in enumerate(kids):
                if kid[1] == want:
                    kids.append(kids.pop(i))
                    break
        for est, e, cost, bound in kids:
            open_.append((est, count, bound, cost, d1, e, frame, e == want))
            count += 1
    if best_edges:
        return best_edges, best_cost, True, not stopped, expanded
    part_edges = _walk(part_link)
    return part_edges, (part_cost if part_edges else 0.0), False, not stopped, expanded


def _walk(link: tuple[int, Any] | None) -> list[int]:
    """The edges of a linked walk ``(last edge, (previous edge, (…, None)))``, first first."""
    out = []
    while link is not None:
        out.append(link[0])
        link = link[1]
    out.reverse()
    return out
