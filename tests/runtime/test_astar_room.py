"""A* in a room reads the finishing routes' tracks as plain floats (issue 16): the same
collision answers as the tracks' vectorised test, and plans that end standing whose route
into standing keeps clear of the walls, with the arrival time their track gives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.runtime import planner
from motiongraph.runtime.idle import TRACK_DT_S, idle_routes
from motiongraph.runtime.obstacles import (
    PLAN_MARGIN_M,
    StopTracks,
    dense_points,
    obstacle_grid,
    planning_grids,
    walk_points,
)
from motiongraph.runtime.playback import default_start_edge
from motiongraph.runtime.walkingbound import walking_bound
from motiongraph.scene import FloorMap, load_room
from tests.paths import DATA

#: A wall along z = 0 with a doorway for 0.5 < x < 1.7, in an 8 x 6 m room.
CORRIDOR = DATA / "scenes" / "corridor.json"


@pytest.fixture(scope="module")
def corridor() -> FloorMap:
    return FloorMap(load_room(CORRIDOR))


@pytest.fixture(scope="module")
def routes(default_graph):
    return idle_routes(default_graph, default_graph.labels)


def test_plain_float_tracks_collide_where_the_vectorised_test_says(default_graph, routes,
                                                                   corridor):
    grid = obstacle_grid(corridor, 0.05)
    tracks = StopTracks(routes)
    moving = np.flatnonzero(routes.time_s > 0.5)[:40]  # routes that go somewhere
    assert len(moving) >= 10
    rng = np.random.default_rng(3)
    b = corridor.room.bounds
    agree = hits = 0
    for node in moving:
        track = routes.track[int(node)]
        xs, zs, reach = tracks[int(node)]
        assert reach == pytest.approx(float(np.hypot(track[:, 0], track[:, 1]).max()))
        for _ in range(10):
            th = rng.uniform(-math.pi, math.pi)
            x, z = rng.uniform(b[0] + 0.4, b[2] - 0.4), rng.uniform(-1.5, 1.5)
            c, s = math.cos(th), math.sin(th)
            vectorised = grid.track_hits(track, c, s, x, z)
            scalar = grid.edge_hits(xs, zs, c, s, x, z, reach)
            hits += vectorised
            if scalar == vectorised:
                agree += 1
            else:
                # only where the start keeps the whole reach (one look-up settles it),
                # and then every placed point is truly clear of the grown obstacles
                assert not scalar and grid.spare_at(x, z) > reach
                placed = planar.apply_xz(np.array([th, x, z]), track)
                assert corridor.clearance(placed).min() > corridor.radius
    assert hits > 20 and agree >= 0.95 * len(moving) * 10


def test_a_plan_that_ends_standing_by_a_wall_stops_clear_of_it(default_graph, routes,
                                                               corridor):
    # walking at the wall (z = 0) from 2 m south; the target 0.4 m short of its face
    node = int(default_graph.arrays["edge_src"][default_start_edge(default_graph)])
    start, target = (0.0, -2.5, -2.0), (-2.5, -0.6)
    grid, first = planning_grids(corridor, start[1], start[2])
    r = planner.plan_to_target(default_graph, node, start, target, radius=0.4,
                               max_expansions=20_000, budget_s=math.inf, finish=routes,
                               obstacles=grid, first_obstacles=first,
                               walking=walking_bound(corridor, target))
    assert r.reached
    # the whole walk, the route into standing included, keeps the radius and the margin
    # (exact distances: the grid's test is conservative by up to a cell diagonal)
    pts = dense_points(walk_points(default_graph, start, r.edges), np.array(start[1:]))
    assert corridor.clearance(pts).min() >= corridor.radius + PLAN_MARGIN_M
    assert pts[:, 1].max() > -1.0  # it went up to the wall
    # the arrival: the walk before the route, then the route's track until the root is
    # first within the radius (the plan is the walk and the route from its last node)
    a = default_graph.arrays
    dst = np.asarray(a["edge_dst"])
    times = []
    for k in range(len(r.edges) + 1):
        last = int(dst[r.edges[k - 1]]) if k else node
        if r.edges[k:] != routes.route(dst, last):
            continue
        pose = np.array(start)
        for e in r.edges[:k]:
            pose = planar.compose(pose, a["edge_delta"][e])
        placed = planar.apply_xz(pose, routes.track[last])
        inside = np.flatnonzero(np.hypot(*(placed - np.array(target)).T) <= 0.4)
        if math.hypot(pose[1] - target[0], pose[2] - target[1]) <= 0.4:
            t_in = 0.0
        else:
            t_in = min((int(inside[0]) + 1) * TRACK_DT_S if len(inside)
                       else routes.time_s[last], routes.time_s[last])
        times.append(math.fsum(float(a["edge_duration"][e]) for e in r.edges[:k]) + t_in)
    assert any(t == pytest.approx(r.arrive_time_s, abs=1e-9) for t in times), times
