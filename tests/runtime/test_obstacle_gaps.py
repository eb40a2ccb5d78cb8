"""Collision tests look between an edge's stored samples: a run's or a jump's samples can lie
on both sides of a thin wall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.runtime.obstacles import (
    MAX_SAMPLE_GAP_M,
    ObstacleGrid,
    dense_points,
    walk_hits,
)
from motiongraph.scene import FloorMap
from motiongraph.scene.room import Box, Room


@pytest.fixture(scope="module")
def thin_wall() -> ObstacleGrid:
    # a 20 cm wall across x = 0 from z = -2 to 2, in a 10 m room
    return ObstacleGrid(FloorMap(Room((-5.0, -5.0, 5.0, 5.0), (Box((0.0, 0.0), 0.1, 2.0),))))


#: An edge's samples 1.0 and 2.4 m straight ahead (+x at heading 0): placed at x = -1.6
#: they land at -0.6 and 0.8, both clear of the wall grown by the 0.3 m radius (±0.4).
HOP = (1.0, 2.4), (0.0, 0.0)


def hop(n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Samples of an edge that goes 2.4 m straight ahead in n equal steps."""
    return tuple(2.4 * (k + 1) / n for k in range(n)), (0.0,) * n


def test_samples_on_both_sides_of_a_thin_wall_are_a_collision(thin_wall):
    xs, zs = HOP
    pts = np.stack([np.array(xs) - 1.6, np.zeros(2)], axis=1)
    assert not thin_wall.blocked(pts).any()
    assert thin_wall.edge_hits(xs, zs, 1.0, 0.0, -1.6, 0.0, 2.4)


def test_the_start_to_the_first_sample_is_looked_at_too(thin_wall):
    xs, zs = (1.4,), (0.0,)
    assert thin_wall.edge_hits(xs, zs, 1.0, 0.0, -0.7, 0.0, 1.4)
    assert not thin_wall.edge_hits(xs, zs, 1.0, 0.0, 0.7, 0.0, 1.4)


def test_the_same_hop_beside_the_wall_is_clear(thin_wall):
    xs, zs = HOP
    assert not thin_wall.edge_hits(xs, zs, 1.0, 0.0, -1.6, 3.0, 2.4)


def test_dense_samples_give_the_same_answer_as_before(thin_wall):
    # samples closer than the gap: nothing added, and a walk into the wall is caught
    xs, zs = hop(24)
    assert 2.4 / 24 < MAX_SAMPLE_GAP_M
    assert thin_wall.edge_hits(xs, zs, 1.0, 0.0, -1.2, 0.0, 2.4)
    assert not thin_wall.edge_hits(xs, zs, 1.0, 0.0, 0.5, 0.0, 2.4)


def test_a_placed_track_is_looked_at_between_its_points(thin_wall):
    track = np.array([[0.2, 0.0], [1.0, 0.0], [2.4, 0.0]])
    assert not thin_wall.blocked(track + np.array([-1.6, 0.0])).any()
    assert thin_wall.track_hits(track, 1.0, 0.0, -1.6, 0.0)
    assert not thin_wall.track_hits(track, 1.0, 0.0, -1.6, 3.0)
    # turned a quarter (heading pi/2: +x of the track goes to -z), along the wall
    assert not thin_wall.track_hits(track, math.cos(math.pi / 2), math.sin(math.pi / 2), -1.0, 2.0)


def test_dense_points_cut_long_gaps_into_equal_pieces_and_keep_the_points():
    pts = np.array([[0.1, 0.0], [1.1, 0.0], [1.1, 0.3]])
    out = dense_points(pts, np.zeros(2), 0.25)
    # 0.1 from the start: kept; 1.0 on to (1.1, 0): 4 pieces; 0.3 up: 2 pieces
    assert out[[0, 4, 6]].tolist() == pts.tolist()
    np.testing.assert_allclose(out[:5, 0], [0.1, 0.35, 0.6, 0.85, 1.1])
    np.testing.assert_allclose(out[4:, 1], [0.0, 0.15, 0.3])
    gaps = np.hypot(*np.diff(np.vstack([[0.0, 0.0], out]), axis=0).T)
    assert gaps.max() <= 0.25 + 1e-12
    assert len(dense_points(pts[:1], np.zeros(2), 0.25)) == 1


class _Graph:
    """The two arrays walk_points reads, for a one-edge walk straight ahead."""

    def __init__(self, xs: tuple[float, ...]) -> None:
        samples = np.array([[[x, 0.0] for x in xs]])
        self.arrays = {"edge_samples": samples, "edge_delta": np.array([[0.0, xs[-1], 0.0]])}


def test_a_walk_whose_samples_straddle_a_wall_hits_it(thin_wall):
    graph = _Graph(HOP[0])
    assert walk_hits(thin_wall, graph, (0.0, -1.6, 0.0), [0])
    assert not walk_hits(thin_wall, graph, (0.0, -1.6, 3.0), [0])
