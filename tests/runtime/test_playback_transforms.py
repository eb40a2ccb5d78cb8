"""Per-frame planar transforms of playback: the one-frame path agrees with the array code,
and an edge's start transform puts its first frame where it was asked."""

import math

import numpy as np

from motiongraph.core import planar
from motiongraph.runtime.playback import frame_transform, start_transform


def test_frame_transform_is_from_pose_of_the_frame_bit_for_bit(default_graph):
    a = default_graph.arrays
    for f in range(0, len(a["frame_heading"]), 7):
        expected = planar.from_pose(a["frame_root"][f, [0, 2]], a["frame_heading"][f])
        got = frame_transform(default_graph, f)
        assert got.dtype == np.float64 and got.shape == (3,)
        assert got.tobytes() == expected.tobytes()


def test_start_transform_puts_the_edge_start_at_the_asked_place(default_graph):
    world = start_transform(default_graph, 0, (1.5, -2.0), math.radians(30.0))
    f0 = int(default_graph.arrays["edge_frame"][0])
    placed = planar.compose(world, frame_transform(default_graph, f0))
    np.testing.assert_allclose(placed, [math.radians(30.0), 1.5, -2.0], atol=1e-12)
