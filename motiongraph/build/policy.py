"""Steering policies by value iteration over the graph's edges (Lee and Lee 2004; Treuille,
Lee and Popović 2007; McCann and Pollard 2007), baked with the graph.

The steering search (:mod:`motiongraph.runtime.search`) scores a walk of horizon H against
a ray from the character along the wanted heading:

    f = Σ_samples ‖P′ − P(s)‖² dt + Σ_edges base_e (+ w_h (1 − cos heading error at H))

with ``base_e = transition_weight · edge_cost + label_cost[label] · duration``, only samples
at times ≤ H counted and a walk complete once it lasts H. Solved here offline, by backward
induction over the time left τ (in frames, since every edge lasts whole frames), for every
node n and wanted heading θ relative to the character (B bins, linear interpolation between
them).

What the state must also carry is the character's offset r from the ray's point at the arc
length it has walked: a sample of the next edge is off by ``r + p_k − a_k w`` (``p_k`` the
sample in the edge's frame, ``a_k`` its arc length, ``w`` the wanted direction). The offset
stays with every later sample, so for any fixed walk the cost is ``v₀ + g·r + τ‖r‖²``: one
value and one gradient per state, and the ``τ‖r‖²`` term is the same for every walk. The
table keeps, per (τ, n, θ), v₀ and g of the walk best at r = 0 (exact there; elsewhere the
bound of one of the affine pieces of the true minimum); after edge e the offset is
``R(−Δ_e)(d_e − A_e w)`` in the next node's frame. One backup is E × B work, all numpy.

What is stored is Q, the value of starting with each edge at the full horizon, per (edge,
θ bin), with its gradient g in the edge's start frame: at run time the choice at a node is
a few interpolated look-ups and an argmin over its out-edges
(:mod:`motiongraph.runtime.policy`). A policy is baked per weight set (walking, and running
with Shift held); the weights are passed in as plain numbers so that this module needs
nothing of the runtime.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from motiongraph.build.gotopolicy import GotoProblem, goto_arrays, solve_goto
from motiongraph.core.errors import BuildError

#: Heading bins of a steering policy unless asked otherwise.
DEFAULT_BINS = 32

#: Edges per block of a backup step: its float64 temporaries, (block, B) each, then stay
#: in the core's cache (the step is bound by memory traffic, not arithmetic).
_BLOCK = 512

#: Prefix of the graph file's policy arrays: ``policy_<name>_q`` and ``policy_<name>_act``.
ARRAY_PREFIX = "policy_"


@dataclass(frozen=True)
class SteerCosts:
    """The steering search's weights, as plain numbers (see
    :class:`motiongraph.runtime.search.SearchWeights`).

    Attributes
    ----------
    transition_weight : float
        m·s per metre of RMS transition cost.
    label_cost : tuple of float
        m² per second of edge, by label index (missing labels cost 0).
    horizon_s : float
        The horizon, seconds.
    heading_weight : float
        m²·s times ``1 − cos`` of the heading error at the horizon.
    bins : int
        Heading bins B to solve with (at least 4).
    """

    transition_weight: float
    label_cost: tuple[float, ...] = field(default=())
    horizon_s: float = 1.0
    heading_weight: float = 0.0
    bins: int = DEFAULT_BINS

    def __post_init__(self) -> None:
        object.__setattr__(self, "label_cost", tuple(float(c) for c in self.label_cost))
        values = (self.transition_weight, self.horizon_s, self.heading_weight, *self.label_cost)
        if not all(math.isfinite(v) and v >= 0 for v in values) or self.horizon_s <= 0:
            raise BuildError(f"steering policy weights must be finite and >= 0 with a "
                             f"positive horizon, got {self}")
        if self.bins < 4:
            raise BuildError(f"a steering policy needs at least 4 heading bins, got {self.bins}")

    def as_dict(self) -> dict[str, Any]:
        """The weights as JSON values (the graph file's metadata)."""
        return {"transition_weight": self.transition_weight,
                "label_cost": list(self.label_cost), "horizon_s": self.horizon_s,
                "heading_weight": self.heading_weight, "bins": self.bins}


@dataclass(frozen=True)
class SteerPolicy:
    """A solved steering policy.

    Attributes
    ----------
    q : (E, B) float32
        Cost (m²·s) of a walk of the horizon that starts with edge e, for the wanted heading
        ``2π b / B`` relative to the character at the edge's start (radians, 0 ahead, +π/2
        to its +X side), on the ray from its start, playing the policy afterwards.
    g : (E, B, 2) float32
        Gradient of that cost in the character's offset from the ray (x, z in the edge's
        start frame), m·s: with offset r the cost is about ``q + g·r + H‖r‖²``.
    act : (H + 1, N, B) uint8 (uint16 where a node has more than 256 out-edges)
        The best out-edge (its index among the node's, edges sorted by source) with τ
        frames of the horizon left, per node and heading bin (row 0 unused): the rest of
        the walk the policy plays along one ray.
    costs : SteerCosts
    seconds : float
        Time the solve took.
    """

    q: np.ndarray
    g: np.ndarray
    act: np.ndarray
    costs: SteerCosts
    seconds: float


def _prefix(values: np.ndarray) -> np.ndarray:
    """(E, S+1, ...) running sums over axis 1 of (E, S, ...), from 0."""
    zero = np.zeros((values.shape[0], 1, *values.shape[2:]))
    return np.concatenate([zero, np.cumsum(values, axis=1)], axis=1)


def solve_steering(
    arrays: Mapping[str, np.ndarray], fps: float, costs: SteerCosts
) -> SteerPolicy:
    """Solve the steering policy of a graph for one weight set.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        The graph's arrays (``node_edge_ptr``, ``edge_src``, ``edge_dst``, ``edge_cost``,
        ``edge_label``, ``edge_delta``, ``edge_samples``, ``edge_duration``).
    fps : float
        The graph's rate, Hz: edge durations are whole frames of it.
    costs : SteerCosts
        The weights, and the heading bins B.

    Returns
    -------
    SteerPolicy

    Notes
    -----
    Each backup step is a handful of numpy passes over the (E, B) values: the edges are
    ordered once by length, so that those still going on after τ frames are a slice; the
    cells and weights each edge's successor value is interpolated from are fixed; the
    edge's own error terms are recomputed only while they change; the argmin per node is
    a running minimum over out-edge slots. Every value is summed in one order whatever the
    edges' order or block, and float32 rounding happens where the tables store, so the
    tables are the same bytes on any machine, BLAS or thread count (no BLAS is involved),
    and as an edge-by-edge loop in that order would give. Time and memory: H steps of
    E × B work; three (H + 1, N, B) float32 tables (value, gradient x and z), about 400 MB
    for N = 33,000 at B = 32, H = 30.
    """
    t_begin = time.perf_counter()
    bins = costs.bins
    ptr = np.asarray(arrays["node_edge_ptr"], dtype=np.int64)
    src = np.asarray(arrays["edge_src"], dtype=np.int64)
    dst = np.asarray(arrays["edge_dst"], dtype=np.int64)
    samples = np.asarray(arrays["edge_samples"], dtype=np.float64)
    delta = np.asarray(arrays["edge_delta"], dtype=np.float64)
    duration = np.asarray(arrays["edge_duration"], dtype=np.float64)
    label = np.asarray(arrays["edge_label"], dtype=np.int64)
    n_nodes, n_edges, n_samp = len(ptr) - 1, len(src), samples.shape[1]
    lc = np.zeros(max(int(label.max()) + 1, len(costs.label_cost)))
    lc[: len(costs.label_cost)] = costs.label_cost
    base = (costs.transition_weight * np.asarray(arrays["edge_cost"], dtype=np.float64)
            + lc[label] * duration)

    frames = np.rint(duration * fps).astype(np.int64)
    h_frames = max(1, math.ceil(costs.horizon_s * fps - 1e-6))
    dt = duration / n_samp
    # per edge, sums over its first m samples (m = 0..S) of the terms of ‖r + p − a w‖²
    seg = np.linalg.norm(np.diff(np.concatenate([np.zeros((n_edges, 1, 2)), samples], 1),
                                 axis=1), axis=2)
    arc = np.cumsum(seg, axis=1)
    s_pp = _prefix((samples**2).sum(axis=2))  # Σ‖p‖²
    s_aa = _prefix(arc**2)  # Σa²
    s_ap = _prefix(arc[..., None] * samples)  # Σ a p, (E, S+1, 2)
    s_p = _prefix(samples)  # Σ p
    s_a = _prefix(arc)  # Σ a

    theta = 2.0 * np.pi * np.arange(bins) / bins
    wx, wz = np.sin(theta)[None, :], np.cos(theta)[None, :]  # wanted direction, (1, B)
    cd, sd = np.cos(delta[:, :1]), np.sin(delta[:, :1])  # (E, 1)
    theta_next = theta[None, :] - delta[:, :1]  # (E, B)
    # offset at the edge's end from the ray's point there, in the next node's frame
    end_x = samples[:, -1, 0:1] - arc[:, -1:] * wx
    end_z = samples[:, -1, 1:2] - arc[:, -1:] * wz
    off_x = end_x * cd - end_z * sd
    off_z = end_x * sd + end_z * cd
    off_rr = end_x**2 + end_z**2
    terminal = costs.heading_weight * (1.0 - np.cos(theta_next))

    # The solve runs on the edges ordered by length in frames, then by the rank of the node
    # they lead to (the tables' rows are the nodes ranked as :class:`_NodeArgmin` ranks
    # them): the edges still going on after τ frames are a leading slice, those outlasting
    # it a trailing one, and each step reads the tables in order of their rows. ``back``
    # puts rows in graph order again.
    rank = _NodeArgmin.ranks(ptr)
    order = np.lexsort((rank[dst], frames))
    back = np.argsort(order)
    choose = _NodeArgmin(ptr, back)
    frames_o, dst_o = frames[order], rank[dst[order]]
    # where each edge reads its successor's value: the two bins either side of the wanted
    # heading in the next node's frame and the weight between them, fixed for the solve
    cell0, cell1, frac = _interp_cells(dst_o, theta_next[order], bins)
    layer = n_nodes * bins  # cells in one τ layer of a table
    base_o, terminal_o, dt_o = base[order], terminal[order], dt[order]
    ox, oz, orr = off_x[order], off_z[order], off_rr[order]
    cd_o, sd_o = cd[order], sd[order]
    prefixes = (s_pp[order], s_aa[order], s_ap[order], s_p[order], s_a[order])

    def own_terms(j: int, tau: int) -> None:
        """The own parts ``q_own``, ``gx_own``, ``gz_own`` of the ordered edges from row j
        on with tau frames left: the error over their samples within tau, and the base
        cost and, for an edge that outlasts tau, the heading term."""
        rows = np.arange(j, n_edges)
        # samples at times <= tau count: all of them on an edge that ends before
        m = np.minimum(n_samp, (tau * n_samp + 1e-6) // np.maximum(frames_o[j:], 1)
                       ).astype(np.int64)
        pp, aa, ap, p, a = (x[rows, m] for x in prefixes)
        d = dt_o[j:, None]
        err = ap[:, 0:1] * wx
        err += ap[:, 1:2] * wz
        np.multiply(d, (pp + aa)[:, None] - 2.0 * err, out=q_own[j:])
        q_own[j:] += base_o[j:, None]
        if costs.heading_weight > 0:  # else the term is +0.0 and q_own never -0.0
            q_own[j:] += np.where(frames_o[j:, None] >= tau, terminal_o[j:], 0.0)
        d2 = 2.0 * d
        np.multiply(d2, p[:, 0:1] - a[:, None] * wx, out=gx_own[j:])
        np.multiply(d2, p[:, 1:2] - a[:, None] * wz, out=gz_own[j:])

    # the value and its gradient per time left (frames 0..H), node and heading bin, flat
    v_tab = np.zeros((h_frames + 1) * layer, dtype=np.float32)
    gx_tab = np.zeros_like(v_tab)
    gz_tab = np.zeros_like(v_tab)
    # each edge's own part of q and of its gradient; it changes only while the edge
    # outlasts the time left (fewer of its samples count) and once as it stops doing so
    q_own = np.zeros((n_edges, bins))
    gx_own = np.zeros((n_edges, bins))
    gz_own = np.zeros((n_edges, bins))
    q = np.empty((n_edges, bins))
    gq_x = np.empty((n_edges, bins))
    gq_z = np.empty((n_edges, bins))
    degree = int(np.diff(ptr).max())
    act = np.zeros((h_frames + 1, n_nodes, bins), dtype="<u1" if degree <= 256 else "<u2")
    for tau in range(1, h_frames + 1):
        # edges [k, E) last tau frames or more, [j, E) at least tau - 1: the others count
        # all their samples, as they did a step before
        k = int(np.searchsorted(frames_o, tau))
        own_terms(int(np.searchsorted(frames_o, tau - 1)) if tau > 1 else 0, tau)
        q[k:], gq_x[k:], gq_z[k:] = q_own[k:], gx_own[k:], gz_own[k:]
        for lo in range(0, k, _BLOCK):
            e = slice(lo, min(k, lo + _BLOCK))  # a block of the edges that go on
            left = tau - frames_o[e]  # frames left after the edge, >= 1
            shift = (left * layer)[:, None]
            at0, at1, w = cell0[e] + shift, cell1[e] + shift, frac[e]
            v_next = _lerp(v_tab, at0, at1, w)
            gx_next = _lerp(gx_tab, at0, at1, w)
            gz_next = _lerp(gz_tab, at0, at1, w)
            t_left = (left / fps)[:, None]
            rx, rz, c, s = ox[e], oz[e], cd_o[e], sd_o[e]
            # q += v' + g'·r'' + t ‖r''‖², summed in that order
            acc = gx_next * rx
            acc += v_next
            acc += gz_next * rz
            acc += t_left * orr[e]
            np.add(q_own[e], acc, out=q[e])
            # the gradient back in this edge's start frame: R(Δ) (g' + 2 t r'')
            t2 = 2.0 * t_left
            hx = t2 * rx
            hx += gx_next
            hz = t2 * rz
            hz += gz_next
            acc = hx * c
            acc += hz * s
            np.add(gx_own[e], acc, out=gq_x[e])
            acc = hz * c
            acc -= hx * s
            np.add(gz_own[e], acc, out=gq_z[e])
        value, pick, best = choose(q)
        act[tau] = pick
        cells = best * bins + np.arange(bins)  # (N, B) flat indices into (E, B)
        at = slice(tau * layer, (tau + 1) * layer)
        v_tab[at] = value.ravel()
        gx_tab[at] = gq_x.take(cells).ravel()
        gz_tab[at] = gq_z.take(cells).ravel()
    act = act[:, rank]  # nodes in graph order
    g = np.stack([gq_x[back], gq_z[back]], axis=2).astype(np.float32)
    return SteerPolicy(q[back].astype(np.float32), g, act, costs,
                       time.perf_counter() - t_begin)


def _interp_cells(node: np.ndarray, theta: np.ndarray, bins: int
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where a value ``table[node, θ]`` interpolated in θ is read: node (K,), theta (K, B)
    radians; returns the flat cells (K, B) of the bins below and above θ in a (N, B) layer
    and the weight (K, B) of the upper one."""
    f = np.mod(theta, 2.0 * np.pi) * (bins / (2.0 * np.pi))  # in [0, B]
    i0 = np.floor(f).astype(np.int64)
    frac = f - i0
    i0[i0 == bins] = 0  # f rounded up to B: the bin of 0
    row = node[:, None] * bins
    cell0 = row + i0
    i0 += 1
    i0[i0 == bins] = 0
    i0 += row
    return cell0, i0, frac


def _lerp(flat: np.ndarray, at0: np.ndarray, at1: np.ndarray, frac: np.ndarray) -> np.ndarray:
    """``a + (b − a) frac`` in float64 with a, b read from the float32 table at the cells."""
    a = flat.take(at0).astype(np.float64)
    b = flat.take(at1).astype(np.float64)
    b -= a
    b *= frac
    b += a
    return b


class _NodeArgmin:
    """Per node and column, the least value over the node's out-edges and the first edge
    that has it, with the nodes ranked by out-degree (most first, then by index).

    The k-th out-edges of the nodes that have at least k + 1 are the leading rows of the
    ranked nodes, so the least value is a running minimum over slots k, one numpy step per
    slot rather than one per node.

    Parameters
    ----------
    ptr : (N + 1,) int
        Out-edges of node n are ``ptr[n]:ptr[n+1]`` in graph order.
    position : (E,) int
        Row of each graph-order edge in the arrays that will be passed in.

    """

    @staticmethod
    def ranks(ptr: np.ndarray) -> np.ndarray:
        """(N,) each node's rank: by out-degree, most first, then by index."""
        return np.argsort(np.argsort(-np.diff(ptr), kind="stable"))

    def __init__(self, ptr: np.ndarray, position: np.ndarray) -> None:
        degree = np.diff(ptr)
        if degree.size and degree.min() < 1:
            raise BuildError(f"a steering policy needs an out-edge at every node; node "
                             f"{int(np.argmin(degree))} has none")
        nodes = np.argsort(self.ranks(ptr))
        first = ptr[:-1][nodes]
        ranked = degree[nodes]
        # per slot k: the rows of the k-th out-edges of the leading ranked nodes
        self.slots = [position[first[: int(np.sum(ranked > k))] + k]
                      for k in range(int(degree.max(initial=0)))]
        self.first = first
        self.position = position

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q (E, B) → the least value, the index of the first out-edge with it among its
        node's, and that edge's row in q; each (N, B), nodes by rank."""
        value = q[self.slots[0]]
        pick = np.zeros(value.shape, dtype=np.int32)
        for k, rows in enumerate(self.slots[1:], start=1):
            candidate = q[rows]
            low = value[: len(rows)]
            np.putmask(pick[: len(rows)], candidate < low, k)  # strictly: the first wins
            np.minimum(low, candidate, out=low)
        return value, pick, self.position[self.first[:, None] + pick]


def policy_arrays(policies: Mapping[str, SteerPolicy]) -> tuple[dict[str, np.ndarray],
                                                                 dict[str, Any]]:
    """The graph file's arrays and the ``policies`` metadata of solved policies.

    Parameters
    ----------
    policies : mapping of name to SteerPolicy
        Names are lower-case words ("walk", "run").

    Returns
    -------
    arrays : dict of str to ndarray
        ``policy_<name>_q`` (E, B), float32, and ``policy_<name>_act`` (H + 1, N, B),
        uint8 or uint16. (The gradients stay out: a choice is made at r = 0, on a ray
        from where the character is.)
    meta : dict
        ``{"steer": {name: {"bins", "transition_weight", "label_cost", "horizon_s",
        "heading_weight", "seconds"}}, "bytes": total}``.
    """
    arrays: dict[str, np.ndarray] = {}
    steer: dict[str, Any] = {}
    for name, pol in sorted(policies.items()):
        if not name.isidentifier() or not name.islower():
            raise BuildError(f"policy names are lower-case words, got {name!r}")
        arrays[f"{ARRAY_PREFIX}{name}_q"] = np.ascontiguousarray(pol.q, dtype="<f4")
        arrays[f"{ARRAY_PREFIX}{name}_act"] = np.ascontiguousarray(pol.act)
        steer[name] = pol.costs.as_dict() | {"seconds": round(pol.seconds, 3)}
    total = int(sum(a.nbytes for a in arrays.values()))
    return arrays, {"steer": steer, "bytes": total}


def bake_policies(
    arrays: Mapping[str, np.ndarray], fps: float,
    weight_sets: Mapping[str, SteerCosts | GotoProblem],
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Solve a steering policy per weight set, and the go-to policy if asked, and return
    what the graph file stores.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        The baked graph's arrays.
    fps : float
    weight_sets : mapping of name to SteerCosts or GotoProblem
        Steering weight sets by name; a :class:`~motiongraph.build.gotopolicy.GotoProblem`
        (under any name, at most one) asks for the go-to policy too.

    Returns
    -------
    arrays, meta
        As :func:`policy_arrays`, with the go-to policy's array
        (:func:`motiongraph.build.gotopolicy.goto_arrays`) and ``meta["goto"]``;
        ``meta["seconds"]`` is the total solve time, ``meta["bytes"]`` the total size.
    """
    t0 = time.perf_counter()
    steer = {n: c for n, c in weight_sets.items() if isinstance(c, SteerCosts)}
    goto = [c for c in weight_sets.values() if isinstance(c, GotoProblem)]
    if len(goto) > 1:
        raise BuildError("a graph holds at most one go-to policy")
    solved = {name: solve_steering(arrays, fps, c) for name, c in steer.items()}
    out, meta = policy_arrays(solved)
    if goto:
        g_arrays, g_meta = goto_arrays(solve_goto(arrays, goto[0]))
        out |= g_arrays
        meta["goto"] = g_meta
        meta["bytes"] += g_meta["bytes"]
    meta["seconds"] = round(time.perf_counter() - t0, 3)
    return out, meta
