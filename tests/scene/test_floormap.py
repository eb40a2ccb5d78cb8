"""FloorMap: collisions, free regions, where a click inside an obstacle goes, the bundled room."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from motiongraph.scene import BODY_RADIUS_M, FloorMap, load_room, load_scene
from motiongraph.scene.room import Box, Room
from tests.paths import DATA

SCENES = DATA / "scenes"
HALF_DIAGONAL = math.sqrt(0.5) * 0.05


@pytest.fixture(scope="module")
def island() -> FloorMap:
    return FloorMap(load_room(SCENES / "island.json"))


def test_collides_when_the_body_overlaps_and_not_when_it_clears():
    fm = FloorMap(Room((-3.0, -3.0, 3.0, 3.0), (Box((0.0, 0.0), 1.0, 1.0),)))
    assert fm.radius == BODY_RADIUS_M == 0.3
    pts = np.array([[0.0, 0.75], [0.0, 0.85], [0.0, 0.0], [2.8, 0.0], [2.6, 0.0]])
    assert fm.collides(pts).tolist() == [True, False, True, True, False]
    assert fm.collides(pts, radius=0.2).tolist() == [False, False, True, False, False]
    assert fm.clearance(pts[:2]) == pytest.approx([0.25, 0.35])


def test_an_island_walled_in_is_not_connected_to_the_floor_around_it(island):
    assert island.regions == 2
    assert island.connected((0.0, 0.0), (-3.0, 3.5))
    assert not island.connected((0.0, 0.0), (2.25, 2.25))
    assert island.connected((2.0, 2.0), (2.5, 2.6))  # inside, among themselves
    assert not island.connected((0.0, 0.0), (1.0, 2.0))  # inside a wall: not on the floor
    labels = island.component(np.array([[0.0, 0.0], [2.25, 2.25], [1.0, 2.0]]))
    assert labels[0] != labels[1] and 0 not in labels[:2] and labels[2] == 0


def test_a_click_inside_a_box_goes_to_the_nearest_free_point():
    fm = FloorMap(Room((-3.0, -3.0, 3.0, 3.0), (Box((1.0, 0.0), 1.2, 0.8),)))
    # 0.3 from the +z face (0.5 from the +x face): straight out through +z, radius and margin
    got = fm.nearest_free((1.1, 0.1))
    assert got == pytest.approx([1.1, 0.4 + 0.3 + HALF_DIAGONAL])
    assert not fm.collides(got[None])[0]


def test_a_click_inside_a_turned_box_goes_out_through_its_nearest_face():
    box = Box((0.0, 0.0), 2.0, 0.8, yaw_deg=30.0)
    fm = FloorMap(Room((-4.0, -4.0, 4.0, 4.0), (box,)))
    _, v = np.array(box.axes())
    click = 0.1 * v  # 0.3 inside the depth face at +v
    got = fm.nearest_free(click)
    assert got == pytest.approx((0.4 + 0.3 + HALF_DIAGONAL) * v)


def test_a_click_on_the_island_goes_to_the_nearest_point_the_character_can_reach(island):
    start = (0.0, 0.0)
    got = island.nearest_free((2.25, 2.25), reachable_from=start)
    # out through the nearest wall of the square (its walls are 0.2 thick, 1.25 m away)
    assert island.connected(start, got)
    assert island.clearance(got) >= 0.3
    assert np.linalg.norm(got - (2.25, 2.25)) == pytest.approx(1.25 + 0.1 + 0.3 + HALF_DIAGONAL,
                                                               abs=0.05)
    # without the restriction, the island's own floor is nearest (the point itself)
    assert island.nearest_free((2.25, 2.25)) == pytest.approx([2.25, 2.25])


def test_a_free_click_stays_where_it_is_and_nothing_comes_from_inside_a_wall(island):
    assert island.nearest_free((-3.0, 0.0), reachable_from=(0.0, 0.0)) == pytest.approx([-3, 0])
    assert island.nearest_free((0.0, 0.0), reachable_from=(1.0, 2.0)) is None


def test_the_bundled_room_starts_the_character_free_and_every_part_is_reachable():
    room = load_scene("default")
    fm = FloorMap(room)
    assert fm.clearance(np.zeros(2)) > 1.0  # mgplay's character starts at the origin
    assert fm.regions == 1
    # through openings at least 1.2 m wide: every free node is within reach of a 1.2 m-wide
    # body (radius 0.6) walking the one region, but in concave corners, where it cannot fit
    wide = FloorMap(room, radius=0.6)
    assert wide.regions == 1
    gap = ndimage.distance_transform_edt(~wide.free) * fm.field.cell
    assert gap[fm.free].max() <= (0.6 - 0.3) * math.sqrt(2.0) + fm.field.cell
    walls = [o for o in room.obstacles if type(o).__name__ == "Wall"]
    doorway = abs(walls[1].start[0] - walls[0].end[0])
    assert doorway >= 1.2
    assert {type(o).__name__ for o in room.obstacles} == {"Wall", "Box", "Circle"}


def test_a_negative_radius_is_refused():
    with pytest.raises(ValueError, match="radius must be"):
        FloorMap(Room((0.0, 0.0, 1.0, 1.0)), radius=-0.1)
