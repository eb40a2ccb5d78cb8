"""mginfo's per-label reachability and its GraphML export."""

from __future__ import annotations

import json
import subprocess
import sys

import networkx as nx
import numpy as np
import pytest

from motiongraph.cli.info import graph_summary, main
from motiongraph.cli.nx_graph import label_reachability, to_networkx


def run_info(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "motiongraph.cli.info", *args],
                          capture_output=True, text=True, timeout=300)


def test_graphml_reads_back_with_the_graphs_nodes_edges_and_attributes(tmp_path,
                                                                       default_graph_path,
                                                                       default_graph):
    out = tmp_path / "graph.graphml"
    done = run_info(str(default_graph_path), "--graphml", str(out))
    assert done.returncode == 0, done.stderr
    back = nx.read_graphml(out, force_multigraph=True)
    g = default_graph
    assert back.number_of_nodes() == g.num_nodes
    assert back.number_of_edges() == g.num_edges
    node = back.nodes["0"]
    assert node["frame"] == int(g.arrays["node_frame"][0])
    assert node["label"] in g.labels and node["clip"]
    kinds = {d["kind"] for _, _, d in back.edges(data=True)}
    assert kinds == {"clip", "transition"}
    _, _, data = next(iter(back.edges(data=True)))
    assert set(data) >= {"kind", "label", "cost", "duration", "turn"}
    assert data["duration"] > 0.0 and np.isfinite(data["turn"])


@pytest.mark.parametrize("bad", ["missing/graph.graphml", "."])
def test_a_bad_graphml_path_is_one_line_and_exit_2(tmp_path, default_graph_path, bad):
    out = tmp_path / bad
    done = run_info(str(default_graph_path), "--graphml", str(out))
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mginfo: error: --graphml")
    assert not (tmp_path / "missing").exists()


def test_reachability_is_in_json_and_text_next_to_the_old_keys(default_graph_path,
                                                               default_graph, capsys):
    info = graph_summary(str(default_graph_path))
    reach = info["label_reachability"]
    assert set(reach) == set(info["labels"])
    for lab, r in reach.items():
        assert r["from_every_node"] is True  # the bundled graph is strongly connected
        assert r["nodes_reaching"] == info["nodes"]
        assert r["edges"] > 0 and r["max_edges_to_reach"] >= 1
        assert sorted(r["reached_from_labels"]) == sorted(info["labels"])
        assert info["labels"][lab]["reachable"]
    assert sum(r["edges"] for r in reach.values()) == info["edges"]
    assert main([str(default_graph_path)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[1].endswith("strongly connected: yes")
    # the takeoff switches, among the transitions
    switches = int(default_graph.arrays["trans_switch"].sum())
    assert info["takeoff_switches"] == switches > 0
    assert f"transitions ({switches} of them takeoff switches)" in text[1]
    assert sum(line.startswith("  reach ") for line in text) == len(reach)
    assert main([str(default_graph_path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["label_reachability"] == reach


def test_reachability_of_a_dead_end_label_counts_only_the_nodes_before_it():
    # 0 → 1 → 2 (walk), 2 → 3 (run); nothing leaves 3
    g = nx.MultiDiGraph()
    for n, lab in enumerate(["walk", "walk", "walk", "run"]):
        g.add_node(n, label=lab)
    g.add_edge(0, 1, label="walk")
    g.add_edge(1, 2, label="walk")
    g.add_edge(2, 3, label="run")
    reach = label_reachability(g, ["walk", "run", "jump"])
    assert reach["run"] == {"edges": 1, "nodes_reaching": 3, "from_every_node": False,
                            "max_edges_to_reach": 2, "reached_from_labels": ["walk"]}
    assert reach["walk"]["nodes_reaching"] == 2 and reach["walk"]["max_edges_to_reach"] == 0
    assert reach["walk"]["reached_from_labels"] == []
    assert reach["jump"] == {"edges": 0, "nodes_reaching": 0, "from_every_node": False,
                             "max_edges_to_reach": None, "reached_from_labels": []}


def test_to_networkx_keeps_edge_indices_as_keys(default_graph):
    g = to_networkx(default_graph)
    e = 5
    a = default_graph.arrays
    data = g.edges[int(a["edge_src"][e]), int(a["edge_dst"][e]), e]
    assert data["cost"] == pytest.approx(float(a["edge_cost"][e]))
    assert data["turn"] == pytest.approx(float(a["edge_delta"][e, 0]))
