"""A room's obstacles as triangles for the renderer, in pure numpy (no GL).

Walls and boxes become lit boxes of their height, circles cylinders, and the bounds a wall all
around whose faces look only inwards (from a camera outside the room the near wall is not in
the way; its top still shows where it stands). Every obstacle also gets a soft contact shadow
on the floor around its footprint, as the character gets a soft blob under it: a band whose
darkness fades from its foot to nothing ``shadow_margin`` away (rounded at outer corners).

The result is built once per room (:func:`room_drawing`) and uploaded to static buffers by
:meth:`game.render.renderer.Renderer.set_room`: drawing it costs one draw call for the solids
and one for their shadows each frame, with no Python per vertex.

Solid vertices hold :data:`SOLID_STRIDE` floats: position xyz (metres), unit normal xyz,
linear colour rgb (sRGB squared, as ``shaders/lit.frag`` and ``shaders/solid.frag`` expect).
Front faces wind counter-clockwise seen from outside (the renderer culls back faces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from game.render import meshes
from motiongraph.scene.room import Circle, Room, Wall

#: Floats per solid vertex: x, y, z, nx, ny, nz, r, g, b.
SOLID_STRIDE = 9

_Rgb = tuple[float, float, float]


@dataclass(frozen=True)
class RoomLook:
    """How a room is drawn, built once. Colours are sRGB triples in [0, 1].

    Attributes
    ----------
    wall, box, circle : (3,) float
        Colours of walls (and the bounds' walls), boxes and circles.
    bounds_thickness : float
        Thickness of the wall drawn outside the bounds, metres.
    bounds_height : float
        Its height, metres.
    circle_segments : int
        Sides of a cylinder.
    shadow_margin : float
        How far a contact shadow reaches beyond a footprint, metres.
    shadow_alpha : float
        Its darkness at the foot of the obstacle, in [0, 1].
    """

    wall: _Rgb = (0.86, 0.84, 0.80)
    box: _Rgb = (0.62, 0.46, 0.33)
    circle: _Rgb = (0.50, 0.56, 0.64)
    bounds_thickness: float = 0.2
    bounds_height: float = 2.5
    circle_segments: int = 40
    shadow_margin: float = 0.45
    shadow_alpha: float = 0.42


@dataclass(frozen=True)
class RoomDrawing:
    """A room ready for upload.

    Attributes
    ----------
    solids : (V, SOLID_STRIDE) float32
        Triangle list of the obstacles and the bounds' walls.
    shadows : (W, DECAL_STRIDE) float32
        Triangle list of floor decals (:data:`game.render.meshes.DECAL_STRIDE` floats a
        vertex, plain alpha-blended black).
    """

    solids: np.ndarray
    shadows: np.ndarray


def room_drawing(room: Room, look: RoomLook | None = None) -> RoomDrawing:
    """Triangles of a room's obstacles, its bounds' walls and their floor shadows.

    Parameters
    ----------
    room : Room
    look : RoomLook, optional

    Returns
    -------
    RoomDrawing
    """
    lk = look if look is not None else RoomLook()
    solids, shadows = [], []
    for ob in room.obstacles:
        if isinstance(ob, Circle):
            a = np.linspace(0.0, 2.0 * np.pi, lk.circle_segments, endpoint=False)
            ring = np.stack([ob.centre[0] + ob.radius * np.cos(a),
                             ob.centre[1] + ob.radius * np.sin(a)], axis=1)
            solids.append(prism(ring, ob.height, lk.circle, smooth=True))
        else:
            ring = np.asarray(ob.corners(), dtype=np.float64)
            colour = lk.wall if isinstance(ob, Wall) else lk.box
            solids.append(prism(ring, ob.height, colour))
        shadows.append(contact_shadow(ring, lk.shadow_margin, lk.shadow_alpha))
    solids.append(bounds_walls(room.bounds, lk.bounds_thickness, lk.bounds_height, lk.wall))
    xmin, zmin, xmax, zmax = room.bounds
    inside = np.array([[xmin, zmin], [xmin, zmax], [xmax, zmax], [xmax, zmin]])  # clockwise
    shadows.append(contact_shadow(inside, lk.shadow_margin, lk.shadow_alpha))
    return RoomDrawing(np.ascontiguousarray(np.concatenate(solids), dtype=np.float32),
                       np.ascontiguousarray(np.concatenate(shadows), dtype=np.float32))


def _vertices(tris: np.ndarray, normals: np.ndarray, colour: _Rgb) -> np.ndarray:
    """(T, 3, 3) triangles and (T, 3, 3) normals to (3T, SOLID_STRIDE) rows, each triangle
    wound counter-clockwise about its normal."""
    face = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    flip = np.einsum("tk,tk->t", face, normals.mean(axis=1)) < 0.0
    tris[flip] = tris[flip][:, ::-1]
    normals[flip] = normals[flip][:, ::-1]
    out = np.empty((tris.shape[0], 3, SOLID_STRIDE))
    out[..., 0:3] = tris
    out[..., 3:6] = normals
    out[..., 6:9] = np.asarray(colour, dtype=np.float64) ** 2  # sRGB -> linear, gamma 2
    return out.reshape(-1, SOLID_STRIDE)


def prism(ring: np.ndarray, height: float, colour: _Rgb, smooth: bool = False) -> np.ndarray:
    """A footprint raised to ``height``: its sides and its top (no bottom: it stands on the
    floor).

    Parameters
    ----------
    ring : (K, 2) float
        Convex footprint (x, z), metres, counter-clockwise in (x, z).
    height : float
        Metres.
    colour : (3,) float
        sRGB.
    smooth : bool
        Normals per vertex pointing away from the centre (a cylinder) instead of per face.

    Returns
    -------
    (6 K + 3 (K - 2), SOLID_STRIDE) float64
    """
    k = ring.shape[0]
    a, b = ring, np.roll(ring, -1, axis=0)
    lo = lambda p: np.stack([p[:, 0], np.zeros(k), p[:, 1]], axis=1)  # noqa: E731
    hi = lambda p: np.stack([p[:, 0], np.full(k, height), p[:, 1]], axis=1)  # noqa: E731
    a0, b0, a1, b1 = lo(a), lo(b), hi(a), hi(b)
    if smooth:
        centre = ring.mean(axis=0)
        radial = ring - centre
        radial /= np.linalg.norm(radial, axis=1, keepdims=True)
        na = np.stack([radial[:, 0], np.zeros(k), radial[:, 1]], axis=1)
        nb = np.roll(na, -1, axis=0)
    else:
        edge = b - a
        out = np.stack([edge[:, 1], np.zeros(k), -edge[:, 0]], axis=1)  # outward (ccw ring)
        na = nb = out / np.linalg.norm(out, axis=1, keepdims=True)
    sides = np.concatenate([np.stack([a0, b0, b1], axis=1), np.stack([a0, b1, a1], axis=1)])
    side_n = np.concatenate([np.stack([na, nb, nb], axis=1), np.stack([na, nb, na], axis=1)])
    i = np.arange(1, k - 1)
    top = np.stack([hi(a)[np.zeros(k - 2, dtype=int)], hi(a)[i], hi(a)[i + 1]], axis=1)
    top_n = np.broadcast_to(np.array([0.0, 1.0, 0.0]), top.shape).copy()
    return np.concatenate([_vertices(sides, side_n, colour), _vertices(top, top_n, colour)])


def bounds_walls(bounds: tuple[float, float, float, float], thickness: float, height: float,
                 colour: _Rgb) -> np.ndarray:
    """The wall around the bounds: its inner faces and its top, standing outside them.

    Returns
    -------
    (V, SOLID_STRIDE) float64
    """
    xmin, zmin, xmax, zmax = bounds
    t, h = thickness, height
    parts = []
    # inner faces: (from, to, normal into the room)
    for (x0, z0), (x1, z1), n in (((xmin, zmin), (xmax, zmin), (0.0, 1.0)),
                                  ((xmax, zmin), (xmax, zmax), (-1.0, 0.0)),
                                  ((xmax, zmax), (xmin, zmax), (0.0, -1.0)),
                                  ((xmin, zmax), (xmin, zmin), (1.0, 0.0))):
        p00, p10 = np.array([x0, 0.0, z0]), np.array([x1, 0.0, z1])
        p01, p11 = np.array([x0, h, z0]), np.array([x1, h, z1])
        tris = np.array([[p00, p10, p11], [p00, p11, p01]])
        normal = np.broadcast_to(np.array([n[0], 0.0, n[1]]), tris.shape).copy()
        parts.append(_vertices(tris, normal, colour))
    # tops: the south and north strips run across the corners
    for x0, z0, x1, z1 in ((xmin - t, zmin - t, xmax + t, zmin),
                           (xmin - t, zmax, xmax + t, zmax + t),
                           (xmin - t, zmin, xmin, zmax), (xmax, zmin, xmax + t, zmax)):
        q = np.array([[x0, h, z0], [x1, h, z0], [x1, h, z1], [x0, h, z1]])
        tris = np.array([[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        normal = np.broadcast_to(np.array([0.0, 1.0, 0.0]), tris.shape).copy()
        parts.append(_vertices(tris, normal, colour))
    return np.concatenate(parts)


def contact_shadow(ring: np.ndarray, margin: float, alpha: float, arc_steps: int = 4,
                   height: float = 0.0015) -> np.ndarray:
    """A soft shadow band on the floor along a closed footprint, outside it.

    The band starts at the footprint's edge with ``alpha`` and fades to 0 at ``margin``
    (through 35 % at 40 % of the way, a softer fall than a straight line). "Outside" is to
    the right of the ring's direction: a counter-clockwise ring (in (x, z)) shades around an
    obstacle, a clockwise one inside a room's bounds. Convex corners are rounded with
    ``arc_steps`` steps; concave ones are mitred.

    Parameters
    ----------
    ring : (K, 2) float
        Closed footprint (x, z), metres.
    margin : float
        Width of the band, metres.
    alpha : float
        Darkness at the foot, in [0, 1].
    arc_steps : int
        Steps round a convex corner.
    height : float
        Lift above the floor, metres (under the character's decals).

    Returns
    -------
    (V, DECAL_STRIDE) float32
        Plain alpha-blended black triangles (``MODE_PLAIN``).
    """
    ring = np.asarray(ring, dtype=np.float64)
    k = ring.shape[0]
    edge = np.roll(ring, -1, axis=0) - ring
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    feet, dirs = [], []
    for i in range(k):
        n_in, n_out = normal[i - 1], normal[i]
        a0 = math.atan2(n_in[1], n_in[0])
        turn = math.atan2(n_in[0] * n_out[1] - n_in[1] * n_out[0], float(n_in @ n_out))
        if turn > 1e-6:  # convex corner: round it
            angles = a0 + turn * np.linspace(0.0, 1.0, arc_steps + 1)
            d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        elif turn < -1e-6:  # concave: one mitred direction
            mid = n_in + n_out
            d = (mid / (1.0 + float(n_in @ n_out)))[None]
        else:
            d = n_in[None]
        feet.append(np.repeat(ring[i][None], d.shape[0], axis=0))
        dirs.append(d)
    foot = np.concatenate(feet)
    d = np.concatenate(dirs)
    steps = np.array([0.0, 0.4, 1.0])
    alphas = alpha * np.array([1.0, 0.35, 0.0])
    rows = foot[:, None, :] + margin * steps[None, :, None] * d[:, None, :]  # (M, 3, 2)
    m = rows.shape[0]
    verts = np.zeros((m, 3, meshes.DECAL_STRIDE))
    verts[..., 0] = rows[..., 0]
    verts[..., 1] = height
    verts[..., 2] = rows[..., 1]
    verts[..., 6] = alphas[None, :]
    verts[..., 9] = meshes.MODE_PLAIN
    flat = verts.reshape(-1, meshes.DECAL_STRIDE)
    j = np.arange(m)
    nxt = (j + 1) % m
    quads = []
    for s in range(2):  # two rings of quads: foot to middle, middle to the outer edge
        a, b = 3 * j + s, 3 * j + s + 1
        c, e = 3 * nxt + s, 3 * nxt + s + 1
        quads.append(np.stack([a, c, e, a, e, b], axis=1))
    order = np.concatenate(quads).ravel()
    return flat[order].astype(np.float32)
