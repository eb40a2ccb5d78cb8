"""Per-node bounds on how soon a walk can turn by a given angle: A*'s turning estimate.

The graph turns a walker only as fast as its clips do: about 1.5 s per 90° at a walk, and
from a stop or a jump's preparation far slower. The distance heuristic
(:mod:`motiongraph.runtime.reachbound`) knows nothing of it, so a state half a metre from
the target but facing away looks nearly arrived, and an inflated A* pass floods the states
that turn on the spot in front of a wall before it finds the way round.

:func:`turn_bounds` counts, per node ``n`` and frame count ``k``, the most heading a walk
from ``n`` can sum in ``k`` frames, ``Θ_n(k) = max_e |turn_e| + Θ_dst(e)(k - frames_e)``
(an edge longer than ``k`` frames counts its turn pro rata), one dynamic-programming sweep
a frame up to :data:`HORIZON_S`. The least time to turn by ``Δ`` from ``n`` is then the least
``k / fps`` with ``Θ_n(k) >= Δ`` (beyond the horizon, at the graph's top turning rate).

It is an estimate for the inflated passes, not an admissible bound: a walk may reach a
point to its side along a curve whose heading turns by less than the bearing (by the root's
slip against its heading), which :data:`SLIP_RAD` allows for only roughly, and an edge may
turn faster in its middle than on average.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motiongraph.runtime.graph import MotionGraph

#: Frames of look-ahead of :func:`turn_bounds`, seconds.
HORIZON_S = 4.0
#: Bins of the turning angle 0 … π in :attr:`TurnBounds.time_s`.
ANGLE_BINS = 64
#: Angle a walk's root may travel away from its heading (its slip), radians: the bearing
#: to turn by is ``|bearing| - SLIP_RAD``.
SLIP_RAD = 0.25


@dataclass(frozen=True, eq=False)
class TurnBounds:
    """Least time to turn by an angle from each node, as a flat table for the A* kernel.

    Attributes
    ----------
    time_s : list of float, length N · (ANGLE_BINS + 1)
        ``time_s[n * (ANGLE_BINS + 1) + b]``: the least time in which a walk from node
        ``n`` turns by ``b · π / ANGLE_BINS`` radians, seconds.
    bins_per_rad : float
        ``ANGLE_BINS / π``.
    slip : float
        :data:`SLIP_RAD`, radians.
    """

    time_s: list[float]
    bins_per_rad: float
    slip: float

    def at(self, node: int, angle: float) -> float:
        """Least time from ``node`` to turn by ``|angle| - slip`` radians (angle in
        [-π, π]), seconds."""
        need = abs(angle) - self.slip
        if need <= 0.0:
            return 0.0
        return self.time_s[node * (ANGLE_BINS + 1) + int(need * self.bins_per_rad)]


def turn_bounds(graph: MotionGraph) -> TurnBounds:
    """The graph's :class:`TurnBounds` (kept with the graph).

    Parameters
    ----------
    graph : MotionGraph

    Returns
    -------
    TurnBounds
    """
    return graph.derived(("turn_bounds",), _compute)


def _compute(graph: MotionGraph) -> TurnBounds:
    a = graph.arrays
    src = np.asarray(a["edge_src"], dtype=np.int64)
    dst = np.asarray(a["edge_dst"], dtype=np.int64)
    delta = np.asarray(a["edge_delta"], dtype=np.float64)
    turn = np.abs(np.angle(np.exp(1j * delta[:, 0])))  # (heading, x, z) deltas, wrapped
    fps = graph.fps
    frames = np.maximum(1, np.rint(np.asarray(a["edge_duration"], dtype=np.float64) * fps)
                        ).astype(np.int64)
    n_nodes = int(max(src.max(), dst.max())) + 1
    horizon = math.ceil(HORIZON_S * fps)
    theta = np.zeros((horizon + 1, n_nodes))
    for k in range(1, horizon + 1):
        before = np.maximum(k - frames, 0)
        gain = np.where(k >= frames, turn + theta[before, dst], turn * (k / frames))
        row = theta[k - 1].copy()
        np.maximum.at(row, src, gain)
        theta[k] = row
    rate = float((turn / (frames / fps)).max()) if len(turn) else 0.0
    angles = np.arange(ANGLE_BINS + 1) * (math.pi / ANGLE_BINS)
    # least k with theta[k, n] >= angle (theta is non-decreasing in k)
    times = np.empty((n_nodes, ANGLE_BINS + 1))
    for n in range(n_nodes):
        k = np.searchsorted(theta[:, n], angles, side="left")
        t = k / fps
        over = k > horizon
        if over.any():
            extra = (angles[over] - theta[horizon, n]) / rate if rate > 0 else math.inf
            t[over] = horizon / fps + extra
        times[n] = t
    return TurnBounds(times.ravel().tolist(), ANGLE_BINS / math.pi, SLIP_RAD)
