"""Exact signed distances from floor points to a room's obstacles, vectorised.

A room is packed once into arrays (:func:`pack`): walls and boxes as rotated rectangles, the
circles, and the bounds. The distance of a floor point ``(x, z)`` to the nearest obstacle
surface is positive on the free floor, zero on a surface and negative inside an obstacle
(:func:`signed_distance`); the walls of the bounds count as an obstacle that fills everything
outside them.

Each shape's own signed distance is exact (a rectangle's is Inigo Quilez's box formula in the
rectangle's frame, a circle's is the distance to its centre minus its radius). Their minimum is
the exact distance to the nearest surface anywhere outside the obstacles, which is all that
clearance and collision need. Inside overlapping obstacles it is the depth in the deepest one
alone, which can be less than the depth in their union.

Shapes: P points, R rectangles, C circles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motiongraph.scene.room import Box, Circle, Room, Wall

#: Points handled per block, so (P, R) temporaries stay small however many points.
BLOCK = 16384


@dataclass(frozen=True)
class Shapes:
    """A room's obstacles as arrays.

    Attributes
    ----------
    bounds : (4,) float64
        ``xmin, zmin, xmax, zmax``, metres.
    rect_centre, rect_half : (R, 2) float64
        Centre and half extents (along ``rect_u``, along ``rect_v``), metres.
    rect_u, rect_v : (R, 2) float64
        Unit axes of each rectangle on the floor (a wall's ``u`` runs along it).
    circle_centre : (C, 2) float64
    circle_radius : (C,) float64
    rect_owner, circle_owner : (R,), (C,) int
        Index of each shape's obstacle in ``Room.obstacles``.
    """

    bounds: np.ndarray
    rect_centre: np.ndarray
    rect_half: np.ndarray
    rect_u: np.ndarray
    rect_v: np.ndarray
    circle_centre: np.ndarray
    circle_radius: np.ndarray
    rect_owner: np.ndarray
    circle_owner: np.ndarray

    def subset(self, rects: np.ndarray, circles: np.ndarray) -> Shapes:
        """The same bounds with only the rectangles and circles indexed."""
        return Shapes(self.bounds, self.rect_centre[rects], self.rect_half[rects],
                      self.rect_u[rects], self.rect_v[rects], self.circle_centre[circles],
                      self.circle_radius[circles], self.rect_owner[rects],
                      self.circle_owner[circles])


def pack(room: Room) -> Shapes:
    """Pack a room's obstacles into :class:`Shapes`."""
    centre, half, u, v, r_owner = [], [], [], [], []
    c_centre, c_radius, c_owner = [], [], []
    for i, ob in enumerate(room.obstacles):
        if isinstance(ob, Wall):
            (x1, z1), (x2, z2) = ob.start, ob.end
            ux, uz = (x2 - x1) / ob.length, (z2 - z1) / ob.length
            centre.append(((x1 + x2) / 2, (z1 + z2) / 2))
            half.append((ob.length / 2, ob.thickness / 2))
            u.append((ux, uz))
            v.append((-uz, ux))
            r_owner.append(i)
        elif isinstance(ob, Box):
            axis_u, axis_v = ob.axes()
            centre.append(ob.centre)
            half.append((ob.width / 2, ob.depth / 2))
            u.append(axis_u)
            v.append(axis_v)
            r_owner.append(i)
        elif isinstance(ob, Circle):
            c_centre.append(ob.centre)
            c_radius.append(ob.radius)
            c_owner.append(i)

    def arr(rows: list, width: int) -> np.ndarray:
        return np.asarray(rows, dtype=np.float64).reshape(-1, width)

    return Shapes(np.asarray(room.bounds, dtype=np.float64), arr(centre, 2), arr(half, 2),
                  arr(u, 2), arr(v, 2), arr(c_centre, 2),
                  np.asarray(c_radius, dtype=np.float64), np.asarray(r_owner, dtype=np.int64),
                  np.asarray(c_owner, dtype=np.int64))


def rect_distance(points: np.ndarray, centre: np.ndarray, half: np.ndarray, u: np.ndarray,
                  v: np.ndarray) -> np.ndarray:
    """Signed distance of each point to each rotated rectangle.

    Parameters
    ----------
    points : (P, 2) float
    centre, half, u, v : (R, 2) float
        See :class:`Shapes`.

    Returns
    -------
    (P, R) float64, metres (negative inside)

    Examples
    --------
    A 2 x 1 m rectangle at the origin: 1 m right of its right side, and 0.25 m deep inside.

    >>> c, h = np.zeros((1, 2)), np.array([[1.0, 0.5]])
    >>> ax, az = np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])
    >>> rect_distance(np.array([[2.0, 0.0], [0.0, 0.25]]), c, h, ax, az).ravel()
    array([ 1.  , -0.25])
    """
    d = points[:, None, :] - centre[None, :, :]
    qx = np.abs(np.einsum("prk,rk->pr", d, u)) - half[None, :, 0]
    qz = np.abs(np.einsum("prk,rk->pr", d, v)) - half[None, :, 1]
    outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qz, 0.0))
    inside = np.minimum(np.maximum(qx, qz), 0.0)
    return outside + inside


def circle_distance(points: np.ndarray, centre: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Signed distance of each point to each circle.

    Parameters
    ----------
    points : (P, 2) float
    centre : (C, 2) float
    radius : (C,) float

    Returns
    -------
    (P, C) float64, metres (negative inside)
    """
    d = points[:, None, :] - centre[None, :, :]
    return np.hypot(d[..., 0], d[..., 1]) - radius[None, :]


def bounds_distance(points: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """Signed distance of each point to the walls of the bounds (everything outside them).

    Parameters
    ----------
    points : (P, 2) float
    bounds : (4,) float
        ``xmin, zmin, xmax, zmax``.

    Returns
    -------
    (P,) float64, metres: the distance to the nearest side inside the bounds, minus the
    distance to the bounds outside them.
    """
    lo, hi = bounds[:2], bounds[2:]
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    q = np.abs(points - centre) - half
    outside = np.hypot(np.maximum(q[:, 0], 0.0), np.maximum(q[:, 1], 0.0))
    inside = np.minimum(np.maximum(q[:, 0], q[:, 1]), 0.0)
    return -(outside + inside)


def signed_distance(shapes: Shapes, points: np.ndarray) -> np.ndarray:
    """Signed distance from floor points to the nearest obstacle surface, walls of the
    bounds included (see the module docstring).

    Parameters
    ----------
    shapes : Shapes
    points : (..., 2) float
        Floor points (x, z), metres.

    Returns
    -------
    (...) float64, metres: > 0 on the free floor, < 0 inside an obstacle.
    """
    pts = np.asarray(points, dtype=np.float64)
    flat = pts.reshape(-1, 2)
    out = np.empty(flat.shape[0])
    for s in range(0, flat.shape[0], BLOCK):
        out[s:s + BLOCK] = _block_distance(shapes, flat[s:s + BLOCK])
    return out.reshape(pts.shape[:-1])


def _block_distance(shapes: Shapes, p: np.ndarray) -> np.ndarray:
    d = bounds_distance(p, shapes.bounds)
    if shapes.rect_centre.shape[0]:
        d = np.minimum(d, rect_distance(p, shapes.rect_centre, shapes.rect_half, shapes.rect_u,
                                        shapes.rect_v).min(axis=1))
    if shapes.circle_centre.shape[0]:
        d = np.minimum(d, circle_distance(p, shapes.circle_centre,
                                          shapes.circle_radius).min(axis=1))
    return d


def nearest_obstacle(shapes: Shapes, points: np.ndarray) -> np.ndarray:
    """Which obstacle each point is nearest to.

    Parameters
    ----------
    shapes : Shapes
    points : (P, 2) float

    Returns
    -------
    (P,) int
        Index in ``Room.obstacles``, or -1 where the walls of the bounds are nearest.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    cols = [bounds_distance(p, shapes.bounds)[:, None]]
    owners = [np.array([-1])]
    if shapes.rect_centre.shape[0]:
        cols.append(rect_distance(p, shapes.rect_centre, shapes.rect_half, shapes.rect_u,
                                  shapes.rect_v))
        owners.append(shapes.rect_owner)
    if shapes.circle_centre.shape[0]:
        cols.append(circle_distance(p, shapes.circle_centre, shapes.circle_radius))
        owners.append(shapes.circle_owner)
    return np.concatenate(owners)[np.argmin(np.concatenate(cols, axis=1), axis=1)]


def tile_distance(shapes: Shapes, xs: np.ndarray, zs: np.ndarray) -> np.ndarray:
    """Exact signed distance on the grid ``xs`` x ``zs``, with each block of nodes tested
    only against the obstacles that can be nearest there.

    A block's centre ``c`` is tested against every shape. Within ``rho`` (the block's half
    diagonal) of ``c`` every shape's distance moves by at most ``rho`` (signed distances are
    1-Lipschitz), so a shape whose distance at ``c`` exceeds the nearest one's by more than
    ``2 rho`` cannot be the nearest anywhere in the block: the result is exact, and the work
    grows with the nodes times the few shapes near each, not times all of them.

    Parameters
    ----------
    shapes : Shapes
    xs : (NX,) float
    zs : (NZ,) float

    Returns
    -------
    (NZ, NX) float64, metres
    """
    out = np.empty((zs.size, xs.size))
    tile = 32
    for i0 in range(0, zs.size, tile):
        for j0 in range(0, xs.size, tile):
            tz, tx = zs[i0:i0 + tile], xs[j0:j0 + tile]
            c = np.array([[(tx[0] + tx[-1]) / 2, (tz[0] + tz[-1]) / 2]])
            rho = math.hypot(tx[-1] - tx[0], tz[-1] - tz[0]) / 2
            near = _near_shapes(shapes, c, 2.0 * rho + 1e-9)
            gx, gz = np.meshgrid(tx, tz)
            pts = np.stack([gx.ravel(), gz.ravel()], axis=1)
            out[i0:i0 + tile, j0:j0 + tile] = _block_distance(near, pts).reshape(gz.shape)
    return out


def _near_shapes(shapes: Shapes, centre: np.ndarray, slack: float) -> Shapes:
    """The shapes whose distance at ``centre`` (1, 2) is within ``slack`` of the nearest."""
    rd = (rect_distance(centre, shapes.rect_centre, shapes.rect_half, shapes.rect_u,
                        shapes.rect_v)[0] if shapes.rect_centre.shape[0] else np.zeros(0))
    cd = (circle_distance(centre, shapes.circle_centre, shapes.circle_radius)[0]
          if shapes.circle_centre.shape[0] else np.zeros(0))
    best = float(np.min(np.concatenate([bounds_distance(centre, shapes.bounds), rd, cd])))
    return shapes.subset(np.flatnonzero(rd <= best + slack), np.flatnonzero(cd <= best + slack))
