"""Shortest free paths by a visibility graph, to check the grid heuristic against.

Each obstacle grown by the body radius is a convex shape (a rectangle with rounded corners, a
larger disc). It is replaced by the convex polygon through points *on* its boundary, which
lies inside it: the free space only grows, so the shortest path among the polygons is a lower
bound on the true one (and within millimetres of it with enough arc points). Shortest paths
among convex polygons run straight between polygon vertices, so a visibility graph over the
vertices and Dijkstra give them exactly.

Independent of motiongraph.scene's grids: it reads only the room's dataclasses.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from motiongraph.scene.room import Box, Circle, Room, Wall


def grown_polygons(room: Room, radius: float, arc_points: int = 6) -> list[np.ndarray]:
    """Each obstacle grown by ``radius``, as a counter-clockwise convex polygon (K, 2) whose
    vertices lie on the grown shape's boundary."""
    polys = []
    for ob in room.obstacles:
        if isinstance(ob, Circle):
            n = 8 * arc_points
            a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
            r = ob.radius + radius
            polys.append(np.stack([ob.centre[0] + r * np.cos(a), ob.centre[1] + r * np.sin(a)],
                                  axis=1))
            continue
        corners = np.asarray(ob.corners(), dtype=np.float64)
        if isinstance(ob, (Wall, Box)) and radius == 0.0:
            polys.append(corners)
            continue
        pts = []
        for i in range(4):
            prev, here, nxt = corners[i - 1], corners[i], corners[(i + 1) % 4]
            e_in, e_out = here - prev, nxt - here
            n_in = np.array([e_in[1], -e_in[0]]) / np.linalg.norm(e_in)  # outward (ccw)
            n_out = np.array([e_out[1], -e_out[0]]) / np.linalg.norm(e_out)
            a0, a1 = np.arctan2(n_in[1], n_in[0]), np.arctan2(n_out[1], n_out[0])
            a1 = a0 + (a1 - a0) % (2 * np.pi)
            for a in np.linspace(a0, a1, arc_points + 1):
                pts.append(here + radius * np.array([np.cos(a), np.sin(a)]))
        polys.append(np.array(pts))
    return polys


def _blocked(a: np.ndarray, b: np.ndarray, polys: list[np.ndarray], eps: float = 1e-9
             ) -> np.ndarray:
    """(S,) bool: whether segment a[s]-b[s] passes through the interior of some polygon
    (separating-axis test; touching an edge or a vertex does not block)."""
    out = np.zeros(a.shape[0], dtype=bool)
    d = b - a
    seg_n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    for poly in polys:
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        # polygon edge normals: the polygon spans [pmin, pmax] on each
        proj_poly = poly @ normals.T  # (K, K)
        pmin, pmax = proj_poly.min(axis=0), proj_poly.max(axis=0)
        pa, pb = a @ normals.T, b @ normals.T  # (S, K)
        smin, smax = np.minimum(pa, pb), np.maximum(pa, pb)
        separated = ((smax <= pmin + eps) | (smin >= pmax - eps)).any(axis=1)
        # the segment's own normal
        norm = np.linalg.norm(seg_n, axis=1, keepdims=True)
        sn = seg_n / np.maximum(norm, 1e-300)
        proj = poly @ sn.T  # (K, S)
        own = np.einsum("sk,sk->s", a, sn)
        separated |= (proj.min(axis=0) >= own - eps) | (proj.max(axis=0) <= own + eps)
        out |= ~separated
    return out


def shortest_lengths(room: Room, radius: float, target: np.ndarray, points: np.ndarray,
                     arc_points: int = 6) -> np.ndarray:
    """Lower bounds (within millimetres) on the free path length from each point to
    ``target`` for a body of ``radius``; inf where no path exists.

    Parameters
    ----------
    room : Room
    radius : float
    target : (2,) float
    points : (P, 2) float
        All free (keeping ``radius`` from every obstacle).

    Returns
    -------
    (P,) float64, metres
    """
    polys = grown_polygons(room, radius, arc_points)
    xmin, zmin, xmax, zmax = room.bounds
    verts = np.concatenate(polys) if polys else np.zeros((0, 2))
    inside = ((verts[:, 0] >= xmin + radius - 1e-9) & (verts[:, 0] <= xmax - radius + 1e-9)
              & (verts[:, 1] >= zmin + radius - 1e-9) & (verts[:, 1] <= zmax - radius + 1e-9))
    verts = verts[inside]
    nodes = np.concatenate([np.asarray(target, dtype=np.float64)[None], verts])
    n = nodes.shape[0]
    i, j = np.triu_indices(n, 1)
    rows, cols, lengths = [], [], []
    for s in range(0, i.size, 20000):
        ii, jj = i[s:s + 20000], j[s:s + 20000]
        ok = ~_blocked(nodes[ii], nodes[jj], polys)
        rows.append(ii[ok])
        cols.append(jj[ok])
        lengths.append(np.linalg.norm(nodes[ii[ok]] - nodes[jj[ok]], axis=1))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(lengths)
    graph = csr_matrix((np.concatenate([w, w]) + 1e-12, (np.concatenate([r, c]),
                                                        np.concatenate([c, r]))), shape=(n, n))
    from_target = dijkstra(graph, directed=True, indices=0)
    pts = np.asarray(points, dtype=np.float64)
    out = np.full(pts.shape[0], np.inf)
    for k, p in enumerate(pts):
        a = np.broadcast_to(p, nodes.shape)
        seen = ~_blocked(a.copy(), nodes, polys)
        if seen.any():
            out[k] = np.min(np.linalg.norm(nodes[seen] - p, axis=1) + from_target[seen])
    return out
