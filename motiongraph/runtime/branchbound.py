"""The branch-and-bound kernel of the steering search, over plain per-edge tables.

:func:`branch_and_bound` searches depth first for the walk whose root path best follows a
wanted floor path (see :mod:`motiongraph.runtime.search` for the cost and its units);
:func:`path_segments` turns the wanted path into the arc-length segments it reads. Both work
on plain Python sequences (:class:`motiongraph.runtime.edgetables.EdgeTables`), not arrays.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from motiongraph.runtime.edgetables import EdgeTables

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
) -> tuple[list[int], float, bool, bool, int]:
    """Depth-first branch and bound over walks from ``start_node`` (the kernel).

    The error of a child whose samples all fall on one segment of the path is evaluated in
    closed form from the edge's sample moments (:class:`EdgeTables` ``mom``): for a straight
    target ``P(s) = o + s d`` the sum over samples of ``‖R p_k + t − o − (s + a_k) d‖²``
    expands into per-edge sums of ``‖p‖²``, ``a²``, ``a p``, ``p`` and ``a``, so each child
    costs a dozen multiplications instead of a loop over samples. Children that straddle a
    corner of the path, or that cross the horizon, take the per-sample loop.

    Children are tried cheapest first by their cost plus a look-ahead that is used for
    ordering only (it is not a bound): the deviation at the child's end held for the rest of
    the horizon, plus the error a heading off the path by φ would build at the edge's speed v,
    ``∫ (2 v sin(φ/2) τ)² dτ``. It finds a near-optimal walk early, so the bound cuts sooner
    than with ordering by cost alone.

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
        False for the exhaustive baseline: no bound cuts and children in graph order.
    incumbent : sequence of int
        A walk from ``start_node`` to try first (e.g. what is left of the previous plan), so
        that its cost bounds the search from the start.
    terminal : (weight, cos h, sin h) or None
        A heading cost added to complete walks: ``weight · (1 − cos(end heading − h))``.

    Returns
    -------
    edges, cost, complete, optimal, expanded
        As in :class:`SearchResult`.
    """
    t_begin = clock()
    t_stop = t_begin + budget_s
    ptr, dst, dur, dts = tab.ptr, tab.dst, tab.duration, tab.dt
    sxs, szs, arcs, steps, moms, ahead = tab.sx, tab.sz, tab.arc, tab.step, tab.mom, tab.ahead
    seg_s, seg_ox, seg_oz, seg_dx, seg_dz = path
    h_eps = horizon_s - 1e-9
    inf = math.inf
    n_inc = len(incumbent)

    best_cost = inf
    best_edges: list[int] = []
    # longest partial walk seen, returned if no walk reached the horizon in the budget
    part_t, part_cost, part_edges = -1.0, inf, []
    walk: list[int] = []
    th = start[0]
    j0 = 0
    while s0 > seg_s[j0 + 1]:
        j0 += 1
    # A stack entry is (cost, depth, edge, parent frame, on the incumbent); the frame of an
    # expanded node is (node, cos, sin, x, z, arc length, path segment, time). A child's frame
    # is made only when it is popped: many pushed children are cut first, once the bound has
    # improved.
    root = (int(start_node), math.cos(th), math.sin(th), start[1], start[2], s0, j0, 0.0)
    stack: list[tuple[float, int, int, tuple[Any, ...], bool]] = [(0.0, 0, -1, root, n_inc > 0)]
    expanded = 0
    stopped = False
    while stack:
        cost0, depth, e_in, parent, on_inc = stack.pop()
        if prune and cost0 >= best_cost:
            continue  # the bound improved since this entry was pushed
        if depth:
            del walk[depth - 1 :]
            walk.append(e_in)
            _, pc, ps, ptx, ptz, parc, pj, pt = parent
            kc, ks, kx, kz = steps[e_in]
            node = dst[e_in]
            c = pc * kc - ps * ks
            s = ps * kc + pc * ks
            tx = pc * kx + ps * kz + ptx
            tz = pc * kz - ps * kx + ptz
            arc0 = parc + arcs[e_in][-1]
            j = pj
            while arc0 > seg_s[j + 1]:
                j += 1
            t0 = pt + dur[e_in]
            if t0 > part_t or (t0 == part_t and cost0 < part_cost):
                part_t, part_cost, part_edges = t0, cost0, walk.copy()
        else:
            node, c, s, tx, tz, arc0, j, t0 = root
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
        for e in range(ptr[node], ptr[node + 1]):
            dt = dts[e]
            t1 = t0 + dur[e]
            done = t1 >= h_eps
            ars = arcs[e]
            if not done and arc0 + ars[-1] <= s_next:
                spp, saa, bx, bz, cx, cz, da = moms[e]
                err = spp + unit * saa + len(ars) * rr + 2.0 * (
                    rx * cx + rz * cz - ddx * bx - ddz * bz - rd * da
                )
                if err < 0.0:
                    err = 0.0  # rounding of an exact zero
            else:
                xs, zs = sxs[e], szs[e]
                m = len(xs)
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
                    best_edges = [*walk, e]
                continue
            if not prune:
                kids.append((0.0, e, cost))
                continue
            if cost >= best_cost:
                continue
            # ordering look-ahead (see the docstring), in this node's frame
            lx, lz, al, kc, ks, v2 = ahead[e]
            ex = lx + rx - al * ddx
            ez = lz + rz - al * ddz
            rest = horizon_s - t1
            off = unit * (1.0 - (ks * ddx + kc * ddz))
            kids.append((cost + rest * (ex * ex + ez * ez + v2 * off * rest * rest), e, cost))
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
        d1 = depth + 1
        frame = (node, c, s, tx, tz, arc0, j, t0)
        for _, e, cost in kids:
            stack.append((cost, d1, e, frame, e == want))
    if best_edges:
        return best_edges, best_cost, True, not stopped, expanded
    return part_edges, (part_cost if part_edges else 0.0), False, not stopped, expanded


