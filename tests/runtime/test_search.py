"""Tests of motiongraph.runtime.search: branch and bound against brute-force enumeration on a toy
graph with known geometry, steering directions, the anytime budget and the label costs."""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.runtime.branchbound import base_to_go
from motiongraph.runtime.edgetables import edge_tables, top_speed
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.search import (
    SearchWeights,
    edge_base_costs,
    edge_base_to_go,
    label_costs,
    path_search,
    steer_ray,
    steer_search,
    steering_label_costs,
    walk_cost,
)
from motiongraph.runtime.search import (
    prepare as search_prepare,
)
from tests.runtime.toygraph import toy_motion_graph

# ----------------------------------------------------------------------------- toy graph

S = 8  # samples per edge, as in the baked graphs
DUR = 0.25  # seconds per toy edge
LABELS = ["walk", "run", "stop"]
# (name, src, dst, arc length m, turn rad, label, transition cost m)
TOY_EDGES = [
    ("straight", 0, 0, 0.3, 0.0, "walk", 0.0),
    ("turn+", 0, 0, 0.3, math.radians(30), "walk", 0.0),  # towards +X at heading 0
    ("turn-", 0, 0, 0.3, math.radians(-30), "walk", 0.0),
    ("halt", 0, 2, 0.1, 0.0, "stop", 0.05),
    ("to-run", 0, 1, 0.45, 0.0, "run", 0.1),
    ("run", 1, 1, 0.6, 0.0, "run", 0.0),
    ("run+", 1, 1, 0.6, math.radians(15), "run", 0.0),
    ("to-walk", 1, 0, 0.45, 0.0, "walk", 0.1),
    ("stand", 2, 2, 0.0, 0.0, "stop", 0.0),
    ("start", 2, 0, 0.1, 0.0, "walk", 0.05),
]
NAMES = [e[0] for e in TOY_EDGES]


def arc_points(length: float, turn: float, u: np.ndarray) -> np.ndarray:
    """(len(u), 2) floor points at fractions u of a constant-curvature arc from the origin
    facing +Z; a positive turn bends towards +X (heading convention)."""
    a = turn * u
    if abs(turn) < 1e-12:
        return np.stack([np.zeros_like(u), length * u], axis=1)
    r = length / turn
    return np.stack([r * (1.0 - np.cos(a)), r * np.sin(a)], axis=1)


def toy_graph(**replace: np.ndarray) -> MotionGraph:
    """The toy graph (edges already sorted by source node); ``replace`` swaps in arrays."""
    src = np.array([e[1] for e in TOY_EDGES])
    assert np.all(np.diff(src) >= 0)
    u = np.arange(1, S + 1) / S
    samples = np.stack([arc_points(e[3], e[4], u) for e in TOY_EDGES])
    end = np.stack([arc_points(e[3], e[4], np.array([1.0]))[0] for e in TOY_EDGES])
    delta = np.column_stack([[e[4] for e in TOY_EDGES], end])
    return toy_motion_graph(
        src, [e[2] for e in TOY_EDGES], samples, delta, LABELS,
        [LABELS.index(e[5]) for e in TOY_EDGES], [e[6] for e in TOY_EDGES],
        fps=S / DUR, window=S, replace=replace,
    )


def edge(name: str) -> int:
    return NAMES.index(name)


def walks(arrays: Mapping[str, np.ndarray], node: int, horizon: float) -> list[list[int]]:
    """Every walk from ``node`` whose duration first reaches ``horizon``."""
    ptr, dst, dur = arrays["node_edge_ptr"], arrays["edge_dst"], arrays["edge_duration"]
    out: list[list[int]] = []

    def rec(n: int, t: float, walk: list[int]) -> None:
        if t >= horizon - 1e-9:
            out.append(walk)
            return
        for e in range(ptr[n], ptr[n + 1]):
            rec(int(dst[e]), t + float(dur[e]), [*walk, e])

    rec(node, 0.0, [])
    return out


def is_walk(arrays: Mapping[str, np.ndarray], start: int, edges: list[int]) -> bool:
    """The edges are consecutive and leave ``start``."""
    src, dst = arrays["edge_src"], arrays["edge_dst"]
    node = start
    for e in edges:
        if src[e] != node:
            return False
        node = int(dst[e])
    return True


def end_pose(
    arrays: Mapping[str, np.ndarray], start_pose: np.ndarray, edges: list[int]
) -> np.ndarray:
    pose = np.asarray(start_pose, dtype=float)
    for e in edges:
        pose = planar.compose(pose, arrays["edge_delta"][e])
    return pose


def exact(horizon: float = 1.0, **kw: float) -> SearchWeights:
    """Weights that let the search finish (no time limit)."""
    return SearchWeights(horizon_s=horizon, budget_s=math.inf, **kw)


# ----------------------------------------------------------------------------- tests

CASES = [
    # (start node, start pose, wanted path)
    (0, (0.0, 0.0, 0.0), [[0.0, 0.0], [3.0, 3.0]]),
    (0, (0.3, 1.0, -2.0), [[1.0, -2.0], [0.0, 0.0], [-2.0, 0.5]]),
    (1, (-1.0, 0.0, 0.0), [[0.0, 0.0], [0.0, 4.0]]),
    (2, (2.0, 0.5, 0.5), [[0.5, 0.5], [1.5, 0.5], [1.5, 1.5]]),
    (0, (0.0, 0.0, 0.0), [[0.0, 0.0], [0.2, 0.5]]),  # ends within the horizon
]


@pytest.mark.parametrize("case", range(len(CASES)))
def test_branch_and_bound_finds_the_enumerated_optimum(case):
    graph = toy_graph()
    arrays = graph.arrays
    node, pose, path = CASES[case]
    path = np.array(path)
    w = exact(1.0, transition_weight=0.1, label_cost=(0.0, 0.05, 0.2))
    brute = min(walk_cost(graph, pose, wk, path, 0.3, w) for wk in walks(arrays, node, 1.0))
    result = path_search(graph, node, pose, path, 0.3, w)
    assert result.optimal and result.complete
    assert result.cost == pytest.approx(brute, rel=1e-9, abs=1e-12)
    # the cost it reports is the cost of the walk it returns
    assert walk_cost(graph, pose, result.edges, path, 0.3, w) == pytest.approx(result.cost)
    assert is_walk(arrays, node, result.edges)
    assert result.duration_s >= 1.0 - 1e-9


def test_exhaustive_baseline_agrees_and_pruning_expands_fewer_nodes():
    graph = toy_graph()
    arrays = graph.arrays
    path = np.array([[0.0, 0.0], [2.0, 2.0], [2.0, 4.0]])
    w = exact(1.25)
    pruned = path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, w)
    full = path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, w, prune=False)
    assert full.optimal and pruned.optimal
    assert pruned.cost == pytest.approx(full.cost, rel=1e-12)
    # the exhaustive search expands every internal node of the walk tree: the walks of
    # 0 … 4 edges, which are shorter than the horizon
    internal = sum(len(_prefixes(arrays, 0, depth)) for depth in range(5))
    assert full.expanded == internal
    assert pruned.expanded < full.expanded / 3


def _prefixes(arrays: Mapping[str, np.ndarray], node: int, depth: int):
    """Walks of exactly ``depth`` toy edges (all 0.25 s) from ``node``."""
    ptr, dst = arrays["node_edge_ptr"], arrays["edge_dst"]
    frontier = [(node, ())]
    for _ in range(depth):
        frontier = [
            (int(dst[e]), (*wk, e)) for n, wk in frontier for e in range(ptr[n], ptr[n + 1])
        ]
    return [wk for _, wk in frontier]


@pytest.mark.parametrize(
    ("heading_deg", "turn_edge", "side"), [(90.0, "turn+", 1.0), (-90.0, "turn-", -1.0)]
)
def test_wanted_heading_turns_towards_that_world_direction(heading_deg, turn_edge, side):
    graph = toy_graph()
    arrays = graph.arrays
    # no run, stop or transitions in the way: walking edges only are free
    w = exact(1.5, label_cost=(0.0, 10.0, 10.0))
    result = steer_search(graph, 0, (0.0, 0.0, 0.0), math.radians(heading_deg), w)
    names = [NAMES[e] for e in result.edges]
    assert names[:3] == [turn_edge] * 3  # turn at once, the full 90°
    end = end_pose(arrays, np.zeros(3), result.edges)
    assert side * end[1] > 0.5  # it went towards world +X (resp. -X) ...
    assert end[0] == pytest.approx(math.radians(heading_deg), abs=math.radians(31))


def test_wanted_heading_straight_ahead_keeps_straight():
    graph = toy_graph()
    w = exact(1.0, label_cost=(0.0, 10.0, 10.0))
    result = steer_search(graph, 0, (0.0, 0.0, 0.0), 0.0, w)
    assert [NAMES[e] for e in result.edges] == ["straight"] * 4
    assert result.cost == pytest.approx(0.0, abs=1e-9)


def test_steering_ray_points_along_the_heading_and_outruns_the_horizon():
    graph = toy_graph()
    ray = steer_ray(graph, (0.0, 1.0, 2.0), math.radians(90), 1.5)
    assert ray[0] == pytest.approx([1.0, 2.0])
    direction = (ray[1] - ray[0]) / np.linalg.norm(ray[1] - ray[0])
    assert direction == pytest.approx([1.0, 0.0], abs=1e-12)
    assert np.linalg.norm(ray[1] - ray[0]) > top_speed(graph) * 1.5


def test_label_costs_choose_run_or_walk():
    graph = toy_graph()
    arrays = graph.arrays
    path = np.array([[0.0, 0.0], [0.0, 10.0]])
    # running keeps up with the target as well as walking does (arc length), so only the
    # label and transition costs decide
    walk_dear = exact(1.5, transition_weight=0.0, label_cost=(1.0, 0.0, 5.0))
    run_dear = exact(1.5, transition_weight=0.0, label_cost=(0.0, 1.0, 5.0))
    fast = path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, walk_dear)
    slow = path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, run_dear)
    assert [NAMES[e] for e in fast.edges][:2] == ["to-run", "run"]
    assert all(LABELS[arrays["edge_label"][e]] == "walk" for e in slow.edges)


def test_label_costs_ignore_names_the_graph_does_not_have():
    assert label_costs(LABELS, {"jump": 5.0, "stop": 2.0}) == (0.0, 0.0, 2.0)


def test_steering_prices_standing_and_every_action_but_walking_and_running():
    labels = ["walk", "stand", "crouch", "turn", "other", "run", "jump"]
    assert steering_label_costs(labels) == (0, 1, 1, 1, 1, 0, 1)
    assert steering_label_costs(labels, allow_stop=True) == (0, 0, 1, 1, 1, 0, 1)


def test_steering_label_costs_price_what_is_not_wanted():
    labels = ["jump", "stop", "walk", "run"]
    assert steering_label_costs(labels) == (1.0, 1.0, 0.0, 0.0)
    assert steering_label_costs(labels, run=True, allow_jump=True, cost=2.0) == (0, 2, 2, 0)
    graph = toy_graph()
    w = exact(1.0, label_cost=steering_label_costs(LABELS, run=True))
    result = steer_search(graph, 2, (0.0, 0.0, 0.0), 0.0, w)  # from standing
    assert [NAMES[e] for e in result.edges][:3] == ["start", "to-run", "run"]


def test_transition_weight_prices_transitions():
    graph = toy_graph()
    arrays = graph.arrays
    path = np.array([[0.0, 0.0], [0.0, 10.0]])
    free = exact(1.0, transition_weight=0.0)
    dear = exact(1.0, transition_weight=100.0)
    a = path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, free)
    b = path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, dear)
    assert b.cost >= a.cost
    assert all(arrays["edge_cost"][e] == 0 for e in b.edges)


def test_target_holds_at_the_path_end():
    graph = toy_graph()
    arrays = graph.arrays
    path = np.array([[0.0, 0.0], [0.0, 0.6]])  # two walking edges long
    w = exact(1.0)
    # walking on past the end: sample i of edge 3 and 4 is (0.3 i / S + 0.6 * (k - 2)) past it
    over = np.concatenate([0.3 * np.arange(1, S + 1) / S, 0.3 + 0.3 * np.arange(1, S + 1) / S])
    expected = float(np.sum(over**2)) * DUR / S
    straight = [edge("straight")] * 4
    assert walk_cost(graph, (0.0, 0.0, 0.0), straight, path, 0.0, w) == pytest.approx(expected)
    # the kernel's closed form and loop agree with that, via the optimum over a short path
    brute = min(walk_cost(graph, (0, 0, 0), wk, path, 0.0, w) for wk in walks(arrays, 0, 1.0))
    assert path_search(graph, 0, (0.0, 0.0, 0.0), path, 0.0, w).cost == pytest.approx(brute)


def test_standing_still_on_the_path_costs_nothing():
    # the target moves by the distance walked, so stopping is free unless labels price it:
    # this is why a controller gives 'stop' a label cost while the player wants to move
    graph = toy_graph()
    path = np.array([[0.0, 0.0], [0.0, 5.0]])
    free = path_search(graph, 2, (0.0, 0.0, 0.0), path, 0.0, exact(1.0))
    assert [NAMES[e] for e in free.edges] == ["stand"] * 4 and free.cost == 0.0
    priced = exact(1.0, label_cost=label_costs(LABELS, {"stop": 1.0}))
    moving = path_search(graph, 2, (0.0, 0.0, 0.0), path, 0.0, priced)
    assert NAMES[moving.edges[0]] == "start"


def test_tiny_budget_returns_a_valid_walk():
    graph = toy_graph()
    arrays = graph.arrays
    ticks = itertools.count()

    def clock() -> float:  # every reading is a second later: the budget is over at once
        return float(next(ticks))

    w = SearchWeights(horizon_s=1.5, budget_s=1e-6)
    result = steer_search(graph, 0, (0.0, 0.0, 0.0), 1.0, w, clock=clock)
    assert not result.optimal
    assert result.expanded >= 1
    assert len(result.edges) >= 1
    assert is_walk(arrays, 0, result.edges)


def test_max_expansions_gives_the_same_walk_every_time():
    graph = toy_graph()
    arrays = graph.arrays
    w = SearchWeights(horizon_s=2.0, budget_s=math.inf, max_expansions=40, label_cost=(0, 0, 1))
    first = steer_search(graph, 0, (0.0, 0.0, 0.0), 2.0, w)
    again = steer_search(graph, 0, (0.0, 0.0, 0.0), 2.0, w)
    assert first.expanded == again.expanded == 40
    assert first.edges == again.edges and first.cost == again.cost
    assert first.complete and is_walk(arrays, 0, first.edges)


def test_an_incumbent_bounds_the_search_from_the_start():
    graph = toy_graph()
    w = exact(1.5)
    best = steer_search(graph, 0, (0.0, 0.0, 0.0), 1.2, w)
    warm = steer_search(graph, 0, (0.0, 0.0, 0.0), 1.2, w, incumbent=best.edges)
    assert warm.cost == pytest.approx(best.cost) and warm.edges == best.edges
    assert warm.expanded <= best.expanded


def test_top_speed_is_the_fastest_edge():
    assert top_speed(toy_graph()) == pytest.approx(0.6 / DUR, rel=1e-5)


def test_the_same_graph_built_twice_gives_the_same_result_and_keeps_its_tables():
    graph = toy_graph()
    w = exact(1.0)
    a = steer_search(graph, 0, (0.0, 0.0, 0.0), 0.7, w)
    b = steer_search(toy_graph(), 0, (0.0, 0.0, 0.0), 0.7, w)
    assert a.edges == b.edges and a.cost == pytest.approx(b.cost)
    assert edge_tables(graph) is edge_tables(graph)  # built once per graph


def test_bad_input_is_rejected():
    graph = toy_graph()
    with pytest.raises(ValueError, match="start_node"):
        steer_search(graph, 7, (0.0, 0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="start_pose"):
        path_search(graph, 0, (0.0, 0.0), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="path"):
        path_search(graph, 0, (0.0, 0.0, 0.0), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="label_cost"):
        SearchWeights(label_cost=(0.0, -1.0))
    with pytest.raises(ValueError, match="horizon_s"):
        SearchWeights(horizon_s=0.0)


def test_a_heading_weight_makes_steering_end_facing_the_wanted_way(default_graph):
    """The terminal heading cost only adds to complete walks, so the optimum under it ends
    closer to the wanted heading than without it."""
    from motiongraph.runtime.search import SearchWeights, steer_search

    graph = default_graph
    a = graph.arrays
    errors = []
    for hw in (0.0, 50.0):
        w = SearchWeights(horizon_s=0.8, budget_s=math.inf, max_expansions=20000,
                          heading_weight=hw)
        total = 0.0
        for node in range(0, graph.num_nodes, max(1, graph.num_nodes // 15)):
            r = steer_search(graph, node, (0.0, 0.0, 0.0), math.radians(90), w)
            pose = np.zeros(3)
            for e in r.edges:
                pose = planar.compose(pose, a["edge_delta"][e])
            total += abs(float(planar.wrap(pose[0] - math.radians(90))))
        errors.append(total)
    assert errors[1] < errors[0]


# ----------------------------------------------------------------------------- bounds and order


def _cheapest_base(arrays, base, node: int, more_than: float) -> float:
    """Brute force: the least sum of ``base`` over walks from ``node`` lasting more than
    ``more_than`` seconds (the toy edges all last DUR)."""
    ptr, dst = arrays["node_edge_ptr"], arrays["edge_dst"]
    best = math.inf
    stack = [(node, 0.0, 0.0)]
    while stack:
        n, t, c = stack.pop()
        for e in range(ptr[n], ptr[n + 1]):
            t1, c1 = t + DUR, c + base[e]
            if t1 > more_than + 1e-9:
                best = min(best, c1)
            else:
                stack.append((int(dst[e]), t1, c1))
    return best


def test_base_costs_still_to_pay_are_the_brute_force_minimum():
    graph = toy_graph()
    w = exact(1.0, transition_weight=0.3, label_cost=(0.0, 0.5, 2.0))
    base = edge_base_costs(graph, w)
    to_go = edge_base_to_go(graph, w)
    assert to_go.inv_step == pytest.approx(1.0 / DUR)
    for node in range(graph.num_nodes):
        for k in range(to_go.stride):
            want = _cheapest_base(graph.arrays, base, node, k * DUR)
            assert to_go.cost[node * to_go.stride + k] == pytest.approx(want, rel=1e-5)
            assert to_go.cost[node * to_go.stride + k] <= want


def test_base_to_go_rounds_edge_durations_up_to_steps_of_the_shortest():
    # node 0: a 0.1 s loop costing 1 and a free 0.25 s edge to node 1, whose only exit is
    # a 0.1 s loop costing 5. The 0.25 s edge counts as 3 steps of 0.1 s (rounded up).
    base = np.array([1.0, 0.0, 5.0])
    to_go = base_to_go(base, np.array([0, 1, 1]), np.array([0, 2, 3]),
                       np.array([0.1, 0.25, 0.1]), 0.3)
    table = np.asarray(to_go.cost).reshape(2, to_go.stride)
    assert table[1] == pytest.approx([5.0, 10.0, 15.0, 20.0], rel=1e-5)
    # up to 0.3 s left the free edge alone is enough; more than 0.3 s takes the loop
    # once and then the free edge (0.35 s for 1), cheaper than the free edge and node 1's
    # loop (5)
    assert table[0] == pytest.approx([0.0, 0.0, 0.0, 1.0], rel=1e-5)


@pytest.mark.parametrize("heading_deg", [0.0, 60.0, 135.0, -100.0, 180.0])
def test_bounds_and_best_first_order_keep_the_exhaustive_optimum(default_graph, heading_deg):
    """On the bundled graph, with the controller's label costs and from nodes of every
    kind, the pruned search ends at the exhaustive search's cost: its lower bounds (the
    base costs still to pay, the lag behind the target) never cut the optimum."""
    graph = default_graph
    w = exact(0.7, label_cost=steering_label_costs(graph.labels), transition_weight=0.1)
    for node in range(0, graph.num_nodes, graph.num_nodes // 6):
        pose = (0.4, 1.0, -2.0)
        pruned = steer_search(graph, node, pose, math.radians(heading_deg), w)
        full = steer_search(graph, node, pose, math.radians(heading_deg), w, prune=False)
        assert pruned.optimal and full.optimal
        assert pruned.cost == pytest.approx(full.cost, rel=1e-9, abs=1e-12)
        assert pruned.expanded <= full.expanded


def test_prepare_builds_the_tables_a_search_reads():
    graph = toy_graph()
    w = exact(1.0, label_cost=(0.0, 1.0, 1.0))
    search_prepare(graph, w)

    def not_again(g: MotionGraph) -> None:
        raise AssertionError("built again")

    key = ("search_base_to_go", w.transition_weight, w.label_cost, w.horizon_s)
    table = graph.derived(key, not_again)
    assert graph.derived("edge_tables", not_again) is edge_tables(graph)
    steer_search(graph, 0, (0.0, 0.0, 0.0), 0.5, w)
    assert edge_base_to_go(graph, w) is table
