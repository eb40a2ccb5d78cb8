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
clip on (:mod:`motiongraph.build.clipruns`): they skip the interpolation along the way,
which lowers the values where single short edges would blur them.

The bilinear reads are fixed for the solve: each (action, state) reads four cells with
four weights, a sparse row (``scipy.sparse`` CSR, float32), computed once. A sweep updates
one node at a time, from the last node to the first (Gauss-Seidel: a clip edge leads to the
next node, so a sweep carries values back along a whole clip, and every node reads the
values its successors got earlier in the same sweep), until no value changes by more than
the tolerance or the sweep limit is reached. A node's update is one sparse product over its
actions' rows and a minimum; nodes are not grouped, since a node updated from the values
of a sweep before converges about three times slower (38 sweeps on the bundled graph
where one at a time takes 13). Every operation is in a fixed order (no BLAS, no threads),
so the table is the same bytes on every run on a machine, whatever the thread settings.
Successors beyond the reach read the value at the reach plus the rest of the distance at
:attr:`GotoCosts.beyond_s_per_m`. States the solve never reaches stay at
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

try:  # scipy's own CSR product, y += A x, called on slices without a matrix object
    from scipy.sparse._sparsetools import csr_matvec as _csr_matvec
except ImportError:  # pragma: no cover - (a scipy that moved it: the public class)
    _csr_matvec = None

#: The graph file's array of the go-to policy's values, (N, D, A) float32, seconds.
VALUE_ARRAY = "policy_goto_value"
#: Value of a state from which the solve found no way to stand at the target, seconds.
UNREACHED_S = 1000.0
#: Memory the fixed successor reads may take before they are recomputed each sweep, bytes
#: (36 bytes per (action, state): four cells, four weights and the action's price; the
#: bundled graph's take 340 MB).
CACHE_BYTES = 1_000_000_000
#: (Node, point) pairs per chunk of :func:`stop_cost` (its temporaries are pairs × track
#: steps).
_STOP_CHUNK = 2048
#: Actions per chunk of the successor geometry (its float32 temporaries, actions × states
#: each, then stay in the core's cache).
_CHUNK_ACTIONS = 32
#: Clip runs the solve adds as actions of its own, seconds (see
#: :func:`motiongraph.build.clipruns.clip_runs`).
RUN_SECONDS = (1.0,)
#: An edge shorter than this is also taken with its clip played on to this length, seconds
#: (without these runs, or without the 1 s ones, values on the bundled graph come out
#: 0.07 and 0.03 s dearer on average and up to 1.7 and 1.1 s).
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
        The solve stops when no value changed by more than this in a sweep, seconds. The
        changes about halve from one sweep to the next, so the table is then within about
        the last change of the converged one (on the bundled graph: 12 sweeps, last change
        0.021 s, every value within 0.016 s of a solve run to 1e-5 s; 13 sweeps for 1e-2 s).
    """

    transition_weight: float
    label_cost: tuple[float, ...] = field(default=())
    radius_m: float = 0.4
    rest_weight: float = 0.25
    grid: GotoGrid = field(default_factory=GotoGrid)
    beyond_s_per_m: float = 1.0
    max_sweeps: int = 150
    tolerance_s: float = 5e-2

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

    Notes
    -----
    Only the (node, point) pairs whose route ends within the radius are looked at along
    the route's track: a few dozen points per node of a grid's thousand.
    """
    nodes = np.asarray(nodes, dtype=np.int64)
    px, pz = np.asarray(px, dtype=np.float64), np.asarray(pz, dtype=np.float64)
    out = np.full((len(nodes), len(px)), UNREACHED_S)
    r2 = radius * radius
    end = stops.end_xz[nodes]
    t_all = stops.time_s[nodes]
    inside = ((px[None, :] - end[:, :1]) ** 2 + (pz[None, :] - end[:, 1:]) ** 2 <= r2)
    inside &= np.isfinite(t_all)[:, None]
    row, col = np.nonzero(inside)
    t_all = t_all[row]
    t_in = t_all.copy()
    for lo in range(0, len(row), _STOP_CHUNK):  # (pairs × track steps temporaries)
        i = slice(lo, lo + _STOP_CHUNK)
        tr = stops.track[nodes[row[i]]]  # (P, K, 2)
        near = (tr[:, :, 0] - px[col[i], None]) ** 2
        near += (tr[:, :, 1] - pz[col[i], None]) ** 2
        near = near <= r2
        found = near.any(axis=1)
        t_in[i][found] = (np.argmax(near[found], axis=1) + 1) * stops.track_dt_s
    here = px[col] ** 2 + pz[col] ** 2 <= r2
    t_in = np.where(here, 0.0, np.minimum(t_in, t_all))
    out[row, col] = t_in + rest_weight * (t_all - t_in)
    return out


def _successors(grid: GotoGrid, px: np.ndarray, pz: np.ndarray, delta: np.ndarray,
                dst: np.ndarray, cells: np.ndarray | None = None,
                weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where each action's successor state is read, for every grid state: the four cells
    of the bilinear read and their weights.

    Parameters
    ----------
    grid : GotoGrid
    px, pz : (S,) float32
        The states' target points in the node's frame, metres.
    delta : (M, 3) float64
        The actions' planar transforms (turn, dx, dz).
    dst : (M,) int
        The actions' end nodes.
    cells, weights : ndarray, optional
        Where to write the cells and weights, of their shapes below.

    Returns
    -------
    cells : (M, S, 4) int32
        Flat indices into the (N, D, A) value table: (k0, a0), (k0, a0 + 1), (k0 + 1,
        a0), (k0 + 1, a0 + 1) of the end node, bearings modulo A.
    weights : (M, S, 4) float32
        Their bilinear weights (summing to 1).
    beyond : (M, S) float32
        Metres by which the successor lies beyond the reach (0 within it).

    Notes
    -----
    The target seen from the action's end is ``R(−Δθ)(p − Δxz)``: at the distance
    ``|p − Δxz|`` and the bearing of ``p − Δxz`` less Δθ, so no rotation is computed.
    """
    bins_d, bins_a = grid.distance_bins, grid.angle_bins
    qx = px[None, :] - delta[:, 1:2].astype(np.float32)
    qz = pz[None, :] - delta[:, 2:3].astype(np.float32)
    dist = qx * qx
    dist += qz * qz
    np.sqrt(dist, out=dist)
    h, c = np.float32(grid.first_step_m), np.float32(grid.curvature)
    kf = np.minimum(dist, np.float32(grid.reach_m))
    if c > 0:  # d = h k + c k² solved for k
        kf *= 4 * c
        kf += h * h
        np.sqrt(kf, out=kf)
        kf -= h
        kf /= 2 * c
    else:
        kf /= h
    np.clip(kf, 0, bins_d - 1, out=kf)  # (rounding at 0 and at the reach)
    k0 = np.floor(kf)
    np.minimum(k0, np.float32(bins_d - 2), out=k0)
    fd = kf
    fd -= k0  # (all float32: a mixed-type operation casts through buffers, far slower)
    # the bearing in bins, in [0, A): the bearing of q in (−A/2, A/2], less the turn
    # (taken into [−π, π)), plus A
    per_bin = bins_a / (2.0 * np.pi)
    turn = np.mod(delta[:, :1] + np.pi, 2.0 * np.pi) - np.pi
    af = np.arctan2(qx, qz)
    af *= np.float32(per_bin)
    af += (bins_a - turn * per_bin).astype(np.float32)
    np.subtract(af, np.float32(bins_a), out=af, where=af >= bins_a)
    np.clip(af, 0, bins_a, out=af)
    a0 = np.floor(af)
    fa = af
    fa -= a0
    a0 = a0.astype(np.int32)
    a0[a0 == bins_a] = 0  # (fa is 0 there)
    a1 = a0 + 1
    a1[a1 == bins_a] = 0
    if cells is None:
        cells = np.empty((*qx.shape, 4), dtype=np.int32)
    row = k0.astype(np.int32)
    row += dst[:, None].astype(np.int32) * bins_d
    row *= bins_a
    np.add(row, a0, out=cells[..., 0])
    np.add(row, a1, out=cells[..., 1])
    row += bins_a
    np.add(row, a0, out=cells[..., 2])
    np.add(row, a1, out=cells[..., 3])
    if weights is None:
        weights = np.empty((*qx.shape, 4), dtype=np.float32)
    # (1 − fd)(1 − fa), (1 − fd) fa, fd (1 − fa), fd fa, from one product
    np.multiply(fd, fa, out=weights[..., 3])
    np.subtract(fd, weights[..., 3], out=weights[..., 2])
    np.subtract(fa, weights[..., 3], out=weights[..., 1])
    fa -= 1
    np.negative(fa, out=fa)  # 1 − fa
    np.subtract(fa, weights[..., 2], out=weights[..., 0])
    dist -= np.float32(grid.reach_m)
    np.maximum(dist, 0, out=dist)
    return cells, weights, dist


def _actions(arrays: Mapping[str, np.ndarray], costs: GotoCosts
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The solve's actions, sorted by the node they start from (stably: a node's
    out-edges, then its clip runs): (src (R,) int64, dst (R,) int64, delta (R, 3) float64,
    price (R,) float64 seconds)."""
    ptr = np.asarray(arrays["node_edge_ptr"], dtype=np.int64)
    dst = np.asarray(arrays["edge_dst"], dtype=np.int64)
    duration = np.asarray(arrays["edge_duration"], dtype=np.float64)
    label = np.asarray(arrays["edge_label"], dtype=np.int64)
    n_nodes, n_edges = len(ptr) - 1, len(dst)
    lc = np.zeros(max(int(label.max(initial=0)) + 1, len(costs.label_cost)))
    lc[: len(costs.label_cost)] = costs.label_cost
    price = (duration * (1.0 + lc[label])
             + costs.transition_weight * np.asarray(arrays["edge_cost"], np.float64))
    src = np.repeat(np.arange(n_nodes), np.diff(ptr))
    parts = [(src, dst, np.asarray(arrays["edge_delta"], dtype=np.float64), price)]
    parts += [clip_runs(arrays, price, t) for t in RUN_SECONDS]
    parts.append(clip_runs(arrays, price, SHORT_S, first=np.arange(n_edges)))
    a_src = np.concatenate([p[0] for p in parts])
    order = np.argsort(a_src, kind="stable")
    return (a_src[order], np.concatenate([p[1] for p in parts])[order],
            np.concatenate([p[2] for p in parts])[order],
            np.concatenate([p[3] for p in parts])[order])


class _NodeRows:
    """Each node's sparse successor reads, as CSR rows (four cells and weights a row) over
    the flat (N · S) value table: (its actions × S states) rows, and the rows' own costs
    (the action's price plus the seconds beyond the reach). They are made once for the
    solve while they fit :data:`CACHE_BYTES`, else again each time a node is updated.

    Parameters
    ----------
    grid : GotoGrid
    costs : GotoCosts
    ptr : (N + 1,) int
        Actions of node n are ``ptr[n]:ptr[n + 1]``.
    dst, delta, price : the actions' (see :func:`_actions`)
    """

    def __init__(self, grid: GotoGrid, costs: GotoCosts, ptr: np.ndarray, dst: np.ndarray,
                 delta: np.ndarray, price: np.ndarray) -> None:
        self.grid, self.ptr, self.dst, self.delta = grid, ptr, dst, delta
        self.price = price.astype(np.float32)
        self.beyond = np.float32(costs.beyond_s_per_m)
        dist = grid.distances()
        ang = 2.0 * np.pi * np.arange(grid.angle_bins) / grid.angle_bins
        self.px = (dist[:, None] * np.sin(ang)[None, :]).ravel()  # (S,), states d-major
        self.pz = (dist[:, None] * np.cos(ang)[None, :]).ravel()
        self._px32, self._pz32 = self.px.astype(np.float32), self.pz.astype(np.float32)
        self.n_states = s = grid.distance_bins * grid.angle_bins
        self.n_nodes = len(ptr) - 1
        most = int(np.diff(ptr).max(initial=1)) * s
        self.indptr = np.arange(0, 4 * most + 1, 4, dtype=np.int32)  # four cells a row
        self.cached = len(dst) * s * 36 <= CACHE_BYTES
        if self.cached:  # one allocation each (numpy asks for huge pages)
            self.cells = np.empty((len(dst), s, 4), dtype=np.int32)
            self.weights = np.empty((len(dst), s, 4), dtype=np.float32)
            self.own = np.empty((len(dst), s), dtype=np.float32)
            for a0 in range(0, len(dst), _CHUNK_ACTIONS):
                a1 = min(a0 + _CHUNK_ACTIONS, len(dst))
                self._make(a0, a1, self.cells[a0:a1], self.weights[a0:a1], self.own[a0:a1])

    def _make(self, a0: int, a1: int, cells: np.ndarray | None = None,
              weights: np.ndarray | None = None, own: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cells, weights and own costs of the rows of actions a0 … a1 − 1."""
        cells, weights, beyond = _successors(self.grid, self._px32, self._pz32,
                                             self.delta[a0:a1], self.dst[a0:a1], cells,
                                             weights)
        beyond *= self.beyond
        beyond += self.price[a0:a1, None]
        if own is None:
            return cells, weights, beyond
        own[...] = beyond
        return cells, weights, own

    def product(self, n: int, values: np.ndarray) -> np.ndarray:
        """Node n's rows applied to the flat (N · S) float32 values: (m · S,) float32, the
        cost of each of its m actions from each state, ``Σ w · V(cell) + own``."""
        a0, a1 = int(self.ptr[n]), int(self.ptr[n + 1])
        if self.cached:
            cells, weights, own = self.cells[a0:a1], self.weights[a0:a1], self.own[a0:a1]
        else:
            cells, weights, own = self._make(a0, a1)
        rows = (a1 - a0) * self.n_states
        q = np.zeros(rows, dtype=np.float32)
        indptr = self.indptr[: rows + 1]
        if _csr_matvec is not None:  # q += A · values in place, no matrix object
            _csr_matvec(rows, len(values), indptr, cells.reshape(-1), weights.reshape(-1),
                        values, q)
        else:
            from scipy.sparse import csr_matrix

            q += csr_matrix((weights.reshape(-1), cells.reshape(-1), indptr),
                            shape=(rows, len(values))) @ values
        q += own.reshape(-1)
        return q


def solve_goto(arrays: Mapping[str, np.ndarray], problem: GotoProblem) -> GotoPolicy:
    """Solve the go-to policy of a graph.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        The graph's arrays (``node_edge_ptr``, ``edge_dst``, ``edge_delta``,
        ``edge_duration``, ``edge_cost``, ``edge_label``, ``edge_kind``).
    problem : GotoProblem

    Returns
    -------
    GotoPolicy

    Notes
    -----
    Time: sweeps × R × D × A sparse rows of four reads (R actions: the edges and the clip
    runs, about 1.5 E). On the bundled graph (2,163 nodes, 9,192 actions, 32 × 32 states)
    12 sweeps to the default tolerance, about 0.11 s of CPU each, after about 0.9 s to set
    up the rows and the stop costs: about 2 s in all on a quiet machine. Memory: the
    value table (N · D · A float32) and the rows, 36 bytes per (action, state) while they
    fit :data:`CACHE_BYTES` (else made again for each node in each sweep, several times
    slower).
    """
    t_begin = time.perf_counter()
    costs = problem.costs
    grid = costs.grid
    stops = problem.stops
    n_nodes = len(arrays["node_edge_ptr"]) - 1
    if stops.end_xz.shape != (n_nodes, 2) or stops.time_s.shape != (n_nodes,) or (
            stops.track.ndim != 3 or stops.track.shape[0] != n_nodes):
        raise BuildError(f"the stop routes do not fit the graph's {n_nodes} nodes")
    if np.any(np.diff(np.asarray(arrays["node_edge_ptr"])) < 1):
        raise BuildError("a go-to policy needs an out-edge at every node")
    n_states = grid.distance_bins * grid.angle_bins
    if n_nodes * n_states >= 2**31:
        raise BuildError(f"a go-to table of {n_nodes} nodes × {n_states} states is more "
                         f"cells than 32-bit indices reach")
    src, dst, delta, price = _actions(arrays, costs)
    ptr = np.concatenate([[0], np.cumsum(np.bincount(src, minlength=n_nodes))])
    rows = _NodeRows(grid, costs, ptr, dst, delta, price)
    terminal = np.minimum(stop_cost(stops, np.arange(n_nodes), rows.px, rows.pz,
                                    costs.radius_m, costs.rest_weight),
                          UNREACHED_S).astype(np.float32)
    table = terminal.copy()  # (N, S), states d-major
    flat = table.reshape(-1)
    last = table.copy()
    several = np.diff(ptr) > 1
    sweeps, residual = 0, math.inf
    while sweeps < costs.max_sweeps and residual > costs.tolerance_s:
        for n in range(n_nodes - 1, -1, -1):  # (clip edges lead to the next node)
            q = rows.product(n, flat)
            if several[n]:
                q = q.reshape(-1, n_states).min(axis=0)
            np.minimum(q, terminal[n], out=table[n])
        sweeps += 1
        np.subtract(last, table, out=last)
        residual = float(np.abs(last, out=last).max())
        last[...] = table
    value = table.reshape(n_nodes, grid.distance_bins, grid.angle_bins)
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
