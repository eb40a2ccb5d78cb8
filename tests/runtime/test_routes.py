"""Quickest routes (one reverse Dijkstra), flights, standing edges and the lazily made route
tracks, against brute force on small graphs and against per-edge loops on the bundled graph."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.runtime.idle import TRACK_DT_S, idle_routes, standing_edges
from motiongraph.runtime.routes import flight_edges, flight_leads, quickest_routes


def _bellman_ford_finish(src, dst, price, finish):
    """Each node's least cost to finish at a goal node (``finish``: inf at other nodes), by
    relaxing every edge N times."""
    n = len(finish)
    cost = np.asarray(finish, dtype=float).copy()
    for _ in range(n):
        cost = np.minimum(cost, np.array([
            min([price[e] + cost[dst[e]] for e in range(len(src)) if src[e] == u],
                default=np.inf) for u in range(n)]))
    return cost


def _random_graph(rng, edges: int, goals: int, n: int = 12):
    """(n, src, dst, price, goal): ``edges`` random edges over ``n`` nodes plus 4 parallel
    copies (a sparse matrix would sum them), and ``goals`` goal nodes."""
    src = rng.integers(0, n, edges)
    dst = rng.integers(0, n, edges)
    src = np.concatenate([src, src[:4]])
    dst = np.concatenate([dst, dst[:4]])
    price = rng.uniform(0.1, 2.0, len(src))
    goal = np.zeros(n, bool)
    goal[rng.choice(n, goals, replace=False)] = True
    return n, src, dst, price, goal


def _bellman_ford(src, dst, price, goal):
    """Each node's least cost to a goal node, by relaxing every edge N times."""
    return _bellman_ford_finish(src, dst, price, np.where(goal, 0.0, np.inf))


@pytest.mark.parametrize("seed", range(6))
def test_quickest_routes_match_brute_force_costs_and_follow_cheapest_first_edges(seed):
    rng = np.random.default_rng(seed)
    n, src, dst, price, goal = _random_graph(rng, 30, 2)
    cost, hop, order = quickest_routes(src, dst, price, goal)
    np.testing.assert_allclose(cost, _bellman_ford(src, dst, price, goal))
    for u in range(n):
        if goal[u] or not np.isfinite(cost[u]):
            assert hop[u] == -1
        else:
            e = hop[u]
            assert src[e] == u and cost[u] == pytest.approx(price[e] + cost[dst[e]])
    # every node that reaches a goal, cheapest first: a node's next node comes before it
    assert sorted(order.tolist()) == np.flatnonzero(np.isfinite(cost)).tolist()
    place = {v: i for i, v in enumerate(order.tolist())}
    assert all(place[dst[hop[u]]] < place[u] for u in order if hop[u] >= 0)


def test_quickest_routes_report_the_given_first_edge_at_goal_nodes():
    src, dst = np.array([0, 1, 2]), np.array([1, 2, 0])
    goal = np.array([False, False, True])
    cost, hop, _ = quickest_routes(src, dst, np.ones(3), goal, goal_hop=np.array([-1, -1, 2]))
    assert cost.tolist() == [2.0, 1.0, 0.0] and hop.tolist() == [0, 1, 2]


@pytest.mark.parametrize("seed", range(4))
def test_quickest_routes_with_goal_costs_match_brute_force_and_route_past_dear_goals(seed):
    rng = np.random.default_rng(seed)
    n, src, dst, price, goal = _random_graph(rng, 36, 3)
    finish = np.where(goal, rng.uniform(0.0, 3.0, n), np.inf)
    finish[np.flatnonzero(goal)[0]] = 0.0  # a free finish too (a sparse matrix drops zeros)
    hop_at_goal = np.where(goal, 100 + np.arange(n), -1)
    cost, hop, _ = quickest_routes(src, dst, price, goal, hop_at_goal, np.where(goal, finish, 0))
    np.testing.assert_allclose(cost, _bellman_ford_finish(src, dst, price, finish))
    for u in range(n):
        if not np.isfinite(cost[u]):
            continue
        if goal[u] and cost[u] == pytest.approx(finish[u]):
            assert hop[u] == hop_at_goal[u]  # its own finish is (one of) the cheapest
        else:  # on to a cheaper finish, by a cheapest first edge
            e = hop[u]
            assert src[e] == u and cost[u] == pytest.approx(price[e] + cost[dst[e]])


def test_flight_leads_are_the_seconds_to_the_first_flying_frame(default_graph):
    a = default_graph.arrays
    jump = default_graph.label_index("jump")
    flies = flight_edges(a, label=jump)
    lead = flight_leads(a, default_graph.fps, label=jump)
    assert np.isfinite(lead[flies]).all() and np.isinf(lead[~flies]).all()
    air = ~np.asarray(a["frame_contact"]).any(axis=1) & (np.asarray(a["frame_label"]) == jump)
    switch = np.asarray(a["trans_switch"])
    for e in np.flatnonzero(flies)[::3]:
        sides = [int(a["edge_frame"][e])]
        if a["edge_kind"][e] != 0:  # a switch plays its destination, a crossfade both
            t = a["edge_transition"][e]
            sides = [int(a["trans_dst"][t])] + ([] if switch[t] else sides)
        k = round(lead[e] * default_graph.fps)
        # three frames in the air from the lead on, on a side, and on no side one frame sooner
        assert any(air[f0 + k:f0 + k + 3].all() for f0 in sides)
        assert k == 0 or not any(air[f0 + k - 1:f0 + k + 2].all() for f0 in sides)


def test_quickest_routes_without_goals_reach_nothing():
    cost, hop, order = quickest_routes(np.array([0]), np.array([1]), np.ones(1),
                                       np.zeros(2, bool))
    assert np.isinf(cost).all() and (hop == -1).all() and len(order) == 0


def _flights_by_loop(a, min_frames=3):
    air = ~np.asarray(a["frame_contact"]).any(axis=1)
    out = []
    for e in range(len(a["edge_frame"])):
        f0, n = int(a["edge_frame"][e]), int(a["edge_length"][e])
        spans = [air[f0:f0 + n]]
        if a["edge_kind"][e] != 0:
            b0 = int(a["trans_dst"][a["edge_transition"][e]])
            spans.append(air[b0:b0 + n])
        out.append(any(any(all(s[i:i + min_frames]) for i in range(len(s) - min_frames + 1))
                       for s in spans))
    return np.array(out)


def test_flight_edges_are_the_edges_with_three_frames_in_the_air(default_graph):
    a = default_graph.arrays
    flights = flight_edges(a)
    np.testing.assert_array_equal(flights, _flights_by_loop(a))
    assert 0 < flights.sum() < len(flights)


def test_standing_edges_keep_their_speed_and_height_limits(default_graph):
    a = default_graph.arrays
    height = np.asarray(a["frame_root"])[:, 1]
    stand = standing_edges(a)
    for e in itertools.islice(np.flatnonzero(stand), 0, None, 7):
        f0, n = int(a["edge_frame"][e]), int(a["edge_length"][e])
        h = height[f0:f0 + n + 1]
        if a["edge_kind"][e] != 0:
            b0 = int(a["trans_dst"][a["edge_transition"][e]])
            h = np.concatenate([h, height[b0:b0 + n]])
        assert np.ptp(h) < 0.05
    assert 0 < stand.sum() < len(stand)


def test_a_route_track_follows_its_edges_samples_and_ends_where_the_route_ends(default_graph):
    """The lazily made track of a node far from the loop against its route walked edge by
    edge: at each edge's end time the track (interpolated) is at that edge's end."""
    idle = idle_routes(default_graph, default_graph.labels)
    a = default_graph.arrays
    dst = np.asarray(a["edge_dst"])
    node = int(np.argmax(np.where(np.isfinite(idle.time_s), idle.time_s, -1)))
    track = idle.track[node]
    assert track.shape == idle.track.shape[1:]
    grid = TRACK_DT_S * np.arange(1, len(track) + 1)
    pose, t, v = np.zeros(3), 0.0, node
    while idle.hop[v] >= 0:
        e = int(idle.hop[v])
        pose = planar.compose(pose, a["edge_delta"][e])
        t += float(a["edge_duration"][e])
        at = [np.interp(t, grid, track[:, i]) for i in (0, 1)] if t >= grid[0] else None
        if at is not None:
            np.testing.assert_allclose(at, pose[1:], atol=0.03)  # (the grid is 50 ms)
        v = int(dst[e])
    np.testing.assert_allclose(track[-1], idle.end[node, 1:], atol=1e-9)
    np.testing.assert_allclose(idle.track[node, -1], track[-1])
