"""What a scene file describes: the floor's bounds and the obstacles standing on it.

Everything is on the floor plane in metres, with the project's axes (see
:mod:`motiongraph.core.conventions`): a floor point is ``(x, z)``. The dataclasses are
immutable and check themselves when built, so that a :class:`Room` made in code obeys the
same rules as one read from a file (:mod:`motiongraph.scene.roomfile`).

Shapes
------
Wall
    A straight slab from ``start`` to ``end`` of ``thickness``, centred on that segment, with
    flat ends (it does not reach past its end points): a doorway between two walls that end
    at x = -0.8 and x = 0.8 is 1.6 m wide.
Box
    A rectangle ``width`` (along x) by ``depth`` (along z) about ``centre``, turned by
    ``yaw_deg`` **degrees** with the heading convention: yaw 0 leaves it axis-aligned, yaw 90
    turns its depth axis (+z) onto +x. Its local axes are ``(cos h, -sin h)`` (width) and
    ``(sin h, cos h)`` (depth), the same rotation that turns a character's forward +Z into
    its heading.
Circle
    A disc of ``radius`` about ``centre`` (a pillar).

``bounds`` are walls all around the floor: everything outside ``[xmin, xmax] x [zmin, zmax]``
is an obstacle. Heights are for drawing only (the floor plan is 2-D).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

#: Drawn height of a wall (and of the bounds' walls), metres.
WALL_HEIGHT = 2.5
#: Drawn height of a box (furniture), metres.
BOX_HEIGHT = 1.0
#: Drawn height of a circle (a pillar), metres.
CIRCLE_HEIGHT = 2.5
#: Wall thickness when a file gives none, metres.
WALL_THICKNESS = 0.2
#: Longest side of the bounds, metres (bounds the grids built over the floor).
MAX_SIDE_M = 100.0
#: Most obstacles in one room.
MAX_OBSTACLES = 1000
#: Tallest drawn height, metres.
MAX_HEIGHT_M = 20.0
#: How far (metres) an obstacle may reach past the bounds and still count as inside them
#: (rounding in a hand-written file).
INSIDE_TOLERANCE_M = 1e-6


class RoomError(ValueError):
    """A room that breaks a rule: what was expected and what was found instead.

    The scene-file reader turns it into a :class:`~motiongraph.core.errors.FormatError`
    naming the file and the obstacle.
    """

    def __init__(self, expected: str, found: str) -> None:
        self.expected = expected
        self.found = found
        super().__init__(f"expected {expected}, found {found}")


def _number(value: float) -> str:
    return f"{value:g}"


def _finite(**values: float) -> None:
    for name, v in values.items():
        if not math.isfinite(v):
            raise RoomError(f"a finite {name}", _number(v))


def _positive(name: str, value: float, limit: float | None = None) -> None:
    if not value > 0.0:
        raise RoomError(f"a positive {name}", _number(value))
    if limit is not None and value > limit:
        raise RoomError(f"{name} at most {_number(limit)} m", _number(value))


@dataclass(frozen=True)
class Wall:
    """A straight wall slab with flat ends (see the module docstring).

    Attributes
    ----------
    start, end : (float, float)
        End points of its centre line on the floor, metres; at least 1 mm apart.
    thickness : float
        Metres, > 0.
    height : float
        Drawn height, metres, > 0.
    """

    start: tuple[float, float]
    end: tuple[float, float]
    thickness: float = WALL_THICKNESS
    height: float = WALL_HEIGHT

    def __post_init__(self) -> None:
        _finite(x1=self.start[0], z1=self.start[1], x2=self.end[0], z2=self.end[1],
                thickness=self.thickness, height=self.height)
        if self.length < 1e-3:
            raise RoomError("a wall at least 1 mm long", f"{_number(self.length)} m")
        _positive("thickness", self.thickness)
        _positive("height", self.height, MAX_HEIGHT_M)

    @property
    def length(self) -> float:
        """Length of the centre line, metres."""
        return math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])

    def corners(self) -> tuple[tuple[float, float], ...]:
        """The four corners of its footprint, counter-clockwise in (x, z) (positive signed
        area ``x_i z_{i+1} - x_{i+1} z_i``).

        Returns
        -------
        tuple of 4 (x, z), metres
        """
        (x1, z1), (x2, z2) = self.start, self.end
        ux, uz = (x2 - x1) / self.length, (z2 - z1) / self.length
        nx, nz = -uz * self.thickness / 2, ux * self.thickness / 2
        return ((x1 - nx, z1 - nz), (x2 - nx, z2 - nz), (x2 + nx, z2 + nz), (x1 + nx, z1 + nz))


@dataclass(frozen=True)
class Box:
    """A rectangle turned by a yaw (see the module docstring).

    Attributes
    ----------
    centre : (float, float)
        Metres.
    width, depth : float
        Extent along its local x and z axes, metres, > 0.
    yaw_deg : float
        Turn about +Y, degrees, heading convention (90 turns its depth axis onto +X).
    height : float
        Drawn height, metres, > 0.
    """

    centre: tuple[float, float]
    width: float
    depth: float
    yaw_deg: float = 0.0
    height: float = BOX_HEIGHT

    def __post_init__(self) -> None:
        _finite(cx=self.centre[0], cz=self.centre[1], width_x=self.width,
                depth_z=self.depth, yaw=self.yaw_deg, height=self.height)
        _positive("width_x", self.width)
        _positive("depth_z", self.depth)
        _positive("height", self.height, MAX_HEIGHT_M)

    def axes(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Unit vectors of its width (local x) and depth (local z) axes on the floor."""
        h = math.radians(self.yaw_deg)
        return (math.cos(h), -math.sin(h)), (math.sin(h), math.cos(h))

    def corners(self) -> tuple[tuple[float, float], ...]:
        """The four corners of its footprint, counter-clockwise in (x, z) (positive signed
        area, as :meth:`Wall.corners`).

        Returns
        -------
        tuple of 4 (x, z), metres
        """
        (ux, uz), (vx, vz) = self.axes()
        cx, cz = self.centre
        a, b = self.width / 2, self.depth / 2
        # the local axes (u, v) are a rotation of (x, z), so the order of signs is kept
        return tuple((cx + sa * a * ux + sb * b * vx, cz + sa * a * uz + sb * b * vz)
                     for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1)))


@dataclass(frozen=True)
class Circle:
    """A disc on the floor (a pillar).

    Attributes
    ----------
    centre : (float, float)
        Metres.
    radius : float
        Metres, > 0.
    height : float
        Drawn height, metres, > 0.
    """

    centre: tuple[float, float]
    radius: float
    height: float = CIRCLE_HEIGHT

    def __post_init__(self) -> None:
        _finite(cx=self.centre[0], cz=self.centre[1], radius=self.radius, height=self.height)
        _positive("radius", self.radius)
        _positive("height", self.height, MAX_HEIGHT_M)


#: Any obstacle.
Obstacle = Wall | Box | Circle


def extent(obstacle: Obstacle) -> tuple[float, float, float, float]:
    """The axis-aligned rectangle around an obstacle's footprint.

    Returns
    -------
    (xmin, zmin, xmax, zmax) : metres
    """
    if isinstance(obstacle, Circle):
        (cx, cz), r = obstacle.centre, obstacle.radius
        return cx - r, cz - r, cx + r, cz + r
    xs, zs = zip(*obstacle.corners(), strict=True)
    return min(xs), min(zs), max(xs), max(zs)


@dataclass(frozen=True)
class Room:
    """A floor with walls all around and obstacles on it.

    Attributes
    ----------
    bounds : (xmin, zmin, xmax, zmax)
        The floor, metres: xmin < xmax, zmin < zmax, each side at most :data:`MAX_SIDE_M`.
    obstacles : tuple of Wall, Box or Circle
        At most :data:`MAX_OBSTACLES`, each inside the bounds.
    name : str
        Optional label (the file's ``"name"``).

    Raises
    ------
    RoomError
        Bounds inverted, too large or not finite; too many obstacles; an obstacle reaching
        outside the bounds.
    """

    bounds: tuple[float, float, float, float]
    obstacles: tuple[Obstacle, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        xmin, zmin, xmax, zmax = self.bounds
        _finite(xmin=xmin, zmin=zmin, xmax=xmax, zmax=zmax)
        if not (xmin < xmax and zmin < zmax):
            raise RoomError("bounds [xmin, zmin, xmax, zmax] with xmin < xmax and zmin < zmax",
                            f"[{_number(xmin)}, {_number(zmin)}, {_number(xmax)}, "
                            f"{_number(zmax)}]")
        side = max(xmax - xmin, zmax - zmin)
        if side > MAX_SIDE_M:
            raise RoomError(f"bounds at most {_number(MAX_SIDE_M)} m a side",
                            f"{_number(side)} m")
        if len(self.obstacles) > MAX_OBSTACLES:
            raise RoomError(f"at most {MAX_OBSTACLES} obstacles", str(len(self.obstacles)))
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, (Wall, Box, Circle)):
                raise RoomError(f"obstacle {i} a Wall, Box or Circle", type(ob).__name__)
            check_inside(ob, self.bounds, i)

    @property
    def size(self) -> tuple[float, float]:
        """Floor width (x) and depth (z), metres."""
        xmin, zmin, xmax, zmax = self.bounds
        return xmax - xmin, zmax - zmin


def check_inside(obstacle: Obstacle, bounds: tuple[float, float, float, float],
                 index: int) -> None:
    """Refuse an obstacle whose footprint reaches outside ``bounds``.

    Raises
    ------
    RoomError
        Naming obstacle ``index`` and how far it reaches out, metres.
    """
    x0, z0, x1, z1 = extent(obstacle)
    xmin, zmin, xmax, zmax = bounds
    out = max(xmin - x0, zmin - z0, x1 - xmax, z1 - zmax)
    if out > INSIDE_TOLERANCE_M:
        raise RoomError(f"obstacle {index} inside the bounds",
                        f"it reaches {_number(round(out, 6))} m outside them")
