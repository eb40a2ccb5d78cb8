"""Baked steering policies at run time: stored in the graph file, chosen by the navigator,
and agreeing with the exhaustive search on the bundled graph."""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import replace

import numpy as np
import pytest

from motiongraph.build.policy import SteerCosts, bake_policies
from motiongraph.core.errors import GraphFileError
from motiongraph.core.graphfile import write_graph_file
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.control.steerpolicy import steering_weight_sets
from motiongraph.runtime.controller import Command, Controller
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.policy import PolicySet, has_policies
from motiongraph.runtime.search import steer_search


@pytest.fixture(scope="module")
def with_policies(bare_graph):
    """The bundled graph's steering policies, solved here (32 bins)."""
    sets = {k: SteerCosts(w.transition_weight, w.label_cost, w.horizon_s, w.heading_weight, 32)
            for k, w in steering_weight_sets(bare_graph).items()}
    arrays, meta = bake_policies(bare_graph.arrays, bare_graph.fps, sets)
    return arrays, meta


@pytest.fixture(scope="module")
def policy_graph(bare_graph, with_policies):
    arrays, meta = with_policies
    return MotionGraph.from_arrays({**bare_graph.arrays, **arrays},
                                   {**bare_graph.meta, "policies": meta})


def test_the_policy_picks_the_exhaustive_searchs_first_edge_in_most_states(policy_graph):
    g = policy_graph
    w = steering_weight_sets(g)["walk"]
    pols = PolicySet.of(g)
    tab = pols.for_weights(w)
    assert tab is not None
    rng = np.random.default_rng(7)
    full = replace(w, budget_s=math.inf, max_expansions=10**8)
    agree, n = 0, 30
    for _ in range(n):
        node = int(rng.integers(g.num_nodes))
        pose = np.array([rng.uniform(-np.pi, np.pi), 0.0, 0.0])
        heading = float(rng.uniform(-np.pi, np.pi))
        best = steer_search(g, node, pose, heading, full)
        agree += pols.choose(tab, node, heading - pose[0]) == best.edges[0]
    # 29 of 30 with this seed (97 %); the rest are near ties between bins
    assert agree >= 0.85 * n


def test_policies_survive_the_graph_file_and_old_files_have_none(tmp_path, bare_graph,
                                                                 with_policies):
    arrays, meta = with_policies
    path = tmp_path / "p.bin"
    write_graph_file(path, {**bare_graph.arrays, **arrays},
                     {**bare_graph.meta, "policies": meta})
    g = MotionGraph.load(path)
    assert g.meta["format_version"] == 2 and has_policies(g)
    assert [t.name for t in PolicySet.of(g).tables] == ["run", "walk"]
    np.testing.assert_array_equal(g.arrays["policy_walk_q"], arrays["policy_walk_q"])
    # a format-1 file (the same graph without policies, its version field set back to 1)
    old = tmp_path / "old.bin"
    write_graph_file(old, dict(bare_graph.arrays), dict(bare_graph.meta))
    data = bytearray(old.read_bytes())
    data[8:12] = struct.pack("<I", 1)
    data[-4:] = struct.pack("<I", zlib.crc32(bytes(data[:-4])))
    old.write_bytes(bytes(data))
    g1 = MotionGraph.load(old)
    assert g1.meta["format_version"] == 1 and not has_policies(g1)


def test_a_policy_that_names_an_edge_a_node_lacks_is_refused(bare_graph, with_policies):
    arrays, meta = with_policies
    act = arrays["policy_walk_act"].copy()
    act[5, 0, 0] = 200
    with pytest.raises(GraphFileError, match="policy_walk_act names an out-edge"):
        MotionGraph.from_arrays({**bare_graph.arrays, **arrays, "policy_walk_act": act},
                                {**bare_graph.meta, "policies": meta})
    with pytest.raises(GraphFileError, match="no array 'policy_run_q'"):
        MotionGraph.from_arrays({**bare_graph.arrays, **{k: v for k, v in arrays.items()
                                                            if k != "policy_run_q"}},
                                {**bare_graph.meta, "policies": meta})


def test_the_baked_weights_are_the_navigators_own(default_graph):
    ctl = Controller(default_graph)
    sets = steering_weight_sets(default_graph, ctl.params)
    assert ctl.navigator._weights() == sets["walk"]
    ctl.intent.running = True
    assert ctl.navigator._weights() == sets["run"]
    assert sets["walk"] != sets["run"]


def _steer_left(graph, control: str, seconds: float = 2.0) -> Controller:
    ctl = Controller(graph, ControllerParams(control=control))
    for _ in range(round(seconds * 60)):
        ctl.step(1 / 60, Command(frozenset({"left"}), None, 0.0))
    return ctl


def test_policy_control_queues_the_policys_walk_and_turns(policy_graph):
    ctl = _steer_left(policy_graph, "policy")
    nav = ctl.navigator
    assert nav.policy is not None and nav.policy.last_decision_ms > 0
    node, pose = ctl.playhead.end_state()
    tab = nav.policy.table(nav._weights())
    expect = PolicySet.of(policy_graph).walk(tab, node, float(pose[0]), nav.wanted_heading(),
                                            max_edges=ctl.params.prefetch_edges + 1)
    nav.steer()
    assert ctl.playhead.queue == expect
    # "left" wants +90°: after 2 s the character faces within 15° of it
    assert abs((math.degrees(ctl.pose.heading) - 90 + 180) % 360 - 180) <= 15


def test_search_control_never_reads_the_policy_and_hybrid_refines_it(policy_graph):
    assert _steer_left(policy_graph, "search", 0.5).navigator.policy is None
    ctl = _steer_left(policy_graph, "hybrid", 2.0)
    assert abs((math.degrees(ctl.pose.heading) - 90 + 180) % 360 - 180) <= 15


def test_weights_without_a_baked_policy_and_graphs_without_policies_search(policy_graph,
                                                                             bare_graph):
    ctl = Controller(policy_graph, ControllerParams(control="policy"))
    action = policy_graph.label_index("sneak")
    assert ctl.navigator.policy.table(ctl.navigator._weights(action)) is None
    # no policies: steering searches, and still turns
    ctl = _steer_left(bare_graph, "policy")
    assert ctl.navigator.policy.last_decision_ms == 0.0
    assert abs((math.degrees(ctl.pose.heading) - 90 + 180) % 360 - 180) <= 15
