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


def _random_graph(seed: int, n_nodes: int = 7, bins: int = 8) -> dict[str, np.ndarray]:
    """The arrays the solve reads of a random graph: out-degrees 1 to 4 in no order, edges
    of 1, 2, 3, 5 and 40 frames at FPS (one outlasts the horizon), S samples each."""
    rng = np.random.default_rng(seed)
    degree = rng.permutation(np.resize([1, 2, 3, 4], n_nodes))
    src = np.repeat(np.arange(n_nodes), degree)
    n_edges = len(src)
    dst = rng.integers(0, n_nodes, n_edges)
    frames = rng.choice([1, 2, 3, 5, 40], n_edges)
    steps = rng.normal([0.0, 0.3], 0.15, (n_edges, S, 2)) * (frames / FPS)[:, None, None]
    samples = np.cumsum(steps, axis=1)
    turn = rng.uniform(-1.0, 1.0, n_edges)
    return {"node_edge_ptr": np.searchsorted(src, np.arange(n_nodes + 1)),
            "edge_src": src, "edge_dst": dst, "edge_cost": rng.uniform(0, 0.1, n_edges),
            "edge_label": rng.integers(0, 2, n_edges), "edge_samples": samples,
            "edge_delta": np.column_stack([turn, samples[:, -1]]),
            "edge_duration": frames / FPS}


def _solve_edge_by_edge(arrays: dict[str, np.ndarray], fps: float, c: SteerCosts):
    """The backup of the module docstring written directly, one edge at a time: the error
    ``Σ ‖p_k − a_k w‖² dt`` over the samples within τ, and for an edge that ends before τ
    the next node's value and gradient interpolated at ``θ − Δ`` and moved by the offset
    at the edge's end. Returns q (E, B), g (E, B, 2) at the full horizon and act."""
    ptr, dst = arrays["node_edge_ptr"], arrays["edge_dst"]
    samples, turn = arrays["edge_samples"], arrays["edge_delta"][:, 0]
    n_nodes, n_edges, n_samp = len(ptr) - 1, len(dst), samples.shape[1]
    frames = np.rint(arrays["edge_duration"] * fps).astype(int)
    base = (c.transition_weight * arrays["edge_cost"]
            + np.array(c.label_cost)[arrays["edge_label"]] * arrays["edge_duration"])
    horizon = math.ceil(c.horizon_s * fps - 1e-6)
    theta = 2 * np.pi * np.arange(c.bins) / c.bins
    w = np.column_stack([np.sin(theta), np.cos(theta)])  # (B, 2)
    value = np.zeros((horizon + 1, n_nodes, c.bins), np.float32)
    grad = np.zeros((horizon + 1, n_nodes, c.bins, 2), np.float32)
    act = np.zeros((horizon + 1, n_nodes, c.bins), int)
    for tau in range(1, horizon + 1):
        q, g = np.zeros((n_edges, c.bins)), np.zeros((n_edges, c.bins, 2))
        for e in range(n_edges):
            p = samples[e]
            arc = np.cumsum(np.linalg.norm(np.diff(np.vstack([[0, 0], p]), axis=0), axis=1))
            dt = arrays["edge_duration"][e] / n_samp
            m = min(n_samp, int((tau * n_samp + 1e-6) // frames[e]))
            r = p[:m, None, :] - arc[:m, None, None] * w[None]  # (m, B, 2)
            q[e] = dt * np.sum(r**2, axis=(0, 2)) + base[e]
            g[e] = 2 * dt * r.sum(axis=0)
            if frames[e] >= tau:
                q[e] += c.heading_weight * (1 - np.cos(theta - turn[e]))
                continue
            left = tau - frames[e]
            f = np.mod(theta - turn[e], 2 * np.pi) * c.bins / (2 * np.pi)
            i0 = np.floor(f).astype(int)
            t = (f - i0)[:, None]
            i0 %= c.bins
            v_next = (value[left, dst[e], i0] * (1 - t[:, 0])
                      + value[left, dst[e], (i0 + 1) % c.bins] * t[:, 0])
            g_next = grad[left, dst[e], i0] * (1 - t) + grad[left, dst[e], (i0 + 1) % c.bins] * t
            end = p[-1] - arc[-1] * w  # (B, 2), in this edge's start frame
            cs, sn = math.cos(turn[e]), math.sin(turn[e])
            end_next = np.column_stack([end[:, 0] * cs - end[:, 1] * sn,
                                        end[:, 0] * sn + end[:, 1] * cs])
            q[e] += (v_next + np.sum(g_next * end_next, axis=1)
                     + left / fps * np.sum(end**2, axis=1))
            h = g_next + 2 * left / fps * end_next
            g[e] += np.column_stack([h[:, 0] * cs + h[:, 1] * sn, -h[:, 0] * sn + h[:, 1] * cs])
        for n in range(n_nodes):
            out = slice(ptr[n], ptr[n + 1])
            act[tau, n] = np.argmin(q[out], axis=0)
            value[tau, n] = q[out][act[tau, n], np.arange(c.bins)]
            grad[tau, n] = g[out][act[tau, n], np.arange(c.bins)]
    return q, g, act


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_vectorised_solve_equals_the_backup_written_edge_by_edge(seed):
    arrays = _random_graph(seed)
    costs = SteerCosts(0.5, (0.0, 0.3), 0.5, 0.2, bins=8)  # 16 frames of horizon
    pol = solve_steering(arrays, FPS, costs)
    q, g, act = _solve_edge_by_edge(arrays, FPS, costs)
    assert pol.act.shape == act.shape
    np.testing.assert_allclose(pol.q, q, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(pol.g, g, rtol=1e-4, atol=1e-5)
    # choices agree wherever the best edge wins by more than rounding
    ptr = arrays["node_edge_ptr"]
    agree = total = 0
    for n in range(len(ptr) - 1):
        if ptr[n + 1] - ptr[n] > 1:
            total += act[1:, n].size
            agree += np.sum(pol.act[1:, n] == act[1:, n])
    assert total > 0 and agree == total


def test_among_equal_edges_the_first_is_chosen_at_every_step():
    arrays = _random_graph(3)
    ptr = arrays["node_edge_ptr"]
    node = int(np.argmax(np.diff(ptr)))  # a node of out-degree 4: copy its first edge
    first = ptr[node]
    for key in ("edge_dst", "edge_cost", "edge_label", "edge_samples", "edge_delta",
                "edge_duration"):
        arrays[key][first + 1 : ptr[node + 1]] = arrays[key][first]
    pol = solve_steering(arrays, FPS, SteerCosts(0.5, (0.0, 0.3), 0.5, 0.0, bins=8))
    assert np.all(pol.act[1:, node] == 0)
    assert np.all(pol.q[first : ptr[node + 1]] == pol.q[first])


def test_relabelling_the_nodes_permutes_the_solved_tables():
    # the solve reorders edges internally; relabelling the nodes must permute its answer
    arrays = _random_graph(4)
    costs = SteerCosts(0.5, (0.0, 0.3), 0.5, 0.0, bins=8)
    pol = solve_steering(arrays, FPS, costs)
    ptr = arrays["node_edge_ptr"]
    n_nodes = len(ptr) - 1
    perm = np.random.default_rng(5).permutation(n_nodes)  # new id of each node
    inv = np.argsort(perm)
    edge_order = np.concatenate([np.arange(ptr[o], ptr[o + 1]) for o in inv])
    moved = {k: v[edge_order] for k, v in arrays.items() if k.startswith("edge_")}
    moved["edge_src"] = perm[arrays["edge_src"]][edge_order]
    moved["edge_dst"] = perm[arrays["edge_dst"]][edge_order]
    moved["node_edge_ptr"] = np.searchsorted(moved["edge_src"], np.arange(n_nodes + 1))
    pol2 = solve_steering(moved, FPS, costs)
    assert pol2.q.tobytes() == pol.q[edge_order].tobytes()
    assert pol2.act.tobytes() == pol.act[:, inv].tobytes()


def test_a_node_without_out_edges_is_one_build_error():
    arrays = _random_graph(0)
    n_nodes = len(arrays["node_edge_ptr"]) - 1
    arrays["node_edge_ptr"] = np.append(arrays["node_edge_ptr"], arrays["node_edge_ptr"][-1])
    arrays["edge_dst"][0] = n_nodes  # the new node, which has no way out
    with pytest.raises(BuildError, match=f"node {n_nodes} has none"):
        solve_steering(arrays, FPS, SteerCosts(0.5, (0.0, 0.3), 0.5, 0.0, bins=8))
