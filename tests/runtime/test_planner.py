"""Tests of motiongraph.runtime.planner and astar: A* click-to-go on the toy graph of
test_search, against a brute-force uniform-cost search and a greedy planner."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.runtime.astar import heuristic_s
from motiongraph.runtime.edgetables import top_speed
from motiongraph.runtime.planner import PlanWeights, plan_costs, plan_to_target

# the toy graph is shared with the search tests (pytest puts tests/ on sys.path)
from tests.runtime.test_search import DUR, LABELS, NAMES, S, is_walk, toy_graph

EXACT = {"heuristic_weights": (1.0,), "budget_s": math.inf, "cell": 0.02, "heading_bins": 360}


def sample_positions(arrays, pose, e) -> np.ndarray:
    """(S, 2) world positions of the samples of edge ``e`` from floor pose ``pose``."""
    return planar.apply_xz(np.asarray(pose, dtype=float), arrays["edge_samples"][e])


def brute_force(graph, node, pose, target, radius, weights=None, max_cost=3.0):
    """Cheapest cost to get a sample within ``radius`` of ``target``: uniform-cost search
    over walks with no merging of states (exact, small graphs only)."""
    w = weights or PlanWeights()
    timed, fixed = plan_costs(graph, w)
    arrays = graph.arrays
    ptr, dst = arrays["node_edge_ptr"], arrays["edge_dst"]
    tick = itertools.count()
    heap = [(0.0, next(tick), node, np.asarray(pose, dtype=float), -1)]
    while heap:
        g, _, n, p, arrived = heapq.heappop(heap)
        if arrived >= 0:
            return g
        if g > max_cost:
            return math.inf
        for e in range(ptr[n], ptr[n + 1]):
            d = np.linalg.norm(sample_positions(arrays, p, e) - target, axis=1)
            hit = np.flatnonzero(d <= radius)
            if len(hit):
                k = int(hit[0])
                heapq.heappush(heap, (g + fixed[e] + timed[e] * (k + 1) / S, next(tick), n, p, k))
            q = planar.compose(p, arrays["edge_delta"][e])
            heapq.heappush(heap, (g + fixed[e] + timed[e], next(tick), int(dst[e]), q, -1))
    return math.inf


def greedy(graph, node, pose, target, radius, weights=None, steps=60):
    """Cost of always taking the edge whose arrival is closest to the target."""
    w = weights or PlanWeights()
    timed, fixed = plan_costs(graph, w)
    arrays = graph.arrays
    ptr, dst = arrays["node_edge_ptr"], arrays["edge_dst"]
    p, g = np.asarray(pose, dtype=float), 0.0
    for _ in range(steps):
        best = None
        for e in range(ptr[node], ptr[node + 1]):
            d = np.linalg.norm(sample_positions(arrays, p, e) - target, axis=1)
            hit = np.flatnonzero(d <= radius)
            if len(hit):
                return g + fixed[e] + timed[e] * (int(hit[0]) + 1) / S
            if best is None or d[-1] < best[0]:
                best = (d[-1], e)
        e = best[1]
        g += fixed[e] + timed[e]
        p = planar.compose(p, arrays["edge_delta"][e])
        node = int(dst[e])
    return math.inf


def replay(arrays, node, pose, result):
    """World position of the arrival sample of a plan, checked for consistency."""
    assert is_walk(arrays, node, result.edges)
    p = np.asarray(pose, dtype=float)
    for e in result.edges[:-1]:
        p = planar.compose(p, arrays["edge_delta"][e])
    return sample_positions(arrays, p, result.edges[-1])[result.arrive_sample]


TARGETS = [
    (0, (0.0, 0.0, 0.0), (1.5, 1.5)),
    (0, (0.0, 0.0, 0.0), (0.0, 3.0)),
    (1, (1.0, 0.0, 0.0), (0.0, 2.0)),
    (2, (-0.5, 1.0, 1.0), (0.0, 0.0)),
]


@pytest.mark.parametrize("case", range(len(TARGETS)))
def test_plan_reaches_the_target_within_the_radius(case):
    graph = toy_graph()
    arrays = graph.arrays
    node, pose, target = TARGETS[case]
    result = plan_to_target(graph, node, pose, target, radius=0.3, max_expansions=20_000)
    assert result.reached and not result.partial
    arrival = replay(arrays, node, pose, result)
    assert np.linalg.norm(arrival - target) == pytest.approx(result.final_distance)
    assert result.final_distance <= 0.3
    n_full = len(result.edges) - 1
    assert result.arrive_time_s == pytest.approx(DUR * (n_full + (result.arrive_sample + 1) / S))


@pytest.mark.parametrize("case", range(len(TARGETS)))
def test_plain_astar_finds_the_brute_force_optimum_and_beats_greedy(case):
    graph = toy_graph()
    node, pose, target = TARGETS[case]
    target = np.asarray(target)
    result = plan_to_target(graph, node, pose, target, radius=0.3, **EXACT)
    assert result.reached and result.optimal
    assert result.cost == pytest.approx(brute_force(graph, node, pose, target, 0.3))
    assert result.cost <= greedy(graph, node, pose, target, 0.3) + 1e-12
    # the anytime schedule with its quick passes ends at the same cost when it can finish
    anytime = plan_to_target(
        graph, node, pose, target, radius=0.3, budget_s=math.inf, cell=0.02, heading_bins=360
    )
    assert anytime.optimal and anytime.cost == pytest.approx(result.cost)


def test_heuristic_never_exceeds_the_true_remaining_cost():
    graph = toy_graph()
    rng = np.random.default_rng(3)
    speed = top_speed(graph)
    assert speed == pytest.approx(0.6 / DUR, rel=1e-5)
    checked = 0
    for _ in range(25):
        node = int(rng.integers(3))
        pose = np.array([rng.uniform(-np.pi, np.pi), *rng.uniform(-1.0, 1.0, 2)])
        # ahead, where the true cost comes closest to the bound, and near enough for the
        # brute force (a few edges deep)
        bearing = pose[0] + rng.uniform(-np.pi / 4, np.pi / 4)
        target = pose[1:] + rng.uniform(0.3, 1.5) * np.array([np.sin(bearing), np.cos(bearing)])
        true = brute_force(graph, node, pose, target, 0.25, max_cost=1.5)
        h = heuristic_s(pose[1], pose[2], target[0], target[1], 0.25, speed)
        assert h <= true + 1e-12
        checked += math.isfinite(true)
    assert checked >= 20


def test_start_inside_the_radius_needs_no_edge():
    result = plan_to_target(toy_graph(), 0, (0.0, 0.0, 0.0), (0.1, 0.1), radius=0.5)
    assert result.reached and result.edges == [] and result.final_distance < 0.5


def test_far_target_gives_a_partial_plan_without_hanging():
    graph = toy_graph()
    arrays = graph.arrays
    target = (1e5, -1e5)
    result = plan_to_target(graph, 0, (0.0, 0.0, 0.0), target, max_expansions=2000)
    assert result.partial and not result.reached
    assert result.expanded <= 2000
    assert is_walk(arrays, 0, result.edges) and len(result.edges) > 0
    assert result.final_distance < math.hypot(*target) - 1.0  # it made progress


def test_unreachable_target_ends_partial_when_the_states_run_out():
    # a graph that only turns on the spot: nothing ever moves, the closed set fills up
    turns = toy_graph().arrays["edge_delta"].copy()
    turns[:, 1:] = 0.0
    graph = toy_graph(edge_samples=np.zeros((len(NAMES), S, 2), np.float32), edge_delta=turns)
    result = plan_to_target(graph, 0, (0.0, 0.0, 0.0), (3.0, 0.0), budget_s=5.0)
    assert result.partial and not result.reached
    assert result.final_distance == pytest.approx(3.0)
    assert result.elapsed_s < 5.0


def test_tiny_budget_still_returns_a_walk():
    graph = toy_graph()
    arrays = graph.arrays
    ticks = itertools.count()
    result = plan_to_target(
        graph, 0, (0.0, 0.0, 0.0), (5.0, 5.0), budget_s=1e-6, clock=lambda: float(next(ticks))
    )
    assert result.expanded >= 1
    assert is_walk(arrays, 0, result.edges)


def test_same_inputs_give_the_same_plan():
    graph = toy_graph()
    args = (graph, 0, (0.3, 0.2, -0.1), (2.5, -1.5))
    a = plan_to_target(*args, budget_s=math.inf, max_expansions=500)
    b = plan_to_target(*args, budget_s=math.inf, max_expansions=500)
    assert a.edges == b.edges and a.cost == b.cost and a.expanded == b.expanded


def test_label_costs_pick_run_or_walk():
    graph = toy_graph()
    arrays = graph.arrays
    target = (0.0, 4.0)
    walk_dear = PlanWeights(transition_weight=0.0, label_cost=(1.0, 0.0, 0.0))
    run_dear = PlanWeights(transition_weight=0.0, label_cost=(0.0, 5.0, 0.0))
    fast = plan_to_target(graph, 0, (0.0, 0.0, 0.0), target, weights=walk_dear, **EXACT)
    slow = plan_to_target(graph, 0, (0.0, 0.0, 0.0), target, weights=run_dear, **EXACT)
    assert sum(LABELS[arrays["edge_label"][e]] == "run" for e in fast.edges) >= 3
    assert [NAMES[e] for e in slow.edges] == ["straight"] * len(slow.edges)


def test_bad_input_is_rejected():
    graph = toy_graph()
    with pytest.raises(ValueError, match="start_node"):
        plan_to_target(graph, -1, (0.0, 0.0, 0.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="target_xz"):
        plan_to_target(graph, 0, (0.0, 0.0, 0.0), (1.0, math.nan))
    with pytest.raises(ValueError, match="heuristic_weights"):
        plan_to_target(graph, 0, (0.0, 0.0, 0.0), (1.0, 1.0), heuristic_weights=(0.5,))
    with pytest.raises(ValueError, match="label_cost"):
        PlanWeights(label_cost=(-1.0,))


def test_prepare_builds_the_tables_a_plan_reads():
    from motiongraph.runtime.planner import prepare

    graph = toy_graph()
    w = PlanWeights(label_cost=(0.0, 1.0, 1.0))
    prepare(graph, w)

    def not_again(g):
        raise AssertionError("built again")

    for key in ("edge_tables", "reach_bounds", "macro_tables",
                ("plan_costs", w.transition_weight, w.label_cost),
                ("macro_plan_costs", w.transition_weight, w.label_cost)):
        graph.derived(key, not_again)
    result = plan_to_target(graph, 0, (0.0, 0.0, 0.0), (0.0, 2.0), weights=w,
                            budget_s=math.inf, max_expansions=5000)
    assert result.reached
