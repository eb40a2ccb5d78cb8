"""A room's obstacles as the search kernels read them: collision tests of placed edges (A*'s
walking-distance bound is :mod:`motiongraph.runtime.walkingbound`).

Steering (:mod:`motiongraph.runtime.branchbound`) and click-to-go
(:mod:`motiongraph.runtime.astar`) test each child edge's stored root samples, placed in the
world by the edge's start frame, against the obstacles grown by the body radius
(:class:`motiongraph.scene.floormap.FloorMap`). The kernels run on plain Python floats, so
:class:`ObstacleGrid` holds the room's 5 cm distance field as flat Python sequences and tests
a point with one look-up of its nearest node.

The test is conservative: a point is *free* only when the exact distance at its nearest node,
less half a cell diagonal (the most a 1-Lipschitz distance can fall from a node to any point
nearer it than any other node), keeps ``radius + margin``. So a free sample is truly free; a
sample up to half a cell diagonal outside the grown obstacles may be judged blocked.

Between stored samples the root is tested at points at most :data:`MAX_SAMPLE_GAP_M` apart:
a run's or a jump's samples can lie a metre apart, on both sides of a thin wall.

An edge is first tested as a whole: if its start keeps ``reach`` (its farthest sample's
distance from the start) more than that, none of its samples can collide, and the samples are
not looked at. In open floor that settles almost every edge with one look-up.
"""

from __future__ import annotations

import math
from array import array
from collections.abc import Sequence

import numpy as np

from motiongraph.core import planar
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import IdleRoutes, idle_routes
from motiongraph.scene.floormap import FloorMap

#: Clearance beyond the body radius that steering and A* keep in their plans, metres: the
#: played walk drifts from the planned one (the heading assist turns it, blends shift it),
#: and the fallbacks that check a queued walk again (at the radius itself) then still find
#: it clear.
PLAN_MARGIN_M = 0.05
#: A walk already queued (the rest of a plan, a route) is checked again against the radius
#: less this much, metres: it was planned with :data:`PLAN_MARGIN_M` to spare, and has since
#: drifted a little with the heading assist (see :func:`fallback_grid`).
FALLBACK_SLACK_M = 0.1
#: Steering's walks must end where the route into standing keeps this much beyond the
#: radius from the obstacles, metres: the walk played drifts from the one planned, and the
#: rest of it and that route are what a later search falls back on
#: (:data:`FALLBACK_SLACK_M` below the radius), so the two leave 25 cm for the drift.
STOP_MARGIN_M = 0.15
#: In a room, the heading assist turns a steered character only below this ground speed,
#: m/s (:func:`assist_allowed`): 0, never. At 2 m/s (walking turned, running not) 6 of 40
#: ten-second runs at the default room's walls went inside an obstacle; at 0, none of 20.
ROOM_ASSIST_MAX_M_S = 0.0
#: How far ahead :func:`clearest_walk` looks, seconds.
CLEAREST_AHEAD_S = 0.6
#: Root positions of a placed edge, a walk or a track are tested at most this far apart,
#: metres: where two stored samples lie farther apart (a run, a jump's flight), points are
#: tested between them. A 20 cm wall grown by the body radius is some 70 cm thick, so no
#: crossing falls between two tested points.
MAX_SAMPLE_GAP_M = 0.25
#: A search that starts closer to an obstacle than the radius and the margin may go this
#: much closer than where it starts, metres (its grid's margin is lowered in these steps).
START_SLACK_M = 0.05


_GAP2 = MAX_SAMPLE_GAP_M**2


class ObstacleGrid:
    """Free and blocked floor for a body of the map's radius, for the scalar kernels.

    Parameters
    ----------
    floor : FloorMap
        The room and the body radius.
    margin : float
        Extra clearance beyond the radius a sample must keep, metres (>= -radius: a
        negative margin lets a search that starts closer than the radius move away).

    Attributes
    ----------
    floor : FloorMap
    radius, margin : float
        Metres.
    x0, z0, inv_cell : float
        Node [0, 0] (metres) and 1 / cell edge (per metre) of the field.
    nx, nz : int
        Nodes along x and z.
    spare : array of float, length NZ · NX
        ``spare[iz · NX + ix]``: a lower bound on how much more than ``radius + margin``
        every point whose nearest node this is keeps from the obstacles, metres (negative:
        the point may collide).
    """

    def __init__(self, floor: FloorMap, margin: float = 0.0) -> None:
        if not (margin >= -floor.radius and math.isfinite(margin)):
            raise ValueError(f"margin must be a finite number of metres >= -radius, got "
                             f"{margin}")
        f = floor.field
        self.floor = floor
        self.radius = floor.radius
        self.margin = float(margin)
        self.x0, self.z0 = float(f.x0), float(f.z0)
        self.inv_cell = 1.0 / f.cell
        self.nz, self.nx = f.shape
        half_diag = math.sqrt(0.5) * f.cell
        spare = f.values - (self.radius + self.margin + half_diag)
        self._spare_grid = spare
        self.spare = array("d", spare.ravel().tolist())

    # -- scalar tests (the kernels) -----------------------------------------------------------
    def spare_at(self, x: float, z: float) -> float:
        """Lower bound on the clearance beyond ``radius + margin`` at (x, z), metres
        (-inf off the grid: beyond the bounds' margin, which is never free)."""
        ix = int((x - self.x0) * self.inv_cell + 0.5)
        iz = int((z - self.z0) * self.inv_cell + 0.5)
        if 0 <= ix < self.nx and 0 <= iz < self.nz and x >= self.x0 and z >= self.z0:
            return self.spare[iz * self.nx + ix]
        return -math.inf

    def edge_hits(self, xs: Sequence[float], zs: Sequence[float], c: float, s: float,
                  x: float, z: float, reach: float) -> bool:
        """Whether an edge placed at a start frame may collide.

        Parameters
        ----------
        xs, zs : sequences of float, length S
            The edge's root samples in its start frame, metres.
        c, s : float
            Cosine and sine of the start heading.
        x, z : float
            Start position, metres. A sample (px, pz) lands at
            ``(c px + s pz + x, c pz − s px + z)`` (the kernels' placement).
        reach : float
            The samples' largest distance from the start, metres.

        Returns
        -------
        bool
            True if some sample, or some point tested between two samples (and between the
            start and the first), is not certainly free (see the module docstring).
        """
        x0, z0, inv, nx, nz, spare = (self.x0, self.z0, self.inv_cell, self.nx, self.nz,
                                      self.spare)
        fx = (x - x0) * inv + 0.5
        fz = (z - z0) * inv + 0.5
        if 0.0 <= fx < nx and 0.0 <= fz < nz and spare[int(fz) * nx + int(fx)] > reach:
            return False  # no sample is farther than reach from the start
        ax = az = 0.0  # the previous point tested, in the start frame (first the start)
        for k in range(len(xs)):
            px, pz = xs[k], zs[k]
            dx, dz = px - ax, pz - az
            gap2 = dx * dx + dz * dz
            if gap2 > _GAP2:  # points between the samples, at most MAX_SAMPLE_GAP_M apart
                pieces = math.ceil(math.sqrt(gap2) / MAX_SAMPLE_GAP_M)
                for j in range(1, pieces):
                    qx, qz = ax + dx * j / pieces, az + dz * j / pieces
                    fx = (c * qx + s * qz + x - x0) * inv + 0.5
                    fz = (c * qz - s * qx + z - z0) * inv + 0.5
                    if (not (0.0 <= fx < nx and 0.0 <= fz < nz)
                            or spare[int(fz) * nx + int(fx)] < 0.0):
                        return True
            fx = (c * px + s * pz + x - x0) * inv + 0.5
            fz = (c * pz - s * px + z - z0) * inv + 0.5
            if not (0.0 <= fx < nx and 0.0 <= fz < nz) or spare[int(fz) * nx + int(fx)] < 0.0:
                return True
            ax, az = px, pz
        return False

    # -- vectorised tests ---------------------------------------------------------------------
    def blocked(self, points: np.ndarray) -> np.ndarray:
        """Whether each floor point may collide (the kernels' test, vectorised).

        Parameters
        ----------
        points : (..., 2) float
            Floor points (x, z), metres.

        Returns
        -------
        (...) bool
        """
        pts = np.asarray(points, dtype=np.float64)
        fx = np.floor((pts[..., 0] - self.x0) * self.inv_cell + 0.5)
        fz = np.floor((pts[..., 1] - self.z0) * self.inv_cell + 0.5)
        inside = (fx >= 0) & (fx < self.nx) & (fz >= 0) & (fz < self.nz)
        ix = np.clip(fx, 0, self.nx - 1).astype(np.int64)
        iz = np.clip(fz, 0, self.nz - 1).astype(np.int64)
        return ~inside | (self._spare_grid[iz, ix] < 0.0)

    def track_hits(self, track: np.ndarray, c: float, s: float, x: float, z: float) -> bool:
        """Whether a root track given in a start frame may collide once placed.

        Parameters
        ----------
        track : (K, 2) float
            Points (x, z) in the frame, metres, from the frame's origin on; tested with
            points between them (:func:`dense_points`).
        c, s, x, z : float
            The frame as in :meth:`edge_hits`.
        """
        t = dense_points(np.asarray(track, dtype=np.float64), np.zeros(2))
        wx = c * t[:, 0] + s * t[:, 1] + x
        wz = c * t[:, 1] - s * t[:, 0] + z
        return bool(self.blocked(np.stack([wx, wz], axis=1)).any())


def walk_points(graph: MotionGraph, pose: Sequence[float] | np.ndarray,
                edges: Sequence[int]) -> np.ndarray:
    """World root samples of a walk of consecutive edges.

    Parameters
    ----------
    graph : MotionGraph
    pose : (3,) float
        World floor pose (heading, x, z) of the first edge's start frame.
    edges : sequence of int

    Returns
    -------
    (len(edges) · S, 2) float64, metres
    """
    a = graph.arrays
    p = np.asarray(pose, dtype=np.float64).reshape(3)
    out = []
    for e in edges:
        out.append(planar.apply_xz(p, np.asarray(a["edge_samples"][e], dtype=np.float64)))
        p = planar.compose(p, a["edge_delta"][e])
    return np.concatenate(out) if out else np.zeros((0, 2))


def dense_points(points: np.ndarray, start: np.ndarray,
                 max_gap: float = MAX_SAMPLE_GAP_M) -> np.ndarray:
    """A polyline's points with points added wherever two lie more than ``max_gap`` apart.

    Parameters
    ----------
    points : (K, 2) float
        Floor points (x, z) in order, metres.
    start : (2,) float
        Where the polyline starts (the point before ``points[0]``; not returned).
    max_gap : float
        Metres, > 0.

    Returns
    -------
    (K', 2) float64
        ``points`` in order, each gap longer than ``max_gap`` (the first from ``start``) cut
        into equal pieces no longer than it.

    Examples
    --------
    >>> dense_points(np.array([[1.0, 0.0], [1.1, 0.0]]), np.zeros(2), 0.3)
    array([[0.25, 0.  ],
           [0.5 , 0.  ],
           [0.75, 0.  ],
           [1.  , 0.  ],
           [1.1 , 0.  ]])
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    prev = np.vstack([np.asarray(start, dtype=np.float64).reshape(1, 2), pts[:-1]])
    step = pts - prev
    pieces = np.maximum(np.ceil(np.hypot(step[:, 0], step[:, 1]) / max_gap), 1).astype(np.int64)
    if not (pieces > 1).any():
        return pts
    seg = np.repeat(np.arange(len(pts)), pieces)
    first = np.cumsum(pieces) - pieces
    frac = (np.arange(len(seg)) - first[seg] + 1) / pieces[seg]
    return prev[seg] + step[seg] * frac[:, None]


def walk_hits(grid: ObstacleGrid, graph: MotionGraph, pose: Sequence[float] | np.ndarray,
              edges: Sequence[int]) -> bool:
    """Whether a walk (a route, a queued plan) placed at ``pose`` may collide.

    Parameters
    ----------
    grid : ObstacleGrid
    graph : MotionGraph
    pose : (3,) float
        World floor pose (heading, x, z) of the first edge's start frame.
    edges : sequence of int

    Returns
    -------
    bool
        True if some root sample, or some point between two (:func:`dense_points`), is not
        certainly free.
    """
    pts = walk_points(graph, pose, edges)
    if not len(pts):
        return False
    pts = dense_points(pts, np.asarray(pose, dtype=np.float64).reshape(3)[1:])
    return bool(grid.blocked(pts).any())


class StopTracks(dict):  # type: ignore[type-arg]
    """Per node, the root track of its quickest route into standing
    (:attr:`motiongraph.runtime.idle.IdleRoutes.track`) as ``(xs, zs, reach)`` of Python
    floats in the node's frame, made on first access: steering asks that every complete
    walk can still stop there without touching an obstacle.

    Parameters
    ----------
    idle : IdleRoutes
    """

    def __init__(self, idle: IdleRoutes) -> None:
        super().__init__()
        self.track = idle.track

    def __missing__(self, node: int) -> tuple[tuple[float, ...], tuple[float, ...], float]:
        t = self.track[node]
        row = (tuple(t[:, 0].tolist()), tuple(t[:, 1].tolist()),
               float(np.hypot(t[:, 0], t[:, 1]).max()))
        self[node] = row
        return row


def stop_tracks(graph: MotionGraph) -> StopTracks | None:
    """The :class:`StopTracks` of a graph's standing routes (those of
    :func:`motiongraph.runtime.idle.idle_routes` with the graph's labels, as the controller
    makes them), kept with the graph; None if it cannot stand."""
    idle = idle_routes(graph, graph.labels)
    if idle is None:
        return None
    return graph.derived(("stop_tracks", id(idle)), lambda g: StopTracks(idle))



def clearest_walk(floor: FloorMap, graph: MotionGraph, pose: Sequence[float] | np.ndarray,
                  walks: Sequence[Sequence[int]], ahead_s: float = CLEAREST_AHEAD_S) -> list[int]:
    """Of several walks from one frame, the one whose root keeps farthest from the
    obstacles over its first ``ahead_s`` seconds (ties: the first); for when no walk is
    clear. A search is made again before that time is up, so this chooses only where the
    character goes next: away from the wall, or along it, rather than deeper in.

    Parameters
    ----------
    floor : FloorMap
    graph : MotionGraph
    pose : (3,) float
        World floor pose (heading, x, z) of the walks' start frame.
    walks : sequence of sequences of int
        Non-empty walks of consecutive edges from that frame.
    ahead_s : float
        Seconds.
    """
    a = graph.arrays
    best, best_score = list(walks[0]), -math.inf
    for walk in walks:
        t, edges = 0.0, []
        for e in walk:
            edges.append(int(e))
            t += float(a["edge_duration"][e])
            if t >= ahead_s:
                break
        score = float(floor.distance(walk_points(graph, pose, edges)).min())
        if score > best_score:
            best, best_score = list(walk), score
    return best


def planning_grids(floor: FloorMap, x: float, z: float) -> tuple[ObstacleGrid, ObstacleGrid]:
    """The grids a search from floor point (x, z) tests its walks on: ``(grid, first)``.

    ``grid`` keeps the body radius and :data:`PLAN_MARGIN_M`. ``first``, for the edges out
    of the start only, is the same, or from a start closer to an obstacle than that (the
    played walk drifted from the plan, or the character was put there) a margin lowered in
    steps of :data:`START_SLACK_M` to about that much below the start's own clearance: a
    walk may then take one edge that goes no deeper than where it starts to get out, and
    must keep ``grid`` after it (so searches made one after the other cannot creep in).
    Obstacle interiors always stay blocked (the margin never goes below -radius).
    """
    grid = obstacle_grid(floor, PLAN_MARGIN_M)
    spare = float(floor.distance(np.array([x, z]))) - floor.radius
    if spare - START_SLACK_M >= PLAN_MARGIN_M:
        return grid, grid
    margin = max(-floor.radius,
                 math.floor((spare - START_SLACK_M) / START_SLACK_M) * START_SLACK_M)
    return grid, obstacle_grid(floor, margin)


def assist_allowed(floor: FloorMap | None, speed: float) -> bool:
    """Whether the heading assist may turn a steered character moving at ``speed`` (m/s).

    The assist turns the world placement of the walk queued after the edge playing, which
    steering checked clear of the obstacles where the graph put it; a few degrees swing the
    end of a walk of a second or two by tens of centimetres, into the wall it was passing,
    faster than steering's margins absorb. So in a room (``floor`` not None) it turns the
    character only below :data:`ROOM_ASSIST_MAX_M_S` (that is, never: steering in a room
    turns as fast as the graph's own turns); on the endless floor, always.
    """
    return floor is None or speed < ROOM_ASSIST_MAX_M_S


def fallback_grid(floor: FloorMap) -> ObstacleGrid:
    """The grid that queued walks and routes are checked on again: the radius less
    :data:`FALLBACK_SLACK_M` (at least 0)."""
    return obstacle_grid(floor, -min(FALLBACK_SLACK_M, floor.radius))


def obstacle_grid(floor: FloorMap, margin: float = 0.0) -> ObstacleGrid:
    """The :class:`ObstacleGrid` of a floor map, made once per map and margin and kept on
    the map (the kernels' tables of a room, as graphs keep theirs)."""
    cache = floor.__dict__.setdefault("_obstacle_grids", {})
    key = float(margin)
    if key not in cache:
        cache[key] = ObstacleGrid(floor, margin)
    return cache[key]
