"""Tests of motiongraph.runtime.macroedges on the bundled graph: every macro edge is a walk
of the graph that goes on along its clip for the decision time, and its geometry is that
walk's; A*'s plans through them replay to the target."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.edgetables import edge_tables
from motiongraph.runtime.macroedges import MIN_DECISION_S, macro_tables
from motiongraph.runtime.planner import PlanWeights, macro_plan_costs, plan_costs, plan_to_target


@pytest.fixture(scope="module")
def macros(default_graph):
    return macro_tables(default_graph, edge_tables(default_graph).top_speed)


def test_each_macro_edge_is_its_head_then_its_clip_for_the_decision_time(default_graph, macros):
    a = default_graph.arrays
    src, dst, kind = a["edge_src"], a["edge_dst"], a["edge_kind"]
    dur = a["edge_duration"]
    longer = 0
    for m, members in enumerate(macros.members):
        assert members[0] == m
        for prev, e in itertools.pairwise(members):
            assert src[e] == dst[prev] and kind[e] == CLIP  # consecutive, along the clip
        total = float(sum(dur[e] for e in members))
        assert macros.duration[m] == pytest.approx(total)
        assert macros.dst[m] == dst[members[-1]]
        # it stops as soon as it has lasted the decision time, or where its clip ends
        before = total - float(dur[members[-1]])
        assert len(members) == 1 or before < MIN_DECISION_S
        if total < MIN_DECISION_S - 1e-9:
            node = int(dst[members[-1]])
            out = range(a["node_edge_ptr"][node], a["node_edge_ptr"][node + 1])
            assert all(kind[e] != CLIP for e in out)
        longer += len(members) > 1
    assert longer > len(macros.members) // 4  # most clip edges are short on this graph


def test_macro_geometry_is_that_of_its_members_played_in_turn(default_graph, macros):
    a = default_graph.arrays
    rng = np.random.default_rng(5)
    for m in rng.choice(len(macros.members), 200, replace=False):
        pose = np.zeros(3)
        pts = []
        for e in macros.members[m]:
            pts.append(planar.apply_xz(pose, a["edge_samples"][e]))
            pose = planar.compose(pose, a["edge_delta"][e])
        pts = np.concatenate(pts)
        xs, zs = macros.samp[m]
        assert np.array(xs) == pytest.approx(pts[:, 0], abs=1e-9)
        assert np.array(zs) == pytest.approx(pts[:, 1], abs=1e-9)
        c, s, dx, dz = macros.step[m]
        assert math.atan2(s, c) == pytest.approx(float(pose[0]), abs=1e-9)
        assert (dx, dz) == pytest.approx((pose[1], pose[2]), abs=1e-9)
        turn = sum(float(a["edge_delta"][e][0]) for e in macros.members[m])
        assert macros.turn[m] == pytest.approx(turn)
        assert macros.reach[m] == pytest.approx(np.linalg.norm(pts, axis=1).max(), rel=1e-6)


def test_macro_costs_are_their_members_costs_summed(default_graph, macros):
    w = PlanWeights(label_cost=(0.5,) * len(default_graph.labels))
    timed, fixed = plan_costs(default_graph, w)
    timed_m, fixed_m = macro_plan_costs(default_graph, w)
    for m in range(0, len(macros.members), 97):
        assert timed_m[m] == pytest.approx(sum(timed[e] for e in macros.members[m]))
        assert fixed_m[m] == pytest.approx(sum(fixed[e] for e in macros.members[m]))


@pytest.mark.parametrize("macro_first", [True, False])
def test_plans_with_a_macro_first_pass_replay_to_the_target(default_graph, macro_first):
    """The anytime schedule with its first pass on macro edges returns plans of the graph's
    own edges whose arrival sample, time and cost are what replaying them gives."""
    a = default_graph.arrays
    timed, fixed = plan_costs(default_graph, PlanWeights())
    rng = np.random.default_rng(2)
    s_count = a["edge_samples"].shape[1]
    reached = 0
    for _ in range(8):
        node = int(rng.integers(default_graph.num_nodes))
        pose = np.array([rng.uniform(-np.pi, np.pi), 0.0, 0.0])
        target = rng.uniform(-6.0, 6.0, 2)
        r = plan_to_target(default_graph, node, pose, target, budget_s=math.inf,
                           max_expansions=3000, macro_first=macro_first)
        p = pose.copy()
        for prev, e in itertools.pairwise(r.edges):
            assert a["edge_src"][e] == a["edge_dst"][prev]
        if not r.reached:
            continue
        reached += 1
        for e in r.edges[:-1]:
            p = planar.compose(p, a["edge_delta"][e])
        last = r.edges[-1]
        arrival = planar.apply_xz(p, a["edge_samples"][last][r.arrive_sample])
        assert np.linalg.norm(arrival - target) <= 0.5 + 1e-9
        assert np.linalg.norm(arrival - target) == pytest.approx(r.final_distance)
        frac = (r.arrive_sample + 1) / s_count
        t = sum(float(a["edge_duration"][e]) for e in r.edges[:-1])
        t += a["edge_duration"][last] * frac
        assert r.arrive_time_s == pytest.approx(t)
        cost = sum(timed[e] + fixed[e] for e in r.edges[:-1]) + fixed[last] + timed[last] * frac
        assert r.cost == pytest.approx(cost)
    assert reached >= 6
