"""The heuristic's walking distance: below the true shortest path, and close to it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.scene import FloorMap, load_room, load_scene
from motiongraph.scene.pathdistance import KAPPA
from tests.paths import DATA
from tests.scene.geodesic import shortest_lengths

SCENES = DATA / "scenes"
R = 0.3


def around_the_jamb(p: np.ndarray, q: np.ndarray) -> float:
    """The shortest path from ``p`` (south of the corridor's wall) to ``q`` (north of it),
    both west of the doorway, for a body of radius R, by hand.

    The wall's east end (x = 0.5, z = +-0.1) grown by R is two quarter circles of radius R
    about its corners joined by the segment x = 0.8, |z| <= 0.1. The path runs straight to
    the lower circle, round it to x = 0.8, up the segment, round the upper circle and
    straight to ``q``: tangent + arc + 0.2 + arc + tangent. The upper half is the lower half
    of ``q`` mirrored in z = 0.
    """
    corner = np.array([0.5, -0.1])

    def half(point: np.ndarray) -> float:
        d = point - corner
        dist = float(np.hypot(*d))
        touch = math.atan2(d[1], d[0]) + math.acos(R / dist)  # tangent point, angle
        assert -math.pi < touch < 0.0, "the path must wrap this corner"
        return math.sqrt(dist**2 - R**2) + R * (0.0 - touch)

    return half(p) + 0.2 + half(np.array([q[0], -q[1]]))


@pytest.fixture(scope="module")
def corridor() -> FloorMap:
    return FloorMap(load_room(SCENES / "corridor.json"))


def test_the_hand_computed_doorway_path_agrees_with_a_visibility_graph(corridor):
    q = np.array([-2.0, 2.0])
    ps = np.array([[-2.0, -2.0], [-3.0, -1.0], [0.0, -2.5], [-1.0, -0.6]])
    by_hand = np.array([around_the_jamb(p, q) for p in ps])
    assert by_hand[0] == pytest.approx(7.0614, abs=1e-4)
    graph = shortest_lengths(corridor.room, R, q, ps, arc_points=24)
    assert np.all(graph <= by_hand + 1e-9)  # inscribed polygons: a lower bound
    assert graph == pytest.approx(by_hand, abs=2e-3)


def test_the_distance_round_a_doorway_wall_is_admissible_and_within_5_percent(corridor):
    q = np.array([-2.0, 2.0])
    ps = np.array([[-2.0, -2.0], [-3.0, -1.0], [0.0, -2.5], [-1.0, -0.6], [-3.5, -2.6]])
    by_hand = np.array([around_the_jamb(p, q) for p in ps])
    h = corridor.path_distance(q)(ps)
    assert np.all(h <= by_hand)
    assert np.all(h >= 0.95 * by_hand), h / by_hand
    straight = np.linalg.norm(ps - q, axis=1)
    assert np.all(h > straight + 1.0)  # it goes round the wall, unlike the straight line


def test_the_distance_out_of_a_u_trap_goes_round_its_walls():
    fm = FloorMap(load_room(SCENES / "u_trap.json"))
    target = np.array([0.0, -1.0])
    inside = np.array([[0.0, 2.0], [-0.8, 3.5], [0.8, 1.5]])
    h = fm.path_distance(target)(inside)
    true = shortest_lengths(fm.room, R, target, inside, arc_points=16)
    assert np.all(h <= true)
    assert np.all(h >= 0.95 * true), h / true
    # a path that leaves by the opening climbs to z = 4.4 (the side walls' ends grown by the
    # radius) and comes back down to z = -1: at least that far, much more than straight down
    out_and_back = (4.4 - inside[:, 1]) + (4.4 - target[1])
    assert np.all(h >= 0.95 * out_and_back)
    assert np.all(h > np.linalg.norm(inside - target, axis=1) + 2.5)


def test_an_island_is_infinitely_far_and_unreachable():
    fm = FloorMap(load_room(SCENES / "island.json"))
    pd = fm.path_distance((0.0, 0.0))
    pts = np.array([[2.25, 2.25], [-3.0, 3.0]])
    h = pd(pts)
    assert math.isinf(h[0]) and math.isfinite(h[1])
    assert pd.reachable(pts).tolist() == [False, True]


@pytest.mark.parametrize(("scene", "seed"), [("corridor", 0), ("u_trap", 1), ("island", 2),
                                             ("default", 3)])
def test_the_bound_never_exceeds_the_shortest_path_at_random_points(scene, seed):
    room = load_scene("default") if scene == "default" else load_room(SCENES / f"{scene}.json")
    fm = FloorMap(room)
    rng = np.random.default_rng(seed)
    xmin, zmin, xmax, zmax = room.bounds
    pts = rng.uniform([xmin, zmin], [xmax, zmax], (3000, 2))
    pts = pts[fm.clearance(pts) >= R][:121]
    target, pts = pts[0], pts[1:]
    true = shortest_lengths(room, R, target, pts, arc_points=6)
    h = fm.path_distance(target)(pts)
    reach = np.isfinite(true)
    assert np.array_equal(np.isfinite(h), reach)  # unreachable exactly where no path exists
    assert np.all(h[reach] <= true[reach] + 1e-9)
    far = reach & (true > 3.0)
    assert np.mean(h[far] / true[far]) > 0.97
    assert np.min(h[far] / true[far]) > 0.93


def test_the_bound_is_the_straight_line_in_the_open():
    fm = FloorMap(load_room(SCENES / "corridor.json"))
    pd = fm.path_distance((-3.0, 1.0))
    p = np.array([[1.0, 2.0]])
    # an open line: the grid's slack and 16 directions make its own estimate smaller
    assert pd(p) == pytest.approx(np.hypot(4.0, 1.0))
    assert KAPPA == pytest.approx(1.0275, abs=1e-4)
