"""Unit meshes and per-frame floor geometry for the renderer, in pure numpy (no GL).

Everything here returns float32 arrays ready for a vertex buffer, so the renderer never loops
over vertices in Python. Units are metres; Y is up and the floor is y = 0 (see
:mod:`motiongraph.core.conventions`).

The capsule trick
-----------------
One unit mesh draws every bone *and* every joint. Each vertex stores its outward normal ``n``
(unit length) and an end flag ``e`` (0 for the hemisphere at the parent, 1 at the child). The
vertex shader places it at ``mix(p0, p1, e) + radius * R @ n`` where ``R`` turns +Z onto the bone
axis. Because a capsule's surface offset from its axis *is* its normal, the same number is both
position and normal, and the caps stay round whatever the bone length. With ``p0 == p1`` the
capsule degenerates into a sphere, which is how joints are drawn.
"""

from __future__ import annotations

import numpy as np

#: Floats per decal vertex: x, y, z, r, g, b, a, u, v, mode.
DECAL_STRIDE = 10

# How the decal fragment shader shapes the alpha of each vertex's primitive (the ``mode`` float).
#: Opaque or flat alpha, no shaping.
MODE_PLAIN = 0.0
#: Ribbon with antialiased side edges (v runs -1..1 across).
MODE_RIBBON = 1.0
#: Ribbon dashed along its arc length u (metres) plus soft edges.
MODE_DASHED = 2.0
#: Radial soft blob, (u, v) in [-1, 1] across a quad.
MODE_BLOB = 3.0
#: Ring with antialiased inner and outer edges (v runs 0..1 across).
MODE_RING = 4.0


def unit_capsule(segments: int = 20, cap_rings: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Build the unit capsule mesh described in the module docstring.

    Parameters
    ----------
    segments : int
        Vertices around the axis (>= 3).
    cap_rings : int
        Latitude bands in each hemisphere (>= 1).

    Returns
    -------
    vertices : (V, 4) float32
        ``(nx, ny, nz, end)``: the outward unit normal in the bone frame (axis +Z) and the end
        flag, 0 at the parent (z < 0 cap) and 1 at the child (z > 0 cap).
        ``V = 2 * (cap_rings + 1) * (segments + 1)``.
    indices : (I,) uint32
        Counter-clockwise triangles seen from outside.
    """
    if segments < 3 or cap_rings < 1:
        raise ValueError(f"unit_capsule needs segments >= 3 and cap_rings >= 1, "
                         f"got {segments} and {cap_rings}")
    # Latitudes from the parent pole (-pi/2) to the equator, then the equator again to the child
    # pole. The equator appears twice (end 0 and end 1): the band between them is the cylinder.
    lat_parent = np.linspace(-np.pi / 2, 0.0, cap_rings + 1)
    lat_child = np.linspace(0.0, np.pi / 2, cap_rings + 1)
    lat = np.concatenate([lat_parent, lat_child])
    end = np.concatenate([np.zeros(cap_rings + 1), np.ones(cap_rings + 1)])
    lon = np.linspace(0.0, 2.0 * np.pi, segments + 1)  # seam duplicated: simpler indexing
    clat, slat = np.cos(lat)[:, None], np.sin(lat)[:, None]
    normals = np.stack(
        [clat * np.cos(lon)[None, :], clat * np.sin(lon)[None, :],
         np.broadcast_to(slat, (lat.size, lon.size))],
        axis=-1,
    )
    ends = np.broadcast_to(end[:, None, None], (lat.size, lon.size, 1))
    vertices = np.concatenate([normals, ends], axis=-1).reshape(-1, 4)

    rows, cols = lat.size, lon.size
    r, c = np.meshgrid(np.arange(rows - 1), np.arange(cols - 1), indexing="ij")
    a = (r * cols + c).ravel()
    b = a + 1
    d = a + cols
    e = d + 1
    # Latitude grows towards +Z and longitude counter-clockwise about +Z, so (a, b, e) winds
    # counter-clockwise seen from outside.
    indices = np.stack([a, b, e, a, e, d], axis=-1).ravel()
    return vertices.astype(np.float32), indices.astype(np.uint32)


def screen_grid(columns: int = 8, rows: int = 24) -> np.ndarray:
    """A unit grid for the sky, as a triangle list of (s, t) in [0, 1]^2.

    The renderer maps s to the screen width and t from the top edge down to just below the
    horizon, and colours the vertices; the fragment shader only interpolates.

    Returns
    -------
    (6 * columns * rows, 2) float32
    """
    s = np.linspace(0.0, 1.0, columns + 1)
    t = np.linspace(0.0, 1.0, rows + 1)
    ss, tt = np.meshgrid(s, t, indexing="xy")
    pts = np.stack([ss, tt], axis=-1).reshape(-1, 2)
    i, j = np.meshgrid(np.arange(columns), np.arange(rows), indexing="xy")
    a = (j * (columns + 1) + i).ravel()
    b, c = a + 1, a + columns + 1
    d = c + 1
    return pts[np.stack([a, b, d, a, d, c], axis=-1).ravel()].astype(np.float32)


def drawable_bones(
    positions: np.ndarray, parents: np.ndarray, min_length: float = 1e-4
) -> np.ndarray:
    """Select the bones worth drawing.

    Parameters
    ----------
    positions : (J, 3) float
        World joint positions, metres.
    parents : (J,) int
        Parent index per joint, -1 for the root.
    min_length : float
        Bones shorter than this (metres) are skipped: their axis is undefined and the two
        joint spheres already cover them (mocap skeletons often put two joints at one place).

    Returns
    -------
    (B,) int
        Child joint index of each drawn bone; the bone runs from ``positions[parents[c]]``
        to ``positions[c]``.
    """
    child = np.flatnonzero(parents >= 0)
    length = np.linalg.norm(positions[child] - positions[parents[child]], axis=-1)
    return child[length >= min_length]


def _polyline_frame(points_xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit side vectors (P, 2) and cumulative arc length (P,) of a floor polyline."""
    seg = np.diff(points_xz, axis=0)
    seg_len = np.linalg.norm(seg, axis=-1)
    arc = np.concatenate([[0.0], np.cumsum(seg_len)])
    # Tangent at each vertex = mean of the adjacent segment directions; zero-length segments
    # (a standing character leaves repeated trail points) fall back to the neighbour's.
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = seg / seg_len[:, None]
    unit[~np.isfinite(unit).all(axis=-1)] = 0.0
    tangent = np.zeros_like(points_xz)
    tangent[:-1] += unit
    tangent[1:] += unit
    norm = np.linalg.norm(tangent, axis=-1)
    tangent = np.where(norm[:, None] > 1e-9, tangent / np.maximum(norm, 1e-9)[:, None],
                       np.array([0.0, 1.0]))
    side = np.stack([-tangent[:, 1], tangent[:, 0]], axis=-1)
    return side, arc


def ribbon(
    points: np.ndarray,
    width: float,
    colour: np.ndarray,
    alpha: np.ndarray | float,
    height: float = 0.003,
    dashed: bool = False,
) -> np.ndarray:
    """A flat ribbon on the floor along a polyline, as a triangle list.

    Parameters
    ----------
    points : (P, 3) float
        Polyline vertices in metres; their y is ignored (the ribbon lies at ``height``).
    width : float
        Ribbon width, metres.
    colour : (3,) float
        RGB in [0, 1].
    alpha : (P,) float or float
        Opacity per polyline vertex (for fading trails) or one value.
    height : float
        Lift above the floor, metres, so it does not z-fight with y = 0.
    dashed : bool
        Dash the ribbon (``MODE_DASHED``) instead of drawing it solid (``MODE_RIBBON``).

    Returns
    -------
    (6 * (P - 1), DECAL_STRIDE) float32
        Decal vertices (see :data:`DECAL_STRIDE`); ``u`` is the arc length in metres (the shader
        dashes with it) and ``v`` is -1 / +1 across the ribbon. Empty when P < 2.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"ribbon points must have shape (P, 3), got {pts.shape}")
    n = pts.shape[0]
    if n < 2:
        return np.zeros((0, DECAL_STRIDE), dtype=np.float32)
    xz = pts[:, [0, 2]]
    side, arc = _polyline_frame(xz)
    half = 0.5 * width * side
    left = xz + half
    right = xz - half
    a = np.broadcast_to(np.asarray(alpha, dtype=np.float64), (n,))
    verts = np.empty((n, 2, DECAL_STRIDE))
    verts[:, 0, 0], verts[:, 0, 2] = left[:, 0], left[:, 1]
    verts[:, 1, 0], verts[:, 1, 2] = right[:, 0], right[:, 1]
    verts[:, :, 1] = height
    verts[:, :, 3:6] = np.asarray(colour, dtype=np.float64)[:3]
    verts[:, :, 6] = a[:, None]
    verts[:, :, 7] = arc[:, None]
    verts[:, 0, 8], verts[:, 1, 8] = -1.0, 1.0
    verts[:, :, 9] = MODE_DASHED if dashed else MODE_RIBBON
    # Quad strip -> triangle list: (l_i, r_i, l_{i+1}) and (r_i, r_{i+1}, l_{i+1}).
    i = np.arange(n - 1)
    order = np.stack([2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 1, 2 * i + 3, 2 * i + 2], axis=-1)
    return verts.reshape(-1, DECAL_STRIDE)[order.ravel()].astype(np.float32)


def ring(
    centre_xz: tuple[float, float],
    inner: float,
    outer: float,
    colour: np.ndarray,
    alpha: float,
    segments: int = 64,
    height: float = 0.004,
) -> np.ndarray:
    """A flat annulus on the floor, as a triangle list.

    Parameters
    ----------
    centre_xz : (float, float)
        Centre on the floor, metres.
    inner, outer : float
        Radii in metres, ``0 <= inner < outer``.
    colour : (3,) float
        RGB in [0, 1].
    alpha : float
        Opacity.
    segments : int
        Quads around the ring.
    height : float
        Lift above the floor, metres.

    Returns
    -------
    (6 * segments, DECAL_STRIDE) float32
        Decal vertices (``MODE_RING``); ``v`` is 0 at the inner and 1 at the outer edge
        (the shader softens the edges with it).
    """
    theta = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    cx, cz = centre_xz
    inner_pts = np.stack([cx + inner * np.sin(theta), cz + inner * np.cos(theta)], axis=-1)
    outer_pts = np.stack([cx + outer * np.sin(theta), cz + outer * np.cos(theta)], axis=-1)
    verts = np.empty((segments + 1, 2, DECAL_STRIDE))
    verts[:, 0, [0, 2]] = inner_pts
    verts[:, 1, [0, 2]] = outer_pts
    verts[:, :, 1] = height
    verts[:, :, 3:6] = np.asarray(colour, dtype=np.float64)[:3]
    verts[:, :, 6] = alpha
    verts[:, :, 7] = 0.0
    verts[:, 0, 8], verts[:, 1, 8] = 0.0, 1.0
    verts[:, :, 9] = MODE_RING
    i = np.arange(segments)
    order = np.stack([2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 1, 2 * i + 3, 2 * i + 2], axis=-1)
    return verts.reshape(-1, DECAL_STRIDE)[order.ravel()].astype(np.float32)


def blobs(
    centres_xz: np.ndarray,
    radii: np.ndarray,
    alphas: np.ndarray,
    height: float = 0.001,
) -> np.ndarray:
    """Soft round shadow blobs on the floor, one quad each, as a triangle list.

    Parameters
    ----------
    centres_xz : (K, 2) float
        Blob centres on the floor, metres.
    radii : (K,) float
        Blob radii, metres.
    alphas : (K,) float
        Peak darkening of each blob in [0, 1].
    height : float
        Lift above the floor, metres.

    Returns
    -------
    (6 * K, DECAL_STRIDE) float32
        Black decal vertices (``MODE_BLOB``) with ``(u, v)`` in [-1, 1] across the quad: the
        shader turns them into a radial falloff, so the disc is soft without a texture.
    """
    c = np.asarray(centres_xz, dtype=np.float64).reshape(-1, 2)
    k = c.shape[0]
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    verts = np.zeros((k, 4, DECAL_STRIDE))
    r = np.asarray(radii, dtype=np.float64).reshape(k, 1, 1)
    verts[:, :, [0, 2]] = c[:, None, :] + r * corners[None, :, :]
    verts[:, :, 1] = height
    verts[:, :, 6] = np.asarray(alphas, dtype=np.float64).reshape(k, 1)
    verts[:, :, 7:9] = corners[None]
    verts[:, :, 9] = MODE_BLOB
    order = np.array([0, 1, 2, 0, 2, 3])
    return verts[:, order].reshape(-1, DECAL_STRIDE).astype(np.float32)


def pennant(
    base: np.ndarray,
    pole_height: float,
    length: float,
    colour: np.ndarray,
    time: float,
    segments: int = 8,
) -> np.ndarray:
    """A triangular flag at the top of a pole, waving with ``time``, as a triangle list.

    Parameters
    ----------
    base : (3,) float
        Foot of the pole, metres.
    pole_height : float
        Height of the pole top, metres; the flag hangs from there down by ``0.6 * length``.
    length : float
        Flag length from the pole, metres.
    colour : (3,) float
        RGB in [0, 1].
    time : float
        Seconds; drives the wave.
    segments : int
        Strips along the flag.

    Returns
    -------
    (6 * segments, DECAL_STRIDE) float32
        Decal vertices (opaque ``MODE_PLAIN``; ``u``/``v`` are 0).
    """
    s = np.linspace(0.0, 1.0, segments + 1)
    top = pole_height
    drop = 0.6 * length
    # The cloth narrows to a point; a travelling sine wave bends it sideways (along x).
    wave = 0.08 * length * s * np.sin(6.0 * time - 4.0 * s)
    x = base[0] + wave
    z = base[2] + length * s
    upper = np.stack([x, np.full_like(s, top), z], axis=-1)
    lower = np.stack([x, top - drop * (1.0 - s), z], axis=-1)
    verts = np.zeros((segments + 1, 2, DECAL_STRIDE))
    verts[:, 0, :3] = upper
    verts[:, 1, :3] = lower
    # Fake shading: the cloth darkens where the wave turns it away.
    shade = 0.85 + 0.15 * np.cos(6.0 * time - 4.0 * s)
    verts[:, :, 3:6] = (np.asarray(colour, dtype=np.float64)[None, :3] * shade[:, None])[:, None]
    verts[:, :, 6] = 1.0
    i = np.arange(segments)
    order = np.stack([2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 1, 2 * i + 3, 2 * i + 2], axis=-1)
    return verts.reshape(-1, DECAL_STRIDE)[order.ravel()].astype(np.float32)
