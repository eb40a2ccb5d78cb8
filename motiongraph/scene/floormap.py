"""What a character needs to know about a room: clearance, collisions, where it can go.

:class:`FloorMap` is built once per room and body radius, and answers the questions that
steering, click-to-go and the log ask:

- ``clearance(points)``: the exact distance to the nearest obstacle surface (the log's);
- ``distance(points)`` / ``collides(points)``: the same from the grid field, one bilinear
  look-up per point, for testing many samples (within half a cell diagonal of exact);
- ``component(points)`` / ``connected(a, b)``: which free region a point is in (an island the
  body cannot walk to is another component);
- ``nearest_free(point, reachable_from)``: where a click inside an obstacle should go;
- ``path_distance(target)``: a lower bound on the walking distance around the obstacles to a
  target, for A*'s heuristic (:mod:`motiongraph.scene.pathdistance`).

"Free" means keeping the body radius from every surface: the root of a character of that
radius, standing there, touches nothing.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from motiongraph.scene import pathdistance
from motiongraph.scene.field import CELL_M, DistanceField
from motiongraph.scene.pathdistance import GridGraph, PathDistance
from motiongraph.scene.room import Room
from motiongraph.scene.shapes import nearest_obstacle, pack, signed_distance

#: Default body radius, metres: the root keeps this far from every obstacle surface.
BODY_RADIUS_M = 0.3
#: Samples per cell when walking a segment to check it stays free.
_SEGMENT_SAMPLES_PER_CELL = 4


class FloorMap:
    """A room's obstacles for a body of one radius: distances, collisions, free regions.

    Parameters
    ----------
    room : Room
    radius : float
        Body radius, metres (>= 0; default :data:`BODY_RADIUS_M`).
    cell : float
        Cell edge of the distance field and of the free regions, metres (default 5 cm).
    heuristic_cell : float
        Cell edge of the grid searched for :meth:`path_distance`, metres (default 10 cm).

    Attributes
    ----------
    room : Room
    radius : float
    field : DistanceField
        The signed distance at every node (5 cm grid over the bounds and 0.5 m around).
    free : (NZ, NX) bool
        Nodes that keep ``radius`` from every surface.
    labels : (NZ, NX) int
        Free region of each free node (1, 2, ...; 0 on nodes that are not free), joined
        through neighbours along x and z.
    regions : int
        How many free regions there are.
    grid : GridGraph
        The 10 cm grid that :meth:`path_distance` searches.
    """

    def __init__(self, room: Room, radius: float = BODY_RADIUS_M, cell: float = CELL_M,
                 heuristic_cell: float = pathdistance.CELL_M) -> None:
        if not (radius >= 0.0 and math.isfinite(radius)):
            raise ValueError(f"radius must be a finite number of metres >= 0, got {radius}")
        self.room = room
        self.radius = float(radius)
        self.shapes = pack(room)
        self.field = DistanceField(self.shapes, cell)
        self.free = self.field.values >= self.radius
        self.labels, self.regions = ndimage.label(self.free)
        coarse = DistanceField(self.shapes, heuristic_cell, heuristic_cell)
        #: The heuristic's search grid (see :meth:`path_distance`).
        self.grid = GridGraph(coarse, self.radius)

    # ------------------------------------------------------------------ distances
    def clearance(self, points: np.ndarray) -> np.ndarray:
        """Exact distance from floor points to the nearest obstacle surface.

        Parameters
        ----------
        points : (..., 2) float
            Floor points (x, z), metres.

        Returns
        -------
        (...) float64, metres: negative inside an obstacle (or outside the bounds).
        """
        return signed_distance(self.shapes, points)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """:meth:`clearance` from the grid field: one bilinear look-up per point, within half
        a cell diagonal (0.035 m) of the exact value.

        Parameters
        ----------
        points : (..., 2) float

        Returns
        -------
        (...) float64, metres
        """
        return self.field(points)

    def collides(self, points: np.ndarray, radius: float | None = None) -> np.ndarray:
        """Whether a body of ``radius`` standing at each point overlaps an obstacle.

        Parameters
        ----------
        points : (..., 2) float
            Floor points (x, z), metres.
        radius : float, optional
            Body radius, metres (default: the map's).

        Returns
        -------
        (...) bool: the grid distance is below the radius (see :meth:`distance`).
        """
        r = self.radius if radius is None else float(radius)
        return self.field(points) < r

    def nearest_obstacle(self, points: np.ndarray) -> np.ndarray:
        """Index in ``room.obstacles`` of the obstacle nearest each point (-1: the bounds).

        Parameters
        ----------
        points : (P, 2) float

        Returns
        -------
        (P,) int
        """
        return nearest_obstacle(self.shapes, points)

    # ------------------------------------------------------------------ free regions
    def component(self, points: np.ndarray) -> np.ndarray:
        """The free region each point is in.

        Parameters
        ----------
        points : (..., 2) float
            Floor points (x, z), metres.

        Returns
        -------
        (...) int: the region's label (see :attr:`labels`), or 0 where the point itself is
        not free or no free node of its grid cell is near it.
        """
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        f = self.field
        nz, nx = f.shape
        fx = (flat[:, 0] - f.x0) / f.cell
        fz = (flat[:, 1] - f.z0) / f.cell
        ix = np.clip(np.floor(fx).astype(np.int64), 0, nx - 2)
        iz = np.clip(np.floor(fz).astype(np.int64), 0, nz - 2)
        best = np.full(flat.shape[0], np.inf)
        out = np.zeros(flat.shape[0], dtype=np.int64)
        for di in (0, 1):
            for dj in (0, 1):
                ci, cj = iz + di, ix + dj
                d = np.hypot(f.xs[cj] - flat[:, 0], f.zs[ci] - flat[:, 1])
                take = self.free[ci, cj] & (d < best)
                best[take] = d[take]
                out[take] = self.labels[ci[take], cj[take]]
        out[self.clearance(flat) < self.radius] = 0
        return out.reshape(pts.shape[:-1])

    def connected(self, a: np.ndarray | tuple[float, float],
                  b: np.ndarray | tuple[float, float]) -> bool:
        """Whether the body can walk from floor point ``a`` to ``b`` (both free, one region).

        Exact to within a cell: a gap narrower than the body's width by less than a cell
        may be judged either way.
        """
        ca, cb = self.component(np.array([a, b], dtype=np.float64))
        return bool(ca != 0 and ca == cb)

    def nearest_free(self, point: np.ndarray | tuple[float, float],
                     reachable_from: np.ndarray | tuple[float, float] | None = None,
                     margin: float | None = None) -> np.ndarray | None:
        """The free floor point nearest ``point``, for a click on or inside an obstacle.

        Parameters
        ----------
        point : (2,) float
            Floor point (x, z), metres.
        reachable_from : (2,) float, optional
            Only points in this point's free region count (where the character stands).
        margin : float, optional
            Extra clearance beyond the radius, metres (default half a cell diagonal, so that
            :meth:`collides` sees the answer as free too).

        Returns
        -------
        (2,) float64 or None
            ``point`` itself when it is free (and in the region); else the nearest point,
            found to within a cell, that keeps ``radius + margin`` from every surface and is
            joined to the region by free floor. None when there is none (``reachable_from``
            is not free, or no floor is free).
        """
        p = np.asarray(point, dtype=np.float64).reshape(2)
        keep = self.radius + (math.sqrt(0.5) * self.field.cell if margin is None
                              else float(margin))
        if reachable_from is None:
            targets = self.free
            label = None
        else:
            label = int(self.component(np.asarray(reachable_from, dtype=np.float64))[()])
            if label == 0:
                return None
            targets = self.labels == label
        target_nodes = targets & (self.field.values >= keep)
        if (self.clearance(p) >= self.radius
                and (label is None or self.component(p)[()] == label)):
            return p
        iz, ix = np.nonzero(target_nodes)
        if iz.size == 0:
            return None
        f = self.field
        d2 = (f.xs[ix] - p[0]) ** 2 + (f.zs[iz] - p[1]) ** 2
        k = int(np.argmin(d2))
        node = np.array([f.xs[ix[k]], f.zs[iz[k]]])
        best = node
        for candidate in (self._pushed_out(p, keep), self._first_free_on(p, node, keep)):
            if (candidate is not None
                    and np.linalg.norm(candidate - p) < np.linalg.norm(best - p)
                    and (label is None or self.component(candidate)[()] == label)):
                best = candidate
        return best

    def _pushed_out(self, p: np.ndarray, keep: float) -> np.ndarray | None:
        """``p`` moved along the distance's gradient until it keeps ``keep``: the exact
        nearest such point when one obstacle is involved; None if that fails."""
        q = p.copy()
        eps = 1e-5
        steps = np.array([[eps, 0.0], [-eps, 0.0], [0.0, eps], [0.0, -eps]])
        for _ in range(6):
            d = float(self.clearance(q))
            if d >= keep:
                return q
            s = self.clearance(q + steps)
            g = np.array([s[0] - s[1], s[2] - s[3]]) / (2 * eps)
            norm = float(np.linalg.norm(g))
            if norm < 0.5:  # on a ridge of the distance (the middle of an obstacle)
                return None
            q = q + (keep - d + 1e-9) * g / norm
        return None

    def _first_free_on(self, p: np.ndarray, node: np.ndarray, keep: float) -> np.ndarray | None:
        """The point nearest ``p`` on the segment to ``node`` (a free node) from which the
        rest of the segment keeps ``keep``: free and joined to ``node``."""
        length = float(np.linalg.norm(node - p))
        n = max(2, math.ceil(length / self.field.cell * _SEGMENT_SAMPLES_PER_CELL) + 1)
        t = np.linspace(0.0, 1.0, n)
        ok = self.clearance(p + t[:, None] * (node - p)) >= keep
        if ok.all():
            return p
        last_bad = int(np.flatnonzero(~ok)[-1])
        if last_bad == n - 1:
            return None
        lo, hi = t[last_bad], t[last_bad + 1]
        for _ in range(30):
            mid = (lo + hi) / 2
            if self.clearance(p + mid * (node - p)) >= keep:
                hi = mid
            else:
                lo = mid
        return p + hi * (node - p)

    # ------------------------------------------------------------------ walking distance
    def path_distance(self, target: np.ndarray | tuple[float, float]) -> PathDistance:
        """Lower bounds on the free walking distance to ``target``, for every floor point.

        One Dijkstra over :attr:`grid` (about 10 ms for a 12 x 12 m room); then a look-up
        per point. See :class:`~motiongraph.scene.pathdistance.PathDistance`.
        """
        return PathDistance(self.grid, np.asarray(target, dtype=np.float64))
