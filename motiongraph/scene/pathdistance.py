"""A lower bound on the obstacle-free walking distance to a target, for A*'s heuristic.

One Dijkstra from the target over a grid of the floor (:class:`GridGraph`, 10 cm cells, 16
neighbours) gives the grid path length to every cell; :class:`PathDistance` turns it into a
bound that never exceeds the length of the shortest path whose every point keeps ``radius``
from all obstacle surfaces (the body's path), looked up in O(1) per point. Plain
straight-line distance is also a lower bound but blind behind a wall; this one goes round.

Why it stays below the true length
----------------------------------
- The grid is optimistic: a cell counts as free when its centre keeps ``radius - 0.75 hc``
  from every surface (``hc`` the cell edge). A point the body can stand on is within half a
  cell diagonal (0.71 hc) of its cell's centre, and distances to surfaces change no faster
  than the point moves, so that cell is free: the grid's free space contains the body's, paths
  on it can only be shorter (they may cut corners by 0.75 hc), and as a point walks along a
  true path its cell steps to a neighbour each time, so everything the body can reach is
  connected on the grid (a cell not reached is truly unreachable: the bound is then infinite,
  which is exact).
- Grid paths move in 16 directions, so a straight line between directions costs up to
  ``KAPPA = 1 / cos(atan(1/2) / 2)`` (2.7 %) more than its length; the grid length is divided
  by it.
- The query point and the target each lie within half a cell diagonal of their cell centres;
  a cell diagonal (``sqrt(2) hc``) is taken off.
- The bound is never less than the straight-line distance, itself a lower bound.

Tests check the bound against exact shortest paths (a wall with a doorway by hand, a U trap,
visibility graphs of grown obstacles at random points), where it stays below them and within
a few percent of them a few metres away.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from motiongraph.scene.field import DistanceField

#: Grid moves, one of each opposite pair: 4 straight, 4 diagonal ... (di, dj) in cells.
MOVES = ((0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1))
#: Largest ratio of a 16-direction grid path to the straight line it follows (moves 26.6°
#: apart; the worst direction is half-way between two of them).
KAPPA = 1.0 / math.cos(math.atan2(1.0, 2.0) / 2.0)
#: Default cell edge of the heuristic grid, metres.
CELL_M = 0.1
#: A cell is free when its centre keeps ``radius - OPTIMISM * cell`` from every surface; at
#: least half a cell diagonal (0.707), so every point the body can stand on is in a free cell.
OPTIMISM = 0.75


class GridGraph:
    """The optimistic free cells of a room for one body radius, and their 16-neighbour edges.

    Parameters
    ----------
    field : DistanceField
        The room's distance field sampled at this grid's cell centres (its nodes).
    radius : float
        Body radius, metres (>= 0).

    Attributes
    ----------
    free : (NZ, NX) bool
        Cells whose centre keeps ``radius - OPTIMISM * cell`` from every surface.
    index : (NZ, NX) int
        Graph node of each free cell, -1 elsewhere.
    graph : csr_matrix
        Symmetric edge lengths between free cells, metres. A straight or diagonal move joins
        two free cells; a knight's move (1, 2) also needs the two cells its segment crosses.
    """

    def __init__(self, field: DistanceField, radius: float) -> None:
        self.field = field
        self.radius = float(radius)
        self.cell = field.cell
        self.free = field.values >= radius - OPTIMISM * field.cell
        self.index = np.full(self.free.shape, -1, dtype=np.int64)
        self.index[self.free] = np.arange(int(self.free.sum()))
        rows, cols, lengths = [], [], []
        for di, dj in MOVES:
            ok = self._shifted(di, dj)
            # a knight's move (2, 1) crosses cells (1, 0) and (1, 1); (1, 2) crosses (0, 1)
            # and (1, 1): both must be free too
            if abs(di) == 2:
                ok &= self._shifted(1, 0) & self._shifted(1, dj)
            elif abs(dj) == 2:
                sj = int(np.sign(dj))
                ok &= self._shifted(0, sj) & self._shifted(di, sj)
            iz, ix = np.nonzero(ok)
            a = self.index[iz, ix]
            b = self.index[iz + di, ix + dj]
            rows.append(np.concatenate([a, b]))
            cols.append(np.concatenate([b, a]))
            lengths.append(np.full(2 * a.size, math.hypot(di, dj) * self.cell))
        n = int(self.free.sum())
        self.graph = csr_matrix((np.concatenate(lengths), (np.concatenate(rows),
                                                           np.concatenate(cols))), shape=(n, n))

    def _shifted(self, di: int, dj: int) -> np.ndarray:
        """(NZ, NX) bool: cells [i, j] and [i + di, j + dj] are both free (False where the
        second falls off the grid)."""
        nz, nx = self.free.shape
        out = np.zeros_like(self.free)
        i0, i1 = max(0, -di), min(nz, nz - di)
        j0, j1 = max(0, -dj), min(nx, nx - dj)
        if i0 < i1 and j0 < j1:
            out[i0:i1, j0:j1] = (self.free[i0:i1, j0:j1]
                                 & self.free[i0 + di:i1 + di, j0 + dj:j1 + dj])
        return out

    def nearest_free_cell(self, point: np.ndarray) -> tuple[int, int]:
        """The free cell whose centre is nearest ``point`` (2,), as (iz, ix).

        Raises
        ------
        ValueError
            The grid has no free cell (a room with no room for the body).
        """
        iz, ix = np.nonzero(self.free)
        if iz.size == 0:
            raise ValueError("no floor keeps the body radius from the obstacles")
        f = self.field
        d2 = (f.xs[ix] - point[0]) ** 2 + (f.zs[iz] - point[1]) ** 2
        k = int(np.argmin(d2))
        return int(iz[k]), int(ix[k])


class PathDistance:
    """Lower bounds on the free walking distance from any floor point to one target.

    Parameters
    ----------
    grid : GridGraph
    target : (2,) float
        Floor point (x, z), metres. A target off the grid's free cells is measured from the
        nearest free cell (its distance is then still a lower bound to that cell, and the
        straight-line term keeps it honest near the target).

    Attributes
    ----------
    target : (2,) float64
    source : (int, int)
        The grid cell the search started from.
    grid_length : (NZ, NX) float64
        Grid path length from ``source`` to every cell, metres: inf where unreachable or not
        free.

    Examples
    --------
    >>> h = floor_map.path_distance((3.0, 4.0))     # doctest: +SKIP
    >>> h(np.array([[0.0, 0.0], [3.0, 3.0]]))       # metres, never above the true walk
    """

    def __init__(self, grid: GridGraph, target: tuple[float, float] | np.ndarray) -> None:
        self.grid = grid
        self.target = np.asarray(target, dtype=np.float64).reshape(2)
        iz, ix, inside = grid.field.cell_of(self.target[None])
        if inside[0] and grid.free[iz[0], ix[0]]:
            self.source = (int(iz[0]), int(ix[0]))
        else:
            self.source = grid.nearest_free_cell(self.target)
        lengths = dijkstra(grid.graph, directed=True, indices=grid.index[self.source])
        self.grid_length = np.full(grid.free.shape, np.inf)
        self.grid_length[grid.free] = lengths
        # off the source cell's centre by up to half a diagonal at either end
        self._slack = math.hypot(*(self.target - self._centre(self.source))) \
            + math.sqrt(0.5) * grid.cell

    def _centre(self, cell: tuple[int, int]) -> np.ndarray:
        f = self.grid.field
        return np.array([f.xs[cell[1]], f.zs[cell[0]]])

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """The lower bound at floor points.

        Parameters
        ----------
        points : (..., 2) float
            Floor points (x, z), metres.

        Returns
        -------
        (...) float64, metres: at most the length of the shortest path that keeps the body
        radius from every obstacle (inf when the point's cell cannot reach the target's), and
        at least the straight-line distance. Points on no free cell (inside an obstacle grown
        by the radius, or off the grid) get the straight-line distance.
        """
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        straight = np.hypot(flat[:, 0] - self.target[0], flat[:, 1] - self.target[1])
        iz, ix, inside = self.grid.field.cell_of(flat)
        free = inside & self.grid.free[iz, ix]
        bound = self.grid_length[iz, ix] / KAPPA - self._slack - math.sqrt(0.5) * self.grid.cell
        out = np.where(free, np.maximum(straight, bound), straight)
        return out.reshape(pts.shape[:-1])

    def reachable(self, points: np.ndarray) -> np.ndarray:
        """Whether each point's grid cell is connected to the target's (a superset of the
        points the body can walk from: False means truly unreachable).

        Returns
        -------
        (...) bool
        """
        pts = np.asarray(points, dtype=np.float64)
        iz, ix, inside = self.grid.field.cell_of(pts.reshape(-1, 2))
        ok = inside & np.isfinite(self.grid_length[iz, ix])
        return ok.reshape(pts.shape[:-1])
