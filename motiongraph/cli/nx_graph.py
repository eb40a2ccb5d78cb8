"""A baked graph as a networkx graph, for ``mginfo``: per-label reachability and GraphML.

networkx is the tool for analysis and export that a user repeats in their own scripts
(GraphML opens in Gephi, networkx, igraph, yEd). The build and the runtime keep
:mod:`scipy.sparse.csgraph`, which is faster on the arrays they already hold. networkx is
imported inside the functions, so importing this module costs nothing.

Nodes are the graph's node indices, with attributes ``frame`` (stored frame index),
``clip`` (clip name) and ``label`` (the label of its frame). Edges keep their index as the
GraphML edge id and carry ``kind`` ("clip" or "transition"), ``label``, ``cost`` (the
transition's point-cloud distance, m² · weight; 0 for clip edges), ``duration`` (s) and
``turn`` (heading change from the edge's start to its arrival, radians).
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from motiongraph.core.atomic import atomic_open
from motiongraph.core.graphschema import CLIP, TRANSITION

if TYPE_CHECKING:
    import networkx as nx

    from motiongraph.runtime.graph import MotionGraph

_KIND_NAMES = {CLIP: "clip", TRANSITION: "transition"}


def to_networkx(graph: MotionGraph) -> nx.MultiDiGraph:
    """The graph's nodes and edges with their attributes (see the module docstring).

    Parameters
    ----------
    graph : MotionGraph

    Returns
    -------
    networkx.MultiDiGraph
        ``graph.num_nodes`` nodes and ``graph.num_edges`` edges; edge keys are edge indices.
    """
    import networkx as nx

    a = graph.arrays
    labels = graph.labels
    clips = graph.meta["clips"]
    node_frame = a["node_frame"].tolist()
    frame_clip = a["frame_clip"]
    frame_label = a["frame_label"]
    g = nx.MultiDiGraph()
    for n, frame in enumerate(node_frame):
        c = int(frame_clip[frame])
        g.add_node(n, frame=int(frame), clip=clips[c]["name"],
                   label=labels[int(frame_label[frame])])
    columns = zip(
        a["edge_src"].tolist(),
        a["edge_dst"].tolist(),
        a["edge_kind"].tolist(),
        a["edge_label"].tolist(),
        a["edge_cost"].tolist(),
        a["edge_duration"].tolist(),
        a["edge_delta"][:, 0].tolist(),
        strict=True,
    )
    for e, (src, dst, kind, label, cost, duration, turn) in enumerate(columns):
        g.add_edge(
            src,
            dst,
            key=e,
            kind=_KIND_NAMES.get(kind, str(kind)),
            label=labels[label],
            cost=float(cost),
            duration=float(duration),
            turn=float(turn),
        )
    return g


def label_reachability(g: nx.MultiDiGraph, labels: list[str]) -> dict[str, dict[str, Any]]:
    """For each label, which nodes can get onto one of its edges, and how far they are.

    Parameters
    ----------
    g : networkx.MultiDiGraph
        From :func:`to_networkx`.
    labels : list of str
        The graph's labels, in order.

    Returns
    -------
    dict of label to dict
        ``edges``: edges with that label; ``nodes_reaching``: nodes from which a walk can
        start an edge of the label (its own sources included); ``from_every_node``:
        whether that is every node; ``max_edges_to_reach``: the most edges any such node
        has to play before one of the label starts (0 at a source; None when no node
        reaches it); ``reached_from_labels``: labels all of whose nodes reach it.
    """
    import networkx as nx

    node_label = dict(g.nodes(data="label"))
    by_label: dict[str, list[int]] = {lab: [] for lab in labels}
    for n, lab in node_label.items():
        by_label.setdefault(lab, []).append(n)
    sources: dict[str, set[int]] = {lab: set() for lab in labels}
    counts = dict.fromkeys(labels, 0)
    for src, _dst, lab in g.edges(data="label"):
        sources[lab].add(src)
        counts[lab] += 1
    backwards = g.reverse(copy=False)
    out: dict[str, dict[str, Any]] = {}
    for lab in labels:
        hops = (
            nx.multi_source_dijkstra_path_length(backwards, sources[lab], weight=lambda *_: 1)
            if sources[lab]
            else {}
        )
        out[lab] = {
            "edges": counts[lab],
            "nodes_reaching": len(hops),
            "from_every_node": len(hops) == g.number_of_nodes(),
            "max_edges_to_reach": max(hops.values()) if hops else None,
            "reached_from_labels": [
                other for other in labels
                if by_label[other] and all(n in hops for n in by_label[other])
            ],
        }
    return out


def write_graphml(g: nx.MultiDiGraph, path: str | os.PathLike[str]) -> None:
    """Write ``g`` as GraphML to ``path`` atomically (a failed write leaves no file)."""
    import networkx as nx

    with atomic_open(path, "wb") as handle:
        nx.write_graphml(g, handle)
