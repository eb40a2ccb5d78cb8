"""A* 's walking-distance bound in a room: the room's shortest walking distance to a clicked
target (:class:`motiongraph.scene.pathdistance.PathDistance`, a Dijkstra over its 10 cm
grid) as flat tables the kernel reads with one look-up, the way round the walls with a wider
berth that seeking and A*'s quick passes head along, and grid paths along it
(``mgsynth --avoid``). The collision tests are :mod:`motiongraph.runtime.obstacles`.
"""

from __future__ import annotations

import math
from array import array

import numpy as np

from motiongraph.scene.floormap import FloorMap
from motiongraph.scene.pathdistance import KAPPA, MOVES, GridGraph, PathDistance

#: The way round the walls that seeking and A*'s quick passes head along keeps this much
#: more than the body radius from them where it can, metres (:func:`guide_grid`).
GUIDE_EXTRA_M = 0.25
#: How far along the shortest path round the walls A*'s turning term looks, metres: about
#: the radius of the bundled graph's walking turns (90 degrees in some 1.5 s at 1.3 m/s).
CARROT_M = 1.5


def guide_grid(floor: FloorMap, extra: float = GUIDE_EXTRA_M) -> GridGraph:
    """The heuristic grid of ``floor`` for a body ``extra`` metres wider (the way round the
    walls that :class:`WalkingBound` heads along), made once per map and kept on it."""
    cache = floor.__dict__.setdefault("_guide_grids", {})
    key = float(extra)
    if key not in cache:
        cache[key] = GridGraph(floor.grid.field, floor.radius + key)
    return cache[key]


def walking_bound(floor: FloorMap, target: np.ndarray | tuple[float, float]) -> WalkingBound:
    """A* 's room tables for one target: the walking-distance bound of ``floor`` and the
    way round its walls with a wider berth (:func:`guide_grid`); two Dijkstras over the
    10 cm grid."""
    t = np.asarray(target, dtype=np.float64)
    return WalkingBound(floor.path_distance(t), guide=PathDistance(guide_grid(floor), t))


class WalkingBound:
    """A room's lower bound on the walking distance to one target
    (:class:`motiongraph.scene.pathdistance.PathDistance`), as a flat table for A*.

    Parameters
    ----------
    distance : PathDistance
        ``FloorMap.path_distance(target)``.

    Attributes
    ----------
    target : (2,) float64
        Metres.
    x0, z0, inv_cell : float
        Cell centre [0, 0] (metres) and 1 / cell edge of the heuristic grid.
    nx, nz : int
    length : array of float, length NZ · NX
        Per cell, the bound at any point whose nearest cell centre it is, metres: inf where
        the target cannot be walked to, 0 on cells that are not free (the straight line
        applies there; the kernel takes the larger of the two).
    flow_x, flow_z : array of float, length NZ · NX
        Per cell, the point ``ahead_m`` metres along its shortest grid path to the target
        (the target when that is nearer; nan where there is no path): where to head to go
        round the walls. A*'s turning term (its quick passes) turns toward it; a point well
        ahead makes the quick passes take the wide arcs that a motion graph's slow turns
        need, rather than diving into the corner a wall's shortest path grazes.

    Parameters
    ----------
    distance : PathDistance
    ahead_m : float
        Metres (default :data:`CARROT_M`).
    guide : PathDistance, optional
        The same target on a grid of a larger radius (:func:`guide_grid`): the way round
        that keeps a wider berth from the walls, through the middle of doorways; where it
        has none (a gap only the body's own radius fits through), ``distance``'s way.
    """

    def __init__(self, distance: PathDistance, ahead_m: float = CARROT_M,
                 guide: PathDistance | None = None) -> None:
        g = distance.grid
        f = g.field
        self.distance = distance
        self.target = distance.target
        self.x0, self.z0 = float(f.x0), float(f.z0)
        self.inv_cell = 1.0 / f.cell
        self.nz, self.nx = f.shape
        bound = (distance.grid_length / KAPPA - distance._slack - math.sqrt(0.5) * g.cell)
        table = np.where(g.free, np.maximum(bound, 0.0), 0.0)
        self.length = array("d", table.ravel().tolist())
        cx, cz = _carrots(distance.grid_length, g.cell, f.xs, f.zs, distance.target, ahead_m)
        if guide is not None:  # the wider berth where it has a way, this one elsewhere
            gx, gz = _carrots(guide.grid_length, g.cell, f.xs, f.zs, distance.target,
                              ahead_m)
            take = np.isfinite(gx)
            cx, cz = np.where(take, gx, cx), np.where(take, gz, cz)
        self.flow_x = array("d", cx.ravel().tolist())
        self.flow_z = array("d", cz.ravel().tolist())

    def lookup(self) -> tuple[float, float, float, int, int, array, array, array]:
        """``(x0, z0, inv_cell, nx, nz, length, flow_x, flow_z)`` for the kernel's inlined
        :meth:`at`."""
        return (self.x0, self.z0, self.inv_cell, self.nx, self.nz, self.length, self.flow_x,
                self.flow_z)

    def at(self, x: float, z: float) -> float:
        """The bound at (x, z) from the table, metres (0 off the grid); the kernel takes the
        larger of this and the straight-line distance."""
        fx = (x - self.x0) * self.inv_cell + 0.5
        fz = (z - self.z0) * self.inv_cell + 0.5
        if 0.0 <= fx < self.nx and 0.0 <= fz < self.nz:
            return self.length[int(fz) * self.nx + int(fx)]
        return 0.0

    def carrot(self, x: float, z: float) -> tuple[float, float]:
        """Where to head from (x, z) to walk round the walls to the target: the point
        :data:`CARROT_M` along the shortest grid path (the target itself when nearer, or
        off the grid's free cells), metres."""
        fx = (x - self.x0) * self.inv_cell + 0.5
        fz = (z - self.z0) * self.inv_cell + 0.5
        if 0.0 <= fx < self.nx and 0.0 <= fz < self.nz:
            i = int(fz) * self.nx + int(fx)
            if self.flow_x[i] == self.flow_x[i]:
                return self.flow_x[i], self.flow_z[i]
        return float(self.target[0]), float(self.target[1])

    def reachable(self, x: float, z: float) -> bool:
        """Whether the target may be walked to from (x, z) (False: certainly not)."""
        return self.at(x, z) < math.inf



def _carrots(length: np.ndarray, cell: float, xs: np.ndarray, zs: np.ndarray,
             target: np.ndarray, ahead_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(NZ, NX) x and z of the point ``ahead_m`` along each cell's shortest grid path to the
    source of ``length`` (grid path lengths, metres; inf where unreachable): each cell's
    parent is its neighbour (of the 16 moves) on a shortest path, and parents are followed
    by pointer doubling. Cells on no path get nan; the source's cell and cells whose path
    is shorter than ``ahead_m`` get ``target``."""
    nz, nx = length.shape
    n = nz * nx
    flat = length.ravel()
    parent = _parents(length, cell)
    # hop ahead: after 2^k doublings a cell points 2^k parents on (the source is its own)
    hops = max(1, math.ceil(ahead_m / cell))
    ahead = np.arange(n)
    step = parent
    while hops:
        if hops & 1:
            ahead = step[ahead]
        step = step[step]
        hops >>= 1
    gx, gz = np.meshgrid(xs, zs)
    cx = gx.ravel()[ahead].copy()
    cz = gz.ravel()[ahead].copy()
    at_source = flat[ahead] <= cell * 1.5  # the path ends within the hop: head at the target
    cx[at_source], cz[at_source] = target[0], target[1]
    none = ~np.isfinite(flat)
    cx[none] = np.nan
    cz[none] = np.nan
    return cx.reshape(nz, nx), cz.reshape(nz, nx)


def _parents(length: np.ndarray, cell: float) -> np.ndarray:
    """(NZ · NX,) flat index of each cell's neighbour (of the 16 moves) on a shortest grid
    path to the source of ``length`` (grid path lengths, inf where unreachable); a cell with
    no nearer neighbour (the source, unreachable cells) is its own."""
    nz, nx = length.shape
    n = nz * nx
    flat = length.ravel()
    parent = np.arange(n)
    best = np.where(np.isfinite(flat), flat, np.inf)
    moves = [m for di, dj in MOVES for m in ((di, dj), (-di, -dj))]
    iz, ix = np.divmod(np.arange(n), nx)
    for di, dj in moves:
        jz, jx = iz + di, ix + dj
        ok = (jz >= 0) & (jz < nz) & (jx >= 0) & (jx < nx)
        nb = np.where(ok, jz * nx + jx, 0)
        cand = np.where(ok, flat[nb], np.inf) + math.hypot(di, dj) * cell
        take = ok & (cand <= best + 1e-9) & (flat[nb] < flat)
        best = np.where(take, cand, best)
        parent = np.where(take, nb, parent)
    return parent


def grid_path(distance: PathDistance, start: np.ndarray) -> np.ndarray | None:
    """The cell centres of a shortest grid path from ``start``'s nearest free cell to the
    target of ``distance`` (its source cell), in order; None when there is none.

    Parameters
    ----------
    distance : PathDistance
    start : (2,) float
        Floor point, metres.

    Returns
    -------
    (K, 2) float64 or None
    """
    grid = distance.grid
    f = grid.field
    iz, ix, inside = f.cell_of(np.asarray(start, dtype=np.float64).reshape(1, 2))
    if not (inside[0] and grid.free[iz[0], ix[0]]):
        iz0, ix0 = grid.nearest_free_cell(np.asarray(start, dtype=np.float64))
    else:
        iz0, ix0 = int(iz[0]), int(ix[0])
    length = distance.grid_length
    if not math.isfinite(length[iz0, ix0]):
        return None
    parent = _parents(length, grid.cell)
    nx = f.shape[1]
    i = iz0 * nx + ix0
    cells = [i]
    while parent[i] != i and len(cells) <= parent.size:
        i = int(parent[i])
        cells.append(i)
    c = np.array(cells)
    return np.stack([f.xs[c % nx], f.zs[c // nx]], axis=1)
