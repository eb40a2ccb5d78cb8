"""Steering by a baked policy: the choice at a node is a table look-up.

``mgbuild`` solves, per weight set, the value of starting the steering horizon with each
edge for each wanted heading relative to the character (see
:mod:`motiongraph.build.policy`, which writes the tables into the graph file; this module
only reads them). At a node the character takes the out-edge whose value, interpolated
linearly between heading bins, is least; the rest of a walk along the same ray follows the
solve's own next-edge table for the time left.

Costs are those of :mod:`motiongraph.runtime.search` (m²·s). A table answers only for the
weights it was baked with (:meth:`PolicySet.for_weights`); other weights (an action key's,
changed settings) are the search's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiongraph.runtime.edgetables import edge_tables
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.search import SearchWeights

#: Prefix of the graph file's policy arrays (``policy_<name>_q``, ``policy_<name>_g``).
ARRAY_PREFIX = "policy_"

_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, eq=False)
class SteerTable:
    """One baked steering policy.

    Attributes
    ----------
    name : str
        "walk", "run", …
    q : (E, B) float32
        Value of starting the horizon with edge e for wanted heading ``2π b / B`` relative to
        the character (radians), m²·s.
    act : (H + 1, N, B) uint8 or uint16
        The best out-edge (index among the node's) with τ frames of the horizon left.
    weights : SearchWeights
        The weights it was solved for (budget and expansion fields unused).
    fps : float
        The graph's rate (τ is in its frames).
    """

    name: str
    q: np.ndarray
    act: np.ndarray
    weights: SearchWeights
    fps: float

    @property
    def bins(self) -> int:
        """Heading bins B."""
        return int(self.q.shape[1])

    def matches(self, w: SearchWeights) -> bool:
        """Whether ``w`` asks for the steering costs this table was solved with."""
        mine, theirs = self.weights, w
        n = max(len(mine.label_cost), len(theirs.label_cost))
        return (math.isclose(mine.transition_weight, theirs.transition_weight, abs_tol=1e-12)
                and math.isclose(mine.horizon_s, theirs.horizon_s, abs_tol=1e-9)
                and math.isclose(mine.heading_weight, theirs.heading_weight, abs_tol=1e-12)
                and np.allclose(mine.label_cost_array(n), theirs.label_cost_array(n),
                                rtol=0, atol=1e-12))


class PolicySet:
    """The steering policies of a graph, read from its arrays.

    Parameters
    ----------
    graph : MotionGraph
    """

    def __init__(self, graph: MotionGraph) -> None:
        self.graph = graph
        meta = graph.meta.get("policies") or {}
        self.meta: dict[str, Any] = dict(meta)
        self.tables: list[SteerTable] = []
        for name, spec in sorted((meta.get("steer") or {}).items()):
            q = graph.arrays.get(f"{ARRAY_PREFIX}{name}_q")
            act = graph.arrays.get(f"{ARRAY_PREFIX}{name}_act")
            if q is None or act is None:
                continue
            w = SearchWeights(transition_weight=float(spec["transition_weight"]),
                              label_cost=tuple(spec["label_cost"]),
                              horizon_s=float(spec["horizon_s"]),
                              heading_weight=float(spec["heading_weight"]))
            self.tables.append(SteerTable(name, q, act, w, graph.fps))
        self._rows: dict[int, _Rows] = {id(t): _Rows(t) for t in self.tables}
        # the next-edge tables flat, read an int at a time (a memoryview index is a plain
        # Python int, where an array index makes a numpy scalar)
        self._act: dict[int, memoryview] = {
            id(t): memoryview(np.ascontiguousarray(t.act).reshape(-1)) for t in self.tables}
        tab = edge_tables(graph)
        self._ptr = tab.ptr
        self._dst = tab.dst
        self._dur = tab.duration
        self._turn = tab.turn

    @classmethod
    def of(cls, graph: MotionGraph) -> PolicySet:
        """The graph's policy set, made once and kept with the graph."""
        return graph.derived("policy_set", cls)

    def __bool__(self) -> bool:
        return bool(self.tables)

    def for_weights(self, w: SearchWeights) -> SteerTable | None:
        """The table baked for these steering weights, or None."""
        for t in self.tables:
            if t.matches(w):
                return t
        return None

    def choose(self, table: SteerTable, node: int, theta: float) -> int:
        """The out-edge of ``node`` with the least value at relative heading ``theta``
        (radians, the wanted heading less the character's)."""
        lo, hi = self._ptr[node], self._ptr[node + 1]
        if hi - lo == 1:
            return lo
        bins = table.bins
        f = (theta % _TWO_PI) * (bins / _TWO_PI)
        i0 = int(f)
        frac = f - i0
        i0 %= bins
        i1 = (i0 + 1) % bins
        rows = self._rows[id(table)] if id(table) in self._rows else _Rows(table)
        best, best_v = lo, math.inf
        for e in range(lo, hi):
            q = rows[e]
            v = q[i0] + (q[i1] - q[i0]) * frac
            if v < best_v:
                best, best_v = e, v
        return best

    def walk(self, table: SteerTable, node: int, heading: float, wanted: float,
             horizon_s: float | None = None, max_edges: int = 64) -> list[int]:
        """The walk the policy plays along one ray for the horizon: the first edge by
        :meth:`choose`, the rest by the solve's own choice for the time left (nearest
        heading bin).

        Parameters
        ----------
        table : SteerTable
        node : int
            Start node.
        heading : float
            The character's heading at the start, radians.
        wanted : float
            World heading to go in, radians.
        horizon_s : float, optional
            Default: the table's.
        max_edges : int

        Returns
        -------
        list of int
            Consecutive edges from ``node``, at least one.
        """
        h = table.weights.horizon_s if horizon_s is None else horizon_s
        t, out = 0.0, []
        bins, fps = table.bins, table.fps
        h_frames, n_nodes = len(table.act) - 1, table.act.shape[1]
        act = self._act[id(table)] if id(table) in self._act else memoryview(
            np.ascontiguousarray(table.act).reshape(-1))
        scale = bins / _TWO_PI
        while t < h - 1e-9 and len(out) < max_edges:
            theta = wanted - heading
            left = int((h - t) * fps + 0.5)
            if not out or left > h_frames:
                e = self.choose(table, node, theta)
            else:
                b = int((theta % _TWO_PI) * scale + 0.5) % bins
                e = self._ptr[node] + act[(left * n_nodes + node) * bins + b]
            out.append(e)
            heading += self._turn[e]
            t += self._dur[e]
            node = self._dst[e]
        return out


class _Rows(dict):  # type: ignore[type-arg]
    """Edge e's row of a table's q as a tuple of Python floats, made on first use: a
    choice among a node's three or four edges in pure Python costs a few microseconds,
    where numpy calls on such small slices cost tens."""

    def __init__(self, table: SteerTable) -> None:
        super().__init__()
        self.table = table

    def __missing__(self, e: int) -> tuple[float, ...]:
        row = self[e] = tuple(self.table.q[e].tolist())
        return row


def has_policies(graph: MotionGraph) -> bool:
    """Whether the graph file holds steering policies (files before format 2 never do)."""
    return bool(PolicySet.of(graph))


__all__: Sequence[str] = ("PolicySet", "SteerTable", "has_policies")
