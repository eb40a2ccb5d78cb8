"""Tests of motiongraph.runtime.reachbound: per-node speed tiers against hand-worked answers
on a small graph and against real walks (the bound is never beaten)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.runtime.edgetables import top_speed
from motiongraph.runtime.reachbound import (
    edge_speed_bounds,
    reach_bounds,
    speed_tiers,
    tier_times,
)
from tests.runtime.test_search import DUR, S, toy_graph
from tests.runtime.toygraph import toy_motion_graph


def straight_graph(speeds: list[float], links: list[tuple[int, int]]) -> object:
    """A graph of straight edges along +Z, edge i of speed ``speeds[i]`` from node
    ``links[i][0]`` to ``links[i][1]``, each lasting 0.25 s."""
    u = np.arange(1, S + 1) / S
    length = np.asarray(speeds) * DUR
    samples = np.stack([np.stack([np.zeros(S), ln * u], axis=1) for ln in length])
    delta = np.column_stack([np.zeros(len(speeds)), np.zeros(len(speeds)), length])
    return toy_motion_graph(
        [a for a, _ in links], [b for _, b in links], samples, delta, ["walk"],
        [0] * len(speeds), [0.0] * len(speeds), fps=S / DUR, window=S,
    )


def test_edge_speed_is_the_fastest_chord():
    # chords 0.1, 0.1, then 0.4 m over 0.05 s each: 8 m/s at the end
    samples = np.array([[[0.0, 0.1], [0.0, 0.2], [0.0, 0.6]]])
    assert edge_speed_bounds(samples, np.array([0.15])) == pytest.approx([8.0])


def test_tiers_rise_by_the_ratio_and_end_at_the_top_speed():
    tiers = speed_tiers(1.0)
    assert tiers == pytest.approx((0.25, 0.3125, 0.390625, 0.48828125, 0.6103515625,
                                   0.762939453125, 0.95367431640625, 1.0))


def test_a_slow_start_delays_the_fast_tier_by_the_time_to_reach_it():
    # node 0 -> 1 -> 2 at 0.2 m/s, node 2 loops at 4 m/s and goes back to 0
    graph = straight_graph([0.2, 0.2, 4.0, 0.2], [(0, 1), (1, 2), (2, 2), (2, 0)])
    rb = reach_bounds(graph)
    assert rb.speeds[-1] == pytest.approx(4.0)
    # from node 0 every tier above 0.25 m/s starts 0.5 s later (two slow edges)
    assert rb.tau[0] == pytest.approx((0.0,) + (0.5,) * (len(rb.speeds) - 1))
    assert rb.tau[1] == pytest.approx((0.0,) + (0.25,) * (len(rb.speeds) - 1))
    assert rb.tau[2] == pytest.approx((0.0,) * len(rb.speeds))
    # 0.5 s at the slowest tier (0.25 m/s) covers 0.125 m, then 4 m/s
    assert rb.time_s(0, 0.1) == pytest.approx(0.4)
    assert rb.time_s(0, 2.125) == pytest.approx(0.5 + 2.0 / 4.0)
    assert rb.time_s(2, 2.0) == pytest.approx(0.5)
    assert rb.time_s(0, -1.0) == 0.0


def test_times_to_faster_edges_come_from_dijkstra_over_the_reversed_graph():
    src = np.array([0, 0, 1, 2, 2])
    dst = np.array([1, 2, 2, 0, 2])
    dur = np.array([1.0, 5.0, 1.0, 1.0, 1.0])
    speed = np.array([0.1, 0.1, 0.1, 0.1, 3.0])  # only the loop at node 2 is fast
    tau = tier_times(src, dst, dur, speed, (1.0, 3.0), 3)
    assert tau[:, 0] == pytest.approx([2.0, 1.0, 0.0])  # 0 -> 1 -> 2 beats 0 -> 2 direct


def test_a_graph_with_nothing_faster_keeps_the_top_speed_bound():
    graph = straight_graph([1.0, 1.0], [(0, 1), (1, 0)])
    rb = reach_bounds(graph)
    # every edge is as fast as the top speed: no tier is slower from any node
    assert rb.time_s(0, 3.0) == pytest.approx(3.0 / top_speed(graph))


def test_no_walk_of_the_toy_graph_beats_the_bound():
    """Every sample of every walk up to 1.25 s, from every node, is at least as late as the
    bound says it can be for its distance from the start."""
    graph = toy_graph()
    a = graph.arrays
    rb = reach_bounds(graph)
    ptr, dst = a["node_edge_ptr"], a["edge_dst"]
    tight = math.inf
    for start in range(graph.num_nodes):
        stack = [(start, np.zeros(3), 0.0)]
        while stack:
            node, pose, t = stack.pop()
            if t >= 1.25:
                continue
            for e in range(ptr[node], ptr[node + 1]):
                pts = planar.apply_xz(pose, a["edge_samples"][e])
                times = t + a["edge_duration"][e] * np.arange(1, S + 1) / S
                for p, tk in zip(pts, times, strict=True):
                    bound = rb.time_s(start, float(np.hypot(*p)))
                    assert bound <= tk + 1e-9
                    tight = min(tight, tk - bound)
                stack.append((int(dst[e]), planar.compose(pose, a["edge_delta"][e]),
                              t + float(a["edge_duration"][e])))
    assert tight < 1e-6  # the running loop meets it exactly
