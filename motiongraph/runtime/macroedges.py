"""Macro edges: a coarser view of the graph for A*'s first, quick pass.

On graphs built from dense transitions almost every frame of a walking clip is a node (four
clip edges in five are one frame long on the shared subjects), so a walk of a few seconds is
a hundred edges, and A* expands a state per frame. The choices it weighs at neighbouring
frames are near duplicates: a transition one frame later lands one frame later.

A *macro edge* is an edge followed by the clip it arrives in, edge by edge, until it has
lasted at least :data:`MIN_DECISION_S` (or the clip has no further clip edge). Every edge of
the graph heads one macro edge, so the macro view has the same nodes and out-degrees, and
its walks are walks of the graph that decide at most every :data:`MIN_DECISION_S` seconds
along a clip (a transition can still follow a transition at once). A* on it expands several
times fewer states to find a plan; the planner then refines that plan on the full graph
(:func:`motiongraph.runtime.planner.plan_iter`).

:class:`MacroTables` holds what the A* kernel (:func:`motiongraph.runtime.astar.astar_iter`)
reads of an :class:`~motiongraph.runtime.edgetables.EdgeTables`, for macro edges; the samples
of a macro edge (its members' samples, in the macro's start frame) are made on first use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motiongraph.core import planar
from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.graph import MotionGraph

#: A macro edge goes on along its clip until it lasts at least this long, seconds.
MIN_DECISION_S = 0.3


class MacroSamples(dict):  # type: ignore[type-arg]
    """Macro edge ``m``'s root samples, ``(xs, zs)`` in its start frame (metres), made from
    its members' samples on first access and kept.

    Parameters
    ----------
    members : list of tuple of int
        The edges of each macro edge.
    poses : (M, L, 3) float
        Start pose (turn, x, z) of each member in the macro's start frame.
    samples : (E, S, 2) float
        ``edge_samples``.
    """

    def __init__(self, members: list[tuple[int, ...]], poses: np.ndarray,
                 samples: np.ndarray) -> None:
        super().__init__()
        self.members = members
        self.poses = poses
        self.samples = samples

    def __len__(self) -> int:
        return len(self.members)

    def __missing__(self, m: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
        edges = self.members[m]
        pts = planar.apply_xz(self.poses[m, : len(edges), None, :], self.samples[list(edges)])
        flat = pts.reshape(-1, 2)
        out = self[m] = (tuple(flat[:, 0].tolist()), tuple(flat[:, 1].tolist()))
        return out


@dataclass(frozen=True, eq=False)
class MacroTables:
    """Macro edges as the A* kernel reads edges (macro ``m`` is headed by edge ``m``).

    Attributes
    ----------
    ptr : list of int, length N+1
        As the graph's: node n's macro edges are ``ptr[n] … ptr[n+1] - 1``.
    dst : list of int, length E
        Node where each macro edge ends.
    duration : list of float, length E
        Seconds.
    samp : MacroSamples, length E, each (xs, zs)
        Root samples of the members, in the macro's start frame, metres (made on first use).
    step : list of tuple of float, length E, each (cos turn, sin turn, dx, dz)
    turn : list of float, length E
        Total turn, radians (not wrapped).
    reach : list of float, length E
        Largest distance of a sample from the macro's start, metres.
    top_speed : float
        The graph's (:func:`motiongraph.runtime.edgetables.top_speed`), m/s.
    members : list of tuple of int, length E
        The graph's edges each macro edge plays.
    samples_per_edge : int
        S.
    member_table : (E, L) int64
        ``members`` padded with -1.
    """

    ptr: list[int]
    dst: list[int]
    duration: list[float]
    samp: MacroSamples
    step: list[tuple[float, float, float, float]]
    turn: list[float]
    reach: list[float]
    top_speed: float
    members: list[tuple[int, ...]]
    samples_per_edge: int
    member_table: np.ndarray

    def expand(self, macros: list[int]) -> list[int]:
        """The graph's edges of a walk of macro edges."""
        return [e for m in macros for e in self.members[m]]

    def member_sum(self, per_edge: np.ndarray) -> list[float]:
        """Per macro edge, the sum of ``per_edge`` ((E,) float) over its members."""
        v = np.asarray(per_edge, dtype=np.float64)
        table = self.member_table
        return np.where(table >= 0, v[np.maximum(table, 0)], 0.0).sum(axis=1).tolist()


def macro_tables(graph: MotionGraph, top_speed: float) -> MacroTables:
    """The :class:`MacroTables` of a graph, built on first use and kept with it.

    Parameters
    ----------
    graph : MotionGraph
    top_speed : float
        The graph's top speed, m/s (A*'s fallback heuristic).
    """
    return graph.derived("macro_tables", lambda g: _build(g, top_speed))


def _build(graph: MotionGraph, top_speed: float) -> MacroTables:
    a = graph.arrays
    n_nodes = graph.num_nodes
    src = np.asarray(a["edge_src"], dtype=np.int64)
    dst = np.asarray(a["edge_dst"], dtype=np.int64)
    dur = np.asarray(a["edge_duration"], dtype=np.float64)
    delta = np.asarray(a["edge_delta"], dtype=np.float64)
    samples = np.asarray(a["edge_samples"], dtype=np.float64)
    n_edges = len(src)
    clip = np.flatnonzero(np.asarray(a["edge_kind"]) == CLIP)
    clip_next = np.full(n_nodes, -1, dtype=np.int64)
    clip_next[src[clip]] = clip  # a node has at most one clip edge: its clip goes on
    # members, grown a step at a time for every macro edge at once
    cols = [np.arange(n_edges)]
    poses = [np.zeros((n_edges, 3))]
    pose = delta.copy()  # end of the members so far, in the macro's start frame
    end = dst.copy()
    total = dur.copy()
    reach = np.linalg.norm(samples, axis=2).max(axis=1)
    while True:
        nxt = clip_next[end]
        go = (total < MIN_DECISION_S - 1e-9) & (nxt >= 0)
        if not go.any():
            break
        col = np.full(n_edges, -1, dtype=np.int64)
        col[go] = nxt[go]
        cols.append(col)
        start = np.zeros((n_edges, 3))
        start[go] = pose[go]
        poses.append(start)
        pts = planar.apply_xz(pose[go][:, None, :], samples[nxt[go]])
        reach[go] = np.maximum(reach[go], np.linalg.norm(pts, axis=2).max(axis=1))
        pose[go] = planar.compose(pose[go], delta[nxt[go]])
        total[go] += dur[nxt[go]]
        end[go] = dst[nxt[go]]
    table = np.stack(cols, axis=1)
    counts = (table >= 0).sum(axis=1).tolist()  # members come first in each row
    members = [tuple(row[:n]) for row, n in zip(table.tolist(), counts, strict=True)]
    turn = np.zeros(n_edges)
    for col in cols:
        turn += np.where(col >= 0, delta[np.maximum(col, 0), 0], 0.0)
    step = np.stack([np.cos(pose[:, 0]), np.sin(pose[:, 0]), pose[:, 1], pose[:, 2]], axis=1)
    rows = MacroSamples(members, np.stack(poses, axis=1), samples)
    return MacroTables(
        ptr=np.asarray(a["node_edge_ptr"], dtype=np.int64).tolist(),
        dst=end.tolist(),
        duration=total.tolist(),
        samp=rows,
        step=list(map(tuple, step.tolist())),  # type: ignore[arg-type]
        turn=turn.tolist(),
        reach=reach.tolist(),
        top_speed=float(top_speed),
        members=members,
        samples_per_edge=int(samples.shape[1]),
        member_table=table,
    )
