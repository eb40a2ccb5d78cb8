"""The steering policy's value iteration (motiongraph.build.policy) on hand-made graphs
whose best edge is known, and against the search's own cost."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.build.policy import SteerCosts, bake_policies, policy_arrays, solve_steering
from motiongraph.core.errors import BuildError
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.policy import PolicySet
from motiongraph.runtime.search import SearchWeights, steer_ray, walk_cost
from tests.runtime.toygraph import toy_arrays_and_meta

FPS, WINDOW = 32.0, 8  # every toy edge lasts 0.25 s
S = 4  # samples per edge
STEP = 0.25  # metres per edge (1 m/s)


def straight() -> tuple[np.ndarray, np.ndarray]:
    """Samples and delta of an edge walking 0.25 m straight ahead."""
    k = np.arange(1, S + 1) / S
    return np.stack([0 * k, STEP * k], 1), np.array([0.0, 0.0, STEP])


def sidestep(turn: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples and delta of an edge walking 0.25 m toward ``turn`` (radians) and ending
    facing it."""
    k = np.arange(1, S + 1) / S
    d = np.array([math.sin(turn), math.cos(turn)])
    return STEP * k[:, None] * d, np.array([turn, *(STEP * d)])


def fork_graph() -> MotionGraph:
    """Node 0: a straight edge (0) and one that turns +90° (1), both to node 1; node 1: a
    straight edge back to node 0 (2). No transition costs."""
    edges = [straight(), sidestep(math.pi / 2), straight()]
    arrays, meta = toy_arrays_and_meta(
        [0, 0, 1], [1, 1, 0], np.stack([e[0] for e in edges]), np.stack([e[1] for e in edges]),
        ["walk"], [0, 0, 0], [0.0, 0.0, 0.0], fps=FPS, window=WINDOW)
    return MotionGraph.from_arrays(arrays, meta)


def ring_graph(n: int = 8) -> MotionGraph:
    """A ring of n nodes, each with one edge to the next that turns 2π/n (out-degree 1: the
    walk is forced, so the policy's value is that walk's cost)."""
    edges = [sidestep(2 * math.pi / n) for _ in range(n)]
    arrays, meta = toy_arrays_and_meta(
        list(range(n)), [(i + 1) % n for i in range(n)], np.stack([e[0] for e in edges]),
        np.stack([e[1] for e in edges]), ["walk"], [0] * n, [0.05] * n, fps=FPS, window=WINDOW)
    return MotionGraph.from_arrays(arrays, meta)


def test_the_fork_goes_straight_for_a_heading_ahead_and_turns_for_one_to_the_side():
    g = fork_graph()
    pol = solve_steering(g.arrays, g.fps, SteerCosts(0.1, (), 1.0, 0.0, bins=8))
    ahead, left = 0, 2  # bins of 0 and +90° (8 bins of 45°)
    assert np.argmin(pol.q[:2, ahead]) == 0
    assert np.argmin(pol.q[:2, left]) == 1
    # walking on the ray costs nothing: straight on for a heading ahead, and the turning
    # branch (then straight on) for a heading to the side
    assert pol.q[0, ahead] == pytest.approx(0.0, abs=1e-7)
    assert pol.q[1, left] == pytest.approx(0.0, abs=1e-7)
    # the straight branch with the ray to the side: on, back to node 0, and the turn there
    g_w = SearchWeights(transition_weight=0.1, horizon_s=1.0)
    pose = np.zeros(3)
    ray = steer_ray(g, pose, math.pi / 2, 1.0)
    assert float(pol.q[0, left]) == pytest.approx(walk_cost(g, pose, [0, 2, 1, 2], ray, 0.0,
                                                            g_w), rel=1e-5)
    assert walk_cost(g, pose, [0, 2, 1, 2], ray, 0.0, g_w) < walk_cost(g, pose, [0, 2, 0, 2],
                                                                       ray, 0.0, g_w)


def test_the_policy_value_of_a_forced_walk_is_the_search_cost_of_that_walk():
    g = ring_graph(8)
    costs = SteerCosts(0.1, (), 1.0, 0.0, bins=32)  # bins on multiples of the 45° turns
    pol = solve_steering(g.arrays, g.fps, costs)
    w = SearchWeights(transition_weight=0.1, horizon_s=1.0)
    walk = [(k % 8) for k in range(4)]  # 4 edges of 0.25 s fill the 1 s horizon
    for b in (0, 4, 8, 16, 27):
        heading = 2 * math.pi * b / 32
        pose = np.array([0.0, 0.0, 0.0])
        ray = steer_ray(g, pose, heading, 1.0)
        assert float(pol.q[0, b]) == pytest.approx(walk_cost(g, pose, walk, ray, 0.0, w),
                                                   rel=1e-5, abs=1e-6)


def test_an_edge_that_outlasts_the_horizon_counts_only_its_samples_within_it():
    g = ring_graph(8)
    pol = solve_steering(g.arrays, g.fps, SteerCosts(0.0, (), 0.125, 0.0, bins=8))
    # 0.125 s of a 0.25 s edge: its first 2 of 4 samples, 0.0625 s each; with the ray 90°
    # off the edge's direction (45° off, bin 6 is -90°: 135° between them) the error is
    # |p − a w|² = (2 a sin(67.5°))² at a = 0.0625 k
    a = STEP * np.arange(1, 3) / S
    expect = float(np.sum((2 * a * math.sin(math.radians(67.5))) ** 2) * 0.0625)
    assert float(pol.q[0, 6]) == pytest.approx(expect, rel=1e-5)


def test_label_costs_price_an_edge_by_its_seconds():
    edges = [straight(), straight(), straight()]
    arrays, meta = toy_arrays_and_meta(
        [0, 0, 1], [1, 1, 0], np.stack([e[0] for e in edges]), np.stack([e[1] for e in edges]),
        ["walk", "stop"], [0, 1, 0], [0.0, 0.0, 0.0], fps=FPS, window=WINDOW)
    g = MotionGraph.from_arrays(arrays, meta)
    pol = solve_steering(g.arrays, g.fps, SteerCosts(0.1, (0.0, 2.0), 1.0, 0.0, bins=8))
    # the priced edge costs 2 m²/s for its 0.25 s more than the same edge unpriced
    assert float(pol.q[1, 0] - pol.q[0, 0]) == pytest.approx(0.5, rel=1e-6)


def test_the_solve_leaves_the_next_choices_for_the_time_left():
    g = fork_graph()
    pol = solve_steering(g.arrays, g.fps, SteerCosts(0.1, (), 1.0, 0.0, bins=8))
    assert pol.act.shape == (33, 2, 8)  # 32 frames of 1/32 s, frames 0..32
    # at node 0 with the whole horizon left: straight ahead for bin 0, turn for bin 2
    assert pol.act[32, 0, 0] == 0 and pol.act[32, 0, 2] == 1
    assert np.all(pol.act[:, 1] == 0)  # node 1 has one way out


def test_policy_arrays_name_each_policy_and_count_their_bytes():
    g = fork_graph()
    arrays, meta = bake_policies(g.arrays, g.fps, {"walk": SteerCosts(0.1, (), 1.0, 0.0, 8)})
    assert sorted(arrays) == ["policy_walk_act", "policy_walk_q"]
    assert arrays["policy_walk_q"].shape == (3, 8) and arrays["policy_walk_act"].shape == (33, 2, 8)
    assert meta["bytes"] == sum(a.nbytes for a in arrays.values())
    assert meta["steer"]["walk"]["bins"] == 8 and meta["steer"]["walk"]["horizon_s"] == 1.0
    with pytest.raises(BuildError, match="lower-case"):
        policy_arrays({"Walk": solve_steering(g.arrays, g.fps, SteerCosts(0.1, bins=8))})


def test_bad_policy_weights_are_one_build_error():
    with pytest.raises(BuildError, match="at least 4 heading bins"):
        SteerCosts(0.1, bins=2)
    with pytest.raises(BuildError, match="finite"):
        SteerCosts(-1.0)


def test_a_baked_policy_is_what_the_runtime_chooses_by():
    g = fork_graph()
    arrays, meta = bake_policies(g.arrays, g.fps, {"walk": SteerCosts(0.1, (), 1.0, 0.0, 8)})
    g2 = MotionGraph.from_arrays({**g.arrays, **arrays}, {**g.meta, "policies": meta})
    pols = PolicySet.of(g2)
    tab = pols.for_weights(SearchWeights(transition_weight=0.1, horizon_s=1.0))
    assert tab is not None
    assert pols.for_weights(SearchWeights(transition_weight=0.2, horizon_s=1.0)) is None
    assert pols.choose(tab, 0, 0.0) == 0
    assert pols.choose(tab, 0, math.pi / 2) == 1
    # between bins the values are interpolated: +80° is nearer the turn's side
    assert pols.choose(tab, 0, math.radians(80)) == 1
    assert pols.walk(tab, 0, 0.0, math.pi / 2) == [1, 2, 0, 2]
