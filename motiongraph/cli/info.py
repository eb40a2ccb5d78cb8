"""``mginfo``: print what a graph file holds."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from motiongraph.cli.common import ToolParser, run_cli
from motiongraph.core.atomic import check_output_path

if TYPE_CHECKING:
    from motiongraph.runtime.graph import MotionGraph


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mginfo."""
    p = ToolParser(prog="mginfo", description="Summarise a motion graph file.")
    p.add_argument("graph", help="graph file written by mgbuild")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.add_argument("--graphml", metavar="OUT",
                   help="also write the graph as GraphML (for Gephi or networkx)")
    return p


def graph_summary(path: str, graphml: str | None = None) -> dict:
    """The summary of a graph file as a JSON-serialisable dict.

    Parameters
    ----------
    path : str
        Graph file.
    graphml : str, optional
        Also write the graph as GraphML here (see :mod:`motiongraph.cli.nx_graph`).

    Returns
    -------
    dict
        The counts and build metadata of the file, ``label_reachability`` (see
        :func:`motiongraph.cli.nx_graph.label_reachability`), ``label_seconds`` (see
        :func:`label_seconds`) and ``policies`` (the baked steering policies' weights, bins
        and bytes, see :mod:`motiongraph.build.policy`, and under ``goto`` the go-to
        policy's weights, grid, sweeps and bytes, see :mod:`motiongraph.build.gotopolicy`;
        None: none).
    """
    from motiongraph.cli.nx_graph import label_reachability, to_networkx, write_graphml
    from motiongraph.runtime.graph import MotionGraph

    if graphml is not None:
        check_output_path(graphml, "--graphml")
    g = MotionGraph.load(path)
    nxg = to_networkx(g)
    if graphml is not None:
        write_graphml(nxg, graphml)
    s = g.meta["stats"]
    return {
        "path": path,
        "format_version": g.meta["format_version"],
        "frames": s["frames"],
        "frames_kept": s["frames_kept"],
        "frames_stored": g.num_frames,
        "clips": s["clips"],
        "nodes": g.num_nodes,
        "edges": g.num_edges,
        "transitions": s["transitions"],
        # of them, takeoff switches (played as a switch into a jump's push off)
        "takeoff_switches": int(g.arrays["trans_switch"].sum()),
        "labels": s["labels"],
        "fps": g.fps,
        "window_frames": g.window,
        "strongly_connected": s["strongly_connected"],
        "every_node_has_exit": s["every_node_has_exit"],
        "threshold_m": s["threshold_m"],
        "joints": g.skeleton.num_joints,
        "build_params": g.meta["build_params"],
        "sources": [{"file": c["source"], "sha256": c["sha256"]} for c in g.meta["clips"]],
        "label_reachability": label_reachability(nxg, g.labels),
        "label_seconds": label_seconds(g),
        "policies": g.meta.get("policies"),
    }


def label_seconds(graph: MotionGraph) -> dict[str, dict[str, Any]]:
    """Each label's seconds of data and whether walking leads to it.

    Parameters
    ----------
    graph : MotionGraph

    Returns
    -------
    dict of label to dict
        ``seconds``: frames of the label in the clips the graph was built from, seconds;
        ``seconds_kept``: those that kept clip edges play; ``edges``: edges with the
        label; ``from_walk``: whether one of those edges can be played after a walking edge
        (True for walking itself when it has edges; None when the graph has no walking).
        Graphs written before per-label seconds were recorded give them from the frame
        counts.
    """
    import numpy as np
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    a = graph.arrays
    label = np.asarray(a["edge_label"], dtype=np.int64)
    walk = graph.label_index("walk")
    reached = None
    if walk is not None and np.any(label == walk):
        n = graph.num_nodes
        adj = csr_matrix((np.ones(graph.num_edges, dtype=np.int8), (a["edge_src"], a["edge_dst"])),
                         shape=(n, n))
        seeds = np.unique(a["edge_dst"][label == walk])
        hops = dijkstra(adj, indices=seeds, unweighted=True, min_only=True)
        reached = (label == walk) | np.isfinite(hops)[a["edge_src"]]
    stats = graph.meta["stats"]["labels"]
    out: dict[str, dict[str, Any]] = {}
    for k, lab in enumerate(graph.labels):
        s = stats.get(lab, {})
        mine = label == k
        out[lab] = {
            "seconds": float(s.get("seconds", s.get("frames", 0) / graph.fps)),
            "seconds_kept": float(s.get("seconds_kept", s.get("frames_kept", 0) / graph.fps)),
            "edges": int(mine.sum()),
            "from_walk": None if reached is None else bool(np.any(reached & mine)),
        }
    return out


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    info = graph_summary(args.graph, args.graphml)
    if args.json:
        print(json.dumps(info, indent=2, sort_keys=True))
        return 0
    print(f"{info['path']}: motion graph at {info['fps']:g} Hz, {info['joints']} joints")
    print(f"  {info['nodes']} nodes, {info['edges']} edges, {info['transitions']} transitions "
          f"({info['takeoff_switches']} of them takeoff switches); "
          f"strongly connected: {'yes' if info['strongly_connected'] else 'no'}")
    print(f"  frames: {info['frames']} in, {info['frames_kept']} kept, from {info['clips']} clips")
    for lab, d in info["label_seconds"].items():
        counts = info["labels"].get(lab, {})
        walk = {True: "reachable from walking", False: "NOT reachable from walking",
                None: "no walking to reach it from"}[d["from_walk"]]
        print(f"  {lab:>6}: {d['seconds_kept']:6.1f} s kept of {d['seconds']:6.1f} s, "
              f"{counts.get('clips_kept', 0)}/{counts.get('clips', 0)} clips, {d['edges']} edges, "
              f"{walk}")
    n_nodes = info["nodes"]
    for lab, r in info["label_reachability"].items():
        every = ", ".join(r["reached_from_labels"]) or "none"
        far = r["max_edges_to_reach"]
        print(f"  reach {lab:>6}: from {r['nodes_reaching']}/{n_nodes} nodes, "
              f"at most {'-' if far is None else far} edges away; from every node of: {every}")
    pol = info["policies"]
    if not pol:
        print(f"  policies: none (format {info['format_version']}); mgbuild --policies bakes "
              "them")
    else:
        names = ", ".join(f"{k} ({v['bins']} heading bins, horizon {v['horizon_s']:g} s)"
                          for k, v in pol["steer"].items())
        print(f"  policies: steering {names}; {pol['bytes'] / 1e6:.1f} MB in all")
        goto = pol.get("goto")
        if not goto:
            print("  go-to policy: none (mgbuild --goto-policy bakes it); clicks plan by A*")
        else:
            grid = goto["grid"]
            print(f"  go-to policy: to {grid['reach_m']:g} m, {grid['distance_bins']} distance "
                  f"x {grid['angle_bins']} bearing bins, radius {goto['radius_m']:g} m; "
                  f"{goto['sweeps']} sweeps (last change {goto['residual_s']:.4f} s); "
                  f"{goto['bytes'] / 1e6:.1f} MB")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mginfo``."""
    return run_cli("mginfo", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
