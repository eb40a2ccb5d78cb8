"""Paths in a room for ``mgsynth --path --scene``: refuse one that crosses an obstacle, or
plan round the obstacles (``--avoid``).

A path crosses an obstacle when some point of one of its segments comes closer than the body
radius to an obstacle surface (:class:`~motiongraph.scene.floormap.FloorMap`, exact
distances on points every :data:`CHECK_STEP_M` along the segment). :func:`avoid_obstacles`
replaces each such segment by a shortest path between its ends on the room's 10 cm grid,
kept :data:`AVOID_EXTRA_M` farther from the walls where it can, then pulls it straight:
from each corner, the farthest later corner that a clear straight segment reaches.
"""

from __future__ import annotations

import math

import numpy as np

from motiongraph.core.errors import ScriptError
from motiongraph.runtime.walkingbound import grid_path, guide_grid
from motiongraph.scene.floormap import FloorMap
from motiongraph.scene.pathdistance import PathDistance

#: Spacing of the points tested along a segment, metres.
CHECK_STEP_M = 0.02
#: A path planned round the obstacles keeps this much more than the body radius from them
#: where the room leaves space for it, metres (its turns are then not cut into the walls
#: when the character follows it).
AVOID_EXTRA_M = 0.15


def segment_clear(floor: FloorMap, a: np.ndarray, b: np.ndarray,
                  keep: float | None = None) -> bool:
    """Whether every point of segment ``a``–``b`` keeps ``keep`` (default the radius)
    from the obstacle surfaces, tested every :data:`CHECK_STEP_M`.

    Parameters
    ----------
    floor : FloorMap
    a, b : (2,) float
        Floor points (x, z), metres.
    keep : float, optional
        Metres.
    """
    r = floor.radius if keep is None else keep
    n = max(2, math.ceil(float(np.linalg.norm(b - a)) / CHECK_STEP_M) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return bool((floor.clearance(a + t * (b - a)) >= r).all())


def first_crossing(floor: FloorMap, points: np.ndarray) -> int | None:
    """Index of the first segment of ``points`` (P, 2) that crosses an obstacle grown by the
    radius, or None."""
    for i in range(len(points) - 1):
        if not segment_clear(floor, points[i], points[i + 1]):
            return i
    return None


def check_path(floor: FloorMap, points: np.ndarray, source: str) -> None:
    """Refuse a path that crosses an obstacle.

    Raises
    ------
    ScriptError
        One line: the file, the segment's index (from 0) and its end points.
    """
    i = first_crossing(floor, points)
    if i is not None:
        (x1, z1), (x2, z2) = points[i], points[i + 1]
        raise ScriptError(
            f"{source}: segment {i} from ({x1:g}, {z1:g}) to ({x2:g}, {z2:g}) crosses an "
            f"obstacle (grown by the body radius, {floor.radius:g} m); --avoid plans round it")


def avoid_obstacles(floor: FloorMap, points: np.ndarray, source: str) -> np.ndarray:
    """``points`` with every segment that crosses an obstacle replaced by a way round.

    A point inside an obstacle (grown by the radius) is first moved to the nearest free
    floor point.

    Parameters
    ----------
    floor : FloorMap
    points : (P, 2) float
        Floor polyline, metres.
    source : str
        The path file, for messages.

    Returns
    -------
    (Q, 2) float64
        The new polyline; Q >= P.

    Raises
    ------
    ScriptError
        A point with no free floor near it, or a segment whose ends cannot be walked
        between (one line naming it).
    """
    pts = []
    for i, p in enumerate(np.asarray(points, dtype=np.float64)):
        q = floor.nearest_free(p)
        if q is None:
            raise ScriptError(f"{source}: point {i} ({p[0]:g}, {p[1]:g}) has no free floor "
                              "near it")
        pts.append(np.asarray(q, dtype=np.float64))
    out = [pts[0]]
    for i in range(len(pts) - 1):
        a, b = pts[i], pts[i + 1]
        if segment_clear(floor, a, b):
            out.append(b)
            continue
        way = _way_round(floor, a, b)
        if way is None:
            (x1, z1), (x2, z2) = points[i], points[i + 1]
            raise ScriptError(f"{source}: segment {i} from ({x1:g}, {z1:g}) to "
                              f"({x2:g}, {z2:g}): its ends cannot be walked between")
        out.extend(way[1:])
    return np.array(out)


def _way_round(floor: FloorMap, a: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    """A clear polyline from ``a`` to ``b`` (both free), or None if they are not joined."""
    if not floor.connected(a, b):
        return None
    # the grid's cells are free when their centres keep 0.75 of a cell less than asked
    # (see motiongraph.scene.pathdistance), so the straightened way keeps half the extra
    for grid, keep in ((guide_grid(floor, AVOID_EXTRA_M), floor.radius + AVOID_EXTRA_M / 2),
                       (floor.grid, floor.radius)):
        cells = grid_path(PathDistance(grid, b), a)
        if cells is None:
            continue
        way = np.concatenate([a[None], cells, b[None]])
        return _pulled(floor, way, keep)
    return None


def _pulled(floor: FloorMap, way: np.ndarray, keep: float) -> np.ndarray:
    """``way`` (K, 2) with corners dropped wherever a straight segment that keeps ``keep``
    (metres) from the obstacles joins an earlier corner to a later one (the farthest,
    greedily). Steps between neighbouring grid cells are kept even when they graze it (the
    grid is a few centimetres optimistic)."""
    out = [way[0]]
    i = 0
    while i < len(way) - 1:
        j = len(way) - 1
        while j > i + 1 and not segment_clear(floor, way[i], way[j], keep):
            j -= 1
        out.append(way[j])
        i = j
    return np.array(out)
