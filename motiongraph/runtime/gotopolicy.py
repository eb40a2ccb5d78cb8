"""Going to a floor point by a baked policy: the choice at each node is a table look-up.

``mgbuild`` solves, for every node and target position in the character's frame (distance
and bearing bins out to the table's reach), the least cost in seconds to arrive and stand
there (see :mod:`motiongraph.build.gotopolicy`, which writes the table; this module only
reads it). At a node the character either stops, when the node's quickest route into the
standing loop ends within the radius of the target (the click-to-go A*'s own finish:
:mod:`motiongraph.runtime.planner`), or takes the out-edge whose price plus the value of
the state it leads to, interpolated bilinearly, is least. Costs are A*'s (seconds: time,
label and transition prices), so a walk of the policy and an A* plan compare directly.
A table answers only for the weights and radius it was baked with.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiongraph.core.errors import GraphFileError
from motiongraph.runtime.edgetables import edge_tables
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import TRACK_DT_S, IdleRoutes
from motiongraph.runtime.planner import PlanWeights, plan_costs

#: The graph file's array of go-to values (see :mod:`motiongraph.build.gotopolicy`).
VALUE_ARRAY = "policy_goto_value"
#: A value at or above this is a state the solve found no way to stand from, seconds.
UNREACHED_S = 999.0
#: A walk of the policy that has not stood after this many edges has failed (a loop the
#: interpolated values led into); the caller plans by A* instead.
MAX_WALK_EDGES = 600

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class GotoWalk:
    """A walk of the go-to policy from a node to standing at the target.

    Attributes
    ----------
    edges : list of int
        Consecutive edges from the start node, the route into the standing loop included.
    stands : bool
        The walk ends standing within the radius (False: it failed, see
        :data:`MAX_WALK_EDGES`).
    stop_at : int
        Index into ``edges`` where the route into the standing loop starts.
    arrive_time_s : float
        Time from the start until the root is first within the radius on that route,
        seconds (A*'s ``arrive_time_s`` of a plan that ends standing); inf if it fails.
    cost : float
        The walk's cost, seconds (A*'s cost of the same walk).
    """

    edges: list[int]
    stands: bool
    stop_at: int
    arrive_time_s: float
    cost: float


class GotoTable:
    """The baked go-to policy of a graph and the look-ups it answers.

    Parameters
    ----------
    graph : MotionGraph
        Must hold the table (:func:`has_goto`).
    idle : IdleRoutes
        The graph's standing loop and the routes into it.

    Raises
    ------
    GraphFileError
        The table does not fit the graph.
    """

    def __init__(self, graph: MotionGraph, idle: IdleRoutes) -> None:
        meta = (graph.meta.get("policies") or {}).get("goto")
        value = graph.arrays.get(VALUE_ARRAY)
        if meta is None or value is None:
            raise GraphFileError(f"{graph.path}: the graph has no go-to policy")
        grid = meta["grid"]
        self.reach_m = float(grid["reach_m"])
        self.distance_bins = int(grid["distance_bins"])
        self.angle_bins = int(grid["angle_bins"])
        self.first_step_m = float(grid["first_step_m"])
        want = (graph.num_nodes, self.distance_bins, self.angle_bins)
        if value.shape != want or value.dtype != np.dtype("<f4"):
            raise GraphFileError(f"{graph.path}: {VALUE_ARRAY} should be float32 of shape "
                                 f"{want}, found {value.dtype.str} of shape {value.shape}")
        k = self.distance_bins - 1
        self.curvature = (self.reach_m - self.first_step_m * k) / (k * k)
        self.radius_m = float(meta["radius_m"])
        self.rest_weight = float(meta["rest_weight"])
        self.beyond_s_per_m = float(meta["beyond_s_per_m"])
        self.weights = PlanWeights(float(meta["transition_weight"]),
                                   tuple(meta["label_cost"]))
        self.graph = graph
        self.idle = idle
        self._value = memoryview(np.ascontiguousarray(value).reshape(-1))
        tab = edge_tables(graph)
        self._ptr, self._dst, self._step, self._dur = tab.ptr, tab.dst, tab.step, tab.duration
        timed, fixed = plan_costs(graph, self.weights)
        self._price = [t + f for t, f in zip(timed, fixed, strict=True)]
        self._end = idle.end[:, 1:].tolist()
        self._stop_time = idle.time_s.tolist()
        self._dst_arr = np.asarray(graph.arrays["edge_dst"])

    def matches(self, weights: PlanWeights, radius_m: float) -> bool:
        """Whether the table was baked for these planner weights and goal radius."""
        mine = self.weights
        n = max(len(mine.label_cost), len(weights.label_cost))
        ours = np.zeros(n)
        ours[: len(mine.label_cost)] = mine.label_cost
        theirs = np.zeros(n)
        theirs[: len(weights.label_cost)] = weights.label_cost
        return (math.isclose(mine.transition_weight, weights.transition_weight, abs_tol=1e-12)
                and np.allclose(ours, theirs, rtol=0, atol=1e-12)
                and math.isclose(self.radius_m, radius_m, abs_tol=1e-9))

    # -- look-ups --------------------------------------------------------------------------
    def value(self, node: int, x: float, z: float) -> float:
        """The baked value of standing at the target (x, z) in ``node``'s frame (metres),
        interpolated bilinearly in (distance bin, bearing), seconds; beyond the reach, the
        value at the reach plus the rest of the distance at the solve's rate."""
        d = math.hypot(x, z)
        h, c = self.first_step_m, self.curvature
        last = self.distance_bins - 1
        extra = 0.0
        if d >= self.reach_m:
            kf = float(last)
            extra = (d - self.reach_m) * self.beyond_s_per_m
        else:
            kf = d / h if c <= 0 else (math.sqrt(h * h + 4.0 * c * d) - h) / (2.0 * c)
            kf = min(kf, float(last))
        k0 = min(int(kf), last - 1)
        fd = kf - k0
        bins = self.angle_bins
        af = (math.atan2(x, z) % _TWO_PI) * (bins / _TWO_PI)
        a0 = int(af)
        fa = af - a0
        a0 %= bins
        a1 = (a0 + 1) % bins
        v = self._value
        r0 = (node * self.distance_bins + k0) * bins
        r1 = r0 + bins
        lo = v[r0 + a0] + (v[r0 + a1] - v[r0 + a0]) * fa
        hi = v[r1 + a0] + (v[r1 + a1] - v[r1 + a0]) * fa
        return lo + (hi - lo) * fd + extra

    def stop_cost(self, node: int, x: float, z: float) -> tuple[float, float] | None:
        """Stopping now at ``node`` with the target at (x, z) in its frame: (cost, time
        until the root is first within the radius), seconds, if the node's route into the
        standing loop ends within the radius; else None."""
        t_all = self._stop_time[node]
        if not math.isfinite(t_all):
            return None
        ex, ez = self._end[node]
        r2 = self.radius_m * self.radius_m
        if (x - ex) ** 2 + (z - ez) ** 2 > r2:
            return None
        if x * x + z * z <= r2:
            t_in = 0.0
        else:
            tr = self.idle.track[node]
            inside = np.flatnonzero((tr[:, 0] - x) ** 2 + (tr[:, 1] - z) ** 2 <= r2)
            t_in = min((int(inside[0]) + 1) * TRACK_DT_S if len(inside) else t_all, t_all)
        return t_in + self.rest_weight * (t_all - t_in), t_in

    def choose(self, node: int, x: float, z: float) -> tuple[int, float]:
        """The policy's choice at ``node`` with the target at (x, z) in its frame: (-1,
        cost) to stop now, else (out-edge, its price plus the value after it)."""
        stop = self.stop_cost(node, x, z)
        best, best_q = -1, stop[0] if stop is not None else math.inf
        for e in range(self._ptr[node], self._ptr[node + 1]):
            ce, se, dx, dz = self._step[e]
            qx, qz = x - dx, z - dz
            q = self._price[e] + self.value(self._dst[e], qx * ce - qz * se,
                                            qx * se + qz * ce)
            if q < best_q:
                best, best_q = e, q
        return best, best_q

    def walk(self, node: int, pose: Sequence[float] | np.ndarray,
             target: Sequence[float] | np.ndarray, max_edges: int = MAX_WALK_EDGES,
             ) -> GotoWalk:
        """Roll the policy out from ``node`` at world floor pose ``pose`` (heading, x, z)
        toward the world ``target`` (x, z): a choice a node until it stops (or
        ``max_edges`` edges were taken without stopping: ``stands`` False).

        Returns
        -------
        GotoWalk
        """
        th, px, pz = float(pose[0]), float(pose[1]), float(pose[2])
        wx, wz = float(target[0]) - px, float(target[1]) - pz
        c, s = math.cos(th), math.sin(th)
        x, z = wx * c - wz * s, wx * s + wz * c  # the target in the node's frame
        edges: list[int] = []
        t, cost = 0.0, 0.0
        while len(edges) < max_edges:
            e, _ = self.choose(node, x, z)
            if e < 0:
                stop = self.stop_cost(node, x, z)
                assert stop is not None
                at = len(edges)
                edges += self.idle.route(self._dst_arr, node)
                return GotoWalk(edges, True, at, t + stop[1], cost + stop[0])
            edges.append(e)
            ce, se, dx, dz = self._step[e]
            qx, qz = x - dx, z - dz
            x, z = qx * ce - qz * se, qx * se + qz * ce
            t += self._dur[e]
            cost += self._price[e]
            node = self._dst[e]
        return GotoWalk(edges, False, len(edges), math.inf, math.inf)

    def in_reach(self, pose: Sequence[float] | np.ndarray,
                 target: Sequence[float] | np.ndarray) -> bool:
        """Whether ``target`` (x, z, metres) is within the table's reach of ``pose``
        (heading, x, z)."""
        return math.hypot(float(target[0]) - float(pose[1]),
                          float(target[1]) - float(pose[2])) <= self.reach_m


def has_goto(graph: MotionGraph) -> bool:
    """Whether the graph file holds a go-to policy (files baked before it never do)."""
    return VALUE_ARRAY in graph.arrays and bool(
        (graph.meta.get("policies") or {}).get("goto"))


def goto_table(graph: MotionGraph, idle: IdleRoutes | None) -> GotoTable | None:
    """The graph's go-to table, made once and kept with the graph; None if the graph has
    none or cannot stand."""
    if idle is None or not has_goto(graph):
        return None
    return graph.derived(("goto_table", id(idle)), lambda g: _Keep(idle, GotoTable(g, idle))
                         ).table


@dataclass(frozen=True)
class _Keep:
    """The table with the routes it was made for (so their id is not reused while the graph
    keeps the table)."""

    idle: Any
    table: GotoTable


__all__: Sequence[str] = ("GotoTable", "GotoWalk", "goto_table", "has_goto")
