"""Signed distances against hand-computed values, and the grid field against them."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.scene.field import DistanceField
from motiongraph.scene.room import Box, Circle, Room, Wall
from motiongraph.scene.shapes import nearest_obstacle, pack, signed_distance, tile_distance

BIG = (-50.0, -50.0, 50.0, 50.0)  # bounds far away: each shape alone decides


def _sd(obstacle, points):
    return signed_distance(pack(Room(BIG, (obstacle,))), np.asarray(points, dtype=float))


def test_a_wall_is_a_slab_with_flat_ends():
    wall = Wall((0.0, 0.0), (4.0, 0.0), thickness=0.2)
    got = _sd(wall, [[2.0, 1.1], [2.0, -0.6], [5.0, 0.0], [7.0, 4.1], [2.0, 0.05], [0.02, 0.0]])
    # beside it: 1.1 - 0.1; beyond an end: 1 m; off a corner: the 3-4-5 triangle from (4, 0.1);
    # inside: 0.05 from its side, 0.02 from its end
    assert got == pytest.approx([1.0, 0.5, 1.0, 5.0, -0.05, -0.02])


def test_a_slanted_wall_measures_along_its_normal():
    wall = Wall((0.0, 0.0), (3.0, 4.0), thickness=1.0)  # 5 m long, normal (-0.8, 0.6)
    assert _sd(wall, [[1.5 - 0.8 * 2.5, 2.0 + 0.6 * 2.5]]) == pytest.approx([2.0])


def test_a_turned_box_measures_in_its_own_frame():
    # 2 m wide (local x), 1 m deep (local z), turned 90°: its depth axis now runs along +x
    box = Box((1.0, 2.0), 2.0, 1.0, yaw_deg=90.0)
    got = _sd(box, [[1.0 + 0.5 + 0.3, 2.0], [1.0, 2.0 + 1.0 + 0.4], [1.0, 2.0],
                    [1.0 + 0.5 + 3.0, 2.0 + 1.0 + 4.0]])
    assert got == pytest.approx([0.3, 0.4, -0.5, 5.0])


def test_a_box_at_30_degrees_has_its_corner_where_the_rotation_puts_it():
    box = Box((0.0, 0.0), 2.0, 1.0, yaw_deg=30.0)
    h = math.radians(30.0)
    u = np.array([math.cos(h), -math.sin(h)])
    v = np.array([math.sin(h), math.cos(h)])
    corner = 1.0 * u + 0.5 * v
    outward = (u + v) / math.sqrt(2.0)  # off the corner diagonally
    assert _sd(box, [corner + 0.7 * outward, corner]) == pytest.approx([0.7, 0.0], abs=1e-12)


def test_a_circle_is_its_centre_distance_minus_its_radius():
    assert _sd(Circle((1.0, 1.0), 0.5), [[4.0, 5.0], [1.0, 1.2]]) == pytest.approx([4.5, -0.3])


def test_the_bounds_are_walls_all_around():
    sh = pack(Room((0.0, 0.0, 10.0, 4.0)))
    got = signed_distance(sh, np.array([[5.0, 2.0], [1.0, 3.0], [12.0, 2.0], [13.0, 8.0]]))
    assert got == pytest.approx([2.0, 1.0, -2.0, -5.0])


def test_the_nearest_surface_wins_and_is_named():
    room = Room((0.0, 0.0, 10.0, 10.0), (Circle((3.0, 5.0), 1.0), Box((7.0, 5.0), 1.0, 1.0)))
    pts = np.array([[5.0, 5.0], [5.5, 5.0], [0.2, 5.0]])
    assert signed_distance(pack(room), pts) == pytest.approx([1.0, 1.0, 0.2])
    assert nearest_obstacle(pack(room), pts[1:]).tolist() == [1, -1]


def test_points_of_any_shape_broadcast_and_blocks_give_the_same_values():
    room = Room((-5.0, -5.0, 5.0, 5.0), (Wall((-2.0, 1.0), (2.0, 3.0)), Circle((0.0, -2.0), 1.0)))
    sh = pack(room)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-6.0, 6.0, (3, 50_000, 2))  # more than one block of points
    got = signed_distance(sh, pts)
    assert got.shape == (3, 50_000)
    assert np.array_equal(got[1, :10], signed_distance(sh, pts[1, :10]))


def test_pruned_tiles_give_exactly_the_full_minimum():
    room = Room((-6.0, -6.0, 6.0, 6.0), tuple(
        Circle((float(x), float(z)), 0.3) for x in range(-5, 6, 2) for z in range(-5, 6, 2)))
    sh = pack(room)
    xs, zs = np.linspace(-6.5, 6.5, 97), np.linspace(-6.5, 6.5, 83)
    gx, gz = np.meshgrid(xs, zs)
    full = signed_distance(sh, np.stack([gx, gz], axis=-1))
    assert np.array_equal(tile_distance(sh, xs, zs), full)


def test_the_grid_field_is_within_half_a_cell_diagonal_of_exact():
    room = Room((-4.0, -3.0, 4.0, 3.0), (
        Wall((-4.0, 0.0), (0.5, 0.0)), Box((2.5, 1.5), 1.2, 0.7, yaw_deg=33.0),
        Circle((-2.0, -1.5), 0.35)))
    field = DistanceField(pack(room), cell=0.05)
    rng = np.random.default_rng(7)
    pts = rng.uniform([-4.5, -3.5], [4.5, 3.5], (40_000, 2))
    err = np.abs(field(pts) - signed_distance(field.shapes, pts))
    assert err.max() <= 0.5 * math.hypot(0.05, 0.05)
    assert err.max() > 1e-3  # interpolation, not the exact function again
    nodes = field.nodes().reshape(-1, 2)
    assert np.allclose(field(nodes), signed_distance(field.shapes, nodes), atol=1e-12)


def test_off_the_grid_the_field_is_exact():
    room = Room((0.0, 0.0, 2.0, 2.0))
    field = DistanceField(pack(room), cell=0.05, margin=0.1)
    assert field(np.array([[10.0, 1.0]])) == pytest.approx([-8.0])
