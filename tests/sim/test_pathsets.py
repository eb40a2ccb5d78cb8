"""The corner paths of the path-following benchmark and tests have the corners and legs
they are named for."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.sim.pathsets import corner_set, polyline, random_corners, square, zigzag


def _legs_and_turns(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.diff(points, axis=0)
    heading = np.arctan2(d[:, 0], d[:, 1])
    turns = (np.diff(heading) + np.pi) % (2 * np.pi) - np.pi
    return np.linalg.norm(d, axis=1), np.degrees(turns)


def test_a_zigzag_turns_right_then_left_by_its_corner():
    np.testing.assert_allclose(zigzag(90, 3.0, 3), [[0, 0], [0, 3], [3, 3], [3, 6]], atol=1e-12)
    legs, turns = _legs_and_turns(zigzag(45, 4.0))
    np.testing.assert_allclose(legs, 4.0)
    np.testing.assert_allclose(turns, [45, -45, 45, -45])


def test_a_square_closes_after_four_right_turns_a_lap():
    pts = square(3.0, laps=2)
    assert pts.shape == (9, 2)
    np.testing.assert_allclose(pts[-1], [0, 0], atol=1e-12)
    np.testing.assert_allclose(pts[4], [0, 0], atol=1e-12)
    np.testing.assert_allclose(_legs_and_turns(pts)[1], 90.0)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 101])
def test_random_polylines_have_corners_of_45_to_90_degrees_every_3_to_5_m(seed):
    legs, turns = _legs_and_turns(random_corners(seed))
    assert ((legs >= 3.0) & (legs <= 5.0)).all()
    assert ((np.abs(turns) >= 45.0 - 1e-9) & (np.abs(turns) <= 90.0 + 1e-9)).all()
    np.testing.assert_array_equal(random_corners(seed), random_corners(seed))


def test_the_corner_set_is_the_issue_s_kinds_of_path():
    paths = corner_set()
    assert len(paths) == 15
    for pts in paths.values():
        legs, turns = _legs_and_turns(pts)
        assert ((legs >= 3.0 - 1e-9) & (legs <= 5.0 + 1e-9)).all()
        assert ((np.abs(turns) >= 45.0 - 1e-9) & (np.abs(turns) <= 90.0 + 1e-9)).all()


def test_a_polyline_needs_one_turn_fewer_than_legs():
    with pytest.raises(ValueError, match="need 1 turns for 2 legs"):
        polyline(np.array([1.0, 2.0]), np.array([0.1, 0.2]))
