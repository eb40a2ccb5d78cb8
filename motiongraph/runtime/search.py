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

Layout: :func:`edge_tables` turns the baked arrays into per-edge Python tuples once per graph
(indexing Python lists is about ten times faster than indexing numpy arrays element-wise, and
numpy calls on a node's three or four children cost more than the arithmetic);
:func:`branch_and_bound` is the kernel over those plain sequences; :func:`path_search` and
:func:`steer_search` are the thin wrappers; :func:`walk_cost` is a plain numpy reference.
"""

from __future__ import annotations

import gc
import math
import time
import weakref
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from motiongraph.core import planar
from motiongraph.runtime.graph import MotionGraph

ArraysLike = MotionGraph | Mapping[str, np.ndarray]
#: (seg_s, ox, oz, dx, dz), see :func:`path_segments`.
PathSegments = tuple[
    Sequence[float], Sequence[float], Sequence[float], Sequence[float], Sequence[float]
]
#: Seconds a call keeps back from its budget for the work after the search loop.
WRAP_UP_S = 2.5e-4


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
    character walks), so while the player wants to move, 'stop' edges need a price; 'jump'
    edges likewise unless asked for; with ``run`` (Shift held) 'walk' edges are priced instead
    of 'run' ones. On the bundled graph ``cost = 1`` cuts the share of 'stop' time in
    4 ms steering answers from 13 % to 3 % and of 'jump' from 4.5 % to 0.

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
    costs = {}
    if not allow_stop:
        costs["stop"] = cost
    if not allow_jump:
        costs["jump"] = cost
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


@dataclass(frozen=True, eq=False)
class EdgeTables:
    """Per-edge search data as Python sequences, for the scalar kernel (built once per graph).

    Attributes
    ----------
    ptr : list of int, length N+1
        CSR out-edge pointers (``node_edge_ptr``).
    dst : list of int, length E
    duration, dt : list of float, length E
        Edge duration and sample spacing (duration / S), seconds.
    sx, sz : list of tuple of float, length E, each of length S
        Sample positions in the edge's start frame, metres.
    arc : list of tuple of float, length E, each of length S
        Arc length of the sample polyline (from the edge's start) at each sample, metres.
    step : list of tuple of float, length E, each (cos turn, sin turn, dx, dz)
        ``edge_delta`` with the turn as a unit complex number, so that composing needs no trig.
    turn : list of float, length E
        ``edge_delta[:, 0]``, radians.
    mom : list of tuple of float, length E, each of 7
        Sample moments in the edge's start frame for the closed-form error (see
        :func:`branch_and_bound`): Σ‖p‖², Σa², Σa·p (x, z), Σp (x, z), Σa; p the sample
        position and a its arc length, metres.
    ahead : list of tuple of float, length E, each of 6
        For the kernel's child ordering: arrival sample (x, z), arc length at arrival, cos and
        sin of the turn, and ``2 v² / 3`` with v the edge's arc length over its duration.
    reach : list of float, length E
        Largest distance of a sample from the edge's start, metres.
    arc_speed : float
        Largest arc length per second of any edge, m/s (bounds how far along a path a walk of
        given duration can get).
    top_speed : float
        See :func:`top_speed`, m/s.
    max_duration : float
        Longest edge, seconds.
    """

    ptr: list[int]
    dst: list[int]
    duration: list[float]
    dt: list[float]
    sx: list[tuple[float, ...]]
    sz: list[tuple[float, ...]]
    arc: list[tuple[float, ...]]
    step: list[tuple[float, float, float, float]]
    turn: list[float]
    mom: list[tuple[float, ...]]
    ahead: list[tuple[float, ...]]
    reach: list[float]
    arc_speed: float
    top_speed: float
    max_duration: float


# tables by id(edge_samples) -> (weak reference to that array, tables); cached because the
# conversion takes ~20 ms and a controller searches ten times a second on the same graph
_TABLES: dict[int, tuple[weakref.ref[Any], EdgeTables]] = {}
_BASE: dict[tuple[int, float, tuple[float, ...]], tuple[weakref.ref[Any], list[float]]] = {}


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


def graph_arrays(graph: ArraysLike) -> Mapping[str, np.ndarray]:
    """The arrays of a graph, or the mapping itself."""
    return graph.arrays if isinstance(graph, MotionGraph) else graph


def _segment_lengths(samples: np.ndarray) -> np.ndarray:
    """(E, S) chord lengths of each edge's sample polyline, from the edge's start (0, 0)."""
    pts = np.concatenate([np.zeros((samples.shape[0], 1, 2)), samples], axis=1)
    return np.linalg.norm(np.diff(pts, axis=1), axis=2)


def edge_tables(graph: ArraysLike) -> EdgeTables:
    """The :class:`EdgeTables` of a graph (cached per ``edge_samples`` array).

    Parameters
    ----------
    graph : MotionGraph or mapping of str to ndarray
        Needs ``node_edge_ptr``, ``edge_dst``, ``edge_duration``, ``edge_delta`` (E, 3) and
        ``edge_samples`` (E, S, 2).
    """
    a = graph_arrays(graph)
    key_arr = a["edge_samples"]
    hit = _TABLES.get(id(key_arr))
    if hit is not None and hit[0]() is key_arr:
        return hit[1]
    samples = np.asarray(key_arr, dtype=np.float64)
    duration = np.asarray(a["edge_duration"], dtype=np.float64)
    delta = np.asarray(a["edge_delta"], dtype=np.float64)
    s_count = samples.shape[1]
    seg = _segment_lengths(samples)
    arc = np.cumsum(seg, axis=1)
    dt = duration / s_count
    step = np.stack(
        [np.cos(delta[:, 0]), np.sin(delta[:, 0]), delta[:, 1], delta[:, 2]], axis=1
    )
    mom = np.stack(
        [
            (samples**2).sum(axis=(1, 2)),
            (arc**2).sum(axis=1),
            (arc * samples[:, :, 0]).sum(axis=1),
            (arc * samples[:, :, 1]).sum(axis=1),
            samples[:, :, 0].sum(axis=1),
            samples[:, :, 1].sum(axis=1),
            arc.sum(axis=1),
        ],
        axis=1,
    )
    ahead = np.stack(
        [
            samples[:, -1, 0],
            samples[:, -1, 1],
            arc[:, -1],
            step[:, 0],
            step[:, 1],
            2.0 / 3.0 * (arc[:, -1] / duration) ** 2,
        ],
        axis=1,
    )
    tables = EdgeTables(
        ptr=[int(p) for p in a["node_edge_ptr"]],
        dst=[int(d) for d in a["edge_dst"]],
        duration=duration.tolist(),
        dt=dt.tolist(),
        sx=[tuple(r) for r in samples[:, :, 0].tolist()],
        sz=[tuple(r) for r in samples[:, :, 1].tolist()],
        arc=[tuple(r) for r in arc.tolist()],
        step=[tuple(r) for r in step.tolist()],  # type: ignore[misc]
        turn=delta[:, 0].tolist(),
        mom=[tuple(r) for r in mom.tolist()],
        ahead=[tuple(r) for r in ahead.tolist()],
        reach=np.linalg.norm(samples, axis=2).max(axis=1).tolist(),
        arc_speed=float((arc[:, -1] / duration).max()) if len(duration) else 0.0,
        top_speed=_top_speed(seg, dt, delta, duration),
        max_duration=float(duration.max()) if len(duration) else 0.0,
    )
    for k in [k for k, (ref, _) in _TABLES.items() if ref() is None]:
        del _TABLES[k]  # graphs that are gone
    _TABLES[id(key_arr)] = (weakref.ref(key_arr), tables)
    return tables


def _top_speed(seg: np.ndarray, dt: np.ndarray, delta: np.ndarray, duration: np.ndarray) -> float:
    if len(duration) == 0:
        return 0.0
    whole = np.hypot(delta[:, 1], delta[:, 2]) / duration
    return float(max(whole.max(), (seg / dt[:, None]).max()))


def top_speed(graph: ArraysLike) -> float:
    """The graph's top floor speed, m/s.

    The larger of, over all edges, the edge's planar displacement over its duration and the
    speed along each chord of its sample polyline. The second makes it a bound on how far any
    *sample* (not only an arrival) can be from where a walk started: a sample at time t after
    the start is at most ``top_speed · t`` away, which keeps A*'s heuristic admissible for a
    goal test on samples.
    """
    return edge_tables(graph).top_speed


def cached_per_graph(
    cache: dict, graph: ArraysLike, extra: tuple, compute: Callable[[Mapping[str, np.ndarray]], Any]
) -> Any:
    """``compute(arrays)``, cached per graph (its ``edge_samples`` array, weakly referenced)
    and per ``extra`` key (e.g. weight values); at most 64 entries, as a controller uses a
    handful of weight settings."""
    a = graph_arrays(graph)
    key_arr = a["edge_samples"]
    key = (id(key_arr), *extra)
    hit = cache.get(key)
    if hit is not None and hit[0]() is key_arr:
        return hit[1]
    out = compute(a)
    if len(cache) > 64:
        cache.clear()
    cache[key] = (weakref.ref(key_arr), out)
    return out


def edge_base_costs(graph: ArraysLike, weights: SearchWeights) -> list[float]:
    """(E,) the per-edge cost that does not depend on the path, m²·s.

    ``transition_weight · edge_cost + label_cost[edge_label] · edge_duration``; cached per
    graph and weight values.
    """

    def compute(a: Mapping[str, np.ndarray]) -> list[float]:
        label = np.asarray(a["edge_label"], dtype=np.int64)
        num_labels = int(label.max()) + 1 if len(label) else 0
        lc = weights.label_cost_array(max(num_labels, len(weights.label_cost)))
        base = (
            weights.transition_weight * np.asarray(a["edge_cost"], dtype=np.float64)
            + lc[label] * np.asarray(a["edge_duration"], dtype=np.float64)
        )
        return base.tolist()

    return cached_per_graph(
        _BASE, graph, (weights.transition_weight, weights.label_cost), compute
    )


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
    ``∫ (2 v sin(φ/2) τ)² dτ``. On the bundled graph this finds a walk within a few per cent
    of the optimum in half the expansions that ordering by cost alone needs.

    Parameters
    ----------
    tab : EdgeTables
    base : sequence of float, length E
        Path-independent cost per edge (:func:`edge_base_costs`).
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


def path_search(
    graph: ArraysLike,
    start_node: int,
    start_pose: Sequence[float] | np.ndarray,
    path: np.ndarray,
    s0: float = 0.0,
    weights: SearchWeights | None = None,
    clock: Callable[[], float] = time.perf_counter,
    prune: bool = True,
    incumbent: Sequence[int] = (),
    end_heading: float | None = None,
) -> SearchResult:
    """The walk from ``start_node`` that best follows ``path`` for ``weights.horizon_s``.

    Anytime: when ``weights.budget_s`` or ``weights.max_expansions`` runs out, the best
    complete walk found so far is returned, or if none yet the longest partial one.

    Parameters
    ----------
    graph : MotionGraph or mapping of str to ndarray
        The baked arrays (see :mod:`motiongraph.runtime.graph`).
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

    Returns
    -------
    SearchResult

    Raises
    ------
    ValueError
        Bad node index or path.
    """
    t_begin = clock()
    w = weights if weights is not None else SearchWeights()
    tab = edge_tables(graph)
    n_nodes = len(tab.ptr) - 1
    if not 0 <= int(start_node) < n_nodes:
        raise ValueError(f"start_node {start_node} out of range 0..{n_nodes - 1}")
    pose = np.asarray(start_pose, dtype=np.float64).reshape(-1)
    if pose.shape != (3,):
        raise ValueError(f"start_pose must be (heading, x, z), got shape {pose.shape}")
    base = edge_base_costs(graph, w)
    segments = path_segments(path)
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
        )
    duration = math.fsum(tab.duration[e] for e in edges)
    return SearchResult(edges, cost, complete, optimal, expanded, clock() - t_begin, duration)


def steer_ray(
    graph: ArraysLike, start_pose: Sequence[float] | np.ndarray, heading: float, horizon_s: float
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
    graph: ArraysLike,
    start_node: int,
    start_pose: Sequence[float] | np.ndarray,
    wanted_heading_rad: float,
    weights: SearchWeights | None = None,
    clock: Callable[[], float] = time.perf_counter,
    prune: bool = True,
    incumbent: Sequence[int] = (),
) -> SearchResult:
    """Interactive steering: :func:`path_search` along a ray from the character.

    Parameters
    ----------
    wanted_heading_rad : float
        World heading to go in, radians (0 is +Z, +π/2 is +X; see
        :mod:`motiongraph.core.conventions`).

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
    t_begin = clock()
    w = weights if weights is not None else SearchWeights()
    ray = steer_ray(graph, start_pose, wanted_heading_rad, w.horizon_s)
    spent = clock() - t_begin
    w_left = replace(w, budget_s=max(0.0, w.budget_s - spent))
    r = path_search(graph, start_node, start_pose, ray, 0.0, w_left, clock, prune, incumbent,
                    end_heading=wanted_heading_rad)
    return replace(r, elapsed_s=r.elapsed_s + spent)


def walk_cost(
    graph: ArraysLike,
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
    a = graph_arrays(graph)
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
        seg = _segment_lengths(samp[None])[0]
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
