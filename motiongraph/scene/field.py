"""A grid signed-distance field of a room, looked up bilinearly.

The exact signed distance (:mod:`motiongraph.scene.shapes`) is evaluated once at every node of
a regular grid over the floor (5 cm by default) and a margin around it; a look-up then costs a
bilinear interpolation of four stored values, whatever the number of obstacles. Signed
distances are 1-Lipschitz, so each stored value is within ``|p - node|`` of the exact value at
``p``, and the interpolated value within half a cell diagonal of it (0.035 m at 5 cm cells; it
is exact along flat walls, where the distance is linear). Points off the grid are evaluated
exactly.

Grid layout: node ``[iz, ix]`` sits at ``(x0 + ix * cell, z0 + iz * cell)``.
"""

from __future__ import annotations

import math

import numpy as np

from motiongraph.scene.shapes import Shapes, signed_distance, tile_distance

#: Default cell edge, metres.
CELL_M = 0.05
#: Default margin of grid around the bounds, metres.
MARGIN_M = 0.5


class DistanceField:
    """Signed distance to a room's obstacles, sampled on a grid.

    Parameters
    ----------
    shapes : Shapes
        The room, packed (:func:`motiongraph.scene.shapes.pack`).
    cell : float
        Cell edge, metres (> 0).
    margin : float
        Grid beyond the bounds on every side, metres (>= 0).

    Attributes
    ----------
    values : (NZ, NX) float64
        Exact signed distance at each node, metres.
    x0, z0 : float
        Position of node ``[0, 0]``, metres.
    cell : float
    """

    def __init__(self, shapes: Shapes, cell: float = CELL_M, margin: float = MARGIN_M) -> None:
        if not (cell > 0.0 and math.isfinite(cell)):
            raise ValueError(f"cell must be a positive number of metres, got {cell}")
        if not margin >= 0.0:
            raise ValueError(f"margin must be >= 0 metres, got {margin}")
        self.shapes = shapes
        self.cell = float(cell)
        xmin, zmin, xmax, zmax = (float(b) for b in shapes.bounds)
        self.x0, self.z0 = xmin - margin, zmin - margin
        nx = math.ceil((xmax + margin - self.x0) / cell - 1e-9) + 1
        nz = math.ceil((zmax + margin - self.z0) / cell - 1e-9) + 1
        self.xs = self.x0 + cell * np.arange(nx)
        self.zs = self.z0 + cell * np.arange(nz)
        self.values = tile_distance(shapes, self.xs, self.zs)

    @property
    def shape(self) -> tuple[int, int]:
        """(NZ, NX) nodes."""
        return self.values.shape  # type: ignore[return-value]

    def nodes(self) -> np.ndarray:
        """Floor position of every node.

        Returns
        -------
        (NZ, NX, 2) float64, metres
        """
        gx, gz = np.meshgrid(self.xs, self.zs)
        return np.stack([gx, gz], axis=-1)

    def cell_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest node of each point.

        Parameters
        ----------
        points : (P, 2) float

        Returns
        -------
        iz, ix : (P,) int
            Clipped into the grid.
        inside : (P,) bool
            Whether the point lies on the grid (within half a cell of its edge nodes).
        """
        fx = (points[:, 0] - self.x0) / self.cell
        fz = (points[:, 1] - self.z0) / self.cell
        nz, nx = self.values.shape
        ix, iz = np.rint(fx).astype(np.int64), np.rint(fz).astype(np.int64)
        inside = (ix >= 0) & (ix < nx) & (iz >= 0) & (iz < nz)
        return np.clip(iz, 0, nz - 1), np.clip(ix, 0, nx - 1), inside

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Signed distance at floor points, interpolated bilinearly on the grid.

        Parameters
        ----------
        points : (..., 2) float
            Floor points (x, z), metres.

        Returns
        -------
        (...) float64, metres: within half a cell diagonal of
        :func:`~motiongraph.scene.shapes.signed_distance` on the grid, exact off it.
        """
        pts = np.asarray(points, dtype=np.float64)
        flat = pts.reshape(-1, 2)
        nz, nx = self.values.shape
        fx = (flat[:, 0] - self.x0) / self.cell
        fz = (flat[:, 1] - self.z0) / self.cell
        on = (fx >= 0.0) & (fx <= nx - 1) & (fz >= 0.0) & (fz <= nz - 1)
        ix = np.clip(np.floor(fx).astype(np.int64), 0, nx - 2)
        iz = np.clip(np.floor(fz).astype(np.int64), 0, nz - 2)
        tx, tz = fx - ix, fz - iz
        v = self.values
        out = ((v[iz, ix] * (1 - tx) + v[iz, ix + 1] * tx) * (1 - tz)
               + (v[iz + 1, ix] * (1 - tx) + v[iz + 1, ix + 1] * tx) * tz)
        if not on.all():
            out[~on] = signed_distance(self.shapes, flat[~on])
        return out.reshape(pts.shape[:-1])
