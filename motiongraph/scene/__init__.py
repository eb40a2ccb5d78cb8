"""Rooms to walk around: scene files, obstacle geometry and where a body can go.

Core-level: imports only numpy, scipy and :mod:`motiongraph.core`, so that the runtime can use
it (the build, the runtime and the simulation are never imported from here).

- :mod:`~motiongraph.scene.room`: the immutable room (bounds, walls, boxes, circles);
- :mod:`~motiongraph.scene.roomfile`: the JSON scene file, read with one-line errors;
- :mod:`~motiongraph.scene.bundled`: the bundled scenes and what ``--scene`` names;
- :mod:`~motiongraph.scene.shapes`: exact signed distances, vectorised;
- :mod:`~motiongraph.scene.field`: the grid distance field and its bilinear look-ups;
- :mod:`~motiongraph.scene.pathdistance`: a lower bound on the walking distance round the
  obstacles (A*'s heuristic);
- :mod:`~motiongraph.scene.floormap`: :class:`FloorMap`, everything above for one body radius.
"""

from motiongraph.scene.bundled import load_scene, scene_path
from motiongraph.scene.floormap import BODY_RADIUS_M, FloorMap
from motiongraph.scene.room import Box, Circle, Room, Wall
from motiongraph.scene.roomfile import load_room, parse_room

__all__ = ["BODY_RADIUS_M", "Box", "Circle", "FloorMap", "Room", "Wall", "load_room",
           "load_scene", "parse_room", "scene_path"]
