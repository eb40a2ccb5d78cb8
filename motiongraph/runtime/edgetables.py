"""Per-edge search tables: a graph's edge geometry as plain Python sequences.

The search kernels (:mod:`motiongraph.runtime.branchbound`, :mod:`motiongraph.runtime.astar`)
run on Python lists and tuples rather than numpy arrays: indexing a list is about ten times
faster than indexing an array element-wise, and numpy calls on a node's three or four
children cost more than the arithmetic. :func:`edge_tables` builds the tables once per graph
and keeps them with it (:meth:`motiongraph.runtime.graph.MotionGraph.derived`), as a
controller searches ten times a second on the same graph.

What every child of an expanded node reads (steps, moments, the look-ahead) is made up
front. The sample tuples, which only the per-sample loops read (a child that crosses the
horizon or a corner of the path, an A* arrival), are made from their numpy rows the first
time an edge needs them (:class:`EdgeRows`): making 24 Python floats for each of the 90,000
edges of a large graph up front took seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motiongraph.runtime.graph import MotionGraph


class EdgeRows(dict):  # type: ignore[type-arg]
    """Row ``e`` of some (E, K) arrays as a tuple of tuples of Python floats (one per array),
    made on first access and kept: ``rows[e]`` reads like a list.

    Parameters
    ----------
    *values : (E, K) float ndarrays
    """

    def __init__(self, *values: np.ndarray) -> None:
        super().__init__()
        self.values = np.ascontiguousarray(np.stack(values, axis=1), dtype=np.float64)

    def __missing__(self, e: int) -> tuple[tuple[float, ...], ...]:
        if not 0 <= e < len(self.values):
            raise IndexError(f"edge {e} out of range 0..{len(self.values) - 1}")
        row = self[e] = tuple(map(tuple, self.values[e].tolist()))
        return row

    def __len__(self) -> int:
        return len(self.values)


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
    samp : EdgeRows, length E, each (xs, zs, arcs), tuples of length S
        Sample positions (x, z) in the edge's start frame, and the arc length of the sample
        polyline (from the edge's start) at each sample, metres.
    arc_end : list of float, length E
        The last of those: the edge's arc length, metres.
    step : list of tuple of float, length E, each (cos turn, sin turn, dx, dz)
        ``edge_delta`` with the turn as a unit complex number, so that composing needs no trig.
    turn : list of float, length E
        ``edge_delta[:, 0]``, radians.
    mom : list of tuple of float, length E, each of 7
        Sample moments in the edge's start frame for the closed-form error (see
        :func:`motiongraph.runtime.branchbound.branch_and_bound`): Σ‖p‖², Σa², Σa·p (x, z),
        Σp (x, z), Σa; p the sample position and a its arc length, metres.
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
    samp: EdgeRows
    arc_end: list[float]
    step: list[tuple[float, float, float, float]]
    turn: list[float]
    mom: list[tuple[float, ...]]
    ahead: list[tuple[float, ...]]
    reach: list[float]
    arc_speed: float
    top_speed: float
    max_duration: float


def segment_lengths(samples: np.ndarray) -> np.ndarray:
    """(E, S) chord lengths of each edge's sample polyline, from the edge's start (0, 0).

    Parameters
    ----------
    samples : (E, S, 2) float
        ``edge_samples``, metres.
    """
    pts = np.concatenate([np.zeros((samples.shape[0], 1, 2)), samples], axis=1)
    return np.linalg.norm(np.diff(pts, axis=1), axis=2)


def edge_tables(graph: MotionGraph) -> EdgeTables:
    """The :class:`EdgeTables` of a graph, built on first use and kept with the graph.

    Parameters
    ----------
    graph : MotionGraph
    """
    return graph.derived("edge_tables", _build_tables)


def _build_tables(graph: MotionGraph) -> EdgeTables:
    """The tables of :func:`edge_tables`, computed."""
    a = graph.arrays
    samples = np.asarray(a["edge_samples"], dtype=np.float64)
    duration = np.asarray(a["edge_duration"], dtype=np.float64)
    delta = np.asarray(a["edge_delta"], dtype=np.float64)
    s_count = samples.shape[1]
    seg = segment_lengths(samples)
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
    return EdgeTables(
        ptr=np.asarray(a["node_edge_ptr"], dtype=np.int64).tolist(),
        dst=np.asarray(a["edge_dst"], dtype=np.int64).tolist(),
        duration=duration.tolist(),
        dt=dt.tolist(),
        samp=EdgeRows(samples[:, :, 0], samples[:, :, 1], arc),
        arc_end=arc[:, -1].tolist(),
        step=list(map(tuple, step.tolist())),  # type: ignore[arg-type]
        turn=delta[:, 0].tolist(),
        mom=list(map(tuple, mom.tolist())),
        ahead=list(map(tuple, ahead.tolist())),
        reach=np.linalg.norm(samples, axis=2).max(axis=1).tolist(),
        arc_speed=float((arc[:, -1] / duration).max()),
        top_speed=_top_speed(seg, dt, delta, duration),
        max_duration=float(duration.max()),
    )


def _top_speed(seg: np.ndarray, dt: np.ndarray, delta: np.ndarray, duration: np.ndarray) -> float:
    # a checked graph has at least one edge
    whole = np.hypot(delta[:, 1], delta[:, 2]) / duration
    return float(max(whole.max(), (seg / dt[:, None]).max()))


def top_speed(graph: MotionGraph) -> float:
    """The graph's top floor speed, m/s.

    The larger of, over all edges, the edge's planar displacement over its duration and the
    speed along each chord of its sample polyline. The second makes it a bound on how far any
    *sample* (not only an arrival) can be from where a walk started: a sample at time t after
    the start is at most ``top_speed · t`` away, which keeps A*'s heuristic admissible for a
    goal test on samples.
    """
    return edge_tables(graph).top_speed

