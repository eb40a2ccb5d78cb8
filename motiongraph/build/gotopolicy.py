"""The go-to policy: least time to arrive and stand at a floor target, by value iteration
over the graph's edges (Lee and Lee 2004; Treuille, Lee and Popović 2007), baked with the
graph (issue 15, point 2).

A state is a node n and the target in the character's frame at that node: its distance d
(``D`` bins out to the reach, finer near 0: ``d_k = h k + c k²``) and its bearing φ
(``A`` bins over the circle; 0 ahead, +π/2 to the character's +X side). The goal is to
stand at the target, as the click-to-go A* (:mod:`motiongraph.runtime.planner`) defines
it: from node n the character may stop, taking n's quickest route into the standing loop,
and that counts as arriving when the route *ends* within the radius of the target; it
then costs ``t_in + rest_weight · (T_n − t_in)`` seconds, with ``T_n`` the route's time
and ``t_in`` the time along it until the root is first within the radius (A*'s
``FINISH_REST_WEIGHT`` weighting). Or it may take an out-edge e, which costs A*'s price
``duration · (1 + label_cost) + transition_weight · edge_cost`` (seconds), and go on from
the successor state: the target seen from the edge's end, ``R(−Δθ)(p − Δxz)``.

    V(n, d, φ) = min( T(n, d, φ),  min_e  c_e + V(dst_e, d′, φ′) )

with V interpolated bilinearly in (fractional distance index, bearing) at the successor.
Besides the out-edges, the actions include walks of the graph's own edges that play a
clip on (:mod:`motiongraph.build.clipruns`), which carry values farther in a sweep.
Sweeps run in place, block by block of nodes from the last to the first (Gauss-Seidel; a
clip edge leads to the next node), a block skipped when nothing it reads has changed,
until no value changes by more than the tolerance or the sweep limit is reached. The successor's
cells and weights per (edge, state) are fixed for the solve and computed once (or, on a
graph where they would not fit the memory cap, again in every sweep). Every operation is
elementwise numpy in a fixed order (no BLAS, no threads), so the table is the same bytes
on any machine. Successors beyond the reach read the value at the reach plus the rest of
the distance at :attr:`GotoCosts.beyond_s_per_m`. States the solve never reaches stay at
:data:`UNREACHED_S`.

This module needs nothing of the runtime: the weights and the routes into the standing
loop are passed in as plain numbers (:mod:`motiongraph.cli.policies` takes them from the
runtime).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motiongraph.build.clipruns import clip_runs
from motiongraph.core.errors import BuildError

#: The graph file's array of the go-to policy's values, (N, D, A) float32, seconds.
VALUE_ARRAY = "policy_goto_value"
#: Value of a state from which the solve found no way to stand at the target, seconds.
UNREACHED_S = 1000.0
#: Memory the fixed successor cells may take before they are recomputed each sweep, bytes.
CACHE_BYTES = 400_000_000
#: Edges per block of a sweep (whole nodes: a block ends at a node's last out-edge).
_BLOCK_EDGES = 16
#: Nodes per chunk of :func:`stop_cost` (its temporaries are nodes × states × track steps).
_STOP_CHUNK = 16
#: Clip runs the solve adds as actions of its own, seconds (see
#: :func:`motiongraph.build.clipruns.clip_runs`).
RUN_SECONDS = (1.0,)
#: An edge shorter than this is also taken with its clip played on to this length, seconds
#: (0.2: 38 sweeps on the bundled graph, 0.3: 53, 0.25: 50 and a walk 4.6× dearer).
SHORT_S = 0.2


@dataclass(frozen=True)
class GotoGrid:
    """Where the target may be, in the character's frame: the table's states.

    Attributes
    ----------
    reach_m : float
        The farthest distance bin, metres (the table answers clicks up to about this far).
    distance_bins : int
        D, at ``d_k = h k + c k²`` for k = 0 … D−1, with ``d_{D−1} = reach_m``.
    first_step_m : float
        h, the first distance step, metres.
    angle_bins : int
        A, at bearings ``2π a / A``.
    """

    reach_m: float = 8.0
    distance_bins: int = 32
    first_step_m: float = 0.1
    angle_bins: int = 32

    def __post_init__(self) -> None:
        if not (self.distance_bins >= 3 and self.angle_bins >= 8):
            raise BuildError(f"a go-to grid needs at least 3 distance and 8 angle bins, got "
                             f"{self.distance_bins} and {self.angle_bins}")
        if not (math.isfinite(self.reach_m) and self.first_step_m > 0
                and self.first_step_m * (self.distance_bins - 1) <= self.reach_m):
            raise BuildError(f"a go-to grid needs 0 < first step <= reach / (D - 1), got "
                             f"{self.first_step_m} m to {self.reach_m} m in "
                             f"{self.distance_bins} bins")

    @property
    def curvature(self) -> float:
        """c of ``d_k = h k + c k²``, metres."""
        k = self.distance_bins - 1
        return (self.reach_m - self.first_step_m * k) / (k * k)

    def distances(self) -> np.ndarray:
        """(D,) float64 the distance bins, metres."""
        k = np.arange(self.distance_bins, dtype=np.float64)
        return self.first_step_m * k + self.curvature * k * k

    def distance_index(self, d: np.ndarray) -> np.ndarray:
        """Fractional bin index of distances ``d`` (any shape, metres), clipped to
        [0, D − 1]."""
        h, c = self.first_step_m, self.curvature
        d = np.minimum(np.asarray(d, dtype=np.float64), self.reach_m)
        k = d / h if c <= 0 else (np.sqrt(h * h + 4.0 * c * d) - h) / (2.0 * c)
        return np.clip(k, 0.0, self.distance_bins - 1)

    def as_dict(self) -> dict[str, Any]:
        """The grid as JSON values."""
        return {"reach_m": self.reach_m, "distance_bins": self.distance_bins,
                "first_step_m": self.first_step_m, "angle_bins": self.angle_bins}


@dataclass(frozen=True)
class GotoCosts:
    """The click-to-go planner's weights and goal, as plain numbers (see
    :class:`motiongraph.runtime.planner.PlanWeights`).

    Attributes
    ----------
    transition_weight : float
        Seconds per metre of RMS transition cost.
    label_cost : tuple of float
        Extra seconds per second of edge, by label index (missing labels cost 0).
    radius_m : float
        The goal radius: a stop arrives when its route ends this near the target, metres.
    rest_weight : float
        Weight of a stop's time after the root is within the radius.
    grid : GotoGrid
    beyond_s_per_m : float
        Seconds per metre a successor beyond the reach adds to the value at the reach.
    max_sweeps : int
    tolerance_s : float
        The solve stops when no value changed by more than this in a sweep, seconds.
    """

    transition_weight: float
    label_cost: tuple[float, ...] = field(default=())
    radius_m: float = 0.4
    rest_weight: float = 0.25
    grid: GotoGrid = field(default_factory=GotoGrid)
    beyond_s_per_m: float = 1.0
    max_sweeps: int = 150
    tolerance_s: float = 1e-2

    def __post_init__(self) -> None:
        object.__setattr__(self, "label_cost", tuple(float(c) for c in self.label_cost))
        values = (self.transition_weight, self.radius_m, self.rest_weight,
                  self.beyond_s_per_m, self.tolerance_s, *self.label_cost)
        if not all(math.isfinite(v) and v >= 0 for v in values) or self.radius_m <= 0:
            raise BuildError(f"go-to policy weights must be finite and >= 0 with a positive "
                             f"radius, got {self}")
        if self.max_sweeps < 1:
            raise BuildError(f"a go-to solve needs at least one sweep, got {self.max_sweeps}")

    def as_dict(self) -> dict[str, Any]:
        """The weights as JSON values (the graph file's metadata)."""
        return {"transition_weight": self.transition_weight,
                "label_cost": list(self.label_cost), "radius_m": self.radius_m,
                "rest_weight": self.rest_weight, "beyond_s_per_m": self.beyond_s_per_m,
                "max_sweeps": self.max_sweeps, "tolerance_s": self.tolerance_s,
                "grid": self.grid.as_dict()}


@dataclass(frozen=True)
class StopRoutes:
    """Each node's quickest route into the standing loop, as plain arrays (see
    :class:`motiongraph.runtime.idle.IdleRoutes`).

    Attributes
    ----------
    end_xz : (N, 2) float64
        Where the route enters the loop, in the node's frame, metres.
    time_s : (N,) float64
        Its duration, seconds (0 at loop nodes, inf where there is none).
    track : (N, K, 2) float64
        The root along it in the node's frame at times ``track_dt_s · (1 … K)``, metres.
    track_dt_s : float
    """

    end_xz: np.ndarray
    time_s: np.ndarray
    track: np.ndarray
    track_dt_s: float


@dataclass(frozen=True)
class GotoProblem:
    """What a go-to solve needs besides the graph's arrays: weights and the stop routes."""

    costs: GotoCosts
    stops: StopRoutes


@dataclass(frozen=True)
class GotoPolicy:
    """A solved go-to policy.

    Attributes
    ----------
    value : (N, D, A) float32
        Least cost (seconds) to arrive and stand at a target at distance bin k and
        bearing bin a in node n's frame; :data:`UNREACHED_S` where none was found.
    costs : GotoCosts
    sweeps : int
        Sweeps run.
    residual_s : float
        The largest change of the last sweep, seconds.
    seconds : float
        Time the solve took.
    """

    value: np.ndarray
    costs: GotoCosts
    sweeps: int
    residual_s: float
    seconds: float


def stop_cost(stops: StopRoutes, nodes: np.ndarray, px: np.ndarray, pz: np.ndarray,
              radius: float, rest_weight: float) -> np.ndarray:
    """The cost of stopping now, per node and target point.

    Parameters
    ----------
    stops : StopRoutes
    nodes : (M,) int
    px, pz : (S,) float64
        Target points in the node's frame, metres.
    radius, rest_weight : float

    Returns
    -------
    (M, S) float64
        ``t_in + rest_weight (T − t_in)`` where the route ends within ``radius``, else
        :data:`UNREACHED_S`.
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    out = np.full((len(nodes), len(px)), UNREACHED_S)
    r2 = radius * radius
    here = (px * px + pz * pz <= r2)[None, :]
    for lo in range(0, len(nodes), _STOP_CHUNK):
        n = nodes[lo: lo + _STOP_CHUNK]
        end = stops.end_xz[n]
        t_all = stops.time_s[n][:, None]
        inside = ((px[None, :] - end[:, :1]) ** 2 + (pz[None, :] - end[:, 1:]) ** 2 <= r2)
        inside &= np.isfinite(t_all)
        tr = stops.track[n]  # (m, K, 2)
        near = ((tr[:, None, :, 0] - px[None, :, None]) ** 2
                + (tr[:, None, :, 1] - pz[None, :, None]) ** 2 <= r2)  # (m, S, K)
        first = np.argmax(near, axis=2)
        t_in = np.where(near.any(axis=2), (first + 1) * stops.track_dt_s, t_all)
        t_in = np.where(here, 0.0, np.minimum(t_in, t_all))
        with np.errstate(invalid="ignore"):  # (inf − inf where there is no route)
            cost = t_in + rest_weight * (t_all - t_in)
        out[lo: lo + _STOP_CHUNK] = np.where(inside, cost, UNREACHED_S)
    return out


def _successors(grid: GotoGrid, px: np.ndarray, pz: np.ndarray, delta: np.ndarray,
                dst: np.ndarray, beyond_s_per_m: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Where each edge's successor state is read, for every grid state.

    Parameters
    ----------
    grid : GotoGrid
    px, pz : (S,) float64
        The states' target points in the node's frame, metres.
    delta : (M, 3) float64
        The edges' planar transforms (turn, dx, dz).
    dst : (M,) int
        The edges' end nodes.
    beyond_s_per_m : float

    Returns
    -------
    base : (M, S) int32 (int64 for a table of 2³¹ cells or more)
        Flat index of the lower-left cell in the padded (N, D, A + 1) value table.
    fd, fa : (M, S) float32
        Weights of the upper distance and angle cells.
    beyond : (M, S) float32
        Seconds added for a successor beyond the reach.
    """
    bins_a, bins_d = grid.angle_bins, grid.distance_bins
    c, s = np.cos(delta[:, :1]), np.sin(delta[:, :1])
    qx = px[None, :] - delta[:, 1:2]
    qz = pz[None, :] - delta[:, 2:3]
    x1 = qx * c - qz * s  # R(−Δθ) q
    z1 = qx * s + qz * c
    d1 = np.hypot(x1, z1)
    kf = grid.distance_index(d1)
    k0 = np.minimum(np.floor(kf).astype(np.int64), bins_d - 2)
    fd = (kf - k0).astype(np.float32)
    af = np.mod(np.arctan2(x1, z1), 2.0 * np.pi) * (bins_a / (2.0 * np.pi))
    a0 = np.floor(af)
    fa = (af - a0).astype(np.float32)
    a0 = a0.astype(np.int64) % bins_a
    base = (dst[:, None] * bins_d + k0) * (bins_a + 1) + a0
    if base.size and int(base.max()) < 2**31 - bins_a - 2:
        base = base.astype(np.int32)
    beyond = (np.maximum(d1 - grid.reach_m, 0.0) * beyond_s_per_m).astype(np.float32)
    return base, fd, fa, beyond


def solve_goto(arrays: Mapping[str, np.ndarray], problem: GotoProblem) -> GotoPolicy:
    """Solve the go-to policy of a graph.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        The graph's arrays (``node_edge_ptr``, ``edge_dst``, ``edge_delta``,
        ``edge_duration``, ``edge_cost``, ``edge_label``).
    problem : GotoProblem

    Returns
    -------
    GotoPolicy

    Notes
    -----
    Time: sweeps × E × D × A bilinear reads (four gathers each). Memory: the value table
    (N × D × (A + 1) float32) and, while the solve runs, the fixed successor cells, 16
    bytes per (edge, state) when they fit :data:`CACHE_BYTES`.
    """
    t_begin = time.perf_counter()
    costs = problem.costs
    grid = costs.grid
    stops = problem.stops
    ptr = np.asarray(arrays["node_edge_ptr"], dtype=np.int64)
    dst = np.asarray(arrays["edge_dst"], dtype=np.int64)
    delta = np.asarray(arrays["edge_delta"], dtype=np.float64)
    duration = np.asarray(arrays["edge_duration"], dtype=np.float64)
    label = np.asarray(arrays["edge_label"], dtype=np.int64)
    n_nodes, n_edges = len(ptr) - 1, len(dst)
    if stops.end_xz.shape != (n_nodes, 2) or stops.time_s.shape != (n_nodes,) or (
            stops.track.ndim != 3 or stops.track.shape[0] != n_nodes):
        raise BuildError(f"the stop routes do not fit the graph's {n_nodes} nodes")
    if np.any(np.diff(ptr) < 1):
        raise BuildError("a go-to policy needs an out-edge at every node")
    lc = np.zeros(max(int(label.max(initial=0)) + 1, len(costs.label_cost)))
    lc[: len(costs.label_cost)] = costs.label_cost
    price = (duration * (1.0 + lc[label])
             + costs.transition_weight * np.asarray(arrays["edge_cost"], np.float64))
    # the actions: each node's out-edges, then its clip runs, in that order
    src = np.repeat(np.arange(n_nodes), np.diff(ptr))
    parts = [(src, dst, delta, price)] + [clip_runs(arrays, price, t) for t in RUN_SECONDS]
    parts.append(clip_runs(arrays, price, SHORT_S, first=np.arange(n_edges)))
    a_src = np.concatenate([p[0] for p in parts])
    order = np.argsort(a_src, kind="stable")
    dst = np.concatenate([p[1] for p in parts])[order]
    delta = np.concatenate([p[2] for p in parts])[order]
    edge_price = np.concatenate([p[3] for p in parts])[order].astype(np.float32)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(a_src, minlength=n_nodes))])
    n_edges = len(dst)

    bins_d, bins_a = grid.distance_bins, grid.angle_bins
    dist = grid.distances()
    ang = 2.0 * np.pi * np.arange(bins_a) / bins_a
    px = (dist[:, None] * np.sin(ang)[None, :]).ravel()  # (S,), states d-major
    pz = (dist[:, None] * np.cos(ang)[None, :]).ravel()
    n_states = bins_d * bins_a

    # blocks of whole nodes, about _BLOCK_EDGES edges each
    blocks: list[tuple[int, int]] = []
    n0 = 0
    while n0 < n_nodes:
        n1 = int(np.searchsorted(ptr, ptr[n0] + _BLOCK_EDGES, side="right")) - 1
        n1 = min(max(n1, n0 + 1), n_nodes)
        blocks.append((n0, n1))
        n0 = n1
    cache = n_edges * n_states * 16 <= CACHE_BYTES

    def geometry(n0: int, n1: int) -> tuple[np.ndarray, ...]:
        e = slice(int(ptr[n0]), int(ptr[n1]))
        base, fd, fa, beyond = _successors(grid, px, pz, delta[e], dst[e],
                                           costs.beyond_s_per_m)
        return base, fd, fa, beyond + edge_price[e][:, None]

    cells = [geometry(*b) for b in blocks] if cache else None
    terminal = [stop_cost(stops, np.arange(n0, n1), px, pz, costs.radius_m,
                          costs.rest_weight).astype(np.float32) for n0, n1 in blocks]

    # the value table, padded with a copy of angle bin 0 after bin A − 1 so that the four
    # cells of a bilinear read are base, base + 1, base + A + 1 and base + A + 2
    table = np.full((n_nodes, bins_d, bins_a + 1), UNREACHED_S, dtype=np.float32)
    for (n0, n1), t in zip(blocks, terminal, strict=True):
        table[n0:n1, :, :bins_a] = t.reshape(n1 - n0, bins_d, bins_a)
    table[:, :, bins_a] = table[:, :, 0]
    flat = table.reshape(-1)
    row = bins_a + 1
    cells_per_node = bins_d * row
    # each cell with the next one beside it, so that one 8-byte read gives both angle
    # cells of a row (the last cell's partner is never read)
    pair_view = np.zeros((len(flat), 2), dtype=np.float32)
    pair_view[:, 0] = flat
    pair_view[:-1, 1] = flat[1:]
    pairs = pair_view.view(np.complex64).reshape(-1)
    # A block is computed again only when a node its actions lead to has changed since
    # it was last computed (else it would give the same values): the same table as full
    # sweeps, at a fraction of the work once most values have settled.
    reads = [np.unique(dst[ptr[n0]:ptr[n1]]) for n0, n1 in blocks]
    changed = np.zeros(n_nodes, dtype=np.int64)  # the step at which each node last changed
    computed = np.full(len(blocks), -1, dtype=np.int64)
    step = 0
    sweeps, residual = 0, math.inf
    while sweeps < costs.max_sweeps and residual > costs.tolerance_s:
        residual = 0.0
        for i in range(len(blocks) - 1, -1, -1):  # (clip edges lead to the next node)
            if changed[reads[i]].max() < computed[i]:
                continue
            step += 1
            computed[i] = step
            n0, n1 = blocks[i]
            base, fd, fa, add = cells[i] if cells is not None else geometry(n0, n1)
            lo = pairs.take(base)  # (cell, next cell) of the lower distance row
            hi = pairs.take(base + row)
            v00 = lo.real.copy()
            v10 = hi.real.copy()
            v01 = lo.imag - v00
            v01 *= fa
            v00 += v01  # the lower distance row, interpolated in angle
            v11 = hi.imag - v10
            v11 *= fa
            v10 += v11  # the upper one
            v10 -= v00
            v10 *= fd
            v00 += v10
            v00 += add  # q of every edge of the block, (M, S)
            best = np.minimum.reduceat(v00, ptr[n0:n1] - ptr[n0], axis=0)
            np.minimum(best, terminal[i], out=best)
            np.minimum(best, np.float32(UNREACHED_S), out=best)
            new = best.reshape(n1 - n0, bins_d, bins_a)
            old = table[n0:n1, :, :bins_a]
            moved = np.abs(old - new).max(axis=(1, 2))
            changed[n0:n1][moved > 0] = step
            residual = max(residual, float(moved.max()))
            table[n0:n1, :, :bins_a] = new
            table[n0:n1, :, bins_a] = new[:, :, 0]
            c0, c1 = n0 * cells_per_node, n1 * cells_per_node
            pair_view[c0:c1, 0] = flat[c0:c1]
            pair_view[max(c0 - 1, 0):c1 - 1, 1] = flat[max(c0, 1):c1]
        sweeps += 1
    value = np.ascontiguousarray(table[:, :, :bins_a])
    return GotoPolicy(value, costs, sweeps, residual, time.perf_counter() - t_begin)


def goto_arrays(policy: GotoPolicy) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The graph file's array and the ``policies["goto"]`` metadata of a solved policy.

    Returns
    -------
    arrays : dict
        ``{VALUE_ARRAY: (N, D, A) float32}``.
    meta : dict
        The weights and grid (:meth:`GotoCosts.as_dict`), ``sweeps``, ``residual_s``,
        ``bytes`` and ``seconds`` (the solve time; the graph file leaves it out).
    """
    value = np.ascontiguousarray(policy.value, dtype="<f4")
    meta = policy.costs.as_dict() | {
        "sweeps": policy.sweeps, "residual_s": float(np.float32(policy.residual_s)),
        "bytes": int(value.nbytes), "seconds": round(policy.seconds, 3)}
    return {VALUE_ARRAY: value}, meta
