"""Per-node lower bounds on the time to cover a floor distance: A*'s heuristic.

A walk from a node covers floor distance no faster than the edges it plays allow. Each
edge's *speed bound* is the largest chord speed of its sample polyline (the chord from the
edge's start to its first sample included), so a sample ``t`` seconds into the edge is at
most ``speed · t`` from where the edge started. On most graphs a few edges are fast (runs,
sprints) and most are slow (standing, turning on the spot, crouching), so the graph's single
top speed (:func:`motiongraph.runtime.edgetables.top_speed`) makes a weak bound from a
standing or walking node: it assumes the character sprints at once.

:func:`reach_bounds` refines it with speed *tiers* ``v_1 < … < v_K`` (``v_K`` the top
speed): for each tier and node, ``tau_i(n)`` is the least time from ``n`` to the start of an
edge faster than ``v_i`` (one multi-source Dijkstra over the reversed graph per tier). Until
``tau_i`` every edge played is at most ``v_i`` fast, so the distance covered in ``t`` seconds
is at most

    B_n(t) = ∫_0^t v(s) ds,   v(s) = v_i  for  tau_{i-1}(n) <= s < tau_i(n)  (tau_0 = 0),

and the time to cover a distance D is at least ``B_n⁻¹(D)``, which :meth:`ReachBounds.time_s`
evaluates. It is never below ``D / v_K`` (the old bound) and stays admissible for A*'s goal
test on samples and on finishing routes, which are walks over the same edges.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from motiongraph.runtime.graph import MotionGraph

#: Slowest tier, m/s; the tiers grow by :data:`TIER_RATIO` from it up to the top speed.
SLOWEST_TIER_M_S = 0.25
#: Ratio between consecutive speed tiers.
TIER_RATIO = 1.25


@dataclass(frozen=True, eq=False)
class ReachBounds:
    """Piecewise-linear distance bounds per node, as plain sequences for the A* kernel.

    Attributes
    ----------
    speeds : tuple of float, length K
        Tier speeds ``v_1 < … < v_K``, m/s; ``v_K`` is the top speed.
    tau : list of tuple of float, length N, each of length K
        ``(0, tau_1, …, tau_{K-1})``: the time at which each tier's speed applies at the
        latest, seconds (inf: never).
    cum : list of tuple of float, length N, each of length K
        ``B_n`` at those times, metres (non-decreasing, first 0).
    inv_speed : tuple of float, length K
        ``1 / v_i``, s/m (0 for a speed of 0: a graph where nothing moves).
    """

    speeds: tuple[float, ...]
    tau: list[tuple[float, ...]]
    cum: list[tuple[float, ...]]
    inv_speed: tuple[float, ...]

    def time_s(self, node: int, distance: float) -> float:
        """The least time, seconds, in which a walk from ``node`` can bring the root
        ``distance`` metres (or more) away from where it starts (0 for distance <= 0).

        :func:`motiongraph.runtime.astar.astar_iter` inlines the same expression.
        """
        if distance <= 0.0:
            return 0.0
        cn = self.cum[node]
        j = bisect.bisect_right(cn, distance) - 1
        return self.tau[node][j] + (distance - cn[j]) * self.inv_speed[j]


def edge_speed_bounds(samples: np.ndarray, duration: np.ndarray) -> np.ndarray:
    """(E,) the largest chord speed of each edge's sample polyline, m/s.

    Parameters
    ----------
    samples : (E, S, 2) float
        ``edge_samples``: root positions in the edge's start frame at ``(k + 1) / S`` of its
        duration, metres.
    duration : (E,) float
        Seconds.
    """
    s = np.asarray(samples, dtype=np.float64)
    pts = np.concatenate([np.zeros((s.shape[0], 1, 2)), s], axis=1)
    chord = np.linalg.norm(np.diff(pts, axis=1), axis=2)
    return chord.max(axis=1) / (np.asarray(duration, dtype=np.float64) / s.shape[1])


def speed_tiers(top: float) -> tuple[float, ...]:
    """Tier speeds from :data:`SLOWEST_TIER_M_S` by :data:`TIER_RATIO`, ending at ``top``."""
    out = []
    v = SLOWEST_TIER_M_S
    while v < top:
        out.append(v)
        v *= TIER_RATIO
    out.append(float(top))
    return tuple(out)


def reach_bounds(graph: MotionGraph) -> ReachBounds:
    """The :class:`ReachBounds` of a graph, computed on first use and kept with it."""
    return graph.derived("reach_bounds", _compute)


def tier_times(
    src: np.ndarray, dst: np.ndarray, duration: np.ndarray, speed: np.ndarray,
    tiers: tuple[float, ...], num_nodes: int,
) -> np.ndarray:
    """(N, K-1) ``tau_i``: least time from each node to the start of an edge faster than
    ``tiers[i]``, seconds (inf: none reachable), for i = 0 … K-2.

    Parameters
    ----------
    src, dst : (E,) int
    duration, speed : (E,) float
        Seconds and m/s (:func:`edge_speed_bounds`).
    tiers : tuple of float, length K
    num_nodes : int
    """
    # reversed graph, one entry per node pair (the quickest of parallel edges)
    order = np.lexsort((duration, src, dst))
    d_s, s_s, w_s = dst[order], src[order], duration[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = (d_s[1:] != d_s[:-1]) | (s_s[1:] != s_s[:-1])
    rev = csr_matrix((w_s[first], (d_s[first], s_s[first])), shape=(num_nodes, num_nodes))
    out = np.full((num_nodes, len(tiers) - 1), np.inf)
    for i, v in enumerate(tiers[:-1]):
        fast = np.unique(src[speed > v])
        if len(fast):
            out[:, i] = dijkstra(rev, directed=True, indices=fast, min_only=True)
    return out


def _compute(graph: MotionGraph) -> ReachBounds:
    a = graph.arrays
    src = np.asarray(a["edge_src"], dtype=np.int64)
    dst = np.asarray(a["edge_dst"], dtype=np.int64)
    duration = np.asarray(a["edge_duration"], dtype=np.float64)
    speed = edge_speed_bounds(a["edge_samples"], duration)
    whole = np.hypot(a["edge_delta"][:, 1], a["edge_delta"][:, 2]) / duration
    # the same top speed as edge_tables (the whole-edge term never exceeds the chords)
    top = float(max(speed.max(), whole.max()))
    tiers = speed_tiers(top)
    n = graph.num_nodes
    tau = tier_times(src, dst, duration, speed, tiers, n)
    # once a faster tier is reachable the slower ones are too: keep the times rising
    tau = np.maximum.accumulate(tau, axis=1)
    starts = np.concatenate([np.zeros((n, 1)), tau], axis=1)  # (N, K): when v_i applies
    v = np.asarray(tiers)
    span = np.diff(np.concatenate([starts, np.full((n, 1), np.inf)], axis=1), axis=1)
    with np.errstate(invalid="ignore"):
        gain = np.where(np.isfinite(span), span * v, np.inf)
    cum = np.concatenate([np.zeros((n, 1)), np.cumsum(gain[:, :-1], axis=1)], axis=1)
    return ReachBounds(
        speeds=tuple(float(x) for x in tiers),
        tau=[tuple(r) for r in starts.tolist()],
        cum=[tuple(r) for r in cum.tolist()],
        # a graph where nothing moves keeps the heuristic at 0, as the top-speed bound does
        inv_speed=tuple(1.0 / float(x) if x > 0 else 0.0 for x in tiers),
    )


def top_speed_time_s(distance: float, top: float) -> float:
    """The single-speed bound it refines: ``max(0, distance) / top``, seconds."""
    return max(0.0, distance) / top if top > 0 else math.inf
